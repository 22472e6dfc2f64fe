//! Plan synthesis: the useful actions of a solved phase. The trajectory the gripper
//! really took (collisions never move it, so failed attempts leave no trace) is cut
//! of its loops and dead ends: whenever it comes back to a voxel it was in, what it
//! did since was of no use. Then the shortest way through the voxels it has been
//! in (all known to be free) replaces detours it made between them.

use crate::robot::belief::Voxel;
use std::collections::{HashMap, HashSet, VecDeque};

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
    let (Some(&start), Some(&goal)) = (trajectory.first(), trajectory.last()) else {
        return Vec::new();
    };
    let known: HashSet<Voxel> = trajectory.iter().copied().collect();
    shortest_within(start, goal, |v| known.contains(&v)).unwrap_or_else(|| synthesize(trajectory))
}

/// A stored way onto this map, shortened: from `here`, the shortest path to the
/// voxel before the way's last that uses only the way's voxels and those `open`
/// says are free for certain (what the top view shows empty, what this episode
/// found free), then the way's last move, so the way still comes into its goal
/// from the side it did (a part goes in from one side). A detour the robot made
/// when it learnt the way, between voxels it could see open, is not walked
/// again. The way as it was when nothing shorter connects.
pub fn shortcut(way: &[Voxel], here: Voxel, open: impl Fn(Voxel) -> bool) -> Vec<Voxel> {
    let [.., before, goal] = *way else {
        return way.to_vec();
    };
    let on_way: HashSet<Voxel> = way[..way.len() - 1].iter().copied().collect();
    let allowed = |v: Voxel| v != goal && (on_way.contains(&v) || open(v));
    match shortest_within(here, before, allowed) {
        Some(mut path) if path.len() < way.len() => {
            path.push(goal);
            path
        }
        _ => way.to_vec(),
    }
}

/// Breadth first from `start` to `goal` through voxels `allowed` (moves in a
/// fixed order); `None` when `goal` cannot be reached.
fn shortest_within(
    start: Voxel,
    goal: Voxel,
    allowed: impl Fn(Voxel) -> bool,
) -> Option<Vec<Voxel>> {
    let mut came: HashMap<Voxel, Voxel> = HashMap::new();
    let mut queue = VecDeque::from([start]);
    came.insert(start, start);
    while let Some(v) = queue.pop_front() {
        if v == goal {
            break;
        }
        for m in super::engine::MOVES {
            let n = (
                v.0 as i32 + m[0] as i32,
                v.1 as i32 + m[1] as i32,
                v.2 as i32 + m[2] as i32,
            );
            if n.0 < 0 || n.1 < 0 || n.2 < 0 {
                continue;
            }
            let n = (n.0 as u16, n.1 as u16, n.2 as u16);
            if !came.contains_key(&n) && allowed(n) {
                came.insert(n, v);
                queue.push_back(n);
            }
        }
    }
    came.contains_key(&goal).then(|| {
        let mut path = vec![goal];
        let mut v = goal;
        while v != start {
            v = came[&v];
            path.push(v);
        }
        path.reverse();
        path
    })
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
    fn a_way_is_shortened_through_what_is_seen_open_and_keeps_its_last_move() {
        // Learnt as a detour two levels up and over a floor seen open (levels 0
        // and 1): walked low, but still into the goal from above.
        let way = [
            (0, 0, 0),
            (0, 0, 1),
            (0, 0, 2),
            (1, 0, 2),
            (2, 0, 2),
            (3, 0, 2),
            (4, 0, 2),
            (4, 0, 1),
            (4, 0, 0),
        ];
        let open = |v: Voxel| v.0 <= 4 && v.1 == 0 && v.2 <= 1;
        let s = shortcut(&way, (0, 0, 0), open);
        assert!(is_walkable(&s), "{s:?}");
        assert_eq!(s.len(), 7, "two moves saved: {s:?}");
        assert_eq!(s.first(), Some(&(0, 0, 0)));
        assert_eq!(
            &s[s.len() - 2..],
            &[(4, 0, 1), (4, 0, 0)],
            "the last move is the way's"
        );
        // Nothing seen open: the way as it was.
        assert_eq!(shortcut(&way, (0, 0, 0), |_| false), way.to_vec());
        // From elsewhere, joined through what is open.
        let joined = shortcut(&way, (2, 0, 0), open);
        assert_eq!(joined.first(), Some(&(2, 0, 0)));
        assert_eq!(joined.len(), 5, "{joined:?}");
        assert!(is_walkable(&joined));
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
