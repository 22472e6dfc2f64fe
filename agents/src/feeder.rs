//! The feeder agent: brings the parts of each episode to their pickup slots, one
//! a tick, and announces each one delivered (`inform_done` for its task, to all),
//! which is what the leader announces tasks from. Heartbeats like every agent.

use crate::brain::{Brain, Taught, Turn};
use crate::runtime;
use crate::social::rules::Organization;
use anyhow::Result;
use cell_shared::config::CellConfig;
use cell_shared::frames::*;
use std::collections::BTreeSet;
use tracing::warn;

#[derive(Debug)]
pub struct Feeder {
    pub id: u32,
    pos: [u16; 2],
    org: Organization,
    heartbeat_every: u64,
    announced: BTreeSet<u32>,
    pub stats: SocialState,
}

impl Feeder {
    pub fn new(cell: &CellConfig, id: u32) -> Self {
        let agent = cell.agent(id).expect("the feeder is an agent of the cell");
        let org = Organization::new(cell);
        let roles = org.permissions(id).map_or(0, |p| p.role_bits());
        Self {
            id,
            pos: cell.position_of(agent),
            org,
            heartbeat_every: cell.social.heartbeat_every.max(1) as u64,
            announced: BTreeSet::new(),
            stats: SocialState::new(roles),
        }
    }

    fn say(&mut self, message: Message, task: u32, out: &mut Vec<Collab>) {
        let c = Collab::carrying(BROADCAST, task, message);
        self.org
            .send(self.id, self.pos, c, None, &mut self.stats, out);
    }

    /// The tick's turn: announce what lies at its slot since the last tick, deliver
    /// the next part still in the feeder.
    pub fn turn(&mut self, state: &SimState, due: &[Collab]) -> Turn {
        let mut collab = Vec::new();
        for f in due {
            // It acts on nothing it hears; what it may not hear is counted.
            self.org.receive(f, self.id, self.pos, &mut self.stats);
        }
        for t in state.tasks() {
            let task = task_id(state.episode, t.part);
            let out = TaskStatus::from_code(t.status) != Some(TaskStatus::Queued);
            if out && self.announced.insert(task) {
                let delivered = Message::InformDone {
                    actions: 0.0,
                    faults: 0,
                    experience_used: false,
                    arm_waits: 0,
                };
                self.say(delivered, task, &mut collab);
            }
        }
        let tick = state.header.tick;
        if tick.is_multiple_of(self.heartbeat_every) {
            let hb = Message::Heartbeat {
                load: 0.0,
                leader: 0,
                roles: 0,
                lacks_plans: false,
            };
            self.say(hb, NO_TASK, &mut collab);
        }
        let next = state
            .tasks()
            .iter()
            .find(|t| TaskStatus::from_code(t.status) == Some(TaskStatus::Queued));
        let (kind, arg) = match next {
            Some(t) => {
                self.stats.load = 1;
                (CommandKind::Deliver, t.part as i8)
            }
            None => {
                self.stats.load = 0;
                (CommandKind::Noop, 0)
            }
        };
        Turn {
            kind: Some(kind),
            arg,
            collab,
            social: tick
                .is_multiple_of(self.heartbeat_every)
                .then_some(self.stats),
            ..Default::default()
        }
    }
}

impl Brain for Feeder {
    fn social(&self) -> Option<SocialState> {
        Some(self.stats)
    }

    fn on_feedback(&mut self, f: &ActuatorFeedback) {
        if f.cmd_kind == CommandKind::Deliver as u8 && f.outcome() != Some(Outcome::Ok) {
            warn!(
                feeder = self.id,
                "delivery of part {} failed: {:?}",
                f.other,
                f.outcome()
            );
        }
    }

    fn on_tick(
        &mut self,
        state: &SimState,
        due: Vec<Collab>,
        _taught: Vec<Taught>,
        _now: u64,
    ) -> Turn {
        self.turn(state, &due)
    }
}

/// Runs the feeder `id` of `cell` until SIGINT or SIGTERM.
pub fn run(cell: CellConfig, id: u32) -> Result<()> {
    runtime::run_agent(&cell, id, Feeder::new)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delivers_one_part_a_tick_and_announces_each_once() {
        let cell = CellConfig::default_cell();
        let mut f = Feeder::new(&cell, 8);
        let mut s = SimState {
            task_count: 2,
            ..Default::default()
        };
        s.tasks[0] = TaskState {
            part: 0,
            status: TaskStatus::Queued as u8,
            ..Default::default()
        };
        s.tasks[1] = TaskState {
            part: 1,
            status: TaskStatus::Queued as u8,
            ..Default::default()
        };
        let t = f.turn(&s, &[]);
        assert_eq!((t.kind, t.arg), (Some(CommandKind::Deliver), 0));
        s.header.tick = 1;
        s.tasks[0].status = TaskStatus::Waiting as u8;
        let t = f.turn(&s, &[]);
        assert_eq!((t.kind, t.arg), (Some(CommandKind::Deliver), 1));
        let told: Vec<_> = t
            .collab
            .iter()
            .filter(|c| c.kind() == Some(CollabKind::InformDone))
            .collect();
        assert_eq!(told.len(), 1);
        assert_eq!(told[0].task, task_id(0, 0));
        s.header.tick = 2;
        s.tasks[1].status = TaskStatus::Waiting as u8;
        let t = f.turn(&s, &[]);
        assert_eq!(t.kind, Some(CommandKind::Noop));
        assert_eq!(
            t.collab
                .iter()
                .filter(|c| c.kind() == Some(CollabKind::InformDone))
                .count(),
            1
        );
    }
}
