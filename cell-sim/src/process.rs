//! The sim process: owns the world and the clock, publishes maps, state, truth and
//! feedback, and takes commands. Thin plumbing around the pure modules.

use crate::actuator::{self, Effect};
use crate::episode::{Episode, EpisodePlanner};
use crate::intake::{self, Ignored, Intake};
use crate::structure::Structure;
use crate::tick_gate::TickGate;
use crate::world::World;
use anyhow::{Context, Result};
use cell_shared::clock::MonotonicClock;
use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::frames::*;
use cell_shared::ipc::{self, Inlet, Outlet, SliceOutlet};
use cell_shared::services::{cell_prefix, CellServices, Topic};
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// How often the sim looks after dead nodes and late joiners.
const HOUSEKEEPING: Duration = Duration::from_millis(200);
const DEAD_NODE_SWEEP: Duration = Duration::from_secs(1);

struct Ports {
    map: SliceOutlet<MapHeader>,
    state: Outlet<SimState>,
    truth: Outlet<SimTruth>,
    feedback: Outlet<ActuatorFeedback>,
}

/// Runs the sim until SIGINT or SIGTERM. With `clean_dead` it also removes what
/// dead nodes of the cell left (when no supervisor does).
pub fn run(
    cell: CellConfig,
    file_structure: Option<Structure>,
    run_dir: &Path,
    clean_dead: bool,
) -> Result<()> {
    let config = ipc::iox_config()?;
    let node = ipc::create_node(&config, &cell.name, "sim")?;
    let services = CellServices::new(&cell);
    let cells = cell.grid.width as usize * cell.grid.height as usize;
    let ports = Ports {
        map: ipc::slice_outlet(
            &node,
            &services,
            Topic::VisionMap,
            &services.vision_map(&node)?,
            cells,
        )?,
        state: ipc::fixed_outlet(
            &node,
            &services,
            Topic::SimState,
            &services.sim_state(&node)?,
        )?,
        truth: ipc::fixed_outlet(
            &node,
            &services,
            Topic::SimTruth,
            &services.sim_truth(&node)?,
        )?,
        feedback: ipc::fixed_outlet(
            &node,
            &services,
            Topic::ActuatorFeedback,
            &services.actuator_feedback(&node)?,
        )?,
    };
    // Apart from `Sim`: the wait set borrows its listener for the whole run.
    // Every agent's command of a tick must fit, beside whatever tools and faulty
    // processes send: the largest buffer the service allows.
    let cmd: Inlet<ActuatorCmd> = Inlet::with_buffer(
        &services.actuator_cmd(&node)?,
        &services.event(&node, Topic::ActuatorCmd)?,
        services.name(Topic::ActuatorCmd),
        Some(services.sizing.buffer * cell_shared::services::RECORDER_BUFFER_FACTOR),
    )?;
    let digest_path = run_dir.join("sim-digests.log");
    let digests = std::fs::File::create(&digest_path)
        .with_context(|| format!("cannot create {}", digest_path.display()))?;
    let mut sim = Sim::new(
        cell,
        file_structure,
        ports,
        std::io::BufWriter::new(digests),
    );

    let waitset = ipc::waitset()?;
    let cmd_guard = waitset
        .attach_notification(&cmd.listener)
        .map_err(|e| anyhow::anyhow!("cannot attach to actuator/cmd: {e:?}"))?;
    let period = match sim.cell.clock.mode {
        ClockMode::Lockstep => HOUSEKEEPING,
        ClockMode::Realtime => Duration::from_secs_f64(1.0 / sim.cell.clock.rate_hz),
    };
    let timer = waitset
        .attach_interval(period)
        .map_err(|e| anyhow::anyhow!("cannot attach the timer: {e:?}"))?;
    info!(cell = %sim.cell.name, mode = ?sim.cell.clock.mode, episodes = sim.planner.episode_count(), "sim up; waiting for {} agents", sim.expected.len());
    sim.publish_state()?;
    let mut last_sweep = Instant::now();
    let mut failure: Option<anyhow::Error> = None;
    let config_for_sweep = config.clone();
    let prefix = cell_prefix(&sim.cell.name);
    let result = waitset.wait_and_process(|id| {
        let step = if id.has_event_from(&cmd_guard) {
            sim.on_commands(&cmd)
        } else if id.has_event_from(&timer) {
            if last_sweep.elapsed() >= DEAD_NODE_SWEEP {
                last_sweep = Instant::now();
                match ipc::list_nodes(&config_for_sweep, &prefix, clean_dead) {
                    Ok((nodes, cleaned)) => {
                        if cleaned > 0 {
                            info!("removed the stale resources of {cleaned} dead node(s)");
                        }
                        sim.drop_vanished(&nodes);
                    }
                    Err(e) => warn!("cannot list nodes: {e}"),
                }
            }
            sim.on_timer()
        } else {
            Ok(())
        };
        match step {
            Ok(()) => CallbackProgression::Continue,
            Err(e) => {
                failure = Some(e);
                CallbackProgression::Stop
            }
        }
    });
    sim.flush_digests();
    if let Some(e) = failure {
        return Err(e);
    }
    match result {
        Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => {
            info!("sim stopping on request");
            Ok(())
        }
        Ok(other) => {
            info!("sim wait ended: {other:?}");
            Ok(())
        }
        Err(e) => Err(anyhow::anyhow!("waiting for commands failed: {e:?}")),
    }
}

