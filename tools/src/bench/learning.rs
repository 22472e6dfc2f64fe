//! `cellctl bench learning`: the learning engine and experience, measured in one
//! run on seeded scenario suites. Episodes run in this process in the harness: the
//! sim's own core with the robot's and the fixture's own brains and runtime loops
//! (no IPC: the decisions are what is measured, not the transport). The cell: one
//! robot (it leads and is awarded every task) and the fixture agent, no feeder, no
//! two-robot insertions; every run faces a fixture with no experience.
//!
//! * first success: our robot from nothing against tabular Q-learning on the first
//!   part of each family's base (the action-penalty representation: −1 an action,
//!   values starting at minus the Manhattan distance still to go, a collision known
//!   like ours, epsilon 0.1, learning rate 0.5, no discount, the same actions,
//!   capped at 1000× the optimum): actions until the first part is in;
//! * reuse: the first part on each variant of a family, by our robot with the
//!   experience of the family's base against the same robot with none: actions and
//!   faults until it is in, per variant kind;
//! * unrelated structures, with everything learned and without;
//! * the learning curve: actions ÷ optimum per task over the default sequence.

mod qlearning;
mod suite;

use super::median;
use crate::harness::{Harness, Play};
use crate::world_arg::WorldArg;
use anyhow::{bail, Context, Result};
use cell_agents::brain::Brain;
use cell_agents::fixture::Fixture;
use cell_agents::robot::brain::RobotBrain;
use cell_shared::config::{AgentKind, CellConfig, SequenceStep, WorldKind};
use cell_shared::frames::*;
use cell_sim::episode::{Episode, EpisodePlanner};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct LearningArgs {
    /// Write the figures as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Draw, per variant kind, actions and faults with and without experience, and
    /// the learning curve, as PNGs with this stem (`STEM-reuse.png`, `STEM-curve.png`).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Structure families in the suites.
    #[arg(long, default_value_t = 12, value_parser = super::args::count::<u32>)]
    pub families: u32,
    /// Seed of the suites.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The world the suites are built in.
    #[arg(long, value_enum, default_value_t = WorldArg::Hidden)]
    pub world: WorldArg,
}

/// Ticks an episode of the bench may run: enough for a robot from nothing to
/// finish (a run that never reaches its goal measures nothing).
const BENCH_TICKS: u32 = 200_000;
/// Q-learning's cap, in optima.
const Q_CAP_OPTIMA: u64 = 1000;

/// The bench's cell: one robot and the fixture agent, `families` families.
pub fn bench_cell(seed: u64, families: u32, world: WorldKind) -> CellConfig {
    let mut cell = CellConfig::default_cell();
    cell.seed = seed;
    cell.agents
        .retain(|a| a.id == 1 || a.kind == AgentKind::Fixture);
    cell.scenario.world = world;
    cell.scenario.two_robot_insertions = false;
    cell.scenario.families = families;
    cell.scenario.unrelated = families;
    cell.scenario.max_ticks_per_episode = BENCH_TICKS;
    cell
}

/// A robot from nothing, its experience kept in memory.
fn fresh(cell: &CellConfig) -> Result<RobotBrain> {
    RobotBrain::open(cell, None, robot_id(cell), None)
}

fn robot_id(cell: &CellConfig) -> u32 {
    cell.robots().next().map_or(1, |a| a.id)
}

/// What the robot had done when the first part went in.
#[derive(Debug, Clone, Copy, Serialize)]
struct FirstPart {
    actions: u32,
    faults: u32,
}

