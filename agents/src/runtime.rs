//! The agent process: a thin shell of ports around the pure [`AgentLoop`]. It
//! drains the inlets in a fixed order (the state first, so that whatever was
//! sent before it — the sensor, collaboration frames and taught plans a peer sent
//! before its command, feedback, maps — is in hand when it is), lets the loop
//! ask the agent's [`Brain`] for its turn, and sends what the loop leaves.

use crate::agent_loop::{AgentLoop, Outgoing};
use crate::brain::{Brain, MAX_TAUGHT_STEPS};
use crate::social::teaching;
use anyhow::Result;
use cell_shared::clock::MonotonicClock;
use cell_shared::config::{AgentKind, CellConfig, ClockMode};
use cell_shared::frames::*;
use cell_shared::ipc::{self, Inlet, Outlet, SliceInlet, SliceOutlet};
use cell_shared::services::{CellServices, RECORDER_BUFFER_FACTOR};
use cell_shared::topics::{Reader, Topic};
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::time::Duration;
use tracing::info;

/// How often an unregistered agent asks again.
const REGISTER_RETRY: Duration = Duration::from_millis(500);

struct Ports {
    cmd: Outlet<ActuatorCmd>,
    collab: Outlet<Collab>,
    experience: SliceOutlet<ExperienceHeader>,
    social: Outlet<SocialState>,
    metrics: Outlet<TaskMetrics>,
    vision: SliceOutlet<VisionAgentHeader>,
}

impl Ports {
    /// Publishes everything, then wakes each topic's readers once (a reader
    /// woken finds the whole batch).
    fn send(&self, out: Vec<Outgoing>) -> Result<()> {
        for o in out {
            match o {
                Outgoing::Cmd(c) => self.cmd.publish(c)?,
                Outgoing::Collab(c) => self.collab.publish(c)?,
                Outgoing::Teach(h, payload) => self.experience.publish(h, &payload)?,
                Outgoing::Social(s) => self.social.publish(*s)?,
                Outgoing::Metrics(m) => self.metrics.publish(m)?,
                Outgoing::Vision(h, shadow) => self.vision.publish(h, &shadow)?,
            }
        }
        // The command last: the sim, woken by it, goes on to the next tick.
        self.collab.wake()?;
        self.experience.wake()?;
        self.social.wake()?;
        self.metrics.wake()?;
        self.vision.wake()?;
        self.cmd.wake()?;
        Ok(())
    }
}

struct Inlets {
    state: Inlet<SimState>,
    feedback: Inlet<ActuatorFeedback>,
    map: SliceInlet<MapHeader>,
    collab: Inlet<Collab>,
    experience: SliceInlet<ExperienceHeader>,
    /// Only a fixture's: the contract refuses it to anyone else.
    sensor: Option<Inlet<FixtureSensor>>,
}

impl Inlets {
    /// Every topic this agent may read, each opened as `reader` (the contract
    /// refuses a topic the reader may not know).
    fn open(
        node: &Node<iceoryx2::prelude::ipc::Service>,
        services: &CellServices,
        reader: Reader,
    ) -> Result<Self> {
        let buffer = Some(services.sizing.buffer);
        Ok(Self {
            state: Inlet::open_for(node, services, reader, buffer)?,
            feedback: Inlet::open_for(node, services, reader, buffer)?,
            map: SliceInlet::open_for(node, services, reader)?,
            // Collaboration frames of a whole tick must fit: the largest buffer allowed.
            collab: Inlet::open_for(
                node,
                services,
                reader,
                Some(services.sizing.buffer * RECORDER_BUFFER_FACTOR),
            )?,
            experience: SliceInlet::open_for(node, services, reader)?,
            sensor: match reader.may_read(Topic::FixtureSensor) {
                true => Some(Inlet::open_for(node, services, reader, buffer)?),
                false => None,
            },
        })
    }

