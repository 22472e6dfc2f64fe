//! `cellctl bench link`: the cell over two hosts against the cell on one, in one
//! run. Three measurements:
//!
//! * the default cell (robot 3 and the fixture on a second host, "vision") run
//!   by `cellctl up` in lockstep, on one host and on two: tasks, ticks a second,
//!   and whether the two runs' `sim/state` digest sequences are the same;
//! * round trips over the cell's own services, between a pinger standing for
//!   robot 3 and an echo standing for the sim and robot 1 on the first host: a
//!   `collab` frame answered by a `collab` frame, an `actuator/cmd` answered by
//!   an `actuator/feedback`; on one host both in one domain, on two hosts across
//!   the links `cellctl up` would start (same services, same `--allow`, same
//!   Zenoh configs);
//! * the largest `vision/map` frame the link carries without loss, 1 KiB to
//!   1 MiB, each size sent a number of times and waited for.
//!
//! The round trips measure the transport (the echo does no work); the cell runs
//! measure what a tick costs.

use crate::children::ChildProc;
use crate::stats::quantile;
use crate::up::hosts::Hosts;
use anyhow::{anyhow, bail, Context, Result};
use cell_shared::clock::monotonic_ns;
use cell_shared::config::{CellConfig, HostConfig};
use cell_shared::frames::{ActuatorCmd, ActuatorFeedback, Collab, CommandKind, Header, MapHeader};
use cell_shared::ipc::{self, Inlet, Outlet, SliceInlet, SliceOutlet};
use cell_shared::paths::CellPaths;
use cell_shared::services::CellServices;
use iceoryx2::config::Config;
use iceoryx2::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The pinger's id (robot 3, on the second host) and the echo's (robot 1).
const PINGER: u32 = 3;
const ECHO: u32 = 1;
/// A round trip or a frame that has not come by then is lost.
const LOST_AFTER: Duration = Duration::from_secs(5);
/// How long the links get to join before the first round trip.
const JOIN_TIMEOUT: Duration = Duration::from_secs(60);
const FRAME_SIZES: [usize; 6] = [1 << 10, 16 << 10, 64 << 10, 256 << 10, 512 << 10, 1 << 20];

