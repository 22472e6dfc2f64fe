//! The robot's problem-solving strategy: simple general procedures tried step by
//! step, with experience in front of them. Fetch the part (the one the order
//! learnt puts first), carry it to the fixture, insert it — "insert a misaligned
//! part": another motion, a turn, another side, until it goes in (`insertion`);
//! a part that is not the fixture's next is put down beside it and another
//! fetched; one that needs a holder waits for one. The way there is the learning
//! engine's (trial and error, what is solid learned from collisions, values kept
//! per class and goal) or, when the map's class has a plan for this part and
//! phase, the plan's, shifted onto the map and repaired by the engine where it
//! fails. Finished phases, the procedure that worked, the order seen and the
//! holders needed become experience of the class.

use super::belief::{Belief, Voxel};
use super::insertion::{InsertionSearch, Step};
use super::tracker::{PhaseTracker, TaskReport, TaskStats};
use crate::learning::align::{best_shift, overlap};
use crate::learning::engine::{Engine, MOVES};
use crate::learning::experience::{ExperienceStore, Hidden, Phase, PhaseResult};
use crate::learning::synthesis::{shortcut, synthesize_shortest};
use cell_shared::frames::*;
use cell_shared::rng::SplitMix64;
use std::collections::{BTreeMap, BTreeSet, VecDeque};

/// What the social layer asks of the strategy, tick by tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Directives {
    /// Parts of this episode awarded to the robot, in award order.
    pub awarded: Vec<u8>,
    /// The fixture accepted the robot as holder of this part.
    pub hold_for: Option<u8>,
    /// Parts of this episode the fixture called a holder for.
    pub hold_called: Vec<u8>,
    /// The part the fixture said it takes next (the coordinator knows the order).
    pub next_part: Option<u8>,
    /// Motivation to persist is too low: stop the current action.
    pub stopped: bool,
    /// The fixture's advice for the part held at its insertion point.
    pub advice: Option<Advice>,
    /// The cell has a fixture agent: it knows the insertion order and advises on
    /// jams (the robot waits a little for its advice); without one the robot finds
    /// the order and the procedures by trying.
    pub fixture_agent: bool,
    /// Ticks a jammed robot waits for advice before its own procedure.
    pub help_wait: u32,
}

/// What the fixture advised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Advice {
    /// Insert it this way.
    Insert(Procedure),
    /// Take it away from the insertion point (it is not the next).
    StandClear,
}

/// A decided command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decision {
    pub kind: CommandKind,
    pub d: [i8; 3],
    pub arg: i8,
}

impl Decision {
    fn of(kind: CommandKind) -> Self {
        Self {
            kind,
            d: [0; 3],
            arg: 0,
        }
    }

    fn step(d: [i8; 3]) -> Self {
        Self {
            kind: CommandKind::Move,
            d,
            arg: 0,
        }
    }
}

/// Keys from here up hold experience refiled after an initiation that no new
/// class took (see [`Strategy::refile`]).
const REFILED_BASE: u32 = u32::MAX - 1_000_000;
/// Ticks without progress after which the robot tries a random move.
const STALL_TICKS: u32 = 12;
/// Commands remembered for their feedback (answers come within a few ticks).
const SENT_KEPT: usize = 32;
/// Share of moves made at random while searching without a plan (exploration).
const EXPLORE: f64 = 0.02;
/// Faults while following a plan after which the plan is given up for the phase.
const PLAN_GIVE_UP: u32 = 4;
/// Moves without reaching the plan's next voxel after which it is given up.
const PLAN_PATIENCE: u32 = 24;
/// How far (cells) a new map is searched for the shift onto a class prototype.
const ALIGN_REACH: i32 = 4;
/// Overlap (shared ÷ either obstacle cells) of the shifted prototype and the map
/// from which the map is taken for the class's structure itself (measured: shifted
/// and reshaped variants lay over their base at 0.87–1.0, turned ones at 0.4–0.6).
const TRUST_OVERLAP: f64 = 0.8;

/// One robot's decision maker. Pure: feed it feedback and state, it answers with
/// the next command.
#[derive(Debug, Clone)]
pub struct Strategy {
    pub id: u32,
    home: (u16, u16),
    rng: SplitMix64,
    belief: Option<Belief>,
    map_seq: u64,
    /// The last decision, until its command goes out.
    unsent: Option<Decision>,
    /// Commands sent, newest last, by sequence number: feedback is learnt from as
    /// the answer to the command it names (in real time, under load, that can be
    /// an older one than the last; taking the last for it walls in free voxels).
    sent: VecDeque<(u64, Decision)>,
    /// The side the gripper came into its voxel from (its last move).
    came: Option<Approach>,
    /// The search for how the part in hand goes in.
    insertion: Option<InsertionSearch>,
    /// Parts that jammed as not the fixture's next, since the last went in.
    not_next: BTreeSet<u8>,
    /// Parts of this map that need a holder.
    needs_holder: BTreeSet<u8>,
    /// Parts in the order they went in on this map, as seen.
    inserted_seen: Vec<u8>,
    /// Where each part first lay this episode (its slot).
    slots: BTreeMap<u8, Voxel>,
    /// How the part about to be grasped lies (its quarter turns, as seen).
    grasped_rot: u8,
    /// Procedures, order or holders learnt since the last call (for teaching).
    known_changed: bool,
    /// A robot got in the way: step aside at random next.
    dodge: bool,
    stalled: u32,
    /// The trial-and-error engine of the current class (values per goal, in the
    /// class prototype's frame), and those of the other classes met.
    engine: Engine,
    engines: BTreeMap<u32, Engine>,
    /// Plans that worked, by class.
    experience: ExperienceStore,
    /// The current map, its class, and its shift onto the class prototype.
    map_cells: Vec<u8>,
    class: Option<u32>,
    shift: (i32, i32),
    episode: u32,
    tracker: Option<PhaseTracker>,
    /// The task under way: its part and counts.
    task: Option<(u8, TaskStats)>,
    /// Counts of parts of this map put down before they went in.
    set_aside: BTreeMap<u8, TaskStats>,
    reports: Vec<TaskReport>,
    dirty: bool,
    /// Plans stored or improved since the last call (for teaching).
    learned: Vec<(u32, u8, Phase)>,
    social: Directives,
    /// Commands queued by advice, sent before anything else.
    advised: Vec<Decision>,
    /// Ticks waited for advice since the last jam (`None`: not waiting).
    jam_wait: Option<u32>,
    /// Ticks waited at the insertion point for a holder the fixture did not call.
    holder_wait: Option<u32>,
    /// The spot beside the fixture this robot goes to hold from (kept, so the
    /// engine learns the way to one goal).
    hold_spot: Option<Voxel>,
    /// The last command was help (holding, or on the way to hold): its outcome
    /// is not the task's.
    helping: bool,
    /// The map is its class's structure (the prototype, shifted, lays over it, or
    /// it is the class's first map): what experience holds of the structure is
    /// believed, and what this map shows is filed under the class.
    trusted: bool,
    /// What the top view hides found since it was last taught: in the class
    /// prototype's frame when the map is trusted, else in the map's own.
    hidden_news: Hidden,
    /// The map was aligned with its class's prototype (the class had experience
    /// when the map came, or was taught some since).
    aligned: bool,
    /// The fixture's own voxel (a way never passes through it).
    fixture: Option<Voxel>,
}

