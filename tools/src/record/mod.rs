//! `cell-record`: every service of a cell into one MCAP file. Services are
//! discovered as they appear (a topic whose service does not exist yet is tried
//! again), each gets a channel with a JSON Schema and JSON messages, every
//! sequence number expected and not received is counted per service and publisher
//! (`gaps`), and the counts go into the file's metadata and the exit summary.
//! SIGINT or SIGTERM finishes the file cleanly.

pub mod gaps;
pub mod recover;
pub mod replay;
pub mod report;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_as_the_standard_says() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn a_map_becomes_a_grid() {
        let frame = serde_json::json!({"user_header": {"width": 2, "height": 2}, "payload": [0, 1, 1, 0], "len": 4});
        let g: serde_json::Value =
            serde_json::from_str(&foxglove_grid(&frame, 1_500_000_000).expect("a grid"))
                .expect("JSON");
        assert_eq!(g["column_count"], 2);
        assert_eq!(g["data"], base64(&[0, 100, 100, 0]));
        assert_eq!(g["timestamp"]["sec"], 1);
        let _: serde_json::Value = serde_json::from_str(&grid_schema()).expect("schema JSON");
    }
}

use crate::inspect::tap::{self, Tap};
use anyhow::{Context, Result};
use cell_shared::services::{CellServices, Topic};
use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;
use std::time::{Duration, Instant};

/// How often services not found yet are looked for.
const DISCOVERY: Duration = Duration::from_millis(250);

/// A JSON Schema for a frame type (every frame is a JSON object).
fn schema(topic: Topic) -> String {
    serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": tap::type_name(topic),
        "type": "object",
    })
    .to_string()
}

/// The work-space map as a `foxglove.Grid` message (JSON encoding: the cells as
/// base64, one byte a cell, 100 where an obstacle stands), so Foxglove shows it
/// as a picture.
fn foxglove_grid(frame: &serde_json::Value, stamp_ns: u64) -> Option<String> {
    let h = &frame["user_header"];
    let (w, rows) = (h["width"].as_u64()?, h["height"].as_u64()?);
    let cells: Vec<u8> = frame["payload"]
        .as_array()?
        .iter()
        .map(|v| if v.as_u64().unwrap_or(0) != 0 { 100 } else { 0 })
        .collect();
    if cells.len() as u64 != w * rows {
        return None;
    }
    Some(
        serde_json::json!({
            "timestamp": {"sec": stamp_ns / 1_000_000_000, "nsec": stamp_ns % 1_000_000_000},
            "frame_id": "cell",
            "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
            "column_count": w,
            "cell_size": {"x": 1.0, "y": 1.0},
            "row_stride": w,
            "cell_stride": 1,
            "fields": [{"name": "occupied", "offset": 0, "type": 1}],
            "data": base64(&cells),
        })
        .to_string(),
    )
}

/// Standard base64 with padding.
fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for (i, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            out.push(if i <= chunk.len() {
                A[(n >> shift & 63) as usize] as char
            } else {
                '='
            });
        }
    }
    out
}

/// The JSON Schema of the `foxglove.Grid` messages written here.
fn grid_schema() -> String {
    let vec = |keys: &[&str]| {
        let props: serde_json::Map<String, serde_json::Value> = keys
            .iter()
            .map(|k| (k.to_string(), serde_json::json!({"type": "number"})))
            .collect();
        serde_json::json!({"type": "object", "properties": props})
    };
    serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "foxglove.Grid",
        "type": "object",
        "properties": {
            "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
            "frame_id": {"type": "string"},
            "pose": {"type": "object", "properties": {"position": vec(&["x", "y", "z"]), "orientation": vec(&["x", "y", "z", "w"])}},
            "column_count": {"type": "integer"},
            "cell_size": vec(&["x", "y"]),
            "row_stride": {"type": "integer"},
            "cell_stride": {"type": "integer"},
            "fields": {"type": "array", "items": {"type": "object", "properties": {"name": {"type": "string"}, "offset": {"type": "integer"}, "type": {"type": "integer"}}}},
            "data": {"type": "string", "contentEncoding": "base64"},
        },
    })
    .to_string()
}

