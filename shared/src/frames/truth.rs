//! `sim/truth`: ground truth of an episode, for tools and the recorder. No agent
//! reads it.

use super::{Header, MAX_TASKS};
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// How an episode's structure relates to its family's base.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VariantKind {
    /// The family's base structure.
    Base = 0,
    /// The base shifted by 1–3 cells.
    Shift = 1,
    /// The base rotated by a small angle (5–20°), rasterized.
    Rotate = 2,
    /// The base with a few cells added or removed.
    Reshape = 3,
    /// The base rotated by 90° (the hard case).
    Rot90 = 4,
    /// A structure of no family.
    Unrelated = 5,
    /// A structure loaded from a scenario file.
    File = 6,
}

impl VariantKind {
    pub fn from_code(code: u8) -> Option<Self> {
        use VariantKind::*;
        Some(match code {
            0 => Base,
            1 => Shift,
            2 => Rotate,
            3 => Reshape,
            4 => Rot90,
            5 => Unrelated,
            6 => File,
            _ => return None,
        })
    }
}

/// `sim/truth`, once per episode.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    ZeroCopySend,
    Serialize,
    Deserialize,
    schemars::JsonSchema,
)]
#[type_name("cell::SimTruth")]
#[repr(C)]
pub struct SimTruth {
    pub header: Header,
    pub episode: u32,
    /// Family number (unrelated structures get their own).
    pub family: u32,
    /// A [`VariantKind`] code.
    pub variant: u8,
    pub task_count: u8,
    /// Shift of a `Shift` variant, in cells.
    pub shift_x: i8,
    pub shift_y: i8,
    /// Angle of a `Rotate` or `Rot90` variant, degrees.
    pub angle_deg: i16,
    /// Cells changed by a `Reshape` variant.
    pub reshaped_cells: u16,
    pub map_seq: u64,
    /// Least number of actions for each task on the real obstacles: to the part,
    /// grasp, carry to the fixture (in from a side the part takes), turn, insert.
    /// From the nearest robot home when the episode starts; once a task is done,
    /// from where the robot that did it was when its part became available (the
    /// sim publishes the truth again).
    pub optimal_actions: [u32; MAX_TASKS],
    /// What a top view does not show, for pictures: the openings of the walls
    /// that reach the ceiling, and the roofed pockets.
    pub opening_count: u8,
    pub roof_count: u8,
    pub _pad: [u8; 2],
    pub openings: [TruthOpening; MAX_OPENINGS],
    pub roofs: [TruthRoof; MAX_TASKS],
}

/// Openings `sim/truth` can name.
pub const MAX_OPENINGS: usize = 8;

/// One cell of a wall's opening: free at levels `z_lo..z_hi`.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    ZeroCopySend,
    Serialize,
    Deserialize,
    schemars::JsonSchema,
)]
#[type_name("cell::TruthOpening")]
#[repr(C)]
pub struct TruthOpening {
    pub x: u16,
    pub y: u16,
    pub z_lo: u16,
    pub z_hi: u16,
}

/// A roofed pocket: its slot, the side it opens to (0 east, 1 south, 2 west,
/// 3 north), the level of its roof.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    ZeroCopySend,
    Serialize,
    Deserialize,
    schemars::JsonSchema,
)]
#[type_name("cell::TruthRoof")]
#[repr(C)]
pub struct TruthRoof {
    pub x: u16,
    pub y: u16,
    pub open: u8,
    pub _pad: u8,
    pub z: u16,
}

impl SimTruth {
    pub fn openings(&self) -> &[TruthOpening] {
        &self.openings[..(self.opening_count as usize).min(MAX_OPENINGS)]
    }

    pub fn roofs(&self) -> &[TruthRoof] {
        &self.roofs[..(self.roof_count as usize).min(MAX_TASKS)]
    }
}
