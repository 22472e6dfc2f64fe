//! `cellctl bench learning`: the learning engine and experience, measured in one
//! run on seeded scenario suites. Episodes run in this process in the harness: the
//! sim's own core with the robot's own brain and runtime loop (no IPC: the
//! decisions are what is measured, not the transport).
//!
//! * tabula rasa against tabular Q-learning (epsilon 0.1, learning rate 0.1,
//!   discount 0.95, zero-initialised, reward 1 only at the goal, no strategies,
//!   capped at 100× the optimum): actions until the first success;
//! * the first task on a variant of a family learned before, with experience against
//!   the same robot with none: actions and faults;
//! * the first task on unrelated structures, with and without experience;
//! * the learning curve: actions ÷ optimum per task over the default sequence.

use super::median;
use crate::harness::Harness;
use anyhow::{Context, Result};
use cell_agents::brain::Brain;
use cell_agents::learning::engine::MOVES;
use cell_agents::robot::brain::RobotBrain;
use cell_shared::config::{CellConfig, SequenceStep};
use cell_shared::frames::*;
use cell_shared::rng::SplitMix64;
use cell_sim::actuator;
use cell_sim::episode::{Episode, EpisodePlanner};
use cell_sim::world::World;
use serde::Serialize;
use std::collections::HashMap;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct LearningArgs {
    /// Write the figures as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Draw the learning curve as a PNG here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Structure families in the suites.
    #[arg(long, default_value_t = 12)]
    pub families: u32,
    /// Seed of the suites.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// A cell with one robot doing every task (the fixed split gives it all).
fn one_robot_cell(seed: u64, families: u32) -> CellConfig {
    let mut cell = CellConfig::default_cell();
    cell.seed = seed;
    // One robot: no feeder, no fixture agent, no two-robot insertions.
    cell.agents.truncate(1);
    cell.scenario.two_robot_insertions = false;
    cell.scenario.families = families;
    cell.scenario.unrelated = families;
    cell
}

/// A robot from nothing, its experience kept in memory.
fn fresh(cell: &CellConfig) -> Result<RobotBrain> {
    RobotBrain::open(cell, None, cell.agents[0].id, None)
}

/// Runs planner episode `episode` of `cell` with `robot` (alone in the cell: it
/// leads and is awarded every task) until `tasks` tasks are done or the episode
/// ends; returns the finished tasks' reports.
fn run_episode(
    cell: &CellConfig,
    robot: &mut RobotBrain,
    episode: u32,
    tasks: usize,
) -> Result<Vec<TaskMetrics>> {
    let id = cell.agents[0].id;
    let mut h = Harness::with_brains(
        cell,
        vec![(id, Box::new(robot) as Box<dyn Brain>)],
        Some(episode..episode + 1),
    )?;
    h.run_until(u64::MAX, |r| r.metrics.len() >= tasks)?;
    Ok(h.record.metrics)
}

/// The cap on the episode's first task (the part of order 0): 100× its optimum.
fn first_task_cap(ep: &Episode) -> u64 {
    let first = ep
        .world
        .parts
        .iter()
        .position(|p| p.order == 0)
        .unwrap_or(0);
    100 * ep.optimal.get(first).copied().unwrap_or(0) as u64
}

/// Tabular Q-learning on the first task of `world` (the part of order 0): actions
/// until it is inserted, or the cap. Its actions: the six moves, grasp, insert,
/// insert wiggling, rotate, release, no-op; every step counts.
fn q_learning_first_success(mut world: World, cap: u64, seed: u64) -> u64 {
    const ACTIONS: usize = 12;
    let (eps, alpha, gamma) = (0.1, 0.1, 0.95);
    let mut rng = SplitMix64::new(seed).fork(0x0E1E_u64);
    let mut q: HashMap<u64, [f64; ACTIONS]> = HashMap::new();
    for r in &mut world.robots {
        r.registered = true;
    }
    let target = world.parts.iter().position(|p| p.order == 0).unwrap_or(0);
    let key = |w: &World| {
        let r = &w.robots[0];
        let (x, y, z) = r.pos;
        let held = r.holding.map_or(0u64, |p| p as u64 + 1);
        let rot = r.holding.map_or(0u64, |p| w.parts[p].rot as u64);
        (x as u64) | (y as u64) << 16 | (z as u64) << 32 | held << 40 | rot << 48
    };
    let id = world.robots[0].id;
    let command = |a: usize| -> ActuatorCmd {
        let h = Header::new(id, 0, 0, 0);
        match a {
            0..=5 => ActuatorCmd::moving(h, id, MOVES[a]),
            6 => ActuatorCmd::new(h, id, CommandKind::Grasp),
            7 => ActuatorCmd::new(h, id, CommandKind::Insert),
            8 => ActuatorCmd::new(h, id, CommandKind::Insert).with_arg(1),
            9 => ActuatorCmd::new(h, id, CommandKind::Rotate).with_arg(1),
            10 => ActuatorCmd::new(h, id, CommandKind::Release),
            _ => ActuatorCmd::new(h, id, CommandKind::Noop),
        }
    };
    let mut s = key(&world);
    for step in 1..=cap {
        let row = *q.entry(s).or_insert([0.0; ACTIONS]);
        let a = if rng.chance(eps) {
            rng.below(ACTIONS)
        } else {
            // Greedy, ties broken at random (zero-initialised: a random walk at first).
            let best = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let ties: Vec<usize> = (0..ACTIONS).filter(|&i| row[i] == best).collect();
            ties[rng.below(ties.len())]
        };
        actuator::apply(&mut world, 0, &command(a), false);
        let done = world.parts[target].inserted;
        let reward = if done { 1.0 } else { 0.0 };
        let s2 = key(&world);
        let next = if done {
            0.0
        } else {
            q.get(&s2)
                .map_or(0.0, |r| r.iter().copied().fold(f64::NEG_INFINITY, f64::max))
        };
        let e = q.entry(s).or_insert([0.0; ACTIONS]);
        e[a] += alpha * (reward + gamma * next - e[a]);
        if done {
            return step;
        }
        s = s2;
    }
    cap
}

#[derive(Debug, Serialize)]
struct Pair {
    structure: String,
    with_actions: u32,
    with_faults: u32,
    without_actions: u32,
    without_faults: u32,
    plan_kept: u32,
    plan_steps: u32,
}

/// The first task of `ep` done by a copy of `experienced` and by a fresh robot.
fn first_task_pair(
    cell: &CellConfig,
    experienced: &RobotBrain,
    ep: &Episode,
    name: String,
) -> Result<Option<Pair>> {
    let mut with = experienced.clone();
    let w = run_episode(cell, &mut with, ep.index, 1)?;
    let wo = run_episode(cell, &mut fresh(cell)?, ep.index, 1)?;
    let (Some(w), Some(wo)) = (w.first(), wo.first()) else {
        return Ok(None);
    };
    Ok(Some(Pair {
        structure: name,
        with_actions: w.actions,
        with_faults: w.faults,
        without_actions: wo.actions,
        without_faults: wo.faults,
        plan_kept: w.plan_kept,
        plan_steps: w.plan_steps,
    }))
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

#[derive(Debug, Serialize)]
struct Report {
    families: u32,
    seed: u64,
    first_success: Vec<(u64, u64)>,
    reuse: Vec<Pair>,
    unrelated: Vec<Pair>,
    curve: Vec<CurvePoint>,
    ratios: serde_json::Map<String, serde_json::Value>,
}

pub fn run(args: LearningArgs) -> Result<u8> {
    let cell = one_robot_cell(args.seed, args.families);
    let planner = EpisodePlanner::new(&cell, None);
    let per_family = cell.scenario.sequence.len() as u32;
    let step_of = |kind: SequenceStep| {
        cell.scenario
            .sequence
            .iter()
            .position(|&s| s == kind)
            .map(|p| p as u32)
    };
    let base_ep = |f: u32| f * per_family + step_of(SequenceStep::Base).unwrap_or(0);
    let unrelated_ep = |k: u32| args.families * per_family + k;

    // Tabula rasa against Q-learning, on the first task of every base structure.
    let mut first_success = Vec::new();
    for f in 0..args.families {
        let ep = planner.episode(base_ep(f));
        let cap = first_task_cap(&ep);
        let ours = run_episode(&cell, &mut fresh(&cell)?, ep.index, 1)?
            .first()
            .map_or(cap, |r| r.actions as u64);
        let q = q_learning_first_success(ep.world.clone(), cap, args.seed + f as u64);
        eprintln!("first success, family {f}: ours {ours} actions, Q-learning {q} (cap {cap})");
        first_success.push((ours, q));
    }

    // Reuse: learn the base, then the first task of each variant with and without.
    let mut learned = fresh(&cell)?;
    // Pairs where either robot did not finish its first task in time are left out
    // of the medians; how many is printed.
    let mut tried = 0usize;
    let mut reuse = Vec::new();
    for f in 0..args.families {
        let base = planner.episode(base_ep(f));
        let mut robot = fresh(&cell)?;
        run_episode(&cell, &mut robot, base.index, usize::MAX)?;
        // The experienced robot learns this family's base too (and keeps the others).
        run_episode(&cell, &mut learned, base.index, usize::MAX)?;
        for kind in [
            SequenceStep::Shift,
            SequenceStep::Rotate,
            SequenceStep::Reshape,
        ] {
            let Some(k) = step_of(kind) else { continue };
            let ep = planner.episode(f * per_family + k);
            tried += 1;
            reuse.extend(first_task_pair(
                &cell,
                &robot,
                &ep,
                format!("family {f} {kind:?}"),
            )?);
        }
    }

    // Unrelated structures, with everything learned so far and without.
    let mut unrelated = Vec::new();
    for k in 0..args.families {
        let ep = planner.episode(unrelated_ep(k));
        tried += 1;
        unrelated.extend(first_task_pair(
            &cell,
            &learned,
            &ep,
            format!("unrelated {k}"),
        )?);
    }

    // The learning curve over the default sequence, twice through.
    let default_cell = {
        let mut c = CellConfig::default_cell();
        c.seed = args.seed;
        c.agents.truncate(1);
        c.scenario.two_robot_insertions = false;
        c
    };
    let default_planner = EpisodePlanner::new(&default_cell, None);
    let mut robot = fresh(&default_cell)?;
    let mut curve = Vec::new();
    let n = default_planner.episode_count();
    for e in 0..2 * n {
        let ep = default_planner.episode(e);
        for r in run_episode(&default_cell, &mut robot, e, usize::MAX)? {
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

    let left_out = tried - reuse.len() - unrelated.len();
    eprintln!("pairs left out (a first task not finished within the episode's ticks): {left_out} of {tried}");
    let med = |v: Vec<u32>| median(v.into_iter().map(f64::from).collect());
    let ours = median(first_success.iter().map(|p| p.0 as f64).collect());
    let q = median(first_success.iter().map(|p| p.1 as f64).collect());
    let with_a = med(reuse.iter().map(|p| p.with_actions).collect());
    let without_a = med(reuse.iter().map(|p| p.without_actions).collect());
    let with_f = med(reuse.iter().map(|p| p.with_faults).collect());
    let without_f = med(reuse.iter().map(|p| p.without_faults).collect());
    let un_with = med(unrelated.iter().map(|p| p.with_actions).collect());
    let un_without = med(unrelated.iter().map(|p| p.without_actions).collect());
    let mut ratios = serde_json::Map::new();
    ratios.insert(
        "first_success_vs_qlearning".into(),
        serde_json::json!(q / ours),
    );
    ratios.insert(
        "reuse_actions".into(),
        serde_json::json!(without_a / with_a),
    );
    ratios.insert(
        "reuse_faults".into(),
        serde_json::json!((without_f + 1.0) / (with_f + 1.0)),
    );
    ratios.insert(
        "unrelated_penalty".into(),
        serde_json::json!(un_with / un_without),
    );
    println!("| measure | with ours / experience | baseline / without | ratio | target |");
    println!("|---|---:|---:|---:|---|");
    println!(
        "| first success, actions (median of {}) | {ours:.0} | Q-learning {q:.0} | {:.1} | ≥ 3 |",
        first_success.len(),
        q / ours
    );
    println!("| variant, first task, actions (median of {}) | {with_a:.0} | {without_a:.0} | {:.2} | ≥ 5 |", reuse.len(), without_a / with_a);
    println!(
        "| variant, first task, faults | {with_f:.1} | {without_f:.1} | {:.2} | ≥ 5 |",
        (without_f + 1.0) / (with_f + 1.0)
    );
    println!("| unrelated, first task, actions (median of {}) | {un_with:.0} | {un_without:.0} | {:.2} | ≤ 1.2 |", unrelated.len(), un_with / un_without);
    let first_pass: Vec<f64> = curve
        .iter()
        .filter(|c| c.episode < n)
        .map(|c| c.ratio)
        .collect();
    let second_pass: Vec<f64> = curve
        .iter()
        .filter(|c| c.episode >= n)
        .map(|c| c.ratio)
        .collect();
    println!(
        "learning curve: actions ÷ optimum, median {:.2} over the first pass through the sequence, {:.2} over the second",
        median(first_pass),
        median(second_pass)
    );
    if let Some(path) = &args.plot {
        let points: Vec<(f64, f64, bool)> = curve
            .iter()
            .map(|c| (c.task as f64, c.ratio, c.experience_used))
            .collect();
        crate::plot::learning_curve(path, &points, n)?;
        eprintln!("plot: {}", path.display());
    }
    let report = Report {
        families: args.families,
        seed: args.seed,
        first_success,
        reuse,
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

    #[test]
    fn a_plan_for_a_shifted_structure_is_repaired_not_thrown_away() {
        let cell = one_robot_cell(7, 2);
        let mut robot = fresh(&cell).expect("robot");
        let learned = run_episode(&cell, &mut robot, 0, usize::MAX).expect("runs");
        assert_eq!(learned.len(), 3, "the base is solved");
        let reports = run_episode(&cell, &mut robot, 1, usize::MAX).expect("runs");
        assert_eq!(reports.len(), 3, "the shifted variant is solved");
        let (steps, kept): (u32, u32) = reports
            .iter()
            .map(|r| (r.plan_steps, r.plan_kept))
            .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        assert!(
            reports.iter().all(|r| r.experience_used != 0),
            "the plans of the base apply"
        );
        assert!(
            kept * 2 >= steps,
            "most of the plan survives repair: {kept}/{steps}"
        );
    }

    #[test]
    fn tabula_rasa_finds_the_goal_long_before_q_learning() {
        let cell = one_robot_cell(3, 1);
        let ep = EpisodePlanner::new(&cell, None).episode(0);
        let cap = first_task_cap(&ep);
        let ours = run_episode(&cell, &mut fresh(&cell).expect("robot"), 0, 1).expect("runs")[0]
            .actions as u64;
        let q = q_learning_first_success(ep.world.clone(), cap, 3);
        assert!(ours * 3 <= q, "ours {ours}, Q-learning {q}");
    }
}
