//! The robot process: registers with the sim, takes maps, state and feedback, and
//! answers every tick with one command from its strategy.

use super::recognizer::{self, Recognizer};
use super::strategy::Strategy;
use crate::learning::experience::ExperienceStore;
use anyhow::Result;
use cell_shared::clock::MonotonicClock;
use cell_shared::config::CellConfig;
use cell_shared::frames::*;
use cell_shared::ipc::{self, Inlet, Outlet, SliceInlet, SliceOutlet};
use cell_shared::lock::FolderLock;
use cell_shared::services::{CellServices, Topic};
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::path::Path;
use std::time::Duration;
use tracing::{info, warn};

/// How often an unregistered robot asks again.
const REGISTER_RETRY: Duration = Duration::from_millis(500);

/// Runs robot `id` of `cell` until SIGINT or SIGTERM.
pub fn run(cell: CellConfig, cell_file: Option<&Path>, id: u32, agent_dir: &Path) -> Result<()> {
    let agent = cell
        .agent(id)
        .ok_or_else(|| anyhow::anyhow!("the cell file has no agent with id {id}"))?
        .clone();
    let _lock = FolderLock::acquire(agent_dir)?;
    let recognizer = Recognizer::open(&cell, cell_file, agent_dir)?;
    let (experience, note) = ExperienceStore::open(agent_dir);
    if let Some(note) = note {
        warn!("{note}");
    }
    info!("experience of {} classes", experience.classes.len());
    let config = ipc::iox_config()?;
    let node = ipc::create_node(&config, &cell.name, &agent.name())?;
    let services = CellServices::new(&cell);
    let cmd: Outlet<ActuatorCmd> = ipc::fixed_outlet(
        &node,
        &services,
        Topic::ActuatorCmd,
        &services.actuator_cmd(&node)?,
    )?;
    let state_in: Inlet<SimState> = ipc::inlet(
        &node,
        &services,
        Topic::SimState,
        &services.sim_state(&node)?,
    )?;
    let feedback_in: Inlet<ActuatorFeedback> = ipc::inlet(
        &node,
        &services,
        Topic::ActuatorFeedback,
        &services.actuator_feedback(&node)?,
    )?;
    let map_in: SliceInlet<MapHeader> = ipc::slice_inlet(
        &node,
        &services,
        Topic::VisionMap,
        &services.vision_map(&node)?,
    )?;
    let cells = cell.grid.width as usize * cell.grid.height as usize;
    let vision_out: SliceOutlet<VisionAgentHeader> = ipc::slice_outlet(
        &node,
        &services,
        Topic::VisionAgent,
        &services.vision_agent(&node)?,
        cells,
    )?;
    let metrics_out: Outlet<TaskMetrics> = ipc::fixed_outlet(
        &node,
        &services,
        Topic::AgentMetrics,
        &services.agent_metrics(&node)?,
    )?;

    let waitset = ipc::waitset()?;
    let attach = |l| {
        waitset
            .attach_notification(l)
            .map_err(|e| anyhow::anyhow!("cannot attach a listener: {e:?}"))
    };
    let g_state = attach(&state_in.listener)?;
    let g_feedback = attach(&feedback_in.listener)?;
    let g_map = attach(&map_in.listener)?;
    let g_timer = waitset
        .attach_interval(REGISTER_RETRY)
        .map_err(|e| anyhow::anyhow!("cannot attach the timer: {e:?}"))?;

    let [hx, hy] = cell.home_of(&agent);
    let mut robot = Robot {
        id,
        z_levels: cell.grid.z_levels,
        strategy: Strategy::new(id, (hx, hy), cell.seed).with_experience(experience),
        agent_dir: agent_dir.to_path_buf(),
        metrics_out,
        metrics_stamp: HeaderStamper::new(id),
        cmd,
        vision_out,
        vision_stamp: HeaderStamper::new(id),
        recognizer,
        stamp: HeaderStamper::new(id),
        clock: MonotonicClock,
        registered: false,
        register_tries: 0,
        last_acted: None,
        latest: None,
        ignored: 0,
        warned_mismatch: false,
    };
    info!(robot = id, cell = %cell.name, "robot up; registering with the sim");
    robot.register()?;
    let mut failure = None;
    let result = waitset.wait_and_process(|att| {
        let r = if att.has_event_from(&g_timer) {
            robot.on_timer()
        } else if att.has_event_from(&g_state)
            || att.has_event_from(&g_feedback)
            || att.has_event_from(&g_map)
        {
            robot.on_frames(&state_in, &map_in, &feedback_in)
        } else {
            Ok(())
        };
        match r {
            Ok(()) => CallbackProgression::Continue,
            Err(e) => {
                failure = Some(e);
                CallbackProgression::Stop
            }
        }
    });
    if let Some(e) = failure {
        return Err(e);
    }
    // Leaving on purpose: tell the sim so it does not wait for us.
    let _ = robot.send(CommandKind::Deregister, [0; 3], 0, 0);
    match result {
        Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) | Ok(_) => {
            info!(robot = id, "robot stopping on request");
            Ok(())
        }
        Err(e) => Err(anyhow::anyhow!("waiting failed: {e:?}")),
    }
}

