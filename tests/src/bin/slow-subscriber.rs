//! Fault fixture: a subscriber that falls behind — it takes one `sim/state` and
//! one `actuator/cmd` sample every `PERIOD_MS` and sleeps in between, for
//! `SECONDS` — as a stuck inspector would. Publishers must never wait for it (safe
//! overflow): the cell and the recorder go on as if it were not there.

use cell_shared::config::CellConfig;
use cell_shared::frames::{ActuatorCmd, SimState};
use cell_shared::ipc::{self, Inlet};
use cell_shared::services::CellServices;
use std::process::ExitCode;
use std::time::{Duration, Instant};

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let (Some(cell_file), Some(period), Some(secs)) = (args.next(), args.next(), args.next())
    else {
        eprintln!("usage: slow-subscriber CELL_FILE PERIOD_MS SECONDS");
        return ExitCode::from(2);
    };
    let run = || -> anyhow::Result<()> {
        let cell = CellConfig::load(std::path::Path::new(&cell_file))?;
        let period = Duration::from_millis(period.parse()?);
        let secs: f64 = secs.parse()?;
        let config = ipc::iox_config()?;
        let node = ipc::create_node(&config, &cell.name, "slow-subscriber")?;
        let services = CellServices::new(&cell);
        let state: Inlet<SimState> = Inlet::open(&node, &services)?;
        let cmd: Inlet<ActuatorCmd> = Inlet::open(&node, &services)?;
        let t0 = Instant::now();
        let mut taken = 0u64;
        while t0.elapsed().as_secs_f64() < secs {
            taken += state.receive()?.is_some() as u64 + cmd.receive()?.is_some() as u64;
            std::thread::sleep(period);
        }
        eprintln!("slow-subscriber: took {taken} samples");
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("slow-subscriber: {e:#}");
            ExitCode::from(1)
        }
    }
}
