//! `sim/structure`: the real structure of an episode as solid voxels, for tools
//! (the live view draws it in 3-D). Ground truth like `sim/truth`: no agent may
//! open it. The payload holds one little-endian `u32` column mask a cell, row by
//! row (index `y * width + x`): bit z is set where voxel (x, y, z) is solid.

use super::Header;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// User header of a `sim/structure` sample.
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
#[type_name("cell::StructureHeader")]
#[repr(C)]
pub struct StructureHeader {
    pub header: Header,
    pub episode: u32,
    pub width: u16,
    pub height: u16,
    pub z_levels: u16,
    pub _pad: [u8; 6],
    /// The `map_seq` of the top view of this structure.
    pub map_seq: u64,
}

/// Bytes of one cell's column mask.
pub const COLUMN_BYTES: usize = 4;

/// What is wrong with a received structure.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum StructureFrameError {
    #[error(
        "structure header says {width}x{height} but the payload holds {len} bytes, not 4 a cell"
    )]
    SizeMismatch { width: u16, height: u16, len: usize },
    #[error("structure of {0} z levels: a column holds at most 32")]
    TooTall(u16),
}

impl StructureHeader {
    /// The column masks of `payload`, checked against the header.
    pub fn columns(&self, payload: &[u8]) -> Result<Vec<u32>, StructureFrameError> {
        if self.z_levels as u32 > u32::BITS {
            return Err(StructureFrameError::TooTall(self.z_levels));
        }
        let cells = self.width as usize * self.height as usize;
        if payload.len() != cells * COLUMN_BYTES {
            return Err(StructureFrameError::SizeMismatch {
                width: self.width,
                height: self.height,
                len: payload.len(),
            });
        }
        Ok(payload
            .chunks_exact(COLUMN_BYTES)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }
}

/// The payload of column masks `columns`.
pub fn structure_payload(columns: &[u32]) -> Vec<u8> {
    columns.iter().flat_map(|c| c.to_le_bytes()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_go_and_come_back() {
        let h = StructureHeader {
            width: 2,
            height: 1,
            z_levels: 4,
            ..Default::default()
        };
        let payload = structure_payload(&[0b1011, 0]);
        assert_eq!(payload.len(), 8);
        assert_eq!(h.columns(&payload), Ok(vec![0b1011, 0]));
        assert_eq!(
            h.columns(&payload[..7]),
            Err(StructureFrameError::SizeMismatch {
                width: 2,
                height: 1,
                len: 7
            })
        );
        let tall = StructureHeader { z_levels: 33, ..h };
        assert_eq!(
            tall.columns(&payload),
            Err(StructureFrameError::TooTall(33))
        );
    }
}