/// Runs planner episode `episode` of `cell` with `robot` and a fixture from
/// nothing, until `tasks` parts are in (or the episode ends); returns the robot's
/// counts at that moment and the task reports.
fn run_episode(
    cell: &CellConfig,
    robot: &mut RobotBrain,
    episode: &Episode,
    tasks: u32,
) -> Result<(Option<FirstPart>, Vec<TaskMetrics>)> {
    let id = robot_id(cell);
    let mut brains: Vec<(u32, Box<dyn Brain + '_>)> = vec![(id, Box::new(robot))];
    if let Some(f) = cell.fixture_agent() {
        brains.push((f.id, Box::new(Fixture::new(cell, f.id))));
    }
    let play = Play::Episode(Box::new(episode.clone()));
    let mut h = Harness::playing(cell, brains, play)?;
    let episode = episode.index;
    let done = |r: &crate::harness::Record| {
        r.last_state
            .is_some_and(|s| s.episode == episode && s.tasks_done_total >= tasks)
    };
    h.run_until(u64::MAX, done)?;
    let first = h
        .record
        .last_state
        .filter(|s| s.tasks_done_total >= tasks.min(1))
        .and_then(|s| s.robot(id).copied())
        .map(|r| FirstPart {
            actions: r.actions,
            faults: r.faults,
        });
    Ok((first, h.record.metrics))
}

/// The first part of `ep` by a copy of `experienced` and by a fresh robot.
fn first_part_pair(
    cell: &CellConfig,
    experienced: &RobotBrain,
    ep: &Episode,
    kind: &'static str,
    name: String,
    progress: &indicatif::ProgressBar,
) -> Result<Pair> {
    // The same random choices for both: they differ only in what they know.
    let seed = cell.seed ^ (ep.index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let (mut with_robot, mut without_robot) = (experienced.clone(), fresh(cell)?);
    with_robot.reseed(seed);
    without_robot.reseed(seed);
    let (with, _) = run_episode(cell, &mut with_robot, ep, 1)?;
    let (without, _) = run_episode(cell, &mut without_robot, ep, 1)?;
    let (Some(w), Some(wo)) = (with, without) else {
        bail!("{name}: the first part never went in within {BENCH_TICKS} ticks");
    };
    crate::progress::line(
        progress,
        &format!(
            "{name}: with {} actions {} faults, without {} actions {} faults",
            w.actions, w.faults, wo.actions, wo.faults
        ),
    );
    let optimum = ep
        .optimal
        .get(qlearning::first_part(&ep.world))
        .copied()
        .unwrap_or(0);
    Ok(Pair {
        structure: name,
        kind,
        optimum,
        with_actions: w.actions,
        with_faults: w.faults,
        without_actions: wo.actions,
        without_faults: wo.faults,
    })
}

#[derive(Debug, Serialize)]
struct Pair {
    structure: String,
    kind: &'static str,
    /// The sim's optimum for the first part.
    optimum: u32,
    with_actions: u32,
    with_faults: u32,
    without_actions: u32,
    without_faults: u32,
}

#[derive(Debug, Serialize)]
struct FirstSuccess {
    family: u32,
    ours: u32,
    qlearning: u64,
    reached: bool,
    optimum: u32,
}

#[derive(Debug, Serialize)]
struct CurvePoint {
    task: usize,
    episode: u32,
    part: u8,
    actions: u32,
    optimal: u32,
    ratio: f64,
    experience_used: bool,
}

/// Medians of a set of pairs, and its two ratios.
#[derive(Debug, Clone, Copy, Serialize)]
struct Reuse {
    pairs: usize,
    with_actions: f64,
    without_actions: f64,
    with_faults: f64,
    without_faults: f64,
    reuse_actions: f64,
    reuse_faults: f64,
}

impl Reuse {
    fn of<'p>(pairs: impl Iterator<Item = &'p Pair>) -> Self {
        let pairs: Vec<&Pair> = pairs.collect();
        let med = |f: &dyn Fn(&Pair) -> u32| median(pairs.iter().map(|p| f(p) as f64).collect());
        let (wa, woa) = (med(&|p| p.with_actions), med(&|p| p.without_actions));
        let (wf, wof) = (med(&|p| p.with_faults), med(&|p| p.without_faults));
        Self {
            pairs: pairs.len(),
            with_actions: wa,
            without_actions: woa,
            with_faults: wf,
            without_faults: wof,
            reuse_actions: woa / wa,
            reuse_faults: (wof + 1.0) / (wf + 1.0),
        }
    }
}

#[derive(Debug, Serialize)]
struct Report {
    families: u32,
    seed: u64,
    world: &'static str,
    first_success: Vec<FirstSuccess>,
    qlearning_reached: usize,
    qlearning_runs: usize,
    reuse: Vec<Pair>,
    by_kind: BTreeMap<String, Reuse>,
    unrelated: Vec<Pair>,
    curve: Vec<CurvePoint>,
    ratios: serde_json::Map<String, serde_json::Value>,
}

pub fn run(args: LearningArgs) -> Result<u8> {
    let world = args.world.kind();
    let cell = bench_cell(args.seed, args.families, world);
    let planner = EpisodePlanner::new(&cell, None);
    let per_family = cell.scenario.sequence.len() as u32;
    let base_step = cell
        .scenario
        .sequence
        .iter()
        .position(|&s| s == SequenceStep::Base)
        .unwrap_or(0) as u32;
    let base_ep = |f: u32| f * per_family + base_step;
    let unrelated_ep = |k: u32| args.families * per_family + k;

    // Every family three times (first success, reuse, unrelated), then the
    // curve's episodes (counted once they are known).
    let progress = crate::progress::bar(3 * args.families as u64, "bench learning", "runs");
    // Our robot from nothing against Q-learning, on the first part of every base.
    let mut first_success = Vec::new();
    for f in 0..args.families {
        let ep = planner.episode(base_ep(f));
        let (ours, _) = run_episode(&cell, &mut fresh(&cell)?, &ep, 1)?;
        let Some(ours) = ours else {
            bail!("family {f}: our robot did not get its first part in within {BENCH_TICKS} ticks");
        };
        let first = qlearning::first_part(&ep.world);
        let optimum = ep.optimal.get(first).copied().unwrap_or(1).max(1);
        let cap = Q_CAP_OPTIMA * optimum as u64;
        let q = qlearning::first_success(ep.world.clone(), cap, args.seed + f as u64);
        crate::progress::line(
            &progress,
            &format!(
                "first success, family {f}: ours {} actions, Q-learning {} ({}; optimum {optimum})",
                ours.actions,
                q.actions,
                if q.reached { "reached" } else { "at its cap" }
            ),
        );
        progress.inc(1);
        first_success.push(FirstSuccess {
            family: f,
            ours: ours.actions,
            qlearning: q.actions,
            reached: q.reached,
            optimum,
        });
    }

    // Reuse: learn each base, then the first part of each variant with and without.
    let mut learned = fresh(&cell)?;
    let mut reuse = Vec::new();
    for f in 0..args.families {
        let base = planner.episode(base_ep(f));
        let mut robot = fresh(&cell)?;
        run_episode(&cell, &mut robot, &base, u32::MAX)?;
        // The robot with everything learns this family's base too.
        run_episode(&cell, &mut learned, &base, u32::MAX)?;
        for v in suite::variants(&cell, &planner, f, base.index + 1) {
            let name = format!("family {f} {}", v.kind);
            reuse.push(first_part_pair(
                &cell, &robot, &v.episode, v.kind, name, &progress,
            )?);
        }
        progress.inc(1);
    }

    // Unrelated structures, with everything learned so far and without.
    let mut unrelated = Vec::new();
    for k in 0..args.families {
        let ep = planner.episode(unrelated_ep(k));
        let name = format!("unrelated {k}");
        unrelated.push(first_part_pair(
            &cell,
            &learned,
            &ep,
            "unrelated",
            name,
            &progress,
        )?);
        progress.inc(1);
    }

    // The learning curve over the default sequence, twice through.
    let default_cell = {
        let mut c = bench_cell(
            args.seed,
            CellConfig::default_cell().scenario.families,
            world,
        );
        c.scenario.unrelated = CellConfig::default_cell().scenario.unrelated;
        c
    };
    let default_planner = EpisodePlanner::new(&default_cell, None);
    let mut robot = fresh(&default_cell)?;
    let mut curve = Vec::new();
    let n = default_planner.episode_count();
    progress.inc_length(2 * n as u64);
    for e in 0..2 * n {
        progress.inc(1);
        let ep = default_planner.episode(e);
        for r in run_episode(&default_cell, &mut robot, &ep, u32::MAX)?.1 {
            let opt = ep.optimal.get(r.part as usize).copied().unwrap_or(0).max(1);
            curve.push(CurvePoint {
                task: curve.len(),
                episode: e,
                part: r.part,
                actions: r.actions,
                optimal: opt,
                ratio: r.actions as f64 / opt as f64,
                experience_used: r.experience_used != 0,
            });
        }
    }

    progress.finish_and_clear();
    let ours = median(first_success.iter().map(|p| p.ours as f64).collect());
    let q = median(first_success.iter().map(|p| p.qlearning as f64).collect());
    let reached = first_success.iter().filter(|p| p.reached).count();
    let pooled = Reuse::of(reuse.iter().filter(|p| suite::POOLED.contains(&p.kind)));
    let mut by_kind = BTreeMap::new();
    for kind in suite::KINDS {
        let r = Reuse::of(reuse.iter().filter(|p| p.kind == kind));
        if r.pairs > 0 {
            by_kind.insert(kind.to_string(), r);
        }
    }
    let un = Reuse::of(unrelated.iter());
    let unrelated_penalty = un.with_actions / un.without_actions;
    let mut ratios = serde_json::Map::new();
    ratios.insert(
        "first_success_vs_qlearning".into(),
        serde_json::json!(q / ours),
    );
    ratios.insert(
        "reuse_actions".into(),
        serde_json::json!(pooled.reuse_actions),
    );
    ratios.insert(
        "reuse_faults".into(),
        serde_json::json!(pooled.reuse_faults),
    );
    ratios.insert(
        "unrelated_penalty".into(),
        serde_json::json!(unrelated_penalty),
    );

    println!(
        "world {}, seed {}, {} families",
        args.world.name(),
        args.seed,
        args.families
    );
    println!("| measure | ours / with experience | baseline / without | ratio | target |");
    println!("|---|---:|---:|---:|---|");
    println!(
        "| first success, actions (median of {}) | {ours:.0} | Q-learning {q:.0} ({reached} of {} reached) | {:.1} | ≥ 3, every run reaching its goal |",
        first_success.len(),
        first_success.len(),
        q / ours
    );
    println!(
        "| variant (shift-1, shift-2, reshape), first part, actions (median of {}) | {:.0} | {:.0} | {:.2} | ≥ 5 |",
        pooled.pairs, pooled.with_actions, pooled.without_actions, pooled.reuse_actions
    );
    println!(
        "| variant (shift-1, shift-2, reshape), first part, faults | {:.1} | {:.1} | {:.2} | ≥ 5 |",
        pooled.with_faults, pooled.without_faults, pooled.reuse_faults
    );
    for kind in suite::KINDS {
        let Some(r) = by_kind.get(kind) else { continue };
        println!(
            "| {kind}: actions, faults (median of {}) | {:.0}, {:.1} | {:.0}, {:.1} | {:.2}, {:.2} | |",
            r.pairs,
            r.with_actions,
            r.with_faults,
            r.without_actions,
            r.without_faults,
            r.reuse_actions,
            r.reuse_faults
        );
    }
    println!(
        "| unrelated, first part, actions (median of {}) | {:.0} | {:.0} | {:.2} | ≤ 1.2 |",
        un.pairs, un.with_actions, un.without_actions, unrelated_penalty
    );
    let pass = |first: bool| -> Vec<f64> {
        curve
            .iter()
            .filter(|c| (c.episode < n) == first)
            .map(|c| c.ratio)
            .collect()
    };
    println!(
        "learning curve: actions ÷ optimum, median {:.2} over the first pass through the sequence, {:.2} over the second",
        median(pass(true)),
        median(pass(false))
    );
    if let Some(stem) = &args.plot {
        let with_stem = |suffix: &str| {
            let mut name = stem.file_name().unwrap_or_default().to_os_string();
            name.push(suffix);
            stem.with_file_name(name)
        };
        let bars: Vec<crate::plot::ReuseBar> = suite::KINDS
            .iter()
            .filter_map(|&k| Some((k, by_kind.get(k)?)))
            .map(|(kind, r)| crate::plot::ReuseBar {
                kind: kind.to_string(),
                with_actions: r.with_actions,
                without_actions: r.without_actions,
                with_faults: r.with_faults,
                without_faults: r.without_faults,
            })
            .collect();
        let reuse_png = with_stem("-reuse.png");
        crate::plot::reuse_bars(&reuse_png, "first part on a variant", &bars)?;
        let points: Vec<(f64, f64, bool)> = curve
            .iter()
            .map(|c| (c.task as f64, c.ratio, c.experience_used))
            .collect();
        let curve_png = with_stem("-curve.png");
        crate::plot::learning_curve(&curve_png, &points, n)?;
        eprintln!("plots: {}, {}", reuse_png.display(), curve_png.display());
    }
    let report = Report {
        families: args.families,
        seed: args.seed,
        world: args.world.name(),
        qlearning_reached: reached,
        qlearning_runs: first_success.len(),
        first_success,
        reuse,
        by_kind,
        unrelated,
        curve,
        ratios,
    };
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base(cell: &CellConfig, family: u32) -> Episode {
        let per_family = cell.scenario.sequence.len() as u32;
        EpisodePlanner::new(cell, None).episode(family * per_family)
    }

    #[test]
    fn q_learning_reaches_the_first_part_of_a_hidden_base_within_its_cap() {
        let cell = bench_cell(1, 2, WorldKind::Hidden);
        let ep = base(&cell, 0);
        let optimum = ep.optimal[qlearning::first_part(&ep.world)].max(1) as u64;
        let run = qlearning::first_success(ep.world.clone(), Q_CAP_OPTIMA * optimum, 1);
        assert!(run.reached, "{} actions, optimum {optimum}", run.actions);
        assert!(run.actions >= optimum, "no learner beats the optimum");
    }

    #[test]
    fn a_robot_that_learned_a_base_gets_the_shifted_variant_in_with_far_fewer_actions() {
        let cell = bench_cell(1, 2, WorldKind::Hidden);
        let planner = EpisodePlanner::new(&cell, None);
        let b = base(&cell, 0);
        let mut robot = fresh(&cell).expect("robot");
        let (first, _) = run_episode(&cell, &mut robot, &b, u32::MAX).expect("base");
        assert!(first.is_some(), "the base is done");
        let shifted = suite::variants(&cell, &planner, 0, b.index + 1)
            .into_iter()
            .find(|v| v.kind == "shift-1")
            .expect("a shift-1 variant");
        let quiet = indicatif::ProgressBar::hidden();
        let pair = first_part_pair(
            &cell,
            &robot,
            &shifted.episode,
            "shift-1",
            "f0".into(),
            &quiet,
        )
        .expect("both get the first part in");
        assert!(
            pair.with_actions * 3 <= pair.without_actions,
            "with experience {} actions, without {}",
            pair.with_actions,
            pair.without_actions
        );
        assert!(pair.with_faults < pair.without_faults, "{pair:?}");
    }
}
