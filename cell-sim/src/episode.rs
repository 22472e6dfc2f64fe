//! The episode manager's pure part: which structure and tasks episode `e` has, the
//! world it starts from, and its ground truth.

use crate::generator::{self, KeepOut, VariantInfo};
use crate::hidden::FamilyRules;
use crate::layout::Layout;
use crate::optimal::task_optimum;
use crate::requirement::Requirement;
use crate::structure::Structure;
use crate::world::{Part, Robot, World};
use cell_shared::config::{CellConfig, WorldKind};
use cell_shared::frames::{VariantKind, MAX_TASKS};
use cell_shared::rng::SplitMix64;

/// Everything about one episode before it runs.
#[derive(Debug, Clone)]
pub struct Episode {
    pub index: u32,
    pub info: VariantInfo,
    pub world: World,
    /// Optimal action count of each task (index = part).
    pub optimal: Vec<u32>,
}

/// Builds the episodes of a run from the cell file (and the scenario file's
/// structure, when the cell names one).
#[derive(Debug, Clone)]
pub struct EpisodePlanner {
    cell: CellConfig,
    keep: KeepOut,
    file_structure: Option<Structure>,
}

impl EpisodePlanner {
    pub fn new(cell: &CellConfig, file_structure: Option<Structure>) -> Self {
        Self {
            cell: cell.clone(),
            keep: KeepOut::from_config(cell),
            file_structure,
        }
    }

    pub fn episode_count(&self) -> u32 {
        self.cell.scenario.episode_count()
    }

    /// Episode `index`; past the sequence's end the sequence repeats, so a repeated
    /// episode is the same structure with the same tasks.
    pub fn episode(&self, index: u32) -> Episode {
        let s = &self.cell.scenario;
        let step = index % s.sequence_len().max(1);
        let (structure, info) = match &self.file_structure {
            Some(st) => (
                st.clone(),
                VariantInfo {
                    family: 0,
                    kind: VariantKind::File,
                    shift: (0, 0),
                    angle_deg: 0,
                    reshaped_cells: 0,
                },
            ),
            None => {
                let per_family = s.sequence.len() as u32;
                let (layout, info) = if step < s.families * per_family {
                    generator::family_variant(
                        &self.cell,
                        step / per_family,
                        s.sequence[(step % per_family) as usize],
                    )
                } else {
                    generator::unrelated(&self.cell, step - s.families * per_family)
                };
                (generator::finish(layout, &self.cell, &self.keep), info)
            }
        };
        self.episode_on(index, step, structure, info)
    }

    /// Episode `index` on a structure of the caller's (a bench's variant of a
    /// family): its parts as the sequence step `step` would draw them.
    pub fn episode_of(&self, index: u32, step: u32, layout: Layout, info: VariantInfo) -> Episode {
        let structure = generator::finish(layout, &self.cell, &self.keep);
        self.episode_on(index, step, structure, info)
    }

    fn episode_on(
        &self,
        index: u32,
        step: u32,
        structure: Structure,
        info: VariantInfo,
    ) -> Episode {
        let mut rng = SplitMix64::new(self.cell.seed).fork(0x7A5C_0000 + step as u64);
        let parts = self.parts(&structure, info.family, &mut rng);
        let robots: Vec<Robot> = self
            .cell
            .robots()
            .map(|a| {
                let [x, y] = self.cell.home_of(a);
                Robot {
                    id: a.id,
                    home: (x, y),
                    pos: (x, y, structure.z_levels - 1),
                    holding: None,
                    registered: false,
                    holding_fixture: false,
                    actions: 0,
                    faults: 0,
                    tasks_done: 0,
                    rejected: 0,
                    came: None,
                    move_ticks: a.move_ticks(),
                    arm_busy: 0,
                }
            })
            .collect();
        let mut robots = robots;
        robots.sort_by_key(|r| r.id);
        let world = World {
            jam: None,
            last_jam: None,
            inserted: None,
            last_inserted: None,
            structure,
            fixture: self.keep.fixture,
            robots,
            parts,
            next_order: 0,
        };
        let homes = self.keep.home_voxels(world.structure.z_levels);
        let space = world.free_space();
        let optimal = world
            .parts
            .iter()
            .map(|p| {
                let pos = p.pos.unwrap_or((0, 0, 0));
                task_optimum(&space, &homes, pos, &p.need).unwrap_or(0)
            })
            .collect();
        Episode {
            index,
            info,
            world,
            optimal,
        }
    }

