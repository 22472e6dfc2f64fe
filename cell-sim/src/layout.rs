//! A structure described by its elements (blocks, ceiling-high partitions with
//! their openings, and feeder slots, some of them pockets), so that a variant can
//! transform the elements and rasterize them again: shifted, rotated by a small
//! angle (each target cell takes the block cell it comes from, so rotated blocks
//! have no holes), reshaped, or turned by 90°.

use crate::structure::{Features, Partition, Roof, Slot, Structure};
use nalgebra::{Point2, Rotation2, Vector2};
use std::collections::BTreeSet;

/// An obstacle: a footprint, solid from `z_min` up to (not including) `z_max`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Block {
    pub cells: BTreeSet<(i32, i32)>,
    pub z_min: u16,
    pub z_max: u16,
}

/// A side of a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    East,
    South,
    West,
    North,
}

impl Side {
    pub const ALL: [Side; 4] = [Side::East, Side::South, Side::West, Side::North];

    /// Its code on `sim/truth`: its place in [`Side::ALL`].
    pub fn code(self) -> u8 {
        Side::ALL.iter().position(|&s| s == self).unwrap_or(0) as u8
    }

    /// Step towards this side (y grows to the south).
    pub fn step(self) -> (i32, i32) {
        match self {
            Side::East => (1, 0),
            Side::South => (0, 1),
            Side::West => (-1, 0),
            Side::North => (0, -1),
        }
    }

    /// This side turned by `quarter_turns` × 90° (the same sense as [`Transform`]).
    pub fn turned(self, quarter_turns: i32) -> Side {
        let i = Side::ALL.iter().position(|&s| s == self).unwrap_or(0) as i32;
        Side::ALL[(i + quarter_turns).rem_euclid(4) as usize]
    }
}

/// A feeder slot; a pocket is open on `pocket` and walled and roofed elsewhere.
/// An open-world pocket is roofed over the slot only, so its open side shows in the
/// top view; a `roofed` one (the hidden world's) is covered three cells by three,
/// the roof at level `roofed` over a tunnel in from its open side, so the top view
/// shows a square and not which side is open.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SlotSpec {
    pub x: i32,
    pub y: i32,
    pub pocket: Option<Side>,
    pub roofed: Option<u16>,
}

/// A wall to the ceiling with an opening through it: the opening's cells (of the
/// wall) are free at levels `z_lo..z_hi`, the rest of the wall is solid to the top.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PartitionSpec {
    pub cells: BTreeSet<(i32, i32)>,
    pub opening: BTreeSet<(i32, i32)>,
    pub z_lo: u16,
    pub z_hi: u16,
}

/// A structure as elements.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Layout {
    pub blocks: Vec<Block>,
    pub slots: Vec<SlotSpec>,
    /// Kept whatever else the finishing step drops.
    pub partitions: Vec<PartitionSpec>,
    /// The point partitions turn about (the fixture's, whose room they are); the
    /// rest turns about the grid's centre.
    pub partition_center: (f64, f64),
}

/// A rigid transform about the grid's centre: rotate by `angle_deg` plus
/// `quarter_turns` × 90°, then shift by (dx, dy).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Transform {
    pub dx: i32,
    pub dy: i32,
    pub angle_deg: f64,
    pub quarter_turns: i32,
}

impl Transform {
    fn rotation(&self) -> Rotation2<f64> {
        Rotation2::new((self.angle_deg + 90.0 * self.quarter_turns as f64).to_radians())
    }

    fn shift(&self) -> Vector2<f64> {
        Vector2::new(self.dx as f64, self.dy as f64)
    }

    /// Maps a cell centre forward, rounding to the nearest cell.
    fn forward(&self, (x, y): (i32, i32), c: (f64, f64)) -> (i32, i32) {
        let c = Vector2::new(c.0, c.1);
        let p = Point2::new(x as f64, y as f64) - c;
        cell(self.rotation() * p + c + self.shift())
    }

    /// Maps a target cell centre back to the source cell it comes from.
    fn inverse(&self, (x, y): (i32, i32), c: (f64, f64)) -> (i32, i32) {
        let c = Vector2::new(c.0, c.1);
        let p = Point2::new(x as f64, y as f64) - c - self.shift();
        cell(self.rotation().inverse() * p + c)
    }