impl Strategy {
    pub fn new(id: u32, home: (u16, u16), seed: u64) -> Self {
        Self {
            id,
            home,
            rng: Self::rng_of(id, seed),
            belief: None,
            map_seq: 0,
            unsent: None,
            sent: VecDeque::new(),
            came: None,
            insertion: None,
            not_next: BTreeSet::new(),
            needs_holder: BTreeSet::new(),
            inserted_seen: Vec::new(),
            slots: BTreeMap::new(),
            grasped_rot: 0,
            known_changed: false,
            dodge: false,
            stalled: 0,
            engine: Engine::default(),
            engines: BTreeMap::new(),
            experience: ExperienceStore::empty(),
            map_cells: Vec::new(),
            class: None,
            shift: (0, 0),
            episode: 0,
            tracker: None,
            task: None,
            set_aside: BTreeMap::new(),
            reports: Vec::new(),
            dirty: false,
            learned: Vec::new(),
            social: Directives::default(),
            advised: Vec::new(),
            jam_wait: None,
            holder_wait: None,
            hold_spot: None,
            helping: false,
            trusted: false,
            hidden_news: Hidden::default(),
            aligned: false,
            fixture: None,
        }
    }

    fn rng_of(id: u32, seed: u64) -> SplitMix64 {
        SplitMix64::new(seed).fork(0x0B07_0000 + id as u64)
    }

