//! The sim's lifecycle, pure: registration, the tick, command intake, episodes and
//! rollover, drops of silent or vanished agents, with the clock injected. The sim
//! process (`process.rs`) hands it what arrives and sends what it emits; the
//! in-process harness of the tools does the same without IPC.

use crate::actuator::{self, Effect};
use crate::episode::{Episode, EpisodePlanner};
use crate::intake::{self, Ignored, Intake};
use crate::optimal::Voxel;
use crate::recorder_wait::RecorderWait;
use crate::structure::Structure;
use crate::tick_gate::TickGate;
use crate::world::World;
use cell_shared::clock::Clock;
use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::frames::*;
use cell_shared::ipc::NodeInfo;
use std::collections::BTreeMap;
use tracing::{info, warn};

/// What the core wants sent or written, in the order it happened.
// A state is most of what is emitted (every tick): kept inline, not boxed.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Emit {
    Feedback(ActuatorFeedback),
    /// The fixture's sensor, just before each state.
    Sensor(FixtureSensor),
    State(SimState),
    /// The top view of a new episode's structure.
    Map(MapHeader, Vec<u8>),
    Truth(SimTruth),
    /// The new episode's structure, voxel by voxel (ground truth, for tools).
    Structure(StructureHeader, Vec<u8>),
    /// The world digest after a tick (a line of `run/sim-digests.log`).
    Digest {
        episode: u32,
        tick: u64,
        digest: u64,
    },
    /// An episode ended.
    EpisodeOver {
        episode: u32,
    },
}

/// The world and the clock of a cell, without ports.
pub struct SimCore {
    cell: CellConfig,
    planner: EpisodePlanner,
    /// The planner's episodes this run plays, in order.
    episodes: std::ops::Range<u32>,
    /// An episode of the caller's played instead of the planner's of its index.
    given: Option<Episode>,
    clock: Box<dyn Clock>,
    state_stamp: HeaderStamper,
    feedback_stamp: HeaderStamper,
    truth_stamp: HeaderStamper,
    map_stamp: HeaderStamper,
    structure_stamp: HeaderStamper,
    sensor_stamp: HeaderStamper,
    /// Every agent takes part in the tick: robots, feeder and fixture.
    expected: Vec<u32>,
    gate: TickGate,
    /// Lockstep with the recorder taking part (see [`SimCore::awaiting_recorder`]).
    recorder: Option<RecorderWait>,
    /// Sequence number of the latest state published.
    last_state_seq: u64,
    /// Collaboration frames and plans sent with the commands of the last tick
    /// (told in every state until the next tick).
    sent_with_commands: (u32, u32),
    /// The iceoryx2 node each agent registered from: its death drops the agent.
    nodes: BTreeMap<u32, u128>,
    /// Sweeps in a row that did not see an agent's node (a live node whose details
    /// cannot be read for a moment is not listed: one sweep is not enough).
    unseen: BTreeMap<u32, u32>,
    /// In real time, when each agent on another host (no node here) was last
    /// heard from: its commands are its heartbeat.
    heard: BTreeMap<u32, u64>,
    world: World,
    episode: Option<Episode>,
    /// Where every robot was when each part of the episode became available (at
    /// the start, or when the feeder delivered it): a task's optimum counts from
    /// where the robot that did it was then.
    available_at: Vec<Option<Vec<(u32, Voxel)>>>,
    phase: SimPhase,
    /// Ticks since the run started (the header tick) and within the episode.
    tick: u64,
    episode_tick: u32,
    map_seq: u64,
    tasks_done_before: u32,
    tasks_total: u32,
    frames_ignored: u32,
    /// Real time: commands superseded by a later one of the same agent before the
    /// tick took them, this episode (no answer goes to them; the log says how many).
    superseded: u64,
    /// Clock readings (ns): the first registration of the wait, the last progress.
    started_waiting: u64,
    last_progress: u64,
    out: Vec<Emit>,
}

impl std::fmt::Debug for SimCore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimCore")
            .field("phase", &self.phase)
            .field("tick", &self.tick)
            .finish_non_exhaustive()
    }
}

