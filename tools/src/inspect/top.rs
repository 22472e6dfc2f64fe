//! `cellctl top [CELL]`: a live view of a running cell in the terminal (ratatui):
//! each agent's roles, state, current task, motivation (to help, to persist),
//! recognized class, faults, message rate, CPU and memory (roles, task and
//! motivation from `agent/social`); keys sort (c CPU, m memory, f faults, n name) and quit (q).
//! `--once` prints one JSON snapshot instead.

use super::tap;
use anyhow::Result;
use cell_shared::config::CellConfig;
use cell_shared::frames::*;
use cell_shared::ipc;
use cell_shared::services::{cell_prefix, Topic};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct TopArgs {
    /// Cell name.
    #[arg(default_value = "default")]
    pub cell: String,
    /// The cell file, for the agents' roles.
    #[arg(long)]
    pub cell_file: Option<PathBuf>,
    /// Print one JSON snapshot (after a second of looking) and exit.
    #[arg(long)]
    pub once: bool,
}

/// One process of the cell.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Row {
    pub name: String,
    pub pid: Option<i32>,
    pub alive: bool,
    pub roles: String,
    /// registered, away, or (for other processes) running.
    pub state: String,
    pub task: String,
    /// Motivation to help others and to persist with its action (0..1).
    pub help: Option<f32>,
    pub persist: Option<f32>,
    pub class: Option<i32>,
    pub faults: u32,
    /// Collaboration frames it heard (received and acted on), and from whom
    /// (sender id → frames), from `agent/social`.
    pub heard: u32,
    pub heard_from: BTreeMap<u32, u32>,
    /// Frames it published per second (commands, for a robot; state, for the sim).
    pub msgs_per_s: f64,
    pub cpu_percent: f64,
    pub rss_mb: f64,
}

/// A snapshot of the cell.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Snapshot {
    pub cell: String,
    pub episode: u32,
    pub episodes_total: u32,
    pub tasks_done: u32,
    pub tasks_total: u32,
    pub rows: Vec<Row>,
}

struct Watcher {
    taps: Vec<(Topic, Box<dyn tap::Tap>)>,
    state: Option<SimState>,
    classes: BTreeMap<u32, i32>,
    social: BTreeMap<u32, SocialState>,
    counts: BTreeMap<u32, u64>,
    cpu: BTreeMap<i32, f64>,
    last: Instant,
    roles: BTreeMap<String, String>,
}

impl Watcher {
    fn poll(&mut self) -> Result<()> {
        for (topic, t) in &self.taps {
            let (state, classes, counts, social) = (
                &mut self.state,
                &mut self.classes,
                &mut self.counts,
                &mut self.social,
            );
            t.drain(&mut |f| {
                if *topic == Topic::AgentSocial {
                    if let Ok(s) = serde_json::from_value::<SocialState>(f.json.clone()) {
                        social.insert(f.header.sender, s);
                    }
                    return;
                }
                *counts.entry(f.header.sender).or_default() += 1;
                match topic {
                    Topic::SimState => {
                        *state = serde_json::from_value(f.json.clone()).ok().or(*state)
                    }
                    Topic::VisionAgent => {
                        if let Some(c) = f.json["user_header"]["class"].as_i64() {
                            classes.insert(f.header.sender, c as i32);
                        }
                    }
                    _ => {}
                }
            })?;
        }
        Ok(())
    }

    /// Rows from what was seen since the last snapshot.
    fn snapshot(&mut self, cell: &str, nodes: &[ipc::NodeInfo]) -> Snapshot {
        let secs = self.last.elapsed().as_secs_f64().max(1e-3);
        self.last = Instant::now();
        let state = self.state.unwrap_or_default();
        let prefix = cell_prefix(cell);
        let mut rows = Vec::new();
        for n in nodes {
            let name = n.name.strip_prefix(&prefix).unwrap_or(&n.name).to_string();
            let mut row = Row {
                name: name.clone(),
                pid: n.pid,
                alive: n.alive,
                state: "running".into(),
                ..Default::default()
            };
            if let Some(pid) = n.pid {
                let now = crate::procfs::cpu_seconds(pid).unwrap_or(0.0);
                let before = self.cpu.insert(pid, now).unwrap_or(now);
                row.cpu_percent = 100.0 * (now - before) / secs;
                row.rss_mb = crate::procfs::rss_bytes(pid).unwrap_or(0) as f64 / 1e6;
            }
            // Agents are named KIND-ID.
            let id = ["robot-", "feeder-", "fixture-"]
                .iter()
                .find_map(|k| name.strip_prefix(k))
                .and_then(|i| i.parse::<u32>().ok());
            let sender = if name == "sim" { Some(SIM_SENDER) } else { id };
            if let Some(s) = sender {
                row.msgs_per_s = self.counts.get(&s).copied().unwrap_or(0) as f64 / secs;
            }
            if let Some(id) = id {
                if let Some(r) = state.robot(id) {
                    row.state = if r.registered == 1 {
                        "registered".into()
                    } else {
                        "away".into()
                    };
                    row.faults = r.faults;
                }
                let tasks = state.tasks();
                row.task = tasks
                    .iter()
                    .find(|t| {
                        t.by == id && TaskStatus::from_code(t.status) == Some(TaskStatus::Carried)
                    })
                    .map(|t| format!("carrying part {}", t.part))
                    .unwrap_or_else(|| "idle".into());
                row.class = self.classes.get(&id).copied();
                if let Some(s) = self.social.get(&id) {
                    row.help = Some(s.help);
                    row.persist = Some(s.persist);
                    row.heard = s.received;
                    row.heard_from = s.heard_by_sender().collect();
                    if row.task == "idle" && s.task != NO_TASK {
                        let (ep, part) = task_parts(s.task);
                        row.task = format!("part {part} (episode {ep})");
                    }
                    if s.leading == 1 {
                        row.state = format!("{} leading", row.state);
                    }
                }
            }
            row.roles = id
                .and_then(|id| self.social.get(&id))
                .map(|s| role_names(s.roles))
                .or_else(|| self.roles.get(&name).cloned())
                .unwrap_or_else(|| "-".into());
            rows.push(row);
        }
        self.counts.clear();
        Snapshot {
            cell: cell.to_string(),
            episode: state.episode,
            episodes_total: state.episodes_total,
            tasks_done: state.tasks_done_total,
            tasks_total: state.tasks_total,
            rows,
        }
    }
}

