//! Shortest action counts on the real obstacles (breadth-first search over voxels):
//! the ground truth of each task's optimum, and the generator's reachability check.

use crate::requirement::Requirement;
use crate::structure::Structure;
use std::collections::VecDeque;

/// A voxel.
pub type Voxel = (u16, u16, u16);

/// Voxels a gripper can occupy: inside the grid, not solid, not the fixture's body
/// (the fixture stands on the floor at its cell).
#[derive(Debug, Clone, Copy)]
pub struct FreeSpace<'a> {
    pub structure: &'a Structure,
    pub fixture: (u16, u16),
}

impl FreeSpace<'_> {
    pub fn is_free(&self, (x, y, z): Voxel) -> bool {
        let fixture_body = z == 0 && (x, y) == self.fixture;
        !(self.structure.is_solid(x, y, z) || fixture_body)
    }

    fn index(&self, (x, y, z): Voxel) -> usize {
        let s = self.structure;
        (z as usize * s.height as usize + y as usize) * s.width as usize + x as usize
    }

    /// Distances (moves of ±1 on one axis) from `from` to every voxel; `u32::MAX`
    /// where unreachable.
    pub fn distances(&self, from: Voxel) -> Vec<u32> {
        let s = self.structure;
        let n = s.width as usize * s.height as usize * s.z_levels as usize;
        let mut dist = vec![u32::MAX; n];
        if !self.is_free(from) {
            return dist;
        }
        let mut queue = VecDeque::new();
        dist[self.index(from)] = 0;
        queue.push_back(from);
        while let Some(v) = queue.pop_front() {
            let d = dist[self.index(v)];
            for n in neighbours(s, v) {
                let i = self.index(n);
                if dist[i] == u32::MAX && self.is_free(n) {
                    dist[i] = d + 1;
                    queue.push_back(n);
                }
            }
        }
        dist
    }

    /// Least moves from `a` to `b`, if `b` can be reached.
    pub fn path_length(&self, a: Voxel, b: Voxel) -> Option<u32> {
        let d = self.distances(a)[self.index(b)];
        (d != u32::MAX).then_some(d)
    }

    pub fn distance_in(&self, table: &[u32], v: Voxel) -> Option<u32> {
        let d = table[self.index(v)];
        (d != u32::MAX).then_some(d)
    }
}

/// The up to six voxels one move away, inside the grid.
pub fn neighbours(s: &Structure, (x, y, z): Voxel) -> impl Iterator<Item = Voxel> + '_ {
    const STEPS: [(i32, i32, i32); 6] = [
        (1, 0, 0),
        (-1, 0, 0),
        (0, 1, 0),
        (0, -1, 0),
        (0, 0, 1),
        (0, 0, -1),
    ];
    STEPS.iter().filter_map(move |&(dx, dy, dz)| {
        let (nx, ny, nz) = (x as i32 + dx, y as i32 + dy, z as i32 + dz);
        (s.in_bounds(nx, ny) && nz >= 0 && nz < s.z_levels as i32)
            .then_some((nx as u16, ny as u16, nz as u16))
    })
}

/// The optimum of one task: from the nearest of `from` (robots' positions) to the
/// part, grasp, carry it into the insertion point above the fixture from a side it
/// takes, the turns it needs (one command), insert. `None` when the part or the
/// fixture cannot be reached.
pub fn task_optimum(
    space: &FreeSpace,
    from: &[Voxel],
    part: Voxel,
    need: &Requirement,
) -> Option<u32> {
    let from_part = space.distances(part);
    let point = (space.fixture.0, space.fixture.1, 1);
    // The last move comes into the point from a side it takes.
    let to_fixture = need
        .approaches()
        .filter_map(|a| a.from_voxel(point))
        .filter(|&v| {
            space.structure.in_bounds(v.0 as i32, v.1 as i32) && v.2 < space.structure.z_levels
        })
        .filter_map(|v| space.distance_in(&from_part, v))
        .min()?
        + 1;
    let to_part = from
        .iter()
        .filter_map(|&h| space.distance_in(&from_part, h))
        .min()?;
    Some(to_part + 1 + to_fixture + u32::from(need.turns != 0) + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_and_around_a_ceiling_wall() {
        let mut s = Structure::empty(8, 8, 3);
        let space = FreeSpace {
            structure: &s,
            fixture: (7, 7),
        };
        assert_eq!(space.path_length((0, 0, 0), (5, 0, 0)), Some(5));
        // A wall to the ceiling across x = 2 for y in 0..7: go around through y = 7.
        for y in 0..7 {
            s.fill(2, y, 0, 3);
        }
        let space = FreeSpace {
            structure: &s,
            fixture: (7, 7),
        };
        assert_eq!(space.path_length((0, 0, 0), (4, 0, 0)), Some(4 + 14));
    }

    #[test]
    fn over_a_low_wall_is_shorter_than_around() {
        let mut s = Structure::empty(8, 8, 4);
        for y in 0..7 {
            s.fill(2, y, 0, 2);
        }
        let space = FreeSpace {
            structure: &s,
            fixture: (7, 7),
        };
        // Up 2, across 4, down 2.
        assert_eq!(space.path_length((0, 0, 0), (4, 0, 0)), Some(8));
    }

    #[test]
    fn fixture_body_is_not_free_but_the_insertion_point_is() {
        let s = Structure::empty(8, 8, 3);
        let space = FreeSpace {
            structure: &s,
            fixture: (4, 4),
        };
        assert!(!space.is_free((4, 4, 0)));
        assert!(space.is_free((4, 4, 1)));
        let need = Requirement::open(1, false);
        let opt = task_optimum(&space, &[(0, 0, 2)], (1, 0, 0), &need).expect("reachable");
        // home → part: 1 + 2 down = 3; grasp; part (1,0,0) → (4,4,1): 3 + 4 + 1 = 8; turn; insert.
        assert_eq!(opt, 3 + 1 + 8 + 1 + 1);
        // Only from the east: around to (5,4,1), then in.
        let east = Requirement::exactly(cell_shared::frames::Procedure {
            turns: 0,
            approach: cell_shared::frames::Approach::East,
            motion: cell_shared::frames::Motion::Plain,
        });
        let opt = task_optimum(&space, &[(0, 0, 2)], (1, 0, 0), &east).expect("reachable");
        assert_eq!(opt, 3 + 1 + (4 + 4 + 1 + 1) + 1);
    }
}
