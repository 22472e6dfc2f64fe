//! The view's plot channels, JSON with a JSON Schema: one message holds every
//! series of its plot, so a Foxglove Plot panel draws, say,
//! `/cell/default/view/plot/tasks.faults` or `….robots.robot_1.faults`.

use cell_shared::frames::{SimState, SocialState};
use serde::Serialize;
use std::collections::BTreeMap;

/// Tasks and faults, of the run and per robot.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct TaskPlot {
    pub tick: u64,
    pub episode: u32,
    pub episode_tick: u32,
    pub tasks_done: u32,
    pub tasks_total: u32,
    pub faults: u32,
    /// By `robot_<id>`.
    pub robots: BTreeMap<String, RobotCounts>,
}

/// What one robot has done.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct RobotCounts {
    pub actions: u32,
    pub faults: u32,
    pub tasks_done: u32,
}

impl TaskPlot {
    pub fn of(s: &SimState) -> Self {
        Self {
            tick: s.header.tick,
            episode: s.episode,
            episode_tick: s.episode_tick,
            tasks_done: s.tasks_done_total,
            tasks_total: s.tasks_total,
            faults: s.faults_total,
            robots: s
                .robots()
                .iter()
                .map(|r| {
                    (
                        format!("robot_{}", r.id),
                        RobotCounts {
                            actions: r.actions,
                            faults: r.faults,
                            tasks_done: r.tasks_done,
                        },
                    )
                })
                .collect(),
        }
    }
}

/// Every agent's drives, as last heard.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct MotivationPlot {
    /// Tick of the social frame that brought this message.
    pub tick: u64,
    /// By `agent_<id>`.
    pub agents: BTreeMap<String, AgentDrives>,
}

/// One agent's drives (0..=1) and its arbiter's score.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
pub struct AgentDrives {
    pub help: f32,
    pub persist: f32,
    pub score: f32,
    /// Tasks awarded to it and not yet done.
    pub load: u32,
}

impl AgentDrives {
    pub fn of(s: &SocialState) -> Self {
        Self {
            help: s.help,
            persist: s.persist,
            score: s.score,
            load: s.load,
        }
    }
}

impl MotivationPlot {
    pub fn of(tick: u64, drives: &BTreeMap<u32, AgentDrives>) -> Self {
        Self {
            tick,
            agents: drives
                .iter()
                .map(|(id, d)| (format!("agent_{id}"), *d))
                .collect(),
        }
    }
}

/// The JSON Schema of plot `T`, named `name` (floats that are not finite are
/// written as null, which it allows).
pub(super) fn schema<T: schemars::JsonSchema>(name: &str) -> foxglove::Schema {
    let mut s = serde_json::to_value(schemars::schema_for!(T)).unwrap_or_default();
    s["title"] = serde_json::json!(name);
    crate::record::allow_null_floats(&mut s);
    foxglove::Schema::new(name, "jsonschema", s.to_string().into_bytes())
}
