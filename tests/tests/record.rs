//! `cell-record` on a running cell (real time): every sample of every channel is in
//! the file, in sequence, with nothing lost and nothing unreported; the file opens
//! in the `mcap` crate's reader and its schemas are JSON.

use cell_tests::*;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

/// `cell-record --name CELL --out OUT --summary SUMMARY EXTRA`, started before the
/// cell and waited for until it says it is ready.
fn start_recorder(cell: &TestCell, out: &Path, summary: &Path, extra: &[&str]) -> Guarded {
    let ready = cell.dir.join("recorder.ready");
    let mut rec_cmd = cell.command("cell-record");
    rec_cmd
        .args(["--name", &cell.name])
        .args(extra)
        .arg("--out")
        .arg(out)
        .arg("--summary")
        .arg(summary)
        .arg("--ready")
        .arg(&ready)
        .stderr(Stdio::null());
    let recorder = Guarded::spawn("cell-record", rec_cmd);
    wait_for(Duration::from_secs(30), || ready.exists().then_some(()))
        .expect("the recorder is ready");
    recorder
}

/// A message of the live view's channel `view` decodes as its schema says:
/// Foxglove's own messages as protobuf, the plots as JSON valid under theirs.
fn check_view_message(
    view: &str,
    m: &mcap::Message,
    schema: &mcap::Schema,
    validators: &mut BTreeMap<u16, jsonschema::Validator>,
) {
    use foxglove::Decode;
    match view {
        "map" => {
            assert_eq!(schema.name, "foxglove.Grid");
            let g = foxglove::messages::Grid::decode(&m.data[..]).expect("a Grid");
            assert_eq!(g.column_count, 32);
            assert_eq!(g.data.len(), 32 * 32);
        }
        "structure" | "bodies" => {
            assert_eq!(schema.name, "foxglove.SceneUpdate");
            let u = foxglove::messages::SceneUpdate::decode(&m.data[..]).expect("a SceneUpdate");
            let ids: Vec<&str> = u.entities.iter().map(|e| e.id.as_str()).collect();
            if view == "structure" {
                assert_eq!(ids, ["structure"]);
                assert!(u.entities[0].cubes.len() > 10, "the structure's boxes");
            } else {
                assert_eq!(ids, ["fixture", "robots", "parts"]);
            }
        }
        _ => {
            assert_eq!(schema.encoding, "jsonschema", "{view}");
            let validator = validators.entry(schema.id).or_insert_with(|| {
                let s: serde_json::Value = serde_json::from_slice(&schema.data).expect("JSON");
                jsonschema::validator_for(&s).expect("a valid JSON Schema")
            });
            let v: serde_json::Value = serde_json::from_slice(&m.data).expect("JSON");
            assert!(validator.is_valid(&v), "{view}: {v}");
        }
    }
}

