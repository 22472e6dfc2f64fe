//! `cellctl bench social`: the organization measured on real cells (every agent
//! its own process, `cellctl up` as a person runs it).
//!
//! * Teaching: a team of 4 robots, every one a teacher, on a sequence of similar
//!   episodes, against the same 4 robots with teaching off (no sharing), both from
//!   empty experience; total trials (attempts: one a task plus one a fault) over
//!   several seeds; ratio `teaching_trials` = isolated ÷ teaching.
//! * Throughput: tasks per 1000 ticks for 1, 2, 4 and 8 robots, in lockstep and in
//!   real time; collaboration messages per task; and the lockstep rate in agent
//!   steps (every agent answers every tick) per second of sim time.

use super::median;
use crate::summary::CriticismSummary;
use anyhow::{bail, Context, Result};
use cell_shared::config::{AgentConfig, AgentKind, CellConfig, ClockMode, Role, SequenceStep};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct SocialBenchArgs {
    /// Write the results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Seeds of the teaching comparison (and of the ablation).
    #[arg(long, default_value_t = 3, value_parser = super::args::count::<u64>)]
    pub seeds: u64,
    /// The first of those seeds (the bench's own are 1..=3; others check that a
    /// figure holds beyond them).
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
    /// Episodes of each throughput run.
    #[arg(long, default_value_t = 3, value_parser = super::args::count::<u32>)]
    pub episodes: u32,
    /// Real-time tick rate of the throughput runs.
    #[arg(long, default_value_t = 100.0, value_parser = super::args::rate_hz)]
    pub rate_hz: f64,
    /// Instead of teaching and throughput: the teaching cell with the whole
    /// organization and with each of its mechanisms switched off in turn.
    #[arg(long)]
    pub ablate: bool,
    /// With --ablate: only these rows (and the whole organization, which the
    /// others are compared with), named as the printed table names them, with
    /// dashes for spaces: `no-excitation,flat-organization`.
    #[arg(long, value_delimiter = ',', requires = "ablate")]
    pub rows: Vec<String>,
    /// With --ablate: the robot whose arm is slower than the others and the ticks
    /// its move takes (`ROBOT:TICKS`), or `none` for a team of identical arms.
    #[arg(long, default_value = "3:3", value_parser = parse_slow_arm, requires = "ablate")]
    pub slow_arm: SlowArm,
    /// Only the throughput runs (no teaching comparison).
    #[arg(long, conflicts_with = "ablate")]
    pub throughput_only: bool,
    /// Team sizes of the throughput runs (1 to 8).
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8", value_parser = team_size)]
    pub robots: Vec<usize>,
}

/// One robot of the ablation's cell whose arm takes `ticks` a move (the others:
/// one); `None` for a team of identical arms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SlowArm(pub Option<(u32, u16)>);

/// A throughput team: 1 robot to as many as the bench has homes for.
fn team_size(text: &str) -> Result<usize, String> {
    super::args::in_range(text, 1, HOMES.len())
}

fn parse_slow_arm(text: &str) -> Result<SlowArm, String> {
    if text == "none" {
        return Ok(SlowArm(None));
    }
    let bad =
        || format!("{text:?}: expected ROBOT:TICKS (a robot id and 2..=16 ticks a move) or none");
    let (robot, ticks) = text.split_once(':').ok_or_else(bad)?;
    let robot: u32 = robot.parse().map_err(|_| bad())?;
    let ticks: u16 = ticks.parse().map_err(|_| bad())?;
    if robot == 0 || !(2..=cell_shared::config::MAX_MOVE_TICKS).contains(&ticks) {
        return Err(bad());
    }
    Ok(SlowArm(Some((robot, ticks))))
}

impl SlowArm {
    /// The cell with that robot's arm slowed; an id the cell has no robot of is
    /// an error (the bench would measure identical arms unawares).
    pub fn apply(self, cell: &mut CellConfig) -> Result<()> {
        let Some((id, ticks)) = self.0 else {
            return Ok(());
        };
        let Some(robot) = cell
            .agents
            .iter_mut()
            .find(|a| a.kind == AgentKind::Robot && a.id == id)
        else {
            bail!("--slow-arm: the cell has no robot {id}");
        };
        robot.move_ticks = Some(ticks);
        Ok(())
    }
}

/// Tasks an episode of the throughput runs.
const THROUGHPUT_TASKS: u32 = 8;