    /// The side a pocket opens to after the transform (to the nearest quarter turn).
    fn side(&self, side: Side) -> Side {
        let turns = (self.angle_deg / 90.0).round() as i32 + self.quarter_turns;
        side.turned(turns)
    }
}

/// The cell a point lies in (its nearest cell centre).
fn cell(p: Point2<f64>) -> (i32, i32) {
    (p.x.round() as i32, p.y.round() as i32)
}

/// The cells a set of cells covers after `t` about `c`: every target cell that
/// comes from one of them (so a turned set has no holes).
fn moved(cells: &BTreeSet<(i32, i32)>, t: &Transform, c: (f64, f64)) -> BTreeSet<(i32, i32)> {
    // Bounding box of the forward-mapped cells, one cell of slack.
    let mapped: Vec<_> = cells.iter().map(|&p| t.forward(p, c)).collect();
    let (x0, x1) = minmax(mapped.iter().map(|p| p.0));
    let (y0, y1) = minmax(mapped.iter().map(|p| p.1));
    let mut out = BTreeSet::new();
    for y in y0 - 1..=y1 + 1 {
        for x in x0 - 1..=x1 + 1 {
            if cells.contains(&t.inverse((x, y), c)) {
                out.insert((x, y));
            }
        }
    }
    out
}

impl Layout {
    /// The layout moved by `t` about the centre of a `width` × `height` grid (its
    /// partitions about their own centre).
    pub fn transformed(&self, t: &Transform, width: u16, height: u16) -> Layout {
        let c = ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
        let pc = self.partition_center;
        let blocks = self
            .blocks
            .iter()
            .map(|b| Block {
                cells: moved(&b.cells, t, c),
                z_min: b.z_min,
                z_max: b.z_max,
            })
            .filter(|b| !b.cells.is_empty())
            .collect();
        // A partition's opening goes where its cells go: those the moved wall has.
        let partitions = self
            .partitions
            .iter()
            .map(|p| {
                let cells = moved(&p.cells, t, pc);
                let mut opening: BTreeSet<_> =
                    p.opening.iter().map(|&o| t.forward(o, pc)).collect();
                let on_grid = |&(x, y): &(i32, i32)| {
                    x >= 0 && y >= 0 && x < width as i32 && y < height as i32
                };
                opening.retain(|o| cells.contains(o) && on_grid(o));
                if opening.is_empty() {
                    // Turned off the wall's raster or off the grid: the wall cell on
                    // the grid nearest its centre.
                    let at = p.opening.iter().next().map(|&o| t.forward(o, pc));
                    if let Some((ox, oy)) = at {
                        if let Some(&n) = cells
                            .iter()
                            .filter(|c| on_grid(c))
                            .min_by_key(|(x, y)| (x - ox).abs() + (y - oy).abs())
                        {
                            opening.insert(n);
                        }
                    }
                }
                PartitionSpec {
                    cells,
                    opening,
                    z_lo: p.z_lo,
                    z_hi: p.z_hi,
                }
            })
            .collect();
        let slots = self
            .slots
            .iter()
            .map(|s| {
                let (x, y) = t.forward((s.x, s.y), c);
                SlotSpec {
                    x,
                    y,
                    pocket: s.pocket.map(|side| t.side(side)),
                    roofed: s.roofed,
                }
            })
            .collect();
        Layout {
            blocks,
            slots,
            partitions,
            partition_center: (pc.0 + t.dx as f64, pc.1 + t.dy as f64),
        }
    }

    /// Voxels of the layout on a grid: blocks, then partitions (each opening
    /// carved through every wall cell within `widen` cells of it), then slots.
    /// Open-world pockets: three walls to the ceiling and a roof over the slot from
    /// z = 1, so the part is reached only from the open side at floor level. Roofed
    /// pockets: see [`SlotSpec`]. Slots outside the grid are dropped.
    pub fn rasterize(&self, width: u16, height: u16, z_levels: u16) -> Structure {
        self.rasterize_widened(width, height, z_levels, 0)
    }

