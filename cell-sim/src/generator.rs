//! The scenario generator: structure families from a seed. A family has a base
//! layout; its variants shift it by 1–3 cells, rotate it by 5–20° (rasterized),
//! reshape a few cells, or turn it by 90°. Unrelated structures are bases of their
//! own. Every structure is finished the same way: keep-out zones cleared (robot
//! homes, the fixture), slots moved off them, and blocks dropped until every part and
//! the fixture can be reached.

use crate::layout::{Block, Layout, Side, SlotSpec, Transform};
use crate::optimal::{FreeSpace, Voxel};
use crate::structure::Structure;
use cell_shared::config::{CellConfig, SequenceStep, WorldKind};
use cell_shared::frames::VariantKind;
use cell_shared::rng::SplitMix64;
use std::collections::BTreeSet;

/// Where a variant came from and how it was made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VariantInfo {
    pub family: u32,
    pub kind: VariantKind,
    pub shift: (i32, i32),
    pub angle_deg: i32,
    pub reshaped_cells: u32,
}

/// The fixed places every structure leaves free.
#[derive(Debug, Clone)]
pub struct KeepOut {
    pub homes: Vec<(u16, u16)>,
    pub fixture: (u16, u16),
}

impl KeepOut {
    pub fn from_config(cell: &CellConfig) -> Self {
        Self {
            homes: cell
                .robots()
                .map(|r| cell.home_of(r))
                .map(|[x, y]| (x, y))
                .collect(),
            fixture: (cell.fixture.x, cell.fixture.y),
        }
    }

    /// Whether (x, y) is a home, the fixture, or next to one of them.
    fn contains(&self, x: i32, y: i32) -> bool {
        let near = |(px, py): (u16, u16)| (px as i32 - x).abs() <= 1 && (py as i32 - y).abs() <= 1;
        self.homes.iter().any(|&h| near(h)) || near(self.fixture)
    }

    pub fn home_voxels(&self, z_levels: u16) -> Vec<Voxel> {
        self.homes
            .iter()
            .map(|&(x, y)| (x, y, z_levels - 1))
            .collect()
    }
}

/// A random base layout of the cell's world.
pub fn base_layout(rng: &mut SplitMix64, cell: &CellConfig) -> Layout {
    if cell.scenario.world == WorldKind::Hidden {
        return crate::hidden::base_layout(rng, cell);
    }
    let slots = base_slots(rng, cell);
    Layout {
        blocks: base_blocks(rng, cell),
        slots,
        ..Default::default()
    }
}

/// Slots on the grid's western half, apart; the first `scenario.pockets` pockets
/// open on a random side.
pub fn base_slots(rng: &mut SplitMix64, cell: &CellConfig) -> Vec<SlotSpec> {
    let (w, h) = (cell.grid.width as i32, cell.grid.height as i32);
    let s = &cell.scenario;
    let margin = 4;
    let mut slots: Vec<SlotSpec> = Vec::new();
    let slot_x_hi = (w / 2 - 2).max(margin);
    for i in 0..s.tasks_per_episode {
        // A spot at least 3 cells (Chebyshev) from every other slot; after many tries
        // take what comes (the finishing step separates slots).
        let mut spot = (margin, margin);
        for _ in 0..200 {
            spot = (
                rng.range_i32(margin, slot_x_hi),
                rng.range_i32(margin, h - 1 - margin),
            );
            if slots
                .iter()
                .all(|o| (o.x - spot.0).abs().max((o.y - spot.1).abs()) >= 3)
            {
                break;
            }
        }
        let pocket = (i < s.pockets).then(|| Side::ALL[rng.below(4)]);
        slots.push(SlotSpec {
            x: spot.0,
            y: spot.1,
            pocket,
            roofed: None,
        });
    }
    slots
}

