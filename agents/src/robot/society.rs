//! The robot's social side, pure: it reads the collaboration frames due this tick,
//! bids for announced tasks, takes awards, answers the fixture's requests, follows
//! its motivation, reports what it finished, and — while it is the leader — runs
//! the contract net and the arbitration function. What it wants sent it leaves in
//! [`Society::outbox`]; what it wants of the strategy it gives as [`Directives`].

use super::strategy::{Advice, Directives, Strategy};
use super::tracker::TaskReport;
use crate::social::arbitration::{Arbiter, DoneReport};
use crate::social::contract_net::{Allocator, Out};
use crate::social::liveness::Liveness;
use crate::social::motivation::Motivation;
use crate::social::rules::{distance, Organization};
use cell_shared::config::{AgentKind, CellConfig, SocialConfig};
use cell_shared::frames::*;
use std::collections::{BTreeMap, BTreeSet};

/// A bid's cost for every task already awarded to the bidder.
const LOAD_COST: f64 = 40.0;
/// Cost taken off a bid when the bidder has a plan for the task.
const PLAN_BONUS: f64 = 10.0;
/// Faults on one task after which the robot gives it up and reports failure, when
/// another robot could take it over (alone, giving up only drops the part).
const GIVE_UP_FAULTS: u32 = 300;

#[derive(Debug, Clone)]
pub struct Society {
    pub me: u32,
    org: Organization,
    config: SocialConfig,
    pub motivation: Motivation,
    liveness: Liveness,
    allocator: Allocator,
    arbiter: Arbiter,
    pub leader: Option<u32>,
    episode: u32,
    /// Tasks the feeder announced (or, with no feeder, found waiting).
    delivered: BTreeSet<u32>,
    /// Tasks awarded to this robot and not done, in award order.
    awarded: Vec<u32>,
    /// Whether another robot is in the cell (one could take a task over).
    others: bool,
    /// The fixture accepted this robot as holder: task and fixture.
    hold: Option<(u32, u32)>,
    advice: Option<Advice>,
    /// Tasks of this episode the fixture called a holder for.
    hold_called: BTreeSet<u32>,
    /// The task the fixture said it takes next.
    fixture_next: Option<u32>,
    /// Tasks peers say they work on (from heartbeats), for a new leader.
    peer_tasks: BTreeMap<u32, u32>,
    fixture_agent: Option<u32>,
    feeder: bool,
    /// Faults of the current task seen so far (to give it up).
    faults_on_task: u32,
    pub outbox: Vec<Collab>,
    /// Peers that said they have no plan for their map (for a teacher).
    lacking: BTreeSet<u32>,
    /// Tasks this episode it criticized: the winning price and its alternative.
    criticisms: BTreeMap<u32, (f32, f32)>,
    /// Tasks this robot lost, with the winning price: while their parts wait, an
    /// opponent with free hands may still say it would do them for less.
    lost: BTreeMap<u32, f32>,
    /// Leading: each awarded task's winner's way (to the part and on to the
    /// fixture) and count of other tasks when it won, to tell how far it has come
    /// since.
    award_ways: BTreeMap<u32, (u32, usize)>,
    /// Parts in, over the run, in the last state seen.
    tasks_done_seen: u32,
    /// The class of each task it reported done and the leader has not judged
    /// yet (the verdict is filed there).
    done_class: BTreeMap<u32, u32>,
    pub stats: SocialState,
    last_heartbeat: Option<u64>,
    /// Leading: when the leader last inhibited each overloaded robot's drive to
    /// help (while it stays overloaded, again every heartbeat).
    inhibited_loaded: BTreeMap<u32, u64>,
}

impl Society {
    pub fn new(cell: &CellConfig, me: u32, start: u64, lockstep: bool) -> Self {
        let org = Organization::new(cell);
        let deadline = if lockstep {
            cell.social.heartbeat_deadline as u64
        } else {
            cell.social.heartbeat_deadline_ms
        };
        let stats = SocialState::new(org.permissions(me).map_or(0, |p| p.role_bits()));
        Self {
            me,
            motivation: Motivation::new(cell.social.motivation),
            liveness: Liveness::new(me, deadline, start),
            allocator: Allocator::new(
                cell.social.window_ticks(&cell.clock),
                cell.social.stall_ticks as u64,
                LOAD_COST,
            ),
            arbiter: Arbiter::default(),
            leader: None,
            episode: u32::MAX,
            delivered: BTreeSet::new(),
            awarded: Vec::new(),
            others: false,
            hold: None,
            advice: None,
            hold_called: BTreeSet::new(),
            fixture_next: None,
            peer_tasks: BTreeMap::new(),
            fixture_agent: cell.fixture_agent().map(|a| a.id),
            feeder: cell.feeder().is_some(),
            faults_on_task: 0,
            outbox: Vec::new(),
            lacking: BTreeSet::new(),
            criticisms: BTreeMap::new(),
            lost: BTreeMap::new(),
            award_ways: BTreeMap::new(),
            tasks_done_seen: 0,
            done_class: BTreeMap::new(),
            stats,
            last_heartbeat: None,
            inhibited_loaded: BTreeMap::new(),
            config: cell.social.clone(),
            org,
        }
    }

    pub fn leading(&self) -> bool {
        self.leader == Some(self.me)
    }

    /// The robot's classes were filed again (old → new): verdicts still to come
    /// go to the new ones.
    pub fn refile(&mut self, moved: &BTreeMap<u32, u32>) {
        self.done_class = std::mem::take(&mut self.done_class)
            .into_iter()
            .filter_map(|(t, c)| moved.get(&c).map(|&k| (t, k)))
            .collect();
    }

    /// Files `verdict` on task's plans under `class` (the class of the task's own
    /// map) and, when a plan was there to judge, counts it on `agent/social`.
    fn file_verdict(
        &mut self,
        strategy: &mut Strategy,
        task: u32,
        class: Option<u32>,
        verdict: Verdict,
    ) {
        if let (Some(class), false, true) =
            (class, verdict == Verdict::Neutral, self.config.arbitration)
        {
            let part = task_parts(task).1;
            if strategy
                .experience_mut()
                .judge(class, part, verdict == Verdict::Reinforce)
            {
                self.stats.judged += 1;
                self.stats.judged_task = task;
                self.stats.judged_class = class as i32;
                self.stats.judged_in_view = class_code(strategy.class());
            }
        }
    }

    /// Whether this robot's rules let it send `kind` at all (its roles).
    fn may(&self, kind: CollabKind) -> bool {
        self.org
            .permissions(self.me)
            .is_some_and(|p| p.send.contains(&kind))
    }

    /// Queues a message if this robot's rules allow it; counts it otherwise.
    fn send(&mut self, c: Collab, here: [u16; 2], to_pos: Option<[u16; 2]>) -> bool {
        self.org
            .send(self.me, here, c, to_pos, &mut self.stats, &mut self.outbox)
    }

