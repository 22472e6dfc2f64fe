//! `cellctl`: the one command a person uses to run and look at a cell.

use cell_shared::config::CellConfig;
use cell_tools::{down, up};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Run and inspect a robotic assembly cell.
#[derive(Debug, Parser)]
#[command(name = "cellctl", version)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Start a cell (the sim and its agents) and supervise it until it ends.
    Up(up::UpArgs),
    /// Stop a running cell (started by `cellctl up` or tools/launch-cell.sh).
    Down(down::DownArgs),
    /// Check a cell file without starting anything; print its agents.
    Check {
        /// Cell file (TOML); the embedded default cell when left out.
        cell_file: Option<PathBuf>,
        /// Print the agents one a line, `KIND ID`, for scripts.
        #[arg(long)]
        agents: bool,
        /// Print the effective cell file.
        #[arg(long)]
        print: bool,
        /// Print the cell's name.
        #[arg(long)]
        name: bool,
    },
    /// The nodes and services of a running cell.
    Ls(cell_tools::inspect::ls::LsArgs),
    /// Frames of a service of a running cell, as JSON lines.
    Echo(cell_tools::inspect::echo::EchoArgs),
    /// Rate, jitter and bytes per second of a service of a running cell.
    Hz(cell_tools::inspect::hz::HzArgs),
    /// A live view of a running cell (q quits; --once prints one JSON snapshot).
    Top(cell_tools::inspect::top::TopArgs),
    /// The work-space of a running cell drawn in the terminal.
    Map(cell_tools::inspect::map::MapArgs),
    /// Serve a running cell to Foxglove (WebSocket, loopback by default): the
    /// map, the work-space in 3-D, plots, and every service.
    View(cell_tools::view::ViewArgs),
    /// Publish a recording back into a cell's services (firing their events).
    Replay(cell_tools::record::replay::ReplayArgs),
    /// Pictures of a recorded run and an HTML page that shows them.
    Report(cell_tools::record::report::ReportArgs),
    /// Recordings: `record recover FILE` salvages a torn one.
    #[command(subcommand)]
    Record(RecordCmd),
    /// The AFS recognition network offline: shadow, train, classify, eval.
    #[command(subcommand)]
    Afs(cell_tools::afs::AfsCmd),
    /// Runs the default cell for a while, killing an agent now and then, and
    /// checks it kept working and leaked nothing.
    Soak(cell_tools::soak::SoakArgs),
    /// Benchmarks.
    #[command(subcommand)]
    Bench(Bench),
}

#[derive(Debug, Subcommand)]
enum RecordCmd {
    /// Keep every complete chunk of a recording torn by a crash, in a new file.
    Recover(cell_tools::record::recover::RecoverArgs),
}

#[derive(Debug, Subcommand)]
enum Bench {
    /// Latency of a frame between two processes: iceoryx2 (event-driven and
    /// busy-poll) against a Unix domain socket; and the idle CPU of the default cell.
    Transport(cell_tools::bench::transport::TransportArgs),
    /// Speed of the AFS network: shadow by distance transform against brute force;
    /// classification against a plain memory scan.
    Afs(cell_tools::bench::afs::AfsBenchArgs),
    /// The learning engine and experience: tabula rasa against Q-learning, reuse on
    /// variants, unrelated structures, the learning curve.
    Learning(cell_tools::bench::learning::LearningArgs),
    /// The cell over two hosts against one: tasks, ticks a second and digests
    /// of the default cell; collab and command round trips; the largest map
    /// frame the link carries.
    Link(cell_tools::bench::link::LinkArgs),
    /// The recorder's highest lossless input rate on maps, against raw disk writes.
    Record(cell_tools::bench::record::RecordBenchArgs),
    /// The organization on real cells: teaching against isolated robots, task
    /// throughput for 1, 2, 4 and 8 robots, messages per task, lockstep rate.
    Social(cell_tools::bench::social::SocialBenchArgs),
    /// (internal) The receiving process of `bench transport`.
    #[command(hide = true)]
    TransportPeer(cell_tools::bench::transport::PeerArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    cell_shared::paths::private_umask();
    let result = match cli.command {
        Cmd::Up(args) => up::run(args),
        Cmd::Down(args) => down::run(args),
        Cmd::Check {
            cell_file,
            agents,
            print,
            name,
        } => check(cell_file, agents, print, name),
        Cmd::Afs(cmd) => cell_tools::afs::run(cmd),
        Cmd::Ls(args) => cell_tools::inspect::ls::run(args),
        Cmd::Echo(args) => cell_tools::inspect::echo::run(args),
        Cmd::Hz(args) => cell_tools::inspect::hz::run(args),
        Cmd::Map(args) => cell_tools::inspect::map::run(args),
        Cmd::Top(args) => cell_tools::inspect::top::run(args),
        Cmd::View(args) => cell_tools::view::run(args),
        Cmd::Replay(args) => cell_tools::record::replay::run(args),
        Cmd::Report(args) => cell_tools::record::report::run(args),
        Cmd::Record(RecordCmd::Recover(args)) => cell_tools::record::recover::run(args),
        Cmd::Soak(args) => cell_tools::soak::run(args),
        Cmd::Bench(Bench::Transport(args)) => cell_tools::bench::transport::run(args),
        Cmd::Bench(Bench::Afs(args)) => cell_tools::bench::afs::run(args),
        Cmd::Bench(Bench::Learning(args)) => cell_tools::bench::learning::run(args),
        Cmd::Bench(Bench::Link(args)) => cell_tools::bench::link::run(args),
        Cmd::Bench(Bench::Record(args)) => cell_tools::bench::record::run(args),
        Cmd::Bench(Bench::Social(args)) => cell_tools::bench::social::run(args),
        Cmd::Bench(Bench::TransportPeer(args)) => cell_tools::bench::transport::peer(args),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("cellctl: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn check(cell_file: Option<PathBuf>, agents: bool, print: bool, name: bool) -> anyhow::Result<u8> {
    let args = up::UpArgs {
        cell_file,
        episodes: None,
        seed: None,
        duration: None,
        fresh: false,
        summary: None,
        state_dir: None,
        name: None,
        quiet: true,
        no_record: true,
        record_best_effort: false,
        host: None,
    };
    let cell: CellConfig = up::effective_cell(&args)?;
    if name {
        println!("{}", cell.name);
    } else if agents {
        for a in &cell.agents {
            println!(
                "{} {}",
                serde_json::to_value(a.kind)?.as_str().unwrap_or("?"),
                a.id
            );
        }
    } else if print {
        print!("{}", cell.to_toml());
    } else {
        println!(
            "cell {:?}: {}x{}x{}, {} agents, {} episodes: ok",
            cell.name,
            cell.grid.width,
            cell.grid.height,
            cell.grid.z_levels,
            cell.agents.len(),
            cell.scenario.episode_count()
        );
    }
    Ok(0)
}