/// Walls (half of them to the ceiling), boxes lower than the ceiling, and a shelf
/// in mid-air.
pub fn base_blocks(rng: &mut SplitMix64, cell: &CellConfig) -> Vec<Block> {
    let (w, h, z) = (
        cell.grid.width as i32,
        cell.grid.height as i32,
        cell.grid.z_levels,
    );
    let mut blocks = Vec::new();
    // Walls: straight, half of them to the ceiling.
    for _ in 0..3 + rng.below(2) {
        let len = rng.range_i32(5, 10);
        let horizontal = rng.chance(0.5);
        let (x0, y0) = (rng.range_i32(3, w - 6), rng.range_i32(3, h - 4));
        let top = if rng.chance(0.5) {
            z
        } else {
            rng.range_i32(2, z as i32 - 1) as u16
        };
        let cells = (0..len)
            .map(|k| {
                if horizontal {
                    (x0 + k, y0)
                } else {
                    (x0, y0 + k)
                }
            })
            .collect();
        blocks.push(Block {
            cells,
            z_min: 0,
            z_max: top,
        });
    }
    // Boxes, lower than the ceiling: a robot may go over them.
    for _ in 0..3 + rng.below(3) {
        let (bw, bh) = (rng.range_i32(2, 4), rng.range_i32(2, 3));
        let (x0, y0) = (rng.range_i32(3, w - 4 - bw), rng.range_i32(3, h - 3 - bh));
        let top = rng.range_i32(1, (z as i32 - 2).max(1)) as u16;
        let cells = (0..bh)
            .flat_map(|dy| (0..bw).map(move |dx| (x0 + dx, y0 + dy)))
            .collect();
        blocks.push(Block {
            cells,
            z_min: 0,
            z_max: top,
        });
    }
    // A shelf in mid-air: free below and above it.
    if z >= 4 {
        let (x0, y0) = (rng.range_i32(3, w - 10), rng.range_i32(3, h - 4));
        let cells = (0..6).map(|k| (x0 + k, y0)).collect();
        blocks.push(Block {
            cells,
            z_min: z / 2 - 1,
            z_max: z / 2 + 1,
        });
    }
    blocks
}

/// A few cells added to or taken from the blocks; returns the count changed.
pub fn reshape(rng: &mut SplitMix64, layout: &mut Layout) -> u32 {
    let mut changed = 0;
    let n = 2 + rng.below(3);
    for _ in 0..n {
        if layout.blocks.is_empty() {
            break;
        }
        let b = rng.below(layout.blocks.len());
        let block = &mut layout.blocks[b];
        let cells: Vec<_> = block.cells.iter().copied().collect();
        let &(x, y) = &cells[rng.below(cells.len())];
        if rng.chance(0.6) || cells.len() <= 2 {
            let (dx, dy) = Side::ALL[rng.below(4)].step();
            if block.cells.insert((x + dx, y + dy)) {
                changed += 1;
            }
        } else if block.cells.remove(&(x, y)) {
            changed += 1;
        }
    }
    changed
}

fn family_rng(cell: &CellConfig, family: u32) -> SplitMix64 {
    SplitMix64::new(cell.seed).fork(0xFA41_0000 + family as u64)
}

/// The base layout of `family`: deterministic in (seed, family).
pub fn family_base(cell: &CellConfig, family: u32) -> Layout {
    base_layout(&mut family_rng(cell, family).fork(0), cell)
}

/// The structure of variant `step` of `family`: deterministic in (seed, family, step).
pub fn family_variant(cell: &CellConfig, family: u32, step: SequenceStep) -> (Layout, VariantInfo) {
    let base = family_base(cell, family);
    let mut rng = family_rng(cell, family).fork(1 + step as u64);
    let mut info = VariantInfo {
        family,
        kind: VariantKind::Base,
        shift: (0, 0),
        angle_deg: 0,
        reshaped_cells: 0,
    };
    let (w, h) = (cell.grid.width, cell.grid.height);
    let layout = match step {
        SequenceStep::Base => base,
        SequenceStep::Shift => {
            let d = rng.range_i32(1, 3);
            let (dx, dy) = match rng.below(4) {
                0 => (d, 0),
                1 => (-d, 0),
                2 => (0, d),
                _ => (0, -d),
            };
            info.kind = VariantKind::Shift;
            info.shift = (dx, dy);
            base.transformed(
                &Transform {
                    dx,
                    dy,
                    ..Default::default()
                },
                w,
                h,
            )
        }
        SequenceStep::Rotate => {
            let angle = rng.range_i32(5, 20) * if rng.chance(0.5) { 1 } else { -1 };
            info.kind = VariantKind::Rotate;
            info.angle_deg = angle;
            base.transformed(
                &Transform {
                    angle_deg: angle as f64,
                    ..Default::default()
                },
                w,
                h,
            )
        }
        SequenceStep::Reshape => {
            let mut l = base;
            info.kind = VariantKind::Reshape;
            info.reshaped_cells = reshape(&mut rng, &mut l);
            l
        }
        SequenceStep::Rot90 => {
            info.kind = VariantKind::Rot90;
            info.angle_deg = 90;
            base.transformed(
                &Transform {
                    quarter_turns: 1,
                    ..Default::default()
                },
                w,
                h,
            )
        }
    };
    (layout, info)
}

