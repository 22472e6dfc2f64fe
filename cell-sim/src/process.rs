//! The sim process: a thin shell of ports around the pure [`SimCore`]. It hands
//! the core every command that arrives and every sweep of the cell's nodes, and
//! sends what the core emits: maps, state, truth and feedback, and the digest log.

use crate::sim_core::{Emit, SimCore};
use crate::structure::Structure;
use anyhow::{Context, Result};
use cell_shared::clock::MonotonicClock;
use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::frames::*;
use cell_shared::ipc::{self, Inlet, Outlet, SliceOutlet};
use cell_shared::services::{cell_prefix, CellServices, RECORDER_BUFFER_FACTOR};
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
    structure: SliceOutlet<StructureHeader>,
    feedback: Outlet<ActuatorFeedback>,
    sensor: Outlet<FixtureSensor>,
    digests: std::io::BufWriter<std::fs::File>,
}

impl Ports {
    /// Sends what the core emitted, in order, then wakes each topic's readers
    /// once: the state's last, so an agent woken by it finds the rest of its tick.
    fn send(&mut self, out: Vec<Emit>) -> Result<()> {
        for e in out {
            match e {
                Emit::Feedback(f) => self.feedback.publish(f)?,
                Emit::Sensor(s) => self.sensor.publish(s)?,
                Emit::Map(h, cells) => self.map.publish(h, &cells)?,
                Emit::Truth(t) => self.truth.publish(t)?,
                Emit::Structure(h, columns) => self.structure.publish(h, &columns)?,
                Emit::State(s) => self.state.publish(s)?,
                Emit::Digest {
                    episode,
                    tick,
                    digest,
                } => {
                    let _ = writeln!(self.digests, "{episode} {tick} {digest:016x}");
                }
                Emit::EpisodeOver { .. } => {
                    let _ = self.digests.flush();
                }
            }
        }
        self.feedback.wake()?;
        self.sensor.wake()?;
        self.map.wake()?;
        self.truth.wake()?;
        self.structure.wake()?;
        self.state.wake()?;
        Ok(())
    }

    /// Delivers history to late joiners.
    fn update_connections(&self) -> Result<()> {
        self.map.update_connections()?;
        self.state.update_connections()?;
        self.truth.update_connections()?;
        self.structure.update_connections()?;
        self.sensor.update_connections()?;
        Ok(())
    }
}

/// How the sim process runs.
#[derive(Debug, Clone, Copy, Default)]
pub struct Options {
    /// Remove what dead nodes of the cell left (when no supervisor does).
    pub clean_dead: bool,
    /// In lockstep, wait for the recorder to take each tick.
    pub await_recorder: bool,
}