    /// The tick's time for heartbeats: ticks in lockstep, ms in real time.
    pub fn on_tick(
        &mut self,
        state: &SimState,
        due: Vec<Collab>,
        now: u64,
        strategy: &mut Strategy,
    ) -> Directives {
        let tick = state.header.tick;
        let Some(me) = state.robot(self.me).copied() else {
            return self.directives();
        };
        let here = [me.x, me.y];
        self.others = state
            .robots()
            .iter()
            .any(|r| r.registered != 0 && r.id != self.me);
        if state.episode != self.episode {
            self.episode = state.episode;
            self.awarded.clear();
            self.advice = None;
            self.hold_called.clear();
            self.allocator.clear();
            self.criticisms.clear();
            self.lost.clear();
            self.award_ways.clear();
            self.inhibited_loaded.clear();
            // Verdicts of the episode before still come; older ones never will.
            let episode = state.episode;
            self.done_class
                .retain(|&t, _| task_parts(t).0 + 1 >= episode);
            self.faults_on_task = 0;
            // Parts already lying in their slots were delivered before this robot
            // saw the episode (it was started again, say): their announcement went
            // out before it listened.
            for t in state.tasks() {
                if TaskStatus::from_code(t.status) == Some(TaskStatus::Waiting) {
                    self.delivered.insert(task_id(state.episode, t.part));
                }
            }
        }
        // Robots the sim no longer counts are gone at once.
        for r in state.robots() {
            if r.registered == 0 && r.id != self.me {
                self.liveness.gone(r.id);
            }
        }
        for f in due {
            self.receive(&f, state, here, now, strategy);
        }
        // A hold of the last episode ends with it: its part went in last (the
        // episode ended with it, so no word of it comes) when the count of parts
        // in grew, else the episode ran out.
        if let Some((t, _)) = self.hold.filter(|(t, _)| task_parts(*t).0 != state.episode) {
            let went_in = state.tasks_done_total > self.tasks_done_seen;
            self.end_hold(t, went_in);
        }
        self.tasks_done_seen = state.tasks_done_total;
        self.motivation.decay();
        if !self.config.organization.has_leader() {
            self.claim(state, here, now);
        } else {
            self.leader = self.liveness.leader(&self.org.leader_capable, now);
            if self.leading() {
                self.lead(state, here, tick, strategy);
            } else {
                self.award_ways.clear();
                self.inhibited_loaded.clear();
            }
            self.review_lost(state, here, strategy);
        }
        // Tasks done or taken by another leave the list.
        let status = |t: u32| {
            let (ep, part) = task_parts(t);
            state
                .tasks()
                .iter()
                .find(|s| s.part == part && ep == state.episode)
                .map(|s| (TaskStatus::from_code(s.status), s.by))
        };
        let me_id = self.me;
        self.awarded.retain(|&t| match status(t) {
            Some((Some(TaskStatus::Inserted), _)) | None => false,
            Some((Some(TaskStatus::Carried), by)) => by == me_id,
            _ => true,
        });
        // A hold ends when the part is in, and also when nobody carries it any
        // more (its carrier died or left): holding then only keeps this robot
        // from the work, perhaps from the very part, re-announced to it.
        if let Some((t, _)) = self.hold {
            let now = status(t);
            if now.is_some_and(|(s, _)| s == Some(TaskStatus::Inserted)) {
                self.end_hold(t, true);
            } else if now.is_none_or(|(s, by)| s != Some(TaskStatus::Carried) || by == me_id) {
                self.hold = None;
            }
        }
        if self
            .last_heartbeat
            .is_none_or(|t| tick >= t + self.config.heartbeat_every as u64)
        {
            self.last_heartbeat = Some(tick);
            let hb = Message::Heartbeat {
                load: self.awarded.len() as f32,
                leader: self.leader.unwrap_or(0),
                roles: self.stats.roles,
                lacks_plans: strategy.lacks_plans(),
            };
            let task = self.current_task(strategy);
            self.send(Collab::carrying(BROADCAST, task, hb), here, None);
        }
        self.fill_stats(strategy);
        self.directives()
    }

    /// The allocation of an organization without a leader: a part a live peer with a lower id
    /// also works on is left to it (both took it before they heard of each
    /// other); with nothing in hand, the part the fixture takes next when no
    /// live peer works on it, else the nearest waiting part (delivered, when
    /// there is a feeder) that none does. A part taken but still lying where it
    /// is gives way to the fixture's next part nobody has taken (without a
    /// leader to award it, every robot could otherwise hold a later part while
    /// the next one waits).
    fn claim(&mut self, state: &SimState, here: [u16; 2], now: u64) {
        let live_claims: BTreeMap<u32, u32> = self
            .peer_tasks
            .iter()
            .filter(|(&p, _)| self.liveness.alive(p, now))
            .map(|(&p, &t)| (p, t))
            .collect();
        let me = self.me;
        let waiting = |t: u32| {
            let (ep, part) = task_parts(t);
            ep == state.episode
                && state.tasks().iter().any(|s| {
                    s.part == part && TaskStatus::from_code(s.status) == Some(TaskStatus::Waiting)
                })
        };
        let taken: BTreeSet<u32> = live_claims.values().copied().collect();
        let delivered = |t: u32| !self.feeder || self.delivered.contains(&t);
        let next = self
            .fixture_next
            .filter(|&t| waiting(t) && delivered(t) && !taken.contains(&t));
        self.awarded.retain(|&t| {
            let contested = live_claims.iter().any(|(&p, &pt)| pt == t && p < me);
            let yields = next.is_some_and(|n| n != t);
            !(waiting(t) && (contested || yields))
        });
        if !self.awarded.is_empty() || self.hold.is_some() {
            return;
        }
        if let Some(n) = next {
            self.awarded.push(n);
            return;
        }
        let nearest = state
            .tasks()
            .iter()
            .map(|t| (t, task_id(state.episode, t.part)))
            .filter(|&(_, id)| waiting(id) && delivered(id) && !taken.contains(&id))
            .min_by_key(|&(t, _)| (distance(here, [t.part_x, t.part_y]), t.part));
        if let Some((_, id)) = nearest {
            self.awarded.push(id);
        }
    }

    /// Peers that said they lack plans since the last call.
    pub fn take_lacking(&mut self) -> Vec<u32> {
        std::mem::take(&mut self.lacking).into_iter().collect()
    }

    fn current_task(&self, strategy: &Strategy) -> u32 {
        strategy
            .current_part()
            .map(|p| task_id(self.episode, p))
            .or(self.awarded.first().copied())
            .unwrap_or(NO_TASK)
    }

    fn fill_stats(&mut self, strategy: &Strategy) {
        self.stats.leading = self.leading() as u8;
        self.stats.leader = self.leader.unwrap_or(0);
        self.stats.task = self.current_task(strategy);
        self.stats.load = self.awarded.len() as u32;
        self.stats.help = self.motivation.help as f32;
        self.stats.persist = self.motivation.persist as f32;
        self.stats.announced = self.allocator.announced;
        self.stats.awarded = self.allocator.awarded;
        self.stats.reannounced = self.allocator.reannounced;
    }

    fn directives(&mut self) -> Directives {
        Directives {
            awarded: self.awarded.iter().map(|&t| task_parts(t).1).collect(),
            hold_for: self.hold.map(|(t, _)| task_parts(t).1),
            hold_called: self.hold_called.iter().map(|&t| task_parts(t).1).collect(),
            next_part: self
                .fixture_next
                .filter(|&t| task_parts(t).0 == self.episode)
                .map(|t| task_parts(t).1),
            stopped: self.motivation.stopped(),
            advice: self.advice.take(),
            fixture_agent: self.fixture_agent.is_some(),
            // Without the fixture's advice there is nothing to wait for.
            help_wait: if self.config.fixture_advice {
                self.config.help_wait
            } else {
                0
            },
        }
    }

    fn drop_frame(&mut self, why: DropReason) {
        self.stats.dropped[why as usize] += 1;
    }