struct Robot {
    id: u32,
    z_levels: u16,
    strategy: Strategy,
    cmd: Outlet<ActuatorCmd>,
    vision_out: SliceOutlet<VisionAgentHeader>,
    vision_stamp: HeaderStamper,
    recognizer: Recognizer,
    agent_dir: std::path::PathBuf,
    metrics_out: Outlet<TaskMetrics>,
    metrics_stamp: HeaderStamper,
    stamp: HeaderStamper,
    clock: MonotonicClock,
    registered: bool,
    register_tries: u32,
    /// Tick of the last state answered.
    last_acted: Option<u64>,
    latest: Option<SimState>,
    /// Frames ignored (another contract version, another sender than the sim).
    ignored: u64,
    warned_mismatch: bool,
}

impl Robot {
    fn send(&mut self, kind: CommandKind, d: [i8; 3], arg: i8, tick: u64) -> Result<()> {
        let mut c = ActuatorCmd::new(self.stamp.next(tick, &self.clock), self.id, kind);
        c.dx = d[0];
        c.dy = d[1];
        c.dz = d[2];
        c.arg = arg;
        Ok(self.cmd.send(c)?)
    }

    fn register(&mut self) -> Result<()> {
        self.register_tries += 1;
        if self.register_tries.is_multiple_of(20) {
            info!(
                robot = self.id,
                "still no answer from the sim after {} tries; waiting", self.register_tries
            );
        }
        self.send(CommandKind::Register, [0; 3], 0, 0)
    }

    fn on_timer(&mut self) -> Result<()> {
        if !self.registered {
            self.register()?;
        }
        Ok(())
    }

    /// Passes frames of the sim that speak our contract version; ignores and
    /// counts the rest, with a log line now and then.
    fn current<T>(&mut self, header: &Header, what: &str, value: T) -> Option<T> {
        if header.is_current() && header.sender == SIM_SENDER {
            return Some(value);
        }
        self.ignored += 1;
        if self.ignored.is_power_of_two() {
            let why = if header.is_current() {
                format!("from sender {} (not the sim)", header.sender)
            } else {
                format!(
                    "of contract version {} (this robot speaks {CONTRACT_VERSION})",
                    header.contract_version
                )
            };
            warn!(
                robot = self.id,
                "ignored {} frame(s); latest a {what} {why}", self.ignored
            );
        }
        None
    }

    fn on_frames(
        &mut self,
        state_in: &Inlet<SimState>,
        map_in: &SliceInlet<MapHeader>,
        feedback_in: &Inlet<ActuatorFeedback>,
    ) -> Result<()> {
        state_in.clear_events()?;
        map_in.clear_events()?;
        feedback_in.clear_events()?;
        // State first, then map and feedback: whatever the sim sent before the
        // state is then in hand when the robot decides.
        while let Some(s) = state_in.receive()? {
            let s = *s.payload();
            if let Some(s) = self.current(&s.header, "sim/state", s) {
                if self.latest.is_some_and(|l| s.header.seq < l.header.seq) && self.registered {
                    // A new sim counts from 0: it does not know us yet.
                    warn!(robot = self.id, "the sim restarted; registering again");
                    self.registered = false;
                    self.last_acted = None;
                    self.register()?;
                }
                self.latest = Some(s);
            }
        }
        // Maps are taken now but applied after the feedback: the sim answers a
        // tick before it sends the next episode's map, so whatever feedback came
        // before a map is in hand when the map is (the last task of an episode
        // must be finished before the new map resets the task).
        let mut pending = None;
        while let Some(m) = map_in.receive()? {
            let h = *m.user_header();
            if self.current(&h.header, "vision/map", ()).is_none() {
                continue;
            }
            match h.validate(m.payload()) {
                Ok(()) => pending = Some((h, m.payload().to_vec())),
                Err(e) => warn!(robot = self.id, "ignored a malformed map: {e}"),
            }
        }
        while let Some(f) = feedback_in.receive()? {
            let f = *f.payload();
            if f.cmd_sender != self.id || self.current(&f.header, "actuator/feedback", ()).is_none()
            {
                continue;
            }
            match f.outcome() {
                Some(Outcome::Registered) => {
                    // Only a new registration lets the robot answer the current
                    // tick again (a late answer to a retry must not).
                    if !self.registered {
                        info!(robot = self.id, "registered with the sim");
                        self.registered = true;
                        self.last_acted = None;
                    }
                }
                Some(Outcome::Rejected)
                    if RejectReason::from_code(f.detail) == Some(RejectReason::NotRegistered) =>
                {
                    warn!(
                        robot = self.id,
                        "the sim no longer counts this robot; registering again"
                    );
                    self.registered = false;
                    self.register()?;
                }
                Some(Outcome::Rejected) => warn!(
                    robot = self.id,
                    "command {} rejected: {:?}",
                    f.cmd_seq,
                    RejectReason::from_code(f.detail)
                ),
                _ => self.strategy.on_feedback(&f),
            }
        }
        if let Some((h, cells)) = pending.filter(|(h, _)| h.map_seq != self.strategy.map_seq()) {
            self.learnt()?;
            let class = self.recognize(&h, &cells)?;
            self.strategy.on_map(&h, &cells, self.z_levels, class);
            let (class, shift) = self.strategy.anchoring();
            if let Some(c) = class.filter(|c| self.strategy.experience().class(*c).is_some()) {
                info!(
                    robot = self.id,
                    "experience of class {c} applies; map aligned by {shift:?}"
                );
            }
        }
        self.learnt()?;
        self.act()
    }