/// Homes around the grid's edge, far from the fixture (right middle), but robot
/// 2's: a helper, it waits by the fixture, in reach of its calls.
const HOMES: [[u16; 2]; 8] = [
    [2, 1],
    [26, 26],
    [16, 1],
    [16, 30],
    [9, 1],
    [9, 30],
    [23, 1],
    [23, 30],
];

/// A cell of `robots` robots (robot 1 leads, robot 2 may take over), a feeder and
/// a fixture; `teachers`: every robot teaches.
fn team(robots: usize, seed: u64, teachers: bool) -> CellConfig {
    let mut cell = CellConfig::default_cell();
    cell.name = "bench-social".into();
    cell.seed = seed;
    cell.agents.clear();
    for (i, home) in HOMES.iter().take(robots).enumerate() {
        let mut roles = match i {
            0 => vec![Role::Leader],
            1 => vec![Role::Follower, Role::Helper, Role::Leader],
            _ => vec![Role::Follower, Role::Helper, Role::Opponent],
        };
        if teachers || i == 0 {
            roles.push(Role::Teacher);
        }
        // The helpers are the fixture's crew (as in the default cell).
        let groups = if i == 0 { Vec::new() } else { vec![1] };
        cell.agents.push(AgentConfig {
            kind: AgentKind::Robot,
            id: i as u32 + 1,
            roles,
            home: Some(*home),
            groups,
            restart: None,
            move_ticks: None,
            params: Default::default(),
        });
    }
    let n = robots as u32;
    for (kind, id, roles, groups) in [
        (AgentKind::Feeder, n + 1, vec![Role::Follower], vec![]),
        (AgentKind::Fixture, n + 2, vec![Role::Coordinator], vec![1]),
    ] {
        cell.agents.push(AgentConfig {
            kind,
            id,
            roles,
            home: None,
            groups,
            restart: None,
            move_ticks: None,
            params: Default::default(),
        });
    }
    cell.scenario.two_robot_insertions = robots >= 2;
    cell
}

/// What one run of `cellctl up` gave.
#[derive(Debug, Clone, Serialize)]
pub(super) struct Run {
    pub robots: usize,
    pub mode: String,
    pub tasks_done: u64,
    pub tasks_total: u64,
    pub ticks: u64,
    pub running_seconds: f64,
    pub trials: u64,
    /// Actions and faults of the tasks done (their records).
    pub actions: u64,
    pub faults: u64,
    pub collab_messages: u64,
    /// Distributed criticism, as the summary counts it.
    pub criticism: CriticismSummary,
    /// Calls and requests for help refused for want of motivation, all agents.
    pub unwilling: u64,
    pub lost: u64,
    /// Tasks done, by robot name (`robot-3`).
    pub tasks_by_robot: std::collections::BTreeMap<String, u64>,
    /// The machine's CPU idle while the cell ran (all cores, `/proc/stat`).
    pub cpu_idle_percent: Option<f64>,
}

/// The teaching comparison's cell: 4 robots (all teachers when `teach`), a
/// feeder and a fixture, six similar episodes of family 0 (base, shift, shift,
/// reshape, shift, rotate), 6 tasks each, two-robot insertions on.
pub fn teaching_cell(seed: u64, teach: bool) -> CellConfig {
    let mut cell = team(4, seed, teach);
    cell.social.teaching = teach;
    cell.scenario.families = 1;
    cell.scenario.unrelated = 0;
    cell.scenario.tasks_per_episode = 6;
    // Room for robots from nothing to finish (a run cut short measures nothing).
    cell.scenario.max_ticks_per_episode = 20_000;
    use SequenceStep::*;
    cell.scenario.sequence = vec![Base, Shift, Shift, Reshape, Shift, Rotate];
    cell
}

