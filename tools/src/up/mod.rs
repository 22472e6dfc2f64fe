//! `cellctl up`: starts the sim and the agents as children in one process group
//! (`group`), shows progress (`progress`), supervises them (`policy`: restarts,
//! back-off, hung agents, why the run ended), and stops them in order on Ctrl-C,
//! SIGTERM, `cellctl down`, the end of the asked episodes or duration. Leaves
//! nothing behind in shared memory.

mod group;
pub mod hosts;
pub mod policy;
mod progress;

use crate::summary::{Recording, Summary};
use crate::{children, procfs};
use anyhow::{bail, Context, Result};
use cell_shared::config::{AgentConfig, AgentKind, CellConfig, RestartPolicy};
use cell_shared::frames::{
    ActuatorCmd, CommandKind, SimPhase, SimState, SimTruth, SocialState, TaskMetrics,
};
use cell_shared::ipc::{self, Inlet};
use cell_shared::lock::FolderLock;
use cell_shared::paths::CellPaths;
use cell_shared::services::{cell_prefix, CellServices};
pub use group::{read_pids, LINK_MIN_RUN};
use group::{ChildGroup, Spec};
use hosts::Hosts;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use policy::{AfterDeath, EndReason, Policy, Seen};
use progress::Progress;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct UpArgs {
    /// Cell file (TOML); the embedded default cell when left out.
    pub cell_file: Option<PathBuf>,
    /// Run this many episodes, then stop (exit 0 when they all ran).
    #[arg(long)]
    pub episodes: Option<u32>,
    /// Seed of the run (overrides the cell file's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Stop after this long (e.g. 30s, 5m).
    #[arg(long, value_parser = crate::duration::parse_duration)]
    pub duration: Option<Duration>,
    /// Start the agents from nothing: their recognition networks and experience
    /// (the cell's `agents/` folder) are removed first.
    #[arg(long)]
    pub fresh: bool,
    /// Write a JSON summary of the run here at the end.
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Root of the cells' state (default: $CELL_STATE_DIR, else $XDG_STATE_HOME/assembly-cell).
    #[arg(long)]
    pub state_dir: Option<PathBuf>,
    /// Cell name (overrides the cell file's).
    #[arg(long)]
    pub name: Option<String>,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// Do not start the recorder (by default `cell-record` writes run/record.mcap).
    #[arg(long)]
    pub no_record: bool,
    /// In lockstep, let the cell run ahead of the recorder (it counts what it
    /// loses) instead of waiting for it every tick (a whole recording).
    #[arg(long, conflicts_with = "no_record")]
    pub record_best_effort: bool,
    /// Start only this host's part of a cell whose hosts are on several
    /// machines (each with an `address`): its link and its agents, and on the
    /// first host the sim and the recorder too. Run it on each machine. A part
    /// without the sim also ends once the sim has finished its episodes, has
    /// been silent for `[link] sim_silence_ms`, or its link is down for good.
    #[arg(long)]
    pub host: Option<String>,
}

/// The host whose part alone `--host` starts (its index in `[[hosts]]`).
fn host_part(args: &UpArgs, cell: &CellConfig) -> Result<Option<usize>> {
    let Some(name) = &args.host else {
        return Ok(None);
    };
    if !cell.multi_host() {
        bail!("--host {name:?}: the cell is one host (it has no [[hosts]])");
    }
    let Some(i) = cell.hosts.iter().position(|h| &h.name == name) else {
        let names: Vec<&str> = cell.hosts.iter().map(|h| h.name.as_str()).collect();
        bail!("--host {name:?}: the cell's hosts are {names:?}");
    };
    if cell.hosts.iter().any(|h| h.address.is_none()) {
        bail!(
            "--host {name:?}: one host's part alone needs hosts with an address each (hosts on several machines); hosts on one machine are started together by one cellctl up"
        );
    }
    Ok(Some(i))
}

/// How often the supervisor looks at its children and their health.
const POLL: Duration = Duration::from_millis(100);