    fn receive(
        &mut self,
        f: &Collab,
        state: &SimState,
        here: [u16; 2],
        now: u64,
        strategy: &mut Strategy,
    ) {
        let Some(message) = self.org.receive(f, self.me, here, &mut self.stats) else {
            return;
        };
        let from = f.header.sender;
        self.liveness.heard(from, now);
        let from_leader = Some(from) == self.leader;
        let from_fixture = Some(from) == self.fixture_agent;
        let robot = self.org.kind(from) == Some(AgentKind::Robot);
        let (ep, part) = task_parts(f.task);
        let this_episode = ep == state.episode;
        match message {
            Message::Heartbeat { lacks_plans, .. } => {
                if lacks_plans && robot {
                    self.lacking.insert(from);
                }
                if f.task != NO_TASK && robot {
                    self.peer_tasks.insert(from, f.task);
                } else {
                    self.peer_tasks.remove(&from);
                }
                // The coordinator's heartbeat names the part it takes next.
                if from_fixture {
                    self.fixture_next = (f.task != NO_TASK).then_some(f.task);
                }
            }
            Message::InformDone { .. } if self.org.kind(from) == Some(AgentKind::Feeder) => {
                self.delivered.insert(f.task);
            }
            Message::InformDone { .. } if from_fixture => self.end_hold(f.task, true),
            Message::CallForProposals | Message::Accept { .. } | Message::Reject { .. }
                if !(from_leader || from_fixture && message != Message::CallForProposals) =>
            {
                self.drop_frame(DropReason::NotLeader);
            }
            Message::CallForProposals if this_episode => {
                // Called again: what it lost before is open to all now.
                self.forget_lost(f.task);
                self.bid(f.task, part, state, here, strategy)
            }
            Message::Accept { .. } if from_fixture => {
                self.hold = Some((f.task, from));
                self.motivation.excite(Drive::Help, 1.0);
            }
            Message::Accept { price } if this_episode && !self.awarded.contains(&f.task) => {
                // Won by its criticism when given at the price it named.
                let criticism = self.criticisms.get(&f.task).copied();
                if let Some((lost_at, alternative)) = criticism.filter(|c| c.1 == price) {
                    self.stats.criticism_won += 1;
                    self.stats.criticism_saved += (lost_at - alternative).max(0.0);
                }
                self.forget_lost(f.task);
                self.awarded.push(f.task);
            }
            Message::Reject { cancel: true, .. } if from_fixture => self.end_hold(f.task, false),
            Message::Reject { cancel: true, .. } => {
                self.awarded.retain(|&t| t != f.task);
                self.forget_lost(f.task);
            }
            Message::Reject { price, .. } if this_episode && !from_fixture => {
                self.lost.insert(f.task, price);
            }
            Message::RequestHelp(help) => self.on_help_request(f, help, state, here),
            Message::Excite { drive, strength } if self.config.excitation => {
                self.motivation.excite(drive, strength as f64)
            }
            Message::Inhibit { drive, strength } if self.config.excitation => {
                self.on_inhibit(drive, strength as f64)
            }
            Message::Evaluation { verdict, score } => {
                self.stats.score = score;
                // Filed under the class of the task's own map (the robot may be
                // on another map by now); a task it has no record of is not judged.
                let class = self.done_class.remove(&f.task);
                self.file_verdict(strategy, f.task, class, verdict);
            }
            Message::Criticize { cost } if self.leading() => {
                // Judged against what the winner would bid from where it stands
                // now; a part already taken is not given away.
                if let Some(standing) = self.winner_cost(f.task, state) {
                    let mut out = Vec::new();
                    let tick = state.header.tick;
                    let cost = self.weighed(from, cost as f64);
                    self.allocator
                        .alternative(f.task, from, cost, standing, tick, &mut out);
                    self.note_awards(&out, state);
                    self.emit(out, here);
                }
            }
            Message::Propose { cost } if self.leading() => {
                let cost = self.weighed(from, cost as f64);
                self.allocator.bid(f.task, from, cost);
            }
            Message::InformDone { .. } if self.leading() => {
                self.allocator.done(f.task);
                let verdict = self.arbiter.done(from, &DoneReport::of(&message));
                let score = self.arbiter.score(from) as f32;
                let e = Collab::carrying(from, f.task, Message::Evaluation { verdict, score });
                self.send(e, here, None);
            }
            Message::Failure if self.leading() => {
                self.arbiter.failed(from);
                let mut out = Vec::new();
                self.allocator
                    .failed(f.task, from, state.header.tick, &mut out);
                self.emit(out, here);
            }
            _ => {}
        }
    }

    /// The hold for `task` ends: the part is in (`helped`: the help counts), or the
    /// fixture called the hold off (nobody carries the part).
    fn end_hold(&mut self, task: u32, helped: bool) {
        if self.hold.is_some_and(|(t, _)| t == task) {
            self.hold = None;
            self.stats.helped += helped as u32;
        }
    }

    /// The cost of doing `part`: the way to it and on to the fixture, less a bonus
    /// for a plan in hand; scaled by motivation. (The leader adds the load.)
    fn cost(&self, part: u8, state: &SimState, here: [u16; 2], strategy: &Strategy) -> Option<f64> {
        let t = state.tasks().iter().find(|t| t.part == part)?;
        let slot = [t.part_x, t.part_y];
        let fixture = [state.fixture_x, state.fixture_y];
        let mut cost = (distance(here, slot) + distance(slot, fixture)) as f64;
        if strategy.plan_cost(part).is_some() {
            cost -= PLAN_BONUS;
        }
        Some(self.motivation.scale_bid(cost.max(0.0)))
    }

    /// A bid as the leader weighs it: expected actions times the ticks an action
    /// of the bidder takes, as the arbiter has measured them over its tasks
    /// (with arbitration on), so a slower arm wins only what it is nearer to by
    /// as much as it is slower.
    fn weighed(&self, bidder: u32, cost: f64) -> f64 {
        cost * self.pace(bidder)
    }

    /// The ticks an action of `robot` takes as bids are weighed (1 with
    /// arbitration off).
    fn pace(&self, robot: u32) -> f64 {
        if self.config.arbitration {
            self.arbiter.ticks_per_action(robot)
        } else {
            1.0
        }
    }

    /// A weighed figure (a price) in `robot`'s own unit, its actions.
    fn in_units_of(&self, robot: u32, weighed: f64) -> f64 {
        weighed / self.pace(robot)
    }

    /// Whether it bids on a call for `task`: a robot whose drive to help is low
    /// refuses (and counts it), except for the part the fixture takes next,
    /// which it always bids on: were every robot overloaded, the next part would
    /// go to nobody, and the later parts they hold cannot go in before it. With
    /// no next part known (no fixture says it) any part may be that one.
    fn answers_call(&mut self, task: u32) -> bool {
        if self.motivation.willing() || self.fixture_next.is_none_or(|n| n == task) {
            return true;
        }
        self.stats.unwilling += 1;
        false
    }

    fn bid(&mut self, task: u32, part: u8, state: &SimState, here: [u16; 2], strategy: &Strategy) {
        let cost = self.cost(part, state, here, strategy);
        let cost = cost.filter(|_| self.answers_call(task));
        if self.leading() {
            if let Some(c) = cost {
                let c = self.weighed(self.me, c);
                self.allocator.bid(task, self.me, c);
            }
            return;
        }
        let leader = self.leader.unwrap_or(0);
        let m = match cost {
            Some(c) => Message::Propose { cost: c as f32 },
            None => Message::Refuse,
        };
        self.send(Collab::carrying(leader, task, m), here, None);
    }

    /// An opponent with free hands that lost a task whose part still waits, and
    /// holds a plan for it, tells the leader when what it would bid now (the bids'
    /// own unit) is below the winning price: once a task.
    fn review_lost(&mut self, state: &SimState, here: [u16; 2], strategy: &Strategy) {
        // Free hands only: the leader gives a busy robot no second task.
        let opponent = self.config.criticism
            && self.may(CollabKind::Criticize)
            && self.awarded.is_empty()
            && self.hold.is_none()
            && strategy.current_part().is_none();
        let Some(leader) = self.leader.filter(|_| opponent && !self.leading()) else {
            return;
        };
        for (task, price) in std::mem::take(&mut self.lost) {
            let (episode, part) = task_parts(task);
            let waiting = state.tasks().iter().any(|t| {
                t.part == part && TaskStatus::from_code(t.status) == Some(TaskStatus::Waiting)
            });
            if episode != self.episode || !waiting {
                continue;
            }
            let alternative = strategy
                .plan_cost(part)
                .and_then(|_| self.cost(part, state, here, strategy));
            match alternative {
                Some(alternative) if alternative < price as f64 => {
                    let m = Message::Criticize {
                        cost: alternative as f32,
                    };
                    if self.send(Collab::carrying(leader, task, m), here, None) {
                        self.stats.criticized += 1;
                        self.criticisms.insert(task, (price, alternative as f32));
                    }
                }
                _ => {
                    self.lost.insert(task, price);
                }
            }
        }
    }

