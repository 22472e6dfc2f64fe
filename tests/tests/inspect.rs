//! `cellctl ls`, `echo` and `hz` against a live cell: output shape, exit codes,
//! and clear errors for an unknown cell or service.

use cell_tests::*;
use std::process::Stdio;
use std::time::Duration;

#[test]
fn ls_echo_and_hz_on_a_running_cell() {
    // Real time at 50 Hz: frames keep coming while the test looks.
    let cell = TestCell::with_cell("inspect", |c| {
        c.clock.mode = cell_shared::config::ClockMode::Realtime;
        c.scenario.episodes = Some(40);
    });
    let mut watch = cell.watch();
    let mut up_cmd = cell.command("cellctl");
    up_cmd
        .args(["up", "--fresh", "--quiet"])
        .arg(&cell.cell_file)
        .stderr(Stdio::null());
    let mut up = Guarded::spawn("cellctl up", up_cmd);
    watch.first_episode();
    drop(watch);
    let name = cell.name.clone();

    let (code, out, err) = cell.cellctl(&["ls", &name, "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    let nodes: Vec<String> = v["nodes"]
        .as_array()
        .expect("nodes")
        .iter()
        .map(|n| n["name"].as_str().unwrap_or("").to_string())
        .collect();
    for want in ["sim", "robot-1", "robot-2", "robot-3", "supervisor"] {
        assert!(
            nodes.contains(&format!("cell/{name}/{want}")),
            "{want} in {nodes:?}"
        );
    }
    assert!(v["nodes"]
        .as_array()
        .expect("nodes")
        .iter()
        .all(|n| n["alive"] == true && n["pid"].as_i64().is_some()));
    let state = v["services"]
        .as_array()
        .expect("services")
        .iter()
        .find(|s| s["name"] == format!("cell/{name}/sim/state"))
        .cloned()
        .expect("sim/state listed");
    assert_eq!(state["publishers"], 1);
    assert_eq!(state["type"], "cell::SimState");
    // Every port names its node: the sim publishes the state, every agent reads it.
    let node = |n: &str| format!("cell/{name}/{n}");
    assert_eq!(
        state["ports"]["publishers"],
        serde_json::json!([node("sim")])
    );
    assert_eq!(
        state["ports"]["notifiers"],
        serde_json::json!([node("sim")])
    );
    for reader in [
        "robot-1",
        "robot-2",
        "feeder-8",
        "fixture-9",
        "recorder",
        "supervisor",
    ] {
        for port in ["subscribers", "listeners"] {
            // Inspectors (the recorder) name their node after their pid too.
            assert!(
                state["ports"][port].as_array().is_some_and(|v| v
                    .iter()
                    .any(|n| n.as_str().is_some_and(|n| n.starts_with(&node(reader))))),
                "{reader} among sim/state's {port}: {state}"
            );
        }
    }
    let cmd = v["services"]
        .as_array()
        .expect("services")
        .iter()
        .find(|s| s["name"] == format!("cell/{name}/actuator/cmd"))
        .expect("actuator/cmd listed");
    assert!(
        cmd["ports"]["publishers"]
            .as_array()
            .is_some_and(|p| p.contains(&serde_json::json!(node("robot-3")))),
        "{cmd}"
    );
    // What only the fixture may sense: the sim publishes it, the fixture reads it
    // (and inspectors may), no robot has a port on it.
    let sensor = v["services"]
        .as_array()
        .expect("services")
        .iter()
        .find(|s| s["name"] == format!("cell/{name}/fixture/sensor"))
        .expect("fixture/sensor listed");
    assert_eq!(
        sensor["ports"]["publishers"],
        serde_json::json!([node("sim")])
    );
    let readers: Vec<&str> = ["subscribers", "listeners"]
        .iter()
        .flat_map(|p| sensor["ports"][*p].as_array().into_iter().flatten())
        .filter_map(|n| n.as_str())
        .collect();
    assert!(
        readers.iter().any(|n| n.starts_with(&node("fixture-9"))),
        "the fixture reads its sensor: {sensor}"
    );
    assert!(
        !readers.iter().any(|n| n.starts_with(&node("robot-"))),
        "no robot opens the fixture's sensor: {sensor}"
    );

    let (code, out, err) = cell.cellctl(&[
        "echo",
        "sim/state",
        "--cell",
        &name,
        "--count",
        "3",
        "--timeout",
        "30s",
    ]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert_eq!(lines.len(), 3, "{out}");
    assert!(lines
        .iter()
        .all(|l| l["header"]["sender"] == 0 && l["width"] == 32));

    let (code, out, err) = cell.cellctl(&[
        "echo",
        "actuator/feedback",
        "--cell",
        &name,
        "--filter",
        "robot=2",
        "--count",
        "2",
        "--timeout",
        "30s",
    ]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert_eq!(lines.len(), 2, "{out}");
    assert!(lines.iter().all(|l| l["robot"] == 2), "{out}");

    let (code, out, err) = cell.cellctl(&[
        "hz",
        &format!("cell/{name}/sim/state"),
        "--cell",
        &name,
        "--windows",
        "1",
        "--window",
        "1s",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let w: serde_json::Value = serde_json::from_str(out.trim()).expect("JSON");
    assert!(
        w["rate_hz"].as_f64().unwrap_or(0.0) > 0.0
            && w["mean_frame_bytes"].as_f64().unwrap_or(0.0) > 800.0,
        "{w}"
    );
    assert!(w["published"].as_u64() >= w["received"].as_u64());

    let file = cell.cell_file.display().to_string();
    let (code, out, err) = cell.cellctl(&["top", &name, "--once", "--cell-file", &file]);
    assert_eq!(code, 0, "{err}");
    let snap: serde_json::Value = serde_json::from_str(out.trim()).expect("JSON");
    let rows = snap["rows"].as_array().expect("rows");
    let r1 = rows
        .iter()
        .find(|r| r["name"] == "robot-1")
        .expect("robot-1 in top");
    assert!(
        r1["roles"].as_str().is_some_and(|r| r.contains("leader")),
        "{r1}"
    );
    assert!(
        r1["help"].as_f64().is_some() && r1["persist"].as_f64().is_some(),
        "robot-1's motivation from agent/social: {r1}"
    );
    assert!(
        r1["rss_mb"].as_f64().unwrap_or(0.0) > 0.0 && r1["pid"].as_i64().is_some(),
        "{r1}"
    );
    // What robot 1 heard, and from whom (agent/social's count by sender).
    let from = r1["heard_from"].as_object().expect("heard_from");
    let by_sender: u64 = from.values().filter_map(|v| v.as_u64()).sum();
    assert!(
        r1["heard"].as_u64().unwrap_or(0) > 0 && by_sender == r1["heard"].as_u64().unwrap_or(0),
        "every frame robot 1 heard is counted by its sender: {r1}"
    );
    assert!(!from.contains_key("1"), "not from itself: {r1}");
    assert!(rows.iter().any(|r| r["name"] == "sim"));

    let (code, _, err) = cell.cellctl(&["echo", "nope/x", "--cell", &name]);
    assert_eq!(code, 2);
    assert!(
        err.contains("no service") && err.contains("sim/state"),
        "{err}"
    );
    let (code, _, err) = cell.cellctl(&["ls", &format!("{name}-none")]);
    assert_eq!(code, 2);
    assert!(err.contains("is not up"), "{err}");
    let (code, _, err) = cell.cellctl(&[
        "hz",
        "sim/state",
        "--cell",
        &format!("{name}-none"),
        "--windows",
        "1",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("is cell"), "{err}");

    let (code, _, err) = cell.cellctl(&["down", &name]);
    assert_eq!(code, 0, "{err}");
    up.wait(Duration::from_secs(60));
    cell.assert_nothing_left();
}