/// An unrelated structure: a base of its own, numbered after the families.
pub fn unrelated(cell: &CellConfig, k: u32) -> (Layout, VariantInfo) {
    let family = cell.scenario.families + k;
    let mut rng = SplitMix64::new(cell.seed).fork(0x0E1A_0000 + k as u64);
    let info = VariantInfo {
        family,
        kind: VariantKind::Unrelated,
        shift: (0, 0),
        angle_deg: 0,
        reshaped_cells: 0,
    };
    (base_layout(&mut rng, cell), info)
}

/// Rasterizes `layout` and makes it usable: slots inside the grid, off the keep-out
/// zones and apart; keep-out zones free; every part and the fixture reachable from a
/// home (blocks are dropped, last first, until they are).
pub fn finish(mut layout: Layout, cell: &CellConfig, keep: &KeepOut) -> Structure {
    let (w, h, z) = (cell.grid.width, cell.grid.height, cell.grid.z_levels);
    place_slots(&mut layout, w, h, keep);
    // Partitions, their openings and roofs are what the hidden world is about:
    // never dropped. An opening a turn left sealed is carved wider instead, and a
    // roofed pocket whose part cannot be reached (another pocket's walls stand
    // in front of its open side) is opened on another side.
    let mut widen = 0;
    let mut turned = vec![0u8; layout.slots.len()];
    loop {
        let mut s = layout.rasterize_widened(w, h, z, widen);
        for y in 0..h {
            for x in 0..w {
                if keep.contains(x as i32, y as i32) {
                    s.clear(x, y);
                }
            }
        }
        if all_reachable(&s, keep) {
            return s;
        }
        if layout.blocks.pop().is_some() {
            continue;
        }
        if !layout.partitions.is_empty() && widen < 2 {
            widen += 1;
            continue;
        }
        // Only pockets are left in the way: open-world ones are opened up.
        if let Some(slot) = layout
            .slots
            .iter_mut()
            .find(|s| s.pocket.is_some() && s.roofed.is_none())
        {
            slot.pocket = None;
            continue;
        }
        let Some(i) = unreachable_slot(&s, keep).and_then(|i| {
            let at = (s.slots[i].x as i32, s.slots[i].y as i32);
            layout.slots.iter().position(|sl| (sl.x, sl.y) == at)
        }) else {
            // Every part is reached; what is not is a home or the insertion
            // point, which nothing here walls in.
            return s;
        };
        // Its own pocket turned first; turned every way (or not a pocket), what
        // walls it in is a pocket beside it: the first not yet turned every way.
        let turnable = |k: usize| turned[k] < 3 && layout.slots[k].pocket.is_some();
        match std::iter::once(i)
            .chain(0..layout.slots.len())
            .find(|&k| turnable(k))
        {
            Some(k) => {
                layout.slots[k].pocket = layout.slots[k].pocket.map(|side| side.turned(1));
                turned[k] += 1;
            }
            // The last resort: a part no way reaches measures nothing.
            None => match layout.slots.iter_mut().find(|s| s.pocket.is_some()) {
                Some(slot) => {
                    slot.pocket = None;
                    slot.roofed = None;
                }
                None => return s,
            },
        }
    }
}

/// The first slot whose part cannot be reached from the first home, if any.
pub fn unreachable_slot(s: &Structure, keep: &KeepOut) -> Option<usize> {
    let space = FreeSpace {
        structure: s,
        fixture: keep.fixture,
    };
    let first = *keep.home_voxels(s.z_levels).first()?;
    let d = space.distances(first);
    s.slots
        .iter()
        .position(|sl| space.distance_in(&d, (sl.x, sl.y, 0)).is_none())
}

