//! The cell and the recorder survive faulty processes beside them: garbage and
//! out-of-range commands, garbage and a flood on `collab`, a subscriber that falls
//! behind. Nothing is lost but what the faulty processes sent. (An agent that
//! crashes mid-task and one that hangs are real agents killed with SIGKILL and
//! stopped with SIGSTOP: `kill_agent.rs`, `social.rs`.)

use cell_tests::*;
use std::process::Stdio;
use std::time::Duration;

/// The flooder's sender id (`collab-flood`).
const FLOOD_SENDER: &str = "4343";

#[test]
fn the_cell_and_the_recorder_survive_faulty_neighbours() {
    let cell = TestCell::with_cell("faults", realtime_100hz);
    let summary = cell.summary_path();
    let mut up = cell.spawn_up(&["--episodes", "3"]);
    cell.wait_first_episode();
    let file = cell.cell_file.display().to_string();
    let mut faults: Vec<Guarded> = [
        ("cmd-garbage", vec![file.clone(), "20".into()]),
        ("collab-garbage", vec![file.clone(), "20".into()]),
        (
            "collab-flood",
            vec![file.clone(), "2000".into(), "2".into()],
        ),
        (
            "slow-subscriber",
            vec![file.clone(), "500".into(), "3".into()],
        ),
    ]
    .into_iter()
    .map(|(bin, args)| {
        let mut c = cell.command(bin);
        c.args(&args).stderr(Stdio::piped());
        Guarded::spawn(bin, c)
    })
    .collect();
    for f in &mut faults {
        let status = f.wait(Duration::from_secs(60));
        let name = f.name.clone();
        assert!(status.success(), "{name}: {}", f.stderr_text());
    }
    assert!(
        up.wait(Duration::from_secs(240)).success(),
        "{}",
        up.stderr_text()
    );
    let s = read_json(&summary);
    assert_eq!(s["tasks_done"], s["tasks_total"], "the cell went on: {s}");
    assert!(s["deaths"].as_array().is_some_and(Vec::is_empty), "{s}");
    // Every publisher but the flooder was recorded whole.
    let record = read_json(&cell.run_dir().join("record.json"));
    for (service, pubs) in record["gaps"]["by_service"].as_object().expect("gaps") {
        for (sender, c) in pubs.as_object().expect("publishers") {
            if sender != FLOOD_SENDER {
                assert_eq!(c["lost"], 0, "{service} from {sender}: {c}");
            }
        }
    }
    let rec = read_recording(&cell.run_dir().join("record.mcap"));
    let last = rec
        .iter()
        .rfind(|r| r.topic == "sim/state")
        .expect("states");
    assert!(
        last.frame["frames_ignored"].as_u64().unwrap_or(0) >= 40,
        "the sim counted the garbage commands it ignored: {}",
        last.frame["frames_ignored"]
    );
    let robot2 = rec
        .iter()
        .rfind(|r| r.topic == "agent/social" && r.frame["header"]["sender"] == 2)
        .expect("robot 2's social state");
    assert!(
        robot2.frame["dropped"][2].as_u64().unwrap_or(0) >= 2000,
        "robot 2 dropped the flood as from an unknown sender: {}",
        robot2.frame["dropped"]
    );
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
}
