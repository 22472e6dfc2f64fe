//! `cellctl ls [CELL]`: the cell's nodes (alive or dead, with pids) and services
//! (frame type, and every port — publisher, subscriber, notifier, listener — with
//! the node that holds it), so anyone can check which agent opens what. The
//! nodes are those of every host of the cell on this machine; the services,
//! the first host's (where every agent's frames arrive).

use anyhow::{bail, Result};
use cell_shared::ipc::{self, Ipc, NodeInfo};
use cell_shared::services::{cell_prefix, CellServices};
use cell_shared::topics::{FixedFrame, SliceHeader, Topic, TopicVisitor};
use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Debug, clap::Args)]
pub struct LsArgs {
    /// Cell name.
    #[arg(default_value = "default")]
    pub cell: String,
    /// One JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
}

/// The nodes holding each kind of port of one service (node names; a node that
/// is not listed any more shows as its iceoryx2 id).
#[derive(Debug, Default, Serialize, PartialEq)]
pub struct Ports {
    pub publishers: Vec<String>,
    pub subscribers: Vec<String>,
    pub notifiers: Vec<String>,
    pub listeners: Vec<String>,
}

#[derive(Debug, Serialize)]
struct Service {
    name: String,
    #[serde(rename = "type")]
    type_name: String,
    publishers: usize,
    subscribers: usize,
    ports: Ports,
}

/// The node ids holding ports of `topic`'s pub/sub service, `None` if it does not exist.
fn pubsub_ports(
    node: &Node<Ipc>,
    services: &CellServices,
    topic: Topic,
) -> Option<(Vec<u128>, Vec<u128>)> {
    // Both kinds of service have the same listing; the config's type is generic.
    macro_rules! list {
        ($service:expr) => {{
            let service = $service;
            let d = service.dynamic_config();
            let (mut p, mut s) = (Vec::new(), Vec::new());
            d.list_publishers(|x| {
                p.push(x.node_id.value());
                CallbackProgression::Continue
            });
            d.list_subscribers(|x| {
                s.push(x.node_id.value());
                CallbackProgression::Continue
            });
            Some((p, s))
        }};
    }
    struct List<'a>(&'a Node<Ipc>, &'a CellServices);
    impl TopicVisitor for List<'_> {
        type Output = Option<(Vec<u128>, Vec<u128>)>;
        fn fixed<T: FixedFrame>(self) -> Self::Output {
            list!(self.1.open_fixed::<T>(self.0).ok()?)
        }
        fn slice<H: SliceHeader>(self) -> Self::Output {
            list!(self.1.open_slice::<H>(self.0).ok()?)
        }
    }
    topic.visit(List(node, services))
}

/// The node ids holding notifiers and listeners of `topic`'s companion event.
fn event_ports(node: &Node<Ipc>, services: &CellServices, topic: Topic) -> (Vec<u128>, Vec<u128>) {
    let Ok(e) = services.open_event(node, topic) else {
        return Default::default();
    };
    let (mut n, mut l) = (Vec::new(), Vec::new());
    e.dynamic_config().list_notifiers(|x| {
        n.push(x.node_id.value());
        CallbackProgression::Continue
    });
    e.dynamic_config().list_listeners(|x| {
        l.push(x.node_id.value());
        CallbackProgression::Continue
    });
    (n, l)
}

pub fn run(args: LsArgs) -> Result<u8> {
    let (node, services) = super::attach(&args.cell, "ls")?;
    let me = node.id().value();
    // Every host's nodes (a cell over several hosts on this machine).
    let mut nodes = Vec::new();
    let mut host_of = BTreeMap::new();
    for (host, config) in crate::up::hosts::domains_of(&args.cell)? {
        for n in ipc::list_nodes(&config, &cell_prefix(&args.cell), false)?.0 {
            host_of.insert(n.id, host.clone());
            nodes.push(n);
        }
    }
    let names: BTreeMap<u128, &str> = nodes.iter().map(|n| (n.id, n.name.as_str())).collect();
    let named = |ids: Vec<u128>| -> Vec<String> {
        let mut v: Vec<String> = ids
            .into_iter()
            .filter(|&id| id != me)
            .map(|id| {
                names
                    .get(&id)
                    .map_or(format!("node {id:032x}"), |n| n.to_string())
            })
            .collect();
        v.sort();
        v
    };
    let rows: Vec<Service> = Topic::ALL
        .iter()
        .filter_map(|&t| {
            let (p, s) = pubsub_ports(&node, &services, t)?;
            let (n, l) = event_ports(&node, &services, t);
            let ports = Ports {
                publishers: named(p),
                subscribers: named(s),
                notifiers: named(n),
                listeners: named(l),
            };
            Some(Service {
                name: services.name(t),
                type_name: t.type_name(),
                publishers: ports.publishers.len(),
                subscribers: ports.subscribers.len(),
                ports,
            })
        })
        .collect();
    let nodes: Vec<&NodeInfo> = nodes.iter().filter(|n| n.id != me).collect();
    if nodes.is_empty() && rows.is_empty() {
        bail!(
            "cell {:?} is not up: no node and no service named {}…",
            args.cell,
            cell_prefix(&args.cell)
        );
    }
    if args.json {
        let out = serde_json::json!({
            "cell": args.cell,
            "nodes": nodes.iter().map(|n| serde_json::json!({"name": n.name, "pid": n.pid, "alive": n.alive, "host": host_of[&n.id]})).collect::<Vec<_>>(),
            "services": rows,
        });
        println!("{}", serde_json::to_string(&out)?);
        return Ok(0);
    }
    let hosts = host_of.values().any(|h| !h.is_empty());
    println!(
        "NODE                                     PID      STATE{}",
        if hosts { "  HOST" } else { "" }
    );
    for n in &nodes {
        let pid = n.pid.map_or("-".to_string(), |p| p.to_string());
        println!(
            "{:<40} {:<8} {:<5}{}",
            n.name,
            pid,
            if n.alive { "alive" } else { "dead" },
            if hosts {
                format!("  {}", host_of[&n.id])
            } else {
                String::new()
            }
        );
    }
    println!();
    println!("SERVICE                                  PUB  SUB  TYPE");
    let prefix = cell_prefix(&args.cell);
    let short = |v: &[String]| {
        v.iter()
            .map(|n| n.strip_prefix(&prefix).unwrap_or(n))
            .collect::<Vec<_>>()
            .join(" ")
    };
    for r in &rows {
        println!(
            "{:<40} {:<4} {:<4} {}",
            r.name, r.publishers, r.subscribers, r.type_name
        );
        println!("    published by: {}", short(&r.ports.publishers));
    }
    Ok(0)
}