/// Runs `cellctl up --fresh` on `cell` in `dir` (its own state folder, one
/// iceoryx2 prefix for the bench) and reads its summary and the recorder's account.
pub(super) fn run_cell(cell: &CellConfig, dir: &Path, episodes: u32) -> Result<Run> {
    let file = dir.join("cell.toml");
    std::fs::write(&file, cell.to_toml())?;
    let summary = dir.join("summary.json");
    let _ = std::fs::remove_file(&summary);
    let exe = std::env::current_exe()?;
    let mut child = Command::new(exe)
        .args([
            "up",
            "--fresh",
            "--quiet",
            "--episodes",
            &episodes.to_string(),
            "--summary",
        ])
        .arg(&summary)
        .arg(&file)
        .env(cell_shared::paths::STATE_DIR_ENV, dir.join("state"))
        .env(cell_shared::ipc::PREFIX_ENV, bench_prefix())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .context("cannot start cellctl up")?;
    let deadline = Instant::now() + Duration::from_secs(600);
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break s;
        }
        if Instant::now() > deadline {
            // Our own child, by pid.
            let _ =
                cell_shared::signals::send(child.id() as i32, cell_shared::signals::Signal::TERM);
            let _ = child.wait();
            bail!("a cell of the bench ran past 600 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    if !status.success() {
        bail!("cellctl up failed ({status}); see {}", dir.display());
    }
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&summary)?)?;
    let record: serde_json::Value = std::fs::read(dir.join("state/bench-social/run/record.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default();
    let received = |topic: &str| -> u64 {
        record["gaps"]["by_service"][format!("cell/bench-social/{topic}")]
            .as_object()
            .map_or(0, |m| {
                m.values()
                    .map(|p| p["received"].as_u64().unwrap_or(0))
                    .sum()
            })
    };
    let u = |v: &serde_json::Value| v.as_u64().unwrap_or(0);
    let records = |key: &str| {
        s["task_records"]
            .as_array()
            .map_or(0, |r| r.iter().map(|t| u(&t[key])).sum())
    };
    Ok(Run {
        robots: cell.robots().count(),
        mode: format!("{:?}", cell.clock.mode).to_lowercase(),
        tasks_done: u(&s["tasks_done"]),
        tasks_total: u(&s["tasks_total"]),
        ticks: u(&s["ticks"]),
        running_seconds: s["running_seconds"].as_f64().unwrap_or(0.0),
        trials: records("trials"),
        actions: records("actions"),
        faults: records("faults"),
        collab_messages: received("collab") + received("collab/experience"),
        criticism: serde_json::from_value(s["criticism"].clone()).unwrap_or_default(),
        unwilling: s["social"]
            .as_object()
            .map_or(0, |a| a.values().map(|v| u(&v["unwilling"])).sum()),
        lost: u(&record["lost"]),
        tasks_by_robot: s["task_records"]
            .as_array()
            .map_or_else(Default::default, |r| {
                let mut by = std::collections::BTreeMap::new();
                for t in r {
                    *by.entry(t["robot"].as_str().unwrap_or("?").to_string())
                        .or_insert(0) += 1;
                }
                by
            }),
        cpu_idle_percent: s["cpu_idle_percent"].as_f64(),
    })
}

#[derive(Debug, Serialize)]
struct Throughput {
    robots: usize,
    mode: String,
    tasks_per_1000_ticks: f64,
    messages_per_task: f64,
    agent_steps_per_s: Option<f64>,
    cpu_idle_during_run_percent: Option<f64>,
    tasks_done: u64,
    tasks_total: u64,
}

#[derive(Debug, Serialize)]
struct Report {
    teaching: Vec<(u64, u64, u64)>,
    teaching_trials_total: u64,
    isolated_trials_total: u64,
    throughput: Vec<Throughput>,
    ratios: serde_json::Map<String, serde_json::Value>,
}

/// The iceoryx2 prefix of every cell this bench runs.
fn bench_prefix() -> String {
    format!("bsoc{}_", std::process::id())
}

pub fn run(args: SocialBenchArgs) -> Result<u8> {
    if args.first_seed.checked_add(args.seeds).is_none() {
        bail!(
            "--first-seed {} with --seeds {}: the last seed is past the largest there is",
            args.first_seed,
            args.seeds
        );
    }
    let dir = std::env::temp_dir().join(format!("cell-bench-social-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let result = if args.ablate {
        super::ablation::measure(args.first_seed, args.seeds, &args.rows, args.slow_arm, &dir)
            .and_then(|r| Ok(serde_json::to_value(r)?))
    } else {
        measure(&args, &dir).and_then(|r| Ok(serde_json::to_value(r)?))
    };
    let _ = std::fs::remove_dir_all(&dir);
    // The prefix is this bench's alone and every cell of it is down.
    cell_shared::ipc::remove_management_segment(&bench_prefix());
    let report = result?;
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(0)
}

fn measure(args: &SocialBenchArgs, dir: &Path) -> Result<Report> {
    let mut teaching = Vec::new();
    let mut ratios_by_seed = Vec::new();
    let seeds = if args.throughput_only { 0 } else { args.seeds };
    if seeds > 0 {
        println!("teaching: 4 robots, similar episodes, from empty experience");
        println!(
            "{:>6} {:>10} {:>10} {:>7}",
            "seed", "teaching", "isolated", "ratio"
        );
    }
    let bar = crate::progress::bar(seeds * 2, "teaching", "runs");
    for seed in args.first_seed..args.first_seed + seeds {
        let mut trials = [0u64; 2];
        for (k, teach) in [true, false].into_iter().enumerate() {
            let cell = teaching_cell(seed, teach);
            let n = cell.scenario.sequence_len();
            bar.set_message(format!("seed {seed}, teaching {teach}"));
            let r = run_cell(&cell, dir, n)?;
            bar.inc(1);
            if r.tasks_done < r.tasks_total {
                bar.suspend(|| {
                    println!(
                        "  (seed {seed}: {}/{} tasks done)",
                        r.tasks_done, r.tasks_total
                    )
                });
            }
            trials[k] = r.trials;
        }
        let ratio = trials[1] as f64 / trials[0].max(1) as f64;
        bar.suspend(|| println!("{seed:>6} {:>10} {:>10} {ratio:>7.2}", trials[0], trials[1]));
        teaching.push((seed, trials[0], trials[1]));
        ratios_by_seed.push(ratio);
    }
    bar.finish_and_clear();
    let (t_total, i_total): (u64, u64) =
        teaching.iter().fold((0, 0), |a, t| (a.0 + t.1, a.1 + t.2));
    println!(
        "\nthroughput: {} episodes of {THROUGHPUT_TASKS} tasks each, real time at {} Hz",
        args.episodes, args.rate_hz
    );
    println!(
        "{:>6} {:>9} {:>12} {:>10} {:>14} {:>7} {:>7}",
        "robots", "mode", "tasks/1000t", "msg/task", "agent-steps/s", "idle %", "done"
    );
    let mut throughput = Vec::new();
    for &robots in &args.robots {
        for mode in [ClockMode::Lockstep, ClockMode::Realtime] {
            let mut cell = team(robots, 7, false);
            cell.scenario.two_robot_insertions = false;
            // Work for up to 8 robots at once.
            cell.scenario.tasks_per_episode = THROUGHPUT_TASKS;
            cell.clock.mode = mode;
            cell.clock.rate_hz = args.rate_hz;
            let r = run_cell(&cell, dir, args.episodes)?;
            let agents = cell.agents.len() as f64;
            let t = Throughput {
                robots,
                mode: r.mode.clone(),
                tasks_per_1000_ticks: r.tasks_done as f64 * 1000.0 / r.ticks.max(1) as f64,
                messages_per_task: r.collab_messages as f64 / r.tasks_done.max(1) as f64,
                agent_steps_per_s: (mode == ClockMode::Lockstep && r.running_seconds > 0.0)
                    .then(|| r.ticks as f64 * agents / r.running_seconds),
                cpu_idle_during_run_percent: (mode == ClockMode::Lockstep)
                    .then_some(r.cpu_idle_percent)
                    .flatten(),
                tasks_done: r.tasks_done,
                tasks_total: r.tasks_total,
            };
            println!(
                "{:>6} {:>9} {:>12.2} {:>10.1} {:>14} {:>7} {:>3}/{}",
                robots,
                t.mode,
                t.tasks_per_1000_ticks,
                t.messages_per_task,
                t.agent_steps_per_s
                    .map_or("-".into(), |v| format!("{v:.0}")),
                t.cpu_idle_during_run_percent
                    .map_or("-".into(), |v| format!("{v:.1}")),
                t.tasks_done,
                t.tasks_total
            );
            throughput.push(t);
        }
    }
    let mut ratios = serde_json::Map::new();
    if seeds > 0 {
        let ratio = i_total as f64 / t_total.max(1) as f64;
        ratios.insert("teaching_trials".into(), serde_json::json!(ratio));
        ratios.insert(
            "teaching_trials_median_seed".into(),
            serde_json::json!(median(ratios_by_seed)),
        );
        println!("\nteaching_trials = {ratio:.2} (isolated {i_total} ÷ teaching {t_total} trials; target >= 2)");
    }
    Ok(Report {
        teaching,
        teaching_trials_total: t_total,
        isolated_trials_total: i_total,
        throughput,
        ratios,
    })
}