#[test]
fn records_a_run_with_every_sequence_number_accounted_for() {
    let cell = TestCell::with_cell("record", realtime_100hz);
    let out = cell.dir.join("run.mcap");
    let summary = cell.dir.join("record.json");
    let mut recorder = start_recorder(&cell, &out, &summary, &[]);
    let s = cell.up_summary(&["--episodes", "2"]);
    assert_eq!(s.tasks_done, s.tasks_total);
    recorder.signal(libc::SIGINT);
    assert!(
        recorder.wait(Duration::from_secs(30)).success(),
        "the recorder finishes its file"
    );

    let report: RecordSummary = read_typed(&summary);
    assert_eq!(report.lost, 0, "nothing lost at 100 Hz: {report:?}");
    let bytes = std::fs::read(&out).expect("the recording");
    let mut seqs: BTreeMap<(String, u32), Vec<u32>> = BTreeMap::new();
    let mut count = 0u64;
    let mut views: BTreeMap<String, u64> = BTreeMap::new();
    let mut validators: BTreeMap<u16, jsonschema::Validator> = BTreeMap::new();
    let mut validated = 0u64;
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let m = m.expect("a whole message");
        let schema = m.channel.schema.as_ref().expect("a schema");
        if let Some(view) = m
            .channel
            .topic
            .strip_prefix(&format!("cell/{}/view/", cell.name))
        {
            check_view_message(view, &m, schema, &mut validators);
            *views.entry(view.to_string()).or_default() += 1;
            continue;
        }
        let v = message_json(&m);
        if m.channel.message_encoding == "protobuf" {
            // The map, large: protobuf with its descriptor set.
            assert_eq!(schema.name, "cell.MapFrame");
            assert_eq!(schema.encoding, "protobuf");
            assert!(m.channel.topic.ends_with("/vision/map"));
        } else {
            assert_eq!(schema.encoding, "jsonschema");
            // A real schema, and every message of the channel is valid under it.
            let validator = validators.entry(schema.id).or_insert_with(|| {
                let s: serde_json::Value =
                    serde_json::from_slice(&schema.data).expect("the schema is JSON");
                assert!(
                    s.get("properties").is_some(),
                    "{}: the schema says what is in a message: {s}",
                    schema.name
                );
                jsonschema::validator_for(&s).expect("a valid JSON Schema")
            });
            if let Err(e) = validator.validate(&v) {
                panic!(
                    "{}: a message not valid under its schema: {e}: {v}",
                    m.channel.topic
                );
            }
            validated += 1;
        }
        count += 1;
        let sender = v["header"]["sender"]
            .as_u64()
            .or(v["user_header"]["header"]["sender"].as_u64())
            .expect("a header") as u32;
        seqs.entry((m.channel.topic.clone(), sender))
            .or_default()
            .push(m.sequence);
    }
    // Beside the cell's channels, the live view's: a grid of every map, the
    // structure of each episode, bodies and counts of every state, drives.
    let seen = |c: &str| views.get(c).copied().unwrap_or(0);
    assert!(seen("map") >= 1 && seen("structure") >= 2, "{views:?}");
    let states = seqs
        .get(&(format!("cell/{}/sim/state", cell.name), 0))
        .map_or(0, |s| s.len() as u64);
    assert_eq!(seen("bodies"), states, "a scene of every state");
    assert_eq!(seen("plot/tasks"), states);
    assert!(seen("plot/motivation") > 10, "{views:?}");
    assert!(
        validators.len() >= 8 && validated > 100,
        "{} schemas, {validated} messages validated",
        validators.len()
    );
    assert_eq!(count, report.messages);
    let state = seqs
        .get(&(format!("cell/{}/sim/state", cell.name), 0))
        .expect("sim/state recorded");
    assert!(state.len() > 100, "a run of many ticks");
    for ((topic, sender), s) in &seqs {
        assert!(
            s.windows(2).all(|w| w[1] == w[0] + 1),
            "{topic} from {sender}: sequence without a gap"
        );
    }
    // The report of the run: pictures and a page that shows them.
    let report_dir = cell.dir.join("report");
    let (code, _, err) = cell.cellctl(&[
        "report",
        &out.display().to_string(),
        "--out",
        &report_dir.display().to_string(),
    ]);
    assert_eq!(code, 0, "{err}");
    for f in [
        "index.html",
        "learning.png",
        "faults.png",
        "motivation.png",
        "experience.png",
        "map-0.png",
    ] {
        assert!(report_dir.join(f).is_file(), "{f} in the report");
    }
    let html = std::fs::read_to_string(report_dir.join("index.html")).expect("page");
    assert!(html.contains("learning.png") && html.contains("<table>"));
    // Per variant kind, with and without experience: the first episode is a base.
    assert!(
        html.contains("experience.png") && html.contains("<tr><td>base</td>"),
        "{html}"
    );
    let junk = cell.dir.join("junk.mcap");
    std::fs::write(&junk, "not a recording").expect("junk");
    let (code, _, err) = cell.cellctl(&[
        "report",
        &junk.display().to_string(),
        "--out",
        &report_dir.display().to_string(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("not an MCAP"), "{err}");

    cell.assert_nothing_left();
}

#[test]
fn a_split_recording_is_a_series_of_whole_files_with_nothing_between_them_lost() {
    let cell = TestCell::with_cell("recsplit", realtime_100hz);
    let out = cell.dir.join("run.mcap");
    let summary = cell.dir.join("record.json");
    let mut recorder = start_recorder(
        &cell,
        &out,
        &summary,
        &["--split-after", "1s", "--compression", "zstd"],
    );
    cell.up_summary(&["--episodes", "2", "--no-record"]);
    recorder.signal(libc::SIGINT);
    assert!(recorder.wait(Duration::from_secs(30)).success());
    let report: RecordSummary = read_typed(&summary);
    assert_eq!(report.lost, 0, "{report:?}");
    let files = report.files;
    assert!(
        files.len() >= 2,
        "a run of seconds split by the second: {files:?}"
    );
    let mut state: Vec<u32> = Vec::new();
    for f in &files {
        assert!(f.ends_with(".mcap") && f.contains("run-0"), "{f}");
        let bytes = std::fs::read(f).expect("a file of the series");
        let chunks = mcap::Summary::read(&bytes)
            .expect("a summary")
            .expect("with chunk indexes")
            .chunk_indexes;
        assert!(
            chunks.iter().all(|c| c.compression == "zstd"),
            "chunks as asked: {:?}",
            chunks.iter().map(|c| &c.compression).collect::<Vec<_>>()
        );
        for m in mcap::MessageStream::new(&bytes).expect("MCAP") {
            let m = m.expect("every file is whole");
            if m.channel.topic.ends_with("/sim/state") {
                state.push(m.sequence);
            }
        }
    }
    assert!(state.len() > 100);
    assert!(
        state.windows(2).all(|w| w[1] == w[0] + 1),
        "the series misses nothing between its files"
    );
}

#[test]
fn a_full_disk_stops_the_recorder_with_a_clear_error_while_the_cell_goes_on() {
    let cell = TestCell::with_cell("recfull", realtime_100hz);
    let summary = cell.summary_path();
    let mut up = cell.spawn_up(&["--no-record", "--episodes", "3"]);
    // Every write to /dev/full fails with ENOSPC, as on a full disk.
    let mut rec_cmd = cell.command("cell-record");
    rec_cmd
        .args(["--name", &cell.name, "--out", "/dev/full"])
        .stderr(Stdio::piped());
    let mut recorder = Guarded::spawn("cell-record", rec_cmd);
    let status = recorder.wait(Duration::from_secs(120));
    let err = recorder.stderr_text();
    assert!(!status.success(), "the recorder stops: {status}");
    assert!(
        err.contains("cannot write the recording") && err.contains("No space left"),
        "it says why: {err}"
    );
    up.wait_ok(Duration::from_secs(240));
    let s = read_summary(&summary);
    assert_eq!(s.tasks_done, s.tasks_total, "the cell went on: {s:?}");
    cell.assert_nothing_left();
}
