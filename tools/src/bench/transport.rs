//! `cellctl bench transport`: one-way latency of a frame from one process to
//! another over the cell's own `vision/map` service and frame type (event-driven
//! wake-up and busy-poll), and the same bytes over a Unix domain socket, in one run.
//! The clock starts once the payload is written (into the loaned sample; into the
//! sender's buffer) and stops when the receiver holds the frame and has read its
//! header and its last byte. Both processes read CLOCK_MONOTONIC, one clock for the
//! machine. The receiver acknowledges each frame before the next is sent, so no
//! frame waits behind another.
//!
//! Then it runs the default cell, lets its episodes end, and measures the CPU time
//! of all its processes over 10 s of idling.

use super::median;
use super::semaphore_service::SemaphoreTopic;
use crate::children;
use anyhow::{bail, Context, Result};
use cell_shared::clock::monotonic_ns;
use cell_shared::config::CellConfig;
use cell_shared::frames::{Header, MapHeader, SimPhase, SimState};
use cell_shared::ipc::{self, Inlet, SliceInlet, SliceOutlet};
use cell_shared::services::CellServices;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use serde::Serialize;
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SIZES: [usize; 3] = [64, 64 * 1024, 1024 * 1024];
const HEADER: usize = std::mem::size_of::<MapHeader>();
const ACK_TIMEOUT: Duration = Duration::from_secs(10);

#[derive(Debug, clap::Args)]
pub struct TransportArgs {
    /// Write the results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Frames per repetition.
    #[arg(long, default_value_t = 2000, value_parser = super::args::count::<usize>)]
    pub samples: usize,
    /// Repetitions of each measurement (medians are reported).
    #[arg(long, default_value_t = 5, value_parser = super::args::count::<usize>)]
    pub reps: usize,
    /// Seconds of idling to measure the cell's CPU over (0 skips it).
    #[arg(long, default_value_t = 10)]
    pub idle_seconds: u64,
    /// Pause between an acknowledgement and the next frame, in µs (spinning, so
    /// the sender stays busy the way it is while it writes a big frame).
    #[arg(long, default_value_t = 0)]
    pub gap_us: u64,
    /// Only these sizes in bytes (comma-separated; default 64, 65536, 1048576;
    /// 1 to 64 MiB).
    #[arg(long, value_delimiter = ',', value_parser = frame_size)]
    pub sizes: Vec<usize>,
    /// Where sender and receiver run (comma-separated). Placements other than
    /// `free` are measured at the smallest and the largest size only.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "free,apart,same"
    )]
    pub placements: Vec<Placement>,
}

/// The largest frame the bench sends (the socket's side holds it in memory).
const MAX_FRAME: usize = 64 << 20;

fn frame_size(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(n) if (1..=MAX_FRAME).contains(&n) => Ok(n),
        _ => Err(format!(
            "{text:?}: expected a frame size in bytes, 1 to {MAX_FRAME} (64 MiB)"
        )),
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// iceoryx2, the receiver blocks in a WaitSet on the companion event (the
    /// wait every agent of the cell uses).
    IoxWaitset,
    /// iceoryx2, the receiver blocks in the listener's own timed wait.
    IoxListener,
    /// iceoryx2, the receiver spins on receive.
    IoxPoll,
    /// iceoryx2 with a service type of our own whose event is a semaphore in
    /// shared memory (a futex) instead of a unix datagram socket; the receiver
    /// blocks in the listener's blocking wait.
    IoxSemaphore,
    /// A Unix domain stream socket.
    Uds,
}

#[derive(Debug, clap::Args)]
pub struct PeerArgs {
    #[arg(long, value_enum)]
    pub mode: Mode,
    #[arg(long, value_parser = frame_size)]
    pub bytes: usize,
    #[arg(long)]
    pub samples: usize,
    #[arg(long)]
    pub cell: String,
    #[arg(long)]
    pub socket: Option<PathBuf>,
    /// Run on this CPU only.
    #[arg(long)]
    pub cpu: Option<usize>,
}

/// Where the two processes of a measurement run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Placement {
    /// Wherever the scheduler puts them.
    Free,
    /// Sender on the first CPU this process may use, receiver on the second:
    /// every wake-up crosses CPUs.
    Apart,
    /// Both on the first: the receiver is woken on the sender's CPU.
    Same,
}

