//! The cell and the recorder survive faulty processes beside them: garbage and
//! out-of-range commands, garbage and a flood on `collab`, a subscriber that falls
//! behind. Nothing is lost but what the faulty processes sent. (An agent that
//! crashes mid-task and one that hangs are real agents killed with SIGKILL and
//! stopped with SIGSTOP: `kill_agent.rs`, `social.rs`.)

use cell_shared::frames::{DropReason, SimState, SocialState};
use cell_tests::*;
use std::process::Stdio;
use std::time::Duration;

/// The flooder's sender id (`collab-flood`).
const FLOOD_SENDER: u32 = 4343;

#[test]
fn the_cell_and_the_recorder_survive_faulty_neighbours() {
    let cell = TestCell::with_cell("faults", realtime_100hz);
    let mut watch = cell.watch();
    let mut up = cell.spawn_up(&["--episodes", "3"]);
    watch.first_episode();
    drop(watch);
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
    up.wait_ok(Duration::from_secs(240));
    let s = cell.summary();
    assert_eq!(s.tasks_done, s.tasks_total, "the cell went on: {s:?}");
    assert!(s.deaths.is_empty(), "{s:?}");
    // Every publisher but the flooder was recorded whole.
    let record = cell.record_summary();
    for (service, pubs) in &record.gaps.by_service {
        for (sender, c) in pubs {
            if *sender != FLOOD_SENDER {
                assert_eq!(c.lost, 0, "{service} from {sender}: {c:?}");
            }
        }
    }
    let rec = cell.recording();
    let last = frames::<SimState>(&rec, "sim/state").pop().expect("states");
    assert!(
        last.frames_ignored >= 40,
        "the sim counted the garbage commands it ignored: {}",
        last.frames_ignored
    );
    let robot2 = frames::<SocialState>(&rec, "agent/social")
        .into_iter()
        .rfind(|f| f.header.sender == 2)
        .expect("robot 2's social state");
    assert!(
        robot2.dropped[DropReason::UnknownSender as usize] >= 2000,
        "robot 2 dropped the flood as from an unknown sender: {:?}",
        robot2.dropped
    );
    cell.assert_nothing_left();
}
