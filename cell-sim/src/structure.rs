//! A structure: the obstacles of the work-space as solid voxels, and the feeder
//! slots where parts wait. Obstacles are footprints with a height range; one as high
//! as the grid's z levels reaches the ceiling (a robot must go around it).

/// One feeder slot: a part waits here at floor level (z = 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Slot {
    pub x: u16,
    pub y: u16,
    /// Whether the slot is a pocket: roofed, walled on three sides, open on one.
    pub pocket: bool,
}

/// A ceiling-high wall and its opening, as rasterized.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct Partition {
    pub cells: Vec<(u16, u16)>,
    /// Wall cells free at levels `z_lo..z_hi`.
    pub opening: Vec<(u16, u16)>,
    pub z_lo: u16,
    pub z_hi: u16,
}

/// A roofed pocket: its slot, the side it opens to, the level of its roof.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Roof {
    pub x: u16,
    pub y: u16,
    pub open: crate::layout::Side,
    pub z: u16,
}

/// What a top view does not show, as the sim knows it (for people and tests; no
/// robot is told).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct Features {
    pub partitions: Vec<Partition>,
    pub roofs: Vec<Roof>,
    /// How the parts at the slots go in, when a scenario file says so.
    pub rules: Option<PartRules>,
}

/// What a scenario file fixes of the parts at its slots (index = slot): how each
/// goes in, the place it has in the order, and whether it needs a holder.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct PartRules {
    pub procedures: Vec<cell_shared::frames::Procedure>,
    pub order: Vec<u8>,
    pub holders: Vec<bool>,
}

/// Obstacles as solid voxels: one bit per z level per cell.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Structure {
    pub width: u16,
    pub height: u16,
    pub z_levels: u16,
    /// `solid[y * width + x]` has bit z set when voxel (x, y, z) is solid.
    solid: Vec<u32>,
    pub slots: Vec<Slot>,
    pub features: Features,
}

impl Structure {
    pub fn empty(width: u16, height: u16, z_levels: u16) -> Self {
        assert!(
            z_levels as u32 <= u32::BITS,
            "z levels fit a u32 column (validated in the cell file)"
        );
        Self {
            width,
            height,
            z_levels,
            solid: vec![0; width as usize * height as usize],
            slots: Vec::new(),
            features: Features::default(),
        }
    }

    /// Mask of every z level: a column that reaches the ceiling.
    pub fn full_column(&self) -> u32 {
        if self.z_levels as u32 == u32::BITS {
            u32::MAX
        } else {
            (1u32 << self.z_levels) - 1
        }
    }

    pub fn in_bounds(&self, x: i32, y: i32) -> bool {
        x >= 0 && y >= 0 && x < self.width as i32 && y < self.height as i32
    }

    fn index(&self, x: u16, y: u16) -> usize {
        y as usize * self.width as usize + x as usize
    }

    /// The column mask of cell (x, y).
    pub fn column(&self, x: u16, y: u16) -> u32 {
        self.solid[self.index(x, y)]
    }

    pub fn set_column(&mut self, x: u16, y: u16, mask: u32) {
        let i = self.index(x, y);
        self.solid[i] = mask & self.full_column();
    }

    /// Makes voxels z in `z_min..z_max` of cell (x, y) solid (clipped to the grid).
    pub fn fill(&mut self, x: i32, y: i32, z_min: u16, z_max: u16) {
        if !self.in_bounds(x, y) {
            return;
        }
        let top = z_max.min(self.z_levels);
        let mut mask = 0u32;
        for z in z_min..top {
            mask |= 1 << z;
        }
        let i = self.index(x as u16, y as u16);
        self.solid[i] |= mask;
    }

    pub fn clear(&mut self, x: u16, y: u16) {
        let i = self.index(x, y);
        self.solid[i] = 0;
    }

    pub fn is_solid(&self, x: u16, y: u16, z: u16) -> bool {
        z < self.z_levels && self.column(x, y) & (1 << z) != 0
    }

    /// The top view the global vision system sees: 1 where any voxel of the cell is
    /// solid, row by row.
    pub fn top_view(&self) -> Vec<u8> {
        self.solid.iter().map(|&c| u8::from(c != 0)).collect()
    }

    /// Number of cells with any solid voxel.
    pub fn footprint_cells(&self) -> usize {
        self.solid.iter().filter(|&&c| c != 0).count()
    }

    /// The heights as text, one digit (or `#` for the ceiling) per cell; for logs
    /// and tests.
    pub fn render(&self) -> String {
        let mut out = String::new();
        for y in 0..self.height {
            for x in 0..self.width {
                let c = self.column(x, y);
                let ch = if self.slots.iter().any(|s| s.x == x && s.y == y) {
                    if c != 0 {
                        'p'
                    } else {
                        's'
                    }
                } else if c == 0 {
                    '.'
                } else if c == self.full_column() {
                    '#'
                } else {
                    char::from_digit((u32::BITS - c.leading_zeros()).min(9), 10).unwrap_or('?')
                };
                out.push(ch);
            }
            out.push('\n');
        }
        out
    }
}
