//! The agent runtime: the process plumbing every agent shares. It registers with
//! the sim (again when dropped or when the sim restarts), takes state, maps,
//! feedback and collaboration frames, keeps the collaboration frames in the
//! ordered inbox, and once per tick asks the agent's [`Brain`] for its turn: the
//! collaboration frames it sends first, then its command. Frames not from the sim
//! or of another contract version are ignored and counted.

use crate::social::inbox::Inbox;
use anyhow::Result;
use cell_shared::clock::MonotonicClock;
use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::frames::*;
use cell_shared::ipc::{self, Inlet, Outlet, SliceInlet, SliceOutlet};
use cell_shared::services::{CellServices, Topic, RECORDER_BUFFER_FACTOR};
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// How often an unregistered agent asks again.
const REGISTER_RETRY: Duration = Duration::from_millis(500);
/// Most steps of a taught plan (bounds the `collab/experience` sample size).
pub const MAX_TAUGHT_STEPS: usize = 4096;

/// A taught plan as received: its header and payload.
pub type Taught = (ExperienceHeader, Vec<u8>);

/// What an agent does in one tick.
#[derive(Debug, Clone, Default)]
pub struct Turn {
    pub kind: Option<CommandKind>,
    pub d: [i8; 3],
    pub arg: i8,
    /// Collaboration frames to send (header filled in by the runtime).
    pub collab: Vec<Collab>,
    /// Plans to teach: header (its `header` filled in by the runtime) and payload.
    pub teach: Vec<Taught>,
    /// The agent's social state to publish, if it changed.
    pub social: Option<SocialState>,
}

/// The agent's mind; the runtime does the talking.
pub trait Brain {
    /// A new work-space map of the sim.
    fn on_map(&mut self, _header: &MapHeader, _cells: &[u8]) -> Result<Option<VisionOut>> {
        Ok(None)
    }
    /// The sim's answer to one of this agent's commands.
    fn on_feedback(&mut self, feedback: &ActuatorFeedback);
    /// The turn's command went out with this sequence number (feedback names it:
    /// in real time an answer can come for an older command than the last).
    fn on_command_sent(&mut self, _seq: u64) {}
    /// After each batch of frames: what to report (task metrics), saved state.
    fn after_frames(&mut self) -> Vec<TaskMetrics> {
        Vec::new()
    }
    /// The turn for the tick of `state`, with the frames due. `now` counts ticks in
    /// lockstep and milliseconds in real time (for heartbeat deadlines).
    fn on_tick(
        &mut self,
        state: &SimState,
        due: Vec<Collab>,
        taught: Vec<Taught>,
        now: u64,
    ) -> Turn;
    /// The social state as it stands, published now and then while no episode
    /// runs (so an inspector attaching to an idle cell sees every agent).
    fn social(&self) -> Option<SocialState> {
        None
    }
}

/// What a robot made of a map, for `vision/agent`.
#[derive(Debug, Clone)]
pub struct VisionOut {
    pub header: VisionAgentHeader,
    pub shadow: Vec<u8>,
}

struct Ports {
    cmd: Outlet<ActuatorCmd>,
    collab: Outlet<Collab>,
    experience: SliceOutlet<ExperienceHeader>,
    social: Outlet<SocialState>,
    metrics: Outlet<TaskMetrics>,
    vision: SliceOutlet<VisionAgentHeader>,
}

struct Stamps {
    cmd: HeaderStamper,
    collab: HeaderStamper,
    experience: HeaderStamper,
    social: HeaderStamper,
    metrics: HeaderStamper,
    vision: HeaderStamper,
}

impl Stamps {
    fn new(id: u32) -> Self {
        Self {
            cmd: HeaderStamper::new(id),
            collab: HeaderStamper::new(id),
            experience: HeaderStamper::new(id),
            social: HeaderStamper::new(id),
            metrics: HeaderStamper::new(id),
            vision: HeaderStamper::new(id),
        }
    }
}

