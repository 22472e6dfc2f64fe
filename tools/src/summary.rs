//! The run summary of `cellctl up --summary FILE`, made from the last `sim/state`;
//! `soak`, `report` and the tests read it back as this type.

use crate::record::RecordSummary;
use crate::up::policy::EndReason;
use cell_shared::frames::{SimPhase, SimState, SocialState, TaskMetrics, NO_CLASS};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct AgentSummary {
    pub actions: u32,
    pub faults: u32,
    pub tasks_done: u32,
    pub rejected: u32,
}

/// What an agent's social layer did, from its last `agent/social` (its counts
/// start again when it is started again).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
pub struct SocialSummary {
    pub sent: u32,
    pub received: u32,
    /// Frames received and acted on, by sender (`agent-ID`).
    pub heard_from: BTreeMap<String, u32>,
    pub dropped: u32,
    pub helped: u32,
    /// Distributed criticism as an opponent: alternatives proposed, accepted,
    /// and the actions they were expected to save.
    pub criticized: u32,
    pub criticism_won: u32,
    pub criticism_saved: f64,
    /// The leader's verdicts filed on this agent's plans (arbitration).
    #[serde(default)]
    pub judged: u32,
    /// Calls and requests for help it refused for want of motivation, and
    /// inhibitions of its drive to help it received.
    #[serde(default)]
    pub unwilling: u32,
    #[serde(default)]
    pub help_inhibited: u32,
}

impl SocialSummary {
    pub fn of(s: &SocialState) -> Self {
        Self {
            sent: s.sent,
            received: s.received,
            heard_from: s
                .heard_by_sender()
                .map(|(id, n)| (format!("agent-{id}"), n))
                .collect(),
            dropped: s.dropped_total(),
            helped: s.helped,
            criticized: s.criticized,
            criticism_won: s.criticism_won,
            criticism_saved: s.criticism_saved as f64,
            judged: s.judged,
            unwilling: s.unwilling,
            help_inhibited: s.help_inhibited,
        }
    }
}

/// Distributed criticism over the cell: alternatives proposed, accepted, and the
/// actions they were expected to save against the awards they replaced.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
pub struct CriticismSummary {
    pub proposed: u32,
    pub accepted: u32,
    pub actions_saved: f64,
}

impl std::ops::Add for CriticismSummary {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self {
            proposed: self.proposed + o.proposed,
            accepted: self.accepted + o.accepted,
            actions_saved: self.actions_saved + o.actions_saved,
        }
    }
}

/// One finished task: the robot's metrics joined with the sim's ground truth.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TaskRecord {
    pub robot: String,
    pub episode: u32,
    pub part: u8,
    pub class: Option<i32>,
    pub actions: u32,
    pub faults: u32,
    pub trials: u32,
    pub experience_used: bool,
    pub plan_steps: u32,
    pub plan_kept: u32,
    /// The task's optimal action count (from `sim/truth`), if it was seen.
    pub optimal: Option<u32>,
    /// actions ÷ optimal.
    pub actions_vs_optimal: Option<f64>,
}

/// The recorder's account of a run (from its `record.json`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Recording {
    pub file: String,
    pub messages: u64,
    /// Samples published and never recorded.
    pub lost: u64,
    pub channels: Vec<String>,
}

