//! The header every frame of the cell carries.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Version of the frame contract. A process that meets another version says so and
/// ignores the frame: layouts of two versions are not guaranteed to agree.
/// (5: a `collab/experience` payload carries the voxels the top view hides, and
/// may carry no path; 6: a command carries its sender's wake-ups and turns; 8: a
/// collaboration frame may be marked cell-wide; 9: a command says how many
/// collaboration frames and plans its sender sent with it, and a state how many
/// of them the tick before it carried; 10: `agent/social` shows where verdicts
/// land, the class of the map worked on and the retrainings of recognition; 11:
/// it counts refusals for want of motivation and inhibitions of the drive to
/// help; 12: a move may be refused as `ArmBusy`, and `InformDone` carries the
/// ticks the doer's arm kept it waiting.)
pub const CONTRACT_VERSION: u32 = 12;

/// Sender id of the sim. Agents use their configured id (1..); tools use ids from
/// [`TOOL_SENDER_BASE`] on, so they never pass for an agent.
pub const SIM_SENDER: u32 = 0;
/// First sender id reserved for tools (inspectors, benches, fault fixtures).
pub const TOOL_SENDER_BASE: u32 = 0x8000_0000;

/// Common header: who sent the frame, in what order, at which sim tick and when.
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
#[type_name("cell::Header")]
#[repr(C)]
pub struct Header {
    pub contract_version: u32,
    /// Sender id (see [`SIM_SENDER`]).
    pub sender: u32,
    /// Sequence number per publisher, from 0, no gaps.
    pub seq: u64,
    /// Sim tick the frame refers to.
    pub tick: u64,
    /// Monotonic clock (CLOCK_MONOTONIC, ns) when the frame was written.
    pub stamp_ns: u64,
}

impl Header {
    pub fn new(sender: u32, seq: u64, tick: u64, stamp_ns: u64) -> Self {
        Self {
            contract_version: CONTRACT_VERSION,
            sender,
            seq,
            tick,
            stamp_ns,
        }
    }

    /// Whether this header speaks our contract version.
    pub fn is_current(&self) -> bool {
        self.contract_version == CONTRACT_VERSION
    }
}

/// Hands out headers for one publisher: the sequence counts up without gaps.
#[derive(Debug, Clone)]
pub struct HeaderStamper {
    sender: u32,
    next_seq: u64,
}

impl HeaderStamper {
    pub fn new(sender: u32) -> Self {
        Self {
            sender,
            next_seq: 0,
        }
    }

    /// The header of the next frame, stamped with `clock`'s current time.
    pub fn next(&mut self, tick: u64, clock: &dyn crate::clock::Clock) -> Header {
        let header = Header::new(self.sender, self.next_seq, tick, clock.now_ns());
        self.next_seq += 1;
        header
    }

    pub fn sender(&self) -> u32 {
        self.sender
    }
}