/// Loads the cell file with the command line's overrides applied, and checks it
/// (and its scenario file) before anything starts.
pub fn effective_cell(args: &UpArgs) -> Result<CellConfig> {
    let mut cell = CellConfig::load_or_default(args.cell_file.as_deref())?;
    if let Some(seed) = args.seed {
        cell.seed = seed;
    }
    if let Some(n) = args.episodes {
        cell.scenario.episodes = Some(n);
    }
    if let Some(name) = &args.name {
        cell.name = name.clone();
    }
    let origin = args
        .cell_file
        .as_ref()
        .map_or("<embedded default cell>".to_string(), |p| {
            p.display().to_string()
        });
    cell.validate().map_err(|e| {
        let e = e.with_origin(&origin);
        anyhow::anyhow!("{e} (with the command line's overrides)")
    })?;
    if let Some(path) =
        cell_agents::robot::recognizer::cell_model_path(&cell, args.cell_file.as_deref())
    {
        let net = cell_agents::recognition::model_file::load(&path)?;
        let (n, m) = (cell.grid.height as usize, cell.grid.width as usize);
        if (net.n, net.m) != (n, m) {
            bail!(
                "{}: the model is for {}x{} maps, the cell's maps are {n}x{m}",
                path.display(),
                net.n,
                net.m
            );
        }
        cell.recognition.model = Some(path.canonicalize().unwrap_or(path).display().to_string());
    }
    if let Some(file) = &cell.scenario.file {
        let path = cell_sim::scenario_file::resolve(file, args.cell_file.as_deref());
        cell_sim::scenario_file::load(&path, &cell)?;
        cell.scenario.file = Some(path.canonicalize().unwrap_or(path).display().to_string());
    }
    Ok(cell)
}

/// The binaries `cellctl up` starts.
struct Binaries {
    sim: Option<PathBuf>,
    agent: PathBuf,
    recorder: Option<PathBuf>,
}

impl Binaries {
    /// The sim and the recorder only where they run (`first_host`).
    fn find(args: &UpArgs, first_host: bool) -> Result<Self> {
        let dir = children::bin_dir()?;
        Ok(Self {
            sim: first_host
                .then(|| children::binary(&dir, "cell-sim"))
                .transpose()?,
            agent: children::binary(&dir, "cell-agent")?,
            recorder: match args.no_record || !first_host {
                true => None,
                false => Some(children::binary(&dir, "cell-record")?),
            },
        })
    }
}

/// The cell's folder, locked for this run, and a fresh run folder with the
/// effective cell file in it.
struct RunFolder {
    paths: CellPaths,
    run_dir: PathBuf,
    cell_file: PathBuf,
    _lock: FolderLock,
}

impl RunFolder {
    fn prepare(args: &UpArgs, cell: &CellConfig) -> Result<Self> {
        let paths = match &args.state_dir {
            Some(root) => CellPaths::new(root, &cell.name),
            None => CellPaths::from_env(&cell.name),
        };
        cell_shared::paths::create_private_dir(&paths.cell_dir).with_context(|| {
            format!("cannot create the cell folder {}", paths.cell_dir.display())
        })?;
        let lock = FolderLock::acquire(&paths.cell_dir).with_context(|| {
            format!(
                "is cell {:?} already up? (cellctl down {} stops it)",
                cell.name, cell.name
            )
        })?;
        if args.fresh && paths.agents_dir().exists() {
            std::fs::remove_dir_all(paths.agents_dir()).with_context(|| {
                format!("--fresh: cannot remove {}", paths.agents_dir().display())
            })?;
        }
        let run_dir = paths.run_dir();
        if run_dir.exists() {
            std::fs::remove_dir_all(&run_dir)
                .with_context(|| format!("cannot clear the run folder {}", run_dir.display()))?;
        }
        cell_shared::paths::create_private_dir(&run_dir)?;
        let cell_file = run_dir.join("cell.toml");
        std::fs::write(&cell_file, cell.to_toml())
            .with_context(|| format!("cannot write {}", cell_file.display()))?;
        std::fs::write(
            paths.supervisor_pid_file(),
            format!("{}\n", std::process::id()),
        )?;
        Ok(Self {
            paths,
            run_dir,
            cell_file,
            _lock: lock,
        })
    }

    /// The arguments every child of the cell gets, then `extra`.
    fn child_args(&self, extra: &[String]) -> Vec<String> {
        let mut a = vec![
            "--cell".to_string(),
            self.cell_file.display().to_string(),
            "--run-dir".to_string(),
            self.run_dir.display().to_string(),
        ];
        a.extend_from_slice(extra);
        a
    }
}

