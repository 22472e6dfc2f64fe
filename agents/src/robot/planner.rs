//! Shortest paths on the robot's belief (Dijkstra over voxels; the grid is small).

use super::belief::{Belief, Voxel};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The six unit moves.
pub const MOVES: [[i8; 3]; 6] = [
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
];

/// Steps from `from` to `to` on `belief`, avoiding `blocked` voxels (other
/// grippers, the fixture's body). `to` is taken as free. `None` if no path is
/// believed to exist.
pub fn plan(belief: &Belief, from: Voxel, to: Voxel, blocked: &[Voxel]) -> Option<Vec<[i8; 3]>> {
    let inside = |v: Voxel| belief.in_grid(v.0 as i32, v.1 as i32, v.2 as i32);
    if !inside(from) || !inside(to) {
        return None;
    }
    let (w, h, zl) = (
        belief.width as usize,
        belief.height as usize,
        belief.z_levels as usize,
    );
    let index = |(x, y, z): Voxel| (z as usize * h + y as usize) * w + x as usize;
    let n = w * h * zl;
    let mut dist = vec![u32::MAX; n];
    let mut came: Vec<u8> = vec![u8::MAX; n];
    let mut heap = BinaryHeap::new();
    dist[index(from)] = 0;
    heap.push(Reverse((0u32, from)));
    while let Some(Reverse((d, v))) = heap.pop() {
        if v == to {
            break;
        }
        if d > dist[index(v)] {
            continue;
        }
        for (m, step) in MOVES.iter().enumerate() {
            let (nx, ny, nz) = (
                v.0 as i32 + step[0] as i32,
                v.1 as i32 + step[1] as i32,
                v.2 as i32 + step[2] as i32,
            );
            if !belief.in_grid(nx, ny, nz) {
                continue;
            }
            let next = (nx as u16, ny as u16, nz as u16);
            if next != to && blocked.contains(&next) {
                continue;
            }
            let cost = if next == to {
                Some(1)
            } else {
                belief.cost(next)
            };
            let Some(c) = cost else { continue };
            let nd = d + c;
            let i = index(next);
            if nd < dist[i] {
                dist[i] = nd;
                came[i] = m as u8;
                heap.push(Reverse((nd, next)));
            }
        }
    }
    if dist[index(to)] == u32::MAX {
        return None;
    }
    let mut steps = Vec::new();
    let mut v = to;
    while v != from {
        let step = MOVES[came[index(v)] as usize];
        steps.push(step);
        v = (
            (v.0 as i32 - step[0] as i32) as u16,
            (v.1 as i32 - step[1] as i32) as u16,
            (v.2 as i32 - step[2] as i32) as u16,
        );
    }
    steps.reverse();
    Some(steps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goes_straight_in_open_space_and_around_what_it_knows() {
        let map = vec![0u8; 64];
        let mut b = Belief::new(8, 8, 2, &map);
        let p = plan(&b, (0, 0, 0), (3, 0, 0), &[]).expect("path");
        assert_eq!(p.len(), 3);
        for z in 0..2 {
            b.bumped((1, 0, z));
        }
        let p = plan(&b, (0, 0, 0), (3, 0, 0), &[]).expect("path");
        assert_eq!(p.len(), 5, "around the known column");
        let blocked = [(0, 1, 0), (0, 0, 1)];
        assert!(plan(&b, (0, 0, 0), (3, 0, 0), &blocked).is_none());
        assert!(
            plan(&b, (0, 0, 0), (30, 0, 0), &[]).is_none(),
            "outside the grid"
        );
        assert!(
            plan(&b, (0, 0, 9), (3, 0, 0), &[]).is_none(),
            "outside the grid"
        );
    }
}
