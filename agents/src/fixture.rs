//! The fixture agent: it holds the product and knows the insertion order. It
//! keeps robots whose part is not next away from its insertion point (inhibits
//! their drive to persist, excites the next part's carrier), advises a carrier
//! whose part jammed (turn it by so much, wiggle it, take it away), and asks for a
//! second robot to hold when a part needs one: it calls for help, accepts the
//! nearest offer, and tells the holder when the part is in. The sim keeps the
//! physics (its sensor in `sim/state` tells what lies at the insertion point);
//! the decisions are the fixture's.

use crate::brain::{Brain, Taught, Turn};
use crate::runtime;
use crate::social::rules::{distance, Organization};
use anyhow::Result;
use cell_shared::config::CellConfig;
use cell_shared::frames::*;
use std::collections::BTreeMap;

/// City-block cells around the insertion point inside which a carrier whose part
/// is not next is inhibited.
pub const GUARD: u32 = 4;
/// Ticks between inhibitions of one robot while it stays too close.
pub const INHIBIT_EVERY: u64 = 5;

/// A call for a holder.
#[derive(Debug, Clone, PartialEq)]
struct HoldCall {
    task: u32,
    part: u8,
    opened: u64,
    offers: BTreeMap<u32, f32>,
    /// The robot accepted, and when.
    holder: Option<(u32, u64)>,
}

#[derive(Debug)]
pub struct Fixture {
    pub id: u32,
    pos: [u16; 2],
    org: Organization,
    bid_window: u64,
    hold_deadline: u64,
    heartbeat_every: u64,
    episode: u32,
    next_seen: Option<(u32, u8)>,
    excited: Option<u32>,
    inhibited: BTreeMap<u32, u64>,
    call: Option<HoldCall>,
    /// Tick of the last jam advised on.
    advised_jam: Option<u64>,
    help_wait: u64,
    pub stats: SocialState,
}

impl Fixture {
    pub fn new(cell: &CellConfig, id: u32) -> Self {
        let org = Organization::new(cell);
        let roles = org.permissions(id).map_or(0, |p| p.role_bits());
        Self {
            id,
            pos: [cell.fixture.x, cell.fixture.y],
            org,
            bid_window: cell.social.window_ticks(&cell.clock),
            hold_deadline: cell.social.stall_ticks as u64,
            heartbeat_every: cell.social.heartbeat_every.max(1) as u64,
            episode: u32::MAX,
            next_seen: None,
            excited: None,
            inhibited: BTreeMap::new(),
            call: None,
            advised_jam: None,
            help_wait: cell.social.help_wait as u64,
            stats: SocialState {
                roles,
                task: NO_TASK,
                ..Default::default()
            },
        }
    }

    fn say(&mut self, c: Collab, out: &mut Vec<Collab>) {
        self.org
            .send(self.id, self.pos, c, None, &mut self.stats, out);
    }

    fn msg(to: u32, task: u32, message: Message) -> Collab {
        Collab::carrying(to, task, message)
    }

    pub fn turn(&mut self, state: &SimState, due: &[Collab]) -> Turn {
        let mut out = Vec::new();
        let tick = state.header.tick;
        if state.episode != self.episode {
            self.episode = state.episode;
            self.call = None;
            self.excited = None;
            self.next_seen = None;
            self.inhibited.clear();
        }
        for f in due {
            let Some(message) = self.org.receive(f, self.id, self.pos, &mut self.stats) else {
                continue;
            };
            if let Some(call) = self
                .call
                .as_mut()
                .filter(|c| c.task == f.task && c.holder.is_none())
            {
                if let Message::Propose { cost, .. } = message {
                    call.offers.insert(f.header.sender, cost);
                }
            }
        }
        self.guard_order(state, tick, &mut out);
        self.advise(state, &mut out);
        self.call_holder(state, tick, &mut out);
        if tick.is_multiple_of(self.heartbeat_every) {
            let hb = Message::Heartbeat {
                load: 0.0,
                leader: 0,
                roles: 0,
                lacks_plans: false,
            };
            let hb = Self::msg(BROADCAST, self.stats.task, hb);
            self.say(hb, &mut out);
        }
        Turn {
            kind: Some(CommandKind::Noop),
            collab: out,
            social: tick
                .is_multiple_of(self.heartbeat_every)
                .then_some(self.stats),
            ..Default::default()
        }
    }

