//! The robot process: its experience folder locked, its [`RobotBrain`] opened from
//! it, and the runtime around them.

use super::brain::RobotBrain;
use crate::runtime;
use anyhow::Result;
use cell_shared::config::CellConfig;
use cell_shared::lock::FolderLock;
use std::path::Path;

/// Runs robot `id` of `cell` until SIGINT or SIGTERM.
pub fn run(cell: CellConfig, cell_file: Option<&Path>, id: u32, agent_dir: &Path) -> Result<()> {
    let _lock = FolderLock::acquire(agent_dir)?;
    let mut robot = RobotBrain::open(&cell, cell_file, id, Some(agent_dir))?;
    let name = cell
        .agent(id)
        .map(|a| a.name())
        .unwrap_or_else(|| format!("robot-{id}"));
    runtime::run(&cell, id, &name, &mut robot)
}