impl Placement {
    /// (sender CPU, receiver CPU) among the CPUs this process may use; `None`
    /// when the placement cannot be made (one CPU allowed, for `apart`).
    fn cpus(self, allowed: &[usize]) -> Option<(Option<usize>, Option<usize>)> {
        match self {
            Placement::Free => Some((None, None)),
            Placement::Apart => Some((Some(*allowed.first()?), Some(*allowed.get(1)?))),
            Placement::Same => Some((Some(*allowed.first()?), Some(*allowed.first()?))),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub transport: &'static str,
    pub wake: &'static str,
    pub placement: Placement,
    pub bytes: usize,
    /// Medians over the repetitions of each repetition's p50 and p99.
    pub p50_us: f64,
    pub p99_us: f64,
    pub reps: usize,
    pub samples: usize,
}

/// A cell sized for the bench: one sender, one receiver.
fn bench_cell(name: &str) -> CellConfig {
    let mut cell = CellConfig::default_cell();
    cell.name = name.to_string();
    cell.agents.truncate(1);
    cell.ipc.inspectors = 0;
    cell.ipc.buffer = 2;
    cell
}

struct IoxSide {
    node: Node<ipc::Ipc>,
    services: CellServices,
}

impl IoxSide {
    fn new(cell: &str, process: &str) -> Result<Self> {
        let config = ipc::iox_config()?;
        let c = bench_cell(cell);
        Ok(Self {
            node: ipc::create_node(&config, cell, process)?,
            services: CellServices::new(&c),
        })
    }

    fn ack_event(&self) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Ipc>> {
        let name = ServiceName::new(&format!("cell/{}/bench/ack", self.services.cell))
            .map_err(|e| anyhow::anyhow!("bad service name: {e:?}"))?;
        self.node
            .service_builder(&name)
            .event()
            .open_or_create()
            .map_err(|e| anyhow::anyhow!("cannot open the ack event: {e:?}"))
    }

    /// The receiver's end of the acknowledgements, the first one (ready) sent.
    /// (A port keeps its service: the factory may go.)
    fn ready_notifier(&self) -> Result<Notifier<ipc::Ipc>> {
        let notifier = self
            .ack_event()?
            .notifier_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        notifier.notify().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        Ok(notifier)
    }
}

fn wait_ack(listener: &Listener<ipc::Ipc>) -> Result<()> {
    let mut got = false;
    let deadline = Instant::now() + ACK_TIMEOUT;
    while !got {
        listener
            .timed_wait(|_| got = true, Duration::from_millis(200))
            .map_err(|e| anyhow::anyhow!("waiting for the ack: {e:?}"))?;
        if !got && Instant::now() > deadline {
            bail!("the receiver did not answer within {ACK_TIMEOUT:?}");
        }
    }
    Ok(())
}

fn spawn_peer(
    mode: Mode,
    bytes: usize,
    samples: usize,
    cell: &str,
    socket: Option<&std::path::Path>,
    cpu: Option<usize>,
) -> Result<std::process::Child> {
    let exe = std::env::current_exe()?;
    let mut cmd = Command::new(exe);
    cmd.args([
        "bench",
        "transport-peer",
        "--bytes",
        &bytes.to_string(),
        "--samples",
        &samples.to_string(),
        "--cell",
        cell,
    ])
    .args(cpu.map(|c| format!("--cpu={c}")))
    .arg("--mode")
    .arg(match mode {
        Mode::IoxWaitset => "iox-waitset",
        Mode::IoxListener => "iox-listener",
        Mode::IoxPoll => "iox-poll",
        Mode::IoxSemaphore => "iox-semaphore",
        Mode::Uds => "uds",
    })
    .stdout(Stdio::piped())
    .stderr(Stdio::inherit());
    if let Some(s) = socket {
        cmd.arg("--socket").arg(s);
    }
    cmd.spawn().context("cannot start the receiving process")
}

/// The receiving process; killed (by its pid: it is our child) if the
/// measurement fails before its report is collected.
struct Peer(Option<std::process::Child>);

impl Drop for Peer {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn collect(mut peer: Peer) -> Result<Vec<u64>> {
    let child = peer
        .0
        .take()
        .context("the receiver was already collected")?;
    let out = child.wait_with_output()?;
    if !out.status.success() {
        bail!(
            "the receiving process failed: {}",
            children::describe_exit(&out.status)
        );
    }
    let lat: Vec<u64> =
        serde_json::from_slice(&out.stdout).context("the receiver's report is not JSON")?;
    Ok(lat)
}

/// One repetition over iceoryx2; returns the receiver's latencies (ns).
fn run_iox(
    mode: Mode,
    bytes: usize,
    samples: usize,
    rep: usize,
    gap: Duration,
    cpu: Option<usize>,
) -> Result<Vec<u64>> {
    let cell = format!("bench-{}-{rep}", std::process::id());
    let side = IoxSide::new(&cell, "sender")?;
    // The frames go over the cell's own topic, or for the semaphore row over a
    // [`SemaphoreTopic`]; the acknowledgements over the cell's kind of event in
    // every row.
    if mode == Mode::IoxSemaphore {
        let topic = SemaphoreTopic::open(&cell, "sender-semaphore")?;
        let (publisher, notifier) = topic.publisher(bytes)?;
        return exchange(&side, mode, bytes, samples, gap, cpu, |i, measured| {
            send_frame(&publisher, bytes, i, measured)?;
            notifier
                .notify()
                .map_err(|e| anyhow::anyhow!("notify: {e:?}"))?;
            Ok(())
        });
    }
    let out = SliceOutlet::<MapHeader>::open(&side.node, &side.services, bytes)?;
    exchange(&side, mode, bytes, samples, gap, cpu, |i, measured| {
        send_frame(&out.publisher, bytes, i, measured)?;
        if mode != Mode::IoxPoll {
            out.notify()?;
        }
        Ok(())
    })
}

/// Starts the receiver of `mode`, then sends each frame with `send` (frame
/// number, whether it is measured) and waits for its acknowledgement.
fn exchange(
    side: &IoxSide,
    mode: Mode,
    bytes: usize,
    samples: usize,
    gap: Duration,
    cpu: Option<usize>,
    mut send: impl FnMut(usize, bool) -> Result<()>,
) -> Result<Vec<u64>> {
    let ack_listener = side
        .ack_event()?
        .listener_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let cell = &side.services.cell;
    let peer = Peer(Some(spawn_peer(mode, bytes, samples, cell, None, cpu)?));
    wait_ack(&ack_listener)?; // the receiver is ready
    let warmup = samples / 10;
    for i in 0..warmup + samples {
        spin(gap);
        send(i, i >= warmup)?;
        wait_ack(&ack_listener)?;
    }
    collect(peer)
}

/// Frame `i` of `bytes` bytes, stamped once written; `measured` is false
/// during the warm-up (the receiver reads it from the header's sender field).
fn send_frame<S: iceoryx2::service::Service>(
    publisher: &iceoryx2::port::publisher::Publisher<S, [u8], MapHeader>,
    bytes: usize,
    i: usize,
    measured: bool,
) -> Result<()> {
    let fill = (i % 251) as u8;
    let mut sample = publisher
        .loan_slice_uninit(bytes)
        .map_err(|e| anyhow::anyhow!("loan: {e:?}"))?
        .write_from_fn(|_| fill);
    *sample.user_header_mut() = MapHeader {
        header: Header::new(u32::from(measured), i as u64, 0, monotonic_ns()),
        episode: 0,
        width: 1,
        height: 1,
        map_seq: i as u64,
    };
    sample.send().map_err(|e| anyhow::anyhow!("send: {e:?}"))?;
    Ok(())
}

/// The receiver's clock stops: the frame is held and its last byte read.
/// Returns the latency (ns) of a measured frame, `None` during the warm-up.
fn frame_latency(header: &MapHeader, payload: &[u8]) -> Option<u64> {
    let last = payload[payload.len() - 1];
    let now = monotonic_ns();
    std::hint::black_box(last);
    (header.header.sender == 1).then(|| now.saturating_sub(header.header.stamp_ns))
}

/// One repetition over a Unix domain socket.
fn run_uds(
    bytes: usize,
    samples: usize,
    rep: usize,
    gap: Duration,
    cpu: Option<usize>,
) -> Result<Vec<u64>> {
    let dir = std::env::temp_dir().join(format!("cell-bench-{}-{rep}", std::process::id()));
    cell_shared::paths::create_private_dir(&dir)?;
    let path = dir.join("sock");
    let _ = std::fs::remove_file(&path);
    let listener =
        UnixListener::bind(&path).with_context(|| format!("cannot bind {}", path.display()))?;
    let peer =
        spawn_peer(Mode::Uds, bytes, samples, "uds", Some(&path), cpu).map(|c| Peer(Some(c)));
    let accepted = peer.and_then(|peer| {
        listener.set_nonblocking(true)?;
        let deadline = Instant::now() + ACK_TIMEOUT;
        loop {
            match listener.accept() {
                Ok((stream, _)) => {
                    stream.set_nonblocking(false)?;
                    return Ok((peer, stream));
                }
                Err(e)
                    if e.kind() == std::io::ErrorKind::WouldBlock && Instant::now() < deadline =>
                {
                    std::thread::sleep(Duration::from_millis(5));
                }
                Err(e) => return Err(anyhow::anyhow!("the receiver did not connect: {e}")),
            }
        }
    });
    let _ = std::fs::remove_dir_all(&dir);
    let (peer, mut stream) = accepted?;
    stream.set_read_timeout(Some(ACK_TIMEOUT))?;
    let mut buf = vec![0u8; HEADER + bytes];
    let mut ack = [0u8; 1];
    let warmup = samples / 10;
    for i in 0..warmup + samples {
        spin(gap);
        let fill = (i % 251) as u8;
        buf[HEADER..].fill(fill);
        let measured = i >= warmup;
        let header = Header::new(u32::from(measured), i as u64, 0, monotonic_ns());
        write_header(&mut buf, &header);
        stream.write_all(&buf)?;
        stream.read_exact(&mut ack)?;
    }
    drop(stream);
    collect(peer)
}

/// Busy-waits `gap` (a sleep would idle the sender's core too).
fn spin(gap: Duration) {
    if gap.is_zero() {
        return;
    }
    let t0 = Instant::now();
    while t0.elapsed() < gap {
        std::hint::spin_loop();
    }
}

fn write_header(buf: &mut [u8], h: &Header) {
    buf[0..4].copy_from_slice(&h.contract_version.to_le_bytes());
    buf[4..8].copy_from_slice(&h.sender.to_le_bytes());
    buf[8..16].copy_from_slice(&h.seq.to_le_bytes());
    buf[16..24].copy_from_slice(&h.tick.to_le_bytes());
    buf[24..32].copy_from_slice(&h.stamp_ns.to_le_bytes());
}

fn read_header(buf: &[u8]) -> Header {
    let u32_at = |i: usize| u32::from_le_bytes([buf[i], buf[i + 1], buf[i + 2], buf[i + 3]]);
    let u64_at = |i: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&buf[i..i + 8]);
        u64::from_le_bytes(b)
    };
    Header {
        contract_version: u32_at(0),
        sender: u32_at(4),
        seq: u64_at(8),
        tick: u64_at(16),
        stamp_ns: u64_at(24),
    }
}

/// The receiving process: measures each frame's latency, acknowledges it, and
/// prints the latencies (ns) as JSON at the end.
pub fn peer(args: PeerArgs) -> Result<u8> {
    if let Some(c) = args.cpu {
        crate::affinity::pin(&[c])?;
    }
    let warmup = args.samples / 10;
    let total = warmup + args.samples;
    let mut latencies = Vec::with_capacity(args.samples);
    match args.mode {
        Mode::Uds => {
            let path = args.socket.context("--socket is needed for uds")?;
            let mut stream = UnixStream::connect(&path)?;
            stream.set_read_timeout(Some(ACK_TIMEOUT))?;
            let mut buf = vec![0u8; HEADER + args.bytes];
            for _ in 0..total {
                stream.read_exact(&mut buf)?;
                let h = read_header(&buf);
                let last = buf[buf.len() - 1];
                let now = monotonic_ns();
                std::hint::black_box(last);
                if h.sender == 1 {
                    latencies.push(now.saturating_sub(h.stamp_ns));
                }
                stream.write_all(&[1])?;
            }
        }
        Mode::IoxSemaphore => {
            // Its wait has no timeout: a SIGTERM (sent when the bench dies)
            // interrupts it (`sem_wait` is never restarted after a signal
            // handler), and the process ends, removing its ports.
            ipc::note_termination_requests();
            // SAFETY: prctl with integer arguments, on this process only.
            unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) };
            if std::os::unix::process::parent_id() == 1 {
                bail!("the bench that started this receiver is gone");
            }
            let side = IoxSide::new(&args.cell, "receiver")?;
            let topic = SemaphoreTopic::open(&args.cell, "receiver-semaphore")?;
            let (subscriber, listener) = topic.subscriber()?;
            let ack_notifier = side.ready_notifier()?;
            let mut got = 0;
            while got < total {
                // Blocks until notified or terminated (the sender that started
                // this process kills it, by pid, if it fails first).
                if ipc::termination_requested() {
                    bail!("terminated");
                }
                listener
                    .blocking_wait(|_| {})
                    .map_err(|e| anyhow::anyhow!("wait: {e:?}"))?;
                while let Some(s) = subscriber
                    .receive()
                    .map_err(|e| anyhow::anyhow!("receive: {e:?}"))?
                {
                    latencies.extend(frame_latency(s.user_header(), s.payload()));
                    drop(s);
                    got += 1;
                    ack_notifier
                        .notify()
                        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
                }
            }
        }
        Mode::IoxWaitset | Mode::IoxListener | Mode::IoxPoll => {
            let side = IoxSide::new(&args.cell, "receiver")?;
            let inlet = SliceInlet::<MapHeader>::open(&side.node, &side.services)?;
            let ack_notifier = side.ready_notifier()?;
            let waitset = ipc::waitset()?;
            let _guard = waitset
                .attach_notification(&inlet.listener)
                .map_err(|e| anyhow::anyhow!("cannot attach: {e:?}"))?;
            let mut got = 0;
            let mut last_frame = Instant::now();
            while got < total {
                if last_frame.elapsed() > ACK_TIMEOUT {
                    bail!("no frame from the sender for {ACK_TIMEOUT:?}: giving up");
                }
                match args.mode {
                    Mode::IoxListener => {
                        inlet
                            .listener
                            .timed_wait(|_| {}, ACK_TIMEOUT)
                            .map_err(|e| anyhow::anyhow!("wait: {e:?}"))?;
                    }
                    Mode::IoxWaitset => {
                        // As an agent waits: the WaitSet wakes, the listener is
                        // cleared, the samples taken.
                        waitset
                            .wait_and_process_once_with_timeout(
                                |_| CallbackProgression::Continue,
                                ACK_TIMEOUT,
                            )
                            .map_err(|e| anyhow::anyhow!("wait: {e:?}"))?;
                        inlet.clear_events()?;
                    }
                    Mode::IoxPoll | Mode::IoxSemaphore | Mode::Uds => {}
                }
                while let Some(s) = inlet.receive()? {
                    latencies.extend(frame_latency(s.user_header(), s.payload()));
                    drop(s);
                    got += 1;
                    last_frame = Instant::now();
                    ack_notifier
                        .notify()
                        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
                }
            }
        }
    }
    println!("{}", serde_json::to_string(&latencies)?);
    Ok(0)
}

