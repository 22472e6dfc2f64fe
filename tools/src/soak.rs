//! `cellctl soak --duration D [--kill-every T] [--cores 0,1] [--json FILE]`: the
//! default cell (robots, feeder, fixture, recorder) in real time, pinned to the
//! given cores, working episode after episode, with a random agent killed by
//! SIGKILL every T. At the end it reports tasks done; samples the recorder lost
//! outside the killed agents' own streams; every kill and the rejoin after it
//! (time to rejoin, p50 and max); every process's resident memory from the end
//! of warm-up (the first tenth) to the end; open file descriptors and entries in
//! `/dev/shm` and `/tmp/iceoryx2` before and after; collaboration latency p99 in
//! the second and the last tenth, and its drift: the median of the per-minute
//! p99s of the second half against that of the first (warm-up aside; one
//! minute's p99 moves with whatever else the machine does, a median of them
//! with what grows). It exits non-zero when a count-based check fails, memory
//! grows more than `--max-rss-growth`, or (30 minutes or more) the latency
//! drifts more than 20 %.

use crate::duration::parse_duration;
use crate::record::RecordSummary;
use crate::summary::Summary;
use anyhow::{bail, Context, Result};
use cell_shared::clock::monotonic_ns;
use cell_shared::config::{AgentKind, CellConfig, ClockMode};
use cell_shared::frames::Collab;
use cell_shared::ipc::{self, Inlet};
use cell_shared::rng::SplitMix64;
use cell_shared::services::{CellServices, RECORDER_BUFFER_FACTOR};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct SoakArgs {
    /// How long to run, e.g. 2m, 30m.
    #[arg(long, value_parser = parse_duration)]
    pub duration: Duration,
    /// Kill a random agent with SIGKILL this often (never when left out).
    #[arg(long, value_parser = parse_duration)]
    pub kill_every: Option<Duration>,
    /// Pin the cell to these cores (e.g. 0,1).
    #[arg(long, value_delimiter = ',')]
    pub cores: Vec<usize>,
    /// Write the figures as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Most growth of any process's resident memory from the end of warm-up to the
    /// end, in percent (default: 25, or 5 from 30 minutes on).
    #[arg(long)]
    pub max_rss_growth: Option<f64>,
    /// A cell file instead of the embedded default.
    #[arg(long)]
    pub cell_file: Option<PathBuf>,
    /// Seed of the choice of victims.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

#[derive(Debug, Clone, Serialize)]
struct Kill {
    agent: String,
    at_s: f64,
    rejoin_s: Option<f64>,
    /// The pid killed, and whether the signal was delivered.
    pid: i32,
    signalled: bool,
    /// The first other pid the supervisor gave the agent, if any.
    new_pid: Option<i32>,
    /// How often the sim had logged the agent registering, at the kill and last looked.
    registrations_before: usize,
    registrations_after: usize,
}

/// How long a kill's rejoin is still waited for once the soak's time is up.
const REJOIN_GRACE: Duration = Duration::from_secs(20);

#[derive(Debug, Clone, Serialize)]
struct Memory {
    process: String,
    warm_mb: f64,
    end_mb: f64,
    growth_percent: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    duration_s: f64,
    tasks_done: u64,
    episodes: u64,
    kills: Vec<Kill>,
    rejoin_p50_s: Option<f64>,
    rejoin_max_s: Option<f64>,
    lost_outside_killed: u64,
    lost_of_killed: u64,
    memory: Vec<Memory>,
    max_rss_growth_percent: f64,
    fds_warm: usize,
    fds_end: usize,
    shm_before: usize,
    shm_after: usize,
    iceoryx2_before: usize,
    iceoryx2_after: usize,
    collab_p99_us_second_tenth: Option<f64>,
    collab_p99_us_last_tenth: Option<f64>,
    /// Medians of the per-minute p99s, first and second half after warm-up.
    collab_p99_us_minute_median_first_half: Option<f64>,
    collab_p99_us_minute_median_second_half: Option<f64>,
    collab_drift_percent: Option<f64>,
    failures: Vec<String>,
}

/// Entries of `dir` whose name contains `needle` (iceoryx2's per-prefix
/// `…global_mgmt` segment aside).
fn entries(dir: &Path, needle: &str) -> usize {
    fn walk(dir: &Path, needle: &str, n: &mut usize) {
        for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if e.path().is_dir() {
                walk(&e.path(), needle, n);
            } else if name.contains(needle) && !name.ends_with("global_mgmt") {
                *n += 1;
            }
        }
    }
    let mut n = 0;
    walk(dir, needle, &mut n);
    n
}

