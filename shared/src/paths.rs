//! Where a cell keeps its state (agents' experience) and its run folder (logs, pids).
//!
//! Root: `$CELL_STATE_DIR`, else `$XDG_STATE_HOME/assembly-cell`, else
//! `~/.local/state/assembly-cell`. A cell named N lives in `ROOT/N`.

use std::path::{Path, PathBuf};

/// Environment variable that overrides the state root.
pub const STATE_DIR_ENV: &str = "CELL_STATE_DIR";

/// The state root from the environment.
pub fn state_root() -> PathBuf {
    if let Some(dir) = std::env::var_os(STATE_DIR_ENV).filter(|v| !v.is_empty()) {
        return PathBuf::from(dir);
    }
    if let Some(dir) = std::env::var_os("XDG_STATE_HOME").filter(|v| !v.is_empty()) {
        return PathBuf::from(dir).join("assembly-cell");
    }
    let home = std::env::var_os("HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/tmp"));
    home.join(".local/state/assembly-cell")
}

/// Folders of one cell.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CellPaths {
    pub cell_dir: PathBuf,
}

impl CellPaths {
    pub fn new(root: &Path, cell_name: &str) -> Self {
        Self {
            cell_dir: root.join(cell_name),
        }
    }

    /// Paths of cell `cell_name` under the root from the environment.
    pub fn from_env(cell_name: &str) -> Self {
        Self::new(&state_root(), cell_name)
    }

    /// Logs, pid files and the effective cell file of the current run.
    pub fn run_dir(&self) -> PathBuf {
        self.cell_dir.join("run")
    }

    /// The experience folder of agent `agent_name` (e.g. `robot-1`).
    pub fn agent_dir(&self, agent_name: &str) -> PathBuf {
        self.cell_dir.join("agents").join(agent_name)
    }

    pub fn agents_dir(&self) -> PathBuf {
        self.cell_dir.join("agents")
    }

    /// The file a supervisor (cellctl up, the launch script) writes its pid into.
    pub fn supervisor_pid_file(&self) -> PathBuf {
        self.run_dir().join("supervisor.pid")
    }

    /// The lock that keeps two cells from sharing this folder.
    pub fn lock_file(&self) -> PathBuf {
        self.cell_dir.join("lock")
    }

    pub fn log_file(&self, process: &str) -> PathBuf {
        self.run_dir().join(format!("{process}.log"))
    }
}

/// Creates `dir` and its parents, owner-only.
/// Makes everything this process creates from now on (files, folders, shared
/// memory) readable and writable by the owner only: the cell's state, logs and
/// recordings are nobody else's. Every binary of the cell calls it first.
pub fn private_umask() {
    rustix::process::umask(rustix::fs::Mode::from_raw_mode(0o077));
}

pub fn create_private_dir(dir: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::DirBuilderExt;
    std::fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(dir)
}
