//! The contract net, leader side: tasks are announced (call for proposals), bids
//! come in for a window of ticks, the cheapest bid wins (ties: lowest id), losers
//! are told with the winning cost; a task whose winner fails, stalls or dies is
//! announced again; an opponent's cheaper alternative takes the task over while
//! its part still lies waiting (distributed criticism).

use std::collections::BTreeMap;

/// Where a task stands.
#[derive(Debug, Clone, PartialEq)]
enum Stage {
    Announced {
        at: u64,
        bids: BTreeMap<u32, f64>,
    },
    Awarded {
        to: u32,
        cost: f64,
        last_active: u64,
        last_actions: Option<u32>,
    },
    Done,
}

/// What the leader sends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Out {
    CallForProposals {
        task: u32,
    },
    Accept {
        task: u32,
        to: u32,
        cost: f64,
    },
    /// A losing bid, with the winning cost.
    Reject {
        task: u32,
        to: u32,
        winning: f64,
    },
    /// The task is taken back from `to` (it stalled, or an alternative won).
    Cancel {
        task: u32,
        to: u32,
    },
}

#[derive(Debug, Clone)]
pub struct Allocator {
    tasks: BTreeMap<u32, Stage>,
    bid_window: u64,
    stall: u64,
    /// Added to a bid, when awards are made, for every task the bidder holds
    /// already (bids are made before the awards they compete with).
    load_cost: f64,
    pub announced: u32,
    pub awarded: u32,
    pub reannounced: u32,
}

impl Allocator {
    pub fn new(bid_window: u64, stall: u64, load_cost: f64) -> Self {
        Self {
            tasks: BTreeMap::new(),
            bid_window,
            stall,
            load_cost,
            announced: 0,
            awarded: 0,
            reannounced: 0,
        }
    }

    /// A task becomes known (its part was delivered): announced unless it is already.
    pub fn open(&mut self, task: u32, now: u64, out: &mut Vec<Out>) {
        if self.tasks.contains_key(&task) {
            return;
        }
        self.announce(task, now, out);
        self.announced += 1;
    }

    /// Calls for proposals; a task called before with no award yet keeps the bids
    /// that came late.
    fn announce(&mut self, task: u32, now: u64, out: &mut Vec<Out>) {
        let bids = match self.tasks.remove(&task) {
            Some(Stage::Announced { bids, .. }) => bids,
            _ => BTreeMap::new(),
        };
        self.tasks.insert(task, Stage::Announced { at: now, bids });
        out.push(Out::CallForProposals { task });
    }

    fn again(&mut self, task: u32, now: u64, out: &mut Vec<Out>) {
        self.reannounced += 1;
        self.announce(task, now, out);
    }

    /// A task awarded before this agent led (it learns so from heartbeats and from
    /// who carries what); a task it knows already keeps its stage.
    pub fn adopt(&mut self, task: u32, to: u32, now: u64) {
        self.tasks.entry(task).or_insert(Stage::Awarded {
            to,
            cost: f64::INFINITY,
            last_active: now,
            last_actions: None,
        });
    }

    pub fn bid(&mut self, task: u32, from: u32, cost: f64) {
        if let Some(Stage::Announced { bids, .. }) = self.tasks.get_mut(&task) {
            if cost.is_finite() && cost >= 0.0 {
                bids.insert(from, cost);
            }
        }
    }

    /// An opponent proposes a cheaper plan for an awarded task whose part still
    /// waits: it takes the task over when it is cheaper than both the winning
    /// price and what the winner would bid now (`standing`).
    pub fn alternative(
        &mut self,
        task: u32,
        from: u32,
        cost: f64,
        standing: f64,
        now: u64,
        out: &mut Vec<Out>,
    ) {
        let Some(Stage::Awarded { to, cost: won, .. }) = self.tasks.get(&task).cloned() else {
            return;
        };
        let cheaper = cost.is_finite() && cost < won && cost < standing;
        // One task at a time: a busy opponent's alternative waits for its hands.
        if from == to || !cheaper || self.load(from) > 0 {
            return;
        }
        out.push(Out::Cancel { task, to });
        out.push(Out::Accept {
            task,
            to: from,
            cost,
        });
        self.awarded += 1;
        self.tasks.insert(
            task,
            Stage::Awarded {
                to: from,
                cost,
                last_active: now,
                last_actions: None,
            },
        );
    }

    /// The winner is busy with the task in a way its action count does not show
    /// (it carries the part and waits for its turn): not stalled.
    pub fn touch(&mut self, task: u32, now: u64) {
        if let Some(Stage::Awarded { last_active, .. }) = self.tasks.get_mut(&task) {
            *last_active = now;
        }
    }

    pub fn done(&mut self, task: u32) {
        self.tasks.insert(task, Stage::Done);
    }

    /// The winner reports failure: the task is announced again.
    pub fn failed(&mut self, task: u32, from: u32, now: u64, out: &mut Vec<Out>) {
        if matches!(self.tasks.get(&task), Some(Stage::Awarded { to, .. }) if *to == from) {
            self.again(task, now, out);
        }
    }

