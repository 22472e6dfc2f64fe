//! `[social]` of the cell file: the organization. Roles come with communication
//! rules (who may start a conversation, which kinds it may send, to whom, how far);
//! the contract net, heartbeats, motivation and teaching have their numbers here.

use super::{AgentKind, CellConfig, Role};
use crate::frames::CollabKind;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Whom a message may be addressed to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Addressing {
    /// Every agent.
    Broadcast,
    /// The agents of one group.
    Group,
    /// One agent.
    One,
}

/// How the robots are organized.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OrganizationForm {
    /// A leader runs the contract net and the arbitration.
    #[default]
    Hierarchy,
    /// No leader and no roles: every robot is a peer that answers and holds
    /// (follower and helper), none leads, teaches or criticizes; with nothing in
    /// hand it takes the fixture's next part, else the nearest waiting part no
    /// live peer says it works on, and any free robot offers to hold.
    Flat,
    /// No leader, every robot keeping its other roles (teachers teach, helpers
    /// hold, opponents have no award to criticize): parts are taken as in `flat`.
    Leaderless,
}

impl OrganizationForm {
    /// Whether a leader runs the contract net and the arbitration.
    pub fn has_leader(self) -> bool {
        self == OrganizationForm::Hierarchy
    }
}

/// The communication rule of one role.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RuleConfig {
    /// Whether the role may start a conversation (call for proposals, request help,
    /// excite, inhibit, share experience, evaluate); replies and heartbeats need not.
    pub initiate: bool,
    /// Kinds the role may send.
    pub send: Vec<CollabKind>,
    /// Addressings the role may use.
    pub to: Vec<Addressing>,
    /// How far (city-block cells on the grid) its messages reach and it listens;
    /// absent: the whole grid.
    #[serde(default)]
    pub range: Option<i64>,
}

/// Motivation: drives in 0..=1 that excitatory and inhibitory messages raise and
/// lower, and that decay back to a baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotivationConfig {
    /// Where every drive rests.
    pub baseline: f64,
    /// Share of the distance to the baseline recovered every tick.
    pub decay: f64,
    /// Rise on an excitatory message.
    pub excite: f64,
    /// Fall on an inhibitory message.
    pub inhibit: f64,
    /// Below this the drive to persist stops the current action.
    pub stop_below: f64,
    /// Below this the drive to help refuses requests for help and calls.
    pub help_below: f64,
    /// At or above this (excited: the fixture's call for a holder excites the
    /// helpers waiting near it with a later part) a helper puts the part it
    /// carries down and goes to hold.
    pub go_help_above: f64,
    /// Tasks in hand (awarded, not done) at which the leader inhibits a robot's
    /// drive to help, again every heartbeat while it holds that many, so an
    /// overloaded robot refuses calls and requests for help; 0: never.
    pub inhibit_loaded_at: u32,
}

/// The organization's numbers and rules.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SocialConfig {
    /// Ticks a call for proposals (or for help) stays open for answers.
    pub bid_window: u32,
    /// Real time: the window lasts at least this long (answers from processes that
    /// share 2 cores come late).
    pub bid_window_ms: u64,
    /// Ticks between an agent's heartbeats.
    pub heartbeat_every: u32,
    /// Lockstep: ticks without a heartbeat after which an agent counts as gone.
    pub heartbeat_deadline: u32,
    /// Real time: milliseconds without a heartbeat after which an agent counts as
    /// gone (generous: 10+ processes share 2 cores).
    pub heartbeat_deadline_ms: u64,
    /// Ticks an awarded task may go without its winner acting before it is
    /// announced again.
    pub stall_ticks: u32,
    /// Ticks a jammed robot waits for the fixture's advice before it tries its own
    /// procedure.
    pub help_wait: u32,
    /// `hierarchy` (a leader), `flat` (no leader, no roles) or `leaderless`
    /// (no leader, roles kept).
    pub organization: OrganizationForm,
    /// Whether robots act in the roles the cell file gives them (off: every robot
    /// has every robot role's rule, leading aside, which stays as the file says).
    pub roles: bool,
    /// Whether teachers share the plans they learn.
    pub teaching: bool,
    /// Whether an opponent that lost a task to a dearer bid says so (criticizes,
    /// with its plan as the alternative).
    pub criticism: bool,
    /// Whether the leader's verdicts on finished tasks move the standing of the
    /// plans they judge.
    pub arbitration: bool,
    /// Whether excitatory and inhibitory messages move the drives (off: every
    /// drive rests at its baseline).
    pub excitation: bool,
    /// Whether the fixture tells carriers how a part goes in (off: each robot
    /// finds it by its own procedure).
    pub fixture_advice: bool,
    /// Whether the rules' ranges decide who hears a message (off: every message
    /// reaches whoever its kind and addressing allow, however far).
    pub range_rule: bool,
    pub motivation: MotivationConfig,
    /// Rules by role name; a role not named keeps its default rule.
    pub rules: BTreeMap<String, RuleConfig>,
}