    /// [`Layout::rasterize`] with every opening carved `widen` cells wider.
    pub fn rasterize_widened(
        &self,
        width: u16,
        height: u16,
        z_levels: u16,
        widen: i32,
    ) -> Structure {
        let mut s = Structure::empty(width, height, z_levels);
        for b in &self.blocks {
            for &(x, y) in &b.cells {
                s.fill(x, y, b.z_min, b.z_max);
            }
        }
        let mut features = Features::default();
        for p in &self.partitions {
            let z_hi = p.z_hi.min(z_levels.saturating_sub(1));
            let mut opening = BTreeSet::new();
            for &(x, y) in &p.cells {
                if !s.in_bounds(x, y) {
                    continue;
                }
                let near = p
                    .opening
                    .iter()
                    .any(|&(ox, oy)| (ox - x).abs().max((oy - y).abs()) <= widen);
                s.fill(x, y, 0, z_levels);
                if near {
                    let (x, y) = (x as u16, y as u16);
                    let carve: u32 = (p.z_lo..z_hi).map(|z| 1u32 << z).sum();
                    s.set_column(x, y, s.column(x, y) & !carve);
                    opening.insert((x, y));
                }
            }
            features.partitions.push(Partition {
                cells: p
                    .cells
                    .iter()
                    .filter(|&&(x, y)| s.in_bounds(x, y))
                    .map(|&(x, y)| (x as u16, y as u16))
                    .collect(),
                opening: opening.into_iter().collect(),
                z_lo: p.z_lo,
                z_hi,
            });
        }
        for slot in &self.slots {
            if !s.in_bounds(slot.x, slot.y) {
                continue;
            }
            s.clear(slot.x as u16, slot.y as u16);
            if let (Some(open), Some(roof)) = (slot.pocket, slot.roofed) {
                let roof = roof.clamp(1, z_levels.saturating_sub(1).max(1));
                features
                    .roofs
                    .push(roofed_pocket(&mut s, slot.x, slot.y, open, roof));
            } else if let Some(open) = slot.pocket {
                for side in Side::ALL {
                    let (dx, dy) = side.step();
                    let (nx, ny) = (slot.x + dx, slot.y + dy);
                    if side == open {
                        if s.in_bounds(nx, ny) {
                            s.clear(nx as u16, ny as u16);
                        }
                    } else {
                        s.fill(nx, ny, 0, z_levels);
                    }
                }
                s.fill(slot.x, slot.y, 1, z_levels);
            }
            s.slots.push(Slot {
                x: slot.x as u16,
                y: slot.y as u16,
                pocket: slot.pocket.is_some(),
            });
        }
        s.features = features;
        s
    }
}

/// Rasterizes a roofed pocket at slot (x, y): the 3×3 cells around it walled to
/// the ceiling but the slot and the tunnel towards `open`, which are roofed from
/// level `roof`; the cell beyond the tunnel is cleared as the way in.
pub fn roofed_pocket(s: &mut Structure, x: i32, y: i32, open: Side, roof: u16) -> Roof {
    let z_levels = s.z_levels;
    let (fx, fy) = open.step();
    for dy in -1..=1 {
        for dx in -1..=1 {
            let (cx, cy) = (x + dx, y + dy);
            if (dx, dy) == (0, 0) || (dx, dy) == (fx, fy) {
                if s.in_bounds(cx, cy) {
                    s.clear(cx as u16, cy as u16);
                }
                s.fill(cx, cy, roof, z_levels);
            } else {
                s.fill(cx, cy, 0, z_levels);
            }
        }
    }
    let (bx, by) = (x + 2 * fx, y + 2 * fy);
    if s.in_bounds(bx, by) {
        s.clear(bx as u16, by as u16);
    }
    Roof {
        x: x as u16,
        y: y as u16,
        open,
        z: roof,
    }
}

