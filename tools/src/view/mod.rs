//! `cellctl view`: a running cell served over the Foxglove WebSocket protocol
//! (the `foxglove` crate's server), for the Foxglove app and any client of the
//! protocol. Every service of the cell is a channel (the recorder's encodings
//! and schemas), and beside them the view's own channels (`crate::scene`): the
//! map as a grid, the work-space in 3-D, the plots. Services are found as they
//! appear. A client that subscribes late still gets what is sent once an
//! episode (map, structure, truth) and where the bodies last stood: the last
//! message of such a channel is kept and sent to it.

mod latch;

use crate::inspect::tap::{self, Tap, TapFrame};
use crate::record::channel_spec;
use crate::scene::{Scene, SceneChannel};
use anyhow::{Context, Result};
use cell_shared::frames::{map_proto, MapHeader};
use cell_shared::topics::Topic;
use foxglove::{PartialMetadata, RawChannel};
use iceoryx2::prelude::*;
use latch::Latch;
use std::net::IpAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How often services not found yet are looked for.
const DISCOVERY: Duration = Duration::from_millis(250);

#[derive(Debug, clap::Args)]
pub struct ViewArgs {
    /// Cell name.
    #[arg(default_value = "default")]
    pub cell: String,
    /// Port of the WebSocket server (0: any free port; the first line printed
    /// and the ready file say which).
    #[arg(long, default_value_t = 8765)]
    pub port: u16,
    /// Address to serve on. Loopback unless told otherwise: 0.0.0.0 serves
    /// every network this machine is on, to anyone who can reach it.
    #[arg(long, default_value = "127.0.0.1")]
    pub host: IpAddr,
    /// Written with the server's address (`ws://HOST:PORT`) once it serves.
    #[arg(long)]
    pub ready: Option<PathBuf>,
}

/// A channel of the server, and whether its last message is kept for clients
/// that subscribe later.
struct Served {
    raw: Arc<RawChannel>,
    latched: bool,
}

impl Served {
    fn new(
        ctx: &Arc<foxglove::Context>,
        topic: String,
        schema: foxglove::Schema,
        encoding: &str,
        latched: bool,
    ) -> Result<Self> {
        let raw = ctx
            .channel_builder(topic.clone())
            .message_encoding(encoding)
            .schema(schema)
            .build_raw()
            .with_context(|| format!("cannot serve channel {topic}"))?;
        Ok(Self { raw, latched })
    }

    fn send(&self, latch: &Latch, data: &[u8], now_ns: u64) {
        if self.latched {
            latch.keep(&self.raw, data);
        }
        if self.raw.has_sinks() {
            self.raw.log_with_meta(
                data,
                PartialMetadata {
                    log_time: Some(now_ns),
                },
            );
        }
    }
}

/// Serves the cell until SIGINT or SIGTERM.
pub fn run(args: ViewArgs) -> Result<u8> {
    let (node, services) = crate::inspect::attach(&args.cell, "view")?;
    let ctx = foxglove::Context::new();
    let latch = Arc::new(Latch::default());
    let host = args.host.to_string();
    let server = ctx
        .websocket_server()
        .name(format!("assembly-cell {}", args.cell))
        .bind(host.clone(), args.port)
        .listener(latch.clone())
        .start_blocking()
        .map_err(|e| {
            anyhow::anyhow!(
                "cannot serve on {host}:{}: {e} (is another view or program on that port? \
                 --port 0 takes any free one)",
                args.port
            )
        })?;
    let address = match args.host {
        IpAddr::V6(_) => format!("ws://[{host}]:{}", server.port()),
        IpAddr::V4(_) => format!("ws://{host}:{}", server.port()),
    };
    println!(
        "serving cell {:?} on {address}: in Foxglove, Open connection → Foxglove WebSocket → {address}",
        args.cell
    );
    if let Some(ready) = &args.ready {
        std::fs::write(ready, format!("{address}\n"))
            .with_context(|| format!("cannot write {}", ready.display()))?;
    }
    let view: Vec<(SceneChannel, Served)> = SceneChannel::ALL
        .iter()
        .map(|&c| {
            // The bodies too: an idle cell still shows where everything stands.
            let latched = matches!(
                c,
                SceneChannel::Map | SceneChannel::Structure | SceneChannel::Bodies
            );
            Served::new(
                &ctx,
                c.topic(&args.cell),
                c.schema(),
                c.message_encoding(),
                latched,
            )
            .map(|s| (c, s))
        })
        .collect::<Result<_>>()?;
    let served = |c: SceneChannel| view.iter().find(|(v, _)| *v == c).map(|(_, s)| s);
    let mut scene = Scene::new();
    let mut taps: Vec<(Topic, Box<dyn Tap>, Served)> = Vec::new();
    let mut failure: Option<anyhow::Error> = None;
    let mut stop = false;
    let mut said_waiting = false;
    while !stop {
        for &topic in Topic::ALL {
            if taps.iter().any(|(t, ..)| *t == topic) {
                continue;
            }
            let Ok(t) = tap::open(&node, &services, topic, true) else {
                continue;
            };
            let spec = channel_spec(topic);
            let schema = foxglove::Schema::new(spec.schema_name, spec.schema_encoding, spec.schema);
            let ch = Served::new(
                &ctx,
                services.name(topic),
                schema,
                spec.message_encoding,
                topic.spec().history,
            )?;
            tracing::info!("serving {}", services.name(topic));
            taps.push((topic, t, ch));
        }
        if taps.is_empty() && !said_waiting {
            eprintln!(
                "no service of cell {:?} yet: waiting for it (is it up?)",
                args.cell
            );
            said_waiting = true;
        }
        let waitset = cell_shared::ipc::waitset()?;
        let guards = taps
            .iter()
            .map(|(_, t, _)| waitset.attach_notification(t.listener()))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let tick = waitset
            .attach_interval(DISCOVERY)
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let all_found = taps.len() == Topic::ALL.len();
        let started = Instant::now();
        let result = cell_shared::ipc::run_waitset(&waitset, |id| {
            for ((topic, t, ch), g) in taps.iter().zip(&guards) {
                if !id.has_event_from(g) && !id.has_event_from(&tick) {
                    continue;
                }
                let drained = t.drain_text(&mut |_, _, text, frame| {
                    let now = cell_shared::clock::unix_ns();
                    match (topic, frame) {
                        // The map as the recorder writes it: protobuf.
                        (Topic::VisionMap, TapFrame::Slice(h, cells)) => {
                            if let Some(h) = h.downcast_ref::<MapHeader>() {
                                ch.send(&latch, &map_proto::encode(h, cells), now);
                            }
                        }
                        _ => ch.send(&latch, text.as_bytes(), now),
                    }
                    for m in scene.frame(frame, now) {
                        if let Some(s) = served(m.channel) {
                            s.send(&latch, &m.data, now);
                        }
                    }
                });
                if let Err(e) = drained {
                    failure.get_or_insert(e);
                }
            }
            if failure.is_some() {
                stop = true;
                return CallbackProgression::Stop;
            }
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
    server.stop().wait_blocking();
    match failure {
        Some(e) => Err(e),
        None => Ok(0),
    }
}