/// Starts the recorder (first, so that it creates the services and misses
/// nothing), the links to other hosts, the sim and the `local` agents (each in
/// its host's domain); returns the sim's pid (none: another machine runs it).
/// With `whole_recording` the recorder takes part in the tick (in lockstep the
/// sim waits for it).
fn start_children(
    group: &mut ChildGroup,
    cell: &CellConfig,
    local: &[&AgentConfig],
    bins: Binaries,
    run: &RunFolder,
    hosts: Option<&Hosts>,
    whole_recording: bool,
) -> Result<Option<i32>> {
    let (paths, run_dir) = (&run.paths, &run.run_dir);
    let take_part = whole_recording && bins.recorder.is_some();
    if let Some(program) = bins.recorder {
        let ready = run_dir.join("record.ready");
        let spec = Spec::plain(
            "recorder".into(),
            program,
            vec![
                "--cell".into(),
                run.cell_file.display().to_string(),
                "--out".into(),
                run_dir.join("record.mcap").display().to_string(),
                "--summary".into(),
                run_dir.join("record.json").display().to_string(),
                "--ready".into(),
                ready.display().to_string(),
            ]
            .into_iter()
            .chain(take_part.then(|| "--take-part".to_string()))
            .collect(),
            paths.log_file("recorder"),
        );
        group.start_recorder(&spec, &ready, Duration::from_secs(15))?;
    }
    for spec in hosts.map(|h| h.link_specs(cell, paths)).unwrap_or_default() {
        group.start_link(spec)?;
    }
    let sim_args: Vec<String> = std::iter::once("--supervised".to_string())
        .chain(take_part.then(|| "--await-recorder".to_string()))
        .collect();
    let sim_pid = bins
        .sim
        .map(|sim| {
            let spec = Spec::plain(
                "sim".into(),
                sim,
                run.child_args(&sim_args),
                paths.log_file("sim"),
            );
            group.start_sim(&spec)
        })
        .transpose()?;
    let state_root = paths.cell_dir.parent().unwrap_or(&paths.cell_dir);
    for agent in local {
        let kind = match agent.kind {
            AgentKind::Robot => "robot",
            AgentKind::Feeder => "feeder",
            AgentKind::Fixture => "fixture",
        };
        let extra = [
            "--state-dir".to_string(),
            state_root.display().to_string(),
            kind.to_string(),
            "--id".to_string(),
            agent.id.to_string(),
        ];
        let host = cell.host_index_of(agent.id);
        group.start_agent(Spec {
            env: hosts.map(|h| h.agent_env(host)).unwrap_or_default(),
            ..Spec::plain(
                agent.name(),
                bins.agent.clone(),
                run.child_args(&extra),
                paths.log_file(&agent.name()),
            )
        })?;
    }
    group.write_pids();
    Ok(sim_pid)
}