/// The MCAP file(s) being written: one, or a series split by size or time
/// (`NAME-000.mcap`, `NAME-001.mcap`, …), each whole and with every channel.
struct Files {
    out: std::path::PathBuf,
    split_bytes: Option<u64>,
    split_after: Option<Duration>,
    index: usize,
    writer: mcap::Writer<BufWriter<std::fs::File>>,
    bytes: u64,
    opened: Instant,
    /// (schema id, name, encoding, data) and (channel id, schema id, topic) to
    /// write again at the start of every file.
    schemas: Vec<(u16, String, String, Vec<u8>)>,
    channels: Vec<(u16, u16, String)>,
    written: Vec<std::path::PathBuf>,
}

impl Files {
    fn path(out: &Path, index: usize, split: bool) -> std::path::PathBuf {
        if !split {
            return out.to_path_buf();
        }
        let stem = out
            .file_stem()
            .map_or("record".into(), |s| s.to_string_lossy().into_owned());
        out.with_file_name(format!("{stem}-{index:03}.mcap"))
    }

    fn open(path: &Path) -> Result<mcap::Writer<BufWriter<std::fs::File>>> {
        let file = std::fs::File::create(path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        mcap::Writer::new(BufWriter::new(file)).context("cannot start the MCAP file")
    }

    fn new(out: &Path, split_bytes: Option<u64>, split_after: Option<Duration>) -> Result<Self> {
        let split = split_bytes.is_some() || split_after.is_some();
        let first = Self::path(out, 0, split);
        Ok(Self {
            out: out.to_path_buf(),
            split_bytes,
            split_after,
            index: 0,
            writer: Self::open(&first)?,
            bytes: 0,
            opened: Instant::now(),
            schemas: Vec::new(),
            channels: Vec::new(),
            written: vec![first],
        })
    }

    fn add(
        &mut self,
        schema_id: u16,
        schema_name: &str,
        schema: &str,
        channel_id: u16,
        topic: &str,
    ) -> Result<()> {
        self.writer
            .add_schema_with_id(schema_id, schema_name, "jsonschema", schema.as_bytes())?;
        self.writer
            .add_channel_with_id(channel_id, schema_id, topic, "json", &BTreeMap::new())?;
        self.schemas.push((
            schema_id,
            schema_name.into(),
            "jsonschema".into(),
            schema.as_bytes().to_vec(),
        ));
        self.channels.push((channel_id, schema_id, topic.into()));
        Ok(())
    }

    fn write(&mut self, header: &mcap::records::MessageHeader, data: &[u8]) -> Result<()> {
        if self.split_bytes.is_some_and(|b| self.bytes >= b)
            || self.split_after.is_some_and(|t| self.opened.elapsed() >= t)
        {
            self.roll()?;
        }
        self.writer.write_to_known_channel(header, data)?;
        self.bytes += data.len() as u64;
        Ok(())
    }

    /// Finishes this file and starts the next, with every schema and channel.
    fn roll(&mut self) -> Result<()> {
        self.index += 1;
        let path = Self::path(&self.out, self.index, true);
        let mut next = Self::open(&path)?;
        for (id, name, enc, data) in &self.schemas {
            next.add_schema_with_id(*id, name, enc, data)?;
        }
        for (id, schema, topic) in &self.channels {
            next.add_channel_with_id(*id, *schema, topic, "json", &BTreeMap::new())?;
        }
        let mut done = std::mem::replace(&mut self.writer, next);
        done.finish().context("cannot finish an MCAP file")?;
        self.written.push(path);
        self.bytes = 0;
        self.opened = Instant::now();
        Ok(())
    }
}

struct Channel {
    topic: Topic,
    id: u16,
    /// The `foxglove.Grid` channel beside a map channel.
    grid: Option<u16>,
    tap: Box<dyn Tap>,
}

/// What a recording ended with.
#[derive(Debug, serde::Serialize)]
pub struct RecordSummary {
    pub file: String,
    /// Every file written (one, or a series when split).
    pub files: Vec<String>,
    pub messages: u64,
    pub channels: Vec<String>,
    pub lost: u64,
    pub gaps: gaps::Gaps,
}

/// Creates every service of `cell` with its QoS (as the cell's processes would), so
/// that a recorder started before the cell is subscribed from the first sample.
/// The factories are kept until the recorder's own ports hold the services.
fn create_services(
    node: &Node<cell_shared::ipc::Ipc>,
    services: &CellServices,
) -> Result<Vec<Box<dyn std::any::Any>>> {
    let mut keep: Vec<Box<dyn std::any::Any>> = Vec::new();
    for topic in Topic::ALL {
        keep.push(Box::new(services.event(node, topic)?));
        match topic {
            Topic::VisionMap => keep.push(Box::new(services.vision_map(node)?)),
            Topic::SimState => keep.push(Box::new(services.sim_state(node)?)),
            Topic::SimTruth => keep.push(Box::new(services.sim_truth(node)?)),
            Topic::ActuatorCmd => keep.push(Box::new(services.actuator_cmd(node)?)),
            Topic::ActuatorFeedback => keep.push(Box::new(services.actuator_feedback(node)?)),
            Topic::VisionAgent => keep.push(Box::new(services.vision_agent(node)?)),
            Topic::Collab => keep.push(Box::new(services.collab(node)?)),
            Topic::CollabExperience => keep.push(Box::new(services.collab_experience(node)?)),
            Topic::AgentMetrics => keep.push(Box::new(services.agent_metrics(node)?)),
            Topic::AgentSocial => keep.push(Box::new(services.agent_social(node)?)),
        }
    }
    Ok(keep)
}

/// Where and how to record.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// The cell's name.
    pub name: String,
    /// The cell file, when the recorder is part of the cell: it then creates the
    /// services (with the cell's QoS) and misses nothing from the start.
    pub cell: Option<cell_shared::config::CellConfig>,
    /// Written once the recorder listens on every service it found.
    pub ready: Option<std::path::PathBuf>,
    /// Start a new file after this many bytes of messages.
    pub split_bytes: Option<u64>,
    /// Start a new file after this long.
    pub split_after: Option<Duration>,
}

