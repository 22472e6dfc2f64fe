//! The hidden world: what a top view cannot show. The fixture stands in a room
//! of ceiling-high walls (a partition seen from above as a solid square) whose one
//! opening — 1–2 cells wide, 1–3 levels high, on any side on the grid, anywhere
//! along it — must be found by trying; pockets are
//! roofed three cells by three, so which side is open must be found too; and how
//! each part goes in (its turns, the side it is brought in from, the motion), the
//! order parts go in and which needs a holder are fixed per family. All of it is
//! the same on every variant of a family (variants turn the room about the
//! fixture, so it stays around it), which is what experience can hold.

use crate::generator::{base_blocks, base_slots};
use crate::layout::{Layout, PartitionSpec, Side};
use cell_shared::config::{AgentKind, CellConfig};
use cell_shared::frames::{Approach, Motion, Procedure};
use cell_shared::rng::SplitMix64;
use std::collections::BTreeSet;

/// Cells (Chebyshev) from the fixture to its room's walls.
pub const ROOM_RADIUS: i32 = 5;

/// The room's walls around `(fx, fy)`: the ring `radius` cells out, drawn past
/// the grid's edge too (a turned room still meets the edge).
fn room_cells(fx: i32, fy: i32, radius: i32) -> BTreeSet<(i32, i32)> {
    let mut cells = BTreeSet::new();
    for d in -radius..=radius {
        cells.insert((fx + d, fy - radius));
        cells.insert((fx + d, fy + radius));
        cells.insert((fx - radius, fy + d));
        cells.insert((fx + radius, fy + d));
    }
    cells
}

/// The room's radius on this grid: [`ROOM_RADIUS`], less where the grid is small
/// (0: no room). The walls stay inside the grid on the west, north and south, and
/// the agents' homes outside.
pub fn room_radius(cell: &CellConfig) -> i32 {
    let (w, h) = (cell.grid.width as i32, cell.grid.height as i32);
    let (fx, fy) = (cell.fixture.x as i32, cell.fixture.y as i32);
    let fits = |r: i32| {
        fx - r >= 2
            && fy - r >= 1
            && fy + r <= h - 2
            && cell
                .agents
                .iter()
                .filter(|a| a.kind != AgentKind::Fixture)
                .all(|a| {
                    let [x, y] = cell.home_of(a);
                    (x as i32 - fx).abs().max((y as i32 - fy).abs()) > r + 1
                })
    };
    (2..=ROOM_RADIUS.min(w / 3))
        .rev()
        .find(|&r| fits(r))
        .unwrap_or(0)
}

/// Levels `z_lo..z_hi` of an opening 1–3 levels high, below the top level (which
/// stays closed: no way over a partition).
fn opening_levels(rng: &mut SplitMix64, z: u16) -> (u16, u16) {
    let high = (1 + rng.below(3) as u16).min(z.saturating_sub(1).max(1));
    let z_lo = rng.below((z.saturating_sub(high) as usize).max(1)) as u16;
    let z_hi = (z_lo + high).min(z.saturating_sub(1));
    (z_lo, z_hi.max(z_lo + 1))
}

/// Walls `r` cells around the fixture with one opening on a side inside the grid
/// (west, north or south), at a place along it and at levels drawn from `rng`. (A
/// quarter turn can take it past the grid's edge: the transform then puts it on
/// the nearest wall cell of the grid.)
fn ring(rng: &mut SplitMix64, cell: &CellConfig, r: i32) -> Option<PartitionSpec> {
    if r == 0 {
        return None;
    }
    let (fx, fy) = (cell.fixture.x as i32, cell.fixture.y as i32);
    let (w, h) = (cell.grid.width as i32, cell.grid.height as i32);
    let side = [Side::West, Side::North, Side::South][rng.below(3)];
    let width = 1 + rng.below(2) as i32;
    // Along the side, off its corners, and inside the grid.
    let (centre, extent) = match side {
        Side::West | Side::East => (fy, h),
        Side::North | Side::South => (fx, w),
    };
    let hi = (r - 2).min(extent - 2 - centre - (width - 1));
    let lo = (-(r - 2)).max(1 - centre);
    let along = rng.range_i32(lo, hi.max(lo));
    let (z_lo, z_hi) = opening_levels(rng, cell.grid.z_levels);
    let (sx, sy) = side.step();
    let opening = (0..width)
        .map(|k| {
            let a = (along + k).min(r - 1);
            match side {
                Side::West | Side::East => (fx + sx * r, fy + a),
                Side::North | Side::South => (fx + a, fy + sy * r),
            }
        })
        .collect();
    Some(PartitionSpec {
        cells: room_cells(fx, fy, r),
        opening,
        z_lo,
        z_hi,
    })
}