#[derive(Debug, clap::Args)]
pub struct LinkArgs {
    /// Write the results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Episodes of each cell run.
    #[arg(long, default_value_t = 2)]
    pub episodes: u32,
    /// Round trips of each kind (after a tenth as many to warm up).
    #[arg(long, default_value_t = 1000)]
    pub samples: usize,
    /// Frames of each size in the largest-frame probe.
    #[arg(long, default_value_t = 20)]
    pub frames: usize,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Quantiles {
    pub p50: f64,
    pub p99: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Side {
    pub tasks_done: u64,
    pub tasks_total: u64,
    pub ticks: u64,
    pub ticks_per_second: f64,
    /// `collab` answered by `collab`, µs.
    pub collab_rtt_us: Quantiles,
    /// `actuator/cmd` answered by `actuator/feedback`, µs.
    pub cmd_rtt_us: Quantiles,
}

#[derive(Debug, Clone, Serialize)]
pub struct FrameSize {
    pub bytes: usize,
    pub sent: usize,
    pub received: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct LinkReport {
    pub one_host: Side,
    pub two_host: Side,
    pub digests_equal: bool,
    /// The largest map size every frame of which crossed (0: none did).
    pub largest_frame_bytes: usize,
    pub frame_sizes: Vec<FrameSize>,
}

/// The bench's cell: the default cell, on one host or with robot 3 and the
/// fixture on "vision".
pub fn bench_cell(two_hosts: bool) -> CellConfig {
    let mut cell = CellConfig::default_cell();
    cell.name = format!("bench-link-{}", std::process::id());
    if two_hosts {
        cell.hosts = vec![
            HostConfig {
                name: "main".into(),
                agents: vec![],
                ..Default::default()
            },
            HostConfig {
                name: "vision".into(),
                agents: vec![PINGER, 9],
                ..Default::default()
            },
        ];
    }
    cell
}

pub fn run(args: LinkArgs) -> Result<u8> {
    if args.samples == 0 || args.frames == 0 || args.episodes == 0 {
        bail!("--samples, --frames and --episodes must be at least 1");
    }
    crate::up::hosts::link_binary()?;
    let dir = std::env::temp_dir().join(format!("cell-bench-link-{}", std::process::id()));
    cell_shared::paths::create_private_dir(&dir)
        .with_context(|| format!("cannot create {}", dir.display()))?;
    // A prefix of the bench's own, so that what iceoryx2 leaves of its domains
    // (the management segments) can go too.
    let prefix = format!("bl{}_", std::process::id());
    let result = measure(&args, &dir, &prefix);
    let _ = std::fs::remove_dir_all(&dir);
    for host in ["", "vision_"] {
        ipc::remove_management_segment(&format!("{host}{prefix}"));
    }
    let report = result?;
    print(&report);
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(0)
}

fn measure(args: &LinkArgs, dir: &Path, prefix: &str) -> Result<LinkReport> {
    let base = ipc::iox_config_with_prefix(Some(prefix))?;
    let mut sides = Vec::new();
    let mut digests = Vec::new();
    for two in [false, true] {
        let cell = bench_cell(two);
        let label = if two { "two hosts" } else { "one host" };
        eprintln!("link: the cell on {label}, {} episodes …", args.episodes);
        let (run, digest) = run_cell(
            &cell,
            &dir.join(label.replace(' ', "-")),
            prefix,
            args.episodes,
        )?;
        eprintln!("link: round trips on {label} …");
        let probe = Probe::start(&cell, &base, &dir.join(format!("probe-{}", two as u8)))?;
        let collab = probe.round_trips(args.samples, Trip::Collab)?;
        let cmd = probe.round_trips(args.samples, Trip::Command)?;
        let frames = if two {
            eprintln!("link: the largest map frame …");
            probe.frames(args.frames)?
        } else {
            Vec::new()
        };
        drop(probe);
        sides.push((
            Side {
                tasks_done: run.0,
                tasks_total: run.1,
                ticks: run.2,
                ticks_per_second: run.2 as f64 / run.3.max(1e-9),
                collab_rtt_us: collab,
                cmd_rtt_us: cmd,
            },
            frames,
        ));
        digests.push(digest);
    }
    let (two_host, frame_sizes) = sides.pop().expect("two sides");
    let (one_host, _) = sides.pop().expect("two sides");
    let largest_frame_bytes = frame_sizes
        .iter()
        .take_while(|f| f.received == f.sent)
        .last()
        .map_or(0, |f| f.bytes);
    Ok(LinkReport {
        one_host,
        two_host,
        digests_equal: digests[0] == digests[1] && !digests[0].is_empty(),
        largest_frame_bytes,
        frame_sizes,
    })
}

/// Runs `cellctl up --fresh --no-record` on `cell` in `dir`: (tasks done, tasks,
/// ticks, running seconds) and the digest log.
fn run_cell(
    cell: &CellConfig,
    dir: &Path,
    prefix: &str,
    episodes: u32,
) -> Result<((u64, u64, u64, f64), String)> {
    std::fs::create_dir_all(dir)?;
    let file = dir.join("cell.toml");
    std::fs::write(&file, cell.to_toml())?;
    let summary = dir.join("summary.json");
    let state = dir.join("state");
    let mut child = Command::new(std::env::current_exe()?)
        .args(["up", "--fresh", "--quiet", "--no-record", "--episodes"])
        .arg(episodes.to_string())
        .arg("--summary")
        .arg(&summary)
        .arg(&file)
        .env(cell_shared::paths::STATE_DIR_ENV, &state)
        .env(ipc::PREFIX_ENV, prefix)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .context("cannot start cellctl up")?;
    let deadline = Instant::now() + Duration::from_secs(1200);
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break s;
        }
        if Instant::now() > deadline {
            // Our own child, by pid.
            let _ =
                cell_shared::signals::send(child.id() as i32, cell_shared::signals::Signal::TERM);
            let _ = child.wait();
            bail!("a cell of the bench ran past 1200 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    if !status.success() {
        bail!("cellctl up failed ({status}); see {}", dir.display());
    }
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&summary)?)?;
    let u = |k: &str| s[k].as_u64().unwrap_or(0);
    let digests_file = CellPaths::new(&state, &cell.name)
        .run_dir()
        .join("sim-digests.log");
    let digests = std::fs::read_to_string(&digests_file)
        .with_context(|| format!("cannot read {}", digests_file.display()))?;
    Ok((
        (
            u("tasks_done"),
            u("tasks_total"),
            u("ticks"),
            s["running_seconds"].as_f64().unwrap_or(0.0),
        ),
        digests,
    ))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Trip {
    Collab,
    Command,
}

/// The echo (in the first host's domain, on a thread of its own) and the
/// pinger's domain, joined by links when there are two hosts.
struct Probe {
    cell: CellConfig,
    /// The first host's domain and the pinger's.
    first: Config,
    pinger: Config,
    stop: Arc<AtomicBool>,
    echo: Option<std::thread::JoinHandle<Result<()>>>,
    links: Vec<ChildProc>,
    _hosts: Option<Hosts>,
}

impl Probe {
    fn start(cell: &CellConfig, base: &Config, dir: &Path) -> Result<Self> {
        cell_shared::paths::create_private_dir(dir)?;
        let base = base.clone();
        let pinger = ipc::host_config(&base, cell, cell.host_index_of(PINGER))?;
        let hosts = Hosts::prepare(cell, &base, dir, None)?;
        let mut links = Vec::new();
        if let Some(h) = &hosts {
            let paths = CellPaths::new(dir, &cell.name);
            std::fs::create_dir_all(paths.run_dir())?;
            for spec in h.link_specs(cell, &paths) {
                links.push(ChildProc::spawn(
                    &spec.name,
                    &spec.program,
                    &spec.args,
                    &spec.env,
                    &spec.log,
                    None,
                )?);
            }
        }
        let stop = Arc::new(AtomicBool::new(false));
        let echo = {
            let (cell, stop, base) = (cell.clone(), stop.clone(), base.clone());
            std::thread::spawn(move || echo(&cell, &base, &stop))
        };
        Ok(Self {
            cell: cell.clone(),
            first: base,
            pinger,
            stop,
            echo: Some(echo),
            links,
            _hosts: hosts,
        })
    }

    /// `samples` round trips of `trip` (after a tenth as many, and whatever
    /// the links need to join); their p50 and p99 in µs.
    fn round_trips(&self, samples: usize, trip: Trip) -> Result<Quantiles> {
        let services = CellServices::new(&self.cell);
        let node = ipc::create_node(&self.pinger, &self.cell.name, "bench-pinger")?;
        let collab_out = Outlet::<Collab>::open(&node, &services)?;
        let collab_in = Inlet::<Collab>::open(&node, &services)?;
        let cmd_out = Outlet::<ActuatorCmd>::open(&node, &services)?;
        let feedback_in = Inlet::<ActuatorFeedback>::open(&node, &services)?;
        let send = |seq: u64| -> Result<()> {
            let header = Header::new(PINGER, seq, 0, monotonic_ns());
            match trip {
                Trip::Collab => collab_out.send(Collab {
                    header,
                    ..Default::default()
                })?,
                Trip::Command => {
                    cmd_out.send(ActuatorCmd::new(header, PINGER, CommandKind::Noop))?
                }
            }
            Ok(())
        };
        // Whether the answer to `seq` came within `wait`.
        let answered = |seq: u64, wait: Duration| -> Result<bool> {
            let deadline = Instant::now() + wait;
            loop {
                let listener = match trip {
                    Trip::Collab => &collab_in.listener,
                    Trip::Command => &feedback_in.listener,
                };
                let mut got = false;
                match trip {
                    Trip::Collab => {
                        while let Some(c) = collab_in.receive()? {
                            got |= c.header.sender == ECHO && c.header.seq == seq;
                        }
                    }
                    Trip::Command => {
                        while let Some(f) = feedback_in.receive()? {
                            got |= f.cmd_sender == PINGER && f.cmd_seq == seq;
                        }
                    }
                }
                if got {
                    return Ok(true);
                }
                let left = deadline.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    return Ok(false);
                }
                // As every agent of a cell over several hosts does: the link may
                // publish without a wake-up.
                let _ = listener.timed_wait(|_| {}, left.min(ipc::LINK_POLL));
            }
        };
        // The links discover services every 100 ms: ask until answered.
        let joined = Instant::now() + JOIN_TIMEOUT;
        let mut seq = 1u64 << 40;
        loop {
            seq += 1;
            send(seq)?;
            if answered(seq, Duration::from_millis(200))? {
                break;
            }
            if Instant::now() > joined {
                bail!("no answer over the link within {JOIN_TIMEOUT:?}: see the link logs");
            }
        }
        let warmup = samples / 10;
        let mut rtt = Vec::with_capacity(samples);
        for i in 0..(warmup + samples) as u64 {
            let t0 = monotonic_ns();
            send(i)?;
            if !answered(i, LOST_AFTER)? {
                bail!("round trip {i} lost ({LOST_AFTER:?} without an answer)");
            }
            if i as usize >= warmup {
                rtt.push((monotonic_ns() - t0) as f64 / 1_000.0);
            }
        }
        Ok(Quantiles {
            p50: quantile(&rtt, 0.5).unwrap_or(f64::NAN),
            p99: quantile(&rtt, 0.99).unwrap_or(f64::NAN),
        })
    }

    /// Maps of every size of [`FRAME_SIZES`] from the first host to the
    /// pinger's, `count` of each, each waited for before the next.
    fn frames(&self, count: usize) -> Result<Vec<FrameSize>> {
        let services = CellServices::new(&self.cell);
        let sender = ipc::create_node(&self.first, &self.cell.name, "bench-maps")?;
        let out = SliceOutlet::<MapHeader>::open(
            &sender,
            &services,
            *FRAME_SIZES.last().expect("sizes"),
        )?;
        let node = ipc::create_node(&self.pinger, &self.cell.name, "bench-map-reader")?;
        let inlet = SliceInlet::<MapHeader>::open(&node, &services)?;
        let mut out_sizes = Vec::new();
        let mut seq = 0u64;
        for &bytes in &FRAME_SIZES {
            let mut received = 0;
            for _ in 0..count {
                seq += 1;
                let fill = (seq % 251) as u8;
                let header = MapHeader {
                    header: Header::new(0, seq, 0, monotonic_ns()),
                    ..Default::default()
                };
                if out.send(header, &vec![fill; bytes]).is_err() {
                    continue;
                }
                let deadline = Instant::now() + Duration::from_secs(2);
                'wait: while Instant::now() < deadline {
                    while let Some(s) = inlet.receive()? {
                        let p = s.payload();
                        if s.user_header().header.seq == seq
                            && p.len() == bytes
                            && p.first() == Some(&fill)
                            && p.last() == Some(&fill)
                        {
                            received += 1;
                            break 'wait;
                        }
                    }
                    let _ = inlet.listener.timed_wait(|_| {}, ipc::LINK_POLL);
                }
            }
            out_sizes.push(FrameSize {
                bytes,
                sent: count,
                received,
            });
        }
        Ok(out_sizes)
    }
}

