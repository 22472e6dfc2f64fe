//! `cellctl up`: starts the sim and the agents as children in one process group,
//! shows progress, and stops them in order on Ctrl-C, SIGTERM, `cellctl down`, the
//! end of the asked episodes or duration. Leaves nothing behind in shared memory.

use crate::children::{self, ChildProc};
use crate::summary::Summary;
use anyhow::{bail, Context, Result};
use cell_shared::config::{AgentKind, CellConfig, RestartPolicy, SupervisionConfig};
use cell_shared::frames::{ActuatorCmd, CommandKind, SimPhase, SimState, SimTruth, TaskMetrics};
use cell_shared::ipc::{self, Inlet};
use cell_shared::lock::FolderLock;
use cell_shared::paths::CellPaths;
use cell_shared::services::{cell_prefix, CellServices};
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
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
}

/// How long a child gets to stop after SIGTERM before SIGKILL.
const GRACE: Duration = Duration::from_secs(5);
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
    cell.validate()
        .map_err(|e| anyhow::anyhow!("{origin} (with the command line's overrides): {e}"))?;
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

/// Runs `cellctl up`; returns the process exit code.
pub fn run(args: UpArgs) -> Result<u8> {
    let cell = effective_cell(&args)?;
    let bins = children::bin_dir()?;
    let sim_bin = children::binary(&bins, "cell-sim")?;
    let agent_bin = children::binary(&bins, "cell-agent")?;
    let paths = match &args.state_dir {
        Some(root) => CellPaths::new(root, &cell.name),
        None => CellPaths::from_env(&cell.name),
    };
    cell_shared::paths::create_private_dir(&paths.cell_dir)
        .with_context(|| format!("cannot create the cell folder {}", paths.cell_dir.display()))?;
    let _lock = FolderLock::acquire(&paths.cell_dir).with_context(|| {
        format!(
            "is cell {:?} already up? (cellctl down {} stops it)",
            cell.name, cell.name
        )
    })?;
    if args.fresh && paths.agents_dir().exists() {
        std::fs::remove_dir_all(paths.agents_dir())
            .with_context(|| format!("--fresh: cannot remove {}", paths.agents_dir().display()))?;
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
    cell_shared::logging::init_file_only(&paths.log_file("cellctl-up"));

    let config = ipc::iox_config()?;
    let node = ipc::create_node(&config, &cell.name, "supervisor")?;
    let services = CellServices::new(&cell);
    let state_in = Inlet::<SimState>::open(&node, &services)?;
    let metrics_in = Inlet::<TaskMetrics>::open(&node, &services)?;
    let truth_in = Inlet::<SimTruth>::open(&node, &services)?;

    // Everything that can fail is set up before a child starts.
    let waitset = ipc::waitset()?;
    let g_state = waitset
        .attach_notification(&state_in.listener)
        .map_err(|e| anyhow::anyhow!("cannot attach to sim/state: {e:?}"))?;
    let g_metrics = waitset
        .attach_notification(&metrics_in.listener)
        .map_err(|e| anyhow::anyhow!("cannot attach to agent/metrics: {e:?}"))?;
    let g_timer = waitset
        .attach_interval(POLL)
        .map_err(|e| anyhow::anyhow!("cannot attach the timer: {e:?}"))?;
    let common = |extra: &[String]| {
        let mut a = vec![
            "--cell".to_string(),
            cell_file.display().to_string(),
            "--run-dir".to_string(),
            run_dir.display().to_string(),
        ];
        a.extend_from_slice(extra);
        a
    };
    // The recorder first, so that it creates the services and misses nothing.
    let recorder = if args.no_record {
        None
    } else {
        let bin = children::binary(&bins, "cell-record")?;
        let ready = run_dir.join("record.ready");
        let rec_args: Vec<String> = vec![
            "--cell".into(),
            cell_file.display().to_string(),
            "--out".into(),
            run_dir.join("record.mcap").display().to_string(),
            "--summary".into(),
            run_dir.join("record.json").display().to_string(),
            "--ready".into(),
            ready.display().to_string(),
        ];
        let mut r = ChildProc::spawn(
            "recorder",
            &bin,
            &rec_args,
            &paths.log_file("recorder"),
            None,
        )?;
        let deadline = Instant::now() + Duration::from_secs(15);
        while !ready.exists() {
            if let Some(status) = r.poll() {
                bail!(
                    "the recorder {}; see {}",
                    children::describe_exit(&status),
                    paths.log_file("recorder").display()
                );
            }
            if Instant::now() > deadline {
                children::stop(&mut [&mut r], GRACE);
                bail!(
                    "the recorder was not ready within 15 s; see {}",
                    paths.log_file("recorder").display()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        Some(r)
    };
    let group = recorder.as_ref().map(|r| r.pid);
    let supervised = ["--supervised".to_string()];
    let sim = match ChildProc::spawn(
        "sim",
        &sim_bin,
        &common(&supervised),
        &paths.log_file("sim"),
        group,
    ) {
        Ok(s) => s,
        Err(e) => {
            if let Some(mut r) = recorder {
                children::stop(&mut [&mut r], GRACE);
            }
            return Err(e);
        }
    };
    let group = group.unwrap_or(sim.pid);
    let mut agents = Vec::new();
    let mut specs = Vec::new();
    for agent in &cell.agents {
        let name = agent.name();
        let mut extra = vec![
            "--state-dir".to_string(),
            paths
                .cell_dir
                .parent()
                .unwrap_or(&paths.cell_dir)
                .display()
                .to_string(),
        ];
        let kind = match agent.kind {
            AgentKind::Robot => "robot",
            AgentKind::Feeder => "feeder",
            AgentKind::Fixture => "fixture",
        };
        extra.extend([kind.to_string(), "--id".to_string(), agent.id.to_string()]);
        let spec = AgentSpec {
            id: agent.id,
            args: common(&extra),
            log: paths.log_file(&name),
            policy: agent.restart_policy(&cell.supervision),
            restarts: Vec::new(),
            due: None,
            seen: Instant::now(),
            last_tick: None,
        };
        match ChildProc::spawn(&name, &agent_bin, &spec.args, &spec.log, Some(group)) {
            Ok(c) => {
                agents.push(c);
                specs.push(spec);
            }
            Err(e) => {
                let mut all: Vec<&mut ChildProc> = agents.iter_mut().collect();
                children::stop(&mut all, GRACE);
                let mut s = sim;
                children::stop(&mut [&mut s], GRACE);
                if let Some(mut r) = recorder {
                    children::stop(&mut [&mut r], GRACE);
                }
                return Err(e);
            }
        }
    }
    write_pids(&run_dir, &sim, &agents, recorder.as_ref());
    let cmd_in = Inlet::<ActuatorCmd>::open_with_buffer(
        &node,
        &services,
        Some(services.sizing.buffer * cell_shared::services::RECORDER_BUFFER_FACTOR),
    )?;
    say(
        &args,
        &format!(
            "cell {:?} up: sim (pid {}) and {} agents; logs in {}",
            cell.name,
            sim.pid,
            agents.len(),
            run_dir.display()
        ),
    );

    let mut sup = Supervisor {
        args: &args,
        cell: &cell,
        config: &config,
        recorder,
        sim,
        agents,
        specs,
        agent_bin: agent_bin.clone(),
        group,
        run_dir: run_dir.clone(),
        cmd_in,
        restarts: Vec::new(),
        lost: 0,
        latest: None,
        running_ns: None,
        task_metrics: Vec::new(),
        optimal: std::collections::BTreeMap::new(),
        deaths: Vec::new(),
        ended: None,
        started: Instant::now(),
        last_line: String::new(),
        last_print: Instant::now() - Duration::from_secs(10),
        tty: std::io::stderr().is_terminal(),
    };
    let mut failure = None;
    let result = waitset.wait_and_process(|id| {
        let r = if id.has_event_from(&g_state) {
            sup.on_state(&state_in)
        } else if id.has_event_from(&g_metrics) {
            sup.on_metrics(&metrics_in, &truth_in)
        } else if id.has_event_from(&g_timer) {
            sup.on_timer()
                .and_then(|_| sup.on_metrics(&metrics_in, &truth_in))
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
        sup.ended.get_or_insert_with(|| "signal".into());
    }
    let _ = sup.on_state(&state_in);
    // Before the agents go (their samples leave with them): the report of the last
    // task may still be on its way.
    let done = sup.latest.map_or(0, |s| s.tasks_done_total as usize);
    let deadline = Instant::now() + Duration::from_secs(2);
    while sup.on_metrics(&metrics_in, &truth_in).is_ok()
        && sup.task_metrics.len() < done
        && Instant::now() < deadline
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    sup.shutdown();
    drop(g_timer);
    drop(g_state);
    drop(g_metrics);
    drop(metrics_in);
    drop(truth_in);
    drop(waitset);
    drop(state_in);
    drop(node);
    // Whatever a killed child left behind goes now (again, briefly, while one
    // is still being cleaned by another process).
    for _ in 0..5 {
        match ipc::list_nodes(&config, &cell_prefix(&cell.name), true) {
            Ok((nodes, cleaned)) if nodes.iter().filter(|n| !n.alive).count() > cleaned => {
                std::thread::sleep(Duration::from_millis(100))
            }
            _ => break,
        }
    }
    let ended = match (&failure, sup.ended.take()) {
        (Some(_), _) => "failed".to_string(),
        (None, Some(e)) => e,
        (None, None) => "failed".to_string(),
    };
    let mut summary =
        Summary::from_state(&cell.name, sup.latest.as_ref(), sup.deaths.clone(), &ended);
    summary.restarts = sup.restarts.clone();
    summary.set_tasks(&sup.task_metrics, &sup.optimal);
    summary.running_seconds = sup
        .running_ns
        .map_or(0.0, |(first, last)| last.saturating_sub(first) as f64 / 1e9);
    summary.recording = std::fs::read(run_dir.join("record.json"))
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .map(|v| serde_json::json!({"file": v["file"], "messages": v["messages"], "lost": v["lost"], "channels": v["channels"]}));
    if let Some(path) = &args.summary {
        let json = serde_json::to_string_pretty(&summary)?;
        std::fs::write(path, json + "\n")
            .with_context(|| format!("cannot write the summary {}", path.display()))?;
    }
    let _ = std::fs::remove_file(paths.supervisor_pid_file());
    say(
        &args,
        &format!(
            "cell {:?} down ({ended}): {} episodes, tasks {}/{}, faults {}",
            cell.name, summary.episodes, summary.tasks_done, summary.tasks_total, summary.faults
        ),
    );
    if let Some(e) = failure {
        return Err(e);
    }
    let asked_end = match ended.as_str() {
        "episodes" | "duration" => true,
        "signal" => args.episodes.is_none() && args.duration.is_none(),
        _ => false,
    };
    // An agent that died and was started again is not lost; the sim or the
    // recorder dying, or an agent left down, is.
    Ok(if asked_end && sup.lost == 0 { 0 } else { 1 })
}

/// How to start an agent again, and what the supervisor knows of it.
struct AgentSpec {
    id: u32,
    args: Vec<String>,
    log: std::path::PathBuf,
    policy: RestartPolicy,
    /// When it was started again, within the window.
    restarts: Vec<Instant>,
    /// When to start it again, if it is down and will be.
    due: Option<Instant>,
    /// When its last command was seen (or it was started).
    seen: Instant,
    last_tick: Option<u64>,
}

/// `run/pids`: every process of the cell, `NAME PID` a line.
fn write_pids(
    run_dir: &std::path::Path,
    sim: &ChildProc,
    agents: &[ChildProc],
    recorder: Option<&ChildProc>,
) {
    let pids: String = std::iter::once(sim)
        .chain(agents.iter())
        .chain(recorder)
        .map(|c| format!("{} {}\n", c.name, c.pid))
        .collect();
    if let Err(e) = std::fs::write(run_dir.join("pids"), pids) {
        tracing::warn!("cannot write the pid list: {e}");
    }
}

fn say(args: &UpArgs, line: &str) {
    if !args.quiet {
        eprintln!("{line}");
    }
    tracing::info!("{line}");
}

struct Supervisor<'a> {
    args: &'a UpArgs,
    cell: &'a CellConfig,
    config: &'a Config,
    recorder: Option<ChildProc>,
    sim: ChildProc,
    agents: Vec<ChildProc>,
    latest: Option<SimState>,
    /// Sim time stamps (ns) of the first running state and of the latest state.
    running_ns: Option<(u64, u64)>,
    task_metrics: Vec<TaskMetrics>,
    /// Optimal action counts by episode (from sim/truth).
    optimal: std::collections::BTreeMap<u32, Vec<u32>>,
    deaths: Vec<String>,
    /// Each agent's way to start it again, its restarts and its health.
    specs: Vec<AgentSpec>,
    agent_bin: std::path::PathBuf,
    group: i32,
    run_dir: std::path::PathBuf,
    /// Commands, for the agents' health.
    cmd_in: Inlet<ActuatorCmd>,
    /// Restarts made, for people and the summary.
    restarts: Vec<String>,
    /// Processes that died and stay down.
    lost: usize,
    ended: Option<String>,
    started: Instant,
    last_line: String,
    last_print: Instant,
    tty: bool,
}

impl Supervisor<'_> {
    fn on_metrics(&mut self, metrics: &Inlet<TaskMetrics>, truth: &Inlet<SimTruth>) -> Result<()> {
        metrics.clear_events()?;
        while let Some(t) = truth.receive()? {
            if t.header.is_current() {
                let n = (t.task_count as usize).min(t.optimal_actions.len());
                self.optimal
                    .insert(t.episode, t.optimal_actions[..n].to_vec());
            }
        }
        while let Some(m) = metrics.receive()? {
            if m.header.is_current() {
                self.task_metrics.push(*m.payload());
            }
        }
        Ok(())
    }

    fn on_state(&mut self, inlet: &Inlet<SimState>) -> Result<()> {
        inlet.clear_events()?;
        while let Some(s) = inlet.receive()? {
            if s.header.is_current() {
                let stamp = s.header.stamp_ns;
                self.running_ns = match self.running_ns {
                    Some((first, _)) => Some((first, stamp)),
                    None if s.phase() == Some(SimPhase::Running) => Some((stamp, stamp)),
                    None => None,
                };
                self.latest = Some(*s.payload());
            }
        }
        self.progress();
        if let Some(s) = &self.latest {
            if s.phase() == Some(SimPhase::Finished) && self.args.episodes.is_some() {
                self.ended.get_or_insert_with(|| "episodes".into());
            }
        }
        Ok(())
    }

    /// Prints the progress line when it changed; a change that comes while the
    /// line is throttled is printed by a later call (the timer calls too, so the
    /// last change of a run that went quiet is not lost).
    fn progress(&mut self) {
        if self.args.quiet {
            return;
        }
        let Some(s) = &self.latest else { return };
        let line = Summary::progress_line(s);
        // Episode, tasks or faults changed (the tick alone does not make a new line).
        let key = line.split(" tick ").next().unwrap_or("").to_string()
            + line.split('|').skip(1).collect::<String>().as_str();
        let changed = key != self.last_line;
        if self.tty && (changed || self.last_print.elapsed() >= Duration::from_millis(250)) {
            eprint!("\r\x1b[2K{line}");
            let _ = std::io::stderr().flush();
            self.last_print = Instant::now();
        } else if !self.tty && changed && self.last_print.elapsed() >= Duration::from_millis(500) {
            eprintln!("{line}");
            self.last_print = Instant::now();
        } else {
            return;
        }
        self.last_line = key;
    }

    fn on_timer(&mut self) -> Result<()> {
        self.progress();
        self.check_health()?;
        self.supervise_agents();
        let mut ended = Vec::new();
        for c in std::iter::once(&mut self.sim).chain(self.recorder.iter_mut()) {
            if let Some(status) = c.poll() {
                ended.push(format!(
                    "{} (pid {}) {}",
                    c.name,
                    c.pid,
                    children::describe_exit(&status)
                ));
            }
        }
        for text in ended {
            self.report(&text);
            self.deaths.push(text);
            self.lost += 1;
            self.remove_dead_nodes();
        }
        if !self.sim.running() {
            self.ended.get_or_insert_with(|| "sim-died".into());
        }
        if let Some(d) = self.args.duration {
            if self.started.elapsed() >= d {
                self.ended.get_or_insert_with(|| "duration".into());
            }
        }
        if self.agents.iter().all(|a| !a.running())
            && !self.agents.is_empty()
            && self.specs.iter().all(|s| s.due.is_none())
        {
            self.ended.get_or_insert_with(|| "agents-died".into());
        }
        Ok(())
    }

    /// A child died: its node is dead now; remove what it left so others are not
    /// stuck (under `cellctl up` only the supervisor cleans).
    fn remove_dead_nodes(&self) {
        match ipc::list_nodes(self.config, &cell_prefix(&self.cell.name), true) {
            Ok((_, n)) if n > 0 => {
                tracing::info!("removed the stale resources of {n} dead node(s)")
            }
            Ok(_) => {}
            Err(e) => tracing::warn!("cannot list nodes: {e}"),
        }
    }

    fn report(&self, text: &str) {
        if self.tty {
            eprintln!();
        }
        eprintln!("cellctl up: {text}");
        tracing::warn!("{text}");
    }

    /// An agent alive but silent while the sim waits for it is hung: killed (its
    /// restart policy then applies). In lockstep every agent waits for the one
    /// that is missing; only that one's last command is behind the sim's tick.
    fn check_health(&mut self) -> Result<()> {
        while let Some(c) = self.cmd_in.receive()? {
            let c = *c.payload();
            if let Some(s) = self.specs.iter_mut().find(|s| s.id == c.header.sender) {
                s.seen = Instant::now();
                // A registration is stamped tick 0 but is no turn: counted as one,
                // an agent that hangs in the first tick of the run looked up to date.
                let turn = !matches!(
                    CommandKind::from_code(c.kind),
                    Some(CommandKind::Register) | Some(CommandKind::Deregister)
                );
                if turn {
                    s.last_tick = Some(c.header.tick);
                }
            }
        }
        self.cmd_in.clear_events()?;
        let Some(state) = self.latest.filter(|s| s.phase() == Some(SimPhase::Running)) else {
            // Between episodes and after the last one nobody owes a command.
            for s in &mut self.specs {
                s.seen = Instant::now();
            }
            return Ok(());
        };
        let timeout = Duration::from_millis(self.cell.supervision.health_timeout_ms);
        for (s, c) in self.specs.iter_mut().zip(&self.agents) {
            let behind = s.last_tick.is_none_or(|t| t < state.header.tick);
            if c.running() && behind && s.seen.elapsed() >= timeout {
                let text = format!(
                    "{} (pid {}) sent no command for {:.1} s while the sim waited: hung, killed",
                    c.name,
                    c.pid,
                    s.seen.elapsed().as_secs_f64()
                );
                c.kill();
                s.seen = Instant::now();
                if self.tty {
                    eprintln!();
                }
                eprintln!("cellctl up: {text}");
                tracing::warn!("{text}");
            }
        }
        Ok(())
    }

    /// Agents that ended: reported, and started again when their policy says so
    /// (after the back-off, at most `max_restarts` in the window).
    fn supervise_agents(&mut self) {
        let sup = self.cell.supervision;
        let window = Duration::from_millis(sup.restart_window_ms);
        let mut changed = false;
        for i in 0..self.agents.len() {
            if let Some(status) = self.agents[i].poll() {
                let c = &self.agents[i];
                let text = format!(
                    "{} (pid {}) {}",
                    c.name,
                    c.pid,
                    children::describe_exit(&status)
                );
                self.report(&text);
                self.deaths.push(text);
                // And so that it can open its services again.
                self.remove_dead_nodes();
                let s = &mut self.specs[i];
                s.restarts.retain(|t| t.elapsed() < window);
                let wanted = SupervisionConfig::restarts(s.policy, !status.success());
                if wanted && (s.restarts.len() as u32) < sup.max_restarts {
                    s.due = Some(Instant::now() + sup.backoff(s.restarts.len() as u32));
                } else {
                    let why = if wanted {
                        format!("{} restarts within {window:?}", sup.max_restarts)
                    } else {
                        format!("its restart policy is {:?}", s.policy)
                    };
                    let name = self.agents[i].name.clone();
                    self.report(&format!("{name} stays down: {why}"));
                    self.lost += 1;
                }
            }
            let due = self.specs[i].due.is_some_and(|d| Instant::now() >= d);
            if due {
                let name = self.agents[i].name.clone();
                let s = &mut self.specs[i];
                s.due = None;
                match ChildProc::spawn(&name, &self.agent_bin, &s.args, &s.log, Some(self.group)) {
                    Ok(c) => {
                        s.restarts.push(Instant::now());
                        s.seen = Instant::now();
                        s.last_tick = None;
                        let text = format!(
                            "{name} started again (pid {}, restart {} within {window:?})",
                            c.pid,
                            s.restarts.len()
                        );
                        self.agents[i] = c;
                        self.report(&text);
                        self.restarts.push(format!(
                            "{:.1} s: {text}",
                            self.started.elapsed().as_secs_f64()
                        ));
                        changed = true;
                    }
                    Err(e) => {
                        self.report(&format!("{name} cannot be started again: {e:#}"));
                        self.lost += 1;
                    }
                }
            }
        }
        if changed {
            write_pids(
                &self.run_dir,
                &self.sim,
                &self.agents,
                self.recorder.as_ref(),
            );
        }
    }

    /// Agents first, then the sim.
    fn shutdown(&mut self) {
        if self.tty && !self.args.quiet {
            eprintln!();
        }
        let mut agents: Vec<&mut ChildProc> = self.agents.iter_mut().collect();
        for name in children::stop(&mut agents, GRACE) {
            tracing::warn!("{name} did not stop within {GRACE:?}: killed");
        }
        for name in children::stop(&mut [&mut self.sim], GRACE) {
            tracing::warn!("{name} did not stop within {GRACE:?}: killed");
        }
        // Last, so that it records everything the others sent.
        if let Some(r) = &mut self.recorder {
            for name in children::stop(&mut [r], GRACE) {
                tracing::warn!("{name} did not stop within {GRACE:?}: killed");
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
