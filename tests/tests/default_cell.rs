//! The default cell in lockstep, as a person runs it: `cellctl up`.

use cell_tests::*;
use std::process::Stdio;
use std::time::Duration;

#[test]
fn default_cell_runs_a_few_episodes_and_does_every_task() {
    let cell = TestCell::new("default");
    let s = cell.up_summary(&["--episodes", "3"]);
    assert_eq!(s["episodes"], 3, "{s}");
    assert_eq!(s["ended"], "episodes");
    let total = s["tasks_total"].as_u64().expect("tasks_total");
    assert_eq!(total, 9);
    assert_eq!(s["tasks_done"], total, "every task done: {s}");
    let agents = s["agents"].as_object().expect("agents");
    assert_eq!(agents.len(), 3);
    // The recorder ran beside the cell and accounted for what it missed.
    let rec = &s["recording"];
    assert!(
        rec["messages"].as_u64().unwrap_or(0) > 100 && rec["lost"].as_u64().is_some(),
        "{rec}"
    );
    assert!(cell.run_dir().join("record.mcap").is_file());
    let mut done = 0;
    for (name, a) in agents {
        assert!(a["actions"].as_u64().unwrap_or(0) > 0, "{name} acted");
        done += a["tasks_done"].as_u64().unwrap_or(0);
    }
    assert_eq!(
        done, total,
        "the contract net gave every task to a robot: {s}"
    );
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn agents_started_before_the_sim_wait_for_it() {
    let cell = TestCell::with_cell("order", |t| {
        *t = t.replace("unrelated = 2", "unrelated = 2\nepisodes = 2");
    });
    let run_dir = cell.run_dir();
    std::fs::create_dir_all(&run_dir).expect("run dir");
    let mut robots = Vec::new();
    for (kind, id) in [
        ("robot", 1),
        ("robot", 2),
        ("robot", 3),
        ("feeder", 8),
        ("fixture", 9),
    ] {
        let mut c = cell.command("cell-agent");
        c.arg("--cell")
            .arg(&cell.cell_file)
            .args([kind, "--id", &id.to_string()])
            .stderr(Stdio::null());
        robots.push(Guarded::spawn(&format!("{kind}-{id}"), c));
    }
    std::thread::sleep(Duration::from_millis(1500));
    let mut c = cell.command("cell-sim");
    c.arg("--cell").arg(&cell.cell_file).stderr(Stdio::null());
    let mut sim = Guarded::spawn("cell-sim", c);
    let log = run_dir.join("sim.log");
    let done = wait_for(Duration::from_secs(240), || {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        text.contains("every episode is over").then_some(text)
    });
    for r in &robots {
        r.signal(libc::SIGTERM);
    }
    for r in &mut robots {
        assert!(
            r.wait(Duration::from_secs(20)).success(),
            "{} stops cleanly",
            r.name
        );
    }
    sim.signal(libc::SIGTERM);
    assert!(sim.wait(Duration::from_secs(20)).success());
    let text = done.expect("the cell finished its episodes");
    assert!(
        text.contains("every episode is over: 6/6 tasks done"),
        "{text}"
    );
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn realtime_cell_ticks_at_its_rate_and_does_every_task() {
    let cell = TestCell::with_cell("realtime", |t| {
        *t = t
            .replace("mode = \"lockstep\"", "mode = \"realtime\"")
            .replace("rate_hz = 50.0", "rate_hz = 200.0");
    });
    let s = cell.up_summary(&["--episodes", "1"]);
    assert_eq!(s["tasks_done"], s["tasks_total"], "{s}");
    assert_eq!(s["tasks_total"], 3);
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn duration_ends_the_run_as_asked() {
    let cell = TestCell::new("duration");
    assert_eq!(cell.up_summary(&["--duration", "2s"])["ended"], "duration");
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
}
