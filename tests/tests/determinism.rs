//! Two lockstep runs with one seed, both `--fresh`, give the same sequence of
//! `sim/state` digests and the same recording, sample for sample on every channel
//! and publisher, once time stamps are set aside — and the registration handshake:
//! which agent the OS starts (and stops) first, and how often one asks again
//! before the sim is up, is the machine's, not the run's (so are the publishers' sequence
//! numbers, which count those asks; so are the social states agents repeat while
//! no episode runs, the wake-ups a command counts, which include the timer's, and
//! the recorder's account of how far it got).

use cell_shared::frames::{CommandKind, SimPhase};
use cell_tests::*;
use cell_tools::harness::Harness;
use serde_json::Value;
use std::collections::BTreeMap;
use std::process::Stdio;
use std::time::Duration;

/// A frame without its time stamps.
fn timeless(mut v: Value) -> Value {
    match &mut v {
        Value::Object(m) => {
            m.remove("stamp_ns");
            m.remove("seq");
            m.remove("cmd_seq");
            m.remove("wakeups");
            for x in m.values_mut() {
                *x = timeless(x.take());
            }
        }
        Value::Array(a) => {
            for x in a.iter_mut() {
                *x = timeless(x.take());
            }
        }
        _ => {}
    }
    v
}

/// The recording by (topic, sender): frames in the order that publisher sent them.
type Streams = BTreeMap<(String, u64), Vec<Value>>;

fn streams(cell: &TestCell) -> Streams {
    assert_eq!(cell.record_summary().lost, 0, "the recording is whole");
    let mut out = Streams::new();
    let (register, deregister) = (CommandKind::Register as u64, CommandKind::Deregister as u64);
    let waiting = SimPhase::Waiting as u64;
    for r in cell.recording() {
        let f = &r.frame;
        let hello = |k: &Value| *k == register || *k == deregister;
        let handshake = (r.topic == "actuator/cmd" && hello(&f["kind"]))
            || (r.topic == "actuator/feedback" && hello(&f["cmd_kind"]))
            || (r.topic == "sim/state" && f["phase"] == waiting)
            // Repeated on the agent's own clock while no episode runs.
            || (r.topic == "agent/social" && f["idle"] == 1)
            // How far the recorder got: which of the waiting phase's states it
            // saw one by one is the machine's.
            || r.topic == "record/taken";
        if handshake {
            continue;
        }
        let sender = r.frame["header"]["sender"]
            .as_u64()
            .or(r.frame["user_header"]["header"]["sender"].as_u64())
            .unwrap_or(u64::MAX);
        out.entry((r.topic, sender))
            .or_default()
            .push(timeless(r.frame));
    }
    out
}

/// The digest log of the in-process harness for the same cell, seed and episodes.
fn in_process(cell: &TestCell, seed: u64, episodes: u32) -> String {
    let mut c = cell.config();
    c.seed = seed;
    c.scenario.episodes = Some(episodes);
    let mut h = Harness::new(&c).expect("harness");
    h.run(1_000_000).expect("runs");
    h.record
        .digests
        .iter()
        .map(|(e, t, d)| format!("{e} {t} {d:016x}\n"))
        .collect()
}

fn run_once(test: &str, seed: &str) -> (String, Streams) {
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
    (digests, streams(&cell))
}

#[test]
fn same_seed_same_digest_sequence_other_seed_another() {
    let (a, ra) = run_once("det-a", "11");
    let (b, rb) = run_once("det-b", "11");
    if a != b {
        let first = a.lines().zip(b.lines()).position(|(x, y)| x != y);
        panic!("runs diverge at line {first:?} of {}", a.lines().count());
    }
    assert_eq!(
        ra.keys().collect::<Vec<_>>(),
        rb.keys().collect::<Vec<_>>(),
        "the same channels and publishers"
    );
    for (key, fa) in &ra {
        let fb = &rb[key];
        if let Some(i) = (0..fa.len().max(fb.len())).find(|&i| fa.get(i) != fb.get(i)) {
            panic!(
                "{key:?} differs at sample {i} of {}/{}:\n{:?}\n{:?}",
                fa.len(),
                fb.len(),
                fa.get(i),
                fb.get(i)
            );
        }
    }
    let (c, _) = run_once("det-c", "12");
    assert_ne!(a, c, "another seed gives another run");
    // The cell in one process (the sim's core, the agents' loops and brains) is
    // the same run.
    let harness = in_process(&TestCell::new("det-h"), 11, 2);
    if harness != a {
        let first = a.lines().zip(harness.lines()).position(|(x, y)| x != y);
        panic!("the in-process run diverges from the processes at line {first:?}");
    }
}
