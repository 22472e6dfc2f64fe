//! What the robot keeps while it works on a task: the phase it is in, the path it
//! took, its counts, and — when it follows a stored plan — how far along the plan it
//! is and how much of the plan survived repair.

use super::belief::{Belief, Voxel};
use crate::learning::experience::Phase;

/// One phase under way.
#[derive(Debug, Clone)]
pub struct PhaseTracker {
    pub part: u8,
    pub phase: Phase,
    /// Where the gripper was, move after move, since the phase began.
    pub trajectory: Vec<Voxel>,
    /// The stored plan, shifted onto this map, if one is followed.
    pub plan: Option<Vec<Voxel>>,
    /// Index of the last plan voxel reached in order.
    pub at: Option<usize>,
    /// Plan voxels reached in order.
    pub kept: usize,
    /// Index of the plan voxel the robot joined the plan at.
    pub joined: usize,
    /// Faults while following the plan.
    pub plan_faults: u32,
    /// The plan was given up in this phase.
    pub abandoned: bool,
    /// Moves since a plan voxel was last reached.
    pub moves_without_progress: u32,
}

impl PhaseTracker {
    pub fn new(part: u8, phase: Phase, here: Voxel, plan: Option<Vec<Voxel>>) -> Self {
        let mut t = Self {
            part,
            phase,
            trajectory: vec![here],
            plan: None,
            at: None,
            kept: 0,
            joined: 0,
            plan_faults: 0,
            abandoned: false,
            moves_without_progress: 0,
        };
        if let Some(plan) = plan {
            t.follow(plan);
        }
        t
    }

    /// Follows `plan` from where the gripper is now (at the start of the phase,
    /// or a plan taught half-way through it): the trajectory so far is kept, so
    /// the phase is still recorded whole. Joins the plan where it passes
    /// closest (a shifted plan need not start where the robot stands): no walking
    /// back to its first voxel.
    pub fn follow(&mut self, plan: Vec<Voxel>) {
        if plan.len() < 2 {
            return;
        }
        let here = *self
            .trajectory
            .last()
            .expect("a trajectory starts with a voxel");
        let dist = |v: &Voxel| {
            v.0.abs_diff(here.0) as u32 + v.1.abs_diff(here.1) as u32 + v.2.abs_diff(here.2) as u32
        };
        let best = plan.iter().map(dist).min().unwrap_or(0);
        let joined = plan.iter().position(|v| dist(v) == best).unwrap_or(0);
        self.plan = Some(plan);
        self.at = joined.checked_sub(1);
        self.kept = 0;
        self.joined = joined;
        self.plan_faults = 0;
        self.moves_without_progress = 0;
    }

    /// The gripper is at `here` after a move.
    pub fn moved(&mut self, here: Voxel) {
        self.trajectory.push(here);
        if let Some(plan) = &self.plan {
            let from = self.at.map_or(0, |i| i + 1);
            // A plan voxel further on than the last one reached is kept; those
            // skipped on the way (blocked, repaired around) are not.
            if let Some(j) = plan[from.min(plan.len())..].iter().position(|&v| v == here) {
                self.kept += 1;
                self.at = Some(from + j);
                self.moves_without_progress = 0;
            } else {
                self.moves_without_progress += 1;
            }
        }
    }

    /// A fault while following the plan; after `give_up` of them the plan is
    /// dropped for this phase (it leads where this map does not let the robot
    /// go) and the engine goes on alone. Returns whether it was dropped now.
    pub fn fault(&mut self, give_up: u32) -> bool {
        if self.plan.is_none() {
            return false;
        }
        self.plan_faults += 1;
        if self.plan_faults >= give_up {
            self.abandon();
            return true;
        }
        false
    }

    /// Gives the plan up when `patience` moves went by without reaching its next
    /// voxel (it leads somewhere this map does not let the robot reach). Returns
    /// whether it was given up now.
    pub fn check_progress(&mut self, patience: u32) -> bool {
        if self.plan.is_some() && self.moves_without_progress > patience {
            self.abandon();
            return true;
        }
        false
    }

    fn abandon(&mut self) {
        self.plan = None;
        self.at = None;
        self.abandoned = true;
    }

