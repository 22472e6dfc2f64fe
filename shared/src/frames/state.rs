//! `sim/state`: what the sim publishes every tick. Everything any agent may know of
//! the world's state: where robots and parts are and what became of each task —
//! not the obstacles' heights, not how a part goes in, not the insertion order nor
//! which part needs a holder (the fixture's sensor, `fixture/sensor`, and the
//! ground truth, `sim/truth`, are for the fixture and for tools).

use super::Header;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Most robots a cell can hold (fixed frame size).
pub const MAX_ROBOTS: usize = 16;
/// Most tasks in one episode (fixed frame size).
pub const MAX_TASKS: usize = 16;

/// Phase of the sim.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SimPhase {
    /// Waiting for the configured agents to register.
    Waiting = 0,
    /// An episode runs.
    Running = 1,
    /// Every episode is over; the cell idles until it is stopped.
    Finished = 2,
}

impl SimPhase {
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Self::Waiting),
            1 => Some(Self::Running),
            2 => Some(Self::Finished),
            _ => None,
        }
    }
}

/// Status of a task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskStatus {
    /// The part lies somewhere (its slot, or where it was put down).
    Waiting = 0,
    /// A robot holds the part.
    Carried = 1,
    /// The part is in the fixture.
    Inserted = 2,
    /// Still in the feeder: not yet delivered to its slot.
    Queued = 3,
}

impl TaskStatus {
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Self::Waiting),
            1 => Some(Self::Carried),
            2 => Some(Self::Inserted),
            3 => Some(Self::Queued),
            _ => None,
        }
    }
}

/// One robot as the sim sees it.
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
#[type_name("cell::RobotState")]
#[repr(C)]
pub struct RobotState {
    pub id: u32,
    /// 1 when registered.
    pub registered: u8,
    /// Part held, `NO_PART` if none.
    pub holding: u8,
    /// 1 when it held the fixture's part last tick.
    pub holds_fixture: u8,
    pub _pad: u8,
    pub x: u16,
    pub y: u16,
    pub z: u16,
    pub _pad2: u16,
    /// Commands carried out (no-ops excluded).
    pub actions: u32,
    /// Faults (collisions, failed grasps, jams).
    pub faults: u32,
    /// Parts this robot inserted.
    pub tasks_done: u32,
    /// Commands rejected.
    pub rejected: u32,
}

/// One task of the episode: bring part `part` from its slot into the fixture.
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
#[type_name("cell::TaskState")]
#[repr(C)]
pub struct TaskState {
    /// Part number (the task's index in the episode).
    pub part: u8,
    /// A [`TaskStatus`] code.
    pub status: u8,
    /// Quarter turns the part lies turned by from how it arrived (the vision
    /// system sees how it lies; the fixture alone knows how it must be turned).
    pub rot: u8,
    pub _pad0: u8,
    /// Where the part lies (its slot at first); meaningless while carried.
    pub part_x: u16,
    pub part_y: u16,
    pub part_z: u16,
    pub _pad: u16,
    /// Robot that holds or inserted it (0 = none).
    pub by: u32,
}

/// `sim/state`, every tick.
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
#[type_name("cell::SimState")]
#[repr(C)]
pub struct SimState {
    pub header: Header,
    /// A [`SimPhase`] code.
    pub phase: u8,
    /// 1 in lockstep, 0 in real time.
    pub lockstep: u8,
    pub robot_count: u8,
    pub task_count: u8,
    /// Current episode (0-based) and how many the run has.
    pub episode: u32,
    pub episodes_total: u32,
    /// Tick within the episode.
    pub episode_tick: u32,
    pub width: u16,
    pub height: u16,
    pub z_levels: u16,
    /// Where the fixture's insertion point is (x, y; a part goes in from z = 1).
    pub fixture_x: u16,
    pub fixture_y: u16,
    pub _pad0: [u8; 2],
    /// `map_seq` of the current map.
    pub map_seq: u64,
    pub tasks_done_total: u32,
    pub tasks_total: u32,
    pub faults_total: u32,
    /// Commands ignored: unknown sender, other contract version, malformed frame.
    pub frames_ignored: u32,
    /// Collaboration frames and taught plans the agents sent with their commands
    /// of the tick before this one: an agent acts on this state once it has
    /// them all (over a link between hosts they can come after it).
    pub collab_sent: u32,
    pub taught_sent: u32,
    pub robots: [RobotState; MAX_ROBOTS],
    pub tasks: [TaskState; MAX_TASKS],
    /// Digest of the world's state after this tick (see `cell-sim`): equal digests,
    /// equal worlds. Time stamps are not in it.
    pub digest: u64,
}

impl SimState {
    pub fn phase(&self) -> Option<SimPhase> {
        SimPhase::from_code(self.phase)
    }

    pub fn robots(&self) -> &[RobotState] {
        &self.robots[..(self.robot_count as usize).min(MAX_ROBOTS)]
    }

    pub fn tasks(&self) -> &[TaskState] {
        &self.tasks[..(self.task_count as usize).min(MAX_TASKS)]
    }

    pub fn robot(&self, id: u32) -> Option<&RobotState> {
        self.robots().iter().find(|r| r.id == id)
    }
}