/// Records the cell into `out` until SIGINT or SIGTERM (or `until` returns true).
pub fn record(
    opts: &RecordOptions,
    out: &Path,
    mut until: impl FnMut() -> bool,
) -> Result<RecordSummary> {
    let (node, mut services): (_, CellServices) = crate::inspect::attach(&opts.name, "recorder")?;
    let mut created = match &opts.cell {
        Some(cell) => {
            services = CellServices::new(cell);
            create_services(&node, &services)?
        }
        None => Vec::new(),
    };
    let mut files = Files::new(out, opts.split_bytes, opts.split_after)?;
    let mut channels: Vec<Channel> = Vec::new();
    let mut gaps = gaps::Gaps::default();
    let mut messages = 0u64;
    let mut failure: Option<anyhow::Error> = None;
    let mut stop = false;
    while !stop {
        // Discover what exists now.
        for topic in Topic::ALL {
            if channels.iter().any(|c| c.topic == topic) {
                continue;
            }
            if let Ok(t) = tap::open(&node, &services, topic, true) {
                // Fixed ids, so every file of a series numbers channels alike.
                let k = Topic::ALL.iter().position(|&t| t == topic).unwrap_or(0) as u16;
                let id = k;
                files.add(
                    k + 1,
                    tap::type_name(topic),
                    &schema(topic),
                    id,
                    &services.name(topic),
                )?;
                let grid = if topic == Topic::VisionMap {
                    let gid = 100 + k;
                    files.add(
                        gid + 1,
                        "foxglove.Grid",
                        &grid_schema(),
                        gid,
                        &format!("{}/grid", services.name(topic)),
                    )?;
                    Some(gid)
                } else {
                    None
                };
                tracing::info!("recording {}", services.name(topic));
                channels.push(Channel {
                    topic,
                    id,
                    grid,
                    tap: t,
                });
            }
        }
        // Our ports hold the services now.
        created.clear();
        if let Some(ready) = opts.ready.as_ref().filter(|p| !p.exists()) {
            std::fs::write(ready, b"ready\n")
                .with_context(|| format!("cannot write {}", ready.display()))?;
        }
        let waitset = cell_shared::ipc::waitset()?;
        let mut guards = Vec::new();
        for c in &channels {
            guards.push(
                waitset
                    .attach_notification(c.tap.listener())
                    .map_err(|e| anyhow::anyhow!("{e:?}"))?,
            );
        }
        let tick = waitset
            .attach_interval(DISCOVERY)
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let all_found = channels.len() == Topic::ALL.len();
        let started = Instant::now();
        let result = waitset.wait_and_process(|id| {
            for (c, g) in channels.iter().zip(&guards) {
                if !id.has_event_from(g) && !id.has_event_from(&tick) {
                    continue;
                }
                let name = services.name(c.topic);
                // One message: its header into the gap count and the file.
                let mut put = |h: cell_shared::frames::Header, text: &str, grid: Option<String>| {
                    gaps.saw(&name, h.sender, h.seq);
                    let header = mcap::records::MessageHeader {
                        channel_id: c.id,
                        sequence: h.seq as u32,
                        log_time: std::time::SystemTime::now()
                            .duration_since(std::time::UNIX_EPOCH)
                            .map_or(0, |d| d.as_nanos() as u64),
                        publish_time: h.stamp_ns,
                    };
                    let mut result = files.write(&header, text.as_bytes());
                    if let (Some(id), Some(g)) = (c.grid, grid) {
                        let gh = mcap::records::MessageHeader {
                            channel_id: id,
                            ..header
                        };
                        result = result.and_then(|_| files.write(&gh, g.as_bytes()));
                    }
                    match result {
                        Ok(()) => messages += 1,
                        Err(e) => {
                            if failure.is_none() {
                                failure = Some(anyhow::anyhow!("cannot write the recording: {e}"));
                            }
                        }
                    }
                };
                // Maps need their JSON tree for the grid; the rest go to text directly.
                let r = if c.grid.is_some() {
                    c.tap.drain(&mut |f| {
                        put(
                            f.header,
                            &f.json.to_string(),
                            foxglove_grid(&f.json, f.header.stamp_ns),
                        )
                    })
                } else {
                    c.tap.drain_text(&mut |h, text| put(h, &text, None))
                };
                if let Err(e) = r {
                    failure = Some(e);
                }
            }
            if failure.is_some() || until() {
                stop = true;
                return CallbackProgression::Stop;
            }
            // Look for new services now and then, until every topic is found.
            if id.has_event_from(&tick) && !all_found && started.elapsed() >= DISCOVERY {
                return CallbackProgression::Stop;
            }
            CallbackProgression::Continue
        });
        match result {
            Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => {
                stop = true
            }
            Ok(_) => {}
            Err(e) => {
                failure = Some(anyhow::anyhow!("waiting failed: {e:?}"));
                stop = true;
            }
        }
    }
    let mut meta = BTreeMap::new();
    for (service, pubs) in &gaps.by_service {
        for (sender, c) in pubs {
            meta.insert(
                format!("{service} sender {sender}"),
                format!(
                    "received {} lost {} restarts {}",
                    c.received, c.lost, c.restarts
                ),
            );
        }
    }
    meta.insert("lost_total".into(), gaps.total_lost().to_string());
    files.writer.write_metadata(&mcap::records::Metadata {
        name: "cell-record".into(),
        metadata: meta,
    })?;
    files
        .writer
        .finish()
        .context("cannot finish the MCAP file")?;
    if let Some(e) = failure {
        return Err(e);
    }
    Ok(RecordSummary {
        file: out.display().to_string(),
        files: files
            .written
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
        messages,
        channels: channels.iter().map(|c| services.name(c.topic)).collect(),
        lost: gaps.total_lost(),
        gaps,
    })
}
