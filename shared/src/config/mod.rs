//! The cell file (TOML): what a cell is made of. Unknown keys are errors; a missing
//! key takes its default, and the default cell is embedded.

mod hosts;
mod key_line;
mod recognition;
mod social;
mod supervision;
mod validate;

use serde::{Deserialize, Serialize};
use std::path::Path;

pub use hosts::{HostConfig, LinkConfig, TlsConfig, HOLD_LIMIT_MS, MAX_HOST_NAME};
pub use recognition::{validate_shadow, AfsParams, ParamError, RecognitionConfig};
pub use social::{Addressing, MotivationConfig, OrganizationForm, RuleConfig, SocialConfig};
pub use supervision::{RestartPolicy, SupervisionConfig};
pub use validate::{ConfigError, MAX_MOVE_TICKS};

/// Text of the embedded default cell.
pub const DEFAULT_CELL_TOML: &str = include_str!("default_cell.toml");

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CellConfig {
    /// Cell name: services are `cell/<name>/…`. Letters, digits, `-` and `_`.
    pub name: String,
    /// Seed of every random choice in the run.
    pub seed: u64,
    pub grid: GridConfig,
    pub clock: ClockConfig,
    pub fixture: FixtureConfig,
    pub scenario: ScenarioConfig,
    pub ipc: IpcConfig,
    pub recognition: RecognitionConfig,
    pub social: SocialConfig,
    pub supervision: SupervisionConfig,
    pub agents: Vec<AgentConfig>,
    /// Hosts the cell runs on (none: one host). See `hosts`.
    pub hosts: Vec<HostConfig>,
    /// The links between hosts (read only when there are several).
    pub link: LinkConfig,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GridConfig {
    /// n: columns (x).
    pub width: u16,
    /// m: rows (y).
    pub height: u16,
    /// z levels (0 = floor level); an obstacle as high as this reaches the ceiling.
    pub z_levels: u16,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClockMode {
    /// A tick advances when every registered agent has sent its command.
    Lockstep,
    /// Ticks at a fixed rate; a silent agent does nothing that tick.
    Realtime,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClockConfig {
    pub mode: ClockMode,
    pub rate_hz: f64,
    pub register_timeout_ms: u64,
    pub stall_timeout_ms: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FixtureConfig {
    pub x: u16,
    pub y: u16,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SequenceStep {
    Base,
    Shift,
    Rotate,
    Reshape,
    Rot90,
}

/// What the scenario generator builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WorldKind {
    /// Walls, boxes and pockets whose open side the top view shows; misalignment,
    /// tightness and the insertion order drawn per episode.
    Open,
    /// What a top view cannot show: the fixture behind a ceiling-high partition
    /// whose opening must be found, roofed pockets whose open side must be found,
    /// and an insertion procedure, order and holders fixed per family.
    Hidden,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioConfig {
    /// What the generator builds (not used with a scenario file).
    pub world: WorldKind,
    /// A scenario file (text grid of heights); when set, every episode uses its
    /// structure and `families`, `sequence` and `unrelated` are not used.
    pub file: Option<String>,
    pub families: u32,
    pub sequence: Vec<SequenceStep>,
    pub unrelated: u32,
    /// Number of episodes; default: one per step of the generated sequence (or 1
    /// for a scenario file). More episodes than steps repeat the sequence.
    pub episodes: Option<u32>,
    pub tasks_per_episode: u32,
    pub pockets: u32,
    pub misaligned: u32,
    pub tight: u32,
    pub two_robot_insertions: bool,
    pub max_ticks_per_episode: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IpcConfig {
    /// Inspectors that may attach beside the agents and the recorder.
    pub inspectors: u32,
    /// Subscriber buffer in samples.
    pub buffer: u32,
    /// History kept for late joiners, in samples.
    pub history: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentKind {
    Robot,
    /// Brings parts to their pickup slots and announces them.
    Feeder,
    /// Holds the product, knows the insertion order, asks for help.
    Fixture,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    Leader,
    Follower,
    Helper,
    Teacher,
    Opponent,
    /// The fixture's: coordinates the robots at its insertion point.
    Coordinator,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentConfig {
    pub kind: AgentKind,
    /// Agent id, 1.. and unique in the cell; also the sender id of its frames.
    pub id: u32,
    #[serde(default)]
    pub roles: Vec<Role>,
    /// Home of a robot's gripper (x, y); it starts there at the top level.
    #[serde(default)]
    pub home: Option<[u16; 2]>,
    /// When `cellctl up` starts it again (default: `supervision.restart`).
    #[serde(default)]
    pub restart: Option<RestartPolicy>,
    /// Groups the agent belongs to (for messages addressed to a group).
    #[serde(default)]
    pub groups: Vec<u32>,
    /// Ticks one move of a robot's arm takes (default 1: a voxel a tick). A
    /// slower arm's move before its last one is over is refused as `ArmBusy`.
    #[serde(default)]
    pub move_ticks: Option<u16>,
    /// Free parameters of the agent (read by the agent itself).
    #[serde(default)]
    pub params: toml::Table,
}

impl AgentConfig {
    /// Its restart policy: its own, or the cell's.
    pub fn restart_policy(&self, cell: &SupervisionConfig) -> RestartPolicy {
        self.restart.unwrap_or(cell.restart)
    }

    /// Ticks a move of its arm takes (1 unless the cell file says otherwise).
    pub fn move_ticks(&self) -> u16 {
        self.move_ticks.unwrap_or(1)
    }

    /// Name of the agent's process and node, e.g. `robot-1`.
    pub fn name(&self) -> String {
        match self.kind {
            AgentKind::Robot => format!("robot-{}", self.id),
            AgentKind::Feeder => format!("feeder-{}", self.id),
            AgentKind::Fixture => format!("fixture-{}", self.id),
        }
    }
}

impl Default for CellConfig {
    fn default() -> Self {
        Self {
            name: "default".into(),
            seed: 7,
            grid: GridConfig::default(),
            clock: ClockConfig::default(),
            fixture: FixtureConfig::default(),
            scenario: ScenarioConfig::default(),
            ipc: IpcConfig::default(),
            recognition: RecognitionConfig::default(),
            social: SocialConfig::default(),
            supervision: SupervisionConfig::default(),
            agents: Vec::new(),
            hosts: Vec::new(),
            link: LinkConfig::default(),
        }
    }
}

impl Default for GridConfig {
    fn default() -> Self {
        Self {
            width: 32,
            height: 32,
            z_levels: 8,
        }
    }
}

impl Default for ClockConfig {
    fn default() -> Self {
        Self {
            mode: ClockMode::Lockstep,
            rate_hz: 50.0,
            register_timeout_ms: 10_000,
            stall_timeout_ms: 3_000,
        }
    }
}

impl Default for FixtureConfig {
    fn default() -> Self {
        Self { x: 28, y: 16 }
    }
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        use SequenceStep::*;
        Self {
            world: WorldKind::Hidden,
            file: None,
            families: 2,
            sequence: vec![Base, Shift, Rotate, Reshape, Rot90],
            unrelated: 2,
            episodes: None,
            tasks_per_episode: 3,
            pockets: 1,
            misaligned: 1,
            tight: 1,
            two_robot_insertions: true,
            max_ticks_per_episode: 3000,
        }
    }
}

impl Default for IpcConfig {
    fn default() -> Self {
        Self {
            inspectors: 4,
            buffer: 8,
            history: 1,
        }
    }
}

impl ScenarioConfig {
    /// Episodes in the generated sequence (families × steps + unrelated).
    pub fn sequence_len(&self) -> u32 {
        if self.file.is_some() {
            1
        } else {
            self.families * self.sequence.len() as u32 + self.unrelated
        }
    }

    pub fn episode_count(&self) -> u32 {
        self.episodes.unwrap_or_else(|| self.sequence_len())
    }
}

impl CellConfig {
    /// The embedded default cell.
    pub fn default_cell() -> Self {
        Self::from_toml_str(DEFAULT_CELL_TOML, "<embedded default cell>")
            .expect("the embedded default cell is valid (tested)")
    }

    /// Parses and validates a cell file's text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let config: CellConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        config
            .validate()
            .map_err(|e| e.with_origin(origin).at_line_in(text))?;
        Ok(config)
    }

    /// Reads, parses and validates a cell file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Read {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The cell file named, or the embedded default.
    pub fn load_or_default(path: Option<&Path>) -> Result<Self, ConfigError> {
        match path {
            Some(p) => Self::load(p),
            None => Ok(Self::default_cell()),
        }
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a cell config always serializes")
    }

    pub fn robots(&self) -> impl Iterator<Item = &AgentConfig> {
        self.agents.iter().filter(|a| a.kind == AgentKind::Robot)
    }

    pub fn agent(&self, id: u32) -> Option<&AgentConfig> {
        self.agents.iter().find(|a| a.id == id)
    }

    /// Home of robot `agent` (its configured one, or a default spot on the edge).
    pub fn home_of(&self, agent: &AgentConfig) -> [u16; 2] {
        if let Some(home) = agent.home {
            return home;
        }
        let index = self.robots().position(|r| r.id == agent.id).unwrap_or(0) as u16;
        let step = (self.grid.width / (MAX_DEFAULT_HOMES + 1)).max(1);
        [(1 + index * step).min(self.grid.width - 1), 0]
    }
}

const MAX_DEFAULT_HOMES: u16 = crate::frames::MAX_ROBOTS as u16;

#[cfg(test)]
mod tests;