/// Runs `cellctl up`; returns the process exit code.
pub fn run(args: UpArgs) -> Result<u8> {
    // A Ctrl-C while the cell starts is taken at the first wait: the children
    // started by then are stopped in order.
    ipc::note_termination_requests();
    let cell = effective_cell(&args)?;
    let part = host_part(&args, &cell)?;
    // The agents this process starts: all, or those of its host's part.
    let local: Vec<&AgentConfig> = cell
        .agents
        .iter()
        .filter(|a| part.is_none_or(|p| cell.host_index_of(a.id) == p))
        .collect();
    let bins = Binaries::find(&args, part.is_none_or(|p| p == 0))?;
    let run = RunFolder::prepare(&args, &cell)?;
    cell_shared::logging::init_file_only(&run.paths.log_file("cellctl-up"));

    let base = ipc::iox_config()?;
    // The supervisor watches its own host's domain (what it needs crosses there).
    let config = ipc::host_config(&base, &cell, part.unwrap_or(0))?;
    let node = ipc::create_node(&config, &cell.name, "supervisor")?;
    let services = CellServices::new(&cell);
    let inlets = Inlets {
        state: Inlet::open(&node, &services)?,
        metrics: Inlet::open(&node, &services)?,
        truth: Inlet::open(&node, &services)?,
        social: Inlet::open(&node, &services)?,
        // Every agent's command of a tick, for their health.
        cmd: Inlet::open_with_buffer(
            &node,
            &services,
            Some(services.sizing.buffer * cell_shared::services::RECORDER_BUFFER_FACTOR),
        )?,
    };
    // Everything that can fail is set up before a child starts.
    let waitset = ipc::waitset()?;
    let g_state = waitset
        .attach_notification(&inlets.state.listener)
        .map_err(|e| anyhow::anyhow!("cannot attach to sim/state: {e:?}"))?;
    let g_metrics = waitset
        .attach_notification(&inlets.metrics.listener)
        .map_err(|e| anyhow::anyhow!("cannot attach to agent/metrics: {e:?}"))?;
    let g_timer = waitset
        .attach_interval(POLL)
        .map_err(|e| anyhow::anyhow!("cannot attach the timer: {e:?}"))?;

    let hosts = Hosts::prepare(&cell, &base, &run.run_dir, part)?;
    let configs = hosts.as_ref().map_or(vec![config.clone()], Hosts::configs);
    let mut group = ChildGroup::new(configs, cell_prefix(&cell.name), &run.run_dir);
    let sim_pid = start_children(
        &mut group,
        &cell,
        &local,
        bins,
        &run,
        hosts.as_ref(),
        !args.record_best_effort,
    )?;
    let what = match (sim_pid, &args.host) {
        (Some(pid), None) => format!("sim (pid {pid})"),
        (Some(pid), Some(host)) => format!("host {host:?}: sim (pid {pid})"),
        (None, host) => format!("host {:?}: its link", host.as_deref().unwrap_or("")),
    };
    say(
        &args,
        &format!(
            "cell {:?} up: {what} and {} agents; logs in {}",
            cell.name,
            group.agent_count(),
            run.run_dir.display()
        ),
    );
    if hosts.is_some() {
        say(
            &args,
            &format!("linked over Zenoh: {}", hosts::describe(&cell)),
        );
    }

    let mut sup = Supervisor {
        args: &args,
        policy: Policy::new(
            cell.supervision,
            local.iter().map(|a| a.restart_policy(&cell.supervision)),
        ),
        link_policy: Policy::new(
            cell.supervision,
            std::iter::repeat_n(RestartPolicy::Always, group.links().len()),
        ),
        agent_ids: local.iter().map(|a| a.id).collect(),
        silence: sim_pid.is_none().then(|| Silence::new(&cell)),
        group,
        progress: Progress::new(args.quiet, std::io::stderr().is_terminal()),
        restarts: Vec::new(),
        lost: 0,
        latest: None,
        running_ns: None,
        cpu_running: None,
        wakeups: WakeupTally::new(local.len()),
        task_metrics: Vec::new(),
        social: BTreeMap::new(),
        optimal: BTreeMap::new(),
        deaths: Vec::new(),
        ended: None,
        started: Instant::now(),
    };
    let mut failure = None;
    let result = ipc::run_waitset(&waitset, |id| {
        let r = if id.has_event_from(&g_state) {
            sup.on_state(&inlets)
        } else if id.has_event_from(&g_metrics) {
            sup.on_metrics(&inlets)
        } else if id.has_event_from(&g_timer) {
            sup.on_timer(&inlets).and_then(|_| sup.on_metrics(&inlets))
        } else {
            Ok(())
        };
        match r {
            Err(e) => {
                failure = Some(e);
                CallbackProgression::Stop
            }
            Ok(()) if sup.ended.is_some() => CallbackProgression::Stop,
            Ok(()) => CallbackProgression::Continue,
        }
    });
    if matches!(
        result,
        Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt)
    ) {
        sup.ended.get_or_insert(EndReason::Signal);
    }
    sup.finish(&inlets);
    drop(g_timer);
    drop(g_state);
    drop(g_metrics);
    drop(waitset);
    drop(inlets);
    drop(node);
    let ended = match (&failure, sup.ended) {
        (None, Some(e)) => e,
        _ => EndReason::Failed,
    };
    let summary = sup.summary(&cell.name, ended, &run.run_dir);
    if let Some(path) = &args.summary {
        let json = serde_json::to_string_pretty(&summary)?;
        std::fs::write(path, json + "\n")
            .with_context(|| format!("cannot write the summary {}", path.display()))?;
    }
    let _ = std::fs::remove_file(run.paths.supervisor_pid_file());
    say(
        &args,
        &format!(
            "cell {:?} down ({}): {} episodes, tasks {}/{}, faults {}",
            cell.name,
            serde_json::to_string(&ended)?.trim_matches('"'),
            summary.episodes,
            summary.tasks_done,
            summary.tasks_total,
            summary.faults
        ),
    );
    if let Some(e) = failure {
        return Err(e);
    }
    // An agent that died and was started again is not lost; the sim or the
    // recorder dying, or an agent left down, is.
    let asked = args.episodes.is_some() || args.duration.is_some();
    Ok(if ended.as_asked(asked) && sup.lost == 0 {
        0
    } else {
        1
    })
}

