//! The social layer across real processes: each rule of the organization checked on
//! a recording of a running cell (robots, feeder, fixture, recorder), and the
//! redundancy of the contract net and the election under SIGKILL.

use cell_tests::*;
use serde_json::Value;
use std::process::Stdio;
use std::time::Duration;

/// Real-time cells need the machine's 2 cores: one of them at a time.
static ONE_CELL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_CELL.lock().unwrap_or_else(|p| p.into_inner())
}

const CFP: u64 = 1;
const PROPOSE: u64 = 2;
const ACCEPT: u64 = 4;
const REJECT: u64 = 5;
const CANCEL: u64 = 2;
const REQUEST_HELP: u64 = 8;
const EXCITE: u64 = 9;
const INHIBIT: u64 = 10;
const HOLD: u64 = 1;
const JAMMED: u64 = 6;
const INSERTED: u64 = 5;
const MISFIT: u64 = 1;
const OUT_OF_ORDER: u64 = 2;
const NOOP: u64 = 0;
const FIXTURE: u64 = 9;

fn u(v: &Value) -> u64 {
    v.as_u64().unwrap_or(u64::MAX)
}

fn sender(f: &Value) -> u64 {
    u(&f["header"]["sender"])
}

fn tick(f: &Value) -> u64 {
    u(&f["header"]["tick"])
}

/// The default cell in real time (100 Hz, where the recorder loses nothing) with
/// `edit` applied, run for `episodes`; returns the summary and the recording.
fn run(
    test: &str,
    episodes: &str,
    edit: impl FnOnce(&mut String),
) -> (Value, Vec<Recorded>, TestCell) {
    let cell = TestCell::with_cell(test, |t| {
        realtime_100hz(t);
        edit(t);
    });
    let s = cell.up_summary(&["--episodes", episodes]);
    let rec = read_recording(&cell.run_dir().join("record.mcap"));
    (s, rec, cell)
}

fn frames<'a>(rec: &'a [Recorded], topic: &'a str) -> impl Iterator<Item = &'a Value> + 'a {
    rec.iter()
        .filter(move |r| r.topic == topic)
        .map(|r| &r.frame)
}