    /// `task` is no longer one this robot lost (or criticized).
    fn forget_lost(&mut self, task: u32) {
        self.lost.remove(&task);
        self.criticisms.remove(&task);
    }

    /// The way of `robot` to `part` and on to the fixture, where `state` has them.
    fn way(robot: u32, part: u8, state: &SimState) -> Option<u32> {
        let t = state.tasks().iter().find(|t| t.part == part)?;
        let r = state.robot(robot)?;
        let slot = [t.part_x, t.part_y];
        Some(distance([r.x, r.y], slot) + distance(slot, [state.fixture_x, state.fixture_y]))
    }

    /// Keeps the way of each winner awarded in `out`, and its other tasks.
    fn note_awards(&mut self, out: &[Out], state: &SimState) {
        for o in out {
            if let Out::Accept { task, to, .. } = *o {
                if let Some(way) = Self::way(to, task_parts(task).1, state) {
                    let others = self.allocator.load(to).saturating_sub(1);
                    self.award_ways.insert(task, (way, others));
                }
            }
        }
    }

    /// What the winner of `task` would bid from where it stands now, while the
    /// part still waits: its winning price less the way it has come since and the
    /// load it has shed. (A task adopted from another leader has no price known:
    /// its way now, less the bonus of a plan it may hold, and the load of its
    /// other tasks.)
    fn winner_cost(&self, task: u32, state: &SimState) -> Option<f64> {
        let winner = self.allocator.winner(task)?;
        let (_, part) = task_parts(task);
        let waiting = state.tasks().iter().any(|t| {
            t.part == part && TaskStatus::from_code(t.status) == Some(TaskStatus::Waiting)
        });
        if !waiting {
            return None;
        }
        let now = Self::way(winner, part, state)? as f64;
        let others = self.allocator.load(winner).saturating_sub(1) as f64;
        let price = self.allocator.price(task).filter(|p| p.is_finite());
        // In the bids' unit: the way weighed by the winner's pace (the
        // allocator adds the load unweighed).
        let pace = self.pace(winner);
        Some(match (price, self.award_ways.get(&task)) {
            (Some(price), Some(&(then, others_then))) => {
                let shed = LOAD_COST * (others_then as f64 - others);
                (price - pace * (then as f64 - now) - shed).max(0.0)
            }
            _ => pace * (now - PLAN_BONUS).max(0.0) + LOAD_COST * others,
        })
    }

    fn on_help_request(&mut self, f: &Collab, help: Help, state: &SimState, here: [u16; 2]) {
        let me = state.robot(self.me).copied();
        let carrying = me.is_some_and(|r| r.holding != NO_PART);
        let fixture = f.header.sender;
        match help {
            Help::Hold => {
                self.hold_called.insert(f.task);
                // Only a helper's rules let it offer; the others stay silent.
                if !self.may(CollabKind::OfferHelp) {
                    return;
                }
                // Excited, a helper with a later part in hand puts it down to
                // hold (a step more); else only free hands offer.
                let called = task_parts(f.task).1;
                let leaves = me.is_some_and(|r| r.holding != called) && self.motivation.eager();
                let free = !carrying || leaves;
                // A call gone cell-wide is answered whatever the drive: nobody in
                // reach offered, and the next part cannot wait for the drives.
                let willing = self.motivation.willing() || f.flags & CELL_WIDE != 0;
                let open = free && self.hold.is_none();
                self.stats.unwilling += (open && !willing) as u32;
                let can = open && willing;
                let m = if can {
                    let put_down = carrying as u32;
                    Message::OfferHelp {
                        cost: (distance(here, [state.fixture_x, state.fixture_y]) + put_down)
                            as f32,
                    }
                } else {
                    Message::Refuse
                };
                // The answer to a call heard over any range goes as far.
                let mut answer = Collab::carrying(fixture, f.task, m);
                answer.flags = f.flags & CELL_WIDE;
                self.send(answer, here, None);
            }
            advice if f.to == self.me && carrying => {
                self.advice = Some(match advice {
                    Help::Insert(procedure) => Advice::Insert(procedure),
                    Help::Remove | Help::Hold => Advice::StandClear,
                });
                self.stats.was_helped += 1;
                let m = Collab::carrying(fixture, f.task, Message::Accept { price: 0.0 });
                self.send(m, here, None);
            }
            _ => {}
        }
    }

    /// The leader's round: tasks the feeder delivered (or, without a feeder, those
    /// waiting) are opened, awards adopted from what peers carry, windows closed.
    fn lead(&mut self, state: &SimState, here: [u16; 2], tick: u64, strategy: &Strategy) {
        let mut out = Vec::new();
        for t in state.tasks() {
            let task = task_id(state.episode, t.part);
            match TaskStatus::from_code(t.status) {
                Some(TaskStatus::Carried) => {
                    self.allocator.adopt(task, t.by, tick);
                    if self.allocator.winner(task) == Some(t.by) {
                        self.allocator.touch(task, tick);
                    }
                }
                Some(TaskStatus::Waiting) if !self.feeder || self.delivered.contains(&task) => {
                    if let Some((&peer, _)) = self.peer_tasks.iter().find(|(_, &pt)| pt == task) {
                        self.allocator.adopt(task, peer, tick);
                    }
                    self.allocator.open(task, tick, &mut out);
                }
                Some(TaskStatus::Inserted) => self.allocator.done(task),
                _ => {}
            }
        }
        let registered: BTreeSet<u32> = state
            .robots()
            .iter()
            .filter(|r| r.registered == 1)
            .map(|r| r.id)
            .collect();
        let actions: BTreeMap<u32, u32> =
            state.robots().iter().map(|r| (r.id, r.actions)).collect();
        let next = self.fixture_next;
        self.allocator.tick(
            tick,
            next,
            |id| registered.contains(&id),
            |id| actions.get(&id).copied(),
            &mut out,
        );
        self.note_awards(&out, state);
        self.inhibit_overloaded(&registered, tick, here);
        // The tick cancels only stalled winners: each counts as a failure in the
        // score.
        for o in &out {
            if let Out::Cancel { to, .. } = *o {
                self.arbiter.failed(to);
            }
        }
        // The leader bids on its own calls at once (it does not message itself).
        for o in &out {
            if let Out::CallForProposals { task } = *o {
                let (_, part) = task_parts(task);
                let cost = self.cost(part, state, here, strategy);
                if let Some(c) = cost.filter(|_| self.answers_call(task)) {
                    let c = self.weighed(self.me, c);
                    self.allocator.bid(task, self.me, c);
                }
            }
        }
        self.emit(out, here);
    }

