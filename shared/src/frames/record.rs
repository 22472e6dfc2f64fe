//! `record/taken`: how far the recorder of a lockstep cell has got.

use super::Header;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// The recorder has taken every frame published up to and including the sim's
/// state of sequence number `state_seq` (of tick `header.tick`; its sender is
/// [`RECORDER_SENDER`]). In lockstep a sim told to wait for it does not start
/// the next tick before this comes, so a recording holds every frame by
/// construction.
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
#[type_name("cell::RecordTaken")]
#[repr(C)]
pub struct RecordTaken {
    pub header: Header,
    /// The sim's sequence number of that state.
    pub state_seq: u64,
}

/// Sender id of the recorder (a tool's: it never passes for an agent).
pub const RECORDER_SENDER: u32 = super::TOOL_SENDER_BASE + 0x7FFF_FFF0;
