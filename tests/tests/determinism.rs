//! Two lockstep runs with one seed, both `--fresh`, give the same sequence of
//! `sim/state` digests.

use cell_tests::*;
use std::process::Stdio;
use std::time::Duration;

fn run_once(test: &str, seed: &str) -> String {
    let cell = TestCell::new(test);
    let mut cmd = cell.command("cellctl");
    cmd.args([
        "up",
        "--fresh",
        "--quiet",
        "--episodes",
        "2",
        "--seed",
        seed,
    ])
    .arg(&cell.cell_file)
    .stderr(Stdio::piped());
    let mut up = Guarded::spawn("cellctl up", cmd);
    let status = up.wait(Duration::from_secs(300));
    assert!(status.success(), "cellctl up failed: {}", up.stderr_text());
    let digests =
        std::fs::read_to_string(cell.run_dir().join("sim-digests.log")).expect("digest log");
    assert!(digests.lines().count() > 50, "a real run has many ticks");
    digests
}

#[test]
fn same_seed_same_digest_sequence_other_seed_another() {
    let a = run_once("det-a", "11");
    let b = run_once("det-b", "11");
    if a != b {
        let first = a.lines().zip(b.lines()).position(|(x, y)| x != y);
        panic!("runs diverge at line {first:?} of {}", a.lines().count());
    }
    let c = run_once("det-c", "12");
    assert_ne!(a, c, "another seed gives another run");
}