    /// The price an awarded task was won at.
    pub fn price(&self, task: u32) -> Option<f64> {
        match self.tasks.get(&task) {
            Some(Stage::Awarded { cost, .. }) => Some(*cost),
            _ => None,
        }
    }

    /// Whom a task is awarded to.
    pub fn winner(&self, task: u32) -> Option<u32> {
        match self.tasks.get(&task) {
            Some(Stage::Awarded { to, .. }) => Some(*to),
            _ => None,
        }
    }

    /// Tasks awarded to `agent` and not done.
    pub fn load(&self, agent: u32) -> usize {
        self.tasks
            .values()
            .filter(|s| matches!(s, Stage::Awarded { to, .. } if *to == agent))
            .count()
    }

    /// Tasks not done.
    pub fn open_tasks(&self) -> impl Iterator<Item = u32> + '_ {
        self.tasks
            .iter()
            .filter(|(_, s)| **s != Stage::Done)
            .map(|(t, _)| *t)
    }

    /// Forgets every task (a new episode).
    pub fn clear(&mut self) {
        self.tasks.clear();
    }

    /// A tick passes: windows close and awards are made, the fixture's `next`
    /// task first, each to a bidder with no task in hand (the next task, or any
    /// task while no next is known, to any);
    /// winners that died or stalled (their action count unchanged for the stall
    /// time) lose their task.
    pub fn tick(
        &mut self,
        now: u64,
        next: Option<u32>,
        alive: impl Fn(u32) -> bool,
        actions: impl Fn(u32) -> Option<u32>,
        out: &mut Vec<Out>,
    ) {
        // The fixture's next task is awarded first.
        let mut tasks: Vec<u32> = self.tasks.keys().copied().collect();
        tasks.sort_by_key(|&t| Some(t) != next);
        for task in tasks {
            match self.tasks.get(&task).cloned() {
                Some(Stage::Announced { at, bids }) if now >= at + self.bid_window => {
                    let live: Vec<(u32, f64)> = bids
                        .into_iter()
                        .filter(|(id, _)| alive(*id))
                        .map(|(id, c)| (id, c + self.load_cost * self.load(id) as f64))
                        .collect();
                    if live.is_empty() {
                        // Nobody bid: ask again.
                        self.announce(task, now, out);
                        continue;
                    }
                    // One task a robot at a time, but for the fixture's next (a
                    // robot holding parts not yet due would leave it waiting).
                    // With no next known (no coordinator says the order), a
                    // robot may need a second part to go on with while the
                    // first is not due: any bidder.
                    let best = live
                        .iter()
                        .copied()
                        .filter(|&(id, _)| next.is_none_or(|n| n == task) || self.load(id) == 0)
                        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
                    let Some((to, cost)) = best else {
                        // Every bidder is busy: the bids wait for one to be free.
                        continue;
                    };
                    out.push(Out::Accept { task, to, cost });
                    for &(id, _) in live.iter().filter(|(id, _)| *id != to) {
                        out.push(Out::Reject {
                            task,
                            to: id,
                            winning: cost,
                        });
                    }
                    self.awarded += 1;
                    self.tasks.insert(
                        task,
                        Stage::Awarded {
                            to,
                            cost,
                            last_active: now,
                            last_actions: actions(to),
                        },
                    );
                }
                Some(Stage::Awarded {
                    to,
                    cost,
                    last_active,
                    last_actions,
                }) => {
                    if !alive(to) {
                        self.again(task, now, out);
                        continue;
                    }
                    let seen = actions(to);
                    let active = seen != last_actions;
                    if !active && now.saturating_sub(last_active) >= self.stall {
                        out.push(Out::Cancel { task, to });
                        self.again(task, now, out);
                        continue;
                    }
                    self.tasks.insert(
                        task,
                        Stage::Awarded {
                            to,
                            cost,
                            last_active: if active { now } else { last_active },
                            last_actions: seen,
                        },
                    );
                }
                _ => {}
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cheapest_bid_wins_after_the_window_and_losers_hear_the_price() {
        let mut a = Allocator::new(2, 100, 40.0);
        let mut out = Vec::new();
        a.open(7, 0, &mut out);
        assert_eq!(out, vec![Out::CallForProposals { task: 7 }]);
        a.bid(7, 3, 12.0);
        a.bid(7, 2, 12.0);
        a.bid(7, 1, 20.0);
        out.clear();
        a.tick(1, None, |_| true, |_| Some(0), &mut out);
        assert!(out.is_empty(), "the window is still open");
        a.tick(2, None, |_| true, |_| Some(0), &mut out);
        assert_eq!(
            out[0],
            Out::Accept {
                task: 7,
                to: 2,
                cost: 12.0
            },
            "tie: lowest id"
        );
        assert!(out.contains(&Out::Reject {
            task: 7,
            to: 1,
            winning: 12.0
        }));
        assert_eq!(a.winner(7), Some(2));
    }

    #[test]
    fn a_dead_failed_or_stalled_winner_loses_the_task() {
        let mut a = Allocator::new(1, 10, 40.0);
        let mut out = Vec::new();
        a.open(1, 0, &mut out);
        a.bid(1, 2, 5.0);
        a.tick(1, None, |_| true, |_| Some(0), &mut out);
        out.clear();
        a.tick(2, None, |id| id != 2, |_| Some(0), &mut out);
        assert_eq!(out, vec![Out::CallForProposals { task: 1 }], "dead winner");
        a.bid(1, 3, 5.0);
        a.tick(3, None, |_| true, |_| Some(0), &mut out);
        out.clear();
        a.failed(1, 3, 4, &mut out);
        assert_eq!(out, vec![Out::CallForProposals { task: 1 }], "failure");
        a.bid(1, 3, 5.0);
        a.tick(5, None, |_| true, |_| Some(0), &mut out);
        out.clear();
        for t in 6..20 {
            a.tick(t, None, |_| true, |_| Some(0), &mut out);
        }
        assert_eq!(
            out[..2],
            [
                Out::Cancel { task: 1, to: 3 },
                Out::CallForProposals { task: 1 }
            ],
            "stalled"
        );
        assert!(
            out[2..]
                .iter()
                .all(|o| *o == Out::CallForProposals { task: 1 }),
            "asked again while nobody bids"
        );
        assert_eq!(a.reannounced, 3);
    }

    #[test]
    fn tasks_awarded_in_one_round_spread_over_the_bidders() {
        let mut a = Allocator::new(1, 100, 40.0);
        let mut out = Vec::new();
        for task in [1, 2] {
            a.open(task, 0, &mut out);
            a.bid(task, 1, 10.0);
            a.bid(task, 2, 30.0);
        }
        a.tick(1, None, |_| true, |_| None, &mut out);
        assert_eq!((a.winner(1), a.winner(2)), (Some(1), Some(2)));
    }

    #[test]
    fn a_busy_robot_gets_the_fixtures_next_task_alone_and_other_bids_wait_for_a_free_one() {
        let mut a = Allocator::new(1, 100, 40.0);
        let mut out = Vec::new();
        a.open(1, 0, &mut out);
        a.bid(1, 1, 10.0);
        a.tick(1, None, |_| true, |_| None, &mut out);
        assert_eq!(a.winner(1), Some(1));
        // Robot 1 is busy: task 2 waits for it (nobody else bid), task 3, the
        // fixture's next, goes to it all the same, and first.
        for task in [2, 3] {
            a.open(task, 1, &mut out);
            a.bid(task, 1, 5.0);
        }
        out.clear();
        a.tick(2, Some(3), |_| true, |_| None, &mut out);
        assert_eq!(
            out[0],
            Out::Accept {
                task: 3,
                to: 1,
                cost: 45.0
            },
            "next first, with its load"
        );
        assert_eq!((a.winner(2), a.winner(3)), (None, Some(1)));
        assert!(
            !out.contains(&Out::CallForProposals { task: 2 }),
            "its bids wait"
        );
        a.done(1);
        a.done(3);
        a.tick(3, None, |_| true, |_| None, &mut out);
        assert_eq!(a.winner(2), Some(1), "free again: the waiting bid wins");
        out.clear();
        a.alternative(2, 4, 1.0, f64::INFINITY, 4, &mut out);
        assert_eq!(
            a.winner(2),
            Some(4),
            "a free opponent's cheaper plan takes over"
        );
        a.open(5, 4, &mut out);
        a.bid(5, 1, 50.0);
        a.tick(5, None, |_| true, |_| None, &mut out);
        out.clear();
        a.alternative(5, 4, 1.0, f64::INFINITY, 6, &mut out);
        assert!(out.is_empty(), "a busy one's does not");
        // With no next known (no coordinator), a busy robot may take another.
        a.open(6, 6, &mut out);
        a.bid(6, 4, 3.0);
        a.tick(7, None, |_| true, |_| None, &mut out);
        assert_eq!(a.winner(6), Some(4));
    }

    #[test]
    fn nobody_bidding_means_asking_again_and_a_cheaper_alternative_takes_over() {
        let mut a = Allocator::new(1, 100, 40.0);
        let mut out = Vec::new();
        a.open(4, 0, &mut out);
        out.clear();
        a.tick(1, None, |_| true, |_| None, &mut out);
        assert_eq!(out, vec![Out::CallForProposals { task: 4 }]);
        a.bid(4, 1, 30.0);
        a.tick(2, None, |_| true, |_| None, &mut out);
        out.clear();
        a.alternative(4, 5, 40.0, 50.0, 3, &mut out);
        assert!(out.is_empty(), "not cheaper than the price");
        a.alternative(4, 5, 20.0, 15.0, 3, &mut out);
        assert!(
            out.is_empty(),
            "not cheaper than the winner from where it is now"
        );
        a.alternative(4, 5, 20.0, 25.0, 3, &mut out);
        assert_eq!(
            out,
            vec![
                Out::Cancel { task: 4, to: 1 },
                Out::Accept {
                    task: 4,
                    to: 5,
                    cost: 20.0
                }
            ]
        );
    }
}