#[test]
fn the_rules_of_the_organization_hold_in_a_run_of_the_default_cell() {
    let _one = one_at_a_time();
    let (s, rec, cell) = run("social", "3", |_| {});
    assert_eq!(s["tasks_done"], s["tasks_total"], "{s}");
    assert_eq!(recorder_lost(&cell), 0, "the recording is whole");
    let collab: Vec<&Value> = frames(&rec, "collab").collect();

    // Only the leader calls for proposals; robot 3 (follower, helper, opponent:
    // none may initiate) answers but never calls.
    let callers: std::collections::BTreeSet<u64> = collab
        .iter()
        .filter(|f| u(&f["kind"]) == CFP)
        .map(|f| sender(f))
        .collect();
    assert_eq!(
        callers.into_iter().collect::<Vec<_>>(),
        vec![1],
        "only the leader calls"
    );
    assert!(
        collab
            .iter()
            .any(|f| sender(f) == 3 && u(&f["kind"]) == PROPOSE),
        "robot 3 bids"
    );
    for f in collab.iter().filter(|f| sender(f) == 3) {
        assert!(
            ![CFP, REQUEST_HELP, EXCITE, INHIBIT, 11, 12].contains(&u(&f["kind"])),
            "robot 3 may not initiate, yet sent {f}"
        );
    }

    // Each two-robot insertion is held by the robot the fixture accepted after
    // its request for help, and inserted by another.
    let states: Vec<&Value> = frames(&rec, "sim/state").collect();
    let requests: Vec<&&Value> = collab
        .iter()
        .filter(|f| {
            sender(f) == FIXTURE && u(&f["kind"]) == REQUEST_HELP && u(&f["payload"][0]) == HOLD
        })
        .collect();
    assert!(!requests.is_empty(), "the fixture asked for holders");
    let feedback: Vec<&Value> = frames(&rec, "actuator/feedback").collect();
    let mut held = 0;
    for f in feedback.iter().filter(|f| u(&f["outcome"]) == INSERTED) {
        // The state the inserting robot acted on shows who held.
        let Some(before) = states.iter().find(|s| tick(s) == tick(f)) else {
            continue;
        };
        let (ep, part, inserter) = (u(&before["episode"]), u(&f["other"]), u(&f["robot"]));
        if u(&before["tasks"][part as usize]["needs_hold"]) != 1 {
            continue;
        }
        let task = ep << 8 | part;
        let accepted: Vec<u64> = collab
            .iter()
            .filter(|c| sender(c) == FIXTURE && u(&c["kind"]) == ACCEPT && u(&c["task"]) == task)
            .map(|c| u(&c["to"]))
            .collect();
        let holder = *accepted
            .last()
            .unwrap_or_else(|| panic!("no holder accepted for task {task}"));
        assert!(
            collab.iter().any(|c| sender(c) == holder
                && u(&c["kind"]) == PROPOSE
                && u(&c["task"]) == task
                && u(&c["to"]) == FIXTURE),
            "the holder {holder} answered the request for task {task}"
        );
        let holders: Vec<u64> = before["robots"]
            .as_array()
            .expect("robots")
            .iter()
            .filter(|r| u(&r["holds_fixture"]) == 1)
            .map(|r| u(&r["id"]))
            .collect();
        assert!(
            holders.contains(&holder),
            "robot {holder} held task {task}: {holders:?}"
        );
        assert_ne!(inserter, holder, "another robot inserted task {task}");
        held += 1;
    }
    assert_eq!(held, 3, "one two-robot insertion an episode");

    // A jam ends after the fixture's advice is accepted: for every misfit, the
    // fixture advised the carrier, which accepted, and the part went in after.
    let mut jams = 0;
    for j in feedback
        .iter()
        .filter(|f| u(&f["outcome"]) == JAMMED && u(&f["detail"]) == MISFIT)
    {
        let (robot, part, t) = (u(&j["robot"]), u(&j["holding"]), tick(j));
        let Some(ep) = states
            .iter()
            .find(|s| tick(s) >= t)
            .map(|s| u(&s["episode"]))
        else {
            continue;
        };
        let task = ep << 8 | part;
        let advice = collab
            .iter()
            .find(|f| {
                sender(f) == FIXTURE
                    && u(&f["kind"]) == REQUEST_HELP
                    && u(&f["to"]) == robot
                    && u(&f["task"]) == task
                    && tick(f) >= t
            })
            .unwrap_or_else(|| {
                panic!("no advice for robot {robot}'s jam of task {task} at tick {t}")
            });
        let accept = collab
            .iter()
            .find(|f| {
                sender(f) == robot
                    && u(&f["kind"]) == ACCEPT
                    && u(&f["to"]) == FIXTURE
                    && u(&f["task"]) == task
                    && tick(f) >= tick(advice)
            })
            .unwrap_or_else(|| panic!("robot {robot} did not accept the advice for task {task}"));
        assert!(
            feedback.iter().any(|f| u(&f["robot"]) == robot
                && u(&f["outcome"]) == INSERTED
                && u(&f["other"]) == part
                && tick(f) >= tick(accept)),
            "task {task} went in after the advice was accepted"
        );
        jams += 1;
    }
    assert!(jams >= 1, "misaligned and tight parts jammed at least once");

    // Inhibition stops the carrier of a later part near the fixture: in the
    // ticks after an inhibition (and before any excitation) it does nothing, and
    // no robot ever tried to insert out of order.
    let cmds: Vec<&Value> = frames(&rec, "actuator/cmd").collect();
    let mut stopped = 0;
    for i in collab
        .iter()
        .filter(|f| sender(f) == FIXTURE && u(&f["kind"]) == INHIBIT)
    {
        let (robot, t) = (u(&i["to"]), tick(i));
        let excited = collab.iter().any(|f| {
            u(&f["kind"]) == EXCITE && u(&f["to"]) == robot && (t..t + 6).contains(&tick(f))
        });
        if excited {
            continue;
        }
        let after: Vec<u64> = cmds
            .iter()
            .filter(|c| sender(c) == robot && (t + 3..=t + 5).contains(&tick(c)))
            .map(|c| u(&c["kind"]))
            .collect();
        assert!(
            after.iter().all(|&k| k == NOOP),
            "robot {robot} inhibited at tick {t} went on: {after:?}"
        );
        stopped += !after.is_empty() as u32;
    }
    assert!(stopped >= 1, "a carrier was inhibited and stopped");
    assert!(
        !feedback
            .iter()
            .any(|f| u(&f["outcome"]) == JAMMED && u(&f["detail"]) == OUT_OF_ORDER),
        "no insertion out of order"
    );
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn an_out_of_range_helper_does_not_act_on_a_help_request_and_counts_the_drop() {
    let _one = one_at_a_time();
    // Robot 3 is only a helper, and helpers listen 3 cells far: it is far from
    // the fixture.
    let (s, rec, _cell) = run("range", "2", |t| {
        *t = t.replace(
            "roles = [\"follower\", \"helper\", \"opponent\"]",
            "roles = [\"helper\"]",
        );
        t.push_str("\n[social.rules.helper]\ninitiate = false\nsend = [\"propose\", \"refuse\", \"accept\", \"inform_done\", \"failure\", \"heartbeat\"]\nto = [\"broadcast\", \"one\"]\nrange = 3\n");
    });
    assert_eq!(s["tasks_done"], s["tasks_total"], "{s}");
    let collab: Vec<&Value> = frames(&rec, "collab").collect();
    assert!(
        collab
            .iter()
            .any(|f| sender(f) == FIXTURE && u(&f["kind"]) == REQUEST_HELP),
        "help was asked for"
    );
    assert!(
        !collab
            .iter()
            .any(|f| sender(f) == 3 && u(&f["to"]) == FIXTURE),
        "robot 3 never answered the fixture"
    );
    for st in frames(&rec, "sim/state") {
        let r3 = st["robots"]
            .as_array()
            .and_then(|rs| rs.iter().find(|r| u(&r["id"]) == 3))
            .expect("robot 3 in the state");
        assert_eq!(u(&r3["holds_fixture"]), 0, "robot 3 never held");
    }
    let last = frames(&rec, "agent/social")
        .filter(|f| sender(f) == 3)
        .last()
        .expect("robot 3's social state");
    let out_of_range = u(&last["dropped"][4]);
    assert!(out_of_range > 0, "robot 3 counted what it dropped: {last}");
}

/// Starts `cellctl up` in the background for one episode (real time, 50 Hz).
fn start(cell: &TestCell) -> Guarded {
    cell.spawn_up(&["--episodes", "1"])
}

/// The latest `sim/state` of the running cell, by `cellctl echo`.
fn latest_state(cell: &TestCell) -> Option<Value> {
    let service = format!("cell/{}/sim/state", cell.name);
    let (code, out, _) = cell.cellctl(&[
        "echo",
        &service,
        "--cell",
        &cell.name,
        "--count",
        "1",
        "--timeout",
        "2s",
    ]);
    (code == 0)
        .then(|| serde_json::from_str(out.lines().next()?).ok())
        .flatten()
}

fn pid_of(cell: &TestCell, name: &str) -> i32 {
    run_pids(cell)
        .into_iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("{name} in the pid list"))
        .1
}

