//! `cellctl hz SERVICE`: the rate of a service, its jitter and its bytes per
//! second, window after window. The rate comes from the publishers' sequence
//! numbers, so frames a slow subscriber missed still count (and are shown as
//! missed); bytes are the frames' real sizes, large maps included.

use super::tap;
use anyhow::{bail, Result};
use iceoryx2::prelude::*;
use serde::Serialize;
use std::collections::HashMap;
use std::io::Write;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct HzArgs {
    /// The service: a topic (`sim/state`) or its full name.
    pub service: String,
    /// Cell name.
    #[arg(long, default_value = "default")]
    pub cell: String,
    /// Length of a measuring window.
    #[arg(long, default_value = "2s", value_parser = crate::duration::parse_duration)]
    pub window: Duration,
    /// Stop after this many windows.
    #[arg(long)]
    pub windows: Option<u64>,
    /// A JSON line per window instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The figures of one window.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Window {
    pub seconds: f64,
    /// Frames published in the window, by the publishers' sequence numbers.
    pub published: u64,
    pub received: u64,
    /// Published but not received here.
    pub missed: u64,
    pub rate_hz: f64,
    /// Standard deviation of the time between received frames, ms.
    pub jitter_ms: f64,
    pub bytes_per_s: f64,
    pub mean_frame_bytes: f64,
}

/// Accumulates one window.
#[derive(Debug, Default)]
pub struct Meter {
    last_seq: HashMap<u32, u64>,
    published: u64,
    received: u64,
    bytes: u64,
    arrivals: Vec<f64>,
}

impl Meter {
    /// A frame from `sender` with sequence `seq` and `bytes`, received at `t` seconds.
    pub fn frame(&mut self, sender: u32, seq: u64, bytes: usize, t: f64) {
        let step = match self.last_seq.get(&sender) {
            // A restarted publisher counts from 0 again: count this one frame.
            Some(&last) if seq > last => seq - last,
            _ => 1,
        };
        self.last_seq.insert(sender, seq);
        self.published += step;
        self.received += 1;
        self.bytes += bytes as u64;
        self.arrivals.push(t);
    }

    /// Closes the window of `seconds` and starts the next.
    pub fn close(&mut self, seconds: f64) -> Window {
        let gaps: Vec<f64> = self.arrivals.windows(2).map(|w| w[1] - w[0]).collect();
        let mean = gaps.iter().sum::<f64>() / gaps.len().max(1) as f64;
        let var = gaps.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / gaps.len().max(1) as f64;
        let w = Window {
            seconds,
            published: self.published,
            received: self.received,
            missed: self.published.saturating_sub(self.received),
            rate_hz: self.published as f64 / seconds.max(1e-9),
            jitter_ms: var.sqrt() * 1e3,
            bytes_per_s: self.bytes as f64 / seconds.max(1e-9)
                * (self.published as f64 / self.received.max(1) as f64),
            mean_frame_bytes: self.bytes as f64 / self.received.max(1) as f64,
        };
        self.published = 0;
        self.received = 0;
        self.bytes = 0;
        self.arrivals.clear();
        w
    }
}

pub fn run(args: HzArgs) -> Result<u8> {
    let topic = tap::parse_topic(&args.cell, &args.service)?;
    let (node, services) = super::attach(&args.cell, "hz")?;
    let tap = tap::open(&node, &services, topic, false)?;
    let waitset = cell_shared::ipc::waitset()?;
    let guard = waitset
        .attach_notification(tap.listener())
        .map_err(|e| anyhow::anyhow!("cannot wait on {}: {e:?}", args.service))?;
    let tick = waitset
        .attach_interval(args.window.min(Duration::from_millis(200)))
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let start = Instant::now();
    let attached_ns = cell_shared::clock::monotonic_ns();
    let mut window_start = Instant::now();
    let mut meter = Meter::default();
    let mut done = 0u64;
    let mut failure = None;
    let result = cell_shared::ipc::run_waitset(&waitset, |id| {
        if id.has_event_from(&guard) || id.has_event_from(&tick) {
            // Frames from before we attached (a topic's history) are not this window's.
            let r = tap.drain(&mut |f| {
                if f.header.stamp_ns >= attached_ns {
                    meter.frame(
                        f.header.sender,
                        f.header.seq,
                        f.bytes,
                        start.elapsed().as_secs_f64(),
                    )
                }
            });
            if let Err(e) = r {
                failure = Some(e);
                return CallbackProgression::Stop;
            }
        }
        if window_start.elapsed() >= args.window {
            let w = meter.close(window_start.elapsed().as_secs_f64());
            window_start = Instant::now();
            let mut out = std::io::stdout().lock();
            let written = if args.json {
                writeln!(out, "{}", serde_json::to_string(&w).unwrap_or_default())
            } else {
                writeln!(
                    out,
                    "{}: {:.2} Hz, jitter {:.3} ms, {:.3} MB/s, {:.0} B a frame, {} missed",
                    services.name(topic),
                    w.rate_hz,
                    w.jitter_ms,
                    w.bytes_per_s / 1e6,
                    w.mean_frame_bytes,
                    w.missed
                )
            };
            if written.is_err() {
                return CallbackProgression::Stop; // the reader went away
            }
            done += 1;
            if args.windows.is_some_and(|n| done >= n) {
                return CallbackProgression::Stop;
            }
        }
        CallbackProgression::Continue
    });
    if let Some(e) = failure {
        return Err(e);
    }
    if let Err(e) = result {
        bail!("waiting on {} failed: {e:?}", args.service);
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_counts_missed_frames_by_sequence_and_bytes_their_sizes() {
        let mut m = Meter::default();
        m.frame(0, 10, 1000, 0.0);
        m.frame(0, 11, 1000, 0.1);
        m.frame(0, 14, 1000, 0.2); // 12 and 13 missed
        let w = m.close(1.0);
        assert_eq!((w.published, w.received, w.missed), (5, 3, 2));
        assert!((w.rate_hz - 5.0).abs() < 1e-9);
        assert!((w.mean_frame_bytes - 1000.0).abs() < 1e-9);
        assert!(
            (w.bytes_per_s - 5000.0).abs() < 1e-9,
            "missed frames count at the size of those seen"
        );
        assert!(w.jitter_ms < 1e-6, "regular arrivals");
    }
}
