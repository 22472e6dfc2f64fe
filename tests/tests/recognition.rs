//! A robot's AFS network in a running cell: a re-shown structure is recognized as
//! the class it created, a clearly different one is new, and the network survives
//! a restart of the cell.

use cell_shared::config::SequenceStep;
use cell_shared::frames::VisionAgentHeader;
use cell_shared::ipc::{self, SliceInlet};
use cell_shared::services::CellServices;
use cell_tests::*;
use std::process::Stdio;
use std::time::Duration;

/// Runs `cellctl up` and collects the `vision/agent` frames while it runs (a
/// publisher's samples go with it when it ends).
fn run_up(
    cell: &TestCell,
    episodes: &str,
    fresh: bool,
    inlet: &SliceInlet<VisionAgentHeader>,
) -> Vec<VisionAgentHeader> {
    let mut cmd = cell.command("cellctl");
    cmd.args(["up", "--quiet", "--episodes", episodes]);
    if fresh {
        cmd.arg("--fresh");
    }
    cmd.arg(&cell.cell_file).stderr(Stdio::piped());
    let mut up = Guarded::spawn("cellctl up", cmd);
    let mut seen = Vec::new();
    let deadline = std::time::Instant::now() + Duration::from_secs(300);
    let status = loop {
        while let Ok(Some(s)) = inlet.receive() {
            assert_eq!(s.payload().len(), 32 * 32, "the shadowed map rides along");
            seen.push(*s.user_header());
        }
        if let Some(status) = up.child.try_wait().expect("try_wait") {
            break status;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "cellctl up did not end in time"
        );
        // The next frame wakes us (or the check for the end, now and then).
        let _ = inlet.listener.timed_wait(|_| {}, Duration::from_millis(50));
    };
    assert!(status.success(), "cellctl up failed: {}", up.stderr_text());
    seen
}

#[test]
fn robot_recognizes_a_reshown_structure_and_a_new_one_and_keeps_its_network() {
    // One robot; episodes: family 0's base, an unrelated structure, the base again.
    let cell = TestCell::one_robot("recog", |c| {
        c.scenario.families = 1;
        c.scenario.sequence = vec![SequenceStep::Base];
        c.scenario.unrelated = 1;
    });
    let config = cell.config();
    let iox = ipc::iox_config_with_prefix(Some(&cell.prefix)).expect("config");
    let node = ipc::create_node(&iox, &cell.name, "test-observer").expect("node");
    let services = CellServices::new(&config);
    let inlet: SliceInlet<VisionAgentHeader> = SliceInlet::open(&node, &services).expect("inlet");

    let seen = run_up(&cell, "3", true, &inlet);
    let summary: Vec<(u64, i32, u8)> = seen
        .iter()
        .map(|h| (h.map_seq, h.class, h.new_class))
        .collect();
    assert_eq!(seen.len(), 3, "one vision/agent frame per map: {summary:?}");
    assert_eq!(
        (seen[0].class, seen[0].new_class),
        (0, 1),
        "the first structure makes class 0: {summary:?}"
    );
    assert_eq!(
        (seen[1].class, seen[1].new_class),
        (1, 1),
        "an unrelated structure is new: {summary:?}"
    );
    assert_eq!(
        (seen[2].class, seen[2].new_class),
        (0, 0),
        "the base re-shown is class 0: {summary:?}"
    );
    assert!(
        seen[2].similarity > 0.99,
        "the same map again: T = 1, got {}",
        seen[2].similarity
    );
    assert!(
        seen[1].similarity < 0.5,
        "unrelated: T {}",
        seen[1].similarity
    );

    // Again without --fresh: the robot starts from its saved network.
    let again = run_up(&cell, "1", false, &inlet);
    assert_eq!(again.len(), 1);
    assert_eq!(
        (again[0].class, again[0].new_class),
        (0, 0),
        "the network survived the restart"
    );
    drop((inlet, node));
    cell.assert_nothing_left();
}
