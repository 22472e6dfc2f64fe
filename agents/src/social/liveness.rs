//! Heartbeats and the election: an agent counts as alive while its heartbeats
//! come within the deadline (ticks in lockstep, milliseconds in real time); the
//! leader is the lowest-id leader-capable agent alive — a rule every agent applies
//! alike, so they agree without a vote.

use std::collections::{BTreeMap, BTreeSet};

#[derive(Debug, Clone)]
pub struct Liveness {
    me: u32,
    deadline: u64,
    /// When each agent was last heard (everyone counts as heard at the start).
    heard: BTreeMap<u32, u64>,
    /// Peers known to have left until they are heard again.
    departed: BTreeSet<u32>,
    start: u64,
}

impl Liveness {
    pub fn new(me: u32, deadline: u64, start: u64) -> Self {
        Self {
            me,
            deadline,
            heard: BTreeMap::new(),
            departed: BTreeSet::new(),
            start,
        }
    }

    pub fn heard(&mut self, id: u32, now: u64) {
        let t = self.heard.entry(id).or_insert(now);
        *t = (*t).max(now);
        self.departed.remove(&id);
    }

    /// Forgets a peer at once (it left on purpose, or the sim dropped it).
    pub fn gone(&mut self, id: u32) {
        self.departed.insert(id);
    }

    pub fn alive(&self, id: u32, now: u64) -> bool {
        if id == self.me {
            return true;
        }
        let last = self.heard.get(&id).copied().unwrap_or(self.start);
        now.saturating_sub(last) <= self.deadline && !self.departed.contains(&id)
    }

    /// The leader: the first of `capable` (lowest id first) that is alive.
    pub fn leader(&self, capable: &[u32], now: u64) -> Option<u32> {
        let mut ids = capable.to_vec();
        ids.sort_unstable();
        ids.into_iter().find(|&id| self.alive(id, now))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lowest_capable_alive_leads_and_a_silent_one_is_replaced() {
        let mut l = Liveness::new(2, 60, 0);
        assert_eq!(
            l.leader(&[3, 1, 2], 10),
            Some(1),
            "everyone counts as heard at the start"
        );
        l.heard(1, 50);
        assert_eq!(l.leader(&[1, 2, 3], 100), Some(1));
        assert_eq!(
            l.leader(&[1, 2, 3], 111),
            Some(2),
            "1 is silent past the deadline"
        );
        l.heard(1, 120);
        assert_eq!(l.leader(&[1, 2, 3], 121), Some(1), "1 is back");
        l.gone(1);
        assert_eq!(l.leader(&[1, 2, 3], 122), Some(2));
    }
}