/// The roles of a role-bit set, e.g. `leader,teacher`.
fn role_names(bits: u8) -> String {
    let names: Vec<&str> = cell_shared::config::Role::ALL
        .iter()
        .filter(|r| bits & r.bit() != 0)
        .map(|r| r.name())
        .collect();
    if names.is_empty() {
        "-".into()
    } else {
        names.join(",")
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Sort {
    Name,
    Cpu,
    Memory,
    Faults,
}

fn sorted(mut rows: Vec<Row>, by: Sort) -> Vec<Row> {
    match by {
        Sort::Name => rows.sort_by(|a, b| a.name.cmp(&b.name)),
        Sort::Cpu => rows.sort_by(|a, b| b.cpu_percent.total_cmp(&a.cpu_percent)),
        Sort::Memory => rows.sort_by(|a, b| b.rss_mb.total_cmp(&a.rss_mb)),
        Sort::Faults => rows.sort_by_key(|r| std::cmp::Reverse(r.faults)),
    }
    rows
}

pub fn run(args: TopArgs) -> Result<u8> {
    let (node, services) = super::attach(&args.cell, "top")?;
    let me = node.name().as_str().to_string();
    let roles: BTreeMap<String, String> = match &args.cell_file {
        Some(p) => CellConfig::load(p)?
            .agents
            .iter()
            .map(|a| {
                (
                    a.name(),
                    a.roles
                        .iter()
                        .map(|r| format!("{r:?}").to_lowercase())
                        .collect::<Vec<_>>()
                        .join(","),
                )
            })
            .collect(),
        None => BTreeMap::new(),
    };
    let mut taps = Vec::new();
    for topic in [
        Topic::SimState,
        Topic::ActuatorCmd,
        Topic::VisionAgent,
        Topic::AgentSocial,
    ] {
        if let Ok(t) = tap::open(&node, &services, topic, false) {
            taps.push((topic, t));
        }
    }
    if taps.is_empty() {
        anyhow::bail!(
            "cell {:?} is not up: none of its services could be opened",
            args.cell
        );
    }
    let mut w = Watcher {
        taps,
        state: None,
        classes: BTreeMap::new(),
        social: BTreeMap::new(),
        counts: BTreeMap::new(),
        cpu: BTreeMap::new(),
        last: Instant::now(),
        roles,
    };
    // Every host's nodes (a cell over several hosts on this machine).
    let domains = crate::up::hosts::domains_of(&args.cell)?;
    let nodes = |me: &str| -> Result<Vec<ipc::NodeInfo>> {
        let mut all = Vec::new();
        for (_, config) in &domains {
            all.extend(
                ipc::list_nodes(config, &cell_prefix(&args.cell), false)?
                    .0
                    .into_iter()
                    .filter(|n| n.name != me),
            );
        }
        Ok(all)
    };
    if args.once {
        let _ = w.snapshot(&args.cell, &nodes(&me)?); // the CPU baseline
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(1) {
            w.poll()?;
            if node.wait(Duration::from_millis(20)).is_err() {
                break;
            }
        }
        let snap = w.snapshot(&args.cell, &nodes(&me)?);
        println!("{}", serde_json::to_string(&snap)?);
        return Ok(0);
    }
    tui(&mut w, &args.cell, &node, || nodes(&me))
}

fn tui(
    w: &mut Watcher,
    cell: &str,
    node: &iceoryx2::node::Node<ipc::Ipc>,
    nodes: impl Fn() -> Result<Vec<ipc::NodeInfo>>,
) -> Result<u8> {
    use ratatui::crossterm::event::{self, Event, KeyCode};
    use ratatui::layout::Constraint;
    use ratatui::widgets::{Block, Row as TRow, Table};
    let mut terminal = ratatui::init();
    let mut sort = Sort::Name;
    let mut snap = w.snapshot(cell, &nodes()?);
    let mut last = Instant::now();
    let result = (|| -> Result<()> {
        loop {
            w.poll()?;
            if last.elapsed() >= Duration::from_secs(1) {
                snap = w.snapshot(cell, &nodes()?);
                last = Instant::now();
            }
            let rows = sorted(snap.rows.clone(), sort);
            let title = format!(
                " cell {} | episode {}/{} | tasks {}/{} | sort {:?} (c m f n, q quits) ",
                snap.cell,
                snap.episode + 1,
                snap.episodes_total,
                snap.tasks_done,
                snap.tasks_total,
                sort
            );
            terminal.draw(|f| {
                let header = TRow::new([
                    "process",
                    "pid",
                    "roles",
                    "state",
                    "task",
                    "help",
                    "persist",
                    "class",
                    "faults",
                    "heard (from id:frames)",
                    "msg/s",
                    "cpu %",
                    "rss MB",
                ]);
                let body: Vec<TRow> = rows
                    .iter()
                    .map(|r| {
                        TRow::new(vec![
                            r.name.clone(),
                            r.pid.map_or("-".into(), |p| p.to_string()),
                            r.roles.clone(),
                            if r.alive {
                                r.state.clone()
                            } else {
                                "dead".into()
                            },
                            r.task.clone(),
                            r.help.map_or("-".into(), |v| format!("{v:.2}")),
                            r.persist.map_or("-".into(), |v| format!("{v:.2}")),
                            r.class.map_or("-".into(), |c| c.to_string()),
                            r.faults.to_string(),
                            heard_text(r),
                            format!("{:.0}", r.msgs_per_s),
                            format!("{:.1}", r.cpu_percent),
                            format!("{:.1}", r.rss_mb),
                        ])
                    })
                    .collect();
                let widths = [
                    Constraint::Length(16),
                    Constraint::Length(8),
                    Constraint::Length(24),
                    Constraint::Length(18),
                    Constraint::Length(22),
                    Constraint::Length(5),
                    Constraint::Length(7),
                    Constraint::Length(6),
                    Constraint::Length(7),
                    Constraint::Length(30),
                    Constraint::Length(7),
                    Constraint::Length(7),
                    Constraint::Length(7),
                ];
                let table = Table::new(body, widths)
                    .header(header)
                    .block(Block::bordered().title(title.clone()));
                f.render_widget(table, f.area());
            })?;
            if event::poll(Duration::from_millis(200))? {
                if let Event::Key(k) = event::read()? {
                    match k.code {
                        KeyCode::Char('q') | KeyCode::Esc => return Ok(()),
                        KeyCode::Char('c') => sort = Sort::Cpu,
                        KeyCode::Char('m') => sort = Sort::Memory,
                        KeyCode::Char('f') => sort = Sort::Faults,
                        KeyCode::Char('n') => sort = Sort::Name,
                        _ => {}
                    }
                }
            }
            if node.wait(Duration::from_millis(1)).is_err() {
                return Ok(());
            }
        }
    })();
    ratatui::restore();
    result.map(|_| 0)
}

/// What a row heard, for the table: the total, then each sender's share.
fn heard_text(r: &Row) -> String {
    if r.heard == 0 {
        return "-".into();
    }
    let from: Vec<String> = r
        .heard_from
        .iter()
        .map(|(id, n)| format!("{id}:{n}"))
        .collect();
    format!("{} ({})", r.heard, from.join(" "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn role_bits_read_as_names() {
        use cell_shared::config::Role;
        assert_eq!(
            role_names(Role::Leader.bit() | Role::Teacher.bit()),
            "leader,teacher"
        );
        assert_eq!(role_names(0), "-");
    }

    #[test]
    fn sorts_by_what_was_asked() {
        let rows = vec![
            Row {
                name: "b".into(),
                cpu_percent: 1.0,
                rss_mb: 5.0,
                faults: 3,
                ..Default::default()
            },
            Row {
                name: "a".into(),
                cpu_percent: 9.0,
                rss_mb: 1.0,
                faults: 1,
                ..Default::default()
            },
        ];
        let names = |v: Vec<Row>| v.into_iter().map(|r| r.name).collect::<Vec<_>>();
        assert_eq!(names(sorted(rows.clone(), Sort::Name)), vec!["a", "b"]);
        assert_eq!(names(sorted(rows.clone(), Sort::Cpu)), vec!["a", "b"]);
        assert_eq!(names(sorted(rows.clone(), Sort::Memory)), vec!["b", "a"]);
        assert_eq!(names(sorted(rows, Sort::Faults)), vec!["b", "a"]);
    }
}
