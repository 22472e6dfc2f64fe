//! The arbitration function: scores each agent's behaviour (tasks done, faults,
//! failures, help given and received, the pace of its arm) and the system's
//! progress, and judges the experience a finished task used — kept when it did
//! at least as well as the team's median, penalized when it did worse, so every
//! verdict moves a plan's standing. The leader weighs bids by each bidder's
//! measured pace ([`Arbiter::ticks_per_action`]).

use cell_shared::config::MAX_MOVE_TICKS;
use cell_shared::frames::{Message, Verdict};
use std::collections::BTreeMap;

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    pub done: u32,
    pub faults: u32,
    /// Actions of its tasks done, and the moves its arm refused as busy in them.
    pub actions: u64,
    pub arm_waits: u64,
    pub failures: u32,
    pub help_given: u32,
    pub help_received: u32,
}

#[derive(Debug, Clone, Default)]
pub struct Arbiter {
    agents: BTreeMap<u32, Record>,
    /// Faults of every finished task, for the median.
    task_faults: Vec<u32>,
}

/// What a doer reports of a finished task (its `InformDone`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DoneReport {
    pub actions: u32,
    pub faults: u32,
    pub arm_waits: u32,
    pub used_plan: bool,
}

impl DoneReport {
    /// What an `InformDone` says (any other message says nothing).
    pub fn of(message: &Message) -> Self {
        match *message {
            Message::InformDone {
                actions,
                faults,
                experience_used,
                arm_waits,
            } => Self {
                // Actions come as a float in the frame; a count, rounded.
                actions: actions.round() as u32,
                faults,
                arm_waits,
                used_plan: experience_used,
            },
            _ => Self::default(),
        }
    }
}

/// Weights of the score.
const FAULT_WEIGHT: f64 = 0.1;
const FAILURE_WEIGHT: f64 = 0.5;
const HELP_WEIGHT: f64 = 0.5;

impl Arbiter {
    /// A task was done by `agent` as its report says; returns the verdict on
    /// the experience it used (none used: nothing to judge).
    pub fn done(&mut self, agent: u32, report: &DoneReport) -> Verdict {
        let DoneReport {
            actions,
            faults,
            arm_waits,
            used_plan,
        } = *report;
        let r = self.agents.entry(agent).or_default();
        // Counts come in frames: saturate rather than trust them.
        r.done = r.done.saturating_add(1);
        r.faults = r.faults.saturating_add(faults);
        r.actions = r.actions.saturating_add(actions as u64);
        r.arm_waits = r.arm_waits.saturating_add(arm_waits as u64);
        self.task_faults.push(faults);
        let mut sorted = self.task_faults.clone();
        sorted.sort_unstable();
        let median = sorted[sorted.len() / 2];
        if !used_plan {
            Verdict::Neutral
        } else if faults <= median {
            Verdict::Reinforce
        } else {
            Verdict::Penalize
        }
    }

    pub fn failed(&mut self, agent: u32) {
        let r = self.agents.entry(agent).or_default();
        r.failures = r.failures.saturating_add(1);
    }

    pub fn helped(&mut self, helper: u32, helped: u32) {
        let g = self.agents.entry(helper).or_default();
        g.help_given = g.help_given.saturating_add(1);
        let r = self.agents.entry(helped).or_default();
        r.help_received = r.help_received.saturating_add(1);
    }

    /// The agent's score: tasks done, less faults and failures, plus help given.
    pub fn score(&self, agent: u32) -> f64 {
        self.agents.get(&agent).map_or(0.0, |r| {
            r.done as f64 - FAULT_WEIGHT * r.faults as f64 - FAILURE_WEIGHT * r.failures as f64
                + HELP_WEIGHT * r.help_given as f64
        })
    }

    /// Ticks an action of `agent` takes, as measured over its tasks done: 1 for
    /// an arm that moves every tick, more for a slower one (the moves its arm
    /// refused as busy come on top of the actions); 1 while nothing is known.
    /// Waiting (for a holder, for the fixture) is not in it: no-ops are neither.
    /// Reports come in frames: no pace beyond the slowest arm a cell may have.
    pub fn ticks_per_action(&self, agent: u32) -> f64 {
        self.agents
            .get(&agent)
            .filter(|r| r.actions > 0)
            .map_or(1.0, |r| {
                let pace = (r.actions + r.arm_waits) as f64 / r.actions as f64;
                pace.min(MAX_MOVE_TICKS as f64)
            })
    }

    pub fn record(&self, agent: u32) -> Option<&Record> {
        self.agents.get(&agent)
    }

    /// The system's progress: tasks done of those known, 0..=1.
    pub fn progress(done: u32, total: u32) -> f64 {
        if total == 0 {
            0.0
        } else {
            done as f64 / total as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_experience_is_kept_and_bad_penalized() {
        let mut a = Arbiter::default();
        let done = |faults, used_plan| DoneReport {
            faults,
            used_plan,
            ..DoneReport::default()
        };
        assert_eq!(a.done(1, &done(3, false)), Verdict::Neutral, "no plan used");
        a.done(2, &done(2, false));
        assert_eq!(a.done(1, &done(1, true)), Verdict::Reinforce);
        assert_eq!(a.done(3, &done(20, true)), Verdict::Penalize);
        assert_eq!(
            a.done(3, &done(5, true)),
            Verdict::Penalize,
            "worse: every verdict moves"
        );
        a.helped(2, 1);
        assert!(a.score(2) > a.score(3));
        assert_eq!(Arbiter::progress(1, 4), 0.25);
    }

    #[test]
    fn an_arms_pace_is_measured_over_its_tasks_and_waiting_is_not_in_it() {
        let mut a = Arbiter::default();
        assert_eq!(a.ticks_per_action(4), 1.0, "nothing known yet");
        let report = |actions, arm_waits| DoneReport {
            actions,
            arm_waits,
            ..DoneReport::default()
        };
        a.done(4, &report(30, 60));
        a.done(4, &report(10, 20));
        a.done(1, &report(40, 0));
        assert_eq!(a.ticks_per_action(4), 3.0);
        assert_eq!(a.ticks_per_action(1), 1.0);
        // A report of no actions (a part handed in at once) says nothing of pace.
        a.done(2, &report(0, 0));
        assert_eq!(a.ticks_per_action(2), 1.0);
        // A report past belief is held to the slowest arm a cell may have.
        a.done(5, &report(1, u32::MAX));
        assert_eq!(a.ticks_per_action(5), MAX_MOVE_TICKS as f64);
    }
}
