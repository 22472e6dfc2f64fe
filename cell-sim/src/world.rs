//! The world of one episode: the structure, the fixture, the robots' grippers and
//! the parts. Pure state; the rules that change it are in `actuator`.

use crate::optimal::{FreeSpace, Voxel};
use crate::requirement::Requirement;
use crate::structure::Structure;
use cell_shared::frames::{
    Approach, Attempt, FixtureSensor, JamKind, RobotState, SimState, TaskState, TaskStatus,
    MAX_ROBOTS, MAX_TASKS, NO_PART,
};

/// A robot's gripper and its counters.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Robot {
    pub id: u32,
    pub home: (u16, u16),
    pub pos: Voxel,
    /// Index of the part held.
    pub holding: Option<usize>,
    pub registered: bool,
    /// The robot's last command was a hold at the fixture.
    pub holding_fixture: bool,
    pub actions: u32,
    pub faults: u32,
    pub tasks_done: u32,
    pub rejected: u32,
    /// The side its last move came into its voxel from (what an insertion there
    /// was brought in from).
    pub came: Option<Approach>,
    /// Ticks a move of its arm takes (the cell file's `move_ticks`, 1 at most
    /// cells).
    pub move_ticks: u16,
    /// Ticks until its arm may move again (0: now).
    pub arm_busy: u16,
}

/// A part and what the fixture wants of it.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Part {
    /// Where it lies; `None` while carried.
    pub pos: Option<Voxel>,
    /// Quarter turns it has been rotated by.
    pub rot: u8,
    /// How it goes into the fixture.
    pub need: Requirement,
    /// Needs a second robot holding (when two-robot insertions are on).
    pub needs_hold: bool,
    /// Place in the fixture's insertion order.
    pub order: u8,
    pub inserted: bool,
    /// Robot carrying it or that inserted it (0 = none).
    pub by: u32,
    /// Still in the feeder (`pos` is the slot it will be delivered to).
    pub queued: bool,
}

/// An insertion that jammed, as the fixture felt it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Jam {
    pub robot: u32,
    pub part: usize,
    pub kind: JamKind,
    pub attempt: Attempt,
}

/// One episode's world.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct World {
    pub structure: Structure,
    pub fixture: (u16, u16),
    /// Sorted by id: commands of one tick are applied in this order.
    pub robots: Vec<Robot>,
    pub parts: Vec<Part>,
    /// Order place of the next part the fixture takes.
    pub next_order: u8,
    /// The last insertion that jammed this tick.
    pub jam: Option<Jam>,
    /// The last jam of the episode, for the fixture's sensor, and the tick whose
    /// commands jammed it (set by the sim, which keeps time).
    pub last_jam: Option<(Jam, u64)>,
    /// The part that went in this tick and how; the last of the episode and its tick.
    pub inserted: Option<(usize, Attempt)>,
    pub last_inserted: Option<(usize, Attempt, u64)>,
}

