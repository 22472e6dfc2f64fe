//! `fixture/sensor`: what only the fixture agent senses, and what its role knows.
//! What sits at its insertion point (and in which hand), the last jam and how it
//! felt (blocked, tilted, stuck, out of order, unheld) with the attempt that
//! jammed, and — the coordinator's knowledge — the order parts go in and which
//! need a holder. Not how a part goes in: the fixture learns that, like a robot.

use super::{Header, MAX_TASKS, NO_PART};
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// One attempt at the insertion point: the part's quarter turns from how it
/// arrived, the side it was brought in from, the motion ([`super::Approach`],
/// [`super::Motion`] codes).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Default,
    ZeroCopySend,
    Serialize,
    Deserialize,
    schemars::JsonSchema,
)]
#[type_name("cell::Attempt")]
#[repr(C)]
pub struct Attempt {
    pub turns: u8,
    pub approach: u8,
    pub motion: u8,
    pub _pad: u8,
}

/// `fixture/sensor`, every tick, just before `sim/state`.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend, Serialize, Deserialize, schemars::JsonSchema,
)]
#[type_name("cell::FixtureSensor")]
#[repr(C)]
pub struct FixtureSensor {
    pub header: Header,
    pub episode: u32,
    /// The robot holding a part at the insertion point (0: none) and the part.
    pub carrier: u32,
    pub part: u8,
    /// The part the fixture takes next (`NO_PART`: all are in).
    pub next_part: u8,
    pub task_count: u8,
    /// The last jam of the episode: a [`super::JamKind`] code (0: none yet), its
    /// part and robot, the attempt, and the tick whose commands jammed it.
    pub jam: u8,
    pub jam_part: u8,
    pub _pad: [u8; 3],
    pub jam_robot: u32,
    pub attempt: Attempt,
    pub jam_tick: u64,
    /// The last part that went in (`NO_PART`: none yet this episode), how, and when.
    pub inserted: u8,
    pub _pad2: [u8; 3],
    pub inserted_attempt: Attempt,
    pub inserted_tick: u64,
    /// The coordinator's knowledge: each part's place in the order, and 1 where a
    /// part needs a second robot holding.
    pub order: [u8; MAX_TASKS],
    pub needs_hold: [u8; MAX_TASKS],
}

impl Default for FixtureSensor {
    fn default() -> Self {
        Self {
            header: Header::default(),
            episode: 0,
            carrier: 0,
            part: NO_PART,
            next_part: NO_PART,
            task_count: 0,
            jam: 0,
            jam_part: NO_PART,
            _pad: [0; 3],
            jam_robot: 0,
            attempt: Attempt::default(),
            jam_tick: 0,
            inserted: NO_PART,
            _pad2: [0; 3],
            inserted_attempt: Attempt::default(),
            inserted_tick: 0,
            order: [0; MAX_TASKS],
            needs_hold: [0; MAX_TASKS],
        }
    }
}

impl FixtureSensor {
    /// Whether part `p` needs a holder.
    pub fn needs_hold(&self, p: u8) -> bool {
        (p as usize) < MAX_TASKS && p < self.task_count && self.needs_hold[p as usize] == 1
    }
}
