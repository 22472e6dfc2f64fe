//! How a part goes into the fixture: the quarter turns it needs, the side the
//! gripper must come into the insertion point from, and the motion of the insert.
//! The sim keeps what each part requires; agents learn it by trying, and keep and
//! teach what worked as a [`Procedure`].

use serde::{Deserialize, Serialize};

/// The side the gripper came into the insertion point from (its last move).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Approach {
    /// Down from the level above.
    Above = 0,
    /// From the north neighbour (y − 1), moving south.
    North = 1,
    /// From the east neighbour (x + 1), moving west.
    East = 2,
    /// From the south neighbour (y + 1), moving north.
    South = 3,
    /// From the west neighbour (x − 1), moving east.
    West = 4,
}

impl Approach {
    pub const ALL: [Approach; 5] = [
        Approach::Above,
        Approach::North,
        Approach::East,
        Approach::South,
        Approach::West,
    ];

    pub fn from_code(code: u8) -> Option<Self> {
        Approach::ALL.get(code as usize).copied()
    }

    /// The side a move `d` (±1 on one axis) comes into its target from; a move up
    /// comes from below, which no insertion takes.
    pub fn of_move(d: [i8; 3]) -> Option<Self> {
        Some(match d {
            [0, 0, -1] => Approach::Above,
            [0, 1, 0] => Approach::North,
            [-1, 0, 0] => Approach::East,
            [0, -1, 0] => Approach::South,
            [1, 0, 0] => Approach::West,
            _ => return None,
        })
    }

    /// The voxel next to `point` this approach comes from.
    pub fn from_voxel(self, (x, y, z): (u16, u16, u16)) -> Option<(u16, u16, u16)> {
        let (x, y, z) = (x as i32, y as i32, z as i32);
        let (fx, fy, fz) = match self {
            Approach::Above => (x, y, z + 1),
            Approach::North => (x, y - 1, z),
            Approach::East => (x + 1, y, z),
            Approach::South => (x, y + 1, z),
            Approach::West => (x - 1, y, z),
        };
        (fx >= 0 && fy >= 0 && fz >= 0).then_some((fx as u16, fy as u16, fz as u16))
    }

    /// The move from [`Approach::from_voxel`] into the point.
    pub fn step(self) -> [i8; 3] {
        match self {
            Approach::Above => [0, 0, -1],
            Approach::North => [0, 1, 0],
            Approach::East => [-1, 0, 0],
            Approach::South => [0, -1, 0],
            Approach::West => [1, 0, 0],
        }
    }
}

/// The motion of an insert (the `arg` of an `Insert` command).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Motion {
    Plain = 0,
    Wiggle = 1,
    Press = 2,
}

impl Motion {
    pub const ALL: [Motion; 3] = [Motion::Plain, Motion::Wiggle, Motion::Press];

    pub fn from_code(code: u8) -> Option<Self> {
        Motion::ALL.get(code as usize).copied()
    }
}

/// How one part went in: turned by `turns` quarter turns from how it arrived,
/// brought in from `approach`, inserted with `motion`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Procedure {
    pub turns: u8,
    pub approach: Approach,
    pub motion: Motion,
}

impl Procedure {
    /// Every procedure, in the order a robot with no idea tries them: the cheap
    /// changes (the motion, then a turn) before a new approach.
    pub fn all() -> impl Iterator<Item = Procedure> {
        Approach::ALL.into_iter().flat_map(|approach| {
            (0..4).flat_map(move |turns| {
                Motion::ALL.into_iter().map(move |motion| Procedure {
                    turns,
                    approach,
                    motion,
                })
            })
        })
    }
}

/// Why an insert did not go in, as the fixture feels it (its sensor): robots only
/// feel that it did not fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JamKind {
    /// Brought in from a side it does not go in from.
    Blocked = 1,
    /// Turned wrong.
    Tilted = 2,
    /// The wrong motion.
    Stuck = 3,
    /// Another part must go in first.
    OutOfOrder = 4,
    /// It needs a second robot holding.
    NeedsHold = 5,
}

impl JamKind {
    pub fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            1 => JamKind::Blocked,
            2 => JamKind::Tilted,
            3 => JamKind::Stuck,
            4 => JamKind::OutOfOrder,
            5 => JamKind::NeedsHold,
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_procedure_once_and_approaches_that_invert_their_moves() {
        let all: Vec<Procedure> = Procedure::all().collect();
        assert_eq!(all.len(), 60);
        let set: std::collections::BTreeSet<_> = all.iter().collect();
        assert_eq!(set.len(), 60);
        for a in Approach::ALL {
            assert_eq!(Approach::of_move(a.step()), Some(a));
            let from = a.from_voxel((5, 5, 1)).expect("inside");
            let d = a.step();
            let to = (
                from.0 as i32 + d[0] as i32,
                from.1 as i32 + d[1] as i32,
                from.2 as i32 + d[2] as i32,
            );
            assert_eq!(to, (5, 5, 1));
            assert_eq!(Approach::from_code(a as u8), Some(a));
        }
        assert_eq!(Approach::of_move([0, 0, 1]), None);
    }
}