fn percentile(sorted: &[u64], p: f64) -> f64 {
    let v: Vec<f64> = sorted.iter().map(|&x| x as f64).collect();
    crate::stats::quantile_of_sorted(&v, p).unwrap_or(f64::NAN)
}

/// One row; `None` when the placement cannot be made on the CPUs `allowed`.
fn measure(
    mode: Mode,
    placement: Placement,
    allowed: &[usize],
    bytes: usize,
    samples: usize,
    reps: usize,
    gap: Duration,
) -> Result<Option<Row>> {
    let Some((sender, receiver)) = placement.cpus(allowed) else {
        return Ok(None);
    };
    let (mut p50s, mut p99s) = (Vec::new(), Vec::new());
    if let Some(c) = sender {
        crate::affinity::pin(&[c])?;
    }
    let result = (|| -> Result<()> {
        for rep in 0..reps {
            let mut lat = match mode {
                Mode::Uds => run_uds(bytes, samples, rep, gap, receiver)?,
                _ => run_iox(mode, bytes, samples, rep, gap, receiver)?,
            };
            lat.sort_unstable();
            p50s.push(percentile(&lat, 0.50) / 1000.0);
            p99s.push(percentile(&lat, 0.99) / 1000.0);
        }
        Ok(())
    })();
    // Back on every CPU this process was given.
    crate::affinity::pin(allowed)?;
    result?;
    let (transport, wake) = match mode {
        Mode::IoxWaitset => ("iceoryx2", "waitset"),
        Mode::IoxListener => ("iceoryx2", "listener"),
        Mode::IoxPoll => ("iceoryx2", "busy-poll"),
        Mode::IoxSemaphore => ("iceoryx2", "semaphore"),
        Mode::Uds => ("uds", "blocking-read"),
    };
    Ok(Some(Row {
        transport,
        wake,
        placement,
        bytes,
        p50_us: median(p50s),
        p99_us: median(p99s),
        reps,
        samples,
    }))
}

