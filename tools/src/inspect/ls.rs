//! `cellctl ls [CELL]`: the cell's nodes (alive or dead, with pids) and services
//! (publishers, subscribers, frame type).

use super::tap;
use anyhow::{bail, Result};
use cell_shared::ipc;
use cell_shared::services::{cell_prefix, Topic};
use serde_json::json;

#[derive(Debug, clap::Args)]
pub struct LsArgs {
    /// Cell name.
    #[arg(default_value = "default")]
    pub cell: String,
    /// One JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: LsArgs) -> Result<u8> {
    let (node, services) = super::attach(&args.cell, "ls")?;
    let me = node.name().as_str().to_string();
    let (nodes, _) = ipc::list_nodes(&ipc::iox_config()?, &cell_prefix(&args.cell), false)?;
    let nodes: Vec<_> = nodes.into_iter().filter(|n| n.name != me).collect();
    let rows: Vec<_> = Topic::ALL
        .iter()
        .filter_map(|&t| tap::counts(&node, &services, t).map(|(p, s)| (t, p, s)))
        .collect();
    if nodes.is_empty() && rows.is_empty() {
        bail!(
            "cell {:?} is not up: no node and no service named {}…",
            args.cell,
            cell_prefix(&args.cell)
        );
    }
    if args.json {
        let out = json!({
            "cell": args.cell,
            "nodes": nodes.iter().map(|n| json!({"name": n.name, "pid": n.pid, "alive": n.alive})).collect::<Vec<_>>(),
            "services": rows.iter().map(|(t, p, s)| json!({
                "name": services.name(*t), "type": tap::type_name(*t), "publishers": p, "subscribers": s,
            })).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string(&out)?);
        return Ok(0);
    }
    println!("NODE                                     PID      STATE");
    for n in &nodes {
        let pid = n.pid.map_or("-".to_string(), |p| p.to_string());
        println!(
            "{:<40} {:<8} {}",
            n.name,
            pid,
            if n.alive { "alive" } else { "dead" }
        );
    }
    println!();
    println!("SERVICE                                  PUB  SUB  TYPE");
    for (t, p, s) in &rows {
        println!(
            "{:<40} {:<4} {:<4} {}",
            services.name(*t),
            p,
            s,
            tap::type_name(*t)
        );
    }
    Ok(0)
}
