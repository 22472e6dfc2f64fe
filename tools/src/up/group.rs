//! The cell's children as one group: the recorder first (when it runs, so that
//! it misses nothing), the links to other hosts, the sim, the agents, in one
//! process group; an agent or a link can be started again by its spec. Dropping
//! the group stops them in order (agents, the sim, the links, the recorder last
//! so that it records everything) and removes what dead ones left in shared
//! memory, in every host's domain, on every path out of `cellctl up`.

use crate::children::{self, ChildProc};
use anyhow::{bail, Result};
use cell_shared::ipc;
use iceoryx2::config::Config;
use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::time::{Duration, Instant};

/// How long a child gets to stop after SIGTERM before SIGKILL.
const GRACE: Duration = Duration::from_secs(5);
/// How long a link may take to stop. Its drop closes its Zenoh session, which
/// waits for a peer that is gone: about 5 s here (4.96 to 5.17 s in the hosts
/// tests), at most Zenoh's own 10 s. Killed at 5 s, a link was often still in
/// that close (seen with gdb), and a hosts test once found a listener of one
/// half removed.
const LINK_GRACE: Duration = Duration::from_secs(12);

/// A link that ends sooner than this after its start cannot start (a bad
/// Zenoh config, a socket taken): it is not started again.
pub const LINK_MIN_RUN: Duration = Duration::from_secs(1);

/// How to start a child (again).
#[derive(Debug, Clone)]
pub struct Spec {
    pub name: String,
    pub program: PathBuf,
    pub args: Vec<String>,
    /// Added to the environment (an agent's host prefix, say).
    pub env: Vec<(String, String)>,
    pub log: PathBuf,
}

impl Spec {
    /// A child started with our environment.
    pub fn plain(name: String, program: PathBuf, args: Vec<String>, log: PathBuf) -> Self {
        Self {
            name,
            program,
            args,
            env: Vec::new(),
            log,
        }
    }

    fn spawn(&self, group: Option<i32>) -> Result<ChildProc> {
        ChildProc::spawn(
            &self.name,
            &self.program,
            &self.args,
            &self.env,
            &self.log,
            group,
        )
    }
}

/// A child that ended: who, and how.
#[derive(Debug, Clone)]
pub struct Ended {
    pub name: String,
    pub pid: i32,
    pub status: ExitStatus,
}

impl Ended {
    /// `robot-2 (pid 41) was killed by signal 9 (SIGKILL)`.
    pub fn describe(&self) -> String {
        format!(
            "{} (pid {}) {}",
            self.name,
            self.pid,
            children::describe_exit(&self.status)
        )
    }
}

/// The children of one cell.
#[derive(Debug)]
pub struct ChildGroup {
    /// Every host's iceoryx2 config, the first host's first.
    configs: Vec<Config>,
    /// Prefix of the cell's node names.
    prefix: String,
    run_dir: PathBuf,
    recorder: Option<ChildProc>,
    sim: Option<ChildProc>,
    agents: Vec<ChildProc>,
    specs: Vec<Spec>,
    links: Vec<ChildProc>,
    link_specs: Vec<Spec>,
    /// When each link was (last) started.
    link_started: Vec<Instant>,
    /// The process group every child joins (led by the first one started).
    group: Option<i32>,
}

impl ChildGroup {
    /// The group of a cell whose hosts' iceoryx2 configs are `configs` (the
    /// first host's first).
    pub fn new(configs: Vec<Config>, prefix: String, run_dir: &Path) -> Self {
        Self {
            configs,
            prefix,
            run_dir: run_dir.to_path_buf(),
            recorder: None,
            sim: None,
            agents: Vec::new(),
            specs: Vec::new(),
            links: Vec::new(),
            link_specs: Vec::new(),
            link_started: Vec::new(),
            group: None,
        }
    }

    fn spawn(&mut self, spec: &Spec) -> Result<ChildProc> {
        let c = spec.spawn(self.group)?;
        self.group.get_or_insert(c.pid);
        Ok(c)
    }