impl Recording {
    /// The account in `record.json`, if the recorder wrote one.
    pub fn read(path: &Path) -> Option<Self> {
        let r: RecordSummary = serde_json::from_slice(&std::fs::read(path).ok()?).ok()?;
        Some(Self {
            file: r.file,
            messages: r.messages,
            lost: r.lost,
            channels: r.channels,
        })
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    pub cell: String,
    /// Episodes that ended.
    pub episodes: u32,
    pub episodes_total: u32,
    pub tasks_done: u32,
    pub tasks_total: u32,
    pub faults: u32,
    /// Ticks of the whole run.
    pub ticks: u64,
    /// Sim time from the first running tick to the last state seen.
    pub running_seconds: f64,
    /// Share of the machine's CPU time (all cores) idle from the first running
    /// state to the end of the run, from `/proc/stat`.
    #[serde(default)]
    pub cpu_idle_percent: Option<f64>,
    /// Agent wake-ups ÷ agent-ticks (what the loop costs: 1 is one wake-up an
    /// agent a tick), from the counts the agents' commands carry.
    #[serde(default)]
    pub wakeups_per_tick: Option<f64>,
    /// Commands the sim ignored (unknown sender, other contract version).
    pub frames_ignored: u32,
    pub agents: BTreeMap<String, AgentSummary>,
    /// Children that died while the cell ran, with how.
    pub deaths: Vec<String>,
    /// Agents started again after they died (when, who, which restart).
    pub restarts: Vec<String>,
    /// Why the run ended.
    pub ended: EndReason,
    /// Digest of the world after the last tick.
    pub state_digest: String,
    /// Every finished task, in the order reported.
    pub task_records: Vec<TaskRecord>,
    /// The recorder's account, when it ran.
    pub recording: Option<Recording>,
    /// Each agent's social layer (`agent-ID`), from its last `agent/social`.
    #[serde(default)]
    pub social: BTreeMap<String, SocialSummary>,
    #[serde(default)]
    pub criticism: CriticismSummary,
}

impl Summary {
    pub fn from_state(
        cell: &str,
        state: Option<&SimState>,
        deaths: Vec<String>,
        ended: EndReason,
    ) -> Self {
        let Some(s) = state else {
            return Self {
                cell: cell.into(),
                episodes: 0,
                episodes_total: 0,
                tasks_done: 0,
                tasks_total: 0,
                faults: 0,
                ticks: 0,
                running_seconds: 0.0,
                cpu_idle_percent: None,
                wakeups_per_tick: None,
                frames_ignored: 0,
                agents: BTreeMap::new(),
                deaths,
                restarts: Vec::new(),
                ended,
                state_digest: String::new(),
                task_records: Vec::new(),
                recording: None,
                social: BTreeMap::new(),
                criticism: CriticismSummary::default(),
            };
        };
        let episodes = match s.phase() {
            Some(SimPhase::Finished) => s.episodes_total,
            Some(SimPhase::Running) => s.episode,
            _ => 0,
        };
        let agents = s
            .robots()
            .iter()
            .map(|r| {
                (
                    format!("robot-{}", r.id),
                    AgentSummary {
                        actions: r.actions,
                        faults: r.faults,
                        tasks_done: r.tasks_done,
                        rejected: r.rejected,
                    },
                )
            })
            .collect();
        Self {
            cell: cell.into(),
            episodes,
            episodes_total: s.episodes_total,
            tasks_done: s.tasks_done_total,
            tasks_total: s.tasks_total,
            faults: s.faults_total,
            ticks: s.header.tick,
            running_seconds: 0.0,
            cpu_idle_percent: None,
            wakeups_per_tick: None,
            frames_ignored: s.frames_ignored,
            agents,
            deaths,
            restarts: Vec::new(),
            ended,
            state_digest: format!("{:016x}", s.digest),
            task_records: Vec::new(),
            recording: None,
            social: BTreeMap::new(),
            criticism: CriticismSummary::default(),
        }
    }

    /// Each agent's last social state, and the criticism they add up to.
    pub fn set_social(&mut self, latest: &BTreeMap<u32, SocialState>) {
        self.social = latest
            .iter()
            .map(|(id, s)| (format!("agent-{id}"), SocialSummary::of(s)))
            .collect();
        let all = self.social.values();
        self.criticism = CriticismSummary {
            proposed: all.clone().map(|s| s.criticized).sum(),
            accepted: all.clone().map(|s| s.criticism_won).sum(),
            actions_saved: all.map(|s| s.criticism_saved).sum(),
        };
    }

    /// Joins the robots' task metrics with the optimum of each task.
    pub fn set_tasks(
        &mut self,
        metrics: &[TaskMetrics],
        optimal: &std::collections::BTreeMap<u32, Vec<u32>>,
    ) {
        self.task_records = metrics
            .iter()
            .map(|m| {
                let opt = optimal
                    .get(&m.episode)
                    .and_then(|o| o.get(m.part as usize))
                    .copied()
                    .filter(|&o| o > 0);
                TaskRecord {
                    robot: format!("robot-{}", m.header.sender),
                    episode: m.episode,
                    part: m.part,
                    class: (m.class != NO_CLASS).then_some(m.class),
                    actions: m.actions,
                    faults: m.faults,
                    trials: m.trials,
                    experience_used: m.experience_used != 0,
                    plan_steps: m.plan_steps,
                    plan_kept: m.plan_kept,
                    optimal: opt,
                    actions_vs_optimal: opt.map(|o| m.actions as f64 / o as f64),
                }
            })
            .collect();
    }

    /// One line of progress for people.
    pub fn progress_line(state: &SimState) -> String {
        let phase = match state.phase() {
            Some(SimPhase::Waiting) => "waiting for agents".to_string(),
            Some(SimPhase::Running) => format!(
                "episode {}/{} tick {}",
                state.episode + 1,
                state.episodes_total,
                state.episode_tick
            ),
            Some(SimPhase::Finished) => format!("all {} episodes over, idle", state.episodes_total),
            None => "unknown phase".into(),
        };
        let faults: Vec<String> = state
            .robots()
            .iter()
            .map(|r| {
                format!(
                    "robot-{} {}{}",
                    r.id,
                    r.faults,
                    if r.registered == 0 { " (away)" } else { "" }
                )
            })
            .collect();
        format!(
            "{phase} | tasks {}/{} | faults: {}",
            state.tasks_done_total,
            state.tasks_total,
            faults.join(", ")
        )
    }
}
