//! Teaching across processes: a robot that never saw a structure, taught the plans
//! of a teacher that solved it, solves a shifted variant with fewer faults than
//! the same robot untaught (lockstep, fixed seed: both runs are reproducible).

use cell_tests::*;
use std::process::Stdio;
use std::time::Duration;

/// `cellctl up` on `file` keeping the agents' experience; returns the summary.
fn up_keeping(cell: &TestCell, file: &std::path::Path) -> serde_json::Value {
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
    read_json(&summary)
}

/// Robot 1 alone solves the base of family 0; then robots 1 and 2 meet its
/// shifted variant, robot 1 teaching or not. Returns robot 2's faults per task,
/// whether it followed plans, and how many plans it keeps.
fn robot_2_on_the_variant(test: &str, teach: bool) -> (f64, bool, u64) {
    let cell = TestCell::with_cell(test, |t| {
        *t = t
            .replace(
                "two_robot_insertions = true",
                "two_robot_insertions = false",
            )
            .replace("families = 2", "families = 1")
            .replace("unrelated = 2", "unrelated = 0")
            .replace("tasks_per_episode = 3", "tasks_per_episode = 6");
    });
    let text = std::fs::read_to_string(&cell.cell_file).expect("cell file");
    let seq = "sequence = [\"base\", \"shift\", \"rotate\", \"reshape\", \"rot90\"]";
    // Phase 1: only robot 1 (with feeder and fixture) on the base.
    let robot2 = "[[agents]]\nkind = \"robot\"\nid = 2\nroles = [\"follower\", \"helper\", \"leader\"]\nhome = [2, 30]\n";
    let robot3 = "[[agents]]\nkind = \"robot\"\nid = 3\nroles = [\"follower\", \"helper\", \"opponent\"]\nhome = [16, 1]\n";
    assert!(
        text.contains(robot2) && text.contains(robot3),
        "the default cell's robots"
    );
    let alone = text
        .replace(seq, "sequence = [\"base\"]")
        .replace(robot2, "")
        .replace(robot3, "");
    let first = cell.dir.join("first.toml");
    std::fs::write(&first, alone).expect("write");
    let s = up_keeping(&cell, &first);
    assert_eq!(s["tasks_done"], 6, "robot 1 solved the base: {s}");
    // Phase 2: robots 1 and 2 on the shifted variant.
    let mut pair = text
        .replace(seq, "sequence = [\"shift\"]")
        .replace(robot3, "");
    if !teach {
        pair = pair.replace("roles = [\"leader\", \"teacher\"]", "roles = [\"leader\"]");
    }
    let second = cell.dir.join("second.toml");
    std::fs::write(&second, pair).expect("write");
    let s = up_keeping(&cell, &second);
    assert_eq!(s["tasks_done"], 6, "the variant was solved: {s}");
    let mine: Vec<&serde_json::Value> = s["task_records"]
        .as_array()
        .expect("task records")
        .iter()
        .filter(|r| r["robot"] == "robot-2")
        .collect();
    assert!(!mine.is_empty(), "robot 2 did a task: {s}");
    let faults: u64 = mine.iter().map(|r| r["faults"].as_u64().unwrap_or(0)).sum();
    let used = mine.iter().any(|r| r["experience_used"] == true);
    let learnt = std::fs::read_to_string(
        cell.state_dir()
            .join(&cell.name)
            .join("agents/robot-2/experience.json"),
    )
    .map(|t| t.matches("\"successes\"").count() as u64)
    .unwrap_or(0);
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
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
