//! `cellctl bench social --ablate`: the teaching cell (4 robots, a feeder and a
//! fixture, six similar episodes of the hidden world) with the whole organization
//! and with each of its mechanisms switched off in turn (`[social]` switches), an
//! overloaded robot inhibited from one task in hand instead of two, and as a flat
//! team (no leader), on the same seeds. A mechanism that changes no
//! figure by more than the whole organization's own spread over the seeds is not
//! shown to do anything.

use super::social::{run_cell, teaching_cell, Run, SlowArm};
use crate::summary::CriticismSummary;
use anyhow::{bail, Result};
use cell_shared::config::{CellConfig, OrganizationForm};
use serde::Serialize;
use std::path::Path;

/// What a row changes in the cell: mostly a mechanism switched off.
type SwitchOff = fn(&mut CellConfig);

/// The rows: each a name and what it changes (the first, nothing).
const VARIANTS: [(&str, SwitchOff); 12] = [
    ("whole organization", |_| {}),
    ("no teaching", |c| c.social.teaching = false),
    ("no criticism", |c| c.social.criticism = false),
    ("no arbitration", |c| c.social.arbitration = false),
    ("no excitation", |c| c.social.excitation = false),
    ("no overload inhibition", |c| {
        c.social.motivation.inhibit_loaded_at = 0
    }),
    // Not a switch: overloaded at one task in hand instead of two (measured, not
    // the default: BENCHMARKS.md).
    ("inhibited at one task", |c| {
        c.social.motivation.inhibit_loaded_at = 1
    }),
    ("no fixture advice", |c| c.social.fixture_advice = false),
    ("no range rule", |c| c.social.range_rule = false),
    ("no roles", |c| c.social.roles = false),
    ("no leader", |c| {
        c.social.organization = OrganizationForm::Leaderless
    }),
    ("flat organization", |c| {
        c.social.organization = OrganizationForm::Flat
    }),
];

/// The figures of one run, or of a row's runs together.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Figures {
    pub tasks_per_1000_ticks: f64,
    pub actions_per_task: f64,
    pub faults_per_task: f64,
    pub messages_per_task: f64,
}

impl Figures {
    fn of(runs: &[&Run]) -> Self {
        let sum = |f: &dyn Fn(&Run) -> u64| runs.iter().map(|r| f(r)).sum::<u64>() as f64;
        let tasks = sum(&|r| r.tasks_done).max(1.0);
        Self {
            tasks_per_1000_ticks: tasks * 1000.0 / sum(&|r| r.ticks).max(1.0),
            actions_per_task: sum(&|r| r.actions) / tasks,
            faults_per_task: sum(&|r| r.faults) / tasks,
            messages_per_task: sum(&|r| r.collab_messages) / tasks,
        }
    }

    fn values(&self) -> [f64; 4] {
        [
            self.tasks_per_1000_ticks,
            self.actions_per_task,
            self.faults_per_task,
            self.messages_per_task,
        ]
    }
}

#[derive(Debug, Serialize)]
pub struct Row {
    pub name: &'static str,
    /// Over every seed's run together.
    pub figures: Figures,
    pub per_seed: Vec<Figures>,
    pub tasks_done: u64,
    pub tasks_total: u64,
    pub trials: u64,
    /// Distributed criticism over the row's runs.
    pub criticism: CriticismSummary,
    /// Calls and requests for help refused for want of motivation.
    pub unwilling: u64,
    /// Tasks the slow arm did over the row's runs (none: identical arms).
    pub slow_arm_tasks: Option<u64>,
    /// Figures minus the whole organization's.
    pub difference: [f64; 4],
    /// Whether the difference of tasks per 1000 ticks, actions or faults per
    /// task exceeds the whole organization's spread (max − min) over the seeds.
    pub beyond_spread: bool,
}

#[derive(Debug, Serialize)]
pub struct Report {
    pub first_seed: u64,
    pub seeds: u64,
    /// The robot whose arm is slow and the ticks its move takes (none: identical arms).
    pub slow_arm: Option<(u32, u16)>,
    /// The whole organization's spread over the seeds, per figure.
    pub spread: [f64; 4],
    pub ablation: Vec<Row>,
    pub ratios: serde_json::Map<String, serde_json::Value>,
}

