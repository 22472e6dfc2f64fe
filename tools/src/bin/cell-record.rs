//! `cell-record`: records every service of a running cell into an MCAP file.

use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// Records every service of a cell (also those that appear later) into one MCAP
/// file, counting every sample it expected and did not get. Stops on SIGINT or
/// SIGTERM, finishing the file.
#[derive(Debug, Parser)]
#[command(name = "cell-record", version)]
struct Args {
    /// Cell name (of a running cell to attach to).
    #[arg(long, default_value = "default")]
    name: String,
    /// The cell file, when the recorder starts with the cell: it then creates the
    /// cell's services itself and misses nothing from the first sample.
    #[arg(long)]
    cell: Option<PathBuf>,
    /// Write this file once listening on every service found.
    #[arg(long)]
    ready: Option<PathBuf>,
    /// The MCAP file to write.
    #[arg(long)]
    out: PathBuf,
    /// Split the recording into a new file after this many MB of messages
    /// (files then end in -000.mcap, -001.mcap, …).
    #[arg(long)]
    split_mb: Option<u64>,
    /// Split the recording into a new file after this long (e.g. 10m).
    #[arg(long, value_parser = cell_tools::duration::parse_duration)]
    split_after: Option<std::time::Duration>,
    /// How the chunks are compressed.
    #[arg(long, value_enum, default_value_t)]
    compression: cell_tools::record::Compression,
    /// Write the exit summary (JSON) here too.
    #[arg(long)]
    summary: Option<PathBuf>,
    /// In a lockstep cell (with --cell), take part in the tick: say on
    /// `record/taken` how far the recording got, so a sim run with
    /// --await-recorder waits for it and the recording is whole.
    #[arg(long, requires = "cell")]
    take_part: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    cell_shared::paths::private_umask();
    cell_shared::ipc::note_termination_requests();
    cell_shared::logging::init(None);
    let cell = match &args.cell {
        Some(p) => match cell_shared::config::CellConfig::load(p) {
            Ok(c) => Some(c),
            Err(e) => {
                eprintln!("cell-record: {e}");
                return ExitCode::from(2);
            }
        },
        None => None,
    };
    let opts = cell_tools::record::RecordOptions {
        name: cell.as_ref().map_or(args.name.clone(), |c| c.name.clone()),
        cell,
        ready: args.ready.clone(),
        split_bytes: args.split_mb.map(|mb| mb * 1_000_000),
        split_after: args.split_after,
        compression: args.compression,
        take_part: args.take_part,
    };
    match cell_tools::record::record(&opts, &args.out, || false) {
        Ok(s) => {
            let json = serde_json::to_string_pretty(&s).unwrap_or_default();
            eprintln!(
                "cell-record: {} messages on {} channels into {}, {} lost",
                s.messages,
                s.channels.len(),
                s.file,
                s.lost
            );
            if let Some(p) = &args.summary {
                if let Err(e) = std::fs::write(p, json + "\n") {
                    eprintln!("cell-record: cannot write {}: {e}", p.display());
                    return ExitCode::from(1);
                }
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("cell-record: {e:#}");
            ExitCode::from(1)
        }
    }
}