impl World {
    pub fn free_space(&self) -> FreeSpace<'_> {
        FreeSpace {
            structure: &self.structure,
            fixture: self.fixture,
        }
    }

    pub fn robot_index(&self, id: u32) -> Option<usize> {
        self.robots.iter().position(|r| r.id == id)
    }

    /// The voxel a part goes in from: right above the fixture.
    pub fn insertion_point(&self) -> Voxel {
        (self.fixture.0, self.fixture.1, 1)
    }

    pub fn all_inserted(&self) -> bool {
        self.parts.iter().all(|p| p.inserted)
    }

    pub fn tasks_done(&self) -> u32 {
        self.parts.iter().filter(|p| p.inserted).count() as u32
    }

    /// Puts every gripper back at its home, at the top level, hands empty.
    pub fn reset_robots(&mut self) {
        let top = self.structure.z_levels - 1;
        for r in &mut self.robots {
            r.pos = (r.home.0, r.home.1, top);
            r.holding = None;
            r.holding_fixture = false;
            r.arm_busy = 0;
        }
    }

    /// A tick has passed for every arm still on its way.
    pub fn arms_move_on(&mut self) {
        for r in &mut self.robots {
            r.arm_busy = r.arm_busy.saturating_sub(1);
        }
    }

    /// Digest of everything that can change (FNV-1a): equal digests, equal worlds.
    pub fn digest(&self, tick: u64) -> u64 {
        let mut h = Fnv::new();
        h.u64(tick);
        h.u64(self.next_order as u64);
        for r in &self.robots {
            h.u64(r.id as u64);
            h.u64(r.pos.0 as u64 | (r.pos.1 as u64) << 16 | (r.pos.2 as u64) << 32);
            h.u64(r.holding.map_or(u64::MAX, |p| p as u64));
            h.u64(r.registered as u64 | (r.holding_fixture as u64) << 1);
            h.u64(r.actions as u64 | (r.faults as u64) << 32);
            // Rejections are left out: they count what was sent, not what the world is.
            h.u64(r.tasks_done as u64);
            if r.move_ticks > 1 {
                // Only a slow arm has this state (other cells keep their digests).
                h.u64(r.arm_busy as u64);
            }
        }
        for p in &self.parts {
            let pos = p.pos.map_or(u64::MAX, |v| {
                v.0 as u64 | (v.1 as u64) << 16 | (v.2 as u64) << 32
            });
            h.u64(pos);
            h.u64(
                p.rot as u64
                    | (p.inserted as u64) << 8
                    | (p.queued as u64) << 9
                    | (p.by as u64) << 16,
            );
        }
        h.finish()
    }

    /// Whether a robot stands at `v` (a robot that left the cell is parked out of
    /// the way: its arm no longer occupies the grid).
    pub fn robot_at(&self, v: Voxel) -> Option<&Robot> {
        self.robots.iter().find(|o| o.registered && o.pos == v)
    }

    /// The fixture's sensor of episode `episode`: what a carrier holds at the
    /// insertion point, the last jam with the attempt that jammed, and the order
    /// and holders the fixture's role knows.
    pub fn sensor(&self, episode: u32) -> FixtureSensor {
        let mut s = FixtureSensor {
            episode,
            task_count: self.parts.len().min(MAX_TASKS) as u8,
            ..Default::default()
        };
        let at = self.insertion_point();
        if let Some(r) = self
            .robots
            .iter()
            .find(|r| r.registered && r.pos == at && r.holding.is_some())
        {
            s.carrier = r.id;
            s.part = r.holding.map_or(NO_PART, |p| p as u8);
        }
        s.next_part = self
            .parts
            .iter()
            .position(|p| !p.inserted && p.order == self.next_order)
            .map_or(NO_PART, |p| p as u8);
        for (i, p) in self.parts.iter().take(MAX_TASKS).enumerate() {
            s.order[i] = p.order;
            s.needs_hold[i] = p.needs_hold as u8;
        }
        if let Some((jam, tick)) = self.last_jam {
            s.jam = jam.kind as u8;
            s.jam_part = jam.part as u8;
            s.jam_robot = jam.robot;
            s.attempt = jam.attempt;
            s.jam_tick = tick;
        }
        if let Some((part, attempt, tick)) = self.last_inserted {
            s.inserted = part as u8;
            s.inserted_attempt = attempt;
            s.inserted_tick = tick;
        }
        s
    }

    /// Fills the world part of a `sim/state` frame.
    pub fn fill_state(&self, state: &mut SimState) {
        state.width = self.structure.width;
        state.height = self.structure.height;
        state.z_levels = self.structure.z_levels;
        state.fixture_x = self.fixture.0;
        state.fixture_y = self.fixture.1;
        state.robot_count = self.robots.len().min(MAX_ROBOTS) as u8;
        for (slot, r) in state.robots.iter_mut().zip(&self.robots) {
            *slot = RobotState {
                id: r.id,
                registered: r.registered as u8,
                holding: r.holding.map_or(NO_PART, |p| p as u8),
                holds_fixture: r.holding_fixture as u8,
                x: r.pos.0,
                y: r.pos.1,
                z: r.pos.2,
                actions: r.actions,
                faults: r.faults,
                tasks_done: r.tasks_done,
                rejected: r.rejected,
                ..Default::default()
            };
        }
        state.task_count = self.parts.len().min(MAX_TASKS) as u8;
        for (i, (slot, p)) in state.tasks.iter_mut().zip(&self.parts).enumerate() {
            let status = if p.inserted {
                TaskStatus::Inserted
            } else if p.queued {
                TaskStatus::Queued
            } else if p.pos.is_none() {
                TaskStatus::Carried
            } else {
                TaskStatus::Waiting
            };
            let (x, y, z) = p.pos.unwrap_or((0, 0, 0));
            *slot = TaskState {
                part: i as u8,
                status: status as u8,
                rot: p.rot,
                part_x: x,
                part_y: y,
                part_z: z,
                by: p.by,
                ..Default::default()
            };
        }
    }
}

/// FNV-1a, 64 bit: small, stable across machines and runs.
#[derive(Debug)]
pub struct Fnv(u64);

impl Fnv {
    pub fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    pub fn u64(&mut self, v: u64) {
        for b in v.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    pub fn finish(&self) -> u64 {
        self.0
    }
}

impl Default for Fnv {
    fn default() -> Self {
        Self::new()
    }
}