/// Whether every home, the insertion point and every part can be reached from the
/// first home.
pub fn all_reachable(s: &Structure, keep: &KeepOut) -> bool {
    let space = FreeSpace {
        structure: s,
        fixture: keep.fixture,
    };
    let homes = keep.home_voxels(s.z_levels);
    let Some(&first) = homes.first() else {
        return true;
    };
    let d = space.distances(first);
    let reach = |v: Voxel| space.distance_in(&d, v).is_some();
    homes.iter().all(|&h| reach(h))
        && reach((keep.fixture.0, keep.fixture.1, 1))
        && s.slots.iter().all(|sl| reach((sl.x, sl.y, 0)))
}

/// Moves every slot that is outside the grid's inner part, on a keep-out zone or too
/// close to another slot to the nearest cell that is none of these.
fn place_slots(layout: &mut Layout, w: u16, h: u16, keep: &KeepOut) {
    let mut taken: BTreeSet<(i32, i32)> = BTreeSet::new();
    // Not on a partition, nor in what it walls in (the fixture's room), with room
    // for a roofed pocket's cover around it.
    let partitions = layout.partitions.clone();
    let walled = |x: i32, y: i32| {
        partitions.iter().any(|p| {
            let near = p
                .cells
                .iter()
                .any(|&(px, py)| (px - x).abs().max((py - y).abs()) <= 2);
            let (fx, fy) = (keep.fixture.0 as i32, keep.fixture.1 as i32);
            let r = p
                .cells
                .iter()
                .map(|&(px, py)| (px - fx).abs().max((py - fy).abs()))
                .min()
                .unwrap_or(0);
            near || (x - fx).abs().max((y - fy).abs()) <= r
        })
    };
    let ok = |x: i32, y: i32, taken: &BTreeSet<(i32, i32)>| {
        !walled(x, y)
            && x >= 2
            && y >= 2
            && x < w as i32 - 2
            && y < h as i32 - 2
            && !keep.contains(x, y)
            && !keep.contains(x - 1, y)
            && !keep.contains(x + 1, y)
            && !keep.contains(x, y - 1)
            && !keep.contains(x, y + 1)
            && taken
                .iter()
                .all(|&(tx, ty)| (tx - x).abs().max((ty - y).abs()) >= 3)
    };
    for slot in &mut layout.slots {
        'search: for r in 0..(w.max(h) as i32) {
            for dy in -r..=r {
                for dx in -r..=r {
                    if dx.abs().max(dy.abs()) != r {
                        continue;
                    }
                    let (x, y) = (slot.x + dx, slot.y + dy);
                    if ok(x, y, &taken) {
                        slot.x = x;
                        slot.y = y;
                        break 'search;
                    }
                }
            }
        }
        taken.insert((slot.x, slot.y));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell() -> CellConfig {
        CellConfig::default_cell()
    }

    #[test]
    fn same_seed_same_structures_other_seed_other() {
        let c = cell();
        let keep = KeepOut::from_config(&c);
        let a = finish(family_variant(&c, 0, SequenceStep::Base).0, &c, &keep);
        let b = finish(family_variant(&c, 0, SequenceStep::Base).0, &c, &keep);
        assert_eq!(a, b);
        let mut other = c.clone();
        other.seed += 1;
        let keep2 = KeepOut::from_config(&other);
        let d = finish(
            family_variant(&other, 0, SequenceStep::Base).0,
            &other,
            &keep2,
        );
        assert_ne!(a, d);
    }

    #[test]
    fn every_variant_keeps_its_tasks_reachable_and_keep_out_free() {
        let c = cell();
        let keep = KeepOut::from_config(&c);
        for seed in 0..20 {
            let mut cs = c.clone();
            cs.seed = seed;
            for step in [
                SequenceStep::Base,
                SequenceStep::Shift,
                SequenceStep::Rotate,
                SequenceStep::Reshape,
                SequenceStep::Rot90,
            ] {
                let (layout, _) = family_variant(&cs, 0, step);
                let s = finish(layout, &cs, &keep);
                assert_eq!(
                    s.slots.len(),
                    cs.scenario.tasks_per_episode as usize,
                    "seed {seed} {step:?}"
                );
                assert!(
                    all_reachable(&s, &keep),
                    "seed {seed} {step:?}\n{}",
                    s.render()
                );
                for &(x, y) in &keep.homes {
                    assert_eq!(s.column(x, y), 0);
                }
                assert_eq!(s.column(keep.fixture.0, keep.fixture.1), 0);
            }
        }
    }

    #[test]
    fn shift_variant_is_the_base_moved() {
        let c = cell();
        let (base, _) = family_variant(&c, 0, SequenceStep::Base);
        let (shifted, info) = family_variant(&c, 0, SequenceStep::Shift);
        assert_eq!(info.kind, VariantKind::Shift);
        let (dx, dy) = info.shift;
        assert!((1..=3).contains(&dx.abs().max(dy.abs())) && (dx == 0 || dy == 0));
        let moved: Vec<BTreeSet<_>> = base
            .blocks
            .iter()
            .map(|b| b.cells.iter().map(|&(x, y)| (x + dx, y + dy)).collect())
            .collect();
        let got: Vec<_> = shifted.blocks.iter().map(|b| b.cells.clone()).collect();
        assert_eq!(moved, got);
    }

    #[test]
    fn variants_differ_from_base_and_structures_have_ceiling_walls_and_pockets() {
        let c = cell();
        let keep = KeepOut::from_config(&c);
        let base = finish(family_variant(&c, 0, SequenceStep::Base).0, &c, &keep);
        for step in [
            SequenceStep::Shift,
            SequenceStep::Rotate,
            SequenceStep::Rot90,
        ] {
            let v = finish(family_variant(&c, 0, step).0, &c, &keep);
            assert_ne!(v.top_view(), base.top_view(), "{step:?}");
        }
        let mut ceiling = 0;
        let mut pockets = 0;
        for seed in 0..10 {
            let mut cs = c.clone();
            cs.seed = seed;
            let s = finish(family_variant(&cs, 0, SequenceStep::Base).0, &cs, &keep);
            ceiling += (0..s.height)
                .flat_map(|y| (0..s.width).map(move |x| (x, y)))
                .filter(|&(x, y)| s.column(x, y) == s.full_column())
                .count();
            pockets += s.slots.iter().filter(|sl| sl.pocket).count();
        }
        assert!(ceiling > 0, "some walls reach the ceiling");
        assert!(pockets > 0, "some slots are pockets");
    }

    #[test]
    fn small_grids_and_few_levels_do_not_break_the_generator() {
        use cell_shared::config::GridConfig;
        for (w, h, z) in [
            (8, 8, 2),
            (9, 8, 3),
            (12, 8, 2),
            (8, 12, 4),
            (13, 9, 3),
            (64, 16, 32),
        ] {
            let mut c = cell();
            c.grid = GridConfig {
                width: w,
                height: h,
                z_levels: z,
            };
            c.fixture.x = w - 2;
            c.fixture.y = h / 2;
            for (i, a) in c.agents.iter_mut().enumerate() {
                a.home = Some([i as u16 * 2, 0]);
            }
            // Homes along one edge: on the widest grid no helper would be in the
            // fixture's reach, which is not what this test is about.
            c.social.range_rule = false;
            c.validate().expect("a valid small cell");
            let keep = KeepOut::from_config(&c);
            for step in [
                SequenceStep::Base,
                SequenceStep::Shift,
                SequenceStep::Rotate,
                SequenceStep::Reshape,
                SequenceStep::Rot90,
            ] {
                let s = finish(family_variant(&c, 0, step).0, &c, &keep);
                assert!(all_reachable(&s, &keep), "{w}x{h}x{z} {step:?}");
            }
            let _ = finish(unrelated(&c, 0).0, &c, &keep);
        }
    }

    #[test]
    fn unrelated_structures_are_numbered_after_families() {
        let c = cell();
        let (_, info) = unrelated(&c, 1);
        assert_eq!(info.family, c.scenario.families + 1);
        assert_eq!(info.kind, VariantKind::Unrelated);
    }
}
