//! Checks of a cell file beyond its syntax: every error names the key.

use super::{Addressing, AgentKind, CellConfig, ClockMode, Role};
use crate::frames::{CollabKind, MAX_MAP_SIDE, MAX_ROBOTS, MAX_TASKS};
use std::collections::HashSet;

/// Why a cell file was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read cell file {path}: {message}")]
    Read { path: String, message: String },
    /// The TOML is malformed, a key is unknown or a value has the wrong type.
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
    /// A value is out of range or inconsistent with another (`line`: where the
    /// key, or the nearest table holding it, is written, when it is).
    #[error("{origin}{}: key `{key}`: {reason}", .line.map(|l| format!(":{l}")).unwrap_or_default())]
    Invalid {
        origin: String,
        key: String,
        reason: String,
        line: Option<usize>,
    },
}

impl ConfigError {
    /// The error as said of `origin` (a file's path, or what stands for one).
    pub fn with_origin(self, origin: &str) -> Self {
        match self {
            ConfigError::Invalid {
                key, reason, line, ..
            } => ConfigError::Invalid {
                origin: origin.to_string(),
                key,
                reason,
                line,
            },
            other => other,
        }
    }

    /// The error with the line of its key in the file's `text`.
    pub(super) fn at_line_in(self, text: &str) -> Self {
        match self {
            ConfigError::Invalid {
                origin,
                key,
                reason,
                ..
            } => ConfigError::Invalid {
                line: super::key_line::line_of(text, &key),
                origin,
                key,
                reason,
            },
            other => other,
        }
    }
}

/// The slowest arm a cell may have (ticks a move).
pub const MAX_MOVE_TICKS: u16 = 16;

pub(super) fn invalid(key: impl Into<String>, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        origin: String::new(),
        key: key.into(),
        reason: reason.into(),
        line: None,
    }
}

/// Most z levels (the sim keeps a column as a bit mask).
pub const MAX_Z_LEVELS: u16 = 32;

