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

/// Robot 1 alone solves the base of family 0; then robots 1 and 2 meet its
/// shifted variant, robot 1 teaching or not. Returns robot 2's faults per task,
/// whether it followed plans, and how many plans it keeps.
fn robot_2_on_the_variant(test: &str, teach: bool) -> (f64, bool, u64) {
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
    cell.assert_nothing_left();
    (faults as f64 / mine.len() as f64, used, learnt)
}

#[test]
fn a_taught_robot_solves_a_class_it_never_saw_with_fewer_faults() {
    let (taught, used, plans) = robot_2_on_the_variant("taught", true);
    let (untaught, used_untaught, _) = robot_2_on_the_variant("untaught", false);
    assert!(used && plans > 0, "the taught robot followed taught plans");
    assert!(!used_untaught, "the untaught robot had none");
    assert!(
        taught < untaught,
        "faults per task: taught {taught}, untaught {untaught}"
    );
}
