//! `cell-sim`: the process that owns the world and the clock of a cell.

use anyhow::Context;
use cell_shared::config::CellConfig;
use cell_shared::paths::CellPaths;
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// Runs the world of a cell: publishes work-space maps, state and truth, applies
/// actuator commands and answers each with feedback. Stops on SIGINT or SIGTERM.
#[derive(Debug, Parser)]
#[command(name = "cell-sim", version)]
struct Args {
    /// Cell file (TOML); the embedded default cell when left out.
    #[arg(long)]
    cell: Option<PathBuf>,
    /// Run folder for the log and the state digests (default: the cell's run folder).
    #[arg(long)]
    run_dir: Option<PathBuf>,
    /// A supervisor (`cellctl up`) removes what dead processes leave in shared
    /// memory; the sim then only watches for them (two cleaners of one dead node
    /// can leave it half removed).
    #[arg(long)]
    supervised: bool,
    /// In lockstep, do not start a tick before the recorder has taken the last
    /// one (`record/taken`): the recording is whole. A recorder silent past the
    /// stall timeout is not waited for until it speaks again.
    #[arg(long)]
    await_recorder: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    cell_shared::paths::private_umask();
    cell_shared::ipc::note_termination_requests();
    let cell = match CellConfig::load_or_default(args.cell.as_deref()) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("cell-sim: {e}");
            return ExitCode::from(2);
        }
    };
    let run_dir = args
        .run_dir
        .unwrap_or_else(|| CellPaths::from_env(&cell.name).run_dir());
    if let Err(e) = cell_shared::paths::create_private_dir(&run_dir) {
        eprintln!(
            "cell-sim: cannot create run folder {}: {e}",
            run_dir.display()
        );
        return ExitCode::from(1);
    }
    cell_shared::logging::init(Some(&run_dir.join("sim.log")));
    let structure = match &cell.scenario.file {
        Some(file) => match cell_sim::scenario_file::load(
            &cell_sim::scenario_file::resolve(file, args.cell.as_deref()),
            &cell,
        ) {
            Ok(s) => Some(s),
            Err(e) => {
                eprintln!("cell-sim: {e}");
                return ExitCode::from(2);
            }
        },
        None => None,
    };
    let options = cell_sim::process::Options {
        clean_dead: !args.supervised,
        await_recorder: args.await_recorder,
    };
    match cell_sim::process::run(cell, structure, &run_dir, options).context("cell-sim") {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::from(1)
        }
    }
}