impl CellConfig {
    /// Checks ranges and consistency. Errors carry the key; the origin is filled in
    /// by the caller.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let name_ok = !self.name.is_empty()
            && self.name.len() <= 64
            && self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !name_ok {
            return Err(invalid(
                "name",
                format!(
                    "{:?} is not a cell name: use 1 to 64 letters, digits, '-' or '_'",
                    self.name
                ),
            ));
        }
        let g = &self.grid;
        for (key, v) in [("grid.width", g.width), ("grid.height", g.height)] {
            if !(8..=MAX_MAP_SIDE as u16).contains(&v) {
                return Err(invalid(key, format!("{v} is outside 8..={MAX_MAP_SIDE}")));
            }
        }
        if !(2..=MAX_Z_LEVELS).contains(&g.z_levels) {
            return Err(invalid(
                "grid.z_levels",
                format!("{} is outside 2..={MAX_Z_LEVELS}", g.z_levels),
            ));
        }
        let c = &self.clock;
        if c.mode == ClockMode::Realtime
            && !(c.rate_hz.is_finite() && c.rate_hz > 0.0 && c.rate_hz <= 10_000.0)
        {
            return Err(invalid(
                "clock.rate_hz",
                format!("{} is not a rate in (0, 10000] Hz", c.rate_hz),
            ));
        }
        if c.stall_timeout_ms == 0 {
            return Err(invalid("clock.stall_timeout_ms", "must be at least 1"));
        }
        if self.fixture.x >= g.width || self.fixture.y >= g.height {
            return Err(invalid(
                "fixture",
                format!(
                    "({}, {}) is outside the {}x{} grid",
                    self.fixture.x, self.fixture.y, g.width, g.height
                ),
            ));
        }
        self.recognition
            .params()
            .validate(Some((g.height as usize, g.width as usize)))
            .map_err(|e| {
                invalid(
                    format!("recognition.{}", e.name),
                    format!("{} {}", e.value, e.expected),
                )
            })?;
        self.validate_scenario()?;
        self.validate_agents()?;
        self.validate_hosts()?;
        self.validate_social()
    }

    /// The organization must be able to work: someone to lead, rules for known
    /// roles only, ranges that are distances.
    fn validate_social(&self) -> Result<(), ConfigError> {
        let s = &self.social;
        if s.organization.has_leader() && self.leader_capable().is_empty() {
            return Err(invalid(
                "agents",
                "no robot may lead: give at least one robot the role \"leader\"",
            ));
        }
        for (name, rule) in &s.rules {
            let key = format!("social.rules.{name}");
            if Role::from_name(name).is_none() {
                let known: Vec<&str> = Role::ALL.iter().map(|r| r.name()).collect();
                return Err(invalid(
                    key,
                    format!("unknown role {name:?}; the roles are {}", known.join(", ")),
                ));
            }
            if let Some(r) = rule.range.filter(|r| *r < 0) {
                return Err(invalid(
                    format!("{key}.range"),
                    format!("{r} is negative: a range is a distance in cells (leave it out for the whole grid)"),
                ));
            }
            if rule.to.is_empty() && !rule.send.is_empty() {
                return Err(invalid(
                    format!("{key}.to"),
                    "is empty while `send` names kinds: say to whom they may go",
                ));
            }
        }
        for (key, v) in [
            ("social.bid_window", s.bid_window),
            ("social.heartbeat_every", s.heartbeat_every),
            ("social.stall_ticks", s.stall_ticks),
        ] {
            if v == 0 {
                return Err(invalid(key, "must be at least 1"));
            }
        }
        if s.heartbeat_deadline <= s.heartbeat_every {
            return Err(invalid(
                "social.heartbeat_deadline",
                format!(
                    "{} ticks is not longer than heartbeat_every ({}): every agent would count as gone",
                    s.heartbeat_deadline, s.heartbeat_every
                ),
            ));
        }
        let m = &s.motivation;
        for (key, v) in [
            ("social.motivation.baseline", m.baseline),
            ("social.motivation.decay", m.decay),
            ("social.motivation.excite", m.excite),
            ("social.motivation.inhibit", m.inhibit),
            ("social.motivation.stop_below", m.stop_below),
            ("social.motivation.help_below", m.help_below),
            ("social.motivation.go_help_above", m.go_help_above),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(invalid(key, format!("{v} is outside 0..=1")));
            }
        }
        if m.baseline <= m.stop_below || m.baseline <= m.help_below {
            return Err(invalid(
                "social.motivation.baseline",
                format!(
                    "{} is not above stop_below ({}) and help_below ({}): a rested agent would never act",
                    m.baseline, m.stop_below, m.help_below
                ),
            ));
        }
        if m.go_help_above <= m.baseline {
            return Err(invalid(
                "social.motivation.go_help_above",
                format!(
                    "{} is not above baseline ({}): every rested helper would put its part down to hold",
                    m.go_help_above, m.baseline
                ),
            ));
        }
        let v = &self.supervision;
        if v.health_timeout_ms < 1000 {
            return Err(invalid(
                "supervision.health_timeout_ms",
                format!(
                    "{} ms is too short to tell a hung agent from a busy one (at least 1000)",
                    v.health_timeout_ms
                ),
            ));
        }
        if v.backoff_ms > v.max_backoff_ms || v.restart_window_ms == 0 {
            return Err(invalid(
                "supervision",
                "backoff_ms must not exceed max_backoff_ms, and restart_window_ms must be at least 1",
            ));
        }
        if self.scenario.two_robot_insertions && self.robots().count() < 2 {
            return Err(invalid(
                "scenario.two_robot_insertions",
                "needs at least two robots (one holds while the other inserts)",
            ));
        }
        // Only a robot whose rules let it offer help holds a part.
        let helps = |a: &&super::AgentConfig| {
            self.roles_of(a)
                .iter()
                .any(|&r| self.social.rule(r).send.contains(&CollabKind::OfferHelp))
        };
        if self.scenario.two_robot_insertions && !self.robots().any(|a| helps(&a)) {
            let first = self
                .agents
                .iter()
                .position(|a| a.kind == AgentKind::Robot)
                .unwrap_or(0);
            return Err(invalid(
                format!("agents[{first}].roles"),
                "no robot's roles let it offer help (`offer_help`: the helper's), yet \
                 scenario.two_robot_insertions needs a holder: give a robot the \
                 \"helper\" role, or turn two-robot insertions off",
            ));
        }
        if self.scenario.two_robot_insertions {
            self.validate_holders(&helps)?;
        }
        Ok(())
    }

    /// The fixture's first call for a holder goes to its crew (its first group,
    /// with the range rule on): a crew with no helper would never answer, and a
    /// coordinator's rule that may not address a group could not call it.
    fn validate_holders(
        &self,
        helps: &dyn Fn(&&super::AgentConfig) -> bool,
    ) -> Result<(), ConfigError> {
        let Some((i, fixture)) = self
            .agents
            .iter()
            .enumerate()
            .find(|(_, a)| a.kind == AgentKind::Fixture)
        else {
            return Ok(());
        };
        let Some(&crew) = fixture.groups.first().filter(|_| self.social.range_rule) else {
            return Ok(());
        };
        if !self.robots().any(|a| helps(&a) && a.groups.contains(&crew)) {
            return Err(invalid(
                format!("agents[{i}].groups"),
                format!(
                    "the fixture calls its crew, group {crew}, for a holder first, but no \
                     helper is in group {crew}: add a helper to it"
                ),
            ));
        }
        let groups_allowed = self
            .roles_of(fixture)
            .iter()
            .any(|&r| self.social.rule(r).to.contains(&Addressing::Group));
        if !groups_allowed {
            return Err(invalid(
                format!("agents[{i}].groups"),
                format!(
                    "the fixture would call its crew, group {crew}, but its rules may not \
                     address a group: add \"group\" to the coordinator's `to`, or leave its \
                     groups out"
                ),
            ));
        }
        Ok(())
    }

    fn validate_scenario(&self) -> Result<(), ConfigError> {
        let s = &self.scenario;
        if !(1..=MAX_TASKS as u32).contains(&s.tasks_per_episode) {
            return Err(invalid(
                "scenario.tasks_per_episode",
                format!("{} is outside 1..={MAX_TASKS}", s.tasks_per_episode),
            ));
        }
        for (key, v) in [
            ("scenario.pockets", s.pockets),
            ("scenario.misaligned", s.misaligned),
            ("scenario.tight", s.tight),
        ] {
            if v > s.tasks_per_episode {
                return Err(invalid(
                    key,
                    format!(
                        "{v} is more than tasks_per_episode ({})",
                        s.tasks_per_episode
                    ),
                ));
            }
        }
        if s.max_ticks_per_episode == 0 {
            return Err(invalid(
                "scenario.max_ticks_per_episode",
                "must be at least 1",
            ));
        }
        if s.file.is_none() && s.sequence_len() == 0 {
            return Err(invalid(
                "scenario",
                "the sequence is empty: set families and sequence, or unrelated",
            ));
        }
        if s.file.is_none() && s.families > 0 && s.sequence.is_empty() {
            return Err(invalid("scenario.sequence", "is empty while families > 0"));
        }
        if s.episodes == Some(0) {
            return Err(invalid("scenario.episodes", "must be at least 1"));
        }
        Ok(())
    }

    fn validate_agents(&self) -> Result<(), ConfigError> {
        let robots = self.robots().count();
        if robots == 0 {
            return Err(invalid("agents", "the cell needs at least one robot"));
        }
        if robots > MAX_ROBOTS {
            return Err(invalid(
                "agents",
                format!("{robots} robots, at most {MAX_ROBOTS}"),
            ));
        }
        let mut ids = HashSet::new();
        let mut homes = HashSet::new();
        for (i, agent) in self.agents.iter().enumerate() {
            let key = format!("agents[{i}]");
            if agent.id == 0 || agent.id >= crate::frames::TOOL_SENDER_BASE {
                return Err(invalid(
                    format!("{key}.id"),
                    format!(
                        "{} is outside 1..{}",
                        agent.id,
                        crate::frames::TOOL_SENDER_BASE
                    ),
                ));
            }
            if !ids.insert(agent.id) {
                return Err(invalid(
                    format!("{key}.id"),
                    format!("id {} is used twice", agent.id),
                ));
            }
            if agent.kind != AgentKind::Robot
                && self.agents[..i].iter().any(|a| a.kind == agent.kind)
            {
                return Err(invalid(
                    format!("{key}.kind"),
                    format!(
                        "a second {:?}: a cell has at most one feeder and one fixture",
                        agent.kind
                    ),
                ));
            }
            if agent.kind == AgentKind::Feeder {
                let [x, y] = self.position_of(agent);
                if x >= self.grid.width || y >= self.grid.height {
                    return Err(invalid(
                        format!("{key}.home"),
                        format!("({x}, {y}) is outside the grid"),
                    ));
                }
            }
            if let Some(t) = agent.move_ticks {
                if agent.kind != AgentKind::Robot {
                    return Err(invalid(
                        format!("{key}.move_ticks"),
                        "only a robot has an arm that moves",
                    ));
                }
                if !(1..=MAX_MOVE_TICKS).contains(&t) {
                    return Err(invalid(
                        format!("{key}.move_ticks"),
                        format!("{t} is outside 1..={MAX_MOVE_TICKS}"),
                    ));
                }
            }
            if agent.kind == AgentKind::Robot {
                let home = self.home_of(agent);
                if home[0] >= self.grid.width || home[1] >= self.grid.height {
                    return Err(invalid(
                        format!("{key}.home"),
                        format!("({}, {}) is outside the grid", home[0], home[1]),
                    ));
                }
                if home == [self.fixture.x, self.fixture.y] {
                    return Err(invalid(format!("{key}.home"), "is the fixture's cell"));
                }
                if !homes.insert(home) {
                    return Err(invalid(
                        format!("{key}.home"),
                        format!("({}, {}) is another robot's home", home[0], home[1]),
                    ));
                }
            }
        }
        Ok(())
    }
}