fn minmax(values: impl Iterator<Item = i32>) -> (i32, i32) {
    values.fold((i32::MAX, i32::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_roofed_pocket_shows_a_square_and_hides_its_open_side() {
        let l = Layout {
            slots: vec![SlotSpec {
                x: 5,
                y: 5,
                pocket: Some(Side::North),
                roofed: Some(2),
            }],
            ..Default::default()
        };
        let s = l.rasterize(16, 16, 5);
        let top = s.top_view();
        for y in 4..=6 {
            for x in 4..=6 {
                assert_eq!(top[y * 16 + x], 1, "({x},{y}) in the top view");
            }
        }
        assert!(
            !s.is_solid(5, 5, 0) && !s.is_solid(5, 5, 1),
            "under the roof"
        );
        assert!(s.is_solid(5, 5, 2) && s.is_solid(5, 4, 4), "roofed");
        assert!(
            !s.is_solid(5, 4, 0) && !s.is_solid(5, 3, 0),
            "the tunnel in from the north"
        );
        for (x, y) in [(4, 5), (6, 5), (5, 6), (4, 4), (6, 6)] {
            assert_eq!(s.column(x, y), s.full_column(), "wall at ({x},{y})");
        }
        assert_eq!(s.features.roofs.len(), 1);
    }

    #[test]
    fn a_partition_reaches_the_ceiling_but_at_its_opening() {
        let cells: BTreeSet<_> = (0..16).map(|y| (8, y)).collect();
        let l = Layout {
            partitions: vec![PartitionSpec {
                cells,
                opening: [(8, 3)].into(),
                z_lo: 1,
                z_hi: 3,
            }],
            ..Default::default()
        };
        let s = l.rasterize(16, 16, 5);
        assert_eq!(
            s.top_view()[3 * 16 + 8],
            1,
            "the top view shows a solid line"
        );
        assert!(s.is_solid(8, 3, 0) && s.is_solid(8, 3, 3) && s.is_solid(8, 3, 4));
        assert!(!s.is_solid(8, 3, 1) && !s.is_solid(8, 3, 2));
        assert_eq!(s.column(8, 4), s.full_column());
        let wide = l.rasterize_widened(16, 16, 5, 1);
        assert!(!wide.is_solid(8, 4, 1), "widened by a cell");
        assert_eq!(wide.features.partitions[0].opening.len(), 3);
    }

    fn square_block() -> Block {
        let mut cells = BTreeSet::new();
        for y in 10..14 {
            for x in 10..13 {
                cells.insert((x, y));
            }
        }
        Block {
            cells,
            z_min: 0,
            z_max: 3,
        }
    }

    #[test]
    fn shift_moves_every_cell() {
        let l = Layout {
            blocks: vec![square_block()],
            slots: vec![SlotSpec {
                x: 5,
                y: 5,
                pocket: None,
                roofed: None,
            }],
            ..Default::default()
        };
        let t = Transform {
            dx: 2,
            dy: -1,
            ..Default::default()
        };
        let moved = l.transformed(&t, 32, 32);
        let expect: BTreeSet<_> = square_block()
            .cells
            .iter()
            .map(|&(x, y)| (x + 2, y - 1))
            .collect();
        assert_eq!(moved.blocks[0].cells, expect);
        assert_eq!((moved.slots[0].x, moved.slots[0].y), (7, 4));
    }

    #[test]
    fn quarter_turn_keeps_cell_count_and_turns_pockets() {
        let l = Layout {
            blocks: vec![square_block()],
            slots: vec![SlotSpec {
                x: 8,
                y: 8,
                pocket: Some(Side::East),
                roofed: None,
            }],
            ..Default::default()
        };
        let t = Transform {
            quarter_turns: 1,
            ..Default::default()
        };
        let turned = l.transformed(&t, 32, 32);
        assert_eq!(turned.blocks[0].cells.len(), 12);
        assert_eq!(turned.slots[0].pocket, Some(Side::South));
    }

    #[test]
    fn small_rotation_leaves_no_holes() {
        let l = Layout {
            blocks: vec![square_block()],
            ..Default::default()
        };
        let t = Transform {
            angle_deg: 15.0,
            ..Default::default()
        };
        let r = l.transformed(&t, 32, 32);
        let n = r.blocks[0].cells.len() as i32;
        assert!((n - 12).abs() <= 3, "{n} cells after rotating 12");
    }

    #[test]
    fn pocket_is_walled_roofed_and_open_on_one_side() {
        let l = Layout {
            slots: vec![SlotSpec {
                x: 5,
                y: 5,
                pocket: Some(Side::West),
                roofed: None,
            }],
            ..Default::default()
        };
        let s = l.rasterize(16, 16, 4);
        assert!(!s.is_solid(5, 5, 0), "the part's voxel is free");
        assert!(s.is_solid(5, 5, 1) && s.is_solid(5, 5, 3), "roofed");
        assert_eq!(s.column(4, 5), 0, "open to the west");
        for (x, y) in [(6, 5), (5, 4), (5, 6)] {
            assert_eq!(s.column(x, y), s.full_column(), "wall at ({x},{y})");
        }
        assert_eq!(
            s.top_view()[5 * 16 + 5],
            1,
            "the roof shows in the top view"
        );
    }
}