/// Runs agent `id` of `cell` with the brain `make` builds for it, under the
/// agent's own name, until SIGINT or SIGTERM.
pub fn run_agent<B: Brain>(
    cell: &CellConfig,
    id: u32,
    make: impl FnOnce(&CellConfig, u32) -> B,
) -> Result<()> {
    let agent = cell
        .agent(id)
        .ok_or_else(|| anyhow::anyhow!("the cell file has no agent with id {id}"))?;
    info!("{} up", agent.name());
    let mut brain = make(cell, id);
    run(cell, id, &agent.name(), &mut brain)
}

/// Runs agent `id` of `cell` with `brain` until SIGINT or SIGTERM.
pub fn run(cell: &CellConfig, id: u32, node_name: &str, brain: &mut dyn Brain) -> Result<()> {
    let config = ipc::iox_config()?;
    let node = ipc::create_node(&config, &cell.name, node_name)?;
    let services = CellServices::new(cell);
    let cells = cell.grid.width as usize * cell.grid.height as usize;
    let ports = Ports {
        cmd: ipc::fixed_outlet(
            &node,
            &services,
            Topic::ActuatorCmd,
            &services.actuator_cmd(&node)?,
        )?,
        collab: ipc::fixed_outlet(&node, &services, Topic::Collab, &services.collab(&node)?)?,
        experience: ipc::slice_outlet(
            &node,
            &services,
            Topic::CollabExperience,
            &services.collab_experience(&node)?,
            cells + 4 + 6 * MAX_TAUGHT_STEPS,
        )?,
        social: ipc::fixed_outlet(
            &node,
            &services,
            Topic::AgentSocial,
            &services.agent_social(&node)?,
        )?,
        metrics: ipc::fixed_outlet(
            &node,
            &services,
            Topic::AgentMetrics,
            &services.agent_metrics(&node)?,
        )?,
        vision: ipc::slice_outlet(
            &node,
            &services,
            Topic::VisionAgent,
            &services.vision_agent(&node)?,
            cells,
        )?,
    };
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
    // Collaboration frames of a whole tick must fit: the largest buffer allowed.
    let collab_in: Inlet<Collab> = Inlet::with_buffer(
        &services.collab(&node)?,
        &services.event(&node, Topic::Collab)?,
        services.name(Topic::Collab),
        Some(services.sizing.buffer * RECORDER_BUFFER_FACTOR),
    )?;
    let experience_in: SliceInlet<ExperienceHeader> = ipc::slice_inlet(
        &node,
        &services,
        Topic::CollabExperience,
        &services.collab_experience(&node)?,
    )?;

    let waitset = ipc::waitset()?;
    let attach = |l| {
        waitset
            .attach_notification(l)
            .map_err(|e| anyhow::anyhow!("cannot attach a listener: {e:?}"))
    };
    let guards = [
        attach(&state_in.listener)?,
        attach(&feedback_in.listener)?,
        attach(&map_in.listener)?,
        attach(&collab_in.listener)?,
        attach(&experience_in.listener)?,
    ];
    let g_timer = waitset
        .attach_interval(REGISTER_RETRY)
        .map_err(|e| anyhow::anyhow!("cannot attach the timer: {e:?}"))?;
    let lockstep = cell.clock.mode == ClockMode::Lockstep;
    let mut agent = Runtime {
        id,
        ports,
        stamps: Stamps::new(id),
        clock: MonotonicClock,
        registered: false,
        register_tries: 0,
        last_acted: None,
        latest: None,
        ignored: 0,
        map_seq: None,
        inbox: Inbox::new(lockstep),
        taught: Inbox::new(lockstep),
        lockstep,
        started: Instant::now(),
    };
    info!(agent = id, cell = %cell.name, "up; registering with the sim");
    agent.register()?;
    let inlets = Inlets {
        state: &state_in,
        feedback: &feedback_in,
        map: &map_in,
        collab: &collab_in,
        experience: &experience_in,
    };
    let mut failure = None;
    let result = waitset.wait_and_process(|att| {
        let r = if att.has_event_from(&g_timer) {
            agent.on_timer().and_then(|_| agent.idle(brain))
        } else if guards.iter().any(|g| att.has_event_from(g)) {
            agent.on_frames(&inlets, brain)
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
    let _ = agent.send_cmd(CommandKind::Deregister, [0; 3], 0, 0);
    match result {
        Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) | Ok(_) => {
            info!(agent = id, "stopping on request");
            Ok(())
        }
        Err(e) => Err(anyhow::anyhow!("waiting failed: {e:?}")),
    }
}

struct Inlets<'a> {
    state: &'a Inlet<SimState>,
    feedback: &'a Inlet<ActuatorFeedback>,
    map: &'a SliceInlet<MapHeader>,
    collab: &'a Inlet<Collab>,
    experience: &'a SliceInlet<ExperienceHeader>,
}

struct Runtime {
    id: u32,
    ports: Ports,
    stamps: Stamps,
    clock: MonotonicClock,
    registered: bool,
    register_tries: u32,
    /// Tick of the last state answered.
    last_acted: Option<u64>,
    latest: Option<SimState>,
    /// Frames ignored (another contract version, another sender than the sim).
    ignored: u64,
    map_seq: Option<u64>,
    inbox: Inbox<Collab>,
    taught: Inbox<Taught>,
    lockstep: bool,
    started: Instant,
}

impl Runtime {
    /// Sends a command; returns its sequence number.
    fn send_cmd(&mut self, kind: CommandKind, d: [i8; 3], arg: i8, tick: u64) -> Result<u64> {
        let mut c = ActuatorCmd::new(self.stamps.cmd.next(tick, &self.clock), self.id, kind);
        c.dx = d[0];
        c.dy = d[1];
        c.dz = d[2];
        c.arg = arg;
        self.ports.cmd.send(c)?;
        Ok(c.header.seq)
    }

    fn register(&mut self) -> Result<()> {
        self.register_tries += 1;
        if self.register_tries.is_multiple_of(20) {
            info!(
                agent = self.id,
                "still no answer from the sim after {} tries; waiting", self.register_tries
            );
        }
        self.send_cmd(CommandKind::Register, [0; 3], 0, 0)?;
        Ok(())
    }

    /// While no episode runs, the social state goes out with the timer.
    fn idle(&mut self, brain: &mut dyn Brain) -> Result<()> {
        let running = self
            .latest
            .is_some_and(|s| s.phase() == Some(SimPhase::Running));
        if self.registered && !running {
            if let Some(mut s) = brain.social() {
                let tick = self.latest.map_or(0, |l| l.header.tick);
                s.header = self.stamps.social.next(tick, &self.clock);
                s.idle = 1;
                self.ports.social.send(s)?;
            }
        }
        Ok(())
    }

    fn on_timer(&mut self) -> Result<()> {
        if !self.registered {
            self.register()?;
        }
        Ok(())
    }

    /// Passes frames of the sim that speak our contract version; ignores and
    /// counts the rest, with a log line now and then.
    fn is_from_sim(&mut self, header: &Header, what: &str) -> bool {
        if header.is_current() && header.sender == SIM_SENDER {
            return true;
        }
        self.ignored += 1;
        if self.ignored.is_power_of_two() {
            let why = if header.is_current() {
                format!("from sender {} (not the sim)", header.sender)
            } else {
                format!(
                    "of contract version {} (this agent speaks {CONTRACT_VERSION})",
                    header.contract_version
                )
            };
            warn!(
                agent = self.id,
                "ignored {} frame(s); latest a {what} {why}", self.ignored
            );
        }
        false
    }

    fn on_frames(&mut self, inlets: &Inlets, brain: &mut dyn Brain) -> Result<()> {
        inlets.state.clear_events()?;
        inlets.map.clear_events()?;
        inlets.feedback.clear_events()?;
        inlets.collab.clear_events()?;
        inlets.experience.clear_events()?;
        // Collaboration frames wait in the inbox until they are due; they are
        // taken first so that whatever a peer sent before its command is in hand.
        while let Some(c) = inlets.collab.receive()? {
            let c = *c.payload();
            self.inbox
                .push(c.header.tick, c.header.sender, c.header.seq, c);
        }
        while let Some(e) = inlets.experience.receive()? {
            let h = *e.user_header();
            self.taught.push(
                h.header.tick,
                h.header.sender,
                h.header.seq,
                (h, e.payload().to_vec()),
            );
        }
        // State first, then map and feedback: whatever the sim sent before the
        // state is then in hand when the agent decides.
        while let Some(s) = inlets.state.receive()? {
            let s = *s.payload();
            if self.is_from_sim(&s.header, "sim/state") {
                if self.latest.is_some_and(|l| s.header.seq < l.header.seq) && self.registered {
                    // A new sim counts from 0: it does not know us yet.
                    warn!(agent = self.id, "the sim restarted; registering again");
                    self.registered = false;
                    self.last_acted = None;
                    self.register()?;
                }
                self.latest = Some(s);
            }
        }
        // Maps are taken now but applied after the feedback: the sim answers a
        // tick before it sends the next episode's map, so whatever feedback came
        // before a map is in hand when the map is.
        let mut pending = None;
        while let Some(m) = inlets.map.receive()? {
            let h = *m.user_header();
            if !self.is_from_sim(&h.header, "vision/map") {
                continue;
            }
            match h.validate(m.payload()) {
                Ok(()) => pending = Some((h, m.payload().to_vec())),
                Err(e) => warn!(agent = self.id, "ignored a malformed map: {e}"),
            }
        }
        while let Some(f) = inlets.feedback.receive()? {
            let f = *f.payload();
            if f.cmd_sender != self.id || !self.is_from_sim(&f.header, "actuator/feedback") {
                continue;
            }
            match f.outcome() {
                Some(Outcome::Registered) => {
                    // Only a new registration lets the agent answer the current
                    // tick again (a late answer to a retry must not).
                    if !self.registered {
                        info!(agent = self.id, "registered with the sim");
                        self.registered = true;
                        self.last_acted = None;
                    }
                }
                Some(Outcome::Rejected)
                    if RejectReason::from_code(f.detail) == Some(RejectReason::NotRegistered) =>
                {
                    warn!(
                        agent = self.id,
                        "the sim no longer counts this agent; registering again"
                    );
                    self.registered = false;
                    self.register()?;
                }
                Some(Outcome::Rejected) => warn!(
                    agent = self.id,
                    "command {} rejected: {:?}",
                    f.cmd_seq,
                    RejectReason::from_code(f.detail)
                ),
                _ => brain.on_feedback(&f),
            }
        }
        if let Some((h, cells)) = pending.filter(|(h, _)| Some(h.map_seq) != self.map_seq) {
            self.map_seq = Some(h.map_seq);
            self.report(brain)?;
            if let Some(mut v) = brain.on_map(&h, &cells)? {
                v.header.header = self.stamps.vision.next(h.header.tick, &self.clock);
                self.ports.vision.send(v.header, &v.shadow)?;
            }
        }
        self.report(brain)?;
        self.act(brain)
    }

    fn report(&mut self, brain: &mut dyn Brain) -> Result<()> {
        for mut m in brain.after_frames() {
            m.header = self.stamps.metrics.next(0, &self.clock);
            self.ports.metrics.send(m)?;
        }
        Ok(())
    }

    fn act(&mut self, brain: &mut dyn Brain) -> Result<()> {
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
        let now = if self.lockstep {
            tick
        } else {
            self.started.elapsed().as_millis() as u64
        };
        let due = self.inbox.due(tick);
        let taught = self.taught.due(tick);
        let turn = brain.on_tick(&state, due, taught, now);
        self.last_acted = Some(tick);
        // Collaboration first: a peer acting on tick t+1 must have it in hand.
        for mut c in turn.collab {
            c.header = self.stamps.collab.next(tick, &self.clock);
            self.ports.collab.send(c)?;
        }
        for (mut h, payload) in turn.teach {
            h.header = self.stamps.experience.next(tick, &self.clock);
            self.ports.experience.send(h, &payload)?;
        }
        if let Some(mut s) = turn.social {
            s.header = self.stamps.social.next(tick, &self.clock);
            self.ports.social.send(s)?;
        }
        let seq = self.send_cmd(
            turn.kind.unwrap_or(CommandKind::Noop),
            turn.d,
            turn.arg,
            tick,
        )?;
        brain.on_command_sent(seq);
        Ok(())
    }
}
