//! `cell-record`: every service of a cell into one MCAP file. Services are
//! discovered as they appear (a topic whose service does not exist yet is tried
//! again), each gets a channel with a JSON Schema and JSON messages (the map, up to
//! a mebibyte, as protobuf `cell.MapFrame`). Beside them go the live view's
//! channels (`crate::scene`: the map as a `foxglove.Grid`, the work-space in 3-D,
//! the plots), so the file opens in Foxglove as `cellctl view` shows the cell.
//! Every sequence number expected and not received is counted per service and
//! publisher (`gaps`), and the counts go into the file's metadata and the exit
//! summary.
//! SIGINT or SIGTERM finishes the file cleanly.

pub mod gaps;
pub mod recover;
pub mod replay;
pub mod report;
mod writer;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_protobuf_map_reads_as_the_json_of_the_frame() {
        use cell_shared::frames::{map_proto, Header, MapHeader};
        let h = MapHeader {
            header: Header::new(0, 5, 6, 7),
            episode: 1,
            width: 2,
            height: 1,
            map_seq: 3,
        };
        let v = map_json(&map_proto::encode(&h, &[1, 0])).expect("decodes");
        assert_eq!(v["user_header"]["map_seq"], 3);
        assert_eq!(v["user_header"]["header"]["seq"], 5);
        assert_eq!(v["payload"], serde_json::json!([1, 0]));
        assert!(map_json(&[0xFF]).is_err());
    }

    /// A frame of every JSON topic as the recorder writes it, valid under the
    /// topic's schema; the same frame with a field of the wrong type or one left
    /// out is not.
    #[test]
    fn every_topics_schema_says_what_its_messages_hold() {
        struct Sample;
        impl TopicVisitor for Sample {
            type Output = serde_json::Value;
            fn fixed<T: FixedFrame>(self) -> serde_json::Value {
                serde_json::to_value(T::default()).expect("JSON")
            }
            fn slice<H: SliceHeader>(self) -> serde_json::Value {
                serde_json::json!({"user_header": H::default(), "len": 2, "payload": [0, 255]})
            }
        }
        for &topic in Topic::ALL {
            let schema: serde_json::Value = serde_json::from_str(&schema(topic)).expect("JSON");
            assert_eq!(schema["title"], topic.type_name());
            let v = jsonschema::validator_for(&schema).expect("a JSON Schema");
            let mut frame = topic.visit(Sample);
            assert!(v.is_valid(&frame), "{topic:?}: {frame}");
            // The frame's own fields, or for a `[u8]` topic its user header's.
            fn fields(f: &mut serde_json::Value) -> &mut serde_json::Value {
                if f.get("user_header").is_some() {
                    &mut f["user_header"]
                } else {
                    f
                }
            }
            fields(&mut frame)["header"]["seq"] = serde_json::json!("seven");
            assert!(!v.is_valid(&frame), "{topic:?}: a string for a number");
            fields(&mut frame)
                .as_object_mut()
                .expect("an object")
                .remove("header");
            assert!(!v.is_valid(&frame), "{topic:?}: no header");
        }
        let social: serde_json::Value =
            serde_json::from_str(&schema(Topic::AgentSocial)).expect("JSON");
        assert_eq!(
            social["properties"]["help"]["type"],
            serde_json::json!(["number", "null"]),
            "a float that is not finite is written as null"
        );
    }

    #[test]
    fn a_compressions_name_is_what_the_command_line_takes() {
        use clap::ValueEnum;
        for &c in Compression::value_variants() {
            assert_eq!(Compression::from_str(c.name(), false), Ok(c));
        }
    }
}

use crate::inspect::tap::{self, Tap};
use crate::scene::{Scene, SceneChannel, SceneMessage};
use anyhow::{Context, Result};
use cell_shared::clock::unix_ns;
use cell_shared::frames::{map_proto, HeaderStamper, MapHeader, RecordTaken, RECORDER_SENDER};
use cell_shared::ipc::SliceInlet;
use cell_shared::services::CellServices;
use cell_shared::topics::{FixedFrame, SliceHeader, Topic, TopicVisitor};
use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;
use std::time::{Duration, Instant};
use writer::{Job, Writer};

/// Bytes of messages that may wait for the writing thread.
const WRITE_QUEUE_BYTES: usize = 64 << 20;

/// How often services not found yet are looked for.
const DISCOVERY: Duration = Duration::from_millis(250);