struct Sim {
    cell: CellConfig,
    planner: EpisodePlanner,
    ports: Ports,
    clock: MonotonicClock,
    state_stamp: HeaderStamper,
    feedback_stamp: HeaderStamper,
    truth_stamp: HeaderStamper,
    map_stamp: HeaderStamper,
    expected: Vec<u32>,
    gate: TickGate,
    /// The iceoryx2 node each robot registered from: its death drops the robot.
    nodes: std::collections::BTreeMap<u32, u128>,
    /// Sweeps in a row that did not see a robot's node (a live node whose details
    /// cannot be read for a moment is not listed: one sweep is not enough).
    unseen: std::collections::BTreeMap<u32, u32>,
    world: World,
    episode: Option<Episode>,
    phase: SimPhase,
    /// Ticks since the run started (the header tick) and within the episode.
    tick: u64,
    episode_tick: u32,
    map_seq: u64,
    tasks_done_before: u32,
    tasks_total: u32,
    frames_ignored: u32,
    /// Real time: commands superseded by a later one of the same robot before
    /// the tick took them, this episode (no answer goes to them; the log says how many).
    superseded: u64,
    started_waiting: Instant,
    last_progress: Instant,
    digests: std::io::BufWriter<std::fs::File>,
}

impl Sim {
    fn new(
        cell: CellConfig,
        file_structure: Option<Structure>,
        ports: Ports,
        digests: std::io::BufWriter<std::fs::File>,
    ) -> Self {
        let planner = EpisodePlanner::new(&cell, file_structure);
        let world = planner.episode(0).world;
        // Every agent takes part in the tick: robots, feeder and fixture.
        let expected = cell.agents.iter().map(|a| a.id).collect();
        Self {
            planner,
            ports,
            clock: MonotonicClock,
            state_stamp: HeaderStamper::new(SIM_SENDER),
            feedback_stamp: HeaderStamper::new(SIM_SENDER),
            truth_stamp: HeaderStamper::new(SIM_SENDER),
            map_stamp: HeaderStamper::new(SIM_SENDER),
            expected,
            gate: TickGate::default(),
            nodes: Default::default(),
            unseen: Default::default(),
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
            started_waiting: Instant::now(),
            last_progress: Instant::now(),
            digests,
            cell,
        }
    }

    fn lockstep(&self) -> bool {
        self.cell.clock.mode == ClockMode::Lockstep
    }

    fn on_commands(&mut self, inlet: &Inlet<ActuatorCmd>) -> Result<()> {
        inlet.clear_events()?;
        while let Some(sample) = inlet.receive()? {
            let cmd = *sample.payload();
            let node = sample.header().node_id().value();
            drop(sample);
            self.take_command(cmd, node)?;
        }
        if self.phase == SimPhase::Running && self.lockstep() && self.gate.ready() {
            self.step()?;
        }
        Ok(())
    }

