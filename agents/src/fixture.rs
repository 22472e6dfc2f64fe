//! The fixture agent: it holds the product and, as the cell's coordinator, knows
//! the order parts go in and which need a holder (its sensor, `fixture/sensor`,
//! carries that with what it feels). It keeps robots whose part is not next away
//! from its insertion point (inhibits their drive to persist, excites the next
//! part's carrier), asks for a second robot to hold when a part needs one (calls
//! for help, excites helpers waiting by it with a later part to put that down and
//! hold, accepts the nearest offer, tells the holder when the part is in), and
//! advises a carrier how to insert. How each part goes in it does not know: it
//! learns it like a robot — from how a jam felt (brought in from the wrong side,
//! tilted, stuck) it rules procedures out, and what went in it keeps, under the
//! AFS class of the work-space (its own network), so the next carrier of that part
//! on a map of that class is told at once.

use crate::brain::{Brain, Taught, Turn};
use crate::learning::experience::ExperienceStore;
use crate::robot::recognizer::Recognizer;
use crate::runtime;
use crate::social::rules::{distance, Organization};
use anyhow::Result;
use cell_shared::config::CellConfig;
use cell_shared::frames::*;
use cell_shared::lock::FolderLock;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use tracing::{info, warn};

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
    /// Calls made for the task so far (1: the first).
    round: u32,
    /// A call went cell-wide (nobody in reach answered): what is said about it
    /// is heard everywhere.
    wide: bool,
    /// The carrier was told of the call (once it was in reach).
    carrier_told: bool,
    /// Helpers excited to put their part down and hold.
    excited: BTreeSet<u32>,
}

impl HoldCall {
    /// A frame about this call to `to`, cell-wide when the call went so.
    fn say(&self, to: u32, message: Message) -> Collab {
        let mut c = Collab::carrying(to, self.task, message);
        if self.wide {
            c.flags = CELL_WIDE;
        }
        c
    }
}

/// The procedures a part may still go in by, narrowed by every jam the fixture
/// felt: brought in from the wrong side rules that side out; tilted says the side
/// was right and the turns wrong; stuck says side and turns were right.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidates {
    left: BTreeSet<Procedure>,
}

impl Default for Candidates {
    fn default() -> Self {
        Self {
            left: Procedure::all().collect(),
        }
    }
}

impl Candidates {
    /// What a jam of `kind` at `tried` rules out.
    pub fn felt(&mut self, tried: Procedure, kind: JamKind) {
        match kind {
            JamKind::Blocked => self.left.retain(|p| p.approach != tried.approach),
            JamKind::Tilted => self
                .left
                .retain(|p| p.approach == tried.approach && p.turns != tried.turns),
            JamKind::Stuck => self.left.retain(|p| {
                p.approach == tried.approach && p.turns == tried.turns && p.motion != tried.motion
            }),
            JamKind::OutOfOrder | JamKind::NeedsHold => {}
        }
    }

    /// The candidate cheapest to try next after `tried` (the same side, the same
    /// turns, first).
    pub fn best(&self, after: Option<Procedure>) -> Option<Procedure> {
        self.left.iter().copied().min_by_key(|p| match after {
            Some(t) => {
                (p.approach != t.approach) as u32 * 10
                    + ((p.turns + 4 - t.turns) % 4) as u32 * 2
                    + p.motion as u32
            }
            None => 0,
        })
    }
}

/// The attempt a sensor reports, as a procedure (none when the side is unknown).
fn tried(a: Attempt) -> Option<Procedure> {
    Some(Procedure {
        turns: a.turns % 4,
        approach: Approach::from_code(a.approach)?,
        motion: Motion::from_code(a.motion)?,
    })
}

#[derive(Debug)]
pub struct Fixture {
    pub id: u32,
    pos: [u16; 2],
    org: Organization,
    bid_window: u64,
    hold_deadline: u64,
    /// The strength of an inhibition that takes back one excitation (an excited
    /// helper not taken goes back to its work, still willing to help).
    calm: f32,
    heartbeat_every: u64,
    help_wait: u64,
    /// Whether it tells carriers how a part goes in (`social.fixture_advice`).
    advises: bool,
    episode: u32,
    excited: Option<u32>,
    inhibited: BTreeMap<u32, u64>,
    call: Option<HoldCall>,
    /// The latest of its sensor.
    sensor: Option<FixtureSensor>,
    /// Its recognition of the work-space, and what it learnt per class.
    recognizer: Recognizer,
    knowledge: ExperienceStore,
    class: Option<u32>,
    map: (Vec<u8>, u16, u16),
    agent_dir: Option<PathBuf>,
    dirty: bool,
    /// What is left to try for each part of this episode.
    candidates: BTreeMap<u8, Candidates>,
    /// Tick of the last jam advised on, and of the last insertion learnt from.
    advised_jam: Option<u64>,
    learnt_insert: Option<u64>,
    /// The carrier and part told already how it goes in, at the point.
    told: Option<(u32, u8)>,
    /// The next task its last heartbeat named.
    announced_next: Option<u32>,
    /// The group its first call for a holder goes to (its first group; none with
    /// the range and group rules off).
    crew: Option<u32>,
    pub stats: SocialState,
}