/// The JSON Schema of a topic's recorded messages (draft 2020-12): the frame's
/// own, derived from its type, or for a `[u8]` topic the object the recorder
/// writes (`user_header`, `len`, `payload`). JSON has no NaN or infinity, so a
/// float that is not finite is written as `null`, which the schema allows.
pub fn schema(topic: Topic) -> String {
    struct Of;
    impl TopicVisitor for Of {
        type Output = serde_json::Value;
        fn fixed<T: FixedFrame>(self) -> serde_json::Value {
            serde_json::to_value(schemars::schema_for!(T)).unwrap_or_default()
        }
        fn slice<H: SliceHeader>(self) -> serde_json::Value {
            let mut header = serde_json::to_value(schemars::schema_for!(H)).unwrap_or_default();
            let defs = header.as_object_mut().and_then(|h| {
                h.remove("$schema");
                h.remove("$defs")
            });
            let mut s = serde_json::json!({
                "$schema": "https://json-schema.org/draft/2020-12/schema",
                "type": "object",
                "properties": {
                    "user_header": header,
                    "len": {"type": "integer", "minimum": 0},
                    "payload": {"type": "array", "items": {"type": "integer", "minimum": 0, "maximum": 255}},
                },
                "required": ["user_header", "len"],
            });
            if let Some(defs) = defs {
                s["$defs"] = defs;
            }
            s
        }
    }
    let mut s = topic.visit(Of);
    s["title"] = serde_json::json!(topic.type_name());
    allow_null_floats(&mut s);
    s.to_string()
}

/// How a topic's channel says what its messages are: the map as protobuf
/// `cell.MapFrame` (large), every other topic as JSON under the frame's schema.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSpec {
    pub schema_name: String,
    pub schema_encoding: &'static str,
    pub schema: Vec<u8>,
    pub message_encoding: &'static str,
}

pub fn channel_spec(topic: Topic) -> ChannelSpec {
    if topic == Topic::VisionMap {
        return ChannelSpec {
            schema_name: map_proto::MAP_PROTO_NAME.into(),
            schema_encoding: "protobuf",
            schema: map_proto::descriptor_set(),
            message_encoding: "protobuf",
        };
    }
    ChannelSpec {
        schema_name: topic.type_name(),
        schema_encoding: "jsonschema",
        schema: schema(topic).into_bytes(),
        message_encoding: "json",
    }
}

/// Every `"type": "number"` of a schema becomes `["number", "null"]`.
pub(crate) fn allow_null_floats(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(o) => {
            if o.get("type").and_then(|t| t.as_str()) == Some("number") {
                o.insert("type".into(), serde_json::json!(["number", "null"]));
            }
            o.values_mut().for_each(allow_null_floats);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(allow_null_floats),
        _ => {}
    }
}

/// A recorded message as JSON: protobuf map frames decoded into the JSON the
/// recorder once wrote for them (`user_header`, `len`, `payload`), everything else
/// parsed as the JSON it is.
pub fn message_json(channel: &mcap::Channel, data: &[u8]) -> Result<serde_json::Value> {
    let protobuf = channel.message_encoding == "protobuf"
        && channel
            .schema
            .as_ref()
            .is_some_and(|s| s.name == map_proto::MAP_PROTO_NAME);
    if protobuf {
        return map_json(data).with_context(|| format!("a {} message", channel.topic));
    }
    serde_json::from_slice(data).with_context(|| format!("a {} message is not JSON", channel.topic))
}

/// A `cell.MapFrame` as the JSON of the frame.
fn map_json(data: &[u8]) -> Result<serde_json::Value> {
    let (h, cells) = map_proto::decode(data).context("not a cell.MapFrame")?;
    Ok(serde_json::json!({
        "user_header": serde_json::to_value(h)?,
        "len": cells.len(),
        "payload": cells,
    }))
}

/// How the recording's chunks are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Compression {
    /// LZ4 frames (the `mcap` crate's): the fastest here once the recorder has
    /// room to fall behind (BENCHMARKS.md, Recorder).
    #[default]
    Lz4,
    /// zstd at the `mcap` crate's level: about half LZ4's lossless rate on
    /// maps here; recordings of a default cell about as small.
    Zstd,
    /// None: the chunks as they are (each still with its CRC32).
    None,
}

impl Compression {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Compression::Lz4 => "lz4",
            Compression::Zstd => "zstd",
            Compression::None => "none",
        }
    }

    fn mcap(self) -> Option<mcap::Compression> {
        match self {
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::None => None,
        }
    }
}