impl MotivationConfig {
    /// The strength (0..=1) of an inhibitory message whose fall takes back the
    /// rise of one excitation.
    pub fn calming_strength(&self) -> f64 {
        (self.excite / self.inhibit.max(f64::MIN_POSITIVE)).min(1.0)
    }
}

impl Default for MotivationConfig {
    fn default() -> Self {
        Self {
            baseline: 0.6,
            decay: 0.02,
            excite: 0.3,
            inhibit: 0.5,
            stop_below: 0.3,
            help_below: 0.3,
            go_help_above: 0.8,
            inhibit_loaded_at: 2,
        }
    }
}

impl Default for SocialConfig {
    fn default() -> Self {
        Self {
            bid_window: 2,
            bid_window_ms: 300,
            heartbeat_every: 10,
            heartbeat_deadline: 60,
            heartbeat_deadline_ms: 3000,
            stall_ticks: 200,
            help_wait: 6,
            organization: OrganizationForm::Hierarchy,
            roles: true,
            teaching: true,
            criticism: true,
            arbitration: true,
            excitation: true,
            fixture_advice: true,
            range_rule: true,
            motivation: MotivationConfig::default(),
            rules: BTreeMap::new(),
        }
    }
}

impl Role {
    pub const ALL: [Role; 6] = [
        Role::Leader,
        Role::Follower,
        Role::Helper,
        Role::Teacher,
        Role::Opponent,
        Role::Coordinator,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Role::Leader => "leader",
            Role::Follower => "follower",
            Role::Helper => "helper",
            Role::Teacher => "teacher",
            Role::Opponent => "opponent",
            Role::Coordinator => "coordinator",
        }
    }

    pub fn from_name(name: &str) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.name() == name)
    }

    /// Bit of the role in a role set.
    pub fn bit(self) -> u8 {
        1 << Role::ALL.iter().position(|&r| r == self).unwrap_or(0)
    }

    /// The rule a role has unless the cell file says otherwise.
    pub fn default_rule(self) -> RuleConfig {
        use Addressing::*;
        use CollabKind::*;
        let replies = vec![Propose, Refuse, Accept, InformDone, Failure, Heartbeat];
        let with = |k: CollabKind| [replies.clone(), vec![k]].concat();
        // What tells the robots' roles apart is what they may answer: a helper
        // offers to hold, an opponent criticizes an award, a follower only bids
        // on what the leader calls. A leader awards; it neither volunteers nor
        // criticizes its own awards.
        let (initiate, send, to): (bool, Vec<CollabKind>, Vec<Addressing>) = match self {
            Role::Leader => (
                true,
                CollabKind::ALL
                    .into_iter()
                    .filter(|k| !matches!(k, OfferHelp | Criticize))
                    .collect(),
                vec![Broadcast, Group, One],
            ),
            Role::Follower => (false, replies, vec![Broadcast, One]),
            Role::Helper => (false, with(OfferHelp), vec![Broadcast, One]),
            Role::Opponent => (false, with(Criticize), vec![Broadcast, One]),
            Role::Teacher => (
                true,
                vec![ShareExperience, Excite, Heartbeat],
                vec![Broadcast, Group, One],
            ),
            // The fixture's: it asks for help, accepts and rejects offers, and
            // excites or inhibits the robots at its insertion point.
            Role::Coordinator => (
                true,
                vec![
                    RequestHelp,
                    Accept,
                    Reject,
                    InformDone,
                    Excite,
                    Inhibit,
                    Heartbeat,
                ],
                vec![Broadcast, Group, One],
            ),
        };
        RuleConfig {
            initiate,
            send,
            to,
            range: (self == Role::Coordinator).then_some(COORDINATOR_RANGE),
        }
    }
}

