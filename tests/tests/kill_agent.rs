//! An agent killed with SIGKILL: `cellctl up` reports it, starts it again (its
//! restart policy), the robot rejoins, and after `cellctl down` nothing of the cell
//! is left in shared memory. A hung agent is found by its silence, killed and
//! started again.

use cell_tests::*;
use std::process::Stdio;
use std::time::Duration;

#[test]
fn killed_agent_is_reported_restarted_and_leaves_no_stale_shared_memory() {
    let cell = TestCell::new("kill");
    let summary = cell.summary_path();
    let mut up = cell.spawn_up(&[]);
    let sim_log = cell.run_dir().join("sim.log");
    cell.wait_first_episode();
    let victim = run_pids(&cell)
        .into_iter()
        .find(|(n, _)| n == "robot-2")
        .expect("robot-2 in the pid list");
    // SAFETY: robot-2 is a child of the cellctl up this test started.
    unsafe { libc::kill(victim.1, libc::SIGKILL) };
    let up_log = cell.run_dir().join("cellctl-up.log");
    let report = wait_for(Duration::from_secs(30), || {
        std::fs::read_to_string(&up_log).ok().filter(|t| {
            t.contains(&format!(
                "robot-2 (pid {}) was killed by signal 9",
                victim.1
            ))
        })
    });
    // Its policy (on-failure) starts it again, and it registers again.
    let rejoined = wait_for(Duration::from_secs(60), || {
        std::fs::read_to_string(&sim_log)
            .ok()
            .filter(|t| t.matches("agent 2 registered").count() >= 2)
    });
    let mut down = cell.command("cellctl");
    down.args(["down", &cell.name]).stderr(Stdio::null());
    let mut down = Guarded::spawn("cellctl down", down);
    assert!(
        down.wait(Duration::from_secs(60)).success(),
        "cellctl down succeeds"
    );
    let status = up.wait(Duration::from_secs(60));
    let err = up.stderr_text();
    assert!(
        report.is_some(),
        "cellctl up reports the killed agent; its stderr:\n{err}"
    );
    assert!(
        err.contains("robot-2") && err.contains("SIGKILL"),
        "reported on stderr too:\n{err}"
    );
    assert!(rejoined.is_some(), "the restarted robot rejoins the cell");
    assert!(
        status.success(),
        "a run whose agent was started again lost nothing: {err}"
    );
    let s = read_json(&summary);
    assert_eq!(s["deaths"].as_array().map(Vec::len), Some(1), "{s}");
    assert_eq!(s["restarts"].as_array().map(Vec::len), Some(1), "{s}");
    let restarted = pid_of(&cell, "robot-2");
    assert_ne!(restarted, victim.1, "a new process");
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(
        left.is_empty(),
        "stale shared memory after shutdown: {left:?}"
    );
}

fn pid_of(cell: &TestCell, name: &str) -> i32 {
    run_pids(cell)
        .into_iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("{name} in the pid list"))
        .1
}

#[test]
fn a_hung_agent_is_killed_and_started_again_and_the_run_finishes() {
    hung_agent("hung", TestCell::wait_first_episode);
}

#[test]
fn an_agent_hung_before_its_first_turn_is_found_too() {
    // Stopped once registered, before the first tick: its registration (stamped
    // tick 0) is no turn for tick 0.
    hung_agent("hungfirst", |cell| {
        cell.wait_sim_log("agent 3 registered", "robot 3 registers")
    });
}

/// Robot 3 is stopped (SIGSTOP) once `when` returns; the supervisor must find it
/// hung, kill it and start it again, and the run finish.
fn hung_agent(test: &str, when: impl FnOnce(&TestCell)) {
    let cell = TestCell::with_cell(test, |t| {
        *t = t.replace("health_timeout_ms = 10000", "health_timeout_ms = 2000");
    });
    let summary = cell.summary_path();
    let mut up = cell.spawn_up(&["--episodes", "2"]);
    when(&cell);
    let victim = pid_of(&cell, "robot-3");
    // SIGSTOP: the process lives but does nothing, as a hung agent does.
    // SAFETY: robot-3 is a child of the cellctl up this test started.
    unsafe { libc::kill(victim, libc::SIGSTOP) };
    let status = up.wait(Duration::from_secs(240));
    let err = up.stderr_text();
    assert!(
        err.contains("hung, killed"),
        "the supervisor found it hung: {err}"
    );
    let sim_log = std::fs::read_to_string(cell.run_dir().join("sim.log")).unwrap_or_default();
    assert!(
        !sim_log.contains("robot 3 sent no command for tick"),
        "found by the supervisor's health check (2 s), not by the sim's stall timeout (60 s)"
    );
    assert!(
        status.success(),
        "it was started again and the run finished: {err}"
    );
    let s = read_json(&summary);
    assert_eq!(s["tasks_done"], s["tasks_total"], "{s}");
    assert_eq!(s["restarts"].as_array().map(Vec::len), Some(1), "{s}");
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// Whether `pid` still runs (a zombie waiting for its reaper does not).
fn running(pid: i32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| {
            s.rsplit(')')
                .next()
                .and_then(|r| r.split_whitespace().next())
                != Some("Z")
        })
        .unwrap_or(false)
}

#[test]
fn killing_the_supervisor_takes_every_child_with_it() {
    let cell = TestCell::new("orphans");
    let mut cmd = cell.command("cellctl");
    cmd.args(["up", "--fresh", "--quiet"])
        .arg(&cell.cell_file)
        .stderr(Stdio::null());
    let up = Guarded::spawn("cellctl up", cmd);
    cell.wait_first_episode();
    let children = run_pids(&cell);
    assert!(children.len() >= 7, "{children:?}");
    up.signal(libc::SIGKILL);
    let orphans = wait_for(Duration::from_secs(20), || {
        let left: Vec<_> = children.iter().filter(|(_, p)| running(*p)).collect();
        left.is_empty().then_some(())
    });
    assert!(
        orphans.is_some(),
        "children outlived the supervisor: {:?}",
        children
            .iter()
            .filter(|(_, p)| running(*p))
            .collect::<Vec<_>>()
    );
    // What the killed processes left in shared memory goes with the next look.
    let _ = cell.cellctl(&["down", &cell.name]);
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
}