/// A hidden-world base layout: the fixture's room, the open world's blocks
/// outside it, and slots, the pockets among them roofed.
pub fn base_layout(rng: &mut SplitMix64, cell: &CellConfig) -> Layout {
    let (fx, fy) = (cell.fixture.x as i32, cell.fixture.y as i32);
    let r = room_radius(cell);
    let partitions: Vec<PartitionSpec> = ring(rng, cell, r).into_iter().collect();
    let mut blocks = base_blocks(rng, cell);
    // Nothing of the blocks inside the room or on its walls.
    for b in &mut blocks {
        b.cells
            .retain(|&(x, y)| r == 0 || (x - fx).abs().max((y - fy).abs()) > r);
    }
    blocks.retain(|b| !b.cells.is_empty());
    let z = cell.grid.z_levels;
    let mut slots = base_slots(rng, cell);
    for s in &mut slots {
        if s.pocket.is_some() {
            s.roofed = Some(1 + rng.below(z.saturating_sub(2).clamp(1, 3) as usize) as u16);
        }
    }
    Layout {
        blocks,
        slots,
        partitions,
        partition_center: (fx as f64, fy as f64),
    }
}

/// What a family fixes of its parts: the order they go in (index = part, value =
/// place), the part that needs a holder, and how each goes in.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FamilyRules {
    pub order: Vec<u8>,
    pub holder: usize,
    pub procedures: Vec<Procedure>,
}

impl FamilyRules {
    /// The same rules as a scenario file states them.
    pub fn part_rules(&self) -> crate::structure::PartRules {
        crate::structure::PartRules {
            procedures: self.procedures.clone(),
            order: self.order.clone(),
            holders: (0..self.order.len()).map(|i| i == self.holder).collect(),
        }
    }

