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
    /// A helper's offer to hold, answering a request for help (its value: the way
    /// to the fixture).
    OfferHelp = 14,
    /// An opponent's cheaper plan for a task it lost (distributed criticism).
    Criticize = 15,
}

impl CollabKind {
    pub const ALL: [CollabKind; 15] = {
        use CollabKind::*;
        [
            CallForProposals,
            Propose,
            Refuse,
            Accept,
            Reject,
            InformDone,
            Failure,
            RequestHelp,
            Excite,
            Inhibit,
            ShareExperience,
            Evaluation,
            Heartbeat,
            OfferHelp,
            Criticize,
        ]
    };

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
            14 => OfferHelp,
            15 => Criticize,
            _ => return None,
        })
    }
}

/// A [`Collab`] flag: the frame is heard over any range. The fixture marks so a
/// call for a holder that went unanswered in its reach, and what it says to
/// those who answer it; they mark their answers so too.
pub const CELL_WIDE: u8 = 1;

/// `collab`: one message from one agent to one agent, a group or all.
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
#[type_name("cell::Collab")]
#[repr(C)]
pub struct Collab {
    pub header: Header,
    /// A [`CollabKind`] code.
    pub kind: u8,
    /// [`CELL_WIDE`], or 0.
    pub flags: u8,
    pub _pad: [u8; 2],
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

/// Task value when a message is about no task.
pub const NO_TASK: u32 = u32::MAX;

/// The task id of part `part` of episode `episode` (unique in a run).
pub fn task_id(episode: u32, part: u8) -> u32 {
    (episode << 8) | part as u32
}

/// Episode and part of a task id.
pub fn task_parts(task: u32) -> (u32, u8) {
    (task >> 8, (task & 0xFF) as u8)
}

/// Payload byte 0 of a `reject`: an earlier accept is withdrawn (an award taken
/// back by the leader, a hold called off by the fixture).
pub(super) const REJECT_CANCEL: u8 = 2;
/// Heartbeat payload byte: 1 when the sender has no plan for its current map.
pub(super) const HEARTBEAT_LACKS: usize = 5;

/// What a `request_help` asks for (payload byte 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HelpKind {
    /// Hold the part in the fixture while the carrier inserts.
    Hold = 1,
    /// Take the part away (it is not the fixture's next).
    Remove = 4,
    /// Insert it this way (payload bytes 1–3: turns, approach, motion).
    Insert = 5,
}

impl HelpKind {
    pub fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            1 => HelpKind::Hold,
            4 => HelpKind::Remove,
            5 => HelpKind::Insert,
            _ => return None,
        })
    }
}

/// Which drive an `excite` or `inhibit` is for (payload byte 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Drive {
    /// To help others (answer calls and requests).
    Help = 1,
    /// To persist with the current action (low: stop it).
    Persist = 2,
}

impl Drive {
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            1 => Some(Drive::Help),
            2 => Some(Drive::Persist),
            _ => None,
        }
    }
}

/// What an `evaluation` tells (payload byte 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The experience used was good: keep it.
    Reinforce = 1,
    /// It was bad: penalize it.
    Penalize = 2,
    /// Neither.
    Neutral = 3,
}

impl Verdict {
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            1 => Some(Verdict::Reinforce),
            2 => Some(Verdict::Penalize),
            3 => Some(Verdict::Neutral),
            _ => None,
        }
    }
}

impl Collab {
    pub fn new(header: Header, kind: CollabKind, to: u32, task: u32) -> Self {
        Self {
            header,
            kind: kind as u8,
            to,
            task,
            ..Default::default()
        }
    }

    pub fn kind(&self) -> Option<CollabKind> {
        CollabKind::from_code(self.kind)
    }
}