/// A row's name on the command line: dashes for spaces.
fn slug(name: &str) -> String {
    name.replace(' ', "-")
}

/// The rows to run: the whole organization, and the ones `only` names (all when
/// it names none).
fn variants(only: &[String]) -> Result<Vec<(&'static str, SwitchOff)>> {
    if let Some(unknown) = only
        .iter()
        .find(|o| !VARIANTS.iter().any(|(n, _)| slug(n) == **o))
    {
        let known: Vec<String> = VARIANTS.iter().map(|(n, _)| slug(n)).collect();
        bail!(
            "--rows: no row is called {unknown:?}; the rows are {}",
            known.join(", ")
        );
    }
    Ok(VARIANTS
        .into_iter()
        .enumerate()
        .filter(|(i, (n, _))| *i == 0 || only.is_empty() || only.contains(&slug(n)))
        .map(|(_, v)| v)
        .collect())
}

pub fn measure(
    first_seed: u64,
    seeds: u64,
    only: &[String],
    slow_arm: SlowArm,
    dir: &Path,
) -> Result<Report> {
    let variants = variants(only)?;
    let runs_a_row = seeds.max(1);
    let last = first_seed + runs_a_row - 1;
    let arms = match slow_arm.0 {
        Some((id, ticks)) => format!("robot {id}'s arm {ticks} ticks a move, the others 1"),
        None => "identical arms".into(),
    };
    println!(
        "ablation: the teaching cell (4 robots, feeder, fixture; {arms}), seeds {first_seed}..={last}"
    );
    let mut rows: Vec<(&'static str, Vec<Run>)> = Vec::new();
    let bar = crate::progress::bar(variants.len() as u64 * runs_a_row, "ablation", "runs");
    for (name, off) in variants {
        let mut runs = Vec::new();
        for seed in first_seed..=last {
            bar.set_message(format!("{name}, seed {seed}"));
            let mut cell = teaching_cell(seed, true);
            slow_arm.apply(&mut cell)?;
            off(&mut cell);
            let n = cell.scenario.sequence_len();
            let r = run_cell(&cell, dir, n)?;
            crate::progress::line(
                &bar,
                &format!(
                    "  {} seed {seed}: {}/{} tasks, {} ticks, {} actions, {} faults, criticism {}/{}",
                    name,
                    r.tasks_done,
                    r.tasks_total,
                    r.ticks,
                    r.actions,
                    r.faults,
                    r.criticism.accepted,
                    r.criticism.proposed
                ),
            );
            bar.inc(1);
            runs.push(r);
        }
        rows.push((name, runs));
    }
    bar.finish_and_clear();
    let full_seeds: Vec<[f64; 4]> = rows[0]
        .1
        .iter()
        .map(|r| Figures::of(&[r]).values())
        .collect();
    let spread: [f64; 4] = std::array::from_fn(|k| {
        let v = full_seeds.iter().map(|f| f[k]);
        v.clone().fold(f64::MIN, f64::max) - v.fold(f64::MAX, f64::min)
    });
    let full = Figures::of(&rows[0].1.iter().collect::<Vec<_>>()).values();
    let mut ablation = Vec::new();
    println!(
        "{:<22} {:>12} {:>13} {:>12} {:>11}  {:>7} {:>9} {:>9} {:>9}",
        "",
        "tasks/1000t",
        "actions/task",
        "faults/task",
        "msg/task",
        "done",
        "criticism",
        "unwilling",
        "slow arm"
    );
    for (i, (name, runs)) in rows.iter().enumerate() {
        let first = i == 0;
        let figures = Figures::of(&runs.iter().collect::<Vec<_>>());
        let f = figures.values();
        let difference: [f64; 4] = std::array::from_fn(|k| f[k] - full[k]);
        // Messages do not count: switching a sender off changes them by itself.
        let beyond_spread = (0..3).any(|k| difference[k].abs() > spread[k]);
        let (done, total) = runs
            .iter()
            .fold((0, 0), |a, r| (a.0 + r.tasks_done, a.1 + r.tasks_total));
        let criticism = runs
            .iter()
            .fold(CriticismSummary::default(), |a, r| a + r.criticism.clone());
        let unwilling: u64 = runs.iter().map(|r| r.unwilling).sum();
        let slow_arm_tasks = slow_arm.0.map(|(id, _)| {
            let name = format!("robot-{id}");
            runs.iter()
                .map(|r| r.tasks_by_robot.get(&name).copied().unwrap_or(0))
                .sum::<u64>()
        });
        println!(
            "{name:<22} {:>12} {:>13} {:>12} {:>11}  {done}/{total} {:>9} {unwilling:>9} {:>9}{}",
            cell_of(f[0], difference[0], first, 2),
            cell_of(f[1], difference[1], first, 1),
            cell_of(f[2], difference[2], first, 1),
            cell_of(f[3], difference[3], first, 1),
            format!("{}/{}", criticism.accepted, criticism.proposed),
            slow_arm_tasks.map_or("-".into(), |t| t.to_string()),
            if !first && !beyond_spread {
                "  (within the spread)"
            } else {
                ""
            }
        );
        ablation.push(Row {
            name,
            figures,
            per_seed: runs.iter().map(|r| Figures::of(&[r])).collect(),
            tasks_done: done,
            tasks_total: total,
            trials: runs.iter().map(|r| r.trials).sum(),
            criticism,
            unwilling,
            slow_arm_tasks,
            difference,
            beyond_spread,
        });
    }
    println!(
        "spread of the whole organization over the seeds: {:.2} tasks/1000t, {:.1} actions, {:.1} faults a task",
        spread[0], spread[1], spread[2]
    );
    let row = |name: &str| ablation.iter().find(|r| r.name == name);
    let trials = |name: &str| row(name).map_or(0, |r| r.trials);
    let teaching = trials("no teaching") as f64 / trials("whole organization").max(1) as f64;
    println!("teaching_trials = {teaching:.2} (no teaching ÷ whole organization, trials)");
    let mut ratios = serde_json::Map::new();
    ratios.insert("teaching_trials".into(), serde_json::json!(teaching));
    if let (Some(full), Some(flat)) = (row("whole organization"), row("flat organization")) {
        let (full, flat) = (full.figures, flat.figures);
        let tasks = full.tasks_per_1000_ticks / flat.tasks_per_1000_ticks.max(f64::MIN_POSITIVE);
        let faults = flat.faults_per_task / full.faults_per_task.max(f64::MIN_POSITIVE);
        println!("org_vs_flat_tasks = {tasks:.2} (target >= 1.3), org_vs_flat_faults = {faults:.2} (target >= 2; either will do)");
        ratios.insert("org_vs_flat_tasks".into(), serde_json::json!(tasks));
        ratios.insert("org_vs_flat_faults".into(), serde_json::json!(faults));
    }
    // What the leader alone earns: the same robots and roles without one.
    if let (Some(full), Some(none)) = (row("whole organization"), row("no leader")) {
        let tasks = full.figures.tasks_per_1000_ticks
            / none.figures.tasks_per_1000_ticks.max(f64::MIN_POSITIVE);
        println!(
            "leader_tasks = {tasks:.2} (whole organization ÷ no leader, tasks per 1000 ticks)"
        );
        ratios.insert("leader_tasks".into(), serde_json::json!(tasks));
    }
    Ok(Report {
        first_seed,
        seeds,
        slow_arm: slow_arm.0,
        spread,
        ablation,
        ratios,
    })
}

/// A figure, and for a row other than the first its difference in brackets.
fn cell_of(value: f64, difference: f64, first: bool, decimals: usize) -> String {
    if first {
        format!("{value:.decimals$}")
    } else {
        format!("{value:.decimals$} ({difference:+.decimals$})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_chosen_by_name_and_the_whole_organization_always_runs() {
        let names = |only: &[&str]| {
            let only: Vec<String> = only.iter().map(|s| s.to_string()).collect();
            variants(&only).map(|v| v.iter().map(|(n, _)| *n).collect::<Vec<_>>())
        };
        assert_eq!(names(&[]).expect("all rows").len(), VARIANTS.len());
        assert_eq!(
            names(&["flat-organization", "no-excitation"]).expect("two rows"),
            ["whole organization", "no excitation", "flat organization"]
        );
        let e = names(&["no-such"]).expect_err("no such row").to_string();
        assert!(
            e.contains("\"no-such\"") && e.contains("no-teaching"),
            "{e}"
        );
    }
}
