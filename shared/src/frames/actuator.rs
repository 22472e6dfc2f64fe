//! `actuator/cmd` (robot → sim) and `actuator/feedback` (sim → robots).
//!
//! Codes are plain integers on the wire, never Rust enums: a frame from shared memory
//! may hold any bit pattern, and an unknown code must be rejected, not trusted.

use super::Header;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// What a robot asks of its gripper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandKind {
    /// Do nothing this tick (in lockstep, it still counts as this tick's command).
    Noop = 0,
    /// Move the gripper by (dx, dy, dz), exactly one of them ±1.
    Move = 1,
    /// Grasp the part at the gripper's cell.
    Grasp = 2,
    /// Put the held part down at the gripper's cell.
    Release = 3,
    /// Rotate the held part by `arg` quarter turns (1..=3).
    Rotate = 4,
    /// Insert the held part into the fixture below; `arg` = 1 wiggles it in.
    Insert = 5,
    /// Hold the fixture's current part while another robot inserts.
    Hold = 6,
    /// Join the cell (answered with `Registered`).
    Register = 7,
    /// Leave the cell.
    Deregister = 8,
    /// The feeder: bring part `arg` to its pickup slot.
    Deliver = 9,
}

impl CommandKind {
    pub fn from_code(code: u8) -> Option<Self> {
        use CommandKind::*;
        Some(match code {
            0 => Noop,
            1 => Move,
            2 => Grasp,
            3 => Release,
            4 => Rotate,
            5 => Insert,
            6 => Hold,
            7 => Register,
            8 => Deregister,
            9 => Deliver,
            _ => return None,
        })
    }
}

/// `actuator/cmd`: one command of one robot for one tick.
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
#[type_name("cell::ActuatorCmd")]
#[repr(C)]
pub struct ActuatorCmd {
    /// `header.tick` is the tick the command is meant for.
    pub header: Header,
    /// The robot that shall act.
    pub robot: u32,
    /// A [`CommandKind`] code.
    pub kind: u8,
    pub dx: i8,
    pub dy: i8,
    pub dz: i8,
    /// Quarter turns for `Rotate`, wiggle flag for `Insert`.
    pub arg: i8,
    pub _pad: [u8; 3],
    /// The sender's wake-ups while the cell ran, since it started (for
    /// `wakeups_per_tick`: what the loop costs, not what it decides).
    pub wakeups: u32,
    /// Ticks the sender answered since it started.
    pub turns: u32,
    /// Collaboration frames and taught plans the sender sent with this command
    /// (stamped with its tick): across hosts, what a receiver waits for.
    pub collab_sent: u16,
    pub taught_sent: u16,
}

impl ActuatorCmd {
    pub fn new(header: Header, robot: u32, kind: CommandKind) -> Self {
        Self {
            header,
            robot,
            kind: kind as u8,
            ..Default::default()
        }
    }

    pub fn moving(header: Header, robot: u32, d: [i8; 3]) -> Self {
        Self {
            dx: d[0],
            dy: d[1],
            dz: d[2],
            ..Self::new(header, robot, CommandKind::Move)
        }
    }

    pub fn with_arg(mut self, arg: i8) -> Self {
        self.arg = arg;
        self
    }
}

/// What became of a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Done as asked (a move, a no-op, a rotation, a hold).
    Ok = 0,
    /// The move would hit something; `detail` says what ([`CollisionWith`]).
    Collision = 1,
    /// A part is now held.
    Grasped = 2,
    /// Nothing to grasp here, or the hand is full; `detail` says why ([`GraspFailure`]).
    GraspFailed = 3,
    /// The held part was put down.
    Released = 4,
    /// The part is in the fixture.
    Inserted = 5,
    /// The insertion did not go in; `detail` says why ([`JamReason`]).
    Jammed = 6,
    /// The command was not carried out; `detail` says why ([`RejectReason`]).
    Rejected = 7,
    /// The robot joined the cell.
    Registered = 8,
}

impl Outcome {
    pub fn from_code(code: u8) -> Option<Self> {
        use Outcome::*;
        Some(match code {
            0 => Ok,
            1 => Collision,
            2 => Grasped,
            3 => GraspFailed,
            4 => Released,
            5 => Inserted,
            6 => Jammed,
            7 => Rejected,
            8 => Registered,
            _ => return None,
        })
    }

    /// Whether an outcome with `detail` is a fault the robot is to blame for (and
    /// is counted): collisions, failed grasps, misfits. Waiting for one's turn at
    /// the fixture is no fault.
    pub fn is_fault(self, detail: u8) -> bool {
        match self {
            Outcome::Collision | Outcome::GraspFailed => true,
            Outcome::Jammed => matches!(
                JamReason::from_code(detail),
                Some(JamReason::Misfit) | Some(JamReason::NotAtFixture)
            ),
            _ => false,
        }
    }
}