    /// The rules of `family` for `n` parts: deterministic in (seed, family).
    pub fn of(cell: &CellConfig, family: u32, n: usize) -> Self {
        let mut rng = SplitMix64::new(cell.seed).fork(0x9A27_0000 + family as u64);
        let mut order: Vec<u8> = (0..n as u8).collect();
        rng.shuffle(&mut order);
        let procedures = (0..n)
            .map(|_| Procedure {
                turns: rng.below(4) as u8,
                approach: Approach::ALL[rng.below(Approach::ALL.len())],
                motion: Motion::ALL[rng.below(Motion::ALL.len())],
            })
            .collect();
        // The last part to go in needs the holder.
        let holder = order
            .iter()
            .position(|&o| o as usize == n.saturating_sub(1))
            .unwrap_or(0);
        Self {
            order,
            holder,
            procedures,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_room_has_one_opening_below_the_ceiling_on_a_side_inside_the_grid() {
        let cell = CellConfig::default_cell();
        assert_eq!(room_radius(&cell), ROOM_RADIUS);
        for seed in 0..20 {
            let mut rng = SplitMix64::new(seed);
            let p = ring(&mut rng, &cell, ROOM_RADIUS).expect("a room");
            assert!((1..=2).contains(&p.opening.len()), "{:?}", p.opening);
            assert!(p.opening.iter().all(|o| p.cells.contains(o)));
            assert!(p.z_hi < cell.grid.z_levels && p.z_hi > p.z_lo && p.z_hi - p.z_lo <= 3);
            assert!(p
                .opening
                .iter()
                .all(|&(x, _)| x < cell.fixture.x as i32 + ROOM_RADIUS));
        }
    }

    #[test]
    fn rules_are_fixed_per_family() {
        let cell = CellConfig::default_cell();
        let a = FamilyRules::of(&cell, 0, 3);
        assert_eq!(a, FamilyRules::of(&cell, 0, 3));
        let mut order = a.order.clone();
        order.sort_unstable();
        assert_eq!(order, vec![0, 1, 2]);
        assert_eq!(a.order[a.holder], 2, "the last to go in is held");
        let others: Vec<_> = (1..8).map(|f| FamilyRules::of(&cell, f, 3)).collect();
        assert!(others.iter().any(|o| o.procedures != a.procedures));
    }
}

#[cfg(test)]
mod world_tests {
    use crate::episode::EpisodePlanner;
    use crate::generator::{all_reachable, KeepOut};
    use cell_shared::config::{CellConfig, WorldKind};
    use cell_shared::frames::VariantKind;

    fn hidden(seed: u64) -> CellConfig {
        let mut c = CellConfig::default_cell();
        c.seed = seed;
        c.scenario.world = WorldKind::Hidden;
        c
    }

    #[test]
    fn with_a_pocket_for_every_part_every_part_of_seeds_1_to_10_is_reached() {
        // Pockets side by side can wall each other in (seed 7 had two back to
        // back, one opening into the other's cover): the finishing step opens one
        // on another side rather than leave a part no way reaches.
        for seed in 1..=10 {
            let mut cell = hidden(seed);
            cell.scenario.pockets = cell.scenario.tasks_per_episode;
            let keep = KeepOut::from_config(&cell);
            let planner = EpisodePlanner::new(&cell, None);
            for e in 0..planner.episode_count() {
                let ep = planner.episode(e);
                let s = &ep.world.structure;
                assert!(
                    all_reachable(s, &keep) && ep.optimal.iter().all(|&o| o > 0),
                    "seed {seed} episode {e}: {:?}\n{}",
                    ep.optimal,
                    s.render()
                );
                assert_eq!(
                    s.features.roofs.len(),
                    s.slots.iter().filter(|sl| sl.pocket).count()
                );
            }
        }
    }

    #[test]
    fn every_variant_of_seeds_1_to_5_keeps_its_partition_opening_and_roofs() {
        for seed in 1..=5 {
            let cell = hidden(seed);
            let keep = KeepOut::from_config(&cell);
            let planner = EpisodePlanner::new(&cell, None);
            for e in 0..planner.episode_count() {
                let ep = planner.episode(e);
                let s = &ep.world.structure;
                let f = &s.features;
                let what = format!("seed {seed} episode {e} {:?}\n{}", ep.info.kind, s.render());
                assert_eq!(f.partitions.len(), 1, "the room: {what}");
                for p in &f.partitions {
                    assert!(p.cells.len() > 20, "{what}");
                    // Widened (by at most two cells each way) only where a turn sealed it.
                    assert!(
                        !p.opening.is_empty() && p.opening.len() <= 10,
                        "{:?} {what}",
                        p.opening
                    );
                    // The top view shows a solid wall; only the opening's levels are free.
                    for &(x, y) in &p.cells {
                        assert_ne!(s.column(x, y), 0, "({x},{y}) seen from above: {what}");
                        assert!(
                            s.is_solid(x, y, s.z_levels - 1),
                            "no way over at ({x},{y}): {what}"
                        );
                    }
                }
                let pockets = s.slots.iter().filter(|sl| sl.pocket).count();
                assert_eq!(f.roofs.len(), pockets, "{what}");
                assert!(pockets >= 1, "{what}");
                assert!(all_reachable(s, &keep), "{what}");
                assert!(
                    ep.optimal.iter().all(|&o| o > 0),
                    "{what}: {:?}",
                    ep.optimal
                );
                if ep.info.kind != VariantKind::Unrelated {
                    let base = planner.episode(e - e % 5);
                    let (a, b) = (&base.world.parts, &ep.world.parts);
                    assert!(
                        a.iter()
                            .zip(b)
                            .all(|(x, y)| x.need == y.need && x.order == y.order),
                        "a family's parts go in alike: {what}"
                    );
                }
            }
        }
    }
}