impl Fixture {
    /// The fixture `id` of `cell`, with nothing learnt and nothing kept.
    pub fn new(cell: &CellConfig, id: u32) -> Self {
        let recognizer = Recognizer::in_memory(cell, None).unwrap_or_else(|_| {
            Recognizer::in_memory(&CellConfig::default_cell(), None)
                .expect("the default cell's recognition starts")
        });
        Self::with(cell, id, recognizer, ExperienceStore::empty(), None)
    }

    /// The fixture `id` of `cell` from what it keeps in `agent_dir` (its network and
    /// what it learnt of how parts go in).
    pub fn open(
        cell: &CellConfig,
        cell_file: Option<&Path>,
        id: u32,
        agent_dir: &Path,
    ) -> Result<Self> {
        let recognizer = Recognizer::open(cell, cell_file, agent_dir)?;
        let (knowledge, note) = ExperienceStore::open(agent_dir);
        if let Some(note) = note {
            warn!("{note}");
        }
        info!(
            "knows how parts go in on {} classes",
            knowledge.classes.len()
        );
        Ok(Self::with(
            cell,
            id,
            recognizer,
            knowledge,
            Some(agent_dir.to_path_buf()),
        ))
    }

    fn with(
        cell: &CellConfig,
        id: u32,
        recognizer: Recognizer,
        knowledge: ExperienceStore,
        agent_dir: Option<PathBuf>,
    ) -> Self {
        let org = Organization::new(cell);
        let roles = org.permissions(id).map_or(0, |p| p.role_bits());
        Self {
            id,
            pos: [cell.fixture.x, cell.fixture.y],
            org,
            bid_window: cell.social.window_ticks(&cell.clock),
            hold_deadline: cell.social.stall_ticks as u64,
            calm: cell.social.motivation.calming_strength() as f32,
            heartbeat_every: cell.social.heartbeat_every.max(1) as u64,
            help_wait: cell.social.help_wait as u64,
            advises: cell.social.fixture_advice,
            crew: cell
                .agents
                .iter()
                .find(|a| a.id == id)
                .and_then(|a| a.groups.first().copied())
                .filter(|_| cell.social.range_rule),
            episode: u32::MAX,
            excited: None,
            inhibited: BTreeMap::new(),
            call: None,
            sensor: None,
            recognizer,
            knowledge,
            class: None,
            map: (Vec::new(), 0, 0),
            agent_dir,
            dirty: false,
            candidates: BTreeMap::new(),
            advised_jam: None,
            learnt_insert: None,
            told: None,
            announced_next: None,
            stats: SocialState::new(roles),
        }
    }

    /// What it knows of how parts go in.
    pub fn knowledge(&self) -> &ExperienceStore {
        &self.knowledge
    }

    fn say(&mut self, c: Collab, out: &mut Vec<Collab>) {
        self.org
            .send(self.id, self.pos, c, None, &mut self.stats, out);
    }

    fn msg(to: u32, task: u32, message: Message) -> Collab {
        Collab::carrying(to, task, message)
    }

    /// The procedure it knows `part` goes in by on this map's class.
    fn known(&self, part: u8) -> Option<Procedure> {
        self.knowledge
            .class(self.class?)?
            .procedures
            .get(&part)
            .copied()
    }