#[derive(Debug, Serialize)]
struct Report {
    rows: Vec<Row>,
    ratios: serde_json::Map<String, serde_json::Value>,
    idle_cpu_percent: Option<f64>,
    idle_seconds: u64,
    machine_cores: usize,
}

/// Runs the whole benchmark.
pub fn run(args: TransportArgs) -> Result<u8> {
    let mut rows = Vec::new();
    let sizes = if args.sizes.is_empty() {
        SIZES.to_vec()
    } else {
        args.sizes.clone()
    };
    let gap = Duration::from_micros(args.gap_us);
    let allowed = crate::affinity::allowed_cpus()?;
    for &bytes in &sizes {
        // Fewer frames of a mebibyte: the copies, not the count, are what is measured.
        let samples = if bytes >= 1 << 20 {
            args.samples.div_ceil(4).max(50)
        } else {
            args.samples
        };
        for &placement in &args.placements {
            let ends = [sizes.iter().min(), sizes.iter().max()];
            if placement != Placement::Free && !ends.contains(&Some(&bytes)) {
                continue;
            }
            for mode in [
                Mode::IoxWaitset,
                Mode::IoxListener,
                Mode::IoxPoll,
                Mode::IoxSemaphore,
                Mode::Uds,
            ] {
                let Some(row) = measure(mode, placement, &allowed, bytes, samples, args.reps, gap)?
                else {
                    eprintln!("{placement:?}: needs two CPUs this process may use; skipped");
                    continue;
                };
                eprintln!(
                    "{:>9} {:>13} {:>6?} {:>8} B   p50 {:>9.2} us   p99 {:>9.2} us",
                    row.transport, row.wake, row.placement, row.bytes, row.p50_us, row.p99_us
                );
                rows.push(row);
            }
        }
    }
    let p50_at = |t: &str, w: &str, b: usize, at: Placement| {
        rows.iter()
            .find(|r| r.transport == t && r.wake == w && r.bytes == b && r.placement == at)
            .map_or(f64::NAN, |r| r.p50_us)
    };
    let p50 = |t: &str, w: &str, b: usize| p50_at(t, w, b, Placement::Free);
    let mib = 1 << 20;
    let mut ratios = serde_json::Map::new();
    // "iceoryx2" is the wait the agents use: a WaitSet.
    let r1 = p50("uds", "blocking-read", mib) / p50("iceoryx2", "waitset", mib);
    let r2 = p50("iceoryx2", "waitset", mib) / p50("iceoryx2", "waitset", 64);
    let r3 = p50("uds", "blocking-read", mib) / p50("iceoryx2", "busy-poll", mib);
    let r4 = p50("uds", "blocking-read", 64) / p50("iceoryx2", "waitset", 64);
    ratios.insert("iox_vs_uds_1MiB".into(), serde_json::json!(r1));
    ratios.insert("iox_1MiB_vs_64B".into(), serde_json::json!(r2));
    ratios.insert("iox_poll_vs_uds_1MiB".into(), serde_json::json!(r3));
    ratios.insert("iox_vs_uds_64B".into(), serde_json::json!(r4));
    for (at, name) in [(Placement::Apart, "apart"), (Placement::Same, "same")] {
        for (bytes, size) in [(64, "64B"), (mib, "1MiB")] {
            let r = p50_at("uds", "blocking-read", bytes, at)
                / p50_at("iceoryx2", "waitset", bytes, at);
            if r.is_finite() {
                ratios.insert(format!("iox_vs_uds_{size}_{name}"), serde_json::json!(r));
            }
        }
    }
    let idle = if args.idle_seconds > 0 {
        Some(idle_cpu(Duration::from_secs(args.idle_seconds))?)
    } else {
        None
    };
    println!();
    println!("| transport | wake | placement | bytes | p50 µs | p99 µs |");
    println!("|---|---|---|---:|---:|---:|");
    for r in &rows {
        println!(
            "| {} | {} | {:?} | {} | {:.2} | {:.2} |",
            r.transport, r.wake, r.placement, r.bytes, r.p50_us, r.p99_us
        );
    }
    println!();
    // A ratio whose sizes this run did not measure is said so, not printed as NaN.
    let shown = |v: f64| match v.is_finite() {
        true => format!("{v:.2}"),
        false => "n/a (its sizes were not measured)".to_string(),
    };
    println!(
        "iox_vs_uds_64B   = {}   (UDS p50 / iceoryx2 waitset p50 at 64 B; target >= 0.5)",
        shown(r4)
    );
    println!(
        "iox_vs_uds_1MiB  = {}   (UDS p50 / iceoryx2 waitset p50 at 1 MiB; target >= 30)",
        shown(r1)
    );
    println!(
        "iox_1MiB_vs_64B  = {}   (iceoryx2 waitset p50 1 MiB / 64 B; target <= 2)",
        shown(r2)
    );
    for key in [
        "iox_vs_uds_64B_apart",
        "iox_vs_uds_1MiB_apart",
        "iox_vs_uds_64B_same",
        "iox_vs_uds_1MiB_same",
    ] {
        if let Some(v) = ratios.get(key).and_then(|v| v.as_f64()) {
            println!("{key} = {v:.2}   (sender and receiver pinned: apart, a wake-up across CPUs; same, on one)");
        }
    }
    if let Some(cpu) = idle {
        println!("idle_cpu_percent = {cpu:.3}   (all processes of the idle default cell, % of one core over {} s; target < 2)", args.idle_seconds);
    }
    let report = Report {
        rows,
        ratios,
        idle_cpu_percent: idle,
        idle_seconds: args.idle_seconds,
        machine_cores: std::thread::available_parallelism().map_or(0, |n| n.get()),
    };
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(0)
}