    /// The next part's carrier is excited to come; carriers of later parts near
    /// the insertion point are inhibited until their turn.
    fn guard_order(&mut self, state: &SimState, tick: u64, out: &mut Vec<Collab>) {
        let next = state.tasks().iter().find(|t| t.order == state.next_order);
        self.stats.task = next.map_or(NO_TASK, |t| task_id(state.episode, t.part));
        if let Some(t) =
            next.filter(|t| TaskStatus::from_code(t.status) == Some(TaskStatus::Carried))
        {
            let task = task_id(state.episode, t.part);
            if self.excited != Some(task) {
                self.excited = Some(task);
                let m = Message::Excite {
                    drive: Drive::Persist,
                    strength: 1.0,
                };
                self.say(Self::msg(t.by, task, m), out);
            }
        }
        for t in state.tasks() {
            if t.order == state.next_order
                || TaskStatus::from_code(t.status) != Some(TaskStatus::Carried)
            {
                continue;
            }
            let Some(r) = state.robot(t.by) else { continue };
            let near = distance([r.x, r.y], self.pos) <= GUARD;
            let due = self
                .inhibited
                .get(&r.id)
                .is_none_or(|&at| tick >= at + INHIBIT_EVERY);
            if near && due {
                self.inhibited.insert(r.id, tick);
                let m = Message::Inhibit {
                    drive: Drive::Persist,
                    strength: 1.0,
                };
                self.say(Self::msg(r.id, task_id(state.episode, t.part), m), out);
            }
        }
    }

    /// A jam at the insertion point: the fixture's sensor knows how the part sits.
    /// Each jam is advised once, while advice still helps (the carrier waits
    /// `help_wait` ticks for it), on whichever state first shows it.
    fn advise(&mut self, state: &SimState, out: &mut Vec<Collab>) {
        let Some(reason) = JamReason::from_code(state.fixture_jam) else {
            return;
        };
        let jam = state.fixture_jam_tick;
        let fresh = state.header.tick <= jam + 1 + self.help_wait;
        if self.advised_jam == Some(jam) || !fresh {
            return;
        }
        self.advised_jam = Some(jam);
        let robot = state.fixture_jam_robot;
        let part = state.fixture_part;
        if part == NO_PART {
            return;
        }
        let task = task_id(state.episode, part);
        let help = match reason {
            JamReason::Misfit if (1..=3).contains(&state.fixture_turns) => Help::Reorient {
                turns: state.fixture_turns,
            },
            JamReason::Misfit if state.fixture_tight == 1 => Help::Wiggle,
            JamReason::OutOfOrder => Help::Remove,
            _ => return,
        };
        self.say(Self::msg(robot, task, Message::RequestHelp(help)), out);
    }

    /// A part that needs a holder is on its way or at the insertion point: call
    /// for one, accept the nearest offer, call again when the holder does not come
    /// or leaves; tell the holder when the part is in.
    fn call_holder(&mut self, state: &SimState, tick: u64, out: &mut Vec<Collab>) {
        if let Some(call) = self.call.clone() {
            let t = state.tasks().iter().find(|t| t.part == call.part);
            if t.is_none_or(|t| TaskStatus::from_code(t.status) == Some(TaskStatus::Inserted)) {
                if let Some((holder, _)) = call.holder {
                    let done = Message::InformDone {
                        actions: 0.0,
                        faults: 0,
                        experience_used: false,
                    };
                    self.say(Self::msg(holder, call.task, done), out);
                }
                self.call = None;
                return;
            }
            // Nobody carries the part any more (its carrier died or left): call
            // the hold off; a new call goes out when the part is carried again.
            if t.is_some_and(|t| TaskStatus::from_code(t.status) != Some(TaskStatus::Carried)) {
                if let Some((holder, _)) = call.holder {
                    let cancel = Message::Reject {
                        price: 0.0,
                        cancel: true,
                    };
                    self.say(Self::msg(holder, call.task, cancel), out);
                }
                self.call = None;
                return;
            }
            match call.holder {
                None if tick >= call.opened + self.bid_window => {
                    let best = call
                        .offers
                        .iter()
                        .filter(|(id, _)| {
                            state
                                .robot(**id)
                                .is_some_and(|r| r.registered == 1 && r.holding == NO_PART)
                        })
                        .min_by(|a, b| a.1.total_cmp(b.1).then(a.0.cmp(b.0)))
                        .map(|(id, _)| *id);
                    match best {
                        Some(holder) => {
                            let m = Self::msg(holder, call.task, Message::Accept { price: 0.0 });
                            self.say(m, out);
                            for &other in call.offers.keys().filter(|&&o| o != holder) {
                                let reject = Message::Reject {
                                    price: 0.0,
                                    cancel: false,
                                };
                                self.say(Self::msg(other, call.task, reject), out);
                            }
                            self.stats.helped += 1;
                            self.call = Some(HoldCall {
                                holder: Some((holder, tick)),
                                ..call
                            });
                        }
                        None => self.open_call(call.task, call.part, tick, out),
                    }
                }
                Some((holder, since)) => {
                    let r = state.robot(holder);
                    let gone = r.is_none_or(|r| r.registered == 0);
                    let late = r.is_some_and(|r| r.holds_fixture == 0)
                        && tick >= since + self.hold_deadline;
                    if gone || late {
                        self.open_call(call.task, call.part, tick, out);
                    }
                }
                None => {}
            }
            return;
        }
        let wanted = state.tasks().iter().find(|t| {
            t.order == state.next_order
                && t.needs_hold == 1
                && TaskStatus::from_code(t.status) == Some(TaskStatus::Carried)
        });
        if let Some(t) = wanted {
            self.open_call(task_id(state.episode, t.part), t.part, tick, out);
        }
    }