    /// A robot with `inhibit_loaded_at` tasks in hand is overloaded: the leader
    /// inhibits its drive to help, and again every heartbeat while it stays so,
    /// so that it refuses calls and requests for help. The leader inhibits
    /// itself without a message. Once a robot's load falls, its drive decays
    /// back as after any inhibition.
    fn inhibit_overloaded(&mut self, registered: &BTreeSet<u32>, tick: u64, here: [u16; 2]) {
        let at = self.config.motivation.inhibit_loaded_at as usize;
        // Switched off, an inhibition would move nothing: none is sent.
        if at == 0 || !self.config.excitation {
            return;
        }
        let every = self.config.heartbeat_every as u64;
        for &robot in registered {
            if self.allocator.load(robot) < at {
                self.inhibited_loaded.remove(&robot);
                continue;
            }
            let due = self
                .inhibited_loaded
                .get(&robot)
                .is_none_or(|&t| tick >= t + every);
            if !due {
                continue;
            }
            self.inhibited_loaded.insert(robot, tick);
            if robot == self.me {
                self.on_inhibit(Drive::Help, 1.0);
            } else {
                let inhibit = Message::Inhibit {
                    drive: Drive::Help,
                    strength: 1.0,
                };
                self.send(Collab::carrying(robot, NO_TASK, inhibit), here, None);
            }
        }
    }

    fn on_inhibit(&mut self, drive: Drive, strength: f64) {
        self.motivation.inhibit(drive, strength);
        if drive == Drive::Help {
            self.stats.help_inhibited += 1;
        }
    }

    fn emit(&mut self, out: Vec<Out>, here: [u16; 2]) {
        for o in out {
            let m = match o {
                Out::CallForProposals { task } => {
                    Collab::carrying(BROADCAST, task, Message::CallForProposals)
                }
                // Prices go out in the receiver's own unit (its actions), so a
                // critic compares its alternative with what it lost at in kind.
                Out::Accept { task, to, cost } => {
                    if to == self.me && !self.awarded.contains(&task) {
                        self.awarded.push(task);
                    }
                    let price = self.in_units_of(to, cost) as f32;
                    Collab::carrying(to, task, Message::Accept { price })
                }
                Out::Reject { task, to, winning } => {
                    let m = Message::Reject {
                        price: self.in_units_of(to, winning) as f32,
                        cancel: false,
                    };
                    Collab::carrying(to, task, m)
                }
                Out::Cancel { task, to } => {
                    if to == self.me {
                        self.awarded.retain(|&t| t != task);
                    }
                    let m = Message::Reject {
                        price: 0.0,
                        cancel: true,
                    };
                    Collab::carrying(to, task, m)
                }
            };
            self.send(m, here, None);
        }
    }

    /// A fault on the current task; too many and the robot gives it up.
    pub fn on_fault(&mut self, strategy: &Strategy, here: [u16; 2], tick: u64) {
        self.faults_on_task += 1;
        if self.faults_on_task < GIVE_UP_FAULTS || !self.others {
            return;
        }
        self.faults_on_task = 0;
        if let Some(part) = strategy.current_part() {
            self.report_failure(task_id(self.episode, part), here, tick);
        }
    }

    /// This robot gives `task` up: it leaves its list, and the leader (itself,
    /// perhaps) announces it again; without a leader the part is left for
    /// whoever takes it.
    fn report_failure(&mut self, task: u32, here: [u16; 2], tick: u64) {
        self.awarded.retain(|&t| t != task);
        if self.leading() {
            self.arbiter.failed(self.me);
            let mut out = Vec::new();
            self.allocator.failed(task, self.me, tick, &mut out);
            self.emit(out, here);
        } else if let Some(leader) = self.leader {
            self.send(Collab::carrying(leader, task, Message::Failure), here, None);
        }
    }

