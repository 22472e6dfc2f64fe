//! The supervisor's policy, pure: what it concludes from the commands and states
//! it sees and the children that end — an agent hung, an agent to start again
//! (after its back-off, within its restart budget) or left down — and why a run
//! ended. Times are given to it; it keeps no clock of its own.

use cell_shared::config::{RestartPolicy, SupervisionConfig};
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// Why a run of `cellctl up` ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndReason {
    /// The episodes asked for (`--episodes`) ran.
    Episodes,
    /// `--duration` passed.
    Duration,
    /// SIGINT, SIGTERM or `cellctl down`.
    Signal,
    /// The sim ended.
    SimDied,
    /// A part of the cell without the sim (`cellctl up --host`) heard no state
    /// for `[link] sim_silence_ms`: the first host's part is gone.
    SimSilent,
    /// Every agent ended and none will be started again.
    AgentsDied,
    /// The supervisor itself failed.
    Failed,
}

impl EndReason {
    /// Whether the run ended as asked: its episodes or its duration ran out, or it
    /// was stopped on request when neither was asked.
    pub fn as_asked(self, episodes_or_duration_asked: bool) -> bool {
        match self {
            EndReason::Episodes | EndReason::Duration => true,
            EndReason::Signal => !episodes_or_duration_asked,
            EndReason::SimDied
            | EndReason::SimSilent
            | EndReason::AgentsDied
            | EndReason::Failed => false,
        }
    }
}

/// What an agent's command told the supervisor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seen {
    /// It asked the sim to count it (again).
    Register,
    /// Its turn for this tick.
    Turn(u64),
}

/// What the supervisor knows of one agent's health and restarts.
#[derive(Debug, Clone)]
struct Agent {
    policy: RestartPolicy,
    /// It registered since it was (last) started: the sim may wait for it.
    registered: bool,
    /// Its last turn's tick.
    last_turn: Option<u64>,
    /// Since when the sim has waited for its turn (a state ahead of its last
    /// turn), while it has said nothing.
    owed_since: Option<Instant>,
    /// Its restarts within the window.
    restarts: Vec<Instant>,
    /// When to start it again, if it is down and will be.
    due: Option<Instant>,
    down: bool,
}

/// What to do about an agent that ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AfterDeath {
    /// Start it again at this time.
    RestartAt(Instant),
    /// It stays down, for this reason.
    StaysDown(String),
}

/// The supervision policy of a cell's agents (index = the cell file's order).
#[derive(Debug, Clone)]
pub struct Policy {
    config: SupervisionConfig,
    agents: Vec<Agent>,
}

impl Policy {
    pub fn new(
        config: SupervisionConfig,
        policies: impl IntoIterator<Item = RestartPolicy>,
    ) -> Self {
        let agents = policies
            .into_iter()
            .map(|policy| Agent {
                policy,
                registered: false,
                last_turn: None,
                owed_since: None,
                restarts: Vec::new(),
                due: None,
                down: false,
            })
            .collect();
        Self { config, agents }
    }

    /// Agent `i` sent a command.
    pub fn command(&mut self, i: usize, seen: Seen) {
        let Some(a) = self.agents.get_mut(i) else {
            return;
        };
        match seen {
            Seen::Register => a.registered = true,
            Seen::Turn(tick) => {
                a.last_turn = Some(a.last_turn.map_or(tick, |t| t.max(tick)));
                a.owed_since = None;
            }
        }
    }

    /// A state of the sim: an episode runs (`running`) at `tick`. An agent that
    /// registered and whose last turn is behind owes one from now on.
    pub fn state(&mut self, tick: u64, running: bool, now: Instant) {
        for a in &mut self.agents {
            let behind = a.last_turn.is_none_or(|t| t < tick);
            if !running || !a.registered || !behind {
                a.owed_since = None;
            } else if a.owed_since.is_none() {
                a.owed_since = Some(now);
            }
        }
    }

