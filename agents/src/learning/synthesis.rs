//! Plan synthesis: the useful actions of a solved phase. The trajectory the gripper
//! really took (collisions never move it, so failed attempts leave no trace) is cut
//! of its loops and dead ends: whenever it comes back to a voxel it was in, what it
//! did since was of no use. Then the shortest way through the voxels it has been
//! in (all known to be free) replaces detours it made between them.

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

/// The shortest path from the trajectory's first voxel to its last that uses only
/// voxels of the trajectory (breadth first, moves in a fixed order): loops,
/// dead ends and detours gone, nothing untried added.
pub fn synthesize_shortest(trajectory: &[Voxel]) -> Vec<Voxel> {
    use std::collections::{HashSet, VecDeque};
    let (Some(&start), Some(&goal)) = (trajectory.first(), trajectory.last()) else {
        return Vec::new();
    };
    let known: HashSet<Voxel> = trajectory.iter().copied().collect();
    let mut came: HashMap<Voxel, Voxel> = HashMap::new();
    let mut queue = VecDeque::from([start]);
    came.insert(start, start);
    while let Some(v) = queue.pop_front() {
        if v == goal {
            break;
        }
        for m in super::engine::MOVES {
            let d = (m[0] as i32, m[1] as i32, m[2] as i32);
            let n = (v.0 as i32 + d.0, v.1 as i32 + d.1, v.2 as i32 + d.2);
            if n.0 < 0 || n.1 < 0 || n.2 < 0 {
                continue;
            }
            let n = (n.0 as u16, n.1 as u16, n.2 as u16);
            if known.contains(&n) && !came.contains_key(&n) {
                came.insert(n, v);
                queue.push_back(n);
            }
        }
    }
    if !came.contains_key(&goal) {
        return synthesize(trajectory);
    }
    let mut path = vec![goal];
    let mut v = goal;
    while v != start {
        v = came[&v];
        path.push(v);
    }
    path.reverse();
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
    fn shortest_synthesis_cuts_detours_between_known_voxels() {
        // A detour around three sides of a square, back next to where it began.
        let t = [
            (0, 0, 0),
            (0, 1, 0),
            (1, 1, 0),
            (2, 1, 0),
            (2, 0, 0),
            (1, 0, 0),
        ];
        assert_eq!(
            synthesize(&t),
            t.to_vec(),
            "no voxel twice: loop removal keeps it"
        );
        assert_eq!(synthesize_shortest(&t), vec![(0, 0, 0), (1, 0, 0)]);
    }

    #[test]
    fn the_plan_replays_to_the_goal() {
        let mut rng = cell_shared::rng::SplitMix64::new(4);
        for _ in 0..50 {
            // A random walk on a small grid.
            let mut v: Voxel = (5, 5, 2);
            let mut t = vec![v];
            for _ in 0..200 {
                let m = crate::learning::engine::MOVES[rng.below(6)];
                let d = (m[0] as i32, m[1] as i32, m[2] as i32);
                let n = (v.0 as i32 + d.0, v.1 as i32 + d.1, v.2 as i32 + d.2);
                if n.0 >= 0 && n.1 >= 0 && n.2 >= 0 && n.0 < 10 && n.1 < 10 && n.2 < 4 {
                    v = (n.0 as u16, n.1 as u16, n.2 as u16);
                    t.push(v);
                }
            }
            let p = synthesize(&t);
            let q = synthesize_shortest(&t);
            assert!(
                is_walkable(&q)
                    && q.len() <= p.len()
                    && q.first() == t.first()
                    && q.last() == t.last()
            );
            assert_eq!(p.first(), t.first());
            assert_eq!(p.last(), t.last(), "it still ends at the goal");
            assert!(is_walkable(&p), "every step is a move");
            let unique: std::collections::HashSet<_> = p.iter().collect();
            assert_eq!(unique.len(), p.len(), "no voxel twice: no loop left");
        }
    }
}