    /// A task this robot finished: the leader hears of it.
    pub fn on_done(&mut self, report: &TaskReport, here: [u16; 2], strategy: &mut Strategy) {
        self.faults_on_task = 0;
        let task = task_id(report.episode, report.part);
        self.awarded.retain(|&t| t != task);
        if let (Some(class), false) = (report.class, self.leading()) {
            self.done_class.insert(task, class);
        }
        let done = Message::InformDone {
            actions: report.stats.actions as f32,
            faults: report.stats.faults,
            experience_used: report.stats.experience_used,
            arm_waits: report.stats.arm_waits,
        };
        if self.leading() {
            // Its own report goes straight to its arbitration.
            self.allocator.done(task);
            let verdict = self.arbiter.done(self.me, &DoneReport::of(&done));
            self.stats.score = self.arbiter.score(self.me) as f32;
            self.file_verdict(strategy, task, report.class, verdict);
        }
        // An organization without a leader has nobody to hear of it.
        if let Some(leader) = self.leader {
            self.send(Collab::carrying(leader, task, done), here, None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::rng::SplitMix64;

    fn random_collab(rng: &mut SplitMix64) -> Collab {
        let mut c = Collab::new(
            Header::new(rng.below(12) as u32, rng.next_u64(), rng.below(5) as u64, 0),
            CollabKind::Propose,
            rng.below(4) as u32,
            rng.next_u64() as u32 % 1024,
        );
        c.kind = rng.below(20) as u8;
        c.value = f32::from_bits(rng.next_u64() as u32);
        c.x = rng.below(40) as u16;
        c.y = rng.below(40) as u16;
        for b in c.payload.iter_mut() {
            *b = rng.next_u64() as u8;
        }
        c
    }

    fn random_state(rng: &mut SplitMix64, tick: u64) -> SimState {
        let mut s = SimState {
            phase: 1,
            robot_count: rng.below(20) as u8,
            task_count: rng.below(20) as u8,
            width: 32,
            height: 32,
            z_levels: 8,
            fixture_x: 28,
            fixture_y: 16,
            episode: rng.below(3) as u32,
            ..Default::default()
        };
        s.header.tick = tick;
        for (i, r) in s.robots.iter_mut().enumerate() {
            *r = RobotState {
                id: i as u32 + 1,
                registered: rng.below(2) as u8,
                holding: rng.next_u64() as u8,
                holds_fixture: rng.below(2) as u8,
                x: rng.below(40) as u16,
                y: rng.below(40) as u16,
                z: rng.below(10) as u16,
                ..Default::default()
            };
        }
        for (i, t) in s.tasks.iter_mut().enumerate() {
            *t = TaskState {
                part: i as u8,
                status: rng.below(5) as u8,
                rot: rng.next_u64() as u8,
                part_x: rng.below(40) as u16,
                part_y: rng.below(40) as u16,
                by: rng.below(12) as u32,
                ..Default::default()
            };
        }
        s
    }

    /// A frame of fixture 9 (at its insertion point) to robot 2.
    fn from_fixture(message: Message, task: u32) -> Collab {
        let mut c = Collab::carrying(2, task, message);
        c.header = Header::new(9, 0, 1, 0);
        (c.x, c.y) = (28, 16);
        c
    }

    /// Robot 1 (leader) carries part 0 to the fixture; robot 2 is its holder.
    fn holding_state(tick: u64) -> SimState {
        let mut s = SimState {
            phase: 1,
            robot_count: 2,
            task_count: 1,
            width: 32,
            height: 32,
            z_levels: 8,
            fixture_x: 28,
            fixture_y: 16,
            ..Default::default()
        };
        s.header.tick = tick;
        s.robots[0] = RobotState {
            id: 1,
            registered: 1,
            holding: 0,
            x: 15,
            y: 18,
            ..Default::default()
        };
        s.robots[1] = RobotState {
            id: 2,
            registered: 1,
            holding: NO_PART,
            holds_fixture: 1,
            x: 28,
            y: 15,
            ..Default::default()
        };
        s.tasks[0] = TaskState {
            part: 0,
            status: TaskStatus::Carried as u8,
            by: 1,
            part_x: 15,
            part_y: 18,
            ..Default::default()
        };
        s
    }

    #[test]
    fn a_holder_lets_go_when_nobody_carries_the_part_any_more() {
        let cell = CellConfig::default_cell();
        let mut society = Society::new(&cell, 2, 0, true);
        let mut strategy = Strategy::new(2, (2, 30), 1);
        let accept = from_fixture(Message::Accept { price: 0.0 }, task_id(0, 0));
        let d = society.on_tick(&holding_state(2), vec![accept], 2, &mut strategy);
        assert_eq!(
            d.hold_for,
            Some(0),
            "the fixture's accept makes it the holder"
        );
        let d = society.on_tick(&holding_state(3), vec![], 3, &mut strategy);
        assert_eq!(d.hold_for, Some(0), "it holds while the part is carried");
        // Robot 1 dies: the sim drops it and lets go of the part.
        let mut s = holding_state(4);
        s.robots[0].registered = 0;
        s.tasks[0].status = TaskStatus::Waiting as u8;
        let d = society.on_tick(&s, vec![], 4, &mut strategy);
        assert_eq!(d.hold_for, None, "a hold for a part nobody carries ends");
    }

    #[test]
    fn with_excitation_switched_off_an_inhibition_stops_nothing() {
        for on in [true, false] {
            let mut cell = CellConfig::default_cell();
            cell.social.excitation = on;
            let mut society = Society::new(&cell, 2, 0, true);
            let mut strategy = Strategy::new(2, (2, 30), 1);
            let inhibit = from_fixture(
                Message::Inhibit {
                    drive: Drive::Persist,
                    strength: 1.0,
                },
                task_id(0, 0),
            );
            let d = society.on_tick(&holding_state(2), vec![inhibit], 2, &mut strategy);
            assert_eq!(d.stopped, on, "excitation {on}");
        }
    }

    #[test]
    fn the_fixtures_cancel_ends_a_hold() {
        let cell = CellConfig::default_cell();
        let mut society = Society::new(&cell, 2, 0, true);
        let mut strategy = Strategy::new(2, (2, 30), 1);
        let task = task_id(0, 0);
        let accept = from_fixture(Message::Accept { price: 0.0 }, task);
        society.on_tick(&holding_state(2), vec![accept], 2, &mut strategy);
        let cancel = from_fixture(
            Message::Reject {
                price: 0.0,
                cancel: true,
            },
            task,
        );
        let d = society.on_tick(&holding_state(3), vec![cancel], 3, &mut strategy);
        assert_eq!(d.hold_for, None);
    }

    #[test]
    fn a_leader_started_again_mid_episode_announces_the_parts_already_delivered() {
        let cell = CellConfig::default_cell();
        let mut society = Society::new(&cell, 1, 0, true);
        let mut strategy = Strategy::new(1, (2, 1), 1);
        let mut s = holding_state(40);
        // Part 0 lies in its slot: the feeder said so before this process existed.
        s.tasks[0].status = TaskStatus::Waiting as u8;
        s.tasks[0].by = 0;
        s.robots[0].holding = NO_PART;
        society.on_tick(&s, vec![], 40, &mut strategy);
        assert!(society.leading());
        assert!(
            society
                .outbox
                .iter()
                .any(|c| c.kind() == Some(CollabKind::CallForProposals) && c.task == task_id(0, 0)),
            "{:?}",
            society.outbox
        );
    }

    /// A whole way of part 0 in `phase`, filed under `class` (a 4×4 empty map).
    fn learn_a_way(strategy: &mut Strategy, class: u32, phase: crate::learning::experience::Phase) {
        let way = crate::learning::experience::PhaseResult {
            path: vec![(0, 0, 0), (1, 0, 0), (2, 0, 0)],
            used_plan: false,
            kept: 1.0,
            whole: true,
        };
        strategy
            .experience_mut()
            .record(class, (&[0u8; 16], 4, 4), 0, phase, way);
    }

    #[test]
    fn a_verdict_lands_on_the_class_of_the_tasks_own_map_and_moves_its_standing() {
        use crate::learning::experience::Phase;
        use crate::robot::tracker::{TaskReport, TaskStats};
        let cell = CellConfig::default_cell();
        let mut society = Society::new(&cell, 2, 0, true);
        let mut strategy = Strategy::new(2, (2, 30), 1);
        for class in [5, 7] {
            learn_a_way(&mut strategy, class, Phase::Fetch);
        }
        // Robot 1 leads; robot 2 did part 0 on a map of class 5, then its map
        // changed (class 7 now, or none): the verdict is still class 5's.
        let mut s = holding_state(10);
        s.tasks[0].status = TaskStatus::Inserted as u8;
        society.on_tick(&s, vec![], 10, &mut strategy);
        let report = TaskReport {
            tick: 10,
            episode: 0,
            part: 0,
            class: Some(5),
            stats: TaskStats {
                experience_used: true,
                ..Default::default()
            },
        };
        society.on_done(&report, [2, 30], &mut strategy);
        // Its map changes to one of class 7 before the verdicts come.
        let header = MapHeader {
            width: 4,
            height: 4,
            map_seq: 2,
            ..Default::default()
        };
        strategy.on_map(&header, &[0; 16], 8, Some(7));
        assert_eq!(strategy.class(), Some(7));
        let standing = |st: &Strategy, class| {
            st.experience()
                .class(class)
                .and_then(|c| c.plan(0, Phase::Fetch))
                .map(|p| p.standing())
        };
        let before = standing(&strategy, 5).expect("a plan");
        assert_eq!(standing(&strategy, 7), Some(before));
        for k in 0..3 {
            let mut verdict = Collab::carrying(
                2,
                task_id(0, 0),
                Message::Evaluation {
                    verdict: Verdict::Penalize,
                    score: 0.0,
                },
            );
            verdict.header = Header::new(1, k, 11 + k, 0);
            if k > 0 {
                society.on_done(&report, [2, 30], &mut strategy);
            }
            society.on_tick(&holding_state(11 + k), vec![verdict], 11 + k, &mut strategy);
        }
        assert_eq!(
            standing(&strategy, 5),
            Some(before - 3),
            "every verdict moved class 5's plan"
        );
        assert_eq!(
            standing(&strategy, 7),
            Some(before),
            "class 7's is untouched"
        );
        // `agent/social` says where they landed.
        let st = &society.stats;
        assert_eq!(st.judged, 3);
        assert_eq!(st.judged_task, task_id(0, 0));
        assert_eq!((st.judged_class, st.judged_in_view), (5, 7));
    }

    #[test]
    fn an_inhibited_helper_refuses_to_hold_and_a_rested_one_offers() {
        let cell = CellConfig::default_cell();
        let task = task_id(0, 0);
        let mut s = holding_state(2);
        s.robots[1].holds_fixture = 0;
        let answer = |society: &mut Society| {
            sent(society)
                .into_iter()
                .find(|c| c.to == 9)
                .and_then(|c| c.message().ok())
        };
        for inhibited in [false, true] {
            let mut helper = Society::new(&cell, 2, 0, true);
            let mut strategy = Strategy::new(2, (2, 30), 1);
            let mut frames = Vec::new();
            if inhibited {
                frames.push(from_fixture(
                    Message::Inhibit {
                        drive: Drive::Help,
                        strength: 1.0,
                    },
                    task,
                ));
            }
            let mut request = from_fixture(Message::RequestHelp(Help::Hold), task);
            request.to = BROADCAST;
            frames.push(request);
            helper.on_tick(&s, frames, 2, &mut strategy);
            let got = answer(&mut helper);
            if inhibited {
                assert_eq!(
                    got,
                    Some(Message::Refuse),
                    "drive {}",
                    helper.motivation.help
                );
            } else {
                assert!(matches!(got, Some(Message::OfferHelp { .. })), "{got:?}");
            }
        }
    }

    /// Robot 2 carries part 0; parts 1 and 2 wait.
    fn loaded_state(tick: u64) -> SimState {
        let mut s = holding_state(tick);
        s.robots[0].holding = NO_PART;
        (s.robots[1].holding, s.robots[1].holds_fixture) = (0, 0);
        s.tasks[0].by = 2;
        s.task_count = 3;
        for part in [1u8, 2] {
            s.tasks[part as usize] = TaskState {
                part,
                status: TaskStatus::Waiting as u8,
                part_x: 5 + part as u16,
                part_y: 5,
                ..Default::default()
            };
        }
        s
    }

    #[test]
    fn the_leader_inhibits_an_overloaded_robots_drive_to_help_every_heartbeat() {
        // Robot 2 carries part 0 and the leader, robot 1, part 1.
        let state = |tick: u64| {
            let mut s = loaded_state(tick);
            s.robots[0].holding = 1;
            (s.tasks[1].status, s.tasks[1].by) = (TaskStatus::Carried as u8, 1);
            // No part waits: the leader would win it, busy as it is (no next
            // part is known), and hold two tasks.
            s.task_count = 2;
            s
        };
        let inhibitions = |at: u32| {
            let mut cell = CellConfig::default_cell();
            cell.social.motivation.inhibit_loaded_at = at;
            let mut leader = Society::new(&cell, 1, 0, true);
            let mut strategy = Strategy::new(1, (2, 1), 1);
            let mut ticks = Vec::new();
            for tick in 0..25 {
                leader.on_tick(&state(tick), vec![], tick, &mut strategy);
                let inhibit = Message::Inhibit {
                    drive: Drive::Help,
                    strength: 1.0,
                };
                if sent(&mut leader)
                    .iter()
                    .any(|c| c.to == 2 && c.message() == Ok(inhibit))
                {
                    ticks.push(tick);
                }
            }
            let me = leader.stats.help_inhibited;
            assert_eq!(
                leader.motivation.willing(),
                me == 0,
                "{:?}",
                leader.motivation
            );
            (ticks, me)
        };
        // One task in hand: overloaded at 1, again every heartbeat (10 ticks);
        // the leader inhibits itself as often, without a message.
        assert_eq!(inhibitions(1), (vec![0, 10, 20], 3));
        // Not at 2 (the default), nor when switched off.
        assert_eq!(inhibitions(2), (vec![], 0));
        assert_eq!(inhibitions(0), (vec![], 0));
    }

    #[test]
    fn an_inhibited_robot_refuses_help_and_calls_but_bids_on_the_fixtures_next_part() {
        let cell = CellConfig::default_cell();
        let mut helper = Society::new(&cell, 2, 0, true);
        let mut strategy = Strategy::new(2, (2, 30), 1);
        let mut s = loaded_state(0);
        s.robots[1].holding = NO_PART;
        s.tasks[0].status = TaskStatus::Waiting as u8;
        let mut inhibit = Collab::carrying(
            2,
            NO_TASK,
            Message::Inhibit {
                drive: Drive::Help,
                strength: 1.0,
            },
        );
        inhibit.header = Header::new(1, 0, 0, 0);
        // The fixture takes part 1 next.
        let heartbeat = Message::Heartbeat {
            load: 0.0,
            leader: 0,
            roles: 0,
            lacks_plans: false,
        };
        let mut next = from_fixture(heartbeat, task_id(0, 1));
        next.to = BROADCAST;
        helper.on_tick(&s, vec![inhibit, next], 0, &mut strategy);
        let _ = sent(&mut helper);
        assert_eq!(helper.stats.help_inhibited, 1);
        assert!(!helper.motivation.willing(), "{:?}", helper.motivation);
        let mut hold = from_fixture(Message::RequestHelp(Help::Hold), task_id(0, 0));
        hold.to = BROADCAST;
        let call = |part: u8| {
            let mut c = Collab::carrying(BROADCAST, task_id(0, part), Message::CallForProposals);
            c.header = Header::new(1, 1 + part as u64, 1, 0);
            c
        };
        s.header.tick = 1;
        helper.on_tick(&s, vec![hold, call(1), call(2)], 1, &mut strategy);
        let answers: BTreeMap<(u32, u32), Message> = sent(&mut helper)
            .into_iter()
            .filter_map(|c| Some(((c.to, c.task), c.message().ok()?)))
            .collect();
        assert_eq!(answers.get(&(9, task_id(0, 0))), Some(&Message::Refuse));
        assert_eq!(answers.get(&(1, task_id(0, 2))), Some(&Message::Refuse));
        assert!(
            matches!(
                answers.get(&(1, task_id(0, 1))),
                Some(Message::Propose { .. })
            ),
            "{answers:?}"
        );
        assert_eq!(
            helper.stats.unwilling, 2,
            "the hold and the call for part 2"
        );
        // A call for a holder gone cell-wide is answered all the same.
        let mut urgent = from_fixture(Message::RequestHelp(Help::Hold), task_id(0, 0));
        (urgent.to, urgent.flags) = (BROADCAST, CELL_WIDE);
        s.header.tick = 2;
        helper.on_tick(&s, vec![urgent], 2, &mut strategy);
        let offer = sent(&mut helper).into_iter().find(|c| c.to == 9);
        assert!(
            offer.is_some_and(|c| matches!(c.message(), Ok(Message::OfferHelp { .. }))),
            "{offer:?}"
        );
        // With no next part known, any call may be for it: an inhibited robot bids.
        let mut unknown = Society::new(&cell, 2, 0, true);
        s.header.tick = 0;
        unknown.on_tick(&s, vec![inhibit], 0, &mut strategy);
        s.header.tick = 1;
        unknown.on_tick(&s, vec![call(2)], 1, &mut strategy);
        let bid = sent(&mut unknown).into_iter().find(|c| c.to == 1);
        assert!(
            bid.is_some_and(|c| matches!(c.message(), Ok(Message::Propose { .. }))),
            "{bid:?}"
        );
        assert!(!unknown.motivation.willing());
    }

    #[test]
    fn an_excited_helper_with_a_later_part_offers_to_hold_and_a_rested_one_refuses() {
        let task = task_id(0, 0);
        // Robot 2 carries part 1 (due later) by the fixture, two cells from it.
        let mut s = holding_state(2);
        s.task_count = 2;
        s.robots[1].holds_fixture = 0;
        s.robots[1].holding = 1;
        s.tasks[1] = TaskState {
            part: 1,
            status: TaskStatus::Carried as u8,
            by: 2,
            ..Default::default()
        };
        for (excited, excitation, offers) in [
            (false, true, false),
            (true, true, true),
            (true, false, false),
        ] {
            let mut cell = CellConfig::default_cell();
            cell.social.excitation = excitation;
            let mut helper = Society::new(&cell, 2, 0, true);
            let mut strategy = Strategy::new(2, (2, 30), 1);
            let mut frames = Vec::new();
            if excited {
                let m = Message::Excite {
                    drive: Drive::Help,
                    strength: 1.0,
                };
                frames.push(from_fixture(m, task));
            }
            let mut request = from_fixture(Message::RequestHelp(Help::Hold), task);
            request.to = BROADCAST;
            frames.push(request);
            helper.on_tick(&s, frames, 2, &mut strategy);
            let got = sent(&mut helper)
                .into_iter()
                .find(|c| c.to == 9)
                .and_then(|c| c.message().ok());
            let case = format!("excited {excited}, excitation {excitation}: {got:?}");
            match offers {
                // One cell from the fixture, and a step to put the part down.
                true => assert_eq!(got, Some(Message::OfferHelp { cost: 2.0 }), "{case}"),
                false => assert_eq!(got, Some(Message::Refuse), "{case}"),
            }
        }
    }

    /// Part 0 waits at (10, 10); robots 1 (the leader) and 2 at home, robot 3 at
    /// `r3`.
    fn waiting_state(tick: u64, r3: [u16; 2]) -> SimState {
        let mut s = holding_state(tick);
        s.robot_count = 3;
        s.robots[0] = RobotState {
            id: 1,
            registered: 1,
            holding: NO_PART,
            x: 2,
            y: 1,
            ..Default::default()
        };
        s.robots[1].holds_fixture = 0;
        s.robots[2] = RobotState {
            id: 3,
            registered: 1,
            holding: NO_PART,
            x: r3[0],
            y: r3[1],
            ..Default::default()
        };
        s.tasks[0] = TaskState {
            part: 0,
            status: TaskStatus::Waiting as u8,
            part_x: 10,
            part_y: 10,
            ..Default::default()
        };
        s
    }

    /// What a society sent, as its peers receive it (header filled in).
    fn sent(society: &mut Society) -> Vec<Collab> {
        let me = society.me;
        std::mem::take(&mut society.outbox)
            .into_iter()
            .enumerate()
            .map(|(k, mut c)| {
                c.header = Header::new(me, k as u64, 0, 0);
                c
            })
            .collect()
    }

    #[test]
    fn criticism_that_wins_is_counted_and_moves_the_task_to_the_critic() {
        use crate::learning::experience::Phase;
        let cell = CellConfig::default_cell();
        let task = task_id(0, 0);
        let mut leader = Society::new(&cell, 1, 0, true);
        let mut leader_strategy = Strategy::new(1, (2, 1), 1);
        // Robot 3 (an opponent) knows the structure: a plan for each phase of part 0.
        let mut critic = Society::new(&cell, 3, 0, true);
        let mut strategy = Strategy::new(3, (16, 1), 1);
        for phase in [Phase::Fetch, Phase::Carry] {
            learn_a_way(&mut strategy, 5, phase);
        }
        let map = vec![0u8; 16];
        let header = MapHeader {
            width: 4,
            height: 4,
            map_seq: 1,
            ..Default::default()
        };
        strategy.on_map(&header, &map, 8, Some(5));
        assert!(strategy.plan_cost(0).is_some(), "robot 3 holds a plan");
        // The feeder delivered part 0: the leader calls, and bids itself (from
        // (2, 1): 17 to the part, 24 on to the fixture = 41).
        let mut delivered = Collab::carrying(
            BROADCAST,
            task,
            Message::InformDone {
                actions: 1.0,
                faults: 0,
                experience_used: false,
                arm_waits: 0,
            },
        );
        delivered.header = Header::new(8, 0, 1, 0);
        let far = [30, 30];
        // Robot 3 knows robot 1 leads from the tick before.
        critic.on_tick(&waiting_state(0, far), vec![], 0, &mut strategy);
        let _ = sent(&mut critic);
        leader.on_tick(
            &waiting_state(0, far),
            vec![delivered],
            0,
            &mut leader_strategy,
        );
        let call = sent(&mut leader);
        assert!(call
            .iter()
            .any(|c| c.kind() == Some(CollabKind::CallForProposals)));
        // Robot 3, far away, bids more (40 + 24 - 10 for its plan = 54) and loses.
        critic.on_tick(&waiting_state(1, far), call, 1, &mut strategy);
        let mut frames = sent(&mut critic);
        let mut reject = None;
        for tick in 2..6 {
            leader.on_tick(
                &waiting_state(tick, far),
                frames,
                tick,
                &mut leader_strategy,
            );
            frames = Vec::new();
            reject = reject.or(sent(&mut leader).into_iter().find(|c| {
                c.to == 3 && matches!(c.message(), Ok(Message::Reject { cancel: false, .. }))
            }));
        }
        let reject = reject.expect("robot 3 lost the award");
        assert_eq!(
            reject.message(),
            Ok(Message::Reject {
                price: 41.0,
                cancel: false
            })
        );
        // It has come close meanwhile: now it would bid 1 + 24 - 10 = 15.
        let near = [10, 11];
        critic.on_tick(&waiting_state(6, near), vec![reject], 6, &mut strategy);
        let criticism = sent(&mut critic);
        assert!(
            criticism
                .iter()
                .any(|c| c.message() == Ok(Message::Criticize { cost: 15.0 })),
            "{criticism:?}"
        );
        assert_eq!(critic.stats.criticized, 1);
        // The leader gives it the task.
        leader.on_tick(&waiting_state(7, near), criticism, 7, &mut leader_strategy);
        let answer = sent(&mut leader);
        assert!(
            !leader.awarded.contains(&task),
            "the leader gave its award up"
        );
        critic.on_tick(&waiting_state(8, near), answer, 8, &mut strategy);
        assert_eq!(critic.stats.criticism_won, 1);
        assert_eq!(
            critic.stats.criticism_saved, 26.0,
            "41 - 15 actions expected"
        );
        assert_eq!(critic.awarded, vec![task], "the critic does the task");
    }

    /// Who the leader (robot 1, bidding 41 from (2, 1)) gives part 0 to when
    /// robot 3, by the part, bids 25 after a task whose arm made it wait two
    /// ticks an action (10 actions, 20 moves refused as busy).
    fn winner_beside_a_slow_arm(arbitration: bool) -> u32 {
        let mut cell = CellConfig::default_cell();
        cell.social.arbitration = arbitration;
        let task = task_id(0, 0);
        let mut leader = Society::new(&cell, 1, 0, true);
        let mut strategy = Strategy::new(1, (2, 1), 1);
        let from = |sender: u32, task: u32, m: Message| {
            let mut c = Collab::carrying(1, task, m);
            c.header = Header::new(sender, 0, 1, 0);
            c
        };
        let done = |actions, arm_waits| Message::InformDone {
            actions,
            faults: 0,
            experience_used: false,
            arm_waits,
        };
        let near = [10, 11];
        let frames = vec![from(8, task, done(0.0, 0))];
        leader.on_tick(&waiting_state(0, near), frames, 0, &mut strategy);
        let _ = sent(&mut leader);
        // (It leads from its first tick on, so it hears the report on the next.)
        let mut frames = vec![
            from(3, task_id(0, 1), done(10.0, 20)),
            from(3, task, Message::Propose { cost: 25.0 }),
        ];
        for tick in 1..8 {
            leader.on_tick(&waiting_state(tick, near), frames, tick, &mut strategy);
            frames = Vec::new();
            for c in sent(&mut leader) {
                if matches!(c.message(), Ok(Message::Accept { .. })) {
                    return c.to;
                }
            }
            if leader.awarded.contains(&task) {
                return 1;
            }
        }
        panic!("part 0 was awarded to nobody");
    }

    #[test]
    fn the_leader_weighs_bids_by_the_pace_the_arbiter_measured() {
        assert_eq!(
            winner_beside_a_slow_arm(true),
            1,
            "25 actions at 3 ticks each lose to 41 at 1"
        );
        assert_eq!(
            winner_beside_a_slow_arm(false),
            3,
            "without arbitration the nearer bid wins"
        );
    }

    #[test]
    fn no_frame_makes_an_agent_panic() {
        // Whatever `collab` and `sim/state` hold, robot, fixture and feeder go on.
        let cell = CellConfig::default_cell();
        let mut rng = SplitMix64::new(12);
        let mut society = Society::new(&cell, 2, 0, true);
        let mut strategy = Strategy::new(2, (2, 30), 1);
        let map = MapHeader {
            width: 32,
            height: 32,
            map_seq: 1,
            ..Default::default()
        };
        strategy.on_map(&map, &vec![0; 32 * 32], 8, Some(0));
        let mut fixture = crate::fixture::Fixture::new(&cell, 9);
        let mut feeder = crate::feeder::Feeder::new(&cell, 8);
        for tick in 1..1500 {
            let state = random_state(&mut rng, tick);
            let due: Vec<Collab> = (0..rng.below(6)).map(|_| random_collab(&mut rng)).collect();
            let d = society.on_tick(&state, due.clone(), tick, &mut strategy);
            strategy.direct(d);
            let _ = strategy.decide(&state);
            society.outbox.clear();
            let _ = fixture.turn(&state, &due);
            let _ = feeder.turn(&state, &due);
            assert!(society.motivation.help.is_finite() && society.motivation.persist.is_finite());
        }
    }
}