    /// The plan voxel to steer to next: the one after the last reached, skipping
    /// those believed solid (the structure moved: repair around them). `None` when
    /// there is no plan or it is done.
    pub fn waypoint(&self, belief: &Belief) -> Option<Voxel> {
        let plan = self.plan.as_ref()?;
        let from = self.at.map_or(0, |i| i + 1);
        plan.get(from..)?.iter().copied().find(|&v| {
            belief.in_grid(v.0 as i32, v.1 as i32, v.2 as i32) && belief.cost(v).is_some()
        })
    }

    /// Steps of the plan from where the robot joined it (moves).
    pub fn plan_steps(&self) -> usize {
        self.plan
            .as_ref()
            .map_or(0, |p| p.len() - 1 - self.joined.min(p.len() - 1))
    }

    /// Share of the plan's voxels reached in order (0..=1).
    pub fn kept_share(&self) -> f64 {
        match &self.plan {
            // Of the voxels from where the robot joined: those before it were never its to keep.
            Some(p) => {
                (self.kept as f64 / (p.len() - self.joined.min(p.len() - 1)) as f64).min(1.0)
            }
            None => 0.0,
        }
    }
}

/// Counts of one task, from choosing it to inserting its part.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TaskStats {
    pub actions: u32,
    pub faults: u32,
    /// Attempts: the first, and one more after each fault.
    pub trials: u32,
    pub experience_used: bool,
    pub plan_steps: u32,
    pub plan_kept: u32,
    /// Moves its arm refused as still busy (a slow arm).
    pub arm_waits: u32,
}

/// A finished task, for the metrics stream.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskReport {
    /// The sim tick the part went in on.
    pub tick: u64,
    pub episode: u32,
    pub part: u8,
    pub class: Option<u32>,
    pub stats: TaskStats,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn following_a_plan_counts_the_steps_kept_and_skips_blocked_ones() {
        let mut b = Belief::new(8, 1, 1, &[0; 8]);
        let plan: Vec<Voxel> = (0..6).map(|x| (x, 0, 0)).collect();
        let mut t = PhaseTracker::new(0, Phase::Fetch, (0, 0, 0), Some(plan));
        t.moved((0, 0, 0));
        assert_eq!(t.waypoint(&b), Some((1, 0, 0)));
        t.moved((1, 0, 0));
        b.bumped((2, 0, 0));
        assert_eq!(
            t.waypoint(&b),
            Some((3, 0, 0)),
            "repair around the blocked voxel"
        );
        t.moved((3, 0, 0));
        t.moved((4, 0, 0));
        t.moved((5, 0, 0));
        assert_eq!(t.waypoint(&b), None, "plan done");
        assert_eq!(t.kept, 5, "all but the blocked voxel");
        assert_eq!(t.plan_steps(), 5);
    }

    #[test]
    fn a_plan_taught_half_way_is_joined_where_it_passes_and_the_way_so_far_kept() {
        let b = Belief::new(8, 4, 1, &[0; 32]);
        let mut t = PhaseTracker::new(0, Phase::Carry, (0, 3, 0), None);
        t.moved((0, 2, 0));
        t.moved((1, 2, 0));
        t.follow((0..8).map(|x| (x, 1, 0)).collect());
        assert_eq!(t.trajectory, vec![(0, 3, 0), (0, 2, 0), (1, 2, 0)]);
        assert_eq!(t.joined, 1, "joined beside where the gripper is");
        assert_eq!(t.waypoint(&b), Some((1, 1, 0)));
        assert_eq!(t.plan_steps(), 6);
    }

    #[test]
    fn a_plan_that_keeps_faulting_is_given_up() {
        let plan: Vec<Voxel> = (0..6).map(|x| (x, 0, 0)).collect();
        let mut t = PhaseTracker::new(0, Phase::Fetch, (0, 0, 0), Some(plan));
        assert!(!t.fault(3) && !t.fault(3));
        assert!(t.fault(3), "the third fault gives it up");
        assert!(t.plan.is_none() && t.abandoned);
        assert!(!t.fault(3), "nothing left to give up");
    }

    #[test]
    fn a_plan_that_leads_nowhere_is_given_up() {
        let plan: Vec<Voxel> = (0..6).map(|x| (x, 0, 0)).collect();
        let mut t = PhaseTracker::new(0, Phase::Fetch, (0, 5, 0), Some(plan));
        for y in 0..4 {
            t.moved((7, y, 0));
        }
        assert!(!t.check_progress(4));
        t.moved((7, 4, 0));
        assert!(t.check_progress(4) && t.abandoned);
    }
}
