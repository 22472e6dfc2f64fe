//! Hosts of a cell: each an iceoryx2 domain of its own (its own resource prefix),
//! joined to the first host by a Zenoh link. The first host runs the sim, the
//! recorder, the supervisor and every agent no other host names; an empty list
//! is one host.

use super::validate::invalid;
use super::{CellConfig, ClockMode, ConfigError};
use crate::topics::{Owners, Reader, Topic};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// Longest host name: it becomes part of the host's iceoryx2 prefix.
pub const MAX_HOST_NAME: usize = 16;

#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HostConfig {
    /// Lower-case letters, digits and `-`.
    pub name: String,
    /// Ids of the agents that run here (the first host also runs every agent no
    /// host names).
    #[serde(default)]
    pub agents: Vec<u32>,
    /// `host:port` where this host's link listens for the links of the hosts
    /// after it, over TLS with both sides' certificates checked (`[link.tls]`):
    /// for hosts on different machines. None (on every host): the hosts share
    /// this machine and their links meet on Unix sockets in the run folder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub address: Option<String>,
}

/// How a host's link joins the others.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkConfig {
    /// A link that has not reached every host it connects to within this long
    /// exits with an error naming them (and is started again by the
    /// supervisor, as an agent is), instead of waiting for ever.
    pub connect_timeout_ms: u64,
    /// A part of the cell started on its own (`cellctl up --host`) without the
    /// sim ends (`sim-silent`) when no state has come through its link for this
    /// long since the last one, its link running all along: the first host's
    /// part has ended or cannot be reached, and waiting longer would wait for
    /// ever. Never less than a pause the sim or a restarted link may make
    /// ([`CellConfig::sim_silence`]).
    pub sim_silence_ms: u64,
    /// The certificates of links that meet over TCP (hosts with an `address`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tls: Option<TlsConfig>,
}

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            connect_timeout_ms: 10_000,
            sim_silence_ms: 30_000,
            tls: None,
        }
    }
}

/// Mutual TLS between links: each side shows `cert` (signed by `ca`) and
/// accepts only a peer whose certificate `ca` signed, for the name or address
/// it connects to. PEM files, read on the machine the link runs on (relative
/// paths from where `cellctl up` runs).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsConfig {
    /// The certificate authority that signed every host's certificate.
    pub ca: std::path::PathBuf,
    /// This host's certificate.
    pub cert: std::path::PathBuf,
    /// This host's private key.
    pub key: std::path::PathBuf,
}

/// Whether `address` is `host:port` with a port from 1 to 65535 (an IPv6
/// host in brackets).
fn is_host_port(address: &str) -> bool {
    let Some((host, port)) = address.rsplit_once(':') else {
        return false;
    };
    let host_ok = match host.strip_prefix('[') {
        Some(v6) => v6
            .strip_suffix(']')
            .is_some_and(|a| a.parse::<std::net::Ipv6Addr>().is_ok()),
        None => {
            !host.is_empty()
                && host
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '.' || c == '-')
        }
    };
    host_ok && port.parse::<u16>().is_ok_and(|p| p > 0)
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

    /// How long a part without the sim waits for the next state (while the sim
    /// runs; waiting for registrations it waits `register_timeout_ms` too): the
    /// configured silence, but never less than any pause the sim or a restarted
    /// link may make — the stall timeout plus the hold, a link's connect
    /// timeout, two periods of real time.
    pub fn sim_silence(&self) -> std::time::Duration {
        let realtime = match self.clock.mode {
            ClockMode::Realtime if self.clock.rate_hz > 0.0 => 2_000.0 / self.clock.rate_hz,
            _ => 0.0,
        };
        let floor = (self.clock.stall_timeout_ms + HOLD_LIMIT_MS)
            .max(self.link.connect_timeout_ms)
            .max(realtime.ceil() as u64);
        std::time::Duration::from_millis(self.link.sim_silence_ms.max(floor))
    }

    pub(super) fn validate_hosts(&self) -> Result<(), ConfigError> {
        if self.multi_host() {
            if self.link.connect_timeout_ms == 0 {
                return Err(invalid("link.connect_timeout_ms", "must be at least 1"));
            }
            if self.link.sim_silence_ms == 0 {
                return Err(invalid("link.sim_silence_ms", "must be at least 1"));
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
        self.validate_addresses()?;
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

    /// Hosts on several machines: every host has an address (each listens for
    /// the hosts after it), none twice, and the links' certificates are given;
    /// certificates without addresses would secure nothing, so they are refused.
    fn validate_addresses(&self) -> Result<(), ConfigError> {
        let with = self.hosts.iter().filter(|h| h.address.is_some()).count();
        if with == 0 {
            return match self.link.tls {
                Some(_) if self.multi_host() => Err(invalid(
                    "link.tls",
                    "no host has an address: hosts on this machine meet on Unix sockets, which need no certificates",
                )),
                _ => Ok(()),
            };
        }
        if !self.multi_host() {
            return Err(invalid(
                "hosts[0].address",
                "a cell of one host has no link to listen for",
            ));
        }
        let mut seen = HashSet::new();
        for (i, host) in self.hosts.iter().enumerate() {
            let key = format!("hosts[{i}].address");
            let Some(address) = &host.address else {
                return Err(invalid(
                    key,
                    format!(
                        "host {:?} has no address while another has one: hosts on several machines each need one",
                        host.name
                    ),
                ));
            };
            if !is_host_port(address) {
                return Err(invalid(
                    key,
                    format!("{address:?} is not host:port (a port from 1 to 65535)"),
                ));
            }
            if !seen.insert(address.as_str()) {
                return Err(invalid(
                    key,
                    format!("{address:?} is another host's address"),
                ));
            }
        }
        match &self.link.tls {
            None => Err(invalid(
                "link.tls",
                "hosts with addresses meet over TCP: give ca, cert and key (their links show each other certificates)",
            )),
            Some(_) => Ok(()),
        }
    }
}
