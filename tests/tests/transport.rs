//! `cellctl bench transport`, small: every wait it compares gives a latency, and
//! the processes it starts leave nothing behind.

use cell_tests::*;
use std::time::Duration;

#[test]
fn the_transport_bench_times_every_wait_and_leaves_nothing_behind() {
    let cell = TestCell::new("transport");
    let json = cell.dir.join("transport.json");
    let mut cmd = cell.command("cellctl");
    cmd.args([
        "bench",
        "transport",
        "--sizes",
        "64,65536",
        "--reps",
        "1",
        "--samples",
        "40",
        "--placements",
        "free,same",
        "--idle-seconds",
        "0",
        "--json",
    ])
    .arg(&json)
    .stdout(std::process::Stdio::null())
    .stderr(std::process::Stdio::piped());
    let mut bench = Guarded::spawn("cellctl bench transport", cmd);
    bench.wait_ok(Duration::from_secs(300));
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("the bench's JSON")).expect("JSON");
    let rows = r["rows"].as_array().expect("rows");
    for (transport, wake) in [
        ("iceoryx2", "waitset"),
        ("iceoryx2", "listener"),
        ("iceoryx2", "busy-poll"),
        ("iceoryx2", "semaphore"),
        ("uds", "blocking-read"),
    ] {
        for (placement, bytes) in [("free", 64), ("free", 65536), ("same", 64), ("same", 65536)] {
            let row = rows
                .iter()
                .find(|row| {
                    row["transport"] == transport
                        && row["wake"] == wake
                        && row["placement"] == placement
                        && row["bytes"] == bytes
                })
                .unwrap_or_else(|| panic!("no row {transport} {wake} {placement} {bytes}: {r}"));
            let p50 = row["p50_us"].as_f64().unwrap_or(0.0);
            assert!(
                p50 > 0.0 && row["p99_us"].as_f64() >= Some(p50),
                "{transport} {wake} {placement} {bytes}: {row}"
            );
        }
    }
    for ratio in ["iox_vs_uds_64B", "iox_vs_uds_64B_same"] {
        assert!(
            r["ratios"][ratio].as_f64().is_some_and(f64::is_finite),
            "{ratio}: {r}"
        );
    }
    cell.assert_nothing_left();
}

#[test]
fn the_transport_bench_refuses_sizes_and_counts_it_cannot_measure() {
    let cell = TestCell::new("transportbad");
    for (args, says) in [
        (["--sizes", "0"], "a frame size in bytes, 1 to"),
        (["--sizes", "64,lots"], "a frame size in bytes, 1 to"),
        (["--sizes", "67108865"], "a frame size in bytes, 1 to"),
        (["--reps", "0"], "at least 1"),
        (["--samples", "0"], "at least 1"),
    ] {
        let (code, _, err) = cell.cellctl(&[&["bench", "transport"][..], &args[..]].concat());
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains(args[0]) && err.contains(says),
            "{args:?} names the option and what it takes: {err}"
        );
    }
    cell.assert_nothing_left();
}
