//! `cell-link`: joins this host's iceoryx2 domain to the cell's other hosts with
//! upstream's link (`iceoryx2-link`, its tunnel backend and Zenoh carrier). It
//! drives the link as upstream's `iox2-link-tunnel-zenoh` does, but for one
//! thing that a lockstep cell cannot afford: it looks for new services
//! (`Link::discover`, which lists the domain's services and parses each one's
//! static config) on a timer, not on every wake-up. Upstream's does both on
//! every wake-up; at a lockstep cell's rate of events that took most of a core
//! (BENCHMARKS.md, Hosts), so here a wake-up costs only the propagation of what
//! came.

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2_integrations_zenoh_link_carrier::ZenohCarrier;
use iceoryx2_link::Link;
use iceoryx2_link_backend::AllowList;
use iceoryx2_link_tunnel::Tunnel;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(about = "Joins this host's iceoryx2 domain to the cell's other hosts over Zenoh")]
struct Args {
    /// The iceoryx2 resource prefix of this host's domain.
    #[arg(long)]
    prefix: String,
    /// The link's node name (`cell/<cell>/link-<host>`: tools and the dead-node
    /// sweep find it by the cell's prefix).
    #[arg(long)]
    node: String,
    /// The Zenoh config file (JSON5).
    #[arg(long)]
    zenoh_config: PathBuf,
    /// A service to bridge (its name; `*` and `?` match as wildcards). Repeatable.
    #[arg(long = "allow", required = true)]
    allow: Vec<String>,
    /// An event service whose notifications wake the link (they say that a
    /// sample to carry was sent). It must exist. Repeatable.
    #[arg(long = "wake-on")]
    wake_on: Vec<String>,
    /// How often to look for services new on either side, in milliseconds.
    #[arg(long, default_value_t = 100)]
    discover_ms: u64,
}

type ZenohLink = Link<ipc::Service, Tunnel<ZenohCarrier>>;

fn main() {
    if let Err(e) = run(Args::parse()) {
        eprintln!("cell-link: {e:#}");
        std::process::exit(1);
    }
}

fn run(args: Args) -> Result<()> {
    set_log_level(LogLevel::Warn);
    let mut config = iceoryx2::config::Config::default();
    config.global.prefix = FileName::new(args.prefix.as_bytes())
        .map_err(|e| anyhow!("--prefix {:?} is not a prefix: {e:?}", args.prefix))?;
    let name = NodeName::new(&args.node)
        .map_err(|e| anyhow!("--node {:?} is not a node name: {e:?}", args.node))?;
    let node = NodeBuilder::new()
        .name(&name)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("cannot create the node {:?}: {e:?}", args.node))?;
    let zenoh = zenoh::Config::from_file(&args.zenoh_config)
        .map_err(|e| anyhow!("{}: {e}", args.zenoh_config.display()))?;
    // The peers it must reach (Zenoh gives up on them after the config's
    // `connect.timeout_ms` when `exit_on_failure`).
    let peers = zenoh
        .get_json("connect/endpoints")
        .unwrap_or_else(|_| "[]".into());
    let timeout = zenoh
        .get_json("connect/timeout_ms")
        .unwrap_or_else(|_| "?".into());
    let carrier = ZenohCarrier::create(zenoh).map_err(|e| {
        anyhow!("cannot start Zenoh or reach the peers {peers} within {timeout} ms: {e:?}")
    })?;
    let allow = AllowList::new(&args.allow);
    let mut link: ZenohLink = Link::new(node, Tunnel::new(carrier, &config))
        .with_filter(move |service: &ServiceName| allow.admits(service.as_str()));
    let from_peers = link
        .listener()
        .map_err(|e| anyhow!("cannot make the link's wake-up: {e:?}"))?;
    let wake_on = open_listeners(link.node(), &args.wake_on)?;

    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("cannot make the wait set: {e:?}"))?;
    let every = Duration::from_millis(args.discover_ms.max(1));
    let _peers = waitset
        .attach_notification(&from_peers)
        .map_err(|e| anyhow!("cannot attach the link's wake-up: {e:?}"))?;
    let _timer = waitset
        .attach_interval(every)
        .map_err(|e| anyhow!("cannot attach the timer: {e:?}"))?;
    let _guards = wake_on
        .iter()
        .map(|l| waitset.attach_notification(l))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| anyhow!("cannot attach a --wake-on: {e:?}"))?;

    eprintln!(
        "cell-link {}: bridging {} service name(s), woken by {} event(s)",
        args.node,
        args.allow.len(),
        wake_on.len()
    );
    discover(&mut link);
    let mut discovered = Instant::now();
    let result = waitset.wait_and_process(|_| {
        drain(&from_peers);
        for l in &wake_on {
            drain(l);
        }
        if discovered.elapsed() >= every {
            discover(&mut link);
            discovered = Instant::now();
        }
        if let Err(e) = link.propagate() {
            eprintln!("cell-link: propagation failed: {e}");
        }
        CallbackProgression::Continue
    });
    match result {
        Ok(_) => Ok(()),
        Err(e) => Err(anyhow!("waiting failed: {e:?}")),
    }
}

fn discover(link: &mut ZenohLink) {
    if let Err(e) = link.discover() {
        eprintln!("cell-link: discovery failed: {e}");
    }
}

/// Listeners of the `--wake-on` event services (which must exist: one made
/// here would get iceoryx2's defaults, and the cell's own would not fit it).
fn open_listeners(
    node: &Node<ipc::Service>,
    names: &[String],
) -> Result<Vec<Listener<ipc::Service>>> {
    names
        .iter()
        .map(|name| {
            let service_name = ServiceName::new(name)
                .map_err(|e| anyhow!("--wake-on {name:?} is not a service name: {e:?}"))?;
            let service = node
                .service_builder(&service_name)
                .event()
                .open()
                .map_err(|e| anyhow!("--wake-on {name:?}: {e:?}"))?;
            service
                .listener_builder()
                .create()
                .map_err(|e| anyhow!("--wake-on {name:?}: no listener: {e:?}"))
        })
        .collect::<Result<Vec<_>>>()
        .context("the events to wake on")
}

/// Takes what woke a listener, so that it can wake the link again.
fn drain<S: Service>(listener: &Listener<S>) {
    if let Err(e) = listener.try_wait(|_| {}) {
        eprintln!("cell-link: cannot drain a listener: {e:?}");
    }
}