/// The MCAP file(s) being written: one, or a series split by size or time
/// (`NAME-000.mcap`, `NAME-001.mcap`, …), each whole and with every channel.
struct Files {
    out: std::path::PathBuf,
    split_bytes: Option<u64>,
    split_after: Option<Duration>,
    compression: Compression,
    index: usize,
    writer: mcap::Writer<BufWriter<std::fs::File>>,
    bytes: u64,
    opened: Instant,
    /// (schema id, name, encoding, data) and (channel id, schema id, topic,
    /// message encoding) to write again at the start of every file.
    schemas: Vec<(u16, String, String, Vec<u8>)>,
    channels: Vec<(u16, u16, String, String)>,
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

    fn open(
        path: &Path,
        compression: Compression,
    ) -> Result<mcap::Writer<BufWriter<std::fs::File>>> {
        let file = std::fs::File::create(path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        mcap::WriteOptions::new()
            .compression(compression.mcap())
            .create(BufWriter::new(file))
            .with_context(|| format!("cannot write the recording {}", path.display()))
    }

    fn new(
        out: &Path,
        split_bytes: Option<u64>,
        split_after: Option<Duration>,
        compression: Compression,
    ) -> Result<Self> {
        let split = split_bytes.is_some() || split_after.is_some();
        let first = Self::path(out, 0, split);
        Ok(Self {
            out: out.to_path_buf(),
            split_bytes,
            split_after,
            compression,
            index: 0,
            writer: Self::open(&first, compression)?,
            bytes: 0,
            opened: Instant::now(),
            schemas: Vec::new(),
            channels: Vec::new(),
            written: vec![first],
        })
    }

    /// A channel with any schema (id, name, encoding, data) and message encoding.
    fn add_encoded(
        &mut self,
        (schema_id, name, schema_encoding, data): (u16, &str, &str, &[u8]),
        channel_id: u16,
        topic: &str,
        message_encoding: &str,
    ) -> Result<()> {
        self.writer
            .add_schema_with_id(schema_id, name, schema_encoding, data)?;
        self.writer.add_channel_with_id(
            channel_id,
            schema_id,
            topic,
            message_encoding,
            &BTreeMap::new(),
        )?;
        self.schemas.push((
            schema_id,
            name.into(),
            schema_encoding.into(),
            data.to_vec(),
        ));
        self.channels
            .push((channel_id, schema_id, topic.into(), message_encoding.into()));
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
        let mut next = Self::open(&path, self.compression)?;
        for (id, name, enc, data) in &self.schemas {
            next.add_schema_with_id(*id, name, enc, data)?;
        }
        for (id, schema, topic, encoding) in &self.channels {
            next.add_channel_with_id(*id, *schema, topic, encoding, &BTreeMap::new())?;
        }
        let mut done = std::mem::replace(&mut self.writer, next);
        done.finish().context("cannot finish an MCAP file")?;
        self.written.push(path);
        self.bytes = 0;
        self.opened = Instant::now();
        Ok(())
    }
}

/// Where a channel's frames come from: any topic through its tap; the map
/// through a typed subscriber, for its bytes as they are.
enum Source {
    Tap(Box<dyn Tap>),
    Map(Box<SliceInlet<MapHeader>>),
}

impl Source {
    fn listener(&self) -> &iceoryx2::port::listener::Listener<cell_shared::ipc::Ipc> {
        match self {
            Source::Tap(t) => t.listener(),
            Source::Map(m) => &m.listener,
        }
    }

    /// Consumes the listener's pending wake-ups.
    fn clear(&self) -> Result<()> {
        match self {
            Source::Tap(t) => t.clear(),
            Source::Map(m) => Ok(m.clear_events()?),
        }
    }
}

struct Channel {
    topic: Topic,
    id: u16,
    source: Source,
}

/// The view's channels (`crate::scene`) have ids from here, their schemas from
/// one more (the cell's topics have theirs below).
const VIEW_IDS: u16 = 100;

fn view_channel_id(c: SceneChannel) -> u16 {
    VIEW_IDS + SceneChannel::ALL.iter().position(|&x| x == c).unwrap_or(0) as u16
}

/// Opens the map's subscriber (never creating the service).
fn map_source(node: &Node<cell_shared::ipc::Ipc>, services: &CellServices) -> Result<Source> {
    Ok(Source::Map(Box::new(SliceInlet::<MapHeader>::attach(
        node, services,
    )?)))
}

/// What a recording ended with (`cell-record --summary`, `run/record.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RecordSummary {
    pub file: String,
    /// Every file written (one, or a series when split).
    pub files: Vec<String>,
    pub messages: u64,
    pub channels: Vec<String>,
    pub lost: u64,
    pub gaps: gaps::Gaps,
}