fn pids(run_dir: &Path) -> Vec<(String, i32)> {
    crate::up::read_pids(run_dir)
}

fn percentile(v: Vec<f64>, p: f64) -> Option<f64> {
    crate::stats::quantile(&v, p)
}

/// Samples of a minute below which its p99 is not taken.
const MINUTE_SAMPLES: usize = 20;

/// The median of the p99s of each whole minute of `latency` ((time s, value))
/// in `[from, to)`; minutes with fewer than [`MINUTE_SAMPLES`] samples are left out.
fn minute_p99_median(latency: &[(f64, f64)], from: f64, to: f64) -> Option<f64> {
    let mut minutes: std::collections::BTreeMap<u64, Vec<f64>> = Default::default();
    for &(t, l) in latency.iter().filter(|(t, _)| *t >= from && *t < to) {
        minutes
            .entry(((t - from) / 60.0) as u64)
            .or_default()
            .push(l);
    }
    let p99s: Vec<f64> = minutes
        .into_values()
        .filter(|v| v.len() >= MINUTE_SAMPLES)
        .filter_map(|v| percentile(v, 0.99))
        .collect();
    percentile(p99s, 0.5)
}

pub fn run(args: SoakArgs) -> Result<u8> {
    let mut cell = CellConfig::load_or_default(args.cell_file.as_deref())?;
    cell.name = format!("soak-{}", std::process::id());
    cell.clock.mode = ClockMode::Realtime;
    // Episode after episode for as long as the soak lasts.
    cell.scenario.episodes = Some(1_000_000);
    let dir = std::env::temp_dir().join(format!("cell-soak-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let result = soak(&args, &cell, &dir);
    // A failed soak keeps its folder (logs, pids, summary) to be looked at.
    match &result {
        Ok(r) if r.failures.is_empty() => {
            let _ = std::fs::remove_dir_all(&dir);
        }
        _ => eprintln!("the soak's folder is kept: {}", dir.display()),
    }
    let report = result?;
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(if report.failures.is_empty() { 0 } else { 1 })
}

fn soak(args: &SoakArgs, cell: &CellConfig, dir: &Path) -> Result<Report> {
    if !args.cores.is_empty() {
        crate::affinity::pin(&args.cores)?;
    }
    let prefix = format!("soak{}_", std::process::id());
    // This process talks to the cell too (collab latency): same prefix.
    std::env::set_var(ipc::PREFIX_ENV, &prefix);
    let shm = Path::new("/dev/shm");
    let iox = Path::new("/tmp/iceoryx2");
    let (shm_before, iox_before) = (entries(shm, &prefix), entries(iox, &prefix));
    let file = dir.join("cell.toml");
    std::fs::write(&file, cell.to_toml())?;
    let state = dir.join("state");
    let run_dir = state.join(&cell.name).join("run");
    let summary = dir.join("summary.json");
    let mut up: Child = Command::new(std::env::current_exe()?)
        .args(["up", "--fresh", "--quiet", "--summary"])
        .arg(&summary)
        .arg(&file)
        .env(cell_shared::paths::STATE_DIR_ENV, &state)
        .env(ipc::PREFIX_ENV, &prefix)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(dir.join("cellctl-up.stderr"))?)
        .spawn()
        .context("cannot start cellctl up")?;
    let outcome = watch(args, cell, &run_dir, &mut up);
    // SIGTERM to the cellctl up this soak started.
    let _ = cell_shared::signals::send(up.id() as i32, cell_shared::signals::Signal::TERM);
    let deadline = Instant::now() + Duration::from_secs(60);
    while up.try_wait()?.is_none() {
        if Instant::now() > deadline {
            let _ = up.kill();
            let _ = up.wait();
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let mut w = outcome?;
    let s: Option<Summary> = std::fs::read(&summary)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok());
    let record: Option<RecordSummary> = std::fs::read(run_dir.join("record.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok());
    // Losses by publisher: a killed agent's own streams end with it.
    let killed: Vec<u64> = w
        .kills
        .iter()
        .filter_map(|k| k.agent.rsplit('-').next()?.parse().ok())
        .collect();
    let (mut lost_out, mut lost_killed) = (0u64, 0u64);
    for pubs in record.iter().flat_map(|r| r.gaps.by_service.values()) {
        for (sender, c) in pubs {
            if killed.contains(&(*sender as u64)) {
                lost_killed += c.lost;
            } else {
                lost_out += c.lost;
            }
        }
    }
    let (shm_after, iox_after) = (entries(shm, &prefix), entries(iox, &prefix));
    // The prefix is this soak's alone and its cell is down.
    ipc::remove_management_segment(&prefix);
    let max_growth = args
        .max_rss_growth
        .unwrap_or(if args.duration >= Duration::from_secs(1800) {
            5.0
        } else {
            25.0
        });
    let rejoins: Vec<f64> = w.kills.iter().filter_map(|k| k.rejoin_s).collect();
    let tenth = args.duration.as_secs_f64() / 10.0;
    let in_tenth = |k: f64| -> Vec<f64> {
        w.latency
            .iter()
            .filter(|(t, _)| *t >= k * tenth && *t < (k + 1.0) * tenth)
            .map(|(_, l)| *l)
            .collect()
    };
    let (p_second, p_last) = (
        percentile(in_tenth(1.0), 0.99),
        percentile(in_tenth(9.0), 0.99),
    );
    let end = args.duration.as_secs_f64();
    let middle = tenth + (end - tenth) / 2.0;
    let (m_first, m_second) = (
        minute_p99_median(&w.latency, tenth, middle),
        minute_p99_median(&w.latency, middle, end + 1.0),
    );
    let drift = match (m_first, m_second) {
        (Some(a), Some(b)) if a > 0.0 => Some((b - a) / a * 100.0),
        _ => None,
    };
    let mut failures = Vec::new();
    if record.is_none() {
        failures.push("the recorder left no account".into());
    }
    if lost_out > 0 {
        failures.push(format!(
            "{lost_out} samples lost outside the killed agents' streams"
        ));
    }
    let unjoined: Vec<&Kill> = w.kills.iter().filter(|k| k.rejoin_s.is_none()).collect();
    if !unjoined.is_empty() {
        failures.push(format!(
            "{} kill(s) not followed by a rejoin",
            unjoined.len()
        ));
    }
    for k in unjoined {
        eprintln!("{}", why_no_rejoin(k, &run_dir, s.as_ref()));
    }
    if w.fds_end > w.fds_warm + 8 * w.processes.max(1) {
        failures.push(format!(
            "open file descriptors grew from {} to {}",
            w.fds_warm, w.fds_end
        ));
    }
    if shm_after > shm_before || iox_after > iox_before {
        failures.push(format!(
            "left behind: /dev/shm {shm_before} → {shm_after}, /tmp/iceoryx2 {iox_before} → {iox_after}"
        ));
    }
    for m in &w.memory {
        if m.growth_percent > max_growth {
            failures.push(format!(
                "{} grew {:.1} % (from {:.1} to {:.1} MB; at most {max_growth} %)",
                m.process, m.growth_percent, m.warm_mb, m.end_mb
            ));
        }
    }
    if args.duration >= Duration::from_secs(1800) && drift.is_some_and(|d| d > 20.0) {
        failures.push(format!(
            "collaboration latency drifted {:.0} % (median per-minute p99, second half against first)",
            drift.unwrap_or(0.0)
        ));
    }
    let report = Report {
        duration_s: args.duration.as_secs_f64(),
        tasks_done: s.as_ref().map_or(0, |s| s.tasks_done as u64),
        episodes: s.as_ref().map_or(0, |s| s.episodes as u64),
        rejoin_p50_s: percentile(rejoins.clone(), 0.5),
        rejoin_max_s: rejoins.iter().copied().reduce(f64::max),
        kills: std::mem::take(&mut w.kills),
        lost_outside_killed: lost_out,
        lost_of_killed: lost_killed,
        max_rss_growth_percent: w
            .memory
            .iter()
            .map(|m| m.growth_percent)
            .fold(0.0, f64::max),
        memory: std::mem::take(&mut w.memory),
        fds_warm: w.fds_warm,
        fds_end: w.fds_end,
        shm_before,
        shm_after,
        iceoryx2_before: iox_before,
        iceoryx2_after: iox_after,
        collab_p99_us_second_tenth: p_second,
        collab_p99_us_last_tenth: p_last,
        collab_p99_us_minute_median_first_half: m_first,
        collab_p99_us_minute_median_second_half: m_second,
        collab_drift_percent: drift,
        failures,
    };
    print_table(&report);
    Ok(report)
}

fn print_table(r: &Report) {
    let opt = |v: Option<f64>, unit: &str| v.map_or("-".into(), |v| format!("{v:.2}{unit}"));
    println!("| measure | value |\n|---|---:|");
    println!("| duration | {:.0} s |", r.duration_s);
    println!(
        "| tasks done | {} ({} episodes) |",
        r.tasks_done, r.episodes
    );
    println!(
        "| kills, rejoined | {}, {} |",
        r.kills.len(),
        r.kills.iter().filter(|k| k.rejoin_s.is_some()).count()
    );
    println!(
        "| rejoin p50 / max | {} / {} |",
        opt(r.rejoin_p50_s, " s"),
        opt(r.rejoin_max_s, " s")
    );
    println!(
        "| samples lost outside the killed agents | {} |",
        r.lost_outside_killed
    );
    println!(
        "| samples of the killed agents lost | {} |",
        r.lost_of_killed
    );
    println!(
        "| largest RSS growth after warm-up | {:.1} % |",
        r.max_rss_growth_percent
    );
    println!("| open fds warm / end | {} / {} |", r.fds_warm, r.fds_end);
    println!(
        "| /dev/shm before / after | {} / {} |",
        r.shm_before, r.shm_after
    );
    println!(
        "| /tmp/iceoryx2 before / after | {} / {} |",
        r.iceoryx2_before, r.iceoryx2_after
    );
    println!(
        "| collab latency p99, second / last tenth | {} / {} |",
        opt(r.collab_p99_us_second_tenth, " µs"),
        opt(r.collab_p99_us_last_tenth, " µs")
    );
    println!(
        "| collab latency, median per-minute p99, first / second half | {} / {} (drift {}) |",
        opt(r.collab_p99_us_minute_median_first_half, " µs"),
        opt(r.collab_p99_us_minute_median_second_half, " µs"),
        opt(r.collab_drift_percent, " %")
    );
    if r.failures.is_empty() {
        println!("\nsoak passed");
    } else {
        println!("\nsoak FAILED:");
        for f in &r.failures {
            println!("* {f}");
        }
    }
}

/// How often the sim logged agent `id` registering (a rejoin adds one).
fn registrations(run_dir: &Path, id: u32) -> usize {
    let log = std::fs::read(run_dir.join("sim.log")).unwrap_or_default();
    String::from_utf8_lossy(&log)
        .matches(&format!("agent {id} registered"))
        .count()
}

/// The last `n` lines of `path` that contain `needle` (all lines: empty needle).
fn last_lines(path: &Path, needle: &str, n: usize) -> Vec<String> {
    let text = String::from_utf8_lossy(&std::fs::read(path).unwrap_or_default()).into_owned();
    let lines: Vec<&str> = text.lines().filter(|l| l.contains(needle)).collect();
    lines[lines.len().saturating_sub(n)..]
        .iter()
        .map(|l| l.to_string())
        .collect()
}

/// What is known of a kill the agent did not come back from: the pids, the
/// registrations the sim logged, what the supervisor and the agent last said.
fn why_no_rejoin(k: &Kill, run_dir: &Path, summary: Option<&Summary>) -> String {
    let alive = |pid: i32| Path::new(&format!("/proc/{pid}")).exists();
    let mut out = format!(
        "{} killed at {:.1} s: pid {} ({}); new pid {}; the sim logged it registering {} time(s) before the kill, {} at the end",
        k.agent,
        k.at_s,
        k.pid,
        if k.signalled { "signalled" } else { "the signal failed" },
        k.new_pid.map_or("never".into(), |p| format!(
            "{p} ({})",
            if alive(p) { "alive" } else { "gone" }
        )),
        k.registrations_before,
        k.registrations_after,
    );
    if let Some(s) = summary {
        let died: Vec<String> = s
            .deaths
            .iter()
            .filter(|d| d.contains(&k.agent))
            .cloned()
            .collect();
        out += &format!("\n  deaths in the summary: {died:?}");
    }
    let sections = [
        (
            "cellctl up",
            run_dir.join("cellctl-up.log"),
            k.agent.as_str(),
        ),
        ("the agent", run_dir.join(format!("{}.log", k.agent)), ""),
    ];
    for (what, path, needle) in sections {
        out += &format!("\n  {what} ({}):", path.display());
        for l in last_lines(&path, needle, 25) {
            out += &format!("\n    {l}");
        }
    }
    out
}

/// Looks whether the agent of a pending kill is back (another pid, and another
/// registration in the sim's log): records what it saw; returns whether it is.
fn rejoined(k: &mut Kill, id: u32, run_dir: &Path, since_start: f64) -> bool {
    let pid = pids(run_dir)
        .into_iter()
        .find(|(n, _)| *n == k.agent)
        .map(|(_, p)| p)
        .filter(|&p| p != k.pid);
    if k.new_pid.is_none() {
        k.new_pid = pid;
    }
    k.registrations_after = registrations(run_dir, id);
    if pid.is_some() && k.registrations_after > k.registrations_before {
        k.rejoin_s = Some(since_start - k.at_s);
        return true;
    }
    false
}

/// What the soak saw while the cell ran.
struct Watch {
    kills: Vec<Kill>,
    /// (seconds since start, collab latency µs)
    latency: Vec<(f64, f64)>,
    memory: Vec<Memory>,
    fds_warm: usize,
    fds_end: usize,
    processes: usize,
}

fn watch(args: &SoakArgs, cell: &CellConfig, run_dir: &Path, up: &mut Child) -> Result<Watch> {
    let started = Instant::now();
    // Wait for the cell: its pid list and its collab service.
    let config = ipc::iox_config()?;
    let node = ipc::create_node(&config, &cell.name, "soak")?;
    let services = CellServices::new(cell);
    let collab: Inlet<Collab> = loop {
        if let Some(s) = up.try_wait()? {
            bail!("cellctl up ended before the cell was up ({s})");
        }
        let opened = Inlet::<Collab>::attach_with_buffer(
            &node,
            &services,
            Some(services.sizing.buffer * RECORDER_BUFFER_FACTOR),
        );
        if let (Ok(inlet), false) = (opened, pids(run_dir).is_empty()) {
            break inlet;
        }
        if started.elapsed() > Duration::from_secs(60) {
            bail!("the cell did not come up within 60 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let t0 = Instant::now();
    let progress = crate::progress::bar(args.duration.as_secs(), "soak", "s");
    let warm = args.duration / 10;
    let agents: Vec<(String, u32)> = cell
        .agents
        .iter()
        .filter(|a| {
            matches!(
                a.kind,
                AgentKind::Robot | AgentKind::Feeder | AgentKind::Fixture
            )
        })
        .map(|a| (a.name(), a.id))
        .collect();
    let mut rng = SplitMix64::new(args.seed);
    let mut w = Watch {
        kills: Vec::new(),
        latency: Vec::new(),
        memory: Vec::new(),
        fds_warm: 0,
        fds_end: 0,
        processes: 0,
    };
    // RSS by pid: (name, first sample after its warm-up, last sample).
    let mut rss: BTreeMap<i32, (String, Option<u64>, u64, Instant)> = BTreeMap::new();
    let mut next_kill = args.kill_every.map(|k| t0 + k);
    let mut pending: Option<(usize, u32)> = None; // kill index, agent id
    let mut last_sample = Instant::now() - Duration::from_secs(1);
    let mut last_rejoin_check = Instant::now();
    while t0.elapsed() < args.duration {
        if let Some(s) = up.try_wait()? {
            bail!("cellctl up ended during the soak ({s}); see its logs");
        }
        // Woken by the collab event (or after 20 ms), so the latency measured is the
        // frame's, not this loop's.
        let _ = collab
            .listener
            .timed_wait(|_| {}, Duration::from_millis(20));
        while let Some(c) = collab.receive()? {
            let sent = c.payload().header.stamp_ns;
            let now = monotonic_ns();
            if now >= sent {
                w.latency
                    .push((t0.elapsed().as_secs_f64(), (now - sent) as f64 / 1e3));
            }
        }
        let now = Instant::now();
        // A pending rejoin is looked for ten times a second (its time to the tenth).
        if let Some((k, id)) =
            pending.filter(|_| now.duration_since(last_rejoin_check) >= Duration::from_millis(100))
        {
            last_rejoin_check = now;
            if rejoined(&mut w.kills[k], id, run_dir, t0.elapsed().as_secs_f64()) {
                pending = None;
            }
        }
        if now.duration_since(last_sample) >= Duration::from_secs(1) {
            last_sample = now;
            let list = pids(run_dir);
            let fds: usize = list
                .iter()
                .filter_map(|(_, p)| crate::procfs::open_fds(*p))
                .sum();
            if t0.elapsed() >= warm && w.fds_warm == 0 {
                w.fds_warm = fds;
                w.processes = list.len();
            }
            w.fds_end = fds;
            for (name, pid) in &list {
                let Some(b) = crate::procfs::rss_bytes(*pid) else {
                    continue;
                };
                let e = rss.entry(*pid).or_insert((name.clone(), None, b, now));
                e.2 = b;
                // Warm once the soak is warm and the process has lived a tenth.
                if e.1.is_none() && t0.elapsed() >= warm && now.duration_since(e.3) >= warm {
                    e.1 = Some(b);
                }
            }
            if pending.is_none() && next_kill.is_some_and(|t| now >= t) {
                let (name, id) = agents[rng.below(agents.len())].clone();
                if let Some(&(_, pid)) = list.iter().find(|(n, _)| *n == name) {
                    let before = registrations(run_dir, id);
                    // A child of the cellctl up this soak started, by pid.
                    let signalled =
                        cell_shared::signals::send(pid, cell_shared::signals::Signal::KILL).is_ok();
                    w.kills.push(Kill {
                        agent: name,
                        at_s: t0.elapsed().as_secs_f64(),
                        rejoin_s: None,
                        pid,
                        signalled,
                        new_pid: None,
                        registrations_before: before,
                        registrations_after: before,
                    });
                    pending = Some((w.kills.len() - 1, id));
                }
                next_kill = args.kill_every.map(|k| now + k);
            }
            let done = w.kills.iter().filter(|k| k.rejoin_s.is_some()).count();
            progress.set_position(t0.elapsed().as_secs());
            progress.set_message(format!("kills {} rejoined {done}", w.kills.len()));
        }
        if node.wait(Duration::ZERO).is_err() {
            bail!("stopped by a signal");
        }
    }
    // The last kill's agent gets its time to come back.
    if let Some((k, id)) = pending {
        let grace = Instant::now() + REJOIN_GRACE;
        while !rejoined(&mut w.kills[k], id, run_dir, t0.elapsed().as_secs_f64())
            && Instant::now() < grace
            && up.try_wait()?.is_none()
        {
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    for (_, (name, warm_b, end_b, _)) in rss {
        if let Some(warm_b) = warm_b {
            w.memory.push(Memory {
                process: name,
                warm_mb: warm_b as f64 / 1e6,
                end_mb: end_b as f64 / 1e6,
                growth_percent: (end_b as f64 - warm_b as f64) / warm_b as f64 * 100.0,
            });
        }
    }
    progress.finish_and_clear();
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kill(agent: &str, pid: i32, before: usize) -> Kill {
        Kill {
            agent: agent.into(),
            at_s: 40.0,
            rejoin_s: None,
            pid,
            signalled: true,
            new_pid: None,
            registrations_before: before,
            registrations_after: before,
        }
    }

    #[test]
    fn the_drift_statistic_is_a_median_of_minute_p99s_that_one_noisy_minute_does_not_move() {
        // Three minutes of 100 samples at 100 µs, one of them with a burst at 900.
        let mut lat: Vec<(f64, f64)> = (0..300).map(|i| (i as f64 * 0.6, 100.0)).collect();
        for l in lat.iter_mut().skip(100).take(10) {
            l.1 = 900.0;
        }
        assert_eq!(minute_p99_median(&lat, 0.0, 180.0), Some(100.0));
        // What grows moves it: every minute slower.
        let grown: Vec<(f64, f64)> = lat.iter().map(|&(t, _)| (t, 100.0 + t)).collect();
        assert!(minute_p99_median(&grown, 0.0, 180.0).is_some_and(|m| m > 150.0));
        // A minute with too few samples is no minute.
        assert_eq!(minute_p99_median(&lat[..5], 0.0, 180.0), None);
    }

    #[test]
    fn a_rejoin_needs_another_pid_and_another_registration_and_a_missing_one_is_explained() {
        let dir = std::env::temp_dir().join(format!("soak-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a test folder");
        let sim = "INFO agent 2 registered\nINFO agent 12 registered\n";
        std::fs::write(dir.join("sim.log"), sim).expect("written");
        std::fs::write(dir.join("pids"), "sim 10\nrobot-2 11\n").expect("written");
        assert_eq!(registrations(&dir, 2), 1, "agent 12 is not agent 2");
        let mut k = kill("robot-2", 11, 1);
        assert!(!rejoined(&mut k, 2, &dir, 41.0), "the same pid");
        std::fs::write(dir.join("pids"), "sim 10\nrobot-2 2000000000\n").expect("written");
        assert!(!rejoined(&mut k, 2, &dir, 41.0), "not registered again yet");
        assert_eq!(k.new_pid, Some(2_000_000_000), "a pid no process has");
        std::fs::write(
            dir.join("cellctl-up.log"),
            "robot-2 (pid 13) was killed\nrobot-3 started\nrobot-2 stays down: 5 restarts\n",
        )
        .expect("written");
        std::fs::write(dir.join("robot-2.log"), "up; registering with the sim\n").expect("written");
        let why = why_no_rejoin(&k, &dir, None);
        assert!(why.starts_with(
            "robot-2 killed at 40.0 s: pid 11 (signalled); new pid 2000000000 (gone)"
        ));
        assert!(why.contains("robot-2 stays down") && !why.contains("robot-3 started"));
        assert!(why.contains("up; registering with the sim"));
        std::fs::write(
            dir.join("sim.log"),
            format!("{sim}INFO agent 2 registered again\n"),
        )
        .expect("written");
        assert!(rejoined(&mut k, 2, &dir, 41.5));
        assert_eq!(k.rejoin_s, Some(1.5));
        std::fs::remove_dir_all(&dir).expect("the test folder removed");
    }
}