/// Real time, and a killed agent stays down (the others must do its work).
fn realtime(test: &str) -> TestCell {
    TestCell::with_cell(test, |t| {
        *t = t
            .replace("mode = \"lockstep\"", "mode = \"realtime\"")
            .replace("restart = \"on-failure\"", "restart = \"never\"");
    })
}

#[test]
fn a_killed_task_winners_task_is_done_by_another() {
    let _one = one_at_a_time();
    let cell = realtime("winner");
    let mut up = start(&cell);
    // Wait until a robot other than the leader carries a part, then kill it.
    let (victim, part) = wait_for(Duration::from_secs(90), || {
        let s = latest_state(&cell)?;
        s["tasks"]
            .as_array()?
            .iter()
            .take(u(&s["task_count"]) as usize)
            .find_map(|t| {
                (u(&t["status"]) == 1 && u(&t["by"]) != 1).then(|| (u(&t["by"]), u(&t["part"])))
            })
    })
    .expect("a follower carries a part");
    let pid = pid_of(&cell, &format!("robot-{victim}"));
    // SAFETY: a child of the cellctl up this test started.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let status = up.wait(Duration::from_secs(240));
    assert!(
        !status.success(),
        "a run that lost an agent does not exit 0"
    );
    let s = read_json(&cell.summary_path());
    assert_eq!(
        s["tasks_done"], s["tasks_total"],
        "every task done all the same: {s}"
    );
    let rec = read_recording(&cell.run_dir().join("record.mcap"));
    let last = frames(&rec, "sim/state").last().expect("states");
    let t = &last["tasks"][part as usize];
    assert_eq!(u(&t["status"]), 2, "part {part} is in");
    assert_ne!(u(&t["by"]), victim, "another robot inserted part {part}");
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn a_holder_whose_carrier_is_killed_lets_go_and_the_part_still_goes_in() {
    let _one = one_at_a_time();
    // The carrier is stopped first, so the hold surely begins before it dies;
    // silence alone must not end it (no heartbeat deadline, no health check).
    let cell = TestCell::with_cell("holder", |t| {
        *t = t
            .replace("mode = \"lockstep\"", "mode = \"realtime\"")
            .replace("restart = \"on-failure\"", "restart = \"never\"")
            .replace(
                "heartbeat_deadline_ms = 3000",
                "heartbeat_deadline_ms = 600000",
            )
            .replace("health_timeout_ms = 10000", "health_timeout_ms = 600000");
        assert!(t.contains("deadline_ms = 600000") && t.contains("timeout_ms = 600000"));
    });
    let mut up = start(&cell);
    let carried_needing_hold = |s: &Value| {
        s["tasks"]
            .as_array()?
            .iter()
            .take(u(&s["task_count"]) as usize)
            .find_map(|t| {
                (u(&t["status"]) == 1 && u(&t["needs_hold"]) == 1)
                    .then(|| (u(&t["by"]), u(&t["part"])))
            })
    };
    let (carrier, part) = wait_for(Duration::from_secs(90), || {
        carried_needing_hold(&latest_state(&cell)?)
    })
    .expect("a robot carries a part that needs a holder");
    let pid = pid_of(&cell, &format!("robot-{carrier}"));
    // SAFETY: a child of the cellctl up this test started.
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    let holder = wait_for(Duration::from_secs(120), || {
        let s = latest_state(&cell)?;
        s["robots"]
            .as_array()?
            .iter()
            .take(u(&s["robot_count"]) as usize)
            .find(|r| u(&r["holds_fixture"]) == 1 && u(&r["id"]) != carrier)
            .map(|r| u(&r["id"]))
    });
    // SAFETY: as above; SIGKILL ends a stopped process too.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let holder = holder.expect("another robot holds for the stopped carrier's part");
    let status = up.wait(Duration::from_secs(240));
    assert!(
        !status.success(),
        "a run that lost an agent does not exit 0"
    );
    let s = read_json(&cell.summary_path());
    assert_eq!(s["tasks_done"], s["tasks_total"], "every task done: {s}");
    let rec = read_recording(&cell.run_dir().join("record.mcap"));
    let task = part; // one episode: task id = part
    assert!(
        frames(&rec, "collab").any(|f| sender(f) == FIXTURE
            && u(&f["kind"]) == REJECT
            && u(&f["to"]) == holder
            && u(&f["task"]) == task
            && u(&f["payload"][0]) == CANCEL),
        "the fixture called robot {holder}'s hold off"
    );
    let last = frames(&rec, "sim/state").last().expect("states");
    let t = &last["tasks"][part as usize];
    assert_eq!(u(&t["status"]), 2, "part {part} is in");
    assert_ne!(u(&t["by"]), carrier, "another robot inserted part {part}");
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn a_killed_leader_is_replaced_and_the_run_still_finishes() {
    let _one = one_at_a_time();
    let cell = realtime("leader");
    let mut up = start(&cell);
    wait_for(Duration::from_secs(90), || {
        let s = latest_state(&cell)?;
        (u(&s["phase"]) == 1 && u(&s["episode_tick"]) > 20).then_some(())
    })
    .expect("the episode runs");
    let pid = pid_of(&cell, "robot-1");
    // SAFETY: a child of the cellctl up this test started.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let status = up.wait(Duration::from_secs(240));
    assert!(
        !status.success(),
        "a run that lost an agent does not exit 0"
    );
    let s = read_json(&cell.summary_path());
    assert_eq!(s["tasks_done"], s["tasks_total"], "the run finished: {s}");
    let rec = read_recording(&cell.run_dir().join("record.mcap"));
    assert!(
        frames(&rec, "collab").any(|f| sender(f) == 2 && u(&f["kind"]) == CFP),
        "robot 2 (leader-capable) took over and announced tasks"
    );
    let social = frames(&rec, "agent/social")
        .filter(|f| sender(f) == 3)
        .last()
        .expect("robot 3's state");
    assert_eq!(u(&social["leader"]), 2, "robot 3 follows the new leader");
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn malformed_and_foreign_collaboration_frames_are_dropped_and_counted() {
    let _one = one_at_a_time();
    let cell = TestCell::with_cell("garbage", realtime_100hz);
    let mut up = start(&cell);
    wait_for(Duration::from_secs(90), || {
        let s = latest_state(&cell)?;
        (u(&s["phase"]) == 1).then_some(())
    })
    .expect("the episode runs");
    let mut g = cell.command("collab-garbage");
    g.arg(&cell.cell_file).arg("20").stderr(Stdio::piped());
    let mut garbage = Guarded::spawn("collab-garbage", g);
    assert!(
        garbage.wait(Duration::from_secs(60)).success(),
        "{}",
        garbage.stderr_text()
    );
    assert!(
        up.wait(Duration::from_secs(240)).success(),
        "{}",
        up.stderr_text()
    );
    let s = read_json(&cell.summary_path());
    assert_eq!(s["tasks_done"], s["tasks_total"], "the cell went on: {s}");
    let rec = read_recording(&cell.run_dir().join("record.mcap"));
    for agent in [2, 3, 9] {
        let last = frames(&rec, "agent/social")
            .filter(|f| sender(f) == agent)
            .last()
            .expect("a social state");
        let d = &last["dropped"];
        assert!(
            u(&d[0]) > 0 && u(&d[1]) > 0 && u(&d[2]) > 0,
            "agent {agent} counted malformed, other-version and unknown-sender frames: {d}"
        );
    }
}