/// Writes one message: its header, its publisher port, its bytes, and the view's
/// messages of it, to write beside it.
/// (The bytes are handed over, not copied: a map is tens of kilobytes.)
type Put<'a> = dyn FnMut(cell_shared::frames::Header, u128, Vec<u8>, Vec<SceneMessage>) + 'a;

/// Every map waiting: as protobuf, and as a grid when its cells differ from the
/// last grid's.
fn receive_maps(inlet: &SliceInlet<MapHeader>, scene: &mut Scene, put: &mut Put) -> Result<()> {
    while let Some(s) = inlet.receive()? {
        let h = *s.user_header();
        let cells = s.payload();
        let grid = scene.map(&h, cells, unix_ns());
        let bytes = map_proto::encode(&h, cells);
        let port = s.header().publisher_id().value();
        drop(s);
        put(h.header, port, bytes, grid.into_iter().collect());
    }
    Ok(())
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
    pub compression: Compression,
    /// Take part in a lockstep cell's tick: say on `record/taken` how far the
    /// recording got (a sim run with `--await-recorder` waits for it).
    pub take_part: bool,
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
            services.create_all(&node)?
        }
        None => Vec::new(),
    };
    let writer = Writer::start(
        Files::new(out, opts.split_bytes, opts.split_after, opts.compression)?,
        WRITE_QUEUE_BYTES,
    )?;
    let channel =
        |schema: (u16, &str, &str, Vec<u8>), channel_id: u16, topic: String, enc: &str| {
            writer.push(Job::Channel {
                schema: (schema.0, schema.1.into(), schema.2.into(), schema.3),
                channel_id,
                topic,
                message_encoding: enc.into(),
            })
        };
    for c in SceneChannel::ALL {
        let schema = c.schema();
        let id = view_channel_id(c);
        channel(
            (
                id + 1,
                &schema.name,
                &schema.encoding,
                schema.data.into_owned(),
            ),
            id,
            c.topic(&services.cell),
            c.message_encoding(),
        )?;
    }
    let mut scene = Scene::new();
    let mut channels: Vec<Channel> = Vec::new();
    let mut gaps = gaps::Gaps::default();
    let mut messages = 0u64;
    let mut failure: Option<anyhow::Error> = None;
    let mut stop = false;
    // Taking part: the latest state of the sim taken (sequence number, tick),
    // and the sequence number said last.
    let latest_state = std::cell::Cell::new(None::<(u64, u64)>);
    let lockstep = opts
        .cell
        .as_ref()
        .is_some_and(|c| c.clock.mode == cell_shared::config::ClockMode::Lockstep);
    let taken_out = match opts.take_part && lockstep {
        true => Some(cell_shared::ipc::Outlet::<RecordTaken>::open(
            &node, &services,
        )?),
        false => None,
    };
    let mut taken_stamp = HeaderStamper::new(RECORDER_SENDER);
    let mut said: Option<u64> = None;
    // Every sample waiting on channel `c`: its header into the gap count, its
    // bytes into the file, and what the view draws of it beside. Maps go as
    // protobuf; the rest as JSON text, without a JSON tree between. The
    // listener is cleared only when it is `waited` on: one never cleared stays
    // notified, and its notifiers then send it nothing.
    let mut take = |c: &Channel, waited: bool| -> Result<()> {
        let name = services.name(c.topic);
        let channel_id = c.id;
        let mut write_failure = None;
        let mut put =
            |h: cell_shared::frames::Header, port: u128, data: Vec<u8>, view: Vec<SceneMessage>| {
                gaps.saw(&name, h.sender, port, h.seq);
                if c.topic == Topic::SimState && h.sender == cell_shared::frames::SIM_SENDER {
                    latest_state.set(Some((h.seq, h.tick)));
                }
                let header = mcap::records::MessageHeader {
                    channel_id,
                    sequence: h.seq as u32,
                    log_time: unix_ns(),
                    publish_time: h.stamp_ns,
                };
                let mut result = writer.push(Job::Message(header, data));
                for m in view {
                    let vh = mcap::records::MessageHeader {
                        channel_id: view_channel_id(m.channel),
                        ..header
                    };
                    result = result.and_then(|_| writer.push(Job::Message(vh, m.data)));
                }
                match result {
                    Ok(()) => messages += 1,
                    Err(e) => {
                        write_failure.get_or_insert(e);
                    }
                }
            };
        if waited {
            c.source.clear()?;
        }
        match &c.source {
            Source::Tap(t) => t.receive_text(&mut |h, port, text, frame| {
                let view = scene.frame(frame, unix_ns());
                put(h, port, text.into_bytes(), view)
            }),
            Source::Map(inlet) => receive_maps(inlet, &mut scene, &mut put),
        }?;
        write_failure.map_or(Ok(()), Err)
    };
    while !stop {
        // Discover what exists now.
        for &topic in Topic::ALL {
            if channels.iter().any(|c| c.topic == topic) {
                continue;
            }
            let source = if topic == Topic::VisionMap {
                map_source(&node, &services)
            } else {
                tap::open(&node, &services, topic, true).map(Source::Tap)
            };
            if let Ok(source) = source {
                // Fixed ids, so every file of a series numbers channels alike.
                let k = topic.index() as u16;
                let id = k;
                let spec = channel_spec(topic);
                channel(
                    (k + 1, &spec.schema_name, spec.schema_encoding, spec.schema),
                    id,
                    services.name(topic),
                    spec.message_encoding,
                )?;
                tracing::info!("recording {}", services.name(topic));
                channels.push(Channel { topic, id, source });
            }
        }
        // Our ports hold the services now.
        created.clear();
        if let Some(ready) = opts.ready.as_ref().filter(|p| !p.exists()) {
            std::fs::write(ready, b"ready\n")
                .with_context(|| format!("cannot write {}", ready.display()))?;
        }
        let waitset = cell_shared::ipc::waitset()?;
        // Taking part, the state's event alone wakes the recorder: all else of
        // a tick is sent before the next tick's state (or found at the end).
        let mut guards = Vec::new();
        for c in &channels {
            if taken_out.is_some() && c.topic != Topic::SimState {
                guards.push(None);
                continue;
            }
            guards.push(Some(
                waitset
                    .attach_notification(c.source.listener())
                    .map_err(|e| anyhow::anyhow!("{e:?}"))?,
            ));
        }
        // The state first: whatever was sent before it is then in hand when
        // the other channels are taken after it.
        let mut order: Vec<usize> = (0..channels.len()).collect();
        order.sort_by_key(|&i| channels[i].topic != Topic::SimState);
        let tick = waitset
            .attach_interval(DISCOVERY)
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let all_found = channels.len() == Topic::ALL.len();
        let started = Instant::now();
        let result = cell_shared::ipc::run_waitset(&waitset, |id| {
            // Taking part, only the state's event (or the timer) wakes the
            // recorder: every wake-up takes everything.
            let all = taken_out.is_some() || id.has_event_from(&tick);
            for &i in &order {
                let woke = guards[i].as_ref().is_some_and(|g| id.has_event_from(g));
                if all || woke {
                    if let Err(e) = take(&channels[i], guards[i].is_some()) {
                        failure.get_or_insert(e);
                    }
                }
            }
            // A new state taken: everything sent before it was waiting too (the
            // state is taken first, then the rest), so it is all in; say so, and
            // the sim goes on to the next tick.
            if let Some(out) = &taken_out {
                if let Some((seq, t)) = latest_state.get().filter(|&(seq, _)| said != Some(seq)) {
                    let frame = RecordTaken {
                        header: taken_stamp.next(t, &cell_shared::clock::MonotonicClock),
                        state_seq: seq,
                    };
                    if let Err(e) = out.send(frame) {
                        failure.get_or_insert(e.into());
                    }
                    said = Some(seq);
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
        match cell_shared::ipc::terminated(result) {
            Ok(asked) => stop |= asked,
            Err(e) => {
                failure.get_or_insert(e.into());
                stop = true;
            }
        }
    }
    // Stopped: what is still waiting goes into the file too.
    if failure.is_none() {
        for c in &channels {
            if let Err(e) = take(c, false) {
                failure.get_or_insert(e);
                break;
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
    // A writer that failed (a full disk) leaves nothing to finish: its error is
    // the recorder's. Otherwise the file is finished, whatever else went wrong.
    let mut files = match writer.finish() {
        Ok(files) => files,
        Err(e) => return Err(failure.unwrap_or(e)),
    };
    files
        .writer
        .write_metadata(&mcap::records::Metadata {
            name: "cell-record".into(),
            metadata: meta,
        })
        .with_context(|| format!("cannot write the recording {}", out.display()))?;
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
