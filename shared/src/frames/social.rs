//! `agent/social`: what an agent's social layer is doing, for a person to watch —
//! roles, the leader it follows, its task, its motivation, what it sent, received
//! and dropped (by reason).

use super::Header;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Why a received collaboration frame was dropped (index into `dropped`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DropReason {
    /// An unknown kind or a field out of its range.
    Malformed = 0,
    /// Another contract version.
    ContractVersion = 1,
    /// A sender that is not an agent of the cell.
    UnknownSender = 2,
    /// The sender's roles do not allow this kind or addressing.
    NotAllowed = 3,
    /// Farther than the sender's or the receiver's range.
    OutOfRange = 4,
    /// An award or call from an agent that is not the leader.
    NotLeader = 5,
}

impl DropReason {
    pub const ALL: [DropReason; 6] = [
        DropReason::Malformed,
        DropReason::ContractVersion,
        DropReason::UnknownSender,
        DropReason::NotAllowed,
        DropReason::OutOfRange,
        DropReason::NotLeader,
    ];

    pub fn name(self) -> &'static str {
        match self {
            DropReason::Malformed => "malformed",
            DropReason::ContractVersion => "contract_version",
            DropReason::UnknownSender => "unknown_sender",
            DropReason::NotAllowed => "not_allowed",
            DropReason::OutOfRange => "out_of_range",
            DropReason::NotLeader => "not_leader",
        }
    }
}

/// Slots in [`SocialState::dropped`].
pub const DROP_REASONS: usize = 8;

/// `agent/social`: one agent's social state, every heartbeat and on change.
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
#[type_name("cell::SocialState")]
#[repr(C)]
pub struct SocialState {
    pub header: Header,
    /// Role bits (see `Role::bit`).
    pub roles: u8,
    /// 1 when this agent leads now.
    pub leading: u8,
    /// 1 when sent while no episode runs (a repeat on the agent's own clock).
    pub idle: u8,
    pub _pad: u8,
    /// The leader this agent follows (0: none known).
    pub leader: u32,
    /// The task it works on (`NO_TASK` if none).
    pub task: u32,
    /// Tasks awarded to it and not yet done.
    pub load: u32,
    /// Motivation: drive to help others, drive to persist with its action (0..=1).
    pub help: f32,
    pub persist: f32,
    /// The arbitration's latest score of this agent (leader's evaluations).
    pub score: f32,
    pub sent: u32,
    pub received: u32,
    /// Messages its own rules kept it from sending.
    pub suppressed: u32,
    /// Received frames dropped, by [`DropReason`].
    pub dropped: [u32; DROP_REASONS],
    /// Help given (requests answered and carried out) and received.
    pub helped: u32,
    pub was_helped: u32,
    /// Plans taught to others and learnt from others.
    pub taught: u32,
    pub learnt: u32,
    /// Tasks announced, awarded and announced again (as leader).
    pub announced: u32,
    pub awarded: u32,
    pub reannounced: u32,
    /// Frames received and acted on, by sender id (ids from [`HEARD_SLOTS`] on
    /// in slot 0, which no agent has).
    pub heard: [u32; HEARD_SLOTS],
    /// Distributed criticism, as an opponent: alternatives proposed, those the
    /// leader accepted, and the actions they were expected to save against the
    /// awards they replaced (the winning price less the alternative's).
    pub criticized: u32,
    pub criticism_won: u32,
    pub criticism_saved: f32,
    /// Arbitration, as the one judged: the leader's verdicts filed on a plan, and
    /// of the last one its task, the class it was filed under (that of the task's
    /// own map) and the class of the map in view when it was filed (they differ
    /// when the verdict came after the robot moved on); all mean nothing while
    /// `judged` is 0.
    pub judged: u32,
    pub judged_task: u32,
    pub judged_class: i32,
    pub judged_in_view: i32,
    /// The class of the map this agent works on now, its experience's
    /// ([`NO_CLASS`](super::NO_CLASS) for none, and for agents that keep none).
    pub class: i32,
    /// Times its recognition was trained again over the maps it met (the
    /// initiation), each filing its experience, and verdicts still to come,
    /// under the new classes.
    pub retrained: u32,
    /// Calls for proposals and requests for help it refused for want of
    /// motivation (its drive to help below `help_below`; a call called again is
    /// counted again), and inhibitions of its drive to help it received (the
    /// leader's of an overloaded robot, the fixture's calming ones).
    pub unwilling: u32,
    pub help_inhibited: u32,
}

/// Slots in [`SocialState::heard`].
pub const HEARD_SLOTS: usize = 32;

/// The slot of sender `id` in [`SocialState::heard`].
pub fn heard_slot(id: u32) -> usize {
    if (id as usize) < HEARD_SLOTS {
        id as usize
    } else {
        0
    }
}

impl SocialState {
    /// The state of an agent with `roles` before it did anything.
    pub fn new(roles: u8) -> Self {
        Self {
            roles,
            task: super::NO_TASK,
            class: super::NO_CLASS,
            ..Default::default()
        }
    }

    pub fn dropped_total(&self) -> u32 {
        self.dropped.iter().sum()
    }

    /// Frames heard, by sender id (the senders it heard anything from).
    pub fn heard_by_sender(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        (1..HEARD_SLOTS)
            .filter(|&i| self.heard[i] > 0)
            .map(|i| (i as u32, self.heard[i]))
    }
}