    fn open_call(&mut self, task: u32, part: u8, tick: u64, out: &mut Vec<Collab>) {
        // Offers that came late for this task's last call still count.
        let offers = self
            .call
            .take()
            .filter(|c| c.task == task)
            .map(|c| c.offers)
            .unwrap_or_default();
        self.call = Some(HoldCall {
            task,
            part,
            opened: tick,
            offers,
            holder: None,
        });
        self.say(
            Self::msg(BROADCAST, task, Message::RequestHelp(Help::Hold)),
            out,
        );
    }
}

impl Brain for Fixture {
    fn social(&self) -> Option<SocialState> {
        Some(self.stats)
    }

    fn on_feedback(&mut self, _f: &ActuatorFeedback) {}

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

/// Runs the fixture `id` of `cell` until SIGINT or SIGTERM.
pub fn run(cell: CellConfig, id: u32) -> Result<()> {
    runtime::run_agent(&cell, id, Fixture::new)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> SimState {
        let mut s = SimState {
            task_count: 2,
            robot_count: 2,
            fixture_x: 28,
            fixture_y: 16,
            fixture_part: NO_PART,
            ..Default::default()
        };
        s.robots[0] = RobotState {
            id: 1,
            registered: 1,
            holding: 1,
            x: 27,
            y: 16,
            z: 2,
            ..Default::default()
        };
        s.robots[1] = RobotState {
            id: 2,
            registered: 1,
            holding: NO_PART,
            x: 10,
            y: 10,
            z: 7,
            ..Default::default()
        };
        s.tasks[0] = TaskState {
            part: 0,
            order: 0,
            status: TaskStatus::Waiting as u8,
            ..Default::default()
        };
        s.tasks[1] = TaskState {
            part: 1,
            order: 1,
            status: TaskStatus::Carried as u8,
            by: 1,
            needs_hold: 1,
            ..Default::default()
        };
        s
    }

    fn kinds(t: &Turn) -> Vec<(CollabKind, u32)> {
        t.collab
            .iter()
            .filter_map(|c| Some((c.kind()?, c.to)))
            .collect()
    }

    #[test]
    fn a_carrier_of_a_later_part_near_the_fixture_is_inhibited_then_excited() {
        let cell = CellConfig::default_cell();
        let mut f = Fixture::new(&cell, 9);
        let mut s = state();
        s.header.tick = 1;
        let t = f.turn(&s, &[]);
        assert!(kinds(&t).contains(&(CollabKind::Inhibit, 1)));
        s.header.tick = 2;
        assert!(
            !kinds(&f.turn(&s, &[])).contains(&(CollabKind::Inhibit, 1)),
            "not every tick"
        );
        s.tasks[0].status = TaskStatus::Inserted as u8;
        s.next_order = 1;
        s.header.tick = 3;
        let t = f.turn(&s, &[]);
        assert!(kinds(&t).contains(&(CollabKind::Excite, 1)));
        assert!(
            kinds(&t).contains(&(CollabKind::RequestHelp, BROADCAST)),
            "part 1 needs a holder"
        );
    }

    /// Part 0 is in, part 1 (carried by robot 1) needs a holder: the fixture has
    /// called for one.
    fn calling_for_a_holder() -> (Fixture, SimState) {
        let mut f = Fixture::new(&CellConfig::default_cell(), 9);
        let mut s = state();
        s.tasks[0].status = TaskStatus::Inserted as u8;
        s.next_order = 1;
        f.turn(&s, &[]);
        (f, s)
    }

    /// Robot 2 offers to hold for `task` at `cost`.
    fn offer(task: u32, cost: f32) -> Collab {
        let bid = Message::Propose {
            cost,
            alternative: false,
        };
        let mut c = Collab::carrying(9, task, bid);
        c.header = Header::new(2, 0, 0, 0);
        c
    }

    #[test]
    fn the_nearest_offer_holds_and_hears_when_the_part_is_in() {
        let (mut f, mut s) = calling_for_a_holder();
        let task = task_id(0, 1);
        let offer = offer(task, 20.0);
        s.header.tick = 2;
        let t = f.turn(&s, &[offer]);
        assert!(
            kinds(&t).contains(&(CollabKind::Accept, 2)),
            "{:?}",
            kinds(&t)
        );
        s.tasks[1].status = TaskStatus::Inserted as u8;
        s.header.tick = 3;
        let t = f.turn(&s, &[]);
        assert!(kinds(&t).contains(&(CollabKind::InformDone, 2)));
    }

    #[test]
    fn a_hold_is_called_off_when_nobody_carries_the_part_and_called_again_when_one_does() {
        let (mut f, mut s) = calling_for_a_holder();
        let task = task_id(0, 1);
        let offer = offer(task, 0.0);
        s.header.tick = 2;
        assert!(kinds(&f.turn(&s, &[offer])).contains(&(CollabKind::Accept, 2)));
        // The carrier dies: the sim lets go of its part.
        s.robots[0].registered = 0;
        s.tasks[1].status = TaskStatus::Waiting as u8;
        s.tasks[1].by = 0;
        s.header.tick = 3;
        let t = f.turn(&s, &[]);
        let cancel = t
            .collab
            .iter()
            .find(|c| c.kind() == Some(CollabKind::Reject) && c.to == 2)
            .expect("the holder is told");
        assert_eq!(
            (cancel.message(), cancel.task),
            (
                Ok(Message::Reject {
                    price: 0.0,
                    cancel: true
                }),
                task
            )
        );
        s.header.tick = 4;
        assert!(!kinds(&f.turn(&s, &[])).contains(&(CollabKind::RequestHelp, BROADCAST)));
        // Robot 2 picks the part up: it needs a holder again.
        s.tasks[1].status = TaskStatus::Carried as u8;
        s.tasks[1].by = 2;
        s.header.tick = 5;
        assert!(kinds(&f.turn(&s, &[])).contains(&(CollabKind::RequestHelp, BROADCAST)));
    }

    #[test]
    fn a_misaligned_part_gets_turned_a_tight_one_wiggled() {
        let cell = CellConfig::default_cell();
        let mut f = Fixture::new(&cell, 9);
        let mut s = state();
        s.fixture_part = 0;
        s.fixture_jam = JamReason::Misfit as u8;
        s.fixture_jam_robot = 1;
        s.fixture_turns = 3;
        let t = f.turn(&s, &[]);
        let help = t
            .collab
            .iter()
            .find(|c| c.kind() == Some(CollabKind::RequestHelp) && c.to == 1)
            .expect("advice");
        assert_eq!(
            help.message(),
            Ok(Message::RequestHelp(Help::Reorient { turns: 3 }))
        );
        s.fixture_turns = 0;
        s.fixture_tight = 1;
        s.fixture_jam_tick = 1;
        s.header.tick = 2;
        let t = f.turn(&s, &[]);
        let help = t
            .collab
            .iter()
            .find(|c| c.kind() == Some(CollabKind::RequestHelp) && c.to == 1)
            .expect("advice");
        assert_eq!(help.message(), Ok(Message::RequestHelp(Help::Wiggle)));
    }

    fn advised(t: &Turn) -> bool {
        t.collab
            .iter()
            .any(|c| c.kind() == Some(CollabKind::RequestHelp) && c.to == 1)
    }

    #[test]
    fn a_jam_is_advised_once_even_when_the_state_right_after_it_was_skipped() {
        let cell = CellConfig::default_cell();
        let mut f = Fixture::new(&cell, 9);
        let mut s = state();
        s.fixture_part = 0;
        s.fixture_jam = JamReason::Misfit as u8;
        s.fixture_jam_robot = 1;
        s.fixture_turns = 1;
        // The jam happened in tick 10; in real time the fixture first acts on 12.
        s.fixture_jam_tick = 10;
        s.header.tick = 12;
        assert!(advised(&f.turn(&s, &[])), "a skipped state loses no jam");
        s.header.tick = 13;
        assert!(!advised(&f.turn(&s, &[])), "one jam, one advice");
        // A jam the fixture learns of only after the carrier stopped waiting is old news.
        let mut late = Fixture::new(&cell, 9);
        s.header.tick = 10 + 2 + cell.social.help_wait as u64;
        assert!(!advised(&late.turn(&s, &[])));
    }
}