impl CollabKind {
    /// Kinds that start a conversation (a role that may not initiate may not send them).
    pub fn initiates(self) -> bool {
        use CollabKind::*;
        matches!(
            self,
            CallForProposals | RequestHelp | Excite | Inhibit | ShareExperience | Evaluation
        )
    }
}

impl SocialConfig {
    /// The answer window in ticks of this clock: `bid_window`, and in real time at
    /// least `bid_window_ms`.
    pub fn window_ticks(&self, clock: &super::ClockConfig) -> u64 {
        let ticks = self.bid_window as u64;
        match clock.mode {
            super::ClockMode::Lockstep => ticks,
            super::ClockMode::Realtime => {
                ticks.max((self.bid_window_ms as f64 * clock.rate_hz / 1000.0).ceil() as u64)
            }
        }
    }

    /// The rule of `role`: the cell file's, or the default.
    pub fn rule(&self, role: Role) -> RuleConfig {
        self.rules
            .get(role.name())
            .cloned()
            .unwrap_or_else(|| role.default_rule())
    }
}

/// How far the fixture's words reach by default (city-block cells): it is a
/// device at its place, talking to the robots about it.
const COORDINATOR_RANGE: i64 = 16;

/// The roles of a robot with the roles switch off: every robot role.
const EVERY_ROBOT_ROLE: [Role; 4] = [Role::Follower, Role::Helper, Role::Teacher, Role::Opponent];

impl CellConfig {
    /// The roles an agent acts in: the cell file's, as the organization form and
    /// the roles switch leave them (they change a robot's roles only).
    pub fn roles_of(&self, agent: &super::AgentConfig) -> Vec<Role> {
        if agent.kind != AgentKind::Robot {
            return agent.roles.clone();
        }
        let leads = agent.roles.contains(&Role::Leader);
        let mut roles = match (self.social.organization, self.social.roles) {
            (OrganizationForm::Flat, _) => vec![Role::Follower, Role::Helper],
            (_, false) => EVERY_ROBOT_ROLE.to_vec(),
            (_, true) => agent.roles.clone(),
        };
        roles.retain(|&r| r != Role::Leader);
        if leads && self.social.organization.has_leader() {
            roles.insert(0, Role::Leader);
        }
        roles
    }

    /// Agents that may lead, lowest id first: the leader is the first of them alive.
    pub fn leader_capable(&self) -> Vec<u32> {
        let mut ids: Vec<u32> = self
            .agents
            .iter()
            .filter(|a| a.kind == AgentKind::Robot && self.roles_of(a).contains(&Role::Leader))
            .map(|a| a.id)
            .collect();
        ids.sort_unstable();
        ids
    }

    pub fn feeder(&self) -> Option<&super::AgentConfig> {
        self.agents.iter().find(|a| a.kind == AgentKind::Feeder)
    }

    pub fn fixture_agent(&self) -> Option<&super::AgentConfig> {
        self.agents.iter().find(|a| a.kind == AgentKind::Fixture)
    }

    /// How far an agent's messages reach and it listens (city-block cells): the
    /// widest of its roles' ranges; `None`, the whole grid (also with the range
    /// rule off).
    pub fn range_of(&self, agent: &super::AgentConfig) -> Option<u32> {
        if !self.social.range_rule {
            return None;
        }
        let mut range = Some(0);
        for role in self.roles_of(agent) {
            range = match (range, self.social.rule(role).range) {
                (None, _) | (_, None) => None,
                (Some(a), Some(b)) => Some(a.max(b.max(0) as u32)),
            };
        }
        range
    }

    /// Where an agent is on the grid for range rules: a robot at its home until the
    /// sim says otherwise, the fixture at the fixture, the feeder at its home.
    pub fn position_of(&self, agent: &super::AgentConfig) -> [u16; 2] {
        match agent.kind {
            AgentKind::Robot => self.home_of(agent),
            AgentKind::Fixture => [self.fixture.x, self.fixture.y],
            AgentKind::Feeder => agent.home.unwrap_or([0, self.grid.height / 2]),
        }
    }
}