    /// Its random choices (exploration, ways out of a stall) start again from
    /// `seed`: two robots compared on one task differ then only in what they know.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = Self::rng_of(self.id, seed);
    }

    /// The social layer's directives for this tick. New advice replaces queued advice.
    pub fn direct(&mut self, mut d: Directives) {
        if let Some(a) = d.advice.take() {
            self.jam_wait = None;
            match a {
                Advice::Insert(p) => {
                    self.advised.clear();
                    if let Some(s) = &mut self.insertion {
                        s.advise(p);
                    }
                }
                Advice::StandClear => self.advised = vec![Decision::step([0, 0, 1])],
            }
        }
        self.social = d;
    }

    /// The task under way: its part, if any.
    pub fn current_part(&self) -> Option<u8> {
        self.task.as_ref().map(|(p, _)| *p)
    }

    /// The class of the current map, if recognized.
    pub fn class(&self) -> Option<u32> {
        self.class
    }

    /// Cost (moves) of the stored plans of `part` in the current class, if both
    /// phases have one.
    pub fn plan_cost(&self, part: u8) -> Option<u32> {
        let c = self.experience.class(self.class?)?;
        Some(c.plan(part, Phase::Fetch)?.cost + c.plan(part, Phase::Carry)?.cost)
    }

    /// The network was trained again (the live cell's initiation): every class of
    /// experience is filed under the class `class_of` its prototype now has, and
    /// what is kept per class (the engines' values, the current class, plans still
    /// to teach) follows. A prototype no class takes, or whose new class another
    /// prototype took first, keeps its experience under a key of its own from
    /// the top of the range, where it is still found by overlap. Returns the
    /// old → new keys.
    pub fn refile(&mut self, class_of: impl Fn(&[u8]) -> Option<u32>) -> BTreeMap<u32, u32> {
        let old = std::mem::take(&mut self.experience.classes);
        let mut moved = BTreeMap::new();
        let mut own = u32::MAX;
        for (c, known) in old {
            let k = class_of(&known.prototype_cells())
                .filter(|k| !self.experience.classes.contains_key(k) && *k < REFILED_BASE)
                .unwrap_or_else(|| {
                    own -= 1;
                    own
                });
            moved.insert(c, k);
            self.experience.classes.insert(k, known);
        }
        self.engines = std::mem::take(&mut self.engines)
            .into_iter()
            .filter_map(|(c, e)| moved.get(&c).map(|&k| (k, e)))
            .collect();
        self.class = self.class.and_then(|c| moved.get(&c).copied());
        self.learned = std::mem::take(&mut self.learned)
            .into_iter()
            .filter_map(|(c, p, ph)| moved.get(&c).map(|&k| (k, p, ph)))
            .collect();
        self.dirty = true;
        moved
    }

    /// Plans stored or improved since the last call: (class, part, phase).
    pub fn take_learned(&mut self) -> Vec<(u32, u8, Phase)> {
        std::mem::take(&mut self.learned)
    }

    /// Whether procedures, the order or holders were learnt since the last call.
    pub fn take_known_changed(&mut self) -> bool {
        std::mem::take(&mut self.known_changed)
    }

    pub fn experience_mut(&mut self) -> &mut ExperienceStore {
        self.dirty = true;
        &mut self.experience
    }

    /// Starts from stored experience.
    pub fn with_experience(mut self, experience: ExperienceStore) -> Self {
        self.experience = experience;
        self
    }

    pub fn experience(&self) -> &ExperienceStore {
        &self.experience
    }

    /// Whether the experience changed since it was last taken.
    pub fn dirty(&self) -> bool {
        self.dirty
    }

    /// Whether the experience changed since the last call (then save it).
    pub fn take_dirty(&mut self) -> bool {
        std::mem::take(&mut self.dirty)
    }

    /// Tasks finished since the last call.
    pub fn take_reports(&mut self) -> Vec<TaskReport> {
        std::mem::take(&mut self.reports)
    }

    /// A new work-space map and its recognized class: the belief starts again from
    /// its top view; experience of the class is anchored by aligning the map with
    /// the class prototype. (The runtime hands each map over once; a new sim
    /// counts maps from 1 again.)
    pub fn on_map(&mut self, header: &MapHeader, cells: &[u8], z_levels: u16, class: Option<u32>) {
        self.map_seq = header.map_seq;
        self.episode = header.episode;
        self.belief = Some(Belief::new(header.width, header.height, z_levels, cells));
        self.map_cells = cells.to_vec();
        // The engine of the class met before (what it learnt is kept per class).
        let old = std::mem::take(&mut self.engine);
        if let Some(c) = self.class {
            self.engines.insert(c, old);
        }
        // A class the network has just made (or one with no experience) may be a
        // known structure moved further than the network recognizes: the
        // experience of the class whose prototype lays over the map is used.
        let class = match class.filter(|c| self.experience.class(*c).is_none()) {
            Some(_) => self.laid_over(header, cells).or(class),
            None => class,
        };
        self.engine = class
            .and_then(|c| self.engines.remove(&c))
            .unwrap_or_default();
        self.class = class;
        self.tracker = None;
        self.task = None;
        self.set_aside.clear();
        self.insertion = None;
        self.holder_wait = None;
        self.not_next.clear();
        self.inserted_seen.clear();
        self.slots.clear();
        self.needs_holder = class
            .and_then(|c| self.experience.class(c))
            .map(|c| c.holders.clone())
            .unwrap_or_default();
        self.shift = match class.and_then(|c| self.experience.class(c)) {
            Some(known) if (known.width, known.height) == (header.width, header.height) => {
                best_shift(
                    &known.prototype_cells(),
                    cells,
                    header.width as usize,
                    header.height as usize,
                    ALIGN_REACH,
                )
            }
            _ => (0, 0),
        };
        self.engine.set_frame(self.shift);
        self.hidden_news = Hidden::default();
        self.aligned = class.is_some_and(|c| self.experience.class(c).is_some());
        self.trusted = self.lays_over();
        self.remember_ways();
    }

    /// The class with experience whose prototype, at its shift of best overlap,
    /// lays over `cells` (overlap ≥ [`TRUST_OVERLAP`]), the best one if several.
    fn laid_over(&self, header: &MapHeader, cells: &[u8]) -> Option<u32> {
        let (w, h) = (header.width as usize, header.height as usize);
        self.experience
            .classes
            .iter()
            .filter(|(_, c)| (c.width, c.height) == (header.width, header.height))
            .map(|(&k, c)| {
                let proto = c.prototype_cells();
                let shift = best_shift(&proto, cells, w, h, ALIGN_REACH);
                (k, overlap(&proto, cells, w, h, shift))
            })
            .filter(|&(_, o)| o >= TRUST_OVERLAP)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, _)| k)
    }

    /// Whether the map is its class's structure: the class's prototype, shifted,
    /// lays over it, or the class has no experience yet (this map will be its
    /// prototype). A merely similar map (turned, say) is not: its class's ways
    /// are hints to repair, not facts.
    fn lays_over(&self) -> bool {
        let (Some(class), Some(b)) = (self.class, &self.belief) else {
            return false;
        };
        match self.experience.class(class) {
            None => true,
            Some(known) => {
                (known.width, known.height) == (b.width, b.height)
                    && overlap(
                        &known.prototype_cells(),
                        &self.map_cells,
                        b.width as usize,
                        b.height as usize,
                        self.shift,
                    ) >= TRUST_OVERLAP
            }
        }
    }

    /// When the map is the class's structure, what experience holds of it is
    /// believed: the voxels the class's ways pass through and those found free
    /// under what the top view shows are free (whichever part or robot they were
    /// learnt for, they show where the structure lets a gripper through), those
    /// found solid are avoided.
    fn remember_ways(&mut self) {
        let (Some(known), Some(b), true) = (
            self.class.and_then(|c| self.experience.class(c)),
            &mut self.belief,
            self.trusted,
        ) else {
            return;
        };
        let (dx, dy) = self.shift;
        let onto = |&(x, y, z): &Voxel| {
            let (nx, ny) = (x as i32 + dx, y as i32 + dy);
            (nx >= 0 && ny >= 0).then_some((nx as u16, ny as u16, z))
        };
        let ways = known.plans.iter().flat_map(|(_, plan)| plan.path.iter());
        b.remember(
            ways.chain(&known.hidden.free).filter_map(onto),
            known.hidden.solid.iter().filter_map(onto),
        );
    }

    /// Voxel `v` of this map was found solid (`true`) or free: filed, in the
    /// prototype's frame, under the class when the map is its structure.
    fn learn_voxel(&mut self, (x, y, z): Voxel, solid: bool) {
        if !self.trusted {
            self.hidden_news.found((x, y, z), solid);
            return;
        }
        let (Some(class), Some(b)) = (self.class, &self.belief) else {
            return;
        };
        let (px, py) = (x as i32 - self.shift.0, y as i32 - self.shift.1);
        if px < 0 || py < 0 || px >= b.width as i32 || py >= b.height as i32 {
            return;
        }
        let map = (self.map_cells.as_slice(), b.width, b.height);
        let v = (px as u16, py as u16, z);
        if self.experience.learn_hidden(class, map, v, solid) {
            self.dirty = true;
            self.hidden_news.found(v, solid);
        }
    }

    /// What the top view hides found since the last call (`None`: nothing): it
    /// is taught on the tick it is found, since the other robots search the same
    /// structure now (teaching it in batches of 4 or 8 voxels cost the team 6 %
    /// and 18 % more trials). In the class prototype's frame when the map is
    /// [`Self::trusted`], else in this map's.
    pub fn take_hidden_news(&mut self) -> Option<Hidden> {
        let news = std::mem::take(&mut self.hidden_news);
        (!news.solid.is_empty() || !news.free.is_empty()).then_some(news)
    }

    /// Whether the map is its class's structure (what it shows is filed under
    /// the class); otherwise what it shows holds for this map alone.
    pub fn trusted(&self) -> bool {
        self.trusted
    }

    /// This map: width, height, cells.
    pub fn map(&self) -> Option<(u16, u16, &[u8])> {
        let b = self.belief.as_ref()?;
        Some((b.width, b.height, &self.map_cells))
    }

    /// Another robot found `hidden` on `map`: believed (as experience is) when
    /// it is this robot's map too. Returns whether it was.
    pub fn found_by_another(&mut self, map: &[u8], hidden: &Hidden) -> bool {
        let Some(b) = self
            .belief
            .as_mut()
            .filter(|_| map == self.map_cells.as_slice())
        else {
            return false;
        };
        b.remember(hidden.free.iter().copied(), hidden.solid.iter().copied());
        true
    }

    /// Plans were taught for the current class: the map is aligned with the
    /// class prototype again, and a phase under way without a plan follows the
    /// taught one from here (what it went through so far stays its record, so
    /// the phase is still filed whole).
    pub fn taught(&mut self) {
        let Some(known) = self.class.and_then(|c| self.experience.class(c)) else {
            return;
        };
        self.needs_holder.extend(known.holders.iter().copied());
        let Some(b) = &self.belief else { return };
        // The prototype of a class never changes: aligned once, aligned for good.
        if !self.aligned && (known.width, known.height) == (b.width, b.height) {
            self.shift = best_shift(
                &known.prototype_cells(),
                &self.map_cells,
                b.width as usize,
                b.height as usize,
                ALIGN_REACH,
            );
            self.engine.set_frame(self.shift);
            self.aligned = true;
            self.trusted = self.lays_over();
        }
        self.remember_ways();
        let Some((part, phase)) = self
            .tracker
            .as_ref()
            .filter(|t| t.plan.is_none() && !t.abandoned)
            .map(|t| (t.part, t.phase))
        else {
            return;
        };
        let here = self
            .tracker
            .as_ref()
            .and_then(|t| t.trajectory.last().copied());
        let plan = here.and_then(|here| self.shifted_plan(part, phase, here));
        if let (Some(plan), Some(t)) = (plan, &mut self.tracker) {
            t.follow(plan);
            if let (Some((_, stats)), Some(_)) = (&mut self.task, &t.plan) {
                stats.experience_used = true;
                stats.plan_steps += t.plan_steps() as u32;
            }
        }
    }

    /// Whether the current class has no plan at all (a teacher may help).
    pub fn lacks_plans(&self) -> bool {
        self.class
            .and_then(|c| self.experience.class(c))
            .is_none_or(|c| c.plans.is_empty())
    }

    /// The class of the current map and its shift onto the class prototype.
    pub fn anchoring(&self) -> (Option<u32>, (i32, i32)) {
        (self.class, self.shift)
    }

    pub fn map_seq(&self) -> u64 {
        self.map_seq
    }

    /// Learns from the answer to a command.
    pub fn on_feedback(&mut self, fb: &ActuatorFeedback) {
        let Some(outcome) = fb.outcome() else { return };
        let here = (fb.x, fb.y, fb.z);
        let counted = !matches!(outcome, Outcome::Rejected | Outcome::Registered)
            && fb.cmd_kind != CommandKind::Noop as u8;
        if let Some((_, stats)) = self.task.as_mut().filter(|_| !self.helping) {
            if counted {
                stats.actions += 1;
            }
            if fb.arm_was_busy() {
                stats.arm_waits += 1;
            }
            if outcome.is_fault(fb.detail) {
                stats.faults += 1;
                stats.trials += 1;
                if let Some(t) = &mut self.tracker {
                    t.fault(PLAN_GIVE_UP);
                }
            }
        }
        // The command this answers (by its sequence number).
        let answered = self
            .sent
            .iter()
            .find(|(s, _)| *s == fb.cmd_seq)
            .map(|&(_, d)| d);
        if outcome == Outcome::Ok && fb.cmd_kind == CommandKind::Move as u8 {
            if let Some(t) = &mut self.tracker {
                t.moved(here);
            }
            self.came = answered.and_then(|d| Approach::of_move(d.d));
        }
        let mut under_what_is_seen = false;
        if let Some(b) = &mut self.belief {
            if fb.x < b.width && fb.y < b.height && fb.z < b.z_levels {
                b.visited(here);
                under_what_is_seen = b.obstacle_seen(fb.x, fb.y);
            }
        }
        if under_what_is_seen {
            self.learn_voxel(here, false);
        }
        let held = (fb.holding != NO_PART).then_some(fb.holding);
        match outcome {
            Outcome::Collision => {
                let with = CollisionWith::from_code(fb.detail);
                if let Some(d) = answered.filter(|d| d.kind == CommandKind::Move) {
                    // It did not move: the voxel hit is next to where it stands.
                    let target = (
                        fb.x as i32 + d.d[0] as i32,
                        fb.y as i32 + d.d[1] as i32,
                        fb.z as i32 + d.d[2] as i32,
                    );
                    let bumped = self.belief.as_mut().and_then(|b| {
                        let hit = matches!(with, Some(CollisionWith::Obstacle))
                            && b.in_grid(target.0, target.1, target.2);
                        let v = (target.0 as u16, target.1 as u16, target.2 as u16);
                        hit.then(|| b.bumped(v)).map(|_| v)
                    });
                    if let Some(v) = bumped {
                        self.learn_voxel(v, true);
                    }
                }
                if matches!(with, Some(CollisionWith::Robot)) {
                    self.dodge = true;
                }
            }
            Outcome::Ok if fb.cmd_kind == CommandKind::Rotate as u8 => {
                if let (Some(s), Some(d)) = (&mut self.insertion, answered) {
                    s.rotated(d.arg.rem_euclid(4) as u8);
                }
            }
            Outcome::Jammed => match JamReason::from_code(fb.detail) {
                Some(JamReason::Misfit) => {
                    let motion = answered
                        .and_then(|d| Motion::from_code(d.arg as u8))
                        .unwrap_or(Motion::Plain);
                    if let Some(s) = &mut self.insertion {
                        s.jammed(self.came, motion);
                    }
                    if self.social.fixture_agent {
                        self.advised.clear();
                        self.jam_wait = Some(0);
                    }
                }
                Some(JamReason::OutOfOrder) => {
                    if let Some(p) = held {
                        self.not_next.insert(p);
                    }
                }
                Some(JamReason::NeedsHold) => {
                    if let Some(p) = held {
                        self.needs_holder.insert(p);
                        self.learn(|e, class, map| e.learn_holder(class, map, p));
                    }
                }
                _ => {}
            },
            Outcome::Grasped => {
                self.finish_phase(Phase::Fetch);
                let part = fb.other as u8;
                let known = self
                    .class
                    .and_then(|c| self.experience.class(c))
                    .and_then(|c| c.procedures.get(&part).copied());
                let mut search = InsertionSearch::new(part, known);
                search.rot = self.grasped_rot;
                self.insertion = Some(search);
            }
            Outcome::Released => {
                self.insertion = None;
                self.holder_wait = None;
            }
            Outcome::Inserted => {
                let part = fb.other as u8;
                if let (Some(s), Some(approach), Some(d)) = (&self.insertion, self.came, answered) {
                    let p = Procedure {
                        turns: s.rot,
                        approach,
                        motion: Motion::from_code(d.arg as u8).unwrap_or(Motion::Plain),
                    };
                    self.learn(|e, class, map| e.learn_procedure(class, map, part, p));
                }
                self.insertion = None;
                self.jam_wait = None;
                self.holder_wait = None;
                self.advised.clear();
                self.finish_phase(Phase::Carry);
                if let Some((part, stats)) = self.task.take() {
                    self.reports.push(TaskReport {
                        tick: fb.header.tick,
                        episode: self.episode,
                        part,
                        class: self.class,
                        stats,
                    });
                }
            }
            _ => {}
        }
    }

    /// Files what `f` learns into the experience of the current class (when the map
    /// has one), marking it changed and worth teaching when it is news.
    fn learn(&mut self, f: impl FnOnce(&mut ExperienceStore, u32, (&[u8], u16, u16)) -> bool) {
        let (Some(class), Some(b)) = (self.class, &self.belief) else {
            return;
        };
        let map = (self.map_cells.as_slice(), b.width, b.height);
        if f(&mut self.experience, class, map) {
            self.dirty = true;
            self.known_changed = true;
        }
    }

    /// Begins (or goes on with) a phase of the task on `part`: a stored plan of the
    /// class, shifted onto this map, is followed if there is one.
    fn ensure_phase(&mut self, part: u8, phase: Phase, here: Voxel) {
        if self
            .tracker
            .as_ref()
            .is_some_and(|t| (t.part, t.phase) == (part, phase))
        {
            return;
        }
        // Another part: the counts of this one are set aside (a part put down and
        // fetched again goes on counting), the other's taken up or begun.
        if self.task.as_ref().is_none_or(|(p, _)| *p != part) {
            if let Some((p, stats)) = self.task.take() {
                self.set_aside.insert(p, stats);
            }
            let stats = self.set_aside.remove(&part).unwrap_or(TaskStats {
                trials: 1,
                ..Default::default()
            });
            self.task = Some((part, stats));
        }
        let plan = self.shifted_plan(part, phase, here);
        let mut t = PhaseTracker::new(part, phase, here, plan);
        t.moved(here);
        if let Some((_, stats)) = &mut self.task {
            if t.plan.is_some() {
                stats.experience_used = true;
                stats.plan_steps += t.plan_steps() as u32;
            }
        }
        self.tracker = Some(t);
    }

    /// The current class's plan of `part` and `phase`, shifted onto this map
    /// (voxels that fall off the grid are dropped: the engine bridges the gap)
    /// and shortened from `here` through what this map shows open for certain.
    fn shifted_plan(&self, part: u8, phase: Phase, here: Voxel) -> Option<Vec<Voxel>> {
        let (dx, dy) = self.shift;
        let belief = self.belief.as_ref()?;
        let (w, h) = (belief.width as i32, belief.height as i32);
        let plan = self.experience.class(self.class?)?.plan(part, phase)?;
        let shifted: Vec<Voxel> = plan
            .path
            .iter()
            .filter_map(|&(x, y, z)| {
                let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                (nx >= 0 && ny >= 0 && nx < w && ny < h).then_some((nx as u16, ny as u16, z))
            })
            .collect();
        let open = |v: Voxel| {
            Some(v) != self.fixture
                && belief.in_grid(v.0 as i32, v.1 as i32, v.2 as i32)
                && belief.cost(v) == Some(1)
        };
        Some(shortcut(&shifted, here, open))
    }

    /// The phase is done: its useful moves become experience of the class.
    fn finish_phase(&mut self, phase: Phase) {
        let Some(t) = self.tracker.take().filter(|t| t.phase == phase) else {
            return;
        };
        if let Some((_, stats)) = &mut self.task {
            stats.plan_kept += (t.kept_share() * t.plan_steps() as f64).round() as u32;
        }
        let Some(class) = self.class else { return };
        let (dx, dy) = self.shift;
        // Back into the prototype's frame; voxels that fall off it are dropped.
        let Some(b) = &self.belief else { return };
        let (w, h) = (b.width as i32, b.height as i32);
        let path: Vec<Voxel> = synthesize_shortest(&t.trajectory)
            .into_iter()
            .filter_map(|(x, y, z)| {
                let (px, py) = (x as i32 - dx, y as i32 - dy);
                (px >= 0 && py >= 0 && px < w && py < h).then_some((px as u16, py as u16, z))
            })
            .collect();
        // A plan given up counts as a plan that failed.
        // Whole: the part was taken where it first lay (a fetch ends there, a
        // carry begins there).
        let taken_at = match phase {
            Phase::Fetch => t.trajectory.last(),
            Phase::Carry => t.trajectory.first(),
        };
        let whole = taken_at.is_some() && self.slots.get(&t.part) == taken_at;
        let result = PhaseResult {
            whole,
            path,
            used_plan: t.plan.is_some() || t.abandoned,
            kept: if t.abandoned { 0.0 } else { t.kept_share() },
        };
        if self.experience.record(
            class,
            (&self.map_cells, b.width, b.height),
            t.part,
            phase,
            result,
        ) {
            self.learned.push((class, t.part, phase));
        }
        self.dirty = true;
    }

    /// The command for the tick of `state`.
    pub fn decide(&mut self, state: &SimState) -> Decision {
        let decision = self.choose(state);
        self.unsent = Some(decision);
        decision
    }

    /// The last decision went out as command `seq`.
    pub fn command_sent(&mut self, seq: u64) {
        if let Some(d) = self.unsent.take() {
            if self.sent.len() == SENT_KEPT {
                self.sent.pop_front();
            }
            self.sent.push_back((seq, d));
        }
    }

    /// Why the robot cannot act on `state` (its map has other sides than the
    /// state's grid), if so.
    pub fn mismatch(&self, state: &SimState) -> Option<String> {
        let b = self.belief.as_ref()?;
        let same = (b.width, b.height, b.z_levels) == (state.width, state.height, state.z_levels);
        (!same).then(|| {
            format!(
                "the map is {}x{}x{} but the sim's grid is {}x{}x{}: is the robot's cell file the sim's?",
                b.width, b.height, b.z_levels, state.width, state.height, state.z_levels
            )
        })
    }

    fn choose(&mut self, state: &SimState) -> Decision {
        self.helping = false;
        if state.phase() != Some(SimPhase::Running)
            || state.map_seq != self.map_seq
            || self.mismatch(state).is_some()
        {
            return Decision::of(CommandKind::Noop);
        }
        let Some(me) = state.robot(self.id).copied() else {
            return Decision::of(CommandKind::Noop);
        };
        let here = (me.x, me.y, me.z);
        let fixture = (state.fixture_x, state.fixture_y);
        let insertion = (fixture.0, fixture.1, 1);
        self.fixture = Some((fixture.0, fixture.1, 0));
        if self.dodge {
            self.dodge = false;
            if self.rng.chance(0.5) {
                return self.random_step(state, here);
            }
        }
        let tasks = state.tasks();
        self.see_slots(tasks);
        self.see_insertions(tasks);
        if let Some(next) = self.social.next_part {
            // The fixture says it is next now, whether in hand or lying.
            self.not_next.remove(&next);
        }
        if me.holding != NO_PART {
            let Some(task) = tasks.iter().find(|t| t.part == me.holding) else {
                return self.let_go(state, here);
            };
            if !self.social.awarded.contains(&task.part) {
                // The leader took the task back: put the part down for its new winner.
                return self.let_go(state, here);
            }
            if self.is_holder(state) && self.social.hold_for != Some(task.part) {
                // It was excited to help: its part waits, out of the carrier's way,
                // until the hold ends.
                return self.put_down(state, here, insertion);
            }
            if !self.advised.is_empty() {
                return self.advised.remove(0);
            }

            let not_next = self.not_next.contains(&task.part);
            if not_next || self.social.stopped {
                // Not wanted yet (it jammed as out of order, or the fixture inhibits
                // its carrier). When another awarded part waits, put this one down
                // (out of the way; where it is when inhibited) and fetch that; else
                // wait with it, off the insertion point.
                let other = tasks.iter().any(|t| {
                    t.part != task.part
                        && self.social.awarded.contains(&t.part)
                        && TaskStatus::from_code(t.status) == Some(TaskStatus::Waiting)
                        && !self.not_next.contains(&t.part)
                });
                if other {
                    self.not_next.insert(task.part);
                    return match not_next {
                        true => self.put_down(state, here, insertion),
                        false => self.let_go(state, here),
                    };
                }
                if here == insertion {
                    return Decision::step([0, 0, 1]);
                }
                if Self::on_a_waiting_part(state, here, task.part) {
                    // Not on a part another robot comes for: it could not get in.
                    return self.random_step(state, here);
                }
                return Decision::of(CommandKind::Noop);
            }
            self.ensure_phase(task.part, Phase::Carry, here);
            let at_point = here == insertion;
            if at_point {
                if !self.holder_beside(state) && self.await_holder(task.part) {
                    return Decision::of(CommandKind::Noop); // wait for the holder
                }
                if let Some(waited) = self.jam_wait.as_mut() {
                    if *waited < self.social.help_wait {
                        *waited += 1;
                        return Decision::of(CommandKind::Noop); // the fixture will advise
                    }
                }
            }
            let came = self.came;
            let part = task.part;
            let search = self
                .insertion
                .get_or_insert_with(|| InsertionSearch::new(part, None));
            let Some(p) = search.plan(came) else {
                // Nothing left to try: put it down for another go.
                self.insertion = None;
                return self.let_go(state, here);
            };
            return match search.step(p, at_point, came) {
                Step::Rotate(k) => Decision {
                    arg: k as i8,
                    ..Decision::of(CommandKind::Rotate)
                },
                Step::Insert(m) => Decision {
                    arg: m as i8,
                    ..Decision::of(CommandKind::Insert)
                },
                Step::Approach(a) => match a.from_voxel(insertion) {
                    Some(from) if here == from => Decision::step(a.step()),
                    Some(from) => self.go(state, here, from),
                    None => self.go(state, here, insertion),
                },
            };
        }
        if self.is_holder(state) {
            self.helping = true;
            return self.hold(state, here, insertion);
        }
        self.hold_spot = None;
        if self.social.stopped {
            return Decision::of(CommandKind::Noop);
        }
        if let Some(task) = self.next_to_fetch(tasks) {
            let part = (task.part_x, task.part_y, task.part_z);
            self.ensure_phase(task.part, Phase::Fetch, here);
            if let Some(b) = &mut self.belief {
                // The vision system sees the part lying there: its voxel is free.
                if part.0 < b.width && part.1 < b.height && part.2 < b.z_levels {
                    b.visited(part);
                }
            }
            if here == part {
                self.grasped_rot = task.rot % 4;
                return Decision::of(CommandKind::Grasp);
            }
            return self.go(state, here, part);
        }
        let home = (self.home.0, self.home.1, state.z_levels.saturating_sub(1));
        if here == home {
            return Decision::of(CommandKind::Noop);
        }
        self.go(state, here, home)
    }

    /// Of the parts awarded and waiting, the one to fetch: not one that jammed as
    /// not yet due; the one the fixture takes next, else the first in the order
    /// learnt (else the lowest part).
    fn next_to_fetch<'t>(&self, tasks: &'t [TaskState]) -> Option<&'t TaskState> {
        let known = self.class.and_then(|c| self.experience.class(c));
        tasks
            .iter()
            .filter(|t| {
                self.social.awarded.contains(&t.part)
                    && TaskStatus::from_code(t.status) == Some(TaskStatus::Waiting)
                    && !self.not_next.contains(&t.part)
            })
            .min_by_key(|t| {
                (
                    self.social.next_part != Some(t.part),
                    known.map_or(t.part as usize, |c| c.rank(t.part)),
                    t.part,
                )
            })
    }

    /// Notes parts that went in since the last look: the order of the map, learnt
    /// as it is seen; what was not next may be next now.
    /// Notes where each part first lies this episode (its slot).
    fn see_slots(&mut self, tasks: &[TaskState]) {
        for t in tasks {
            if TaskStatus::from_code(t.status) == Some(TaskStatus::Waiting) {
                self.slots
                    .entry(t.part)
                    .or_insert((t.part_x, t.part_y, t.part_z));
            }
        }
    }

    fn see_insertions(&mut self, tasks: &[TaskState]) {
        let new: Vec<u8> = tasks
            .iter()
            .filter(|t| TaskStatus::from_code(t.status) == Some(TaskStatus::Inserted))
            .map(|t| t.part)
            .filter(|p| !self.inserted_seen.contains(p))
            .collect();
        if new.is_empty() {
            return;
        }
        self.inserted_seen.extend(new);
        self.not_next.clear();
        let seen = self.inserted_seen.clone();
        self.learn(|e, class, map| e.learn_order(class, map, &seen));
    }

    /// Puts the part in hand down near the fixture, out of its way: two or three
    /// cells off its insertion point, where no other part lies (parts dropped on
    /// one cell would be grasped in the wrong order).
    fn put_down(&mut self, state: &SimState, here: Voxel, insertion: Voxel) -> Decision {
        let (fx, fy, z) = (insertion.0 as i32, insertion.1 as i32, insertion.2);
        let taken: Vec<(u16, u16)> = state
            .tasks()
            .iter()
            .filter(|t| TaskStatus::from_code(t.status) == Some(TaskStatus::Waiting))
            .map(|t| (t.part_x, t.part_y))
            .collect();
        let spots: Vec<Voxel> = (2..=3)
            .flat_map(|r| [(fx - r, fy), (fx, fy - r), (fx, fy + r), (fx + r, fy)])
            .filter(|&(x, y)| x >= 0 && y >= 0 && x < state.width as i32 && y < state.height as i32)
            .map(|(x, y)| (x as u16, y as u16, z))
            .filter(|&(x, y, _)| !taken.contains(&(x, y)))
            .collect();
        if spots.contains(&here) {
            self.insertion = None;
            return self.let_go(state, here);
        }
        let free = |v: &Voxel| self.belief.as_ref().is_some_and(|b| b.cost(*v).is_some());
        match spots.iter().copied().find(free) {
            Some(spot) => self.go(state, here, spot),
            None => self.let_go(state, here),
        }
    }

    /// Whether another part waiting to be fetched lies in the column of `here`.
    fn on_a_waiting_part(state: &SimState, here: Voxel, mine: u8) -> bool {
        state.tasks().iter().any(|t| {
            t.part != mine
                && TaskStatus::from_code(t.status) == Some(TaskStatus::Waiting)
                && (t.part_x, t.part_y) == (here.0, here.1)
        })
    }

    /// Lets go of the part in hand; where another part lies (one voxel holds
    /// one part), it steps aside first.
    fn let_go(&mut self, state: &SimState, here: Voxel) -> Decision {
        let lies = state.tasks().iter().any(|t| {
            TaskStatus::from_code(t.status) == Some(TaskStatus::Waiting)
                && (t.part_x, t.part_y, t.part_z) == here
        });
        match lies {
            true => self.random_step(state, here),
            false => Decision::of(CommandKind::Release),
        }
    }

    /// Whether to wait at the insertion point for a holder of `part`: while the
    /// fixture's call for one is open; and, a few ticks, when the robot knows the
    /// part needs one (the fixture will call). Else it tries: a jam tells.
    fn await_holder(&mut self, part: u8) -> bool {
        if self.social.hold_called.contains(&part) {
            return true;
        }
        if !(self.social.fixture_agent && self.needs_holder.contains(&part)) {
            return false;
        }
        let waited = self.holder_wait.get_or_insert(0);
        *waited += 1;
        *waited <= self.social.help_wait
    }

    /// Whether this robot holds now: the fixture accepted it as holder of a part
    /// that is carried.
    fn is_holder(&self, state: &SimState) -> bool {
        self.social.hold_for.is_some_and(|p| {
            state.tasks().iter().any(|t| {
                t.part == p && TaskStatus::from_code(t.status) == Some(TaskStatus::Carried)
            })
        })
    }

    /// The spots a holder can hold from: beside the fixture's body, on the floor
    /// (below the sides a carrier may have to come into the insertion point from).
    fn hold_spots(state: &SimState, insertion: Voxel) -> Vec<Voxel> {
        let (x, y) = (insertion.0 as i32, insertion.1 as i32);
        [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)]
            .into_iter()
            .filter(|&(a, b)| a >= 0 && b >= 0 && a < state.width as i32 && b < state.height as i32)
            .map(|(a, b)| (a as u16, b as u16, 0))
            .collect()
    }

    /// Another robot held the fixture's part last tick.
    fn holder_beside(&self, state: &SimState) -> bool {
        state
            .robots()
            .iter()
            .any(|r| r.id != self.id && r.registered == 1 && r.holds_fixture == 1)
    }

    fn hold(&mut self, state: &SimState, here: Voxel, insertion: Voxel) -> Decision {
        let spots = Self::hold_spots(state, insertion);
        if spots.contains(&here) {
            return Decision::of(CommandKind::Hold);
        }
        let free = |s: &Voxel| self.belief.as_ref().is_some_and(|b| b.cost(*s).is_some());
        let kept = self.hold_spot.filter(|s| spots.contains(s) && free(s));
        let reachable =
            kept.or_else(|| {
                spots.iter().copied().filter(free).min_by_key(|s| {
                    s.0.abs_diff(here.0) + s.1.abs_diff(here.1) + s.2.abs_diff(here.2)
                })
            });
        self.hold_spot = reachable;
        match reachable {
            Some(spot) => {
                // On the way to hold, not on the task's plan.
                let tracker = self.tracker.take();
                let d = self.go(state, here, spot);
                self.tracker = tracker;
                d
            }
            None => Decision::of(CommandKind::Noop),
        }
    }

    fn go(&mut self, state: &SimState, here: Voxel, goal: Voxel) -> Decision {
        let Some(belief) = &self.belief else {
            return Decision::of(CommandKind::Noop);
        };
        let mut blocked: Vec<Voxel> = state
            .robots()
            .iter()
            .filter(|r| r.id != self.id)
            .map(|r| (r.x, r.y, r.z))
            .collect();
        blocked.push((state.fixture_x, state.fixture_y, 0));
        // Following a plan: steer to its next voxel (the engine repairs around what
        // changed); without one, the engine searches, a small share of its moves
        // at random.
        if let Some(t) = &mut self.tracker {
            t.check_progress(PLAN_PATIENCE);
        }
        let waypoint = self
            .tracker
            .as_ref()
            .and_then(|t| t.waypoint(belief))
            .filter(|w| !blocked.contains(w));
        let explore = if self.tracker.as_ref().is_some_and(|t| t.plan.is_none()) {
            EXPLORE
        } else {
            0.0
        };
        let target = waypoint.unwrap_or(goal);
        let planned = self
            .engine
            .step(belief, here, target, &blocked, &mut self.rng, explore)
            .map(|m| vec![m]);
        match planned {
            Some(steps) if !steps.is_empty() => {
                self.stalled = 0;
                Decision::step(steps[0])
            }
            _ => {
                self.stalled += 1;
                if self.stalled >= STALL_TICKS {
                    self.stalled = 0;
                    return self.random_step(state, here);
                }
                Decision::of(CommandKind::Noop)
            }
        }
    }

    fn random_step(&mut self, state: &SimState, here: Voxel) -> Decision {
        let start = self.rng.below(MOVES.len());
        for k in 0..MOVES.len() {
            let d = MOVES[(start + k) % MOVES.len()];
            let t = (
                here.0 as i32 + d[0] as i32,
                here.1 as i32 + d[1] as i32,
                here.2 as i32 + d[2] as i32,
            );
            let inside = t.0 >= 0
                && t.1 >= 0
                && t.2 >= 0
                && t.0 < state.width as i32
                && t.1 < state.height as i32
                && t.2 < state.z_levels as i32;
            let free = self
                .belief
                .as_ref()
                .is_some_and(|b| inside && b.cost((t.0 as u16, t.1 as u16, t.2 as u16)).is_some());
            if free {
                return Decision::step(d);
            }
        }
        Decision::of(CommandKind::Noop)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::belief::{REMEMBERED_SOLID_PENALTY, UNKNOWN_PENALTY};

    fn collision(seq: u64, at: Voxel) -> ActuatorFeedback {
        ActuatorFeedback {
            robot: 2,
            cmd_sender: 2,
            cmd_seq: seq,
            cmd_kind: CommandKind::Move as u8,
            outcome: Outcome::Collision as u8,
            detail: CollisionWith::Obstacle as u8,
            holding: NO_PART,
            x: at.0,
            y: at.1,
            z: at.2,
            ..Default::default()
        }
    }

    /// A 32×32 map with a wall along column `x` (rows 4 to 19).
    fn wall_at(x: usize) -> Vec<u8> {
        let mut m = vec![0u8; 32 * 32];
        for y in 4..20 {
            m[y * 32 + x] = 1;
        }
        m
    }

    /// The same wall turned across the grid (row 12, columns 4 to 19).
    fn turned_wall() -> Vec<u8> {
        let mut m = vec![0u8; 32 * 32];
        for x in 4..20 {
            m[12 * 32 + x] = 1;
        }
        m
    }

    #[test]
    fn the_ways_of_a_known_structure_are_believed_free_and_of_a_turned_one_not() {
        let (w, h) = (32u16, 32u16);
        let wall = wall_at(10);
        let mut experience = ExperienceStore::empty();
        let way = vec![(9, 8, 2), (10, 8, 2), (11, 8, 2)];
        let whole = PhaseResult {
            path: way,
            used_plan: false,
            kept: 0.0,
            whole: true,
        };
        experience.record(0, (&wall, w, h), 1, Phase::Carry, whole);
        let map = MapHeader {
            width: w,
            height: h,
            map_seq: 1,
            ..Default::default()
        };
        // The same wall one cell on: the way through it, one cell on, is free.
        let shifted = wall_at(11);
        let mut s = Strategy::new(2, (2, 30), 1).with_experience(experience.clone());
        s.on_map(&map, &shifted, 8, Some(0));
        let b = s.belief.as_ref().expect("a belief");
        assert!(
            b.known_free((11, 8, 2)),
            "through the wall where the way went"
        );
        assert!(!b.known_free((11, 12, 2)), "elsewhere in the wall: unknown");
        // A wall turned across the grid: the class's ways are no facts here.
        let turned = turned_wall();
        let mut s = Strategy::new(2, (2, 30), 1).with_experience(experience);
        s.on_map(&map, &turned, 8, Some(0));
        let b = s.belief.as_ref().expect("a belief");
        assert!(!b.known_free((11, 8, 2)) && !b.known_free((10, 8, 2)));
    }

    #[test]
    fn what_a_bump_shows_of_a_structure_is_kept_for_its_class_and_taught_for_a_turned_map() {
        let (w, h) = (32u16, 32u16);
        let wall = wall_at(10);
        let map = |seq| MapHeader {
            width: w,
            height: h,
            map_seq: seq,
            ..Default::default()
        };
        let mut s = Strategy::new(2, (2, 30), 1);
        s.on_map(&map(1), &wall, 8, Some(0));
        s.unsent = Some(Decision::step([1, 0, 0]));
        s.command_sent(5);
        s.on_feedback(&collision(5, (9, 8, 2)));
        let news = s.take_hidden_news().expect("news to teach");
        assert_eq!(news.solid, [(10, 8, 2)].into());
        assert!(s.take_hidden_news().is_none(), "taught once");
        let known = s.experience().class(0).expect("the class was begun");
        assert!(known.hidden.solid.contains(&(10, 8, 2)));
        // The same wall one cell on: the bumped voxel, one cell on, is avoided.
        let shifted = wall_at(11);
        let mut s2 = Strategy::new(3, (2, 30), 1).with_experience(s.experience().clone());
        s2.on_map(&map(2), &shifted, 8, Some(0));
        let b = s2.belief.as_ref().expect("a belief");
        assert_eq!(b.cost((11, 8, 2)), Some(1 + REMEMBERED_SOLID_PENALTY));
        assert_eq!(b.cost((11, 9, 2)), Some(1 + UNKNOWN_PENALTY));
        // A turned wall: nothing of the class is believed, and what a bump shows
        // is this map's alone.
        let turned = turned_wall();
        let mut s3 = Strategy::new(3, (2, 30), 1).with_experience(s.experience().clone());
        s3.on_map(&map(3), &turned, 8, Some(0));
        assert!(!s3.trusted());
        s3.unsent = Some(Decision::step([0, 1, 0]));
        s3.command_sent(7);
        s3.on_feedback(&collision(7, (8, 11, 0)));
        let found = s3.take_hidden_news().expect("news");
        assert!(found.solid.contains(&(8, 12, 0)));
        let cells = s3.map().expect("a map").2.to_vec();
        let class = &s3.experience().class(0).expect("the class").hidden;
        assert!(
            !class.solid.contains(&(8, 12, 0)),
            "not filed under the class"
        );
        // Another robot on the turned map believes it; one on another map not.
        let mut s4 = Strategy::new(4, (2, 30), 1);
        s4.on_map(&map(3), &turned, 8, Some(0));
        assert!(s4.found_by_another(&cells, &found));
        let b = s4.belief.as_ref().expect("a belief");
        assert_eq!(b.cost((8, 12, 0)), Some(1 + REMEMBERED_SOLID_PENALTY));
        assert!(!s2.found_by_another(&cells, &found));
    }

    #[test]
    fn a_new_class_takes_the_experience_of_a_structure_that_lays_over_it() {
        let (w, h) = (32u16, 32u16);
        let mut experience = ExperienceStore::empty();
        experience.learn_hidden(0, (&wall_at(10), w, h), (10, 8, 2), true);
        let map = MapHeader {
            width: w,
            height: h,
            map_seq: 1,
            ..Default::default()
        };
        let mut s = Strategy::new(2, (2, 30), 1).with_experience(experience.clone());
        s.on_map(&map, &wall_at(12), 8, Some(5));
        assert_eq!(s.anchoring(), (Some(0), (2, 0)), "moved by two: class 0's");
        assert!(s.trusted());
        let b = s.belief.as_ref().expect("a belief");
        assert_eq!(b.cost((12, 8, 2)), Some(1 + REMEMBERED_SOLID_PENALTY));
        let turned = turned_wall();
        let mut s = Strategy::new(2, (2, 30), 1).with_experience(experience);
        s.on_map(&map, &turned, 8, Some(5));
        assert_eq!(s.anchoring().0, Some(5), "nothing lays over a turned wall");
    }

    #[test]
    fn reseeded_robots_make_the_same_random_choices() {
        let (mut a, mut b) = (Strategy::new(2, (2, 30), 1), Strategy::new(2, (2, 30), 99));
        assert_ne!(a.rng.next_u64(), b.rng.next_u64());
        a.reseed(5);
        b.reseed(5);
        let draws = |s: &mut Strategy| (0..8).map(|_| s.rng.next_u64()).collect::<Vec<_>>();
        assert_eq!(draws(&mut a), draws(&mut b));
    }

    #[test]
    fn a_robot_taken_as_holder_puts_its_own_part_down_first() {
        let mut s = Strategy::new(2, (2, 30), 1);
        let map = MapHeader {
            width: 32,
            height: 32,
            map_seq: 1,
            ..Default::default()
        };
        s.on_map(&map, &[0; 32 * 32], 8, Some(0));
        // Robot 2 carries part 1 by the fixture; robot 1 carries part 0, next.
        let mut state = SimState {
            phase: SimPhase::Running as u8,
            map_seq: 1,
            width: 32,
            height: 32,
            z_levels: 8,
            robot_count: 2,
            task_count: 2,
            fixture_x: 28,
            fixture_y: 16,
            ..Default::default()
        };
        let robot = |id, holding, x, y| RobotState {
            id,
            registered: 1,
            holding,
            x,
            y,
            z: 1,
            ..Default::default()
        };
        // Robot 2 stands two cells from the insertion point: out of the way.
        state.robots[0] = robot(1, 0, 27, 18);
        state.robots[1] = robot(2, 1, 26, 16);
        for part in [0, 1] {
            state.tasks[part as usize] = TaskState {
                part,
                status: TaskStatus::Carried as u8,
                by: part as u32 + 1,
                ..Default::default()
            };
        }
        let directives = |hold_for| Directives {
            awarded: vec![1],
            hold_for,
            next_part: Some(0),
            ..Default::default()
        };
        s.direct(directives(None));
        assert_ne!(
            s.decide(&state).kind,
            CommandKind::Release,
            "it keeps its part"
        );
        s.direct(directives(Some(0)));
        assert_eq!(s.decide(&state).kind, CommandKind::Release, "then holds");
        // Nearer the insertion point, it takes the part out of the way first.
        state.robots[1] = robot(2, 1, 27, 16);
        assert_ne!(
            s.decide(&state).kind,
            CommandKind::Release,
            "not in the way"
        );
    }

    #[test]
    fn a_collision_is_learnt_from_the_move_it_answers_not_the_last_one() {
        let mut s = Strategy::new(2, (2, 30), 1);
        let map = MapHeader {
            width: 32,
            height: 32,
            map_seq: 1,
            ..Default::default()
        };
        s.on_map(&map, &[0; 32 * 32], 8, Some(0));
        // Two moves went out (+x as 5, +y as 6); the answer to 5 comes after 6 left.
        for (seq, d) in [(5, [1, 0, 0]), (6, [0, 1, 0])] {
            s.unsent = Some(Decision::step(d));
            s.command_sent(seq);
        }
        s.on_feedback(&collision(5, (3, 3, 0)));
        let b = s.belief.as_ref().expect("a belief");
        assert!(b.known_solid((4, 3, 0)), "the +x neighbour was hit");
        assert!(!b.known_solid((3, 4, 0)), "the +y neighbour was not");
        // An answer to a command it does not know teaches nothing.
        s.on_feedback(&collision(99, (3, 3, 0)));
        let b = s.belief.as_ref().expect("a belief");
        assert!(!b.known_solid((2, 3, 0)) && !b.known_solid((3, 2, 0)));
    }
}
