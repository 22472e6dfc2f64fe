//! The arbitration function: scores each agent's behaviour (tasks done, faults,
//! failures, help given and received) and the system's progress, and judges the
//! experience a finished task used — kept when it did at least as well as the
//! team's median, penalized when it did worse, so every verdict moves a plan's
//! standing.

use cell_shared::frames::Verdict;
use std::collections::BTreeMap;

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    pub done: u32,
    pub faults: u32,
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

/// Weights of the score.
const FAULT_WEIGHT: f64 = 0.1;
const FAILURE_WEIGHT: f64 = 0.5;
const HELP_WEIGHT: f64 = 0.5;

impl Arbiter {
    /// A task was done by `agent` with `faults`; returns the verdict on the
    /// experience it used (none used: nothing to judge).
    pub fn done(&mut self, agent: u32, faults: u32, used_plan: bool) -> Verdict {
        let r = self.agents.entry(agent).or_default();
        // Counts come in frames: saturate rather than trust them.
        r.done = r.done.saturating_add(1);
        r.faults = r.faults.saturating_add(faults);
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
        assert_eq!(a.done(1, 3, false), Verdict::Neutral, "no plan used");
        a.done(2, 2, false);
        assert_eq!(a.done(1, 1, true), Verdict::Reinforce);
        assert_eq!(a.done(3, 20, true), Verdict::Penalize);
        assert_eq!(
            a.done(3, 5, true),
            Verdict::Penalize,
            "worse: every verdict moves"
        );
        a.helped(2, 1);
        assert!(a.score(2) > a.score(3));
        assert_eq!(Arbiter::progress(1, 4), 0.25);
    }
}