/// Starts the default cell (its own name and state folder), waits until every
/// episode is over, and measures the CPU time of all its processes over `window`.
fn idle_cpu(window: Duration) -> Result<f64> {
    let name = format!("bench-idle-{}", std::process::id());
    let state = std::env::temp_dir().join(format!("cell-bench-state-{}", std::process::id()));
    let exe = std::env::current_exe()?;
    let mut up = Command::new(exe)
        .args(["up", "--quiet", "--fresh", "--name", &name, "--state-dir"])
        .arg(&state)
        .stdin(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .context("cannot start cellctl up")?;
    let result = (|| -> Result<f64> {
        let cell = bench_cell(&name);
        let config = ipc::iox_config()?;
        let node = ipc::create_node(&config, &name, "bench-idle")?;
        let services = CellServices::new(&CellConfig {
            name: name.clone(),
            ..CellConfig::default_cell()
        });
        let _ = cell;
        let inlet = Inlet::<SimState>::open(&node, &services)?;
        let deadline = Instant::now() + Duration::from_secs(600);
        eprintln!("idle: running the default cell until its episodes end …");
        loop {
            if Instant::now() > deadline {
                bail!("the default cell did not finish its episodes within 10 minutes");
            }
            if let Ok(Some(_)) = up.try_wait() {
                bail!("cellctl up ended before its episodes did");
            }
            let _ = inlet
                .listener
                .timed_wait(|_| {}, Duration::from_millis(200));
            let mut finished = false;
            while let Some(s) = inlet.receive()? {
                finished |= s.phase() == Some(SimPhase::Finished);
            }
            if finished {
                break;
            }
        }
        drop(inlet);
        drop(node);
        let pids_file = cell_shared::paths::CellPaths::new(&state, &name)
            .run_dir()
            .join("pids");
        let mut pids: Vec<i32> = std::fs::read_to_string(&pids_file)?
            .lines()
            .filter_map(|l| l.split_whitespace().nth(1)?.parse().ok())
            .collect();
        pids.push(up.id() as i32);
        std::thread::sleep(Duration::from_secs(1)); // let the last episode's work settle
        let cpu = |pids: &[i32]| {
            pids.iter()
                .filter_map(|&p| crate::procfs::cpu_seconds(p))
                .sum::<f64>()
        };
        let before = cpu(&pids);
        let t0 = Instant::now();
        std::thread::sleep(window);
        let used = cpu(&pids) - before;
        Ok(100.0 * used / t0.elapsed().as_secs_f64())
    })();
    // SIGTERM to the cellctl up we started; it stops its children.
    let _ = cell_shared::signals::send(up.id() as i32, cell_shared::signals::Signal::TERM);
    let _ = up.wait();
    let _ = std::fs::remove_dir_all(&state);
    result
}
