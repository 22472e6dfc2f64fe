//! `cellctl bench record`: the recorder's highest sustained input rate on 256×256
//! maps with no lost sample over a window of at least 10 s, found by doubling the
//! publish rate until samples are lost and then bisecting between the last
//! lossless and the first lossy rate, in MB/s of frames; beside writing the same
//! frames raw to a file in the same folder (no fsync either), in the same run.

use anyhow::{bail, Context, Result};
use cell_shared::clock::monotonic_ns;
use cell_shared::config::CellConfig;
use cell_shared::frames::{Header, MapHeader, SIM_SENDER};
use cell_shared::ipc::{self, SliceOutlet};
use cell_shared::services::{CellServices, Topic};
use serde::Serialize;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct RecordBenchArgs {
    /// Write the results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Seconds at each rate.
    #[arg(long, default_value_t = 10, value_parser = super::args::count::<u64>)]
    pub seconds: u64,
    /// The map's side (cells; one byte a cell), as a cell's grid takes it.
    #[arg(long, default_value_t = 256, value_parser = map_side)]
    pub side: u16,
    /// Folder for the recording and the raw file (default: a temporary folder).
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// The recorder's compression.
    #[arg(long, value_enum, default_value_t)]
    pub compression: crate::record::Compression,
}

/// A map side a cell's grid takes (8 to 1024 cells).
fn map_side(text: &str) -> Result<u16, String> {
    let side = super::args::in_range(text, 8, cell_shared::frames::MAX_MAP_SIDE)?;
    Ok(side as u16)
}

#[derive(Debug, Serialize)]
struct Step {
    rate_hz: f64,
    mb_per_s: f64,
    published: u64,
    lost: u64,
}

#[derive(Debug, Serialize)]
struct Report {
    frame_bytes: usize,
    /// Samples the recorder's buffer on the map holds.
    subscriber_buffer: usize,
    steps: Vec<Step>,
    best_rate_hz: f64,
    best_mb_per_s: f64,
    raw_disk_mb_per_s: f64,
    ratios: serde_json::Map<String, serde_json::Value>,
    lost_samples: u64,
}

/// MB/s of writing `frame`-sized records to `path` for `seconds`: as long as the
/// recorder is given at each rate (a short burst would measure the page cache
/// alone, not what the disk keeps up with).
fn raw_disk(path: &std::path::Path, frame: usize, seconds: u64) -> Result<f64> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    let buf = vec![1u8; frame];
    let t0 = Instant::now();
    let mut bytes = 0u64;
    while t0.elapsed() < Duration::from_secs(seconds) {
        f.write_all(&buf)?;
        bytes += frame as u64;
    }
    f.flush()?;
    let secs = t0.elapsed().as_secs_f64();
    // Untimed: what is still dirty goes to disk now, not under the recorder's
    // steps (the kernel would throttle its writes while it flushes these).
    f.get_ref().sync_all()?;
    drop(f);
    let _ = std::fs::remove_file(path);
    Ok(bytes as f64 / secs / 1e6)
}

/// What one rate needs: the recorder, the cell, the frames.
struct Bench {
    recorder_bin: PathBuf,
    dir: PathBuf,
    cell_file: PathBuf,
    name: String,
    cell: CellConfig,
    cells: usize,
    frame: usize,
    seconds: u64,
    side: u16,
    compression: crate::record::Compression,
    /// The rates tried so far, on a terminal.
    progress: indicatif::ProgressBar,
}

/// Steps of the doubling phase: up to and including the first lossy one.
fn doublings(steps: &[Step]) -> usize {
    steps
        .iter()
        .position(|s| s.lost > 0)
        .map_or(steps.len(), |i| i + 1)
}

