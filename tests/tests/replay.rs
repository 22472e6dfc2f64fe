//! `cellctl replay`: a recording published into a fresh cell reaches an
//! event-driven subscriber there, every sample of it, in order.

use cell_shared::frames::SimState;
use cell_shared::ipc::{self, Inlet};
use cell_shared::services::CellServices;
use cell_tests::*;
use std::process::Stdio;
use std::time::{Duration, Instant};

#[test]
fn replay_into_a_fresh_cell_delivers_every_sample() {
    // A short real-time run, recorded by the recorder `cellctl up` starts.
    let source = TestCell::with_cell("replay-src", realtime_100hz);
    let s = source.up_summary(&["--episodes", "1"]);
    assert_eq!(s.recording.as_ref().map(|r| r.lost), Some(0), "{s:?}");
    let recording = source.run_dir().join("record.mcap");
    let bytes = std::fs::read(&recording).expect("the recording");
    let recorded: Vec<u64> = mcap::MessageStream::new(&bytes)
        .expect("MCAP")
        .map(|m| m.expect("a message"))
        .filter(|m| m.channel.topic.ends_with("/sim/state"))
        .map(|m| {
            serde_json::from_slice::<serde_json::Value>(&m.data).expect("JSON")["header"]["seq"]
                .as_u64()
                .expect("seq")
        })
        .collect();
    assert!(recorded.len() > 50);

    // The fresh cell: this test is its only subscriber, woken by the events.
    let target = TestCell::new("replay-dst");
    let config = target.config();
    let iox = ipc::iox_config_with_prefix(Some(&target.prefix)).expect("config");
    let node = ipc::create_node(&iox, &target.name, "test-subscriber").expect("node");
    let services = CellServices::new(&config);
    let inlet: Inlet<SimState> = Inlet::open(&node, &services).expect("inlet");
    let mut cmd = target.command("cellctl");
    cmd.arg("replay")
        .arg(&recording)
        .arg("--cell-file")
        .arg(&target.cell_file)
        .args(["--speed", "4", "--channels", "sim/state"])
        .stderr(Stdio::piped());
    let mut replay = Guarded::spawn("cellctl replay", cmd);
    let mut got: Vec<u64> = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let _ = inlet
            .listener
            .timed_wait(|_| {}, Duration::from_millis(100));
        while let Ok(Some(s)) = inlet.receive() {
            got.push(s.header.seq);
        }
        if got.len() >= recorded.len() {
            break;
        }
        if let Ok(Some(status)) = replay.child.try_wait() {
            // Drain what is left, then stop.
            let _ = inlet
                .listener
                .timed_wait(|_| {}, Duration::from_millis(200));
            while let Ok(Some(s)) = inlet.receive() {
                got.push(s.header.seq);
            }
            assert!(status.success(), "replay failed: {}", replay.stderr_text());
            break;
        }
        assert!(Instant::now() < deadline, "replay did not finish");
    }
    assert!(
        replay.wait(Duration::from_secs(30)).success(),
        "replay failed: {}",
        replay.stderr_text()
    );
    assert_eq!(got, recorded, "every recorded sample, in order");
    drop((inlet, node));
    target.assert_nothing_left();
}
