//! `vision/agent`: what a robot recognized in a work-space map. The payload is the
//! shadowed map, quantized to `u8` (0..=255 for 0.0..=1.0), row by row.

use super::Header;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Class value meaning "not recognized".
pub const UNKNOWN_CLASS: i32 = -1;

/// User header of a `vision/agent` sample.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Default,
    ZeroCopySend,
    Serialize,
    Deserialize,
    schemars::JsonSchema,
)]
#[type_name("cell::VisionAgentHeader")]
#[repr(C)]
pub struct VisionAgentHeader {
    pub header: Header,
    /// `map_seq` of the map recognized.
    pub map_seq: u64,
    /// Class in the robot's own network, or [`UNKNOWN_CLASS`].
    pub class: i32,
    /// Similarity T of the map to that class.
    pub similarity: f32,
    /// 1 when the presentation created the class.
    pub new_class: u8,
    pub _pad: [u8; 3],
    pub width: u16,
    pub height: u16,
}