/// Runs the sim until SIGINT or SIGTERM.
pub fn run(
    cell: CellConfig,
    file_structure: Option<Structure>,
    run_dir: &Path,
    options: Options,
) -> Result<()> {
    let clean_dead = options.clean_dead;
    let config = ipc::iox_config()?;
    let node = ipc::create_node(&config, &cell.name, "sim")?;
    let services = CellServices::new(&cell);
    let cells = cell.grid.width as usize * cell.grid.height as usize;
    let digest_path = run_dir.join("sim-digests.log");
    let digests = std::fs::File::create(&digest_path)
        .with_context(|| format!("cannot create {}", digest_path.display()))?;
    let mut ports = Ports {
        map: SliceOutlet::open(&node, &services, cells)?,
        state: Outlet::open(&node, &services)?,
        truth: Outlet::open(&node, &services)?,
        structure: SliceOutlet::open(&node, &services, cells * COLUMN_BYTES)?,
        feedback: Outlet::open(&node, &services)?,
        sensor: Outlet::open(&node, &services)?,
        digests: std::io::BufWriter::new(digests),
    };
    // Every agent's command of a tick must fit, beside whatever tools and faulty
    // processes send: the largest buffer the service allows.
    let cmd: Inlet<ActuatorCmd> = Inlet::open_with_buffer(
        &node,
        &services,
        Some(services.sizing.buffer * RECORDER_BUFFER_FACTOR),
    )?;
    let waitset = ipc::waitset()?;
    let cmd_guard = waitset
        .attach_notification(&cmd.listener)
        .map_err(|e| anyhow::anyhow!("cannot attach to actuator/cmd: {e:?}"))?;
    // The recorder's account of what it took (read only when it takes part).
    let taken: Option<Inlet<RecordTaken>> = match options.await_recorder {
        true => Some(Inlet::open(&node, &services)?),
        false => None,
    };
    let taken_guard = match &taken {
        Some(t) => Some(
            waitset
                .attach_notification(&t.listener)
                .map_err(|e| anyhow::anyhow!("cannot attach to record/taken: {e:?}"))?,
        ),
        None => None,
    };
    let period = match cell.clock.mode {
        // Commands of agents on another host may come with no wake-up.
        ClockMode::Lockstep if cell.multi_host() => ipc::LINK_POLL,
        ClockMode::Lockstep => HOUSEKEEPING,
        ClockMode::Realtime => Duration::from_secs_f64(1.0 / cell.clock.rate_hz),
    };
    let timer = waitset
        .attach_interval(period)
        .map_err(|e| anyhow::anyhow!("cannot attach the timer: {e:?}"))?;
    let prefix = cell_prefix(&cell.name);
    let mut core = SimCore::new(cell, file_structure, Box::new(MonotonicClock));
    if options.await_recorder {
        core = core.awaiting_recorder();
    }
    ports.send(core.take())?;
    let mut last_sweep = Instant::now();
    let mut failure: Option<anyhow::Error> = None;
    let result = ipc::run_waitset(&waitset, |id| {
        let step = if id.has_event_from(&cmd_guard) {
            take_commands(&cmd, &mut core)
        } else if taken_guard.as_ref().is_some_and(|g| id.has_event_from(g)) {
            taken.as_ref().map_or(Ok(()), |t| take_taken(t, &mut core))
        } else if id.has_event_from(&timer) {
            if last_sweep.elapsed() >= DEAD_NODE_SWEEP {
                last_sweep = Instant::now();
                match ipc::list_nodes(&config, &prefix, clean_dead) {
                    Ok((nodes, cleaned)) => {
                        if cleaned > 0 {
                            info!("removed the stale resources of {cleaned} dead node(s)");
                        }
                        core.nodes_seen(&nodes);
                    }
                    Err(e) => warn!("cannot list nodes: {e}"),
                }
            }
            // Commands are taken on the timer too: a notifier killed half-way
            // through its notification can leave the listener without a wake-up,
            // and commands must not wait for ever for the next one.
            ports
                .update_connections()
                .and_then(|()| take_commands(&cmd, &mut core))
                .and_then(|()| taken.as_ref().map_or(Ok(()), |t| take_taken(t, &mut core)))
                .map(|()| core.timer())
        } else {
            Ok(())
        };
        match step.and_then(|()| ports.send(core.take())) {
            Ok(()) => CallbackProgression::Continue,
            Err(e) => {
                failure = Some(e);
                CallbackProgression::Stop
            }
        }
    });
    let _ = ports.digests.flush();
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

/// The recorder's latest account, into the core; then the tick may advance.
fn take_taken(inlet: &Inlet<RecordTaken>, core: &mut SimCore) -> Result<()> {
    inlet.clear_events()?;
    let mut latest = None;
    while let Some(sample) = inlet.receive()? {
        let t = *sample.payload();
        if t.header.is_current() && t.header.sender == RECORDER_SENDER {
            latest = Some(t.state_seq);
        }
    }
    if let Some(seq) = latest {
        core.recorder_took(seq);
    }
    Ok(())
}

/// Every command waiting, into the core; then the tick may advance.
fn take_commands(inlet: &Inlet<ActuatorCmd>, core: &mut SimCore) -> Result<()> {
    inlet.clear_events()?;
    while let Some(sample) = inlet.receive()? {
        let cmd = *sample.payload();
        let node = sample.header().node_id().value();
        drop(sample);
        core.command(cmd, node);
    }
    core.commands_taken();
    Ok(())
}