    /// Starts the recorder and waits until it says it is ready (`ready` exists).
    pub fn start_recorder(&mut self, spec: &Spec, ready: &Path, within: Duration) -> Result<()> {
        let r = self.spawn(spec)?;
        let log = spec.log.display().to_string();
        self.recorder = Some(r);
        let deadline = Instant::now() + within;
        while !ready.exists() {
            if let Some(status) = self.recorder.as_mut().and_then(ChildProc::poll) {
                bail!(
                    "the recorder {}; see {log}",
                    children::describe_exit(&status)
                );
            }
            if Instant::now() > deadline {
                bail!("the recorder was not ready within {within:?}; see {log}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        Ok(())
    }

    pub fn start_sim(&mut self, spec: &Spec) -> Result<i32> {
        let s = self.spawn(spec)?;
        let pid = s.pid;
        self.sim = Some(s);
        Ok(pid)
    }

    /// Starts a link to another host; its index is the order of starting.
    pub fn start_link(&mut self, spec: Spec) -> Result<()> {
        let l = self.spawn(&spec)?;
        self.links.push(l);
        self.link_specs.push(spec);
        self.link_started.push(Instant::now());
        Ok(())
    }

    /// Links that ended since the last look: their index, what ended and how
    /// long it had run. What their ports left is removed, so that a new link
    /// may take their places.
    pub fn ended_links(&mut self) -> Vec<(usize, Ended, Duration)> {
        let mut out = Vec::new();
        for (i, link) in self.links.iter_mut().enumerate() {
            if let Some(status) = link.poll() {
                let ended = Ended {
                    name: link.name.clone(),
                    pid: link.pid,
                    status,
                };
                out.push((i, ended, self.link_started[i].elapsed()));
            }
        }
        if !out.is_empty() {
            self.remove_dead_nodes();
            self.write_pids();
        }
        out
    }

    /// Starts link `i` again (a link holds no state of the cell's: what it
    /// lost, the recorder counts); returns its new pid.
    pub fn restart_link(&mut self, i: usize) -> Result<i32> {
        let l = self.spawn(&self.link_specs[i].clone())?;
        let pid = l.pid;
        self.links[i] = l;
        self.link_started[i] = Instant::now();
        self.write_pids();
        Ok(pid)
    }

    /// Link `i`'s log file.
    pub fn link_log(&self, i: usize) -> &Path {
        &self.link_specs[i].log
    }

    /// Starts an agent; its index is the order of starting.
    pub fn start_agent(&mut self, spec: Spec) -> Result<()> {
        let a = self.spawn(&spec)?;
        self.agents.push(a);
        self.specs.push(spec);
        Ok(())
    }

    /// Starts agent `i` again; returns its new pid.
    pub fn restart_agent(&mut self, i: usize) -> Result<i32> {
        let spec = self.specs[i].clone();
        let a = self.spawn(&spec)?;
        let pid = a.pid;
        self.agents[i] = a;
        self.write_pids();
        Ok(pid)
    }

    pub fn agents(&self) -> &[ChildProc] {
        &self.agents
    }

    pub fn links(&self) -> &[ChildProc] {
        &self.links
    }

    pub fn agent_count(&self) -> usize {
        self.agents.len()
    }

    /// SIGKILL to agent `i` (it is hung: it would not heed SIGTERM).
    pub fn kill_agent(&self, i: usize) {
        self.agents[i].kill();
    }

    /// Agents that ended since the last look, by index.
    pub fn ended_agents(&mut self) -> Vec<(usize, Ended)> {
        let mut out = Vec::new();
        for (i, a) in self.agents.iter_mut().enumerate() {
            if let Some(status) = a.poll() {
                out.push((
                    i,
                    Ended {
                        name: a.name.clone(),
                        pid: a.pid,
                        status,
                    },
                ));
            }
        }
        out
    }

    /// The sim or the recorder, if it ended since the last look.
    pub fn ended_others(&mut self) -> Vec<Ended> {
        let mut out = Vec::new();
        for c in self.sim.iter_mut().chain(self.recorder.iter_mut()) {
            if let Some(status) = c.poll() {
                out.push(Ended {
                    name: c.name.clone(),
                    pid: c.pid,
                    status,
                });
            }
        }
        out
    }

    pub fn sim_running(&self) -> bool {
        self.sim.as_ref().is_some_and(ChildProc::running)
    }

    /// `run/pids`: every process of the cell, `NAME PID` a line ([`read_pids`]).
    pub fn write_pids(&self) {
        let pids: String = self
            .sim
            .iter()
            .chain(self.agents.iter())
            .chain(self.links.iter())
            .chain(self.recorder.iter())
            // A pid of a child that ended may be anyone's by now.
            .filter(|c| c.running())
            .map(|c| format!("{} {}\n", c.name, c.pid))
            .collect();
        if let Err(e) = std::fs::write(self.run_dir.join("pids"), pids) {
            tracing::warn!("cannot write the pid list: {e}");
        }
    }

    /// Removes what dead nodes of the cell left, in every host's domain. Under
    /// `cellctl up` the sim leaves this to the supervisor; iceoryx2 itself
    /// still cleans dead nodes in every process that makes or drops a node, and
    /// one that dies while cleaning leaves a node half removed, which
    /// [`ipc::list_nodes`] finishes. Returns how many dead nodes are still not
    /// clean.
    pub fn remove_dead_nodes(&self) -> usize {
        let mut left = 0;
        for config in &self.configs {
            match ipc::list_nodes(config, &self.prefix, true) {
                Ok((nodes, cleaned)) => {
                    if cleaned > 0 {
                        tracing::info!("removed the stale resources of {cleaned} dead node(s)");
                    }
                    left += nodes
                        .iter()
                        .filter(|n| !n.alive)
                        .count()
                        .saturating_sub(cleaned);
                }
                Err(e) => tracing::warn!("cannot list nodes: {e}"),
            }
        }
        left
    }

    /// Stops every child in order and cleans up after them.
    pub fn shutdown(&mut self) {
        let groups: [(Vec<&mut ChildProc>, Duration); 4] = [
            (self.agents.iter_mut().collect(), GRACE),
            (self.sim.iter_mut().collect(), GRACE),
            (self.links.iter_mut().collect(), LINK_GRACE),
            (self.recorder.iter_mut().collect(), GRACE),
        ];
        for (mut group, grace) in groups {
            for name in children::stop(&mut group, grace) {
                tracing::warn!("{name} did not stop within {grace:?}: killed");
            }
        }
        // Whatever a killed child left behind goes now (again, briefly, while one
        // is still being cleaned by another process).
        for _ in 0..5 {
            if self.remove_dead_nodes() == 0 {
                break;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        self.agents.clear();
        self.links.clear();
        self.sim = None;
        self.recorder = None;
    }
}

impl Drop for ChildGroup {
    fn drop(&mut self) {
        if self.sim.is_some()
            || self.recorder.is_some()
            || !self.agents.is_empty()
            || !self.links.is_empty()
        {
            self.shutdown();
        }
    }
}

/// The processes of a cell `cellctl up` runs, from `run/pids`: `(name, pid)`.
pub fn read_pids(run_dir: &Path) -> Vec<(String, i32)> {
    std::fs::read_to_string(run_dir.join("pids"))
        .unwrap_or_default()
        .lines()
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            Some((it.next()?.to_string(), it.next()?.parse().ok()?))
        })
        .collect()
}