impl Drop for Probe {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(e) = self.echo.take() {
            match e.join() {
                Ok(Err(e)) => eprintln!("link: the echo failed: {e:#}"),
                Err(_) => eprintln!("link: the echo panicked"),
                Ok(Ok(())) => {}
            }
        }
        crate::children::stop(
            &mut self.links.iter_mut().collect::<Vec<_>>(),
            Duration::from_secs(5),
        );
    }
}

/// The first host's side: answers the pinger's collaboration frames and
/// commands until `stop`.
fn echo(cell: &CellConfig, config: &Config, stop: &AtomicBool) -> Result<()> {
    let services = CellServices::new(cell);
    let node = ipc::create_node(config, &cell.name, "bench-echo")?;
    let collab_in = Inlet::<Collab>::open(&node, &services)?;
    let collab_out = Outlet::<Collab>::open(&node, &services)?;
    let cmd_in = Inlet::<ActuatorCmd>::open(&node, &services)?;
    let feedback_out = Outlet::<ActuatorFeedback>::open(&node, &services)?;
    let waitset = ipc::waitset()?;
    let _a = waitset
        .attach_notification(&collab_in.listener)
        .map_err(|e| anyhow!("cannot attach: {e:?}"))?;
    let _b = waitset
        .attach_notification(&cmd_in.listener)
        .map_err(|e| anyhow!("cannot attach: {e:?}"))?;
    let _t = waitset
        .attach_interval(ipc::LINK_POLL)
        .map_err(|e| anyhow!("cannot attach: {e:?}"))?;
    let mut failed = None;
    let result = waitset.wait_and_process(|_| {
        let _ = collab_in.clear_events();
        let _ = cmd_in.clear_events();
        let answer = || -> Result<()> {
            while let Some(c) = collab_in.receive()? {
                if c.header.sender == PINGER {
                    collab_out.send(Collab {
                        header: Header::new(ECHO, c.header.seq, 0, monotonic_ns()),
                        ..Default::default()
                    })?;
                }
            }
            while let Some(c) = cmd_in.receive()? {
                if c.header.sender == PINGER {
                    feedback_out.send(ActuatorFeedback {
                        header: Header::new(
                            cell_shared::frames::SIM_SENDER,
                            c.header.seq,
                            0,
                            monotonic_ns(),
                        ),
                        robot: PINGER,
                        cmd_seq: c.header.seq,
                        cmd_sender: PINGER,
                        ..Default::default()
                    })?;
                }
            }
            Ok(())
        };
        if let Err(e) = answer() {
            failed = Some(e);
            return CallbackProgression::Stop;
        }
        if stop.load(Ordering::Relaxed) {
            CallbackProgression::Stop
        } else {
            CallbackProgression::Continue
        }
    });
    if let Some(e) = failed {
        return Err(e);
    }
    result
        .map(|_| ())
        .map_err(|e| anyhow!("the echo's wait failed: {e:?}"))
}