    /// Agents that owe a turn for `health_timeout_ms` while alive: hung. Each is
    /// reported once (until it answers or is started again).
    pub fn hung(&mut self, now: Instant, alive: impl Fn(usize) -> bool) -> Vec<(usize, Duration)> {
        let timeout = Duration::from_millis(self.config.health_timeout_ms);
        let mut out = Vec::new();
        for (i, a) in self.agents.iter_mut().enumerate() {
            if let Some(since) = a.owed_since {
                let waited = now.saturating_duration_since(since);
                if waited >= timeout && alive(i) && !a.down {
                    out.push((i, waited));
                    a.owed_since = None;
                }
            }
        }
        out
    }

    /// Agent `i` ended (`failed`: not with exit code 0): started again after its
    /// back-off when its policy says so and its budget allows, else left down.
    pub fn died(&mut self, i: usize, failed: bool, now: Instant) -> AfterDeath {
        let window = Duration::from_millis(self.config.restart_window_ms);
        let (max, config) = (self.config.max_restarts, self.config);
        let a = &mut self.agents[i];
        a.registered = false;
        a.owed_since = None;
        a.restarts
            .retain(|&t| now.saturating_duration_since(t) < window);
        let wanted = SupervisionConfig::restarts(a.policy, failed);
        if wanted && (a.restarts.len() as u32) < max {
            let at = now + config.backoff(a.restarts.len() as u32);
            a.due = Some(at);
            AfterDeath::RestartAt(at)
        } else {
            a.down = true;
            AfterDeath::StaysDown(if wanted {
                format!("{max} restarts within {window:?}")
            } else {
                format!("its restart policy is {:?}", a.policy)
            })
        }
    }

    /// Agents whose restart is due now.
    pub fn due(&self, now: Instant) -> Vec<usize> {
        (0..self.agents.len())
            .filter(|&i| self.agents[i].due.is_some_and(|d| now >= d))
            .collect()
    }

    /// Agent `i` was started again; it counts as new (it must register again).
    /// Returns its number of restarts within the window.
    pub fn restarted(&mut self, i: usize, now: Instant) -> usize {
        let a = &mut self.agents[i];
        a.due = None;
        a.registered = false;
        a.last_turn = None;
        a.owed_since = None;
        a.restarts.push(now);
        a.restarts.len()
    }

    /// Agent `i` could not be started again: it stays down.
    pub fn lost(&mut self, i: usize) {
        self.agents[i].due = None;
        self.agents[i].down = true;
    }

    /// Whether a restart is still to come for some agent.
    pub fn restarts_pending(&self) -> bool {
        self.agents.iter().any(|a| a.due.is_some())
    }

