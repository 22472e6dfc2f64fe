//! The general procedure "insert a misaligned part", pure: with a part in hand at
//! the fixture, try procedures (quarter turns, the side to come in from, the
//! motion) until one goes in, the cheap changes first — another motion, then a
//! turn, then another side (which means leaving the insertion point and coming in
//! again). A procedure known from experience, or advised by the fixture, is tried
//! before the rest. Every attempt that did not fit is not tried again.

use cell_shared::frames::{Approach, Motion, Procedure};
use std::collections::BTreeSet;

/// What to do next for the part in hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Turn the part by this many quarter turns (1..=3).
    Rotate(u8),
    /// Go to this voxel next to the insertion point, to come in from there.
    Approach(Approach),
    /// Insert with this motion (the gripper is at the point, come in as planned).
    Insert(Motion),
}

/// The search for how one part goes in.
#[derive(Debug, Clone, PartialEq)]
pub struct InsertionSearch {
    pub part: u8,
    /// Quarter turns given to the part since it was grasped.
    pub rot: u8,
    /// Procedures that jammed.
    tried: BTreeSet<Procedure>,
    /// Tried first: advice, or what experience holds.
    preferred: Option<Procedure>,
    /// The procedure being carried out (kept until it is attempted).
    current: Option<Procedure>,
}

impl InsertionSearch {
    pub fn new(part: u8, known: Option<Procedure>) -> Self {
        Self {
            part,
            rot: 0,
            tried: BTreeSet::new(),
            preferred: known,
            current: None,
        }
    }

    /// The part was turned by `turns` quarter turns.
    pub fn rotated(&mut self, turns: u8) {
        self.rot = (self.rot + turns) % 4;
    }

    /// The fixture (or a teacher) says how it goes in: tried next.
    pub fn advise(&mut self, p: Procedure) {
        self.preferred = Some(p);
        self.current = None;
    }

    /// An insert with `motion`, come in from `came`, did not fit.
    pub fn jammed(&mut self, came: Option<Approach>, motion: Motion) {
        if let Some(approach) = came {
            let p = Procedure {
                turns: self.rot,
                approach,
                motion,
            };
            self.tried.insert(p);
            if self.preferred == Some(p) {
                self.preferred = None;
            }
        }
        self.current = None;
    }

    /// The procedure to carry out: the one under way, advice or experience, else
    /// the cheapest untried from where the gripper came in and how the part is
    /// turned now. `None` when every procedure jammed.
    pub fn plan(&mut self, came: Option<Approach>) -> Option<Procedure> {
        if let Some(p) = self.current {
            return Some(p);
        }
        let p = match self.preferred.filter(|p| !self.tried.contains(p)) {
            Some(p) => p,
            None => {
                let rot = self.rot;
                let cost = |p: &Procedure| {
                    (came != Some(p.approach)) as u32 * 10
                        + ((p.turns + 4 - rot) % 4) as u32 * 2
                        + p.motion as u32
                };
                Procedure::all()
                    .filter(|p| !self.tried.contains(p))
                    .min_by_key(|p| (cost(p), *p))?
            }
        };
        self.current = Some(p);
        Some(p)
    }

    /// The next step of carrying out `p`, from the insertion point (`at_point`)
    /// or on the way to it, having come into where it is from `came`.
    pub fn step(&self, p: Procedure, at_point: bool, came: Option<Approach>) -> Step {
        if p.turns != self.rot {
            return Step::Rotate((p.turns + 4 - self.rot) % 4);
        }
        if !at_point || came != Some(p.approach) {
            return Step::Approach(p.approach);
        }
        Step::Insert(p.motion)
    }

    /// Procedures that jammed so far.
    pub fn attempts(&self) -> usize {
        self.tried.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cheap_changes_come_first_and_nothing_is_tried_twice() {
        let mut s = InsertionSearch::new(0, None);
        let came = Some(Approach::West);
        let first = s.plan(came).expect("something to try");
        assert_eq!(
            (first.approach, first.turns, first.motion),
            (Approach::West, 0, Motion::Plain)
        );
        assert_eq!(s.step(first, true, came), Step::Insert(Motion::Plain));
        s.jammed(came, Motion::Plain);
        let second = s.plan(came).expect("more");
        assert_eq!(
            (second.turns, second.motion),
            (0, Motion::Wiggle),
            "another motion first"
        );
        s.jammed(came, Motion::Wiggle);
        s.jammed(came, Motion::Press);
        let fourth = s.plan(came).expect("more");
        assert_eq!(
            (fourth.approach, fourth.turns),
            (Approach::West, 1),
            "then a turn"
        );
        assert_eq!(s.step(fourth, true, came), Step::Rotate(1));
        s.rotated(1);
        assert_eq!(s.step(fourth, true, came), Step::Insert(Motion::Plain));
        // Every turn and motion from the west jammed: another side.
        for turns in 0..4 {
            s.rot = turns;
            for m in Motion::ALL {
                s.jammed(came, m);
            }
        }
        let other = s.plan(came).expect("another side");
        assert_ne!(other.approach, Approach::West);
        let step = s.step(other, true, came);
        assert!(
            matches!(step, Step::Rotate(_) | Step::Approach(_)),
            "turn, or go round to the other side: {step:?}"
        );
        assert_eq!(s.attempts(), 12);
    }

    #[test]
    fn advice_and_experience_are_tried_first_and_all_sixty_end_the_search() {
        let known = Procedure {
            turns: 2,
            approach: Approach::Above,
            motion: Motion::Press,
        };
        let mut s = InsertionSearch::new(1, Some(known));
        assert_eq!(s.plan(Some(Approach::East)), Some(known));
        assert_eq!(s.step(known, false, Some(Approach::East)), Step::Rotate(2));
        s.rotated(2);
        assert_eq!(
            s.step(known, true, Some(Approach::East)),
            Step::Approach(Approach::Above)
        );
        assert_eq!(
            s.step(known, true, Some(Approach::Above)),
            Step::Insert(Motion::Press)
        );
        let mut all = InsertionSearch::new(2, None);
        for p in Procedure::all() {
            all.rot = p.turns;
            all.jammed(Some(p.approach), p.motion);
        }
        assert_eq!(all.plan(None), None);
    }
}