    pub fn turn(&mut self, state: &SimState, due: &[Collab]) -> Turn {
        let mut out = Vec::new();
        let tick = state.header.tick;
        if state.episode != self.episode {
            self.episode = state.episode;
            self.call = None;
            self.excited = None;
            self.inhibited.clear();
            self.candidates.clear();
            self.told = None;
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
                if let Message::OfferHelp { cost } = message {
                    call.offers.insert(f.header.sender, cost);
                }
            }
        }
        // Its sensor of this tick (it comes just before the state).
        if let Some(sensor) = self.sensor.filter(|s| s.episode == state.episode) {
            self.learn(&sensor);
            self.guard_order(state, &sensor, tick, &mut out);
            self.advise(state, &sensor, &mut out);
            self.call_holder(state, &sensor, tick, &mut out);
        }
        // Its heartbeat names the part it takes next: at once when that changes.
        let next_changed = self.announced_next != Some(self.stats.task);
        if tick.is_multiple_of(self.heartbeat_every) || next_changed {
            self.announced_next = Some(self.stats.task);
            let hb = Message::Heartbeat {
                load: 0.0,
                leader: 0,
                roles: 0,
                lacks_plans: false,
            };
            let hb = Self::msg(BROADCAST, self.stats.task, hb);
            self.say(hb, &mut out);
        }
        self.save();
        Turn {
            kind: Some(CommandKind::Noop),
            collab: out,
            social: tick
                .is_multiple_of(self.heartbeat_every)
                .then_some(self.stats),
            ..Default::default()
        }
    }

    /// A part went in: how it went in is kept for its class.
    fn learn(&mut self, sensor: &FixtureSensor) {
        if sensor.inserted == NO_PART || self.learnt_insert == Some(sensor.inserted_tick) {
            return;
        }
        self.learnt_insert = Some(sensor.inserted_tick);
        let (Some(class), Some(p)) = (self.class, tried(sensor.inserted_attempt)) else {
            return;
        };
        let (cells, w, h) = &self.map;
        if self
            .knowledge
            .learn_procedure(class, (cells, *w, *h), sensor.inserted, p)
        {
            info!("part {} goes in by {p:?} on class {class}", sensor.inserted);
            self.dirty = true;
        }
    }

    fn save(&mut self) {
        let Some(dir) = self.agent_dir.as_ref().filter(|_| self.dirty) else {
            return;
        };
        self.dirty = false;
        if let Err(e) = self.knowledge.save(dir) {
            warn!("cannot save what the fixture learnt: {e}");
        }
    }

    /// The next part's carrier is excited to come; carriers of later parts near
    /// the insertion point are inhibited until their turn.
    fn guard_order(
        &mut self,
        state: &SimState,
        sensor: &FixtureSensor,
        tick: u64,
        out: &mut Vec<Collab>,
    ) {
        let next = state.tasks().iter().find(|t| t.part == sensor.next_part);
        self.stats.task = next.map_or(NO_TASK, |t| task_id(state.episode, t.part));
        if let Some(t) =
            next.filter(|t| TaskStatus::from_code(t.status) == Some(TaskStatus::Carried))
        {
            let task = task_id(state.episode, t.part);
            // Said once the carrier is in reach (at the part's slot it may not be).
            if self.excited != Some(task) && self.hears(state, t.by) {
                self.excited = Some(task);
                let m = Message::Excite {
                    drive: Drive::Persist,
                    strength: 1.0,
                };
                self.say(Self::msg(t.by, task, m), out);
            }
        }
        for t in state.tasks() {
            if t.part == sensor.next_part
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

    /// How to insert: a carrier that brings a part it knows the procedure of is
    /// told it at once; after a jam (advised once, while advice still helps) the
    /// carrier is told the cheapest procedure the jams left, or to take a part
    /// that is not next away.
    fn advise(&mut self, state: &SimState, sensor: &FixtureSensor, out: &mut Vec<Collab>) {
        let help = |part: u8, h: Help| (task_id(state.episode, part), Message::RequestHelp(h));
        if sensor.part != NO_PART && self.told != Some((sensor.carrier, sensor.part)) {
            self.told = Some((sensor.carrier, sensor.part));
            if let Some(p) = self
                .known(sensor.part)
                .filter(|_| self.advises && sensor.part == sensor.next_part)
            {
                let (task, m) = help(sensor.part, Help::Insert(p));
                self.say(Self::msg(sensor.carrier, task, m), out);
                self.stats.helped += 1;
            }
        }
        let Some(kind) = JamKind::from_code(sensor.jam) else {
            return;
        };
        let jam = sensor.jam_tick;
        let part = sensor.jam_part;
        let fresh = state.header.tick <= jam + 1 + self.help_wait;
        // A part brought out of order and still held there is in the next one's
        // way however old the jam: a fixture that was away when it happened (cut
        // off, started again) still has it taken away, or the two wait for ever.
        let in_the_way = kind == JamKind::OutOfOrder
            && part != sensor.next_part
            && state.tasks().iter().any(|t| {
                t.part == part
                    && t.by == sensor.jam_robot
                    && TaskStatus::from_code(t.status) == Some(TaskStatus::Carried)
            });
        if self.advised_jam == Some(jam) || !(fresh || in_the_way) {
            return;
        }
        self.advised_jam = Some(jam);
        let advice = match kind {
            JamKind::OutOfOrder => Some(Help::Remove),
            JamKind::NeedsHold => None,
            JamKind::Blocked | JamKind::Tilted | JamKind::Stuck => {
                let attempt = tried(sensor.attempt);
                let c = self.candidates.entry(part).or_default();
                if let Some(t) = attempt {
                    c.felt(t, kind);
                }
                c.best(attempt).map(Help::Insert).filter(|_| self.advises)
            }
        };
        if let Some(h) = advice {
            let (task, m) = help(part, h);
            self.say(Self::msg(sensor.jam_robot, task, m), out);
        }
    }

    /// A part that needs a holder is on its way or at the insertion point: call
    /// for one, accept the nearest offer, call again when the holder does not come
    /// or leaves; tell the holder when the part is in.
    fn call_holder(
        &mut self,
        state: &SimState,
        sensor: &FixtureSensor,
        tick: u64,
        out: &mut Vec<Collab>,
    ) {
        if let Some(call) = self.call.clone() {
            let t = state.tasks().iter().find(|t| t.part == call.part);
            if t.is_none_or(|t| TaskStatus::from_code(t.status) == Some(TaskStatus::Inserted)) {
                if let Some((holder, _)) = call.holder {
                    let done = Message::InformDone {
                        actions: 0.0,
                        faults: 0,
                        experience_used: false,
                        arm_waits: 0,
                    };
                    self.say(call.say(holder, done), out);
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
                    self.say(call.say(holder, cancel), out);
                }
                self.call = None;
                return;
            }
            if let Some(t) = t {
                self.tell_carrier(state, t.by, out);
            }
            match call.holder {
                None if tick >= call.opened + self.bid_window => {
                    let best = call
                        .offers
                        .iter()
                        .filter(|(id, _)| {
                            state
                                .robot(**id)
                                // An excited helper puts its own part down first.
                                .is_some_and(|r| {
                                    r.registered == 1
                                        && r.holding != call.part
                                        && (r.holding == NO_PART || call.excited.contains(id))
                                })
                        })
                        .min_by(|a, b| a.1.total_cmp(b.1).then(a.0.cmp(b.0)))
                        .map(|(id, _)| *id);
                    match best {
                        Some(holder) => {
                            let m = call.say(holder, Message::Accept { price: 0.0 });
                            self.say(m, out);
                            for &other in call.offers.keys().filter(|&&o| o != holder) {
                                let reject = Message::Reject {
                                    price: 0.0,
                                    cancel: false,
                                };
                                self.say(call.say(other, reject), out);
                            }
                            // Busy with this part now: the helpers excited for it and
                            // not taken go back to their own work.
                            for &other in call.excited.iter().filter(|&&o| o != holder) {
                                let calm = Message::Inhibit {
                                    drive: Drive::Help,
                                    strength: self.calm,
                                };
                                self.say(call.say(other, calm), out);
                            }
                            self.stats.helped += 1;
                            self.call = Some(HoldCall {
                                holder: Some((holder, tick)),
                                ..call
                            });
                        }
                        None => self.open_call(state, call.task, call.part, out),
                    }
                }
                Some((holder, since)) => {
                    let r = state.robot(holder);
                    let gone = r.is_none_or(|r| r.registered == 0);
                    let late = r.is_some_and(|r| r.holds_fixture == 0)
                        && tick >= since + self.hold_deadline;
                    if gone || late {
                        self.open_call(state, call.task, call.part, out);
                    }
                }
                None => {}
            }
            return;
        }
        let wanted = state.tasks().iter().find(|t| {
            t.part == sensor.next_part
                && sensor.needs_hold(t.part)
                && TaskStatus::from_code(t.status) == Some(TaskStatus::Carried)
        });
        if let Some(t) = wanted {
            self.open_call(state, task_id(state.episode, t.part), t.part, out);
            self.tell_carrier(state, t.by, out);
        }
    }

    /// Whether `robot`, where `state` has it, and the fixture hear each other.
    fn hears(&self, state: &SimState, robot: u32) -> bool {
        state
            .robot(robot)
            .is_some_and(|r| self.org.in_reach(self.id, self.pos, robot, [r.x, r.y]))
    }

    /// The carrier of the part called for hears of the call too, crew or not, once
    /// it is in reach (it then waits for the holder at the insertion point).
    fn tell_carrier(&mut self, state: &SimState, carrier: u32, out: &mut Vec<Collab>) {
        let near = self.hears(state, carrier);
        let Some(call) = self.call.as_mut() else {
            return;
        };
        if call.carrier_told || !(near || call.wide) {
            return;
        }
        call.carrier_told = true;
        let m = call.say(carrier, Message::RequestHelp(Help::Hold));
        self.say(m, out);
    }

    /// Helpers in reach that carry a part other than `part` and wait near the
    /// insertion point (its guard stops them there).
    fn waiting_helpers(&self, state: &SimState, part: u8) -> BTreeSet<u32> {
        state
            .robots()
            .iter()
            .filter(|r| r.registered == 1 && r.holding != NO_PART && r.holding != part)
            .filter(|r| distance([r.x, r.y], self.pos) <= GUARD && self.hears(state, r.id))
            .filter(|r| {
                self.org
                    .permissions(r.id)
                    .is_some_and(|p| p.send.contains(&CollabKind::OfferHelp))
            })
            .map(|r| r.id)
            .collect()
    }

    /// Calls for a holder for `task`: the first call to the crew (when the fixture
    /// has one), a call again to every robot in reach, and one after that, when
    /// nobody in reach answered, to every robot of the cell.
    ///
    /// With every call the helpers waiting near it with a later part are excited
    /// to help (they put that part down and offer) and hear it.
    fn open_call(&mut self, state: &SimState, task: u32, part: u8, out: &mut Vec<Collab>) {
        let tick = state.header.tick;
        let before = self.call.as_ref().filter(|c| c.task == task);
        let round = before.map_or(1, |c| c.round + 1);
        let carrier_told = before.is_some_and(|c| c.carrier_told);
        let in_reach_rounds = if self.crew.is_some() { 2 } else { 1 };
        // Offers that came late for this task's last call still count.
        let offers = self
            .call
            .take()
            .filter(|c| c.task == task)
            .map(|c| c.offers)
            .unwrap_or_default();
        let mut call = HoldCall {
            task,
            part,
            opened: tick,
            offers,
            holder: None,
            round,
            wide: round > in_reach_rounds,
            carrier_told,
            excited: BTreeSet::new(),
        };
        call.excited = self.waiting_helpers(state, part);
        for &robot in &call.excited {
            let m = Message::Excite {
                drive: Drive::Help,
                strength: 1.0,
            };
            self.say(call.say(robot, m), out);
        }
        let mut frame = call.say(BROADCAST, Message::RequestHelp(Help::Hold));
        if let (1, Some(crew)) = (round, self.crew) {
            frame.group = crew;
            // The excited ones hear the crew's call too.
            for &robot in &call.excited {
                if !self.org.in_group(robot, crew) {
                    self.say(call.say(robot, Message::RequestHelp(Help::Hold)), out);
                }
            }
        }
        self.call = Some(call);
        self.say(frame, out);
    }
}

impl Brain for Fixture {
    fn social(&self) -> Option<SocialState> {
        Some(self.stats)
    }

    fn on_map(&mut self, h: &MapHeader, cells: &[u8]) -> Result<Option<crate::brain::VisionOut>> {
        self.class = match self.recognizer.present(cells) {
            Ok((p, _)) => Some(p.class as u32),
            Err(e) => {
                warn!("cannot recognize map {}: {e}", h.map_seq);
                None
            }
        };
        self.map = (cells.to_vec(), h.width, h.height);
        Ok(None)
    }

    fn on_sensor(&mut self, s: &FixtureSensor) {
        self.sensor = Some(*s);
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

/// Runs the fixture `id` of `cell` until SIGINT or SIGTERM, keeping what it learns
/// in `agent_dir`.
pub fn run(cell: CellConfig, cell_file: Option<&Path>, id: u32, agent_dir: &Path) -> Result<()> {
    let _lock = FolderLock::acquire(agent_dir)?;
    let mut fixture = Fixture::open(&cell, cell_file, id, agent_dir)?;
    let name = cell
        .agent(id)
        .map(|a| a.name())
        .unwrap_or_else(|| format!("fixture-{id}"));
    runtime::run(&cell, id, &name, &mut fixture)
}

#[cfg(test)]
mod tests;
