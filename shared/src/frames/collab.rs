//! `collab`: collaboration frames between agents, and `collab/experience`: a learned
//! plan sent from one agent to others.

use super::Header;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Addressee meaning "every agent".
pub const BROADCAST: u32 = 0;
/// Bytes of free payload in a [`Collab`] frame.
pub const COLLAB_PAYLOAD: usize = 32;

/// The kind of a collaboration message (FIPA-style performatives plus the cell's own).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CollabKind {
    CallForProposals = 1,
    Propose = 2,
    Refuse = 3,
    Accept = 4,
    Reject = 5,
    InformDone = 6,
    Failure = 7,
    RequestHelp = 8,
    Excite = 9,
    Inhibit = 10,
    ShareExperience = 11,
    Evaluation = 12,
    Heartbeat = 13,
}

impl CollabKind {
    pub fn from_code(code: u8) -> Option<Self> {
        use CollabKind::*;
        Some(match code {
            1 => CallForProposals,
            2 => Propose,
            3 => Refuse,
            4 => Accept,
            5 => Reject,
            6 => InformDone,
            7 => Failure,
            8 => RequestHelp,
            9 => Excite,
            10 => Inhibit,
            11 => ShareExperience,
            12 => Evaluation,
            13 => Heartbeat,
            _ => return None,
        })
    }
}

/// `collab`: one message from one agent to one agent, a group or all.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("cell::Collab")]
#[repr(C)]
pub struct Collab {
    pub header: Header,
    /// A [`CollabKind`] code.
    pub kind: u8,
    pub _pad: [u8; 3],
    /// Addressee: an agent id, or [`BROADCAST`].
    pub to: u32,
    /// Group the message is for (0 = none).
    pub group: u32,
    /// Task the message is about.
    pub task: u32,
    /// A number whose meaning depends on the kind (a bid's cost, a motivation change,
    /// a score).
    pub value: f32,
    /// Sender's position on the grid when it sent (for range rules).
    pub x: u16,
    pub y: u16,
    pub payload: [u8; COLLAB_PAYLOAD],
}

/// User header of a `collab/experience` sample. The payload is `prototype_len` bytes
/// of the class prototype (the map the plan was learned on, one byte a cell) followed
/// by the encoded plan.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("cell::ExperienceHeader")]
#[repr(C)]
pub struct ExperienceHeader {
    pub header: Header,
    /// Addressee: an agent id, or [`BROADCAST`].
    pub to: u32,
    pub width: u16,
    pub height: u16,
    pub prototype_len: u32,
    pub plan_len: u32,
    /// Cost of the plan (actions) and how often it worked and failed.
    pub cost: u32,
    pub successes: u32,
    pub failures: u32,
    pub _pad: u32,
}
