//! Hosts of a cell: each an iceoryx2 domain of its own (its own resource prefix),
//! joined to the first host by a Zenoh link. The first host runs the sim, the
//! recorder, the supervisor and every agent no other host names; an empty list
//! is one host.

use super::validate::invalid;
use super::{CellConfig, ConfigError};
use crate::topics::{Owners, Reader, Topic};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// Longest host name: it becomes part of the host's iceoryx2 prefix.
pub const MAX_HOST_NAME: usize = 16;

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HostConfig {
    /// Lower-case letters, digits and `-`.
    pub name: String,
    /// Ids of the agents that run here (the first host also runs every agent no
    /// host names).
    #[serde(default)]
    pub agents: Vec<u32>,
}

/// How a host's link joins the others.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkConfig {
    /// A link that has not reached every host it connects to within this long
    /// exits with an error naming them (and is started again by the
    /// supervisor, as an agent is), instead of waiting for ever.
    pub connect_timeout_ms: u64,
}

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            connect_timeout_ms: 10_000,
        }
    }
}

/// How long an agent in a cell of several hosts holds a state for what it
/// follows before it acts on it anyway (`agents/src/awaited.rs`): the stall
/// timeout must be longer, or a held agent would be dropped from the tick.
pub const HOLD_LIMIT_MS: u64 = 1_000;

impl CellConfig {
    /// Whether the cell spans more than one host (and so needs links).
    pub fn multi_host(&self) -> bool {
        self.hosts.len() > 1
    }

    /// Index in `hosts` of the host agent `id` runs on (0: the first host, also
    /// for a cell of one host).
    pub fn host_index_of(&self, id: u32) -> usize {
        self.hosts
            .iter()
            .enumerate()
            .skip(1)
            .find(|(_, h)| h.agents.contains(&id))
            .map_or(0, |(i, _)| i)
    }

    /// The agents that run on host `index`.
    pub fn agents_on_host(&self, index: usize) -> Vec<u32> {
        self.agents
            .iter()
            .map(|a| a.id)
            .filter(|&id| self.host_index_of(id) == index)
            .collect()
    }

    /// The topics a link of host `index` carries: for another host, what its
    /// agents read and what they send; for the first host, those of every other
    /// host. The fixture's sensor crosses only to a host that runs the fixture.
    pub fn crossing_topics(&self, index: usize) -> Vec<Topic> {
        let hosts: Vec<usize> = match index {
            0 => (1..self.hosts.len()).collect(),
            i => vec![i],
        };
        let readers: Vec<Reader> = hosts
            .iter()
            .flat_map(|&h| self.agents_on_host(h))
            .filter_map(|id| self.agent(id).map(|a| Reader::agent(a.kind)))
            .collect();
        Topic::ALL
            .iter()
            .copied()
            .filter(|&t| {
                !readers.is_empty()
                    && (t.spec().owners == Owners::Agents
                        || (Topic::AGENT_READS.contains(&t)
                            && readers.iter().any(|r| r.may_read(t))))
            })
            .collect()
    }

    pub(super) fn validate_hosts(&self) -> Result<(), ConfigError> {
        if self.multi_host() {
            if self.link.connect_timeout_ms == 0 {
                return Err(invalid("link.connect_timeout_ms", "must be at least 1"));
            }
            if self.clock.stall_timeout_ms <= HOLD_LIMIT_MS {
                return Err(invalid(
                    "clock.stall_timeout_ms",
                    format!(
                        "must be more than {HOLD_LIMIT_MS} in a cell of several hosts: an agent holds a state that long for the frames it follows"
                    ),
                ));
            }
        }
        let mut names = HashSet::new();
        let mut placed = HashSet::new();
        for (i, host) in self.hosts.iter().enumerate() {
            let name_ok = !host.name.is_empty()
                && host.name.len() <= MAX_HOST_NAME
                && host
                    .name
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
            if !name_ok {
                return Err(invalid(
                    format!("hosts[{i}].name"),
                    format!(
                        "{:?} is not a host name: use 1 to {MAX_HOST_NAME} lower-case letters, digits or '-'",
                        host.name
                    ),
                ));
            }
            if !names.insert(host.name.as_str()) {
                return Err(invalid(
                    format!("hosts[{i}].name"),
                    format!("{:?} names a host twice", host.name),
                ));
            }
            if i > 0 && host.agents.is_empty() {
                return Err(invalid(
                    format!("hosts[{i}].agents"),
                    format!(
                        "host {:?} runs no agent: only the first host may (it runs the sim)",
                        host.name
                    ),
                ));
            }
            for &id in &host.agents {
                if self.agent(id).is_none() {
                    return Err(invalid(
                        format!("hosts[{i}].agents"),
                        format!("names agent {id}, which the cell does not have"),
                    ));
                }
                if !placed.insert(id) {
                    return Err(invalid(
                        format!("hosts[{i}].agents"),
                        format!("names agent {id}, which another host (or this one) names already: an agent runs on one host"),
                    ));
                }
            }
        }
        Ok(())
    }
}
