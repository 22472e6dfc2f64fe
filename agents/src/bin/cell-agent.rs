//! `cell-agent`: one agent of a cell in its own process.

use cell_shared::config::{AgentKind, CellConfig};
use cell_shared::paths::CellPaths;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Runs one agent of a cell. Stops on SIGINT or SIGTERM.
#[derive(Debug, Parser)]
#[command(name = "cell-agent", version)]
struct Args {
    /// Cell file (TOML); the embedded default cell when left out.
    #[arg(long, global = true)]
    cell: Option<PathBuf>,
    /// Run folder for the log (default: the cell's run folder).
    #[arg(long, global = true)]
    run_dir: Option<PathBuf>,
    /// Root of the cells' state (default: $CELL_STATE_DIR, else $XDG_STATE_HOME/assembly-cell).
    #[arg(long, global = true)]
    state_dir: Option<PathBuf>,
    #[command(subcommand)]
    kind: Kind,
}

#[derive(Debug, Subcommand)]
enum Kind {
    /// A robot arm: fetches parts, carries them and inserts them into the fixture.
    Robot {
        /// The robot's id in the cell file.
        #[arg(long)]
        id: u32,
    },
    /// The feeder: delivers the parts to their pickup slots and announces them.
    Feeder {
        /// The feeder's id in the cell file.
        #[arg(long)]
        id: u32,
    },
    /// The fixture: senses its insertion point, knows the order, calls for holders,
    /// learns how parts go in and advises the robots.
    Fixture {
        /// The fixture's id in the cell file.
        #[arg(long)]
        id: u32,
    },
}

fn main() -> ExitCode {
    let args = Args::parse();
    cell_shared::paths::private_umask();
    cell_shared::ipc::note_termination_requests();
    let cell = match CellConfig::load_or_default(args.cell.as_deref()) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("cell-agent: {e}");
            return ExitCode::from(2);
        }
    };
    let paths = match &args.state_dir {
        Some(root) => CellPaths::new(root, &cell.name),
        None => CellPaths::from_env(&cell.name),
    };
    let run_dir = args.run_dir.clone().unwrap_or_else(|| paths.run_dir());
    let (id, kind) = match args.kind {
        Kind::Robot { id } => (id, AgentKind::Robot),
        Kind::Feeder { id } => (id, AgentKind::Feeder),
        Kind::Fixture { id } => (id, AgentKind::Fixture),
    };
    let Some(agent) = cell.agent(id).filter(|a| a.kind == kind) else {
        eprintln!(
            "cell-agent: the cell {:?} has no {kind:?} with id {id}",
            cell.name
        );
        return ExitCode::from(2);
    };
    let name = agent.name();
    cell_shared::logging::init(Some(&run_dir.join(format!("{name}.log"))));
    let span = tracing::info_span!("agent", name = %name);
    let _enter = span.enter();
    let result = match kind {
        AgentKind::Robot => cell_agents::robot::process::run(
            cell.clone(),
            args.cell.as_deref(),
            id,
            &paths.agent_dir(&name),
        ),
        AgentKind::Feeder => cell_agents::feeder::run(cell.clone(), id),
        AgentKind::Fixture => cell_agents::fixture::run(
            cell.clone(),
            args.cell.as_deref(),
            id,
            &paths.agent_dir(&name),
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            eprintln!("cell-agent {name}: {e:#}");
            ExitCode::from(1)
        }
    }
}