    /// Saves what the strategy learnt and reports finished tasks.
    fn learnt(&mut self) -> Result<()> {
        if self.strategy.take_dirty() {
            if let Err(e) = self.strategy.experience().save(&self.agent_dir) {
                warn!(robot = self.id, "cannot save experience: {e}");
            }
        }
        for r in self.strategy.take_reports() {
            let s = &r.stats;
            info!(
                robot = self.id,
                "task done: episode {} part {}: {} actions, {} faults{}",
                r.episode,
                r.part,
                s.actions,
                s.faults,
                if s.experience_used {
                    format!(", plan kept {}/{}", s.plan_kept, s.plan_steps)
                } else {
                    String::new()
                }
            );
            let frame = TaskMetrics {
                header: self.metrics_stamp.next(0, &self.clock),
                episode: r.episode,
                part: r.part,
                experience_used: s.experience_used as u8,
                _pad: [0; 2],
                class: r.class.map_or(NO_CLASS, |c| c as i32),
                actions: s.actions,
                faults: s.faults,
                trials: s.trials,
                plan_steps: s.plan_steps,
                plan_kept: s.plan_kept,
            };
            self.metrics_out.send(frame)?;
        }
        Ok(())
    }

    /// A new work-space map through the network; what it made of it on
    /// `vision/agent`. Returns the class.
    fn recognize(&mut self, h: &MapHeader, cells: &[u8]) -> Result<Option<u32>> {
        let (p, xs) = match self.recognizer.present(cells) {
            Ok(r) => r,
            Err(e) => {
                warn!(robot = self.id, "cannot recognize map {}: {e}", h.map_seq);
                return Ok(None);
            }
        };
        info!(
            robot = self.id,
            "map {} (episode {}): class {} T {:.3}{}",
            h.map_seq,
            h.episode,
            p.class,
            p.t,
            if p.new { " (new)" } else { "" }
        );
        let header = VisionAgentHeader {
            header: self.vision_stamp.next(h.header.tick, &self.clock),
            map_seq: h.map_seq,
            class: p.class as i32,
            similarity: p.t as f32,
            new_class: p.new as u8,
            _pad: [0; 3],
            width: h.width,
            height: h.height,
        };
        self.vision_out.send(header, &recognizer::quantize(&xs))?;
        Ok(Some(p.class as u32))
    }

    fn act(&mut self) -> Result<()> {
        let Some(state) = self.latest else {
            return Ok(());
        };
        if !self.registered || state.phase() != Some(SimPhase::Running) {
            return Ok(());
        }
        let tick = state.header.tick;
        if self.last_acted == Some(tick) {
            return Ok(());
        }
        if state.robot(self.id).is_some_and(|r| r.registered == 0) {
            // The state predates our registration; the sim sends a fresh one.
            return Ok(());
        }
        if let Some(why) = self.strategy.mismatch(&state) {
            if !self.warned_mismatch {
                warn!(robot = self.id, "cannot act: {why}");
                self.warned_mismatch = true;
            }
        }
        let d = self.strategy.decide(&state);
        self.last_acted = Some(tick);
        self.send(d.kind, d.d, d.arg, tick)
    }
}