impl SimCore {
    /// A sim for `cell` (and the scenario file's structure, when it names one),
    /// waiting for its agents; it publishes its first state at once.
    pub fn new(cell: CellConfig, file_structure: Option<Structure>, clock: Box<dyn Clock>) -> Self {
        let planner = EpisodePlanner::new(&cell, file_structure);
        let world = planner.episode(0).world;
        let now = clock.now_ns();
        let mut core = Self {
            episodes: 0..planner.episode_count(),
            given: None,
            planner,
            clock,
            state_stamp: HeaderStamper::new(SIM_SENDER),
            feedback_stamp: HeaderStamper::new(SIM_SENDER),
            truth_stamp: HeaderStamper::new(SIM_SENDER),
            map_stamp: HeaderStamper::new(SIM_SENDER),
            structure_stamp: HeaderStamper::new(SIM_SENDER),
            sensor_stamp: HeaderStamper::new(SIM_SENDER),
            expected: cell.agents.iter().map(|a| a.id).collect(),
            available_at: Vec::new(),
            gate: TickGate::default(),
            recorder: None,
            last_state_seq: 0,
            sent_with_commands: (0, 0),
            nodes: BTreeMap::new(),
            unseen: BTreeMap::new(),
            heard: BTreeMap::new(),
            world,
            episode: None,
            phase: SimPhase::Waiting,
            tick: 0,
            episode_tick: 0,
            map_seq: 0,
            tasks_done_before: 0,
            tasks_total: 0,
            frames_ignored: 0,
            superseded: 0,
            started_waiting: now,
            last_progress: now,
            out: Vec::new(),
            cell,
        };
        info!(cell = %core.cell.name, mode = ?core.cell.clock.mode, episodes = core.planner.episode_count(), "sim up; waiting for {} agents", core.expected.len());
        core.publish_state();
        core
    }

    /// In lockstep, the next tick also waits for the recorder to have taken the
    /// current one ([`SimCore::recorder_took`]).
    pub fn awaiting_recorder(mut self) -> Self {
        if self.lockstep() {
            self.recorder = Some(RecorderWait::default());
        }
        self
    }

    /// The recorder took every frame up to this sim's state of sequence number
    /// `state_seq`; the tick may advance (as after commands).
    pub fn recorder_took(&mut self, state_seq: u64) {
        if let Some(r) = &mut self.recorder {
            r.took(state_seq);
            self.commands_taken();
        }
    }

    fn recorder_ready(&self) -> bool {
        self.recorder
            .as_ref()
            .is_none_or(|r| r.ready(self.last_state_seq))
    }

    /// Plays only the planner's episodes `episodes` (a harness runs one variant).
    pub fn playing(mut self, episodes: std::ops::Range<u32>) -> Self {
        self.episodes = episodes;
        self
    }

    /// Plays `episode` alone (a bench's variant of a family).
    pub fn playing_episode(mut self, episode: Episode) -> Self {
        self.episodes = episode.index..episode.index + 1;
        self.world = episode.world.clone();
        self.given = Some(episode);
        self
    }

    /// What the core emitted since the last call, in order.
    pub fn take(&mut self) -> Vec<Emit> {
        std::mem::take(&mut self.out)
    }

    pub fn phase(&self) -> SimPhase {
        self.phase
    }