    fn take_command(&mut self, cmd: ActuatorCmd, node: u128) -> Result<()> {
        let running_tick = match (self.phase, self.lockstep()) {
            (SimPhase::Running, true) => intake::TickRule::Exact(self.tick),
            (SimPhase::Running, false) => intake::TickRule::Next,
            _ => intake::TickRule::NotRunning,
        };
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
                self.answer(&cmd, Effect::rejected(reason))?;
            }
            Intake::Register => {
                self.nodes.insert(cmd.robot, node);
                self.register(&cmd)?
            }
            Intake::Deregister => {
                info!("agent {} leaves the cell", cmd.robot);
                self.gate.unregister(cmd.robot);
                if let Some(r) = self.world.robot_index(cmd.robot) {
                    actuator::let_go(&mut self.world, r);
                    self.world.robots[r].registered = false;
                }
                self.answer(
                    &cmd,
                    Effect {
                        outcome: Outcome::Ok,
                        detail: 0,
                        other: 0,
                    },
                )?;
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
                    self.answer(&cmd, Effect::rejected(reason))?;
                }
            }
        }
        Ok(())
    }

    fn register(&mut self, cmd: &ActuatorCmd) -> Result<()> {
        let again = self.gate.is_registered(cmd.robot);
        if self.phase == SimPhase::Waiting && self.gate.registered().next().is_none() {
            // The wait for the others counts from the first registration.
            self.started_waiting = Instant::now();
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
        }
        info!(
            "agent {} registered{}",
            cmd.robot,
            if again { " again" } else { "" }
        );
        self.answer(
            cmd,
            Effect {
                outcome: Outcome::Registered,
                detail: 0,
                other: 0,
            },
        )?;
        self.last_progress = Instant::now();
        if self.phase == SimPhase::Waiting
            && self.expected.iter().all(|&id| self.gate.is_registered(id))
        {
            self.start_episode(0)?;
        } else {
            // Late joiners need the current map and the state of the tick to act on.
            if self.phase != SimPhase::Waiting {
                self.publish_map()?;
            }
            self.publish_state()?;
        }
        Ok(())
    }

    fn on_timer(&mut self) -> Result<()> {
        self.ports.map.update_connections()?;
        self.ports.state.update_connections()?;
        self.ports.truth.update_connections()?;
        match self.phase {
            SimPhase::Waiting => {
                let waited = self.started_waiting.elapsed();
                let any = self.gate.registered().next().is_some();
                if any && waited >= Duration::from_millis(self.cell.clock.register_timeout_ms) {
                    let missing: Vec<_> = self
                        .expected
                        .iter()
                        .filter(|&&id| !self.gate.is_registered(id))
                        .collect();
                    warn!("starting without robots {missing:?}: not registered after {waited:?}");
                    self.start_episode(0)?;
                }
            }
            SimPhase::Running if self.lockstep() => {
                let stalled = self.last_progress.elapsed()
                    >= Duration::from_millis(self.cell.clock.stall_timeout_ms);
                if stalled && !self.gate.ready() {
                    for id in self.gate.missing() {
                        warn!(
                            "robot {id} sent no command for tick {} in {} ms: dropped from the tick (it may register again)",
                            self.tick, self.cell.clock.stall_timeout_ms
                        );
                        self.drop_robot(id)?;
                    }
                    self.last_progress = Instant::now();
                    if self.gate.ready() {
                        self.step()?;
                    } else {
                        self.publish_state()?;
                    }
                }
            }
            SimPhase::Running => self.step()?,
            SimPhase::Finished => {}
        }
        Ok(())
    }

    /// Takes a robot out of the tick, and tells it so: a robot that is still alive
    /// registers again.
    fn drop_robot(&mut self, id: u32) -> Result<()> {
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
        self.answer(&notice, Effect::rejected(RejectReason::NotRegistered))
    }

    /// A registered robot whose node is no longer alive died: the tick does not
    /// wait for it (it registers again when it comes back).
    fn drop_vanished(&mut self, nodes: &[ipc::NodeInfo]) {
        let registered: Vec<u32> = self.gate.registered().collect();
        for id in registered {
            let Some(&node) = self.nodes.get(&id) else {
                continue;
            };
            let dead = nodes.iter().any(|n| !n.alive && n.id == node);
            let alive = nodes.iter().any(|n| n.alive && n.id == node);
            let unseen = self.unseen.entry(id).or_default();
            *unseen = if alive { 0 } else { *unseen + 1 };
            if dead || *unseen >= 2 {
                self.unseen.remove(&id);
                warn!("robot-{id} is gone (its node is dead): dropped from the tick");
                if let Err(e) = self.drop_robot(id) {
                    warn!("cannot tell robot-{id}: {e:#}");
                }
            }
        }
        if self.phase == SimPhase::Running && self.lockstep() && self.gate.ready() {
            if let Err(e) = self.step() {
                warn!("cannot step: {e:#}");
            }
        }
    }

    fn start_episode(&mut self, index: u32) -> Result<()> {
        let episode = self.planner.episode(index);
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
        self.publish_map()?;
        self.publish_truth()?;
        self.last_progress = Instant::now();
        self.publish_state()
    }

    /// Applies the tick's commands in robot id order and advances the clock.
    fn step(&mut self) -> Result<()> {
        let two_robot = self.cell.scenario.two_robot_insertions;
        let feeder = self.cell.feeder().map(|f| f.id);
        self.world.jam = None;
        for cmd in self.gate.take() {
            let effect = match self.world.robot_index(cmd.robot) {
                Some(r) => actuator::apply(&mut self.world, r, &cmd, two_robot),
                None => actuator::apply_device(&mut self.world, &cmd, feeder == Some(cmd.robot)),
            };
            self.answer(&cmd, effect)?;
        }
        self.tick += 1;
        self.episode_tick += 1;
        self.last_progress = Instant::now();
        let digest = self.world.digest(self.tick);
        let index = self.episode.as_ref().map_or(0, |e| e.index);
        let _ = writeln!(self.digests, "{index} {} {digest:016x}", self.tick);
        if self.world.all_inserted()
            || self.episode_tick >= self.cell.scenario.max_ticks_per_episode
        {
            let done = self.world.tasks_done();
            info!(
                "episode {index} over after {} ticks: {done}/{} tasks done",
                self.episode_tick,
                self.world.parts.len()
            );
            if self.superseded > 0 {
                info!(
                    "episode {index}: {} commands superseded by a later one of the same robot within a tick",
                    std::mem::take(&mut self.superseded)
                );
            }
            self.flush_digests();
            if index + 1 < self.planner.episode_count() {
                return self.start_episode(index + 1);
            }
            self.tasks_done_before += done;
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

    fn answer(&mut self, cmd: &ActuatorCmd, effect: Effect) -> Result<()> {
        let header = self.feedback_stamp.next(self.tick, &self.clock);
        let frame = actuator::feedback_frame(&self.world, header, cmd, &effect);
        Ok(self.ports.feedback.send(frame)?)
    }

    fn publish_state(&mut self) -> Result<()> {
        let mut state = SimState {
            header: self.state_stamp.next(self.tick, &self.clock),
            phase: self.phase as u8,
            lockstep: self.lockstep() as u8,
            episode: self.episode.as_ref().map_or(0, |e| e.index),
            episodes_total: self.planner.episode_count(),
            episode_tick: self.episode_tick,
            map_seq: self.map_seq,
            tasks_total: self.tasks_total,
            frames_ignored: self.frames_ignored,
            ..Default::default()
        };
        self.world.fill_state(&mut state);
        state.tasks_done_total = match self.phase {
            SimPhase::Finished => self.tasks_done_before,
            _ => self.tasks_done_before + self.world.tasks_done(),
        };
        state.faults_total = self.world.robots.iter().map(|r| r.faults).sum();
        state.digest = self.world.digest(self.tick);
        Ok(self.ports.state.send(state)?)
    }

    fn publish_map(&mut self) -> Result<()> {
        let cells = self.world.structure.top_view();
        let header = MapHeader {
            header: self.map_stamp.next(self.tick, &self.clock),
            episode: self.episode.as_ref().map_or(0, |e| e.index),
            width: self.world.structure.width,
            height: self.world.structure.height,
            map_seq: self.map_seq,
        };
        Ok(self.ports.map.send(header, &cells)?)
    }

    fn publish_truth(&mut self) -> Result<()> {
        let Some(e) = &self.episode else {
            return Ok(());
        };
        let mut optimal = [0u32; MAX_TASKS];
        for (slot, &o) in optimal.iter_mut().zip(&e.optimal) {
            *slot = o;
        }
        let truth = SimTruth {
            header: self.truth_stamp.next(self.tick, &self.clock),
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
        };
        Ok(self.ports.truth.send(truth)?)
    }

    fn flush_digests(&mut self) {
        let _ = self.digests.flush();
    }
}
