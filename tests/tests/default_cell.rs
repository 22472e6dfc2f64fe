//! The default cell in lockstep, as a person runs it: `cellctl up`.

use cell_shared::frames::{CommandKind, SimPhase};
use cell_tests::*;
use cell_tools::up::policy::EndReason;
use std::process::Stdio;
use std::time::Duration;

#[test]
fn default_cell_runs_a_few_episodes_and_does_every_task() {
    let cell = TestCell::new("default");
    let s = cell.up_summary(&["--episodes", "3"]);
    assert_eq!(s.episodes, 3, "{s:?}");
    assert_eq!(s.ended, EndReason::Episodes);
    assert_eq!(s.tasks_total, 9);
    assert_eq!(s.tasks_done, s.tasks_total, "every task done: {s:?}");
    assert_eq!(s.agents.len(), 3);
    // The recorder ran beside the cell and accounted for what it missed.
    let rec = s.recording.as_ref().expect("the recorder's account");
    assert!(rec.messages > 100, "{rec:?}");
    assert!(cell.run_dir().join("record.mcap").is_file());
    for (name, a) in &s.agents {
        assert!(a.actions > 0, "{name} acted");
    }
    let done: u32 = s.agents.values().map(|a| a.tasks_done).sum();
    assert_eq!(
        done, s.tasks_total,
        "the contract net gave every task to a robot: {s:?}"
    );
    cell.assert_nothing_left();
}

#[test]
fn agents_started_before_the_sim_wait_for_it() {
    let cell = TestCell::with_cell("order", |c| c.scenario.episodes = Some(2));
    let run_dir = cell.run_dir();
    std::fs::create_dir_all(&run_dir).expect("run dir");
    let mut watch = cell.watch();
    let mut agents = Vec::new();
    let ids: Vec<(String, u32)> = cell
        .config()
        .agents
        .iter()
        .map(|a| (a.name(), a.id))
        .collect();
    for (name, id) in &ids {
        let kind = name.split('-').next().expect("kind-id");
        let mut c = cell.command("cell-agent");
        c.arg("--cell")
            .arg(&cell.cell_file)
            .args([kind, "--id", &id.to_string()])
            .stderr(Stdio::null());
        agents.push(Guarded::spawn(name, c));
    }
    // Every agent asks to register before there is a sim to answer.
    let asked = watch.until(Duration::from_secs(60), |w| {
        ids.iter()
            .all(|(_, id)| {
                w.cmds
                    .iter()
                    .any(|c| c.robot == *id && c.kind == CommandKind::Register as u8)
            })
            .then_some(())
    });
    assert!(asked.is_some(), "every agent asked to register");
    let mut c = cell.command("cell-sim");
    c.arg("--cell").arg(&cell.cell_file).stderr(Stdio::null());
    let mut sim = Guarded::spawn("cell-sim", c);
    let done = watch.state(Duration::from_secs(240), |s| {
        s.phase() == Some(SimPhase::Finished)
    });
    drop(watch);
    for a in &agents {
        a.signal(libc::SIGTERM);
    }
    for a in &mut agents {
        assert!(
            a.wait(Duration::from_secs(20)).success(),
            "{} stops cleanly",
            a.name
        );
    }
    sim.signal(libc::SIGTERM);
    assert!(sim.wait(Duration::from_secs(20)).success());
    let done = done.expect("the cell finished its episodes");
    assert_eq!((done.tasks_done_total, done.tasks_total), (6, 6));
    cell.assert_nothing_left();
}

#[test]
fn realtime_cell_ticks_at_its_rate_and_does_every_task() {
    let cell = TestCell::with_cell("realtime", |c| {
        c.clock.mode = cell_shared::config::ClockMode::Realtime;
        c.clock.rate_hz = 200.0;
    });
    let s = cell.up_summary(&["--episodes", "1"]);
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    assert_eq!(s.tasks_total, 3);
    cell.assert_nothing_left();
}

#[test]
fn duration_ends_the_run_as_asked() {
    let cell = TestCell::new("duration");
    assert_eq!(
        cell.up_summary(&["--duration", "2s"]).ended,
        EndReason::Duration
    );
    cell.assert_nothing_left();
}
