//! `cellctl down [CELL]`: stops a running cell from another terminal. It signals the
//! cell's supervisor (`cellctl up`, or the launch script), which stops its children
//! in order; with no supervisor it stops the cell's processes it finds as iceoryx2
//! nodes, agents first, by their pids.

use crate::procfs;
use anyhow::{bail, Result};
use cell_shared::ipc;
use cell_shared::paths::CellPaths;
use cell_shared::services::cell_prefix;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct DownArgs {
    /// Cell name.
    #[arg(default_value = "default")]
    pub cell: String,
    /// Root of the cells' state (default: $CELL_STATE_DIR, else $XDG_STATE_HOME/assembly-cell).
    #[arg(long)]
    pub state_dir: Option<PathBuf>,
    /// How long to wait for the cell to stop (its supervisor gives each group of
    /// children 5 s, links 12 s).
    #[arg(long, default_value = "45s", value_parser = crate::duration::parse_duration)]
    pub timeout: Duration,
}

fn wait_gone(pids: &[i32], timeout: Duration) -> bool {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        if pids.iter().all(|&p| !procfs::alive(p)) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

fn terminate(pid: i32) {
    // The pid was checked to be one of the cell's; one already gone is no error.
    let _ = cell_shared::signals::send(pid, cell_shared::signals::Signal::TERM);
}

/// Runs `cellctl down`; returns the exit code.
pub fn run(args: DownArgs) -> Result<u8> {
    crate::up::check_name(&args.cell)?;
    let paths = match &args.state_dir {
        Some(root) => CellPaths::new(root, &args.cell),
        None => CellPaths::from_env(&args.cell),
    };
    let pid_file = paths.supervisor_pid_file();
    if let Ok(text) = std::fs::read_to_string(&pid_file) {
        let pid: i32 = text.trim().parse().unwrap_or(0);
        let ours = pid > 0
            && procfs::alive(pid)
            && procfs::cmdline(pid)
                .is_some_and(|c| c.contains("cellctl") || c.contains("launch-cell"));
        if ours {
            eprintln!("stopping cell {:?} (supervisor pid {pid})", args.cell);
            terminate(pid);
            if wait_gone(&[pid], args.timeout) {
                eprintln!("cell {:?} is down", args.cell);
                return Ok(0);
            }
            bail!(
                "cell {:?} did not stop within {:?} (supervisor pid {pid})",
                args.cell,
                args.timeout
            );
        }
    }
    // No supervisor: the processes themselves.
    let config = ipc::iox_config()?;
    let prefix = cell_prefix(&args.cell);
    let (nodes, _) = ipc::list_nodes(&config, &prefix, true)?;
    let alive: Vec<_> = nodes
        .into_iter()
        .filter(|n| n.alive && n.pid.is_some())
        .collect();
    if alive.is_empty() {
        eprintln!("cell {:?} is not up", args.cell);
        return Ok(0);
    }
    let (sims, agents): (Vec<_>, Vec<_>) = alive.iter().partition(|n| n.name.ends_with("/sim"));
    for group in [agents, sims] {
        let pids: Vec<i32> = group.iter().filter_map(|n| n.pid).collect();
        for n in &group {
            eprintln!("stopping {} (pid {})", n.name, n.pid.unwrap_or(0));
        }
        pids.iter().for_each(|&p| terminate(p));
        if !wait_gone(&pids, args.timeout) {
            bail!("{pids:?} did not stop within {:?}", args.timeout);
        }
    }
    let _ = ipc::list_nodes(&config, &prefix, true);
    eprintln!("cell {:?} is down", args.cell);
    Ok(0)
}
