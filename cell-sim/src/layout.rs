//! A structure described by its elements (blocks and feeder slots), so that a
//! variant can transform the elements and rasterize them again: shifted, rotated by
//! a small angle (each target cell takes the block cell it comes from, so rotated
//! blocks have no holes), reshaped, or turned by 90°.

use crate::structure::{Slot, Structure};
use std::collections::BTreeSet;

/// An obstacle: a footprint, solid from `z_min` up to (not including) `z_max`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Block {
    pub cells: BTreeSet<(i32, i32)>,
    pub z_min: u16,
    pub z_max: u16,
}

/// A side of a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    East,
    South,
    West,
    North,
}

impl Side {
    pub const ALL: [Side; 4] = [Side::East, Side::South, Side::West, Side::North];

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

/// A feeder slot; a pocket is open on `open` and walled and roofed elsewhere.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SlotSpec {
    pub x: i32,
    pub y: i32,
    pub pocket: Option<Side>,
}

/// A structure as elements.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    pub blocks: Vec<Block>,
    pub slots: Vec<SlotSpec>,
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
    fn radians(&self) -> f64 {
        (self.angle_deg + 90.0 * self.quarter_turns as f64).to_radians()
    }

    /// Maps a cell centre forward, rounding to the nearest cell.
    fn forward(&self, (x, y): (i32, i32), c: (f64, f64)) -> (i32, i32) {
        let (s, co) = self.radians().sin_cos();
        let (px, py) = (x as f64 - c.0, y as f64 - c.1);
        let rx = co * px - s * py + c.0 + self.dx as f64;
        let ry = s * px + co * py + c.1 + self.dy as f64;
        (rx.round() as i32, ry.round() as i32)
    }

    /// Maps a target cell centre back to the source cell it comes from.
    fn inverse(&self, (x, y): (i32, i32), c: (f64, f64)) -> (i32, i32) {
        let (s, co) = self.radians().sin_cos();
        let (px, py) = (
            x as f64 - c.0 - self.dx as f64,
            y as f64 - c.1 - self.dy as f64,
        );
        let rx = co * px + s * py + c.0;
        let ry = -s * px + co * py + c.1;
        (rx.round() as i32, ry.round() as i32)
    }

    /// The side a pocket opens to after the transform (to the nearest quarter turn).
    fn side(&self, side: Side) -> Side {
        let turns = (self.angle_deg / 90.0).round() as i32 + self.quarter_turns;
        side.turned(turns)
    }
}

impl Layout {
    /// The layout moved by `t` about the centre of a `width` × `height` grid.
    pub fn transformed(&self, t: &Transform, width: u16, height: u16) -> Layout {
        let c = ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
        let blocks = self
            .blocks
            .iter()
            .map(|b| {
                // Bounding box of the forward-mapped cells, one cell of slack.
                let mapped: Vec<_> = b.cells.iter().map(|&p| t.forward(p, c)).collect();
                let (x0, x1) = minmax(mapped.iter().map(|p| p.0));
                let (y0, y1) = minmax(mapped.iter().map(|p| p.1));
                let mut cells = BTreeSet::new();
                for y in y0 - 1..=y1 + 1 {
                    for x in x0 - 1..=x1 + 1 {
                        if b.cells.contains(&t.inverse((x, y), c)) {
                            cells.insert((x, y));
                        }
                    }
                }
                Block {
                    cells,
                    z_min: b.z_min,
                    z_max: b.z_max,
                }
            })
            .filter(|b| !b.cells.is_empty())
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
                }
            })
            .collect();
        Layout { blocks, slots }
    }

    /// Voxels of the layout on a grid. Pockets are stamped last: three walls to the
    /// ceiling and a roof over the slot from z = 1, so the part is reached only from
    /// the open side at floor level. Slots outside the grid are dropped.
    pub fn rasterize(&self, width: u16, height: u16, z_levels: u16) -> Structure {
        let mut s = Structure::empty(width, height, z_levels);
        for b in &self.blocks {
            for &(x, y) in &b.cells {
                s.fill(x, y, b.z_min, b.z_max);
            }
        }
        for slot in &self.slots {
            if !s.in_bounds(slot.x, slot.y) {
                continue;
            }
            s.clear(slot.x as u16, slot.y as u16);
            if let Some(open) = slot.pocket {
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
        s
    }
}

fn minmax(values: impl Iterator<Item = i32>) -> (i32, i32) {
    values.fold((i32::MAX, i32::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

#[cfg(test)]
mod tests {
    use super::*;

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
            }],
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
            }],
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
            slots: vec![],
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
            blocks: vec![],
            slots: vec![SlotSpec {
                x: 5,
                y: 5,
                pocket: Some(Side::West),
            }],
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