    /// Everything waiting, into the loop, in the order the loop expects. The
    /// state is taken first: whatever belongs to its tick (the sensor, the
    /// feedback, a new map, the collaboration frames and plans sent before the
    /// commands that let the sim go on) was published before it, so it is there
    /// when the state is — taken after it, none of it can be missed by a hair
    /// and come a turn late.
    fn drain(&self, agent: &mut AgentLoop, brain: &mut dyn Brain) -> Result<()> {
        // Only the state's listener wakes the agent (see `run`).
        self.state.clear_events()?;
        while let Some(s) = self.state.receive()? {
            agent.state(*s.payload());
        }
        if let Some(sensor) = &self.sensor {
            while let Some(s) = sensor.receive()? {
                agent.sensor(*s.payload(), brain);
            }
        }
        while let Some(c) = self.collab.receive()? {
            agent.collab(*c.payload());
        }
        while let Some(e) = self.experience.receive()? {
            agent.taught(*e.user_header(), e.payload().to_vec());
        }
        while let Some(m) = self.map.receive()? {
            agent.map(*m.user_header(), m.payload());
        }
        while let Some(f) = self.feedback.receive()? {
            agent.feedback(*f.payload(), brain);
        }
        agent.end_batch(brain)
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
        cmd: Outlet::open(&node, &services)?,
        collab: Outlet::open(&node, &services)?,
        experience: SliceOutlet::open(
            &node,
            &services,
            cells + 4 + 6 * MAX_TAUGHT_STEPS + teaching::MAX_KNOWLEDGE_BYTES,
        )?,
        social: Outlet::open(&node, &services)?,
        metrics: Outlet::open(&node, &services)?,
        vision: SliceOutlet::open(&node, &services, cells)?,
    };
    let reader = Reader::agent(cell.agent(id).map_or(AgentKind::Robot, |a| a.kind));
    let inlets = Inlets::open(&node, &services, reader)?;
    // One wake-up a tick: everything of a tick an agent reads (the sensor,
    // feedback, a new map, the peers' collaboration frames and plans, sent
    // before the commands that let the sim go on) is published before the state
    // that ends it, so the state's event alone wakes the agent; the other
    // listeners exist (for a late reader's sake) but are never waited on.
    let waitset = ipc::waitset()?;
    let g_state = waitset
        .attach_notification(&inlets.state.listener)
        .map_err(|e| anyhow::anyhow!("cannot attach a listener: {e:?}"))?;
    let g_timer = waitset
        .attach_interval(REGISTER_RETRY)
        .map_err(|e| anyhow::anyhow!("cannot attach the timer: {e:?}"))?;
    // Over several hosts a frame's event can come before the frame
    // (`ipc::LINK_POLL`), and a state before what it follows: an agent also
    // looks without a wake-up, and acts once the state's counts are met.
    let g_poll = match cell.multi_host() {
        false => None,
        true => Some(
            waitset
                .attach_interval(ipc::LINK_POLL)
                .map_err(|e| anyhow::anyhow!("cannot attach the link's poll: {e:?}"))?,
        ),
    };
    let lockstep = cell.clock.mode == ClockMode::Lockstep;
    info!(agent = id, cell = %cell.name, "up; registering with the sim");
    let mut agent = AgentLoop::new(id, lockstep, Box::new(MonotonicClock));
    if cell.multi_host() {
        agent.await_frames(inlets.sensor.is_some());
    }
    ports.send(agent.take())?;
    let mut failure = None;
    let result = ipc::run_waitset(&waitset, |att| {
        let r = if att.has_event_from(&g_timer) {
            // Now and then the rest too: an answer that came with no state (a
            // registration refused, say) must not wait for one.
            agent.woke();
            agent.timer(brain);
            inlets.drain(&mut agent, brain)
        } else if att.has_event_from(&g_state) {
            agent.woke();
            inlets.drain(&mut agent, brain)
        } else if g_poll.as_ref().is_some_and(|g| att.has_event_from(g)) {
            inlets.drain(&mut agent, brain)
        } else {
            Ok(())
        };
        match r.and_then(|()| ports.send(agent.take())) {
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
    agent.leave();
    let _ = ports.send(agent.take());
    match result {
        Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) | Ok(_) => {
            info!(agent = id, "stopping on request");
            Ok(())
        }
        Err(e) => Err(anyhow::anyhow!("waiting failed: {e:?}")),
    }
}