    /// The parts at the structure's slots: an insertion order, how each goes in,
    /// and (when two-robot insertions are on) the last one needing a holder. The
    /// open world draws them per episode (some misaligned, some tight); the hidden
    /// world's are its family's; a scenario file's are what it says. With a feeder in the cell, parts wait in it until
    /// it delivers them.
    fn parts(&self, structure: &Structure, family: u32, rng: &mut SplitMix64) -> Vec<Part> {
        let s = &self.cell.scenario;
        let n = structure.slots.len().min(MAX_TASKS);
        let fed = self.cell.feeder().is_some();
        let file_rules = structure
            .features
            .rules
            .clone()
            .filter(|r| r.order.len() >= n);
        let family_rules = (s.world == WorldKind::Hidden && self.file_structure.is_none())
            .then(|| FamilyRules::of(&self.cell, family, n).part_rules());
        if let Some(rules) = file_rules.or(family_rules) {
            return structure
                .slots
                .iter()
                .take(n)
                .enumerate()
                .map(|(i, slot)| Part {
                    pos: Some((slot.x, slot.y, 0)),
                    rot: 0,
                    need: Requirement::exactly(rules.procedures[i]),
                    needs_hold: s.two_robot_insertions && rules.holders[i],
                    order: rules.order[i],
                    inserted: false,
                    by: 0,
                    queued: fed,
                })
                .collect();
        }
        let mut order: Vec<u8> = (0..n as u8).collect();
        rng.shuffle(&mut order);
        let mut picks: Vec<usize> = (0..n).collect();
        rng.shuffle(&mut picks);
        let misaligned: Vec<usize> = picks.iter().copied().take(s.misaligned as usize).collect();
        rng.shuffle(&mut picks);
        let tight: Vec<usize> = picks.iter().copied().take(s.tight as usize).collect();
        structure
            .slots
            .iter()
            .take(n)
            .enumerate()
            .map(|(i, slot)| Part {
                pos: Some((slot.x, slot.y, 0)),
                rot: 0,
                need: Requirement::open(
                    if misaligned.contains(&i) {
                        1 + rng.below(3) as u8
                    } else {
                        0
                    },
                    tight.contains(&i),
                ),
                needs_hold: s.two_robot_insertions && order[i] as usize == n - 1,
                order: order[i],
                inserted: false,
                by: 0,
                queued: fed,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn episodes_follow_the_sequence_and_repeat() {
        let cell = CellConfig::default_cell();
        let p = EpisodePlanner::new(&cell, None);
        assert_eq!(p.episode_count(), 12);
        let kinds: Vec<_> = (0..12).map(|e| p.episode(e).info.kind).collect();
        use VariantKind::*;
        assert_eq!(
            kinds,
            vec![
                Base, Shift, Rotate, Reshape, Rot90, Base, Shift, Rotate, Reshape, Rot90,
                Unrelated, Unrelated
            ]
        );
        assert_eq!(p.episode(0).info.family, 0);
        assert_eq!(p.episode(5).info.family, 1);
        assert_eq!(p.episode(11).info.family, 3);
        assert_eq!(p.episode(12).world, p.episode(0).world);
    }

    #[test]
    fn every_task_has_an_optimum_and_waits_in_the_feeder() {
        // The open world draws one misaligned and one tight part an episode.
        let mut cell = CellConfig::default_cell();
        cell.scenario.world = WorldKind::Open;
        let p = EpisodePlanner::new(&cell, None);
        for e in 0..12 {
            let ep = p.episode(e);
            assert_eq!(ep.world.parts.len(), 3);
            assert!(
                ep.optimal.iter().all(|&o| o > 0),
                "episode {e}: {:?}",
                ep.optimal
            );
            let mut orders: Vec<_> = ep.world.parts.iter().map(|p| p.order).collect();
            orders.sort_unstable();
            assert_eq!(orders, vec![0, 1, 2]);
            assert_eq!(
                ep.world.parts.iter().filter(|p| p.need.turns != 0).count(),
                1
            );
            assert_eq!(
                ep.world
                    .parts
                    .iter()
                    .filter(|p| !p.need.takes_motion(cell_shared::frames::Motion::Plain))
                    .count(),
                1
            );
            assert!(ep.world.parts.iter().all(|p| p.queued));
            assert_eq!(ep.world.parts.iter().filter(|p| p.needs_hold).count(), 1);
        }
    }

    #[test]
    fn two_robot_switch_marks_the_last_insertion() {
        let cell = CellConfig::default_cell();
        let ep = EpisodePlanner::new(&cell, None).episode(0);
        let holds: Vec<_> = ep
            .world
            .parts
            .iter()
            .filter(|p| p.needs_hold)
            .map(|p| p.order)
            .collect();
        assert_eq!(holds, vec![2]);
    }
}
