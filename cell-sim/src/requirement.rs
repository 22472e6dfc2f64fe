//! What the fixture takes of a part: the quarter turns it must be turned by (from
//! how it arrived), the sides it may be brought in from, the motions it goes in
//! with. The open world asks only for turns and, of a tight part, a wiggle; the
//! hidden world fixes one procedure per part of a family.

use cell_shared::frames::{Approach, JamKind, Motion, Procedure};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Requirement {
    /// Quarter turns (0..4) the part must be turned by.
    pub turns: u8,
    /// Bit `a as u8` set for every approach it goes in from.
    pub approaches: u8,
    /// Bit `m as u8` set for every motion it goes in with.
    pub motions: u8,
}

const ANY_APPROACH: u8 = 0b1_1111;

impl Requirement {
    /// The open world's: any approach; plain or wiggled, only wiggled if tight.
    pub fn open(turns: u8, tight: bool) -> Self {
        let wiggle = 1 << Motion::Wiggle as u8;
        Self {
            turns,
            approaches: ANY_APPROACH,
            motions: if tight {
                wiggle
            } else {
                wiggle | 1 << Motion::Plain as u8
            },
        }
    }

    /// Exactly one procedure.
    pub fn exactly(p: Procedure) -> Self {
        Self {
            turns: p.turns % 4,
            approaches: 1 << p.approach as u8,
            motions: 1 << p.motion as u8,
        }
    }

    pub fn takes_approach(&self, a: Approach) -> bool {
        self.approaches & (1 << a as u8) != 0
    }

    pub fn takes_motion(&self, m: Motion) -> bool {
        self.motions & (1 << m as u8) != 0
    }

    /// Whether it goes in turned by `rot`, brought in from `came`, with `motion`;
    /// else the first thing the fixture feels wrong (the side, then the tilt,
    /// then the motion).
    pub fn check(&self, rot: u8, came: Option<Approach>, motion: Motion) -> Result<(), JamKind> {
        if !came.is_some_and(|a| self.takes_approach(a)) {
            return Err(JamKind::Blocked);
        }
        if rot % 4 != self.turns {
            return Err(JamKind::Tilted);
        }
        if !self.takes_motion(motion) {
            return Err(JamKind::Stuck);
        }
        Ok(())
    }

    /// The approaches it takes.
    pub fn approaches(&self) -> impl Iterator<Item = Approach> + '_ {
        Approach::ALL
            .into_iter()
            .filter(|&a| self.takes_approach(a))
    }

    /// The one procedure it takes, when it takes exactly one.
    pub fn only(&self) -> Option<Procedure> {
        let approach = {
            let mut a = self.approaches();
            let first = a.next()?;
            a.next().is_none().then_some(first)?
        };
        let mut m = Motion::ALL.into_iter().filter(|&m| self.takes_motion(m));
        let motion = m.next()?;
        m.next().is_none().then_some(Procedure {
            turns: self.turns,
            approach,
            motion,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fixture_feels_the_side_then_the_tilt_then_the_motion() {
        let p = Procedure {
            turns: 2,
            approach: Approach::West,
            motion: Motion::Press,
        };
        let r = Requirement::exactly(p);
        assert_eq!(r.only(), Some(p));
        assert_eq!(
            r.check(0, Some(Approach::Above), Motion::Plain),
            Err(JamKind::Blocked)
        );
        assert_eq!(
            r.check(0, Some(Approach::West), Motion::Plain),
            Err(JamKind::Tilted)
        );
        assert_eq!(
            r.check(2, Some(Approach::West), Motion::Plain),
            Err(JamKind::Stuck)
        );
        assert_eq!(r.check(6, Some(Approach::West), Motion::Press), Ok(()));
        assert_eq!(r.check(2, None, Motion::Press), Err(JamKind::Blocked));
        // The open world: any side; a tight part only wiggled, a loose one either way.
        let loose = Requirement::open(1, false);
        assert_eq!(loose.check(1, Some(Approach::North), Motion::Plain), Ok(()));
        assert_eq!(
            loose.check(1, Some(Approach::Above), Motion::Wiggle),
            Ok(())
        );
        assert_eq!(
            loose.check(1, Some(Approach::Above), Motion::Press),
            Err(JamKind::Stuck)
        );
        let tight = Requirement::open(0, true);
        assert_eq!(
            tight.check(0, Some(Approach::Above), Motion::Plain),
            Err(JamKind::Stuck)
        );
        assert_eq!(tight.only(), None);
    }
}