    /// The window restarts are counted in (for people).
    pub fn window(&self) -> Duration {
        Duration::from_millis(self.config.restart_window_ms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy(n: usize) -> Policy {
        let config = SupervisionConfig {
            health_timeout_ms: 2000,
            ..SupervisionConfig::default()
        };
        Policy::new(config, std::iter::repeat_n(RestartPolicy::OnFailure, n))
    }

    fn secs(t0: Instant, s: f64) -> Instant {
        t0 + Duration::from_secs_f64(s)
    }

    #[test]
    fn an_agent_that_owes_its_turn_past_the_timeout_is_hung() {
        let t0 = Instant::now();
        let mut p = policy(2);
        for i in 0..2 {
            p.command(i, Seen::Register);
        }
        p.state(0, true, t0);
        p.command(0, Seen::Turn(0));
        assert!(p.hung(secs(t0, 1.9), |_| true).is_empty());
        let hung = p.hung(secs(t0, 2.0), |_| true);
        assert_eq!(hung.iter().map(|h| h.0).collect::<Vec<_>>(), vec![1]);
        assert!(p.hung(secs(t0, 5.0), |_| true).is_empty(), "reported once");
    }

    #[test]
    fn agents_waiting_for_a_hung_one_are_not_hung_themselves() {
        // Robot 3 (index 2) hangs at tick 5; the others answered tick 5 and wait.
        let t0 = Instant::now();
        let mut p = policy(3);
        for i in 0..3 {
            p.command(i, Seen::Register);
        }
        p.state(5, true, t0);
        p.command(0, Seen::Turn(5));
        p.command(1, Seen::Turn(5));
        let hung = p.hung(secs(t0, 2.1), |_| true);
        assert_eq!(hung.iter().map(|h| h.0).collect::<Vec<_>>(), vec![2]);
        // It is killed and started again; the tick goes on 3 s after the others'
        // last turn: they owe tick 6 from now, not from their last command.
        p.died(2, true, secs(t0, 2.2));
        p.restarted(2, secs(t0, 2.5));
        p.state(6, true, secs(t0, 3.0));
        assert!(p.hung(secs(t0, 3.1), |_| true).is_empty());
        p.command(0, Seen::Turn(6));
        p.command(1, Seen::Turn(6));
        assert!(p.hung(secs(t0, 9.0), |_| true).is_empty());
    }

    #[test]
    fn an_agent_started_again_owes_nothing_until_it_registers() {
        let t0 = Instant::now();
        let mut p = policy(1);
        p.command(0, Seen::Register);
        p.died(0, true, t0);
        p.restarted(0, t0);
        p.state(9, true, t0);
        assert!(
            p.hung(secs(t0, 10.0), |_| true).is_empty(),
            "slow to start is not hung"
        );
        p.command(0, Seen::Register);
        p.state(9, true, secs(t0, 10.0));
        assert_eq!(
            p.hung(secs(t0, 12.0), |_| true).len(),
            1,
            "registered, then silent"
        );
    }

    #[test]
    fn between_episodes_nobody_owes_a_turn_and_the_dead_are_not_hung() {
        let t0 = Instant::now();
        let mut p = policy(1);
        p.command(0, Seen::Register);
        p.state(3, false, t0);
        assert!(p.hung(secs(t0, 60.0), |_| true).is_empty());
        p.state(3, true, t0);
        assert!(p.hung(secs(t0, 60.0), |_| false).is_empty());
    }

    #[test]
    fn restarts_back_off_and_stop_at_the_budget() {
        let t0 = Instant::now();
        let config = SupervisionConfig {
            max_restarts: 2,
            ..SupervisionConfig::default()
        };
        let mut p = Policy::new(config, [RestartPolicy::OnFailure, RestartPolicy::Never]);
        let first = p.died(0, true, t0);
        assert_eq!(
            first,
            AfterDeath::RestartAt(t0 + Duration::from_millis(250))
        );
        assert!(p.due(t0).is_empty());
        assert_eq!(p.due(t0 + Duration::from_millis(250)), vec![0]);
        assert_eq!(p.restarted(0, t0), 1);
        assert_eq!(
            p.died(0, true, t0),
            AfterDeath::RestartAt(t0 + Duration::from_millis(500)),
            "the back-off doubles"
        );
        p.restarted(0, t0);
        assert!(matches!(p.died(0, true, t0), AfterDeath::StaysDown(_)));
        // Outside the window the budget is whole again.
        let later = t0 + Duration::from_secs(61);
        let mut q = p.clone();
        q.agents[0].down = false;
        assert!(matches!(q.died(0, true, later), AfterDeath::RestartAt(_)));
        assert!(matches!(p.died(1, true, t0), AfterDeath::StaysDown(why) if why.contains("Never")));
        assert!(
            !matches!(
                Policy::new(SupervisionConfig::default(), [RestartPolicy::OnFailure])
                    .died(0, false, t0),
                AfterDeath::RestartAt(_)
            ),
            "on-failure does not restart a clean exit"
        );
    }

    #[test]
    fn a_run_ended_as_asked_or_not() {
        assert!(EndReason::Episodes.as_asked(true));
        assert!(EndReason::Signal.as_asked(false));
        assert!(!EndReason::Signal.as_asked(true));
        assert!(!EndReason::SimDied.as_asked(false));
        assert_eq!(
            serde_json::to_string(&EndReason::AgentsDied).expect("json"),
            "\"agents-died\""
        );
    }
}