    pub fn tick(&self) -> u64 {
        self.tick
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// The planner of the run's episodes.
    pub fn planner(&self) -> &EpisodePlanner {
        &self.planner
    }

    /// Agents registered for the tick.
    pub fn registered(&self) -> Vec<u32> {
        self.gate.registered().collect()
    }

    fn lockstep(&self) -> bool {
        self.cell.clock.mode == ClockMode::Lockstep
    }

    fn elapsed_ms(&self, since: u64) -> u64 {
        self.clock.now_ns().saturating_sub(since) / 1_000_000
    }

    /// One command as it arrived, from the iceoryx2 node `node`.
    pub fn command(&mut self, cmd: ActuatorCmd, node: u128) {
        let running_tick = match (self.phase, self.lockstep()) {
            (SimPhase::Running, true) => intake::TickRule::Exact(self.tick),
            (SimPhase::Running, false) => intake::TickRule::Next,
            _ => intake::TickRule::NotRunning,
        };
        if !self.lockstep() && self.cell.host_index_of(cmd.robot) != 0 {
            self.heard.insert(cmd.robot, self.clock.now_ns());
        }
        let known = |id: u32| self.expected.contains(&id);
        match intake::classify(&cmd, known, running_tick) {
            Intake::Ignore(why) => {
                self.frames_ignored += 1;
                match why {
                    Ignored::ContractVersion(v) => warn!(
                        sender = cmd.header.sender,
                        "ignored a command of contract version {v} (this sim speaks {CONTRACT_VERSION}); rebuild the sender"
                    ),
                    Ignored::UnknownSender(s) => warn!("ignored a command from unknown sender {s}: not an agent of this cell"),
                }
            }
            Intake::Reject(reason) => {
                // Counted against the robot only when it sent the command itself.
                if cmd.header.sender == cmd.robot {
                    if let Some(r) = self.world.robot_index(cmd.robot) {
                        self.world.robots[r].rejected += 1;
                    }
                }
                self.answer(&cmd, Effect::rejected(reason));
            }
            Intake::Register => {
                self.nodes.insert(cmd.robot, node);
                self.register(&cmd)
            }
            Intake::Deregister => {
                info!("agent {} leaves the cell", cmd.robot);
                self.gate.unregister(cmd.robot);
                if let Some(r) = self.world.robot_index(cmd.robot) {
                    actuator::let_go(&mut self.world, r);
                    self.world.robots[r].registered = false;
                }
                self.answer(&cmd, Effect::ok());
            }
            Intake::Turn => {
                let result = if self.lockstep() {
                    self.gate.offer(cmd)
                } else {
                    self.gate.replace(cmd).map(|earlier| {
                        self.superseded += earlier.is_some() as u64;
                    })
                };
                if let Err(reason) = result {
                    if let Some(r) = self.world.robot_index(cmd.robot) {
                        self.world.robots[r].rejected += 1;
                    }
                    self.answer(&cmd, Effect::rejected(reason));
                }
            }
        }
    }

    /// After a batch of commands: in lockstep the tick advances once every
    /// registered agent's command is in.
    pub fn commands_taken(&mut self) {
        if self.phase == SimPhase::Running
            && self.lockstep()
            && self.gate.ready()
            && self.recorder_ready()
        {
            self.step();
        }
    }

    fn register(&mut self, cmd: &ActuatorCmd) {
        let again = self.gate.is_registered(cmd.robot);
        if self.phase == SimPhase::Waiting && self.gate.registered().next().is_none() {
            // The wait for the others counts from the first registration.
            self.started_waiting = self.clock.now_ns();
        }
        self.gate.register(cmd.robot);
        if let Some(r) = self.world.robot_index(cmd.robot) {
            // A robot that comes back finds its arm where it stopped, unless
            // another robot stands there now: then it starts from its home.
            let pos = self.world.robots[r].pos;
            if !self.world.robots[r].registered && self.world.robot_at(pos).is_some() {
                let home = self.world.robots[r].home;
                self.world.robots[r].pos = (home.0, home.1, self.world.structure.z_levels - 1);
            }
            self.world.robots[r].registered = true;
            // Whatever it was doing, its arm starts afresh.
            self.world.robots[r].arm_busy = 0;
        }
        info!(
            "agent {} registered{}",
            cmd.robot,
            if again { " again" } else { "" }
        );
        self.answer(cmd, Effect::with(Outcome::Registered, 0, 0));
        self.last_progress = self.clock.now_ns();
        if self.phase == SimPhase::Waiting
            && self.expected.iter().all(|&id| self.gate.is_registered(id))
        {
            self.start_episode(self.episodes.start);
        } else {
            // Late joiners need the current map and the state of the tick to act on.
            if self.phase != SimPhase::Waiting {
                self.publish_map();
            }
            self.publish_state();
        }
    }

    /// Housekeeping, now and then (and every period in real time): start without
    /// agents that never registered, drop agents silent past the stall timeout,
    /// and in real time advance the tick.
    pub fn timer(&mut self) {
        match self.phase {
            SimPhase::Waiting => {
                let waited = self.elapsed_ms(self.started_waiting);
                let any = self.gate.registered().next().is_some();
                if any && waited >= self.cell.clock.register_timeout_ms {
                    let missing: Vec<_> = self
                        .expected
                        .iter()
                        .filter(|&&id| !self.gate.is_registered(id))
                        .collect();
                    warn!("starting without agents {missing:?}: not registered after {waited} ms");
                    self.start_episode(self.episodes.start);
                }
            }
            SimPhase::Running if self.lockstep() => {
                let stalled =
                    self.elapsed_ms(self.last_progress) >= self.cell.clock.stall_timeout_ms;
                if stalled && !self.gate.ready() {
                    for id in self.gate.missing() {
                        warn!(
                            "robot {id} sent no command for tick {} in {} ms: dropped from the tick (it may register again)",
                            self.tick, self.cell.clock.stall_timeout_ms
                        );
                        self.drop_agent(id);
                    }
                    self.last_progress = self.clock.now_ns();
                    if self.gate.ready() && self.recorder_ready() {
                        self.step();
                    } else {
                        self.publish_state();
                    }
                } else if stalled && !self.recorder_ready() {
                    let (tick, waited) = (self.tick, self.elapsed_ms(self.last_progress));
                    if let Some(r) = &mut self.recorder {
                        r.give_up(tick, waited);
                    }
                    self.commands_taken();
                }
            }
            SimPhase::Running => {
                self.drop_silent_remote_agents();
                self.step()
            }
            SimPhase::Finished => {}
        }
    }

    /// In real time: an agent on another host that sent nothing for the stall
    /// timeout is gone (its link is cut, or it died), as a dead node is here.
    fn drop_silent_remote_agents(&mut self) {
        let timeout_ns = self.cell.clock.stall_timeout_ms.saturating_mul(1_000_000);
        let now = self.clock.now_ns();
        let silent: Vec<u32> = self
            .gate
            .registered()
            .filter(|&id| self.cell.host_index_of(id) != 0)
            .filter(|id| {
                self.heard
                    .get(id)
                    .is_none_or(|&t| now.saturating_sub(t) >= timeout_ns)
            })
            .collect();
        for id in silent {
            warn!(
                "agent {id}, on another host, sent nothing for {} ms: dropped (it may register again)",
                self.cell.clock.stall_timeout_ms
            );
            self.heard.remove(&id);
            self.drop_agent(id);
        }
    }

    /// Takes an agent out of the tick, and tells it so: one that is still alive
    /// registers again.
    fn drop_agent(&mut self, id: u32) {
        self.gate.unregister(id);
        self.nodes.remove(&id);
        if let Some(r) = self.world.robot_index(id) {
            actuator::let_go(&mut self.world, r);
            self.world.robots[r].registered = false;
        }
        let notice = ActuatorCmd::new(
            Header::new(id, u64::MAX, self.tick, 0),
            id,
            CommandKind::Noop,
        );
        self.answer(&notice, Effect::rejected(RejectReason::NotRegistered));
    }

    /// The nodes of the cell as a sweep found them: a registered agent whose node
    /// is dead, or not seen in two sweeps in a row, is gone and the tick does not
    /// wait for it (it registers again when it comes back).
    pub fn nodes_seen(&mut self, nodes: &[NodeInfo]) {
        let registered: Vec<u32> = self.gate.registered().collect();
        let mut dropped = false;
        for id in registered {
            // An agent on another host has no node here (its frames come from
            // the link's): it is judged by its commands (the stall timeout).
            if self.cell.host_index_of(id) != 0 {
                continue;
            }
            let Some(&node) = self.nodes.get(&id) else {
                continue;
            };
            let dead = nodes.iter().any(|n| !n.alive && n.id == node);
            let alive = nodes.iter().any(|n| n.alive && n.id == node);
            let unseen = self.unseen.entry(id).or_default();
            *unseen = if alive { 0 } else { *unseen + 1 };
            if dead || *unseen >= 2 {
                self.unseen.remove(&id);
                warn!("agent {id} is gone (its node is dead): dropped from the tick");
                self.drop_agent(id);
                dropped = true;
            }
        }
        let tick = self.tick;
        self.commands_taken();
        if dropped && self.tick == tick {
            // The notices go with a state: agents wake on states only.
            self.publish_state();
        }
    }

    fn start_episode(&mut self, index: u32) {
        let episode = match self.given.as_ref().filter(|e| e.index == index) {
            Some(e) => e.clone(),
            None => self.planner.episode(index),
        };
        let mut world = episode.world.clone();
        // Counters and registration carry over from episode to episode.
        for r in &mut world.robots {
            if let Some(old) = self.world.robots.iter().find(|o| o.id == r.id) {
                r.actions = old.actions;
                r.faults = old.faults;
                r.tasks_done = old.tasks_done;
                r.rejected = old.rejected;
            }
            r.registered = self.gate.is_registered(r.id);
        }
        self.tasks_done_before += if self.episode.is_some() {
            self.world.tasks_done()
        } else {
            0
        };
        self.tasks_total += world.parts.len() as u32;
        self.world = world;
        self.available_at = vec![None; self.world.parts.len()];
        self.note_available();
        self.episode_tick = 0;
        self.map_seq += 1;
        self.phase = SimPhase::Running;
        info!(
            "episode {index}: family {} {:?}, {} tasks, optimum {:?}",
            episode.info.family,
            episode.info.kind,
            episode.world.parts.len(),
            episode.optimal
        );
        self.episode = Some(episode);
        self.publish_map();
        self.publish_truth();
        self.last_progress = self.clock.now_ns();
        self.publish_state();
    }

    /// Applies the tick's commands in agent id order and advances the clock.
    fn step(&mut self) {
        let two_robot = self.cell.scenario.two_robot_insertions;
        let feeder = self.cell.feeder().map(|f| f.id);
        self.world.jam = None;
        self.world.inserted = None;
        let mut inserted = Vec::new();
        self.sent_with_commands = (0, 0);
        for cmd in self.gate.take() {
            let (collab, taught) = &mut self.sent_with_commands;
            *collab += u32::from(cmd.collab_sent);
            *taught += u32::from(cmd.taught_sent);
            let effect = match self.world.robot_index(cmd.robot) {
                Some(r) => actuator::apply(&mut self.world, r, &cmd, two_robot),
                None => actuator::apply_device(&mut self.world, &cmd, feeder == Some(cmd.robot)),
            };
            if effect.outcome == Outcome::Inserted {
                inserted.push((cmd.robot, effect.other as usize));
            }
            self.answer(&cmd, effect);
        }
        self.world.arms_move_on();
        self.note_available();
        if !inserted.is_empty() {
            self.optimum_of_carriers(&inserted);
        }
        if let Some(jam) = self.world.jam {
            self.world.last_jam = Some((jam, self.tick));
        }
        if let Some((part, attempt)) = self.world.inserted {
            self.world.last_inserted = Some((part, attempt, self.tick));
        }
        self.tick += 1;
        self.episode_tick += 1;
        self.last_progress = self.clock.now_ns();
        let index = self.episode.as_ref().map_or(0, |e| e.index);
        self.out.push(Emit::Digest {
            episode: index,
            tick: self.tick,
            digest: self.world.digest(self.tick),
        });
        if self.world.all_inserted()
            || self.episode_tick >= self.cell.scenario.max_ticks_per_episode
        {
            self.end_episode(index);
            if index + 1 < self.episodes.end {
                return self.start_episode(index + 1);
            }
            self.tasks_done_before += self.world.tasks_done();
            self.phase = SimPhase::Finished;
            info!(
                "every episode is over: {}/{} tasks done; idle until stopped",
                self.tasks_done_before, self.tasks_total
            );
            self.episode = self.episode.take().map(|mut e| {
                e.world = self.world.clone();
                e
            });
        }
        self.publish_state()
    }

    fn end_episode(&mut self, index: u32) {
        info!(
            "episode {index} over after {} ticks: {}/{} tasks done",
            self.episode_tick,
            self.world.tasks_done(),
            self.world.parts.len()
        );
        if self.superseded > 0 {
            info!(
                "episode {index}: {} commands superseded by a later one of the same robot within a tick",
                std::mem::take(&mut self.superseded)
            );
        }
        self.out.push(Emit::EpisodeOver { episode: index });
    }

    fn answer(&mut self, cmd: &ActuatorCmd, effect: Effect) {
        let header = self.feedback_stamp.next(self.tick, self.clock.as_ref());
        let frame = actuator::feedback_frame(&self.world, header, cmd, &effect);
        self.out.push(Emit::Feedback(frame));
    }

    fn publish_state(&mut self) {
        let episode = self.episode.as_ref().map_or(0, |e| e.index);
        let mut sensor = self.world.sensor(episode);
        sensor.header = self.sensor_stamp.next(self.tick, self.clock.as_ref());
        self.out.push(Emit::Sensor(sensor));
        let mut state = SimState {
            header: self.state_stamp.next(self.tick, self.clock.as_ref()),
            phase: self.phase as u8,
            lockstep: self.lockstep() as u8,
            episode: self.episode.as_ref().map_or(0, |e| e.index),
            episodes_total: self.episodes.end,
            episode_tick: self.episode_tick,
            map_seq: self.map_seq,
            tasks_total: self.tasks_total,
            frames_ignored: self.frames_ignored,
            collab_sent: self.sent_with_commands.0,
            taught_sent: self.sent_with_commands.1,
            ..Default::default()
        };
        self.world.fill_state(&mut state);
        state.tasks_done_total = match self.phase {
            SimPhase::Finished => self.tasks_done_before,
            _ => self.tasks_done_before + self.world.tasks_done(),
        };
        state.faults_total = self.world.robots.iter().map(|r| r.faults).sum();
        state.digest = self.world.digest(self.tick);
        self.last_state_seq = state.header.seq;
        self.out.push(Emit::State(state));
    }

    fn publish_map(&mut self) {
        let cells = self.world.structure.top_view();
        let header = MapHeader {
            header: self.map_stamp.next(self.tick, self.clock.as_ref()),
            episode: self.episode.as_ref().map_or(0, |e| e.index),
            width: self.world.structure.width,
            height: self.world.structure.height,
            map_seq: self.map_seq,
        };
        self.out.push(Emit::Map(header, cells));
        let s = &self.world.structure;
        let columns: Vec<u32> = (0..s.height)
            .flat_map(|y| (0..s.width).map(move |x| s.column(x, y)))
            .collect();
        let header = StructureHeader {
            header: self.structure_stamp.next(self.tick, self.clock.as_ref()),
            episode: header.episode,
            width: s.width,
            height: s.height,
            z_levels: s.z_levels,
            map_seq: self.map_seq,
            ..Default::default()
        };
        self.out
            .push(Emit::Structure(header, structure_payload(&columns)));
    }

    /// Notes where the robots are for every part that became available.
    fn note_available(&mut self) {
        let robots: Vec<(u32, Voxel)> = self.world.robots.iter().map(|r| (r.id, r.pos)).collect();
        for (p, at) in self.world.parts.iter().zip(&mut self.available_at) {
            if at.is_none() && !p.queued {
                *at = Some(robots.clone());
            }
        }
    }

    /// The optimum of each task just done, from where its robot was when its part
    /// became available (the sim's truth says it again).
    fn optimum_of_carriers(&mut self, inserted: &[(u32, usize)]) {
        let Some(e) = &mut self.episode else {
            return;
        };
        let space = e.world.free_space();
        for &(robot, part) in inserted {
            let from = self
                .available_at
                .get(part)
                .and_then(|at| at.as_ref()?.iter().find(|(id, _)| *id == robot))
                .map(|&(_, pos)| pos);
            let (Some(from), Some(p)) = (from, e.world.parts.get(part)) else {
                continue;
            };
            let Some(slot) = p.pos else { continue };
            if let (Some(o), Some(slot_o)) = (
                crate::optimal::task_optimum(&space, &[from], slot, &p.need),
                e.optimal.get_mut(part),
            ) {
                *slot_o = o;
            }
        }
        self.publish_truth();
    }

    fn publish_truth(&mut self) {
        let Some(e) = &self.episode else {
            return;
        };
        let mut optimal = [0u32; MAX_TASKS];
        for (slot, &o) in optimal.iter_mut().zip(&e.optimal) {
            *slot = o;
        }
        let mut truth = SimTruth {
            header: self.truth_stamp.next(self.tick, self.clock.as_ref()),
            episode: e.index,
            family: e.info.family,
            variant: e.info.kind as u8,
            task_count: e.optimal.len() as u8,
            shift_x: e.info.shift.0 as i8,
            shift_y: e.info.shift.1 as i8,
            angle_deg: e.info.angle_deg as i16,
            reshaped_cells: e.info.reshaped_cells as u16,
            map_seq: self.map_seq,
            optimal_actions: optimal,
            ..SimTruth::default()
        };
        let features = &e.world.structure.features;
        let openings = features.partitions.iter().flat_map(|p| {
            p.opening.iter().map(|&(x, y)| TruthOpening {
                x,
                y,
                z_lo: p.z_lo,
                z_hi: p.z_hi,
            })
        });
        for (slot, o) in truth.openings.iter_mut().zip(openings) {
            *slot = o;
            truth.opening_count += 1;
        }
        for (slot, r) in truth.roofs.iter_mut().zip(&features.roofs) {
            *slot = TruthRoof {
                x: r.x,
                y: r.y,
                open: r.open.code(),
                _pad: 0,
                z: r.z,
            };
            truth.roof_count += 1;
        }
        self.out.push(Emit::Truth(truth));
    }
}

#[cfg(test)]
mod tests;
