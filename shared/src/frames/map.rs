//! `vision/map`: the top-view occupancy grid the global vision system sees.
//! The payload is a `[u8]` slice of `width * height` cells, row by row
//! (index `y * width + x`), 1 = obstacle, 0 = free. Heights are not in it.

use super::Header;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Largest side of a map.
pub const MAX_MAP_SIDE: usize = 1024;
/// Largest map payload in bytes.
pub const MAX_MAP_CELLS: usize = MAX_MAP_SIDE * MAX_MAP_SIDE;

/// User header of a `vision/map` sample.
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
#[type_name("cell::MapHeader")]
#[repr(C)]
pub struct MapHeader {
    pub header: Header,
    /// Episode the map belongs to.
    pub episode: u32,
    pub width: u16,
    pub height: u16,
    /// Counts maps of this sim: a new structure gets a new number.
    pub map_seq: u64,
}

/// What is wrong with a received map.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum MapFrameError {
    /// The header's size disagrees with the slice's length.
    #[error("map header says {width}x{height} but the payload holds {len} cells")]
    SizeMismatch { width: u16, height: u16, len: usize },
    /// A side is zero or larger than [`MAX_MAP_SIDE`].
    #[error("map side {width}x{height} is outside 1..={MAX_MAP_SIDE}")]
    BadSide { width: u16, height: u16 },
    /// A cell is neither 0 nor 1.
    #[error("map cell {index} holds {value}, expected 0 or 1")]
    BadCell { index: usize, value: u8 },
}

impl MapHeader {
    /// Checks that `cells` is a well-formed payload for this header.
    pub fn validate(&self, cells: &[u8]) -> Result<(), MapFrameError> {
        let (w, h) = (self.width as usize, self.height as usize);
        if w == 0 || h == 0 || w > MAX_MAP_SIDE || h > MAX_MAP_SIDE {
            return Err(MapFrameError::BadSide {
                width: self.width,
                height: self.height,
            });
        }
        if w * h != cells.len() {
            return Err(MapFrameError::SizeMismatch {
                width: self.width,
                height: self.height,
                len: cells.len(),
            });
        }
        if let Some(index) = cells.iter().position(|&c| c > 1) {
            return Err(MapFrameError::BadCell {
                index,
                value: cells[index],
            });
        }
        Ok(())
    }
}
