//! Fault fixture: a process that floods `collab` — `RATE` frames a second for
//! `SECONDS`, heartbeats from a sender that is no agent of the cell — as a
//! runaway process on the same machine would. Agents must drop and count them and
//! go on; the recorder records what it can and counts what it missed.

use cell_shared::config::CellConfig;
use cell_shared::frames::{Collab, Header, Message, BROADCAST};
use cell_shared::ipc::{self, Outlet};
use cell_shared::services::CellServices;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// The flood's sender: an id no cell file gives an agent.
pub const FLOOD_SENDER: u32 = 4343;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let (Some(cell_file), Some(rate), Some(secs)) = (args.next(), args.next(), args.next()) else {
        eprintln!("usage: collab-flood CELL_FILE RATE SECONDS");
        return ExitCode::from(2);
    };
    let run = || -> anyhow::Result<()> {
        let cell = CellConfig::load(std::path::Path::new(&cell_file))?;
        let rate: f64 = rate.parse()?;
        let secs: f64 = secs.parse()?;
        let config = ipc::iox_config()?;
        let node = ipc::create_node(&config, &cell.name, "collab-flood")?;
        let services = CellServices::new(&cell);
        let out = Outlet::open(&node, &services)?;
        let t0 = Instant::now();
        let mut seq = 0u64;
        while t0.elapsed().as_secs_f64() < secs {
            let due = Duration::from_secs_f64(seq as f64 / rate);
            if let Some(wait) = due.checked_sub(t0.elapsed()) {
                std::thread::sleep(wait);
            }
            let mut hb = Collab::carrying(
                BROADCAST,
                0,
                Message::Heartbeat {
                    load: 0.0,
                    leader: 0,
                    roles: 0,
                    lacks_plans: false,
                },
            );
            hb.header = Header::new(FLOOD_SENDER, seq, 0, 0);
            out.send(hb)?;
            seq += 1;
        }
        eprintln!("collab-flood: {seq} frames");
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("collab-flood: {e:#}");
            ExitCode::from(1)
        }
    }
}