/// The agents' wake-ups and turns, from the counts their commands carry; an
/// agent started again counts from 0, and what it counted before is kept.
#[derive(Debug)]
struct WakeupTally {
    /// Per agent: (wake-ups, turns) of earlier runs, and the latest counts.
    agents: Vec<((u64, u64), (u32, u32))>,
}

impl WakeupTally {
    fn new(agents: usize) -> Self {
        Self {
            agents: vec![((0, 0), (0, 0)); agents],
        }
    }

    fn seen(&mut self, agent: usize, wakeups: u32, turns: u32) {
        let Some((before, latest)) = self.agents.get_mut(agent) else {
            return;
        };
        if turns < latest.1 {
            before.0 += latest.0 as u64;
            before.1 += latest.1 as u64;
        }
        *latest = (wakeups, turns);
    }

    /// Wake-ups ÷ turns over every agent (none before any turn).
    fn per_tick(&self) -> Option<f64> {
        let (w, t) = self.agents.iter().fold((0u64, 0u64), |(w, t), (b, l)| {
            (w + b.0 + l.0 as u64, t + b.1 + l.1 as u64)
        });
        (t > 0).then(|| w as f64 / t as f64)
    }
}

/// The supervisor's subscriptions.
struct Inlets {
    state: Inlet<SimState>,
    metrics: Inlet<TaskMetrics>,
    truth: Inlet<SimTruth>,
    social: Inlet<SocialState>,
    cmd: Inlet<ActuatorCmd>,
}

fn say(args: &UpArgs, line: &str) {
    if !args.quiet {
        eprintln!("{line}");
    }
    tracing::info!("{line}");
}

/// How long a part without the sim has heard no state, and how long it waits.
#[derive(Debug, Clone, Copy)]
struct Silence {
    heard: Option<Instant>,
    /// While the sim runs.
    running: Duration,
    /// While it waits for registrations (it says nothing until everyone
    /// registered or the wait ran out).
    waiting: Duration,
}

impl Silence {
    fn new(cell: &CellConfig) -> Self {
        let running = cell.sim_silence();
        let register = Duration::from_millis(cell.clock.register_timeout_ms);
        Self {
            heard: None,
            running,
            waiting: running.max(register),
        }
    }

    fn limit(&self, phase: Option<SimPhase>) -> Duration {
        match phase {
            Some(SimPhase::Waiting) => self.waiting,
            _ => self.running,
        }
    }
}

struct Supervisor<'a> {
    args: &'a UpArgs,
    group: ChildGroup,
    policy: Policy,
    /// The links' restarts: the agents' back-off and budget.
    link_policy: Policy,
    /// The ids of the agents it started, in the group's order (agents of
    /// other machines are theirs to watch).
    agent_ids: Vec<u32>,
    /// A part without the sim (none: the sim is one of its children): how
    /// long since a state came.
    silence: Option<Silence>,
    progress: Progress,
    latest: Option<SimState>,
    /// Sim time stamps (ns) of the first running state and of the latest state.
    running_ns: Option<(u64, u64)>,
    /// `/proc/stat` jiffies (idle, total) at the first running state and when
    /// the run ends.
    cpu_running: Option<(procfs::Jiffies, Option<procfs::Jiffies>)>,
    wakeups: WakeupTally,
    task_metrics: Vec<TaskMetrics>,
    /// Each agent's latest social state.
    social: BTreeMap<u32, SocialState>,
    /// Optimal action counts by episode (from sim/truth).
    optimal: BTreeMap<u32, Vec<u32>>,
    deaths: Vec<String>,
    /// Restarts made, for people and the summary.
    restarts: Vec<String>,
    /// Processes that died and stay down.
    lost: usize,
    ended: Option<EndReason>,
    started: Instant,
}