fn print(r: &LinkReport) {
    let ratio = |a: f64, b: f64| b / a;
    println!("link: the default cell, lockstep, robot 3 and the fixture on a second host");
    println!(
        "{:<26} {:>12} {:>12} {:>9}",
        "", "one host", "two hosts", "two/one"
    );
    let (o, t) = (&r.one_host, &r.two_host);
    println!(
        "{:<26} {:>12} {:>12}",
        "tasks done",
        format!("{}/{}", o.tasks_done, o.tasks_total),
        format!("{}/{}", t.tasks_done, t.tasks_total)
    );
    println!(
        "{:<26} {:>12.0} {:>12.0} {:>9.3}",
        "ticks a second",
        o.ticks_per_second,
        t.ticks_per_second,
        ratio(o.ticks_per_second, t.ticks_per_second)
    );
    for (name, a, b) in [
        (
            "collab round trip p50 µs",
            o.collab_rtt_us.p50,
            t.collab_rtt_us.p50,
        ),
        (
            "collab round trip p99 µs",
            o.collab_rtt_us.p99,
            t.collab_rtt_us.p99,
        ),
        ("cmd→feedback p50 µs", o.cmd_rtt_us.p50, t.cmd_rtt_us.p50),
        ("cmd→feedback p99 µs", o.cmd_rtt_us.p99, t.cmd_rtt_us.p99),
    ] {
        println!("{name:<26} {a:>12.1} {b:>12.1} {:>9.1}", ratio(a, b));
    }
    println!(
        "digests equal: {} ({} ticks against {})",
        r.digests_equal, o.ticks, t.ticks
    );
    for f in &r.frame_sizes {
        println!(
            "map frame {:>8} bytes over the link: {}/{} arrived",
            f.bytes, f.received, f.sent
        );
    }
    println!(
        "largest map frame carried without loss: {} bytes",
        r.largest_frame_bytes
    );
}
