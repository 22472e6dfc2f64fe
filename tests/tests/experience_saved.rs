//! Experience is written off the tick by a writer thread, but a task's record
//! is on disk before the robot answers the next tick: a robot killed with
//! SIGKILL right after its first task comes back knowing the plan of it.

use cell_tests::*;
use std::time::Duration;

/// Plans in an experience file (`classes.*.plans`).
fn plans_in(file: &std::path::Path) -> usize {
    let text = std::fs::read_to_string(file).unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    v["classes"].as_object().map_or(0, |classes| {
        classes
            .values()
            .map(|c| c["plans"].as_array().map_or(0, Vec::len))
            .sum()
    })
}

#[test]
fn a_robot_killed_right_after_its_first_task_comes_back_knowing_its_plan() {
    let cell = TestCell::one_robot("killsave", |_| {});
    let file = cell
        .state_dir()
        .join(&cell.name)
        .join("agents/robot-1/experience.json");
    let mut watch = cell.watch();
    let mut up = cell.spawn_up(&["--episodes", "2"]);
    // The first state that counts the robot's first task, then one tick more:
    // in lockstep that tick waited for the robot's answer to the state that
    // told it of the task.
    let done = watch
        .state(Duration::from_secs(240), |s| {
            s.robot(1).is_some_and(|r| r.tasks_done >= 1)
        })
        .expect("the robot does a task");
    watch
        .state(Duration::from_secs(60), |s| {
            s.header.tick > done.header.tick
        })
        .expect("the next tick");
    let robot = cell.pid_of("robot-1");
    // SAFETY: robot-1 is a child of the cellctl up this test started.
    unsafe { libc::kill(robot, libc::SIGKILL) };
    let plans = plans_in(&file);
    drop(watch);
    assert!(
        plans > 0,
        "the plan of the task is in {} when the robot is killed",
        file.display()
    );
    let status = up.wait(Duration::from_secs(300));
    assert!(
        status.success(),
        "the robot was started again and the run finished: {}",
        up.stderr_text()
    );
}
