//! Live inspection of a running cell by name: `cellctl ls`, `echo`, `hz`, `map`. Each
//! attaches as one more node (the QoS keeps room for inspectors) and opens
//! services without ever creating them.

pub mod echo;
pub mod hz;
pub mod ls;
pub mod map;
pub mod tap;
pub mod top;

use anyhow::Result;
use cell_shared::config::CellConfig;
use cell_shared::ipc::{self, Ipc};
use cell_shared::services::CellServices;
use iceoryx2::node::Node;

/// The inspector's node in cell `cell`, and the cell's services.
pub fn attach(cell: &str, what: &str) -> Result<(Node<Ipc>, CellServices)> {
    crate::up::check_name(cell)?;
    let config = ipc::iox_config()?;
    let node = ipc::create_node(&config, cell, &format!("{what}-{}", std::process::id()))?;
    let services = CellServices::new(&CellConfig {
        name: cell.to_string(),
        ..CellConfig::default_cell()
    });
    Ok((node, services))
}
