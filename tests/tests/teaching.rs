//! Teaching across processes: a robot that never saw a structure, taught the plans
//! of a teacher that solved it, solves a shifted variant with fewer faults than
//! the same robot untaught (lockstep, fixed seed: both runs are reproducible).

use cell_shared::config::{Role, SequenceStep};
use cell_tests::*;
use cell_tools::summary::TaskRecord;
use std::process::Stdio;
use std::time::Duration;

/// `cellctl up` on `file` keeping the agents' experience; returns the summary.
fn up_keeping(cell: &TestCell, file: &std::path::Path) -> Summary {
    let summary = cell.dir.join("summary.json");
    let mut cmd = cell.command("cellctl");
    cmd.args(["up", "--quiet", "--episodes", "1", "--summary"])
        .arg(&summary)
        .arg(file)
        .stderr(Stdio::piped());
    let mut up = Guarded::spawn("cellctl up", cmd);
    let status = up.wait(Duration::from_secs(300));
    assert!(
        status.success(),
        "cellctl up failed: {status}\n{}",
        up.stderr_text()
    );
    read_summary(&summary)
}

/// What robot 2 did on the variant.
struct OnTheVariant {
    faults_per_task: f64,
    /// It followed plans (taught ones, or its own of this episode: a part put
    /// down and fetched again is fetched the way it went the first time).
    used: bool,
    /// Plans it keeps.
    plans: u64,
    /// Plans taught on `collab/experience` by another robot.
    taught_frames: usize,
}

/// Robot 1 alone solves the base of family 0; then robots 1 and 2 meet its
/// shifted variant, robot 1 teaching or not.
fn robot_2_on_the_variant(test: &str, teach: bool) -> OnTheVariant {
    let cell = TestCell::with_cell(test, |c| {
        c.scenario.two_robot_insertions = false;
        c.scenario.families = 1;
        c.scenario.unrelated = 0;
        c.scenario.tasks_per_episode = 6;
    });
    // Phase 1: only robot 1 (with feeder and fixture) on the base.
    let first = cell.variant("first.toml", |c| {
        c.scenario.sequence = vec![SequenceStep::Base];
        c.agents.retain(|a| a.id != 2 && a.id != 3);
    });
    let s = up_keeping(&cell, &first);
    assert_eq!(s.tasks_done, 6, "robot 1 solved the base: {s:?}");
    // Phase 2: robots 1 and 2 on the shifted variant.
    let second = cell.variant("second.toml", |c| {
        c.scenario.sequence = vec![SequenceStep::Shift];
        c.agents.retain(|a| a.id != 3);
        if !teach {
            c.agents[0].roles.retain(|r| *r != Role::Teacher);
        }
    });
    let s = up_keeping(&cell, &second);
    assert_eq!(s.tasks_done, 6, "the variant was solved: {s:?}");
    let mine: Vec<&TaskRecord> = s
        .task_records
        .iter()
        .filter(|r| r.robot == "robot-2")
        .collect();
    assert!(!mine.is_empty(), "robot 2 did a task: {s:?}");
    let faults: u32 = mine.iter().map(|r| r.faults).sum();
    let used = mine.iter().any(|r| r.experience_used);
    let learnt = std::fs::read_to_string(
        cell.state_dir()
            .join(&cell.name)
            .join("agents/robot-2/experience.json"),
    )
    .map(|t| t.matches("\"successes\"").count() as u64)
    .unwrap_or(0);
    let taught_frames = cell
        .recording()
        .iter()
        .filter(|r| r.topic.ends_with("collab/experience"))
        .filter(|r| {
            let sender = r.frame["header"]["sender"]
                .as_u64()
                .or(r.frame["user_header"]["header"]["sender"].as_u64());
            sender != Some(2)
        })
        .count();
    cell.assert_nothing_left();
    OnTheVariant {
        faults_per_task: faults as f64 / mine.len() as f64,
        used,
        plans: learnt,
        taught_frames,
    }
}

#[test]
fn a_taught_robot_solves_a_class_it_never_saw_with_fewer_faults() {
    let taught = robot_2_on_the_variant("taught", true);
    let untaught = robot_2_on_the_variant("untaught", false);
    assert!(
        taught.used && taught.plans > 0 && taught.taught_frames > 0,
        "the taught robot followed taught plans"
    );
    assert_eq!(
        untaught.taught_frames, 0,
        "the untaught robot was taught none"
    );
    assert!(
        taught.faults_per_task < untaught.faults_per_task,
        "faults per task: taught {}, untaught {}",
        taught.faults_per_task,
        untaught.faults_per_task
    );
}
