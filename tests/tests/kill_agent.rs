//! An agent killed with SIGKILL: `cellctl up` reports it, the cell goes on, and
//! after `cellctl down` nothing of the cell is left in shared memory.

use cell_tests::*;
use std::process::Stdio;
use std::time::Duration;

#[test]
fn killed_agent_is_reported_and_leaves_no_stale_shared_memory() {
    let cell = TestCell::new("kill");
    let summary = cell.dir.join("summary.json");
    let mut cmd = cell.command("cellctl");
    cmd.args(["up", "--fresh", "--quiet", "--summary"])
        .arg(&summary)
        .arg(&cell.cell_file)
        .stderr(Stdio::piped());
    let mut up = Guarded::spawn("cellctl up", cmd);
    let sim_log = cell.run_dir().join("sim.log");
    wait_for(Duration::from_secs(60), || {
        std::fs::read_to_string(&sim_log)
            .ok()
            .filter(|t| t.contains("episode 0:"))
    })
    .expect("the cell starts its first episode");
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
    // The others go on: the sim drops the dead robot from the tick.
    let dropped = wait_for(Duration::from_secs(30), || {
        std::fs::read_to_string(&sim_log)
            .ok()
            .filter(|t| t.contains("robot-2 is gone"))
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
    assert!(
        dropped.is_some(),
        "the sim stops waiting for the dead robot"
    );
    assert!(
        !status.success(),
        "a run that lost an agent does not exit 0"
    );
    let s = read_json(&summary);
    assert_eq!(s["deaths"].as_array().map(Vec::len), Some(1), "{s}");
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(
        left.is_empty(),
        "stale shared memory after shutdown: {left:?}"
    );
}
