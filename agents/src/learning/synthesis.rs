//! Plan synthesis: the useful actions of a solved phase. The trajectory the gripper
//! really took (collisions never move it, so failed attempts leave no trace) is cut
//! of its loops and dead ends: whenever it comes back to a voxel it was in, what it
//! did since was of no use.

use crate::robot::belief::Voxel;
use std::collections::HashMap;

/// The trajectory without loops: a simple path from its first voxel to its last,
/// each voxel one move from the next.
pub fn synthesize(trajectory: &[Voxel]) -> Vec<Voxel> {
    let mut path: Vec<Voxel> = Vec::with_capacity(trajectory.len());
    let mut at: HashMap<Voxel, usize> = HashMap::new();
    for &v in trajectory {
        if path.last() == Some(&v) {
            continue;
        }
        if let Some(&i) = at.get(&v) {
            for gone in path.drain(i + 1..) {
                at.remove(&gone);
            }
        } else {
            at.insert(v, path.len());
            path.push(v);
        }
    }
    path
}

/// Whether every step of `path` is one unit move.
pub fn is_walkable(path: &[Voxel]) -> bool {
    path.windows(2).all(|w| {
        let (a, b) = (w[0], w[1]);
        a.0.abs_diff(b.0) as u32 + a.1.abs_diff(b.1) as u32 + a.2.abs_diff(b.2) as u32 == 1
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loops_and_dead_ends_are_cut() {
        // Out to a dead end (2,0,0)→(3,0,0), back, then up and over.
        let t = [
            (0, 0, 0),
            (1, 0, 0),
            (2, 0, 0),
            (3, 0, 0),
            (2, 0, 0),
            (1, 0, 0),
            (1, 0, 1),
            (2, 0, 1),
            (3, 0, 1),
        ];
        let p = synthesize(&t);
        assert_eq!(
            p,
            vec![(0, 0, 0), (1, 0, 0), (1, 0, 1), (2, 0, 1), (3, 0, 1)]
        );
        assert!(is_walkable(&p));
    }

    #[test]
    fn the_plan_replays_to_the_goal() {
        let mut rng = cell_shared::rng::SplitMix64::new(4);
        for _ in 0..50 {
            // A random walk on a small grid.
            let mut v: Voxel = (5, 5, 2);
            let mut t = vec![v];
            for _ in 0..200 {
                let d = [
                    (1i32, 0i32, 0i32),
                    (-1, 0, 0),
                    (0, 1, 0),
                    (0, -1, 0),
                    (0, 0, 1),
                    (0, 0, -1),
                ][rng.below(6)];
                let n = (v.0 as i32 + d.0, v.1 as i32 + d.1, v.2 as i32 + d.2);
                if n.0 >= 0 && n.1 >= 0 && n.2 >= 0 && n.0 < 10 && n.1 < 10 && n.2 < 4 {
                    v = (n.0 as u16, n.1 as u16, n.2 as u16);
                    t.push(v);
                }
            }
            let p = synthesize(&t);
            assert_eq!(p.first(), t.first());
            assert_eq!(p.last(), t.last(), "it still ends at the goal");
            assert!(is_walkable(&p), "every step is a move");
            let unique: std::collections::HashSet<_> = p.iter().collect();
            assert_eq!(unique.len(), p.len(), "no voxel twice: no loop left");
        }
    }
}