impl Supervisor<'_> {
    /// The end of a run: the last states and task reports, then the children
    /// stopped in order.
    fn finish(&mut self, inlets: &Inlets) {
        let _ = self.on_state(inlets);
        if let Some((_, end)) = &mut self.cpu_running {
            *end = procfs::cpu_jiffies();
        }
        // Before the agents go (their samples leave with them): the report of the
        // last task may still be on its way.
        let done = self.latest.map_or(0, |s| s.tasks_done_total as usize);
        let deadline = Instant::now() + Duration::from_secs(2);
        while self.on_metrics(inlets).is_ok()
            && self.task_metrics.len() < done
            && Instant::now() < deadline
        {
            std::thread::sleep(Duration::from_millis(20));
        }
        self.progress.finish();
        self.group.shutdown();
    }

    /// The run's summary, from what was seen.
    fn summary(&self, cell: &str, ended: EndReason, run_dir: &Path) -> Summary {
        let mut summary =
            Summary::from_state(cell, self.latest.as_ref(), self.deaths.clone(), ended);
        summary.restarts = self.restarts.clone();
        summary.set_tasks(&self.task_metrics, &self.optimal);
        summary.set_social(&self.social);
        summary.running_seconds = self
            .running_ns
            .map_or(0.0, |(first, last)| last.saturating_sub(first) as f64 / 1e9);
        summary.wakeups_per_tick = self.wakeups.per_tick();
        summary.cpu_idle_percent = self
            .cpu_running
            .and_then(|(start, end)| procfs::idle_percent(start, end?));
        summary.recording = Recording::read(&run_dir.join("record.json"));
        summary
    }

    fn on_metrics(&mut self, inlets: &Inlets) -> Result<()> {
        inlets.metrics.clear_events()?;
        while let Some(t) = inlets.truth.receive()? {
            if t.header.is_current() {
                let n = (t.task_count as usize).min(t.optimal_actions.len());
                self.optimal
                    .insert(t.episode, t.optimal_actions[..n].to_vec());
            }
        }
        while let Some(m) = inlets.metrics.receive()? {
            if m.header.is_current() {
                self.task_metrics.push(*m.payload());
            }
        }
        // No event of its own: its samples wait in the buffer for the next look.
        while let Some(s) = inlets.social.receive()? {
            if s.header.is_current() {
                self.social.insert(s.header.sender, *s.payload());
            }
        }
        Ok(())
    }

    fn on_state(&mut self, inlets: &Inlets) -> Result<()> {
        // The commands sent before these states: who answered already.
        self.take_commands(&inlets.cmd)?;
        let inlet = &inlets.state;
        inlet.clear_events()?;
        while let Some(s) = inlet.receive()? {
            if s.header.is_current() {
                let stamp = s.header.stamp_ns;
                self.running_ns = match self.running_ns {
                    Some((first, _)) => Some((first, stamp)),
                    None if s.phase() == Some(SimPhase::Running) => {
                        self.cpu_running = procfs::cpu_jiffies().map(|j| (j, None));
                        Some((stamp, stamp))
                    }
                    None => None,
                };
                self.latest = Some(*s.payload());
                if let Some(silence) = &mut self.silence {
                    silence.heard = Some(Instant::now());
                }
            }
        }
        if let Some(s) = self.latest {
            self.progress.show(&s);
            self.owed(&s);
            if s.phase() == Some(SimPhase::Finished) && self.args.episodes.is_some() {
                self.ended.get_or_insert(EndReason::Episodes);
            }
        }
        Ok(())
    }

    /// Who owes the sim a turn for the tick of `s`.
    fn owed(&mut self, s: &SimState) {
        let running = s.phase() == Some(SimPhase::Running);
        self.policy.state(s.header.tick, running, Instant::now());
    }

    /// Every command seen tells the policy who registered and who answered.
    /// The commands' listener is never waited on, so it is never cleared: left
    /// notified, it costs the agents no datagram a command.
    fn take_commands(&mut self, cmd: &Inlet<ActuatorCmd>) -> Result<()> {
        while let Some(c) = cmd.receive()? {
            let c = *c.payload();
            let Some(i) = self.agent_ids.iter().position(|&id| id == c.header.sender) else {
                continue;
            };
            self.wakeups.seen(i, c.wakeups, c.turns);
            match CommandKind::from_code(c.kind) {
                // A registration is stamped tick 0 but is no turn.
                Some(CommandKind::Register) => self.policy.command(i, Seen::Register),
                Some(CommandKind::Deregister) => {}
                _ => self.policy.command(i, Seen::Turn(c.header.tick)),
            }
        }
        Ok(())
    }

    fn on_timer(&mut self, inlets: &Inlets) -> Result<()> {
        if self.silence.is_some() {
            // Over a link a state can come without a wake-up of its own.
            self.on_state(inlets)?;
        } else if let Some(s) = self.latest {
            self.progress.show(&s);
        }
        self.check_health(&inlets.cmd)?;
        self.supervise_agents();
        self.supervise_links();
        for e in self.group.ended_others() {
            let text = e.describe();
            self.report(&text);
            self.deaths.push(text);
            self.lost += 1;
            self.group.remove_dead_nodes();
        }
        if self.silence.is_none() && !self.group.sim_running() {
            self.ended.get_or_insert(EndReason::SimDied);
        }
        self.check_silence();
        if let Some(d) = self.args.duration {
            if self.started.elapsed() >= d {
                self.ended.get_or_insert(EndReason::Duration);
            }
        }
        let agents = self.group.agents();
        if !agents.is_empty()
            && agents.iter().all(|a| !a.running())
            && !self.policy.restarts_pending()
        {
            self.ended.get_or_insert(EndReason::AgentsDied);
        }
        Ok(())
    }

    /// A part without the sim ends when nothing more can come: the sim
    /// finished its episodes and went quiet; no state for the silence limit (the
    /// first host's part was stopped or cannot be reached); or its link is down
    /// for good. Counted from the last state heard, so a link that dies and is
    /// started again within the limit costs nothing.
    fn check_silence(&mut self) {
        let Some(silence) = self.silence else {
            return;
        };
        let links = self.group.links();
        let link_down = !links.is_empty()
            && links.iter().all(|l| !l.running())
            && !self.link_policy.restarts_pending();
        let phase = self.latest.and_then(|s| s.phase());
        let limit = silence.limit(phase);
        let silent = silence.heard.is_some_and(|h| h.elapsed() >= limit);
        if !(silent || link_down) {
            return;
        }
        let tick = self.latest.map_or(0, |s| s.header.tick);
        // The episodes over, a link lost after them loses nothing.
        let (text, ended) = if phase == Some(SimPhase::Finished) {
            (
                "the sim finished its episodes and sends nothing more: this part ends too"
                    .to_string(),
                EndReason::Episodes,
            )
        } else if link_down {
            (
                "its link is down and will not be started again: no state can come".to_string(),
                EndReason::SimSilent,
            )
        } else {
            (
                format!(
                    "no state from the sim for {:.1} s since tick {tick} (link.sim_silence_ms): the first host's part has ended or cannot be reached",
                    limit.as_secs_f64()
                ),
                EndReason::SimSilent,
            )
        };
        self.report(&text);
        self.ended.get_or_insert(ended);
    }

    fn report(&self, text: &str) {
        self.progress.line(&format!("cellctl up: {text}"));
        tracing::warn!("{text}");
    }

    /// An agent that owes the sim its turn past `health_timeout_ms` is hung:
    /// killed (its restart policy then applies).
    fn check_health(&mut self, cmd: &Inlet<ActuatorCmd>) -> Result<()> {
        self.take_commands(cmd)?;
        // The sim still waits at the latest state (in lockstep it sends no other
        // until everyone answered): who registered since then owes from now.
        if let Some(s) = self.latest {
            self.owed(&s);
        }
        let agents = self.group.agents();
        let hung = self.policy.hung(Instant::now(), |i| agents[i].running());
        for (i, waited) in hung {
            let a = &self.group.agents()[i];
            let text = format!(
                "{} (pid {}) sent no command for {:.1} s while the sim waited: hung, killed",
                a.name,
                a.pid,
                waited.as_secs_f64()
            );
            self.group.kill_agent(i);
            self.report(&text);
        }
        Ok(())
    }

    /// Links that ended: reported and started again after the back-off of the
    /// agents' restarts, within the same budget (the agents behind one count as
    /// gone by their silence meanwhile, and rejoin through the new one). One
    /// that ended within [`LINK_MIN_RUN`] of its start cannot start: it stays
    /// down.
    fn supervise_links(&mut self) {
        let now = Instant::now();
        for (i, ended, ran) in self.group.ended_links() {
            let text = ended.describe();
            self.report(&text);
            self.deaths.push(text);
            let why = if ran < LINK_MIN_RUN {
                self.link_policy.lost(i);
                Some(format!(
                    "it ran {:.1} s only, so it cannot start; see {}",
                    ran.as_secs_f64(),
                    self.group.link_log(i).display()
                ))
            } else {
                match self.link_policy.died(i, true, now) {
                    AfterDeath::RestartAt(_) => None,
                    AfterDeath::StaysDown(why) => Some(why),
                }
            };
            if let Some(why) = why {
                self.report(&format!("{} stays down: {why}", ended.name));
                self.lost += 1;
            }
        }
        for i in self.link_policy.due(now) {
            match self.group.restart_link(i) {
                Ok(pid) => {
                    let n = self.link_policy.restarted(i, now);
                    let text = format!(
                        "{} started again (pid {pid}, restart {n} within {:?})",
                        self.group.links()[i].name,
                        self.link_policy.window()
                    );
                    self.report(&text);
                    self.restarts.push(format!(
                        "{:.1} s: {text}",
                        self.started.elapsed().as_secs_f64()
                    ));
                }
                Err(e) => {
                    let name = &self.group.links()[i].name;
                    self.report(&format!("{name} cannot be started again: {e:#}"));
                    self.link_policy.lost(i);
                    self.lost += 1;
                }
            }
        }
    }

    /// Agents that ended: reported, and started again when their policy says so.
    fn supervise_agents(&mut self) {
        for (i, e) in self.group.ended_agents() {
            let text = e.describe();
            self.report(&text);
            self.deaths.push(text);
            // And so that it can open its services again.
            self.group.remove_dead_nodes();
            if let AfterDeath::StaysDown(why) =
                self.policy.died(i, !e.status.success(), Instant::now())
            {
                self.report(&format!("{} stays down: {why}", e.name));
                self.lost += 1;
            }
        }
        for i in self.policy.due(Instant::now()) {
            let name = self.group.agents()[i].name.clone();
            match self.group.restart_agent(i) {
                Ok(pid) => {
                    let n = self.policy.restarted(i, Instant::now());
                    let text = format!(
                        "{name} started again (pid {pid}, restart {n} within {:?})",
                        self.policy.window()
                    );
                    self.report(&text);
                    self.restarts.push(format!(
                        "{:.1} s: {text}",
                        self.started.elapsed().as_secs_f64()
                    ));
                }
                Err(e) => {
                    self.report(&format!("{name} cannot be started again: {e:#}"));
                    self.policy.lost(i);
                    self.lost += 1;
                }
            }
        }
    }
}

/// Refuses a cell name that is not one (for `down`).
pub fn check_name(name: &str) -> Result<()> {
    let mut c = CellConfig::default_cell();
    c.name = name.into();
    if c.validate().is_err() {
        bail!("{name:?} is not a cell name");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::WakeupTally;

    #[test]
    fn wakeups_per_tick_keeps_what_an_agent_counted_before_it_was_started_again() {
        let mut t = WakeupTally::new(2);
        assert_eq!(t.per_tick(), None);
        t.seen(0, 10, 10);
        t.seen(1, 30, 10);
        assert_eq!(t.per_tick(), Some(2.0));
        // Agent 1 restarted: counts from nothing again.
        t.seen(1, 2, 2);
        assert_eq!(t.per_tick(), Some(42.0 / 22.0));
        t.seen(5, 1, 1);
        assert_eq!(
            t.per_tick(),
            Some(42.0 / 22.0),
            "an unknown agent is no one"
        );
    }
}
