//! `cellctl replay FILE`: publishes a recording back into the services of a cell,
//! firing the companion events, so that event-driven processes wake and see it as
//! live; at a speed factor, once or looped, optionally only some channels.

use anyhow::{bail, Context, Result};
use cell_shared::config::CellConfig;
use cell_shared::ipc::{Ipc, Outlet, SliceOutlet};
use cell_shared::services::CellServices;
use cell_shared::topics::{FixedFrame, SliceHeader, Topic, TopicVisitor};
use iceoryx2::node::Node;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The recording (MCAP from cell-record).
    pub file: PathBuf,
    /// The cell to replay into (its services must exist, or give --cell-file).
    #[arg(long, default_value = "default")]
    pub cell: String,
    /// A cell file: the services are created with its QoS if they do not exist.
    #[arg(long)]
    pub cell_file: Option<PathBuf>,
    /// Speed factor (2 = twice as fast; 0 = as fast as possible).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Replay again and again until Ctrl-C.
    #[arg(long = "loop")]
    pub looped: bool,
    /// Only these topics (comma-separated, e.g. sim/state,vision/map).
    #[arg(long, value_delimiter = ',')]
    pub channels: Vec<String>,
}

/// Publishes frames of one topic from their JSON.
trait Injector {
    fn inject(&self, json: &Value) -> Result<()>;
}

struct Fixed<T: FixedFrame>(Outlet<T>);

impl<T: FixedFrame> Injector for Fixed<T> {
    fn inject(&self, json: &Value) -> Result<()> {
        let v: T = serde_json::from_value(json.clone())
            .context("a recorded frame that does not decode")?;
        Ok(self.0.send(v)?)
    }
}

struct Slice<H: SliceHeader>(SliceOutlet<H>);

impl<H: SliceHeader> Injector for Slice<H> {
    fn inject(&self, json: &Value) -> Result<()> {
        let h: H = serde_json::from_value(json["user_header"].clone())
            .context("a recorded header that does not decode")?;
        let payload: Vec<u8> = serde_json::from_value(json["payload"].clone())
            .context("a recorded slice without its payload")?;
        Ok(self.0.send(h, &payload)?)
    }
}

/// A publisher on `topic`: on its existing service, or (`create`) on one made
/// with the cell file's QoS; for a `[u8]` topic, of slices up to `max_len`.
fn injector(
    node: &Node<Ipc>,
    services: &CellServices,
    topic: Topic,
    create: bool,
    max_len: usize,
) -> Result<Box<dyn Injector>> {
    struct Make<'a> {
        node: &'a Node<Ipc>,
        services: &'a CellServices,
        create: bool,
        max_len: usize,
    }
    impl TopicVisitor for Make<'_> {
        type Output = Result<Box<dyn Injector>>;
        fn fixed<T: FixedFrame>(self) -> Self::Output {
            let (n, s) = (self.node, self.services);
            let outlet = if self.create {
                Outlet::<T>::open(n, s)?
            } else {
                Outlet::new(
                    &s.open_fixed::<T>(n)?,
                    &s.open_event(n, T::TOPIC)?,
                    s.name(T::TOPIC),
                )?
            };
            Ok(Box::new(Fixed(outlet)))
        }
        fn slice<H: SliceHeader>(self) -> Self::Output {
            let (n, s) = (self.node, self.services);
            let outlet = if self.create {
                SliceOutlet::<H>::open(n, s, self.max_len)?
            } else {
                SliceOutlet::new(
                    &s.open_slice::<H>(n)?,
                    &s.open_event(n, H::TOPIC)?,
                    s.name(H::TOPIC),
                    self.max_len,
                )?
            };
            Ok(Box::new(Slice(outlet)))
        }
    }
    topic.visit(Make {
        node,
        services,
        create,
        max_len,
    })
}

pub fn run(args: ReplayArgs) -> Result<u8> {
    if !(args.speed.is_finite() && args.speed >= 0.0) {
        bail!("--speed {} is not a speed factor (0 or more)", args.speed);
    }
    let bytes = std::fs::read(&args.file)
        .with_context(|| format!("cannot read {}", args.file.display()))?;
    if !bytes.starts_with(mcap::MAGIC) {
        bail!("{} is not an MCAP recording", args.file.display());
    }
    let cell = match &args.cell_file {
        Some(p) => Some(CellConfig::load(p)?),
        None => None,
    };
    let name = cell.as_ref().map_or(args.cell.clone(), |c| c.name.clone());
    let (node, mut services) = crate::inspect::attach(&name, "replay")?;
    if let Some(c) = &cell {
        services = CellServices::new(c);
    }
    let wanted: Vec<Topic> = args
        .channels
        .iter()
        .map(|c| crate::inspect::tap::parse_topic(&name, c))
        .collect::<Result<_>>()?;
    // The recorded messages: (publish stamp, topic, JSON), in file order.
    let mut frames: Vec<(u64, Topic, Value)> = Vec::new();
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m.with_context(|| {
            format!(
                "{} is damaged (cellctl record recover saves what is whole)",
                args.file.display()
            )
        })?;
        // `cell/<recorded cell>/<topic>`: the topic after the cell's name.
        let topic = m
            .channel
            .topic
            .splitn(3, '/')
            .nth(2)
            .and_then(Topic::from_path);
        let Some(topic) = topic else { continue };
        if !wanted.is_empty() && !wanted.contains(&topic) {
            continue;
        }
        frames.push((
            m.publish_time,
            topic,
            super::message_json(&m.channel, &m.data)?,
        ));
    }
    if frames.is_empty() {
        bail!(
            "{} has no frames of the channels asked for",
            args.file.display()
        );
    }
    // Slices as large as the largest recorded (a publisher preallocates room
    // for every subscriber's buffer of them).
    let mut largest: BTreeMap<usize, usize> = BTreeMap::new();
    for (_, topic, json) in &frames {
        let len = json["len"].as_u64().unwrap_or(0) as usize;
        let l = largest.entry(topic.index()).or_default();
        *l = (*l).max(len);
    }
    let mut injectors: BTreeMap<usize, Box<dyn Injector>> = BTreeMap::new();
    for &(_, topic, _) in &frames {
        let key = topic.index();
        let max_len = largest.get(&key).copied().unwrap_or(0).max(1);
        if let std::collections::btree_map::Entry::Vacant(e) = injectors.entry(key) {
            e.insert(
                injector(&node, &services, topic, cell.is_some(), max_len).with_context(|| {
                    format!(
                        "cannot publish on {}: is cell {name:?} up (or give --cell-file)?",
                        services.name(topic)
                    )
                })?,
            );
        }
    }
    let mut sent = 0u64;
    loop {
        let (t0, started) = (frames[0].0, Instant::now());
        for (stamp, topic, json) in &frames {
            if args.speed > 0.0 {
                let due =
                    Duration::from_secs_f64(stamp.saturating_sub(t0) as f64 / 1e9 / args.speed);
                if let Some(wait) = due.checked_sub(started.elapsed()) {
                    if node.wait(wait).is_err() {
                        eprintln!("replay: stopped after {sent} frames");
                        return Ok(0);
                    }
                }
            }
            let key = topic.index();
            if let Some(inj) = injectors.get(&key) {
                inj.inject(json)?;
                sent += 1;
            }
        }
        if !args.looped {
            break;
        }
    }
    eprintln!("replay: {sent} frames into cell {name:?}");
    Ok(0)
}