impl Bench {
    /// A fresh recorder, maps published at `rate` for the bench's seconds.
    fn at(&self, rate: f64) -> Result<Step> {
        let out = self.dir.join("bench.mcap");
        let summary = self.dir.join("record.json");
        let ready = self.dir.join("ready");
        let _ = std::fs::remove_file(&ready);
        let mut rec = Command::new(&self.recorder_bin)
            .arg("--cell")
            .arg(&self.cell_file)
            .arg("--out")
            .arg(&out)
            .arg("--summary")
            .arg(&summary)
            .arg("--ready")
            .arg(&ready)
            .arg("--compression")
            .arg(self.compression.name())
            .stderr(Stdio::null())
            .spawn()
            .context("cannot start cell-record")?;
        let t_ready = Instant::now();
        while !ready.exists() {
            if t_ready.elapsed() > Duration::from_secs(15) {
                let _ = rec.kill();
                bail!("cell-record was not ready in 15 s");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let config = ipc::iox_config()?;
        let node = ipc::create_node(&config, &self.name, "bench-publisher")?;
        let services = CellServices::new(&self.cell);
        let outlet = SliceOutlet::<MapHeader>::open(&node, &services, self.cells)?;
        let payload: Vec<u8> = (0..self.cells).map(|i| u8::from(i % 10 == 0)).collect();
        let period = Duration::from_secs_f64(1.0 / rate);
        let t0 = Instant::now();
        let mut seq = 0u64;
        while t0.elapsed() < Duration::from_secs(self.seconds) {
            let due = period * seq as u32;
            if let Some(wait) = due.checked_sub(t0.elapsed()) {
                std::thread::sleep(wait);
            }
            let header = MapHeader {
                header: Header::new(SIM_SENDER, seq, seq, monotonic_ns()),
                episode: 0,
                width: self.side,
                height: self.side,
                map_seq: seq,
            };
            outlet.send(header, &payload)?;
            seq += 1;
        }
        let secs = t0.elapsed().as_secs_f64();
        std::thread::sleep(Duration::from_millis(500));
        // SIGINT to the recorder this bench started.
        let _ = cell_shared::signals::send(rec.id() as i32, cell_shared::signals::Signal::INT);
        let _ = rec.wait();
        drop(outlet);
        drop(node);
        let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&summary)?)?;
        let recorded = report["gaps"]["by_service"][services.name(Topic::VisionMap)]["0"]
            ["received"]
            .as_u64()
            .unwrap_or(0);
        let lost = seq.saturating_sub(recorded);
        let mb = seq as f64 * self.frame as f64 / secs / 1e6;
        crate::progress::line(
            &self.progress,
            &format!("{rate:>7.0} Hz: {mb:>8.2} MB/s, {seq} published, {lost} lost"),
        );
        self.progress.inc(1);
        let _ = std::fs::remove_file(&out);
        Ok(Step {
            rate_hz: rate,
            mb_per_s: mb,
            published: seq,
            lost,
        })
    }
}

pub fn run(args: RecordBenchArgs) -> Result<u8> {
    let dir = args.dir.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("cell-bench-record-{}", std::process::id()))
    });
    std::fs::create_dir_all(&dir)?;
    let name = format!("bench-record-{}", std::process::id());
    let mut cell = CellConfig::default_cell();
    cell.name = name.clone();
    cell.grid.width = args.side;
    cell.grid.height = args.side;
    cell.fixture.x = args.side - 4;
    // The recorder's slack on the map: a `[u8]` topic's subscriber buffer.
    let buffer = CellServices::new(&cell).sizing.slice_buffer;
    eprintln!("the recorder's buffer on the map: {buffer} samples");
    let cell_file = dir.join("cell.toml");
    std::fs::write(&cell_file, cell.to_toml())?;
    let cells = args.side as usize * args.side as usize;
    let frame = std::mem::size_of::<MapHeader>() + cells;
    let raw = raw_disk(&dir.join("raw.bin"), frame, args.seconds)?;
    eprintln!("raw disk: {raw:.0} MB/s of {frame} B frames");
    let recorder_bin = crate::children::binary(&crate::children::bin_dir()?, "cell-record")?;
    let bench = Bench {
        recorder_bin,
        dir: dir.clone(),
        cell_file,
        name,
        cell,
        cells,
        frame,
        seconds: args.seconds,
        side: args.side,
        compression: args.compression,
        progress: crate::progress::spinner("rates", "tried"),
    };
    // Doubling until a sample is lost, then halving the gap between the last
    // lossless rate and the first lossy one, three times.
    let (mut rate, mut lossless, mut lossy) = (25.0f64, None::<(f64, f64)>, None::<f64>);
    let mut steps = Vec::new();
    for _ in 0..20 {
        let step = bench.at(rate)?;
        if step.lost == 0 {
            lossless = Some((rate, step.mb_per_s));
        } else {
            lossy = Some(rate);
        }
        steps.push(step);
        let next = match (lossless, lossy) {
            (_, None) if rate < 51_200.0 => rate * 2.0,
            (Some((lo, _)), Some(hi)) if steps.len() < 3 + doublings(&steps) => (lo + hi) / 2.0,
            _ => break,
        };
        rate = next;
        bench.progress.set_message(format!("next {rate:.0} Hz"));
    }
    bench.progress.finish_and_clear();
    let (best_rate, best_mb) = lossless.unwrap_or((0.0, 0.0));
    let mut ratios = serde_json::Map::new();
    ratios.insert(
        "record_vs_raw_disk".into(),
        serde_json::json!(best_mb / raw),
    );
    println!("| rate Hz | MB/s | published | lost |");
    println!("|---:|---:|---:|---:|");
    for s in &steps {
        println!(
            "| {:.0} | {:.2} | {} | {} |",
            s.rate_hz, s.mb_per_s, s.published, s.lost
        );
    }
    println!("record_vs_raw_disk = {:.4}  (best lossless {best_mb:.2} MB/s at {best_rate:.0} Hz ÷ raw disk {raw:.0} MB/s; target >= 0.5)", best_mb / raw);
    let report = Report {
        frame_bytes: frame,
        subscriber_buffer: buffer,
        steps,
        best_rate_hz: best_rate,
        best_mb_per_s: best_mb,
        raw_disk_mb_per_s: raw,
        ratios,
        // At the rate reported nothing was lost (the search stops at the first loss).
        lost_samples: 0,
    };
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")?;
    }
    if args.dir.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    Ok(0)
}