/// `detail` of a [`Outcome::Collision`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CollisionWith {
    Obstacle = 1,
    Bounds = 2,
    /// Another robot; its id is in `other`.
    Robot = 3,
    /// The fixture's body.
    Fixture = 4,
}

/// `detail` of a [`Outcome::GraspFailed`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspFailure {
    NoPart = 1,
    HandFull = 2,
}

/// `detail` of a [`Outcome::Jammed`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JamReason {
    /// The part does not fit as it is held (rotate it, or wiggle it in).
    Misfit = 1,
    /// Another part must go in first.
    OutOfOrder = 2,
    /// This insertion needs a second robot holding.
    NeedsHold = 3,
    /// The gripper is not at the fixture's insertion point, or holds nothing.
    NotAtFixture = 4,
}

/// `detail` of a [`Outcome::Rejected`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RejectReason {
    /// Unknown command code.
    UnknownCommand = 1,
    /// No such robot in this cell.
    UnknownRobot = 2,
    /// An argument out of range (a move other than ±1 on one axis, a bad turn count).
    OutOfRange = 3,
    /// The robot has not registered.
    NotRegistered = 4,
    /// A second command for the same tick.
    Duplicate = 5,
    /// The command names another tick than the current one.
    WrongTick = 6,
    /// The cell is between episodes or finished.
    NotRunning = 7,
    /// A command for another robot than the sender.
    NotOwner = 8,
    /// A rotation with nothing held.
    NothingHeld = 9,
    /// A command this kind of agent cannot give (a robot delivering, a feeder moving).
    WrongAgent = 10,
    /// Nothing to deliver: the part is unknown, delivered already, or its slot is taken.
    NothingToDeliver = 11,
    /// A release where a part lies already: one voxel holds one part.
    PartThere = 12,
    /// A move while the arm is still on its last one (a slow arm: its robot's
    /// `move_ticks` in the cell file). Nothing happened; the move may be sent again.
    ArmBusy = 13,
}

macro_rules! code_enum {
    ($t:ty { $($v:ident = $c:literal),* }) => {
        impl $t {
            pub fn from_code(code: u8) -> Option<Self> {
                match code { $($c => Some(Self::$v),)* _ => None }
            }
        }
    };
}
code_enum!(CollisionWith { Obstacle = 1, Bounds = 2, Robot = 3, Fixture = 4 });
code_enum!(GraspFailure { NoPart = 1, HandFull = 2 });
code_enum!(JamReason { Misfit = 1, OutOfOrder = 2, NeedsHold = 3, NotAtFixture = 4 });
code_enum!(RejectReason {
    UnknownCommand = 1, UnknownRobot = 2, OutOfRange = 3, NotRegistered = 4,
    Duplicate = 5, WrongTick = 6, NotRunning = 7, NotOwner = 8, NothingHeld = 9,
    WrongAgent = 10, NothingToDeliver = 11, PartThere = 12, ArmBusy = 13
});

/// Sentinel for "holds nothing" in [`ActuatorFeedback::holding`].
pub const NO_PART: u8 = u8::MAX;

/// `actuator/feedback`: the answer to one command.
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
#[type_name("cell::ActuatorFeedback")]
#[repr(C)]
pub struct ActuatorFeedback {
    pub header: Header,
    /// The robot the command was for (as the command named it).
    pub robot: u32,
    /// `header.seq` of the command answered.
    pub cmd_seq: u64,
    /// `header.sender` of the command answered.
    pub cmd_sender: u32,
    /// The command's kind code, as received.
    pub cmd_kind: u8,
    /// An [`Outcome`] code.
    pub outcome: u8,
    /// Detail code, by outcome (see the detail enums).
    pub detail: u8,
    /// The part held after the command, [`NO_PART`] if none.
    pub holding: u8,
    /// Another robot involved (collision), or a part (grasped / inserted).
    pub other: u32,
    /// Gripper position after the command.
    pub x: u16,
    pub y: u16,
    pub z: u16,
    pub _pad: [u8; 2],
}

impl ActuatorFeedback {
    pub fn outcome(&self) -> Option<Outcome> {
        Outcome::from_code(self.outcome)
    }

    /// Whether it answers a move a slow arm could not start yet.
    pub fn arm_was_busy(&self) -> bool {
        self.outcome() == Some(Outcome::Rejected)
            && RejectReason::from_code(self.detail) == Some(RejectReason::ArmBusy)
    }
}
