//! The trial-and-error engine: real-time value learning in a deterministic world
//! (learning real-time A*, i.e. reinforcement learning with the action-penalty
//! representation: every action costs 1, a fault makes the move it tried known to
//! fail, the goal ends the trial). The value of a voxel starts at an optimistic
//! guess, its distance to the goal (the strategic prior: head for it, over what
//! might be low), and is raised from experience as the robot learns where that
//! guess was wrong. The robot takes the move of least cost plus value; a small
//! share of moves is random (exploration).
//!
//! Before each move the engine looks ahead a bounded number of voxels (A* on what
//! it believes) and raises the values of the voxels it looked at to what the
//! frontier says (local-search-space LRTA*): one move then carries what many
//! single-step updates would have learnt, so a basin of the optimistic guess (a
//! pocket walled by obstacles of unknown height) is left in a few moves, not in
//! a sweep of the whole basin.

use crate::robot::belief::{Belief, Voxel};
use cell_shared::rng::SplitMix64;
use rustc_hash::FxHashMap as HashMap;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Voxels expanded by the lookahead before each move.
pub const LOOKAHEAD: usize = 96;

/// The six unit moves.
pub const MOVES: [[i8; 3]; 6] = [
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
];

/// Value of a voxel the lookahead found no way out of.
const DEAD_END: u32 = 1_000_000;

/// A voxel in the frame the values are kept in (a class prototype's: the map's
/// voxel less the map's shift onto it).
type Key = (i32, i32, u16);

/// Learned values, per goal, kept in one frame: the values a robot learned on one
/// map of a class serve on the next (shifted onto it), goal by goal.
#[derive(Debug, Clone, Default)]
pub struct Engine {
    goal: Option<Voxel>,
    /// The current map's shift onto the frame the values are kept in.
    frame: (i32, i32),
    values: HashMap<Key, HashMap<Key, u32>>,
    /// The lookahead's working memory, kept between steps (not what is learnt).
    scratch: Scratch,
}

/// Per-voxel marks of one lookahead over the belief's grid: a mark counts only
/// when it carries the current round's stamp, so a round starts without
/// clearing anything.
#[derive(Debug, Clone, Default)]
struct Scratch {
    round: u32,
    dims: (usize, usize, usize),
    /// Round, cost from the start (A*), marks and cost to the frontier.
    g: Vec<(u32, u32)>,
    closed_in: Vec<u32>,
    h: Vec<(u32, u32)>,
    /// Voxels given a cost this round, in order, and those expanded.
    seen: Vec<Voxel>,
    closed: Vec<Voxel>,
    /// Round and value of each voxel looked up this round: values do not change
    /// during a lookahead, and a lookup is a hash of the voxel.
    value: Vec<(u32, u32)>,
    /// The two queues' storage, and the values raised, kept for their capacity.
    queue: Vec<Reverse<u128>>,
    raised: Vec<(Voxel, u32)>,
}

/// A queue entry: cost and voxel packed into one number that orders as the
/// tuple `(cost, x, y, z)` does (one comparison where a tuple takes four).
fn entry(cost: u32, (x, y, z): Voxel) -> Reverse<u128> {
    Reverse((cost as u128) << 48 | (x as u128) << 32 | (y as u128) << 16 | z as u128)
}

fn unpack(Reverse(e): Reverse<u128>) -> (u32, Voxel) {
    let v = ((e >> 32) as u16, (e >> 16) as u16, e as u16);
    ((e >> 48) as u32, v)
}

impl Scratch {
    fn begin(&mut self, belief: &Belief) {
        let dims = (
            belief.width as usize,
            belief.height as usize,
            belief.z_levels as usize,
        );
        let n = dims.0 * dims.1 * dims.2;
        if dims != self.dims || self.g.len() != n || self.round == u32::MAX {
            self.dims = dims;
            self.g = vec![(0, 0); n];
            self.closed_in = vec![0; n];
            self.h = vec![(0, 0); n];
            self.value = vec![(0, 0); n];
            self.round = 0;
        }
        self.round += 1;
        self.seen.clear();
        self.closed.clear();
    }

    fn index(&self, (x, y, z): Voxel) -> usize {
        (z as usize * self.dims.1 + y as usize) * self.dims.0 + x as usize
    }

    fn g(&self, v: Voxel) -> Option<u32> {
        let (r, g) = self.g[self.index(v)];
        (r == self.round).then_some(g)
    }

    fn set_g(&mut self, v: Voxel, g: u32) {
        let i = self.index(v);
        if self.g[i].0 != self.round {
            self.seen.push(v);
        }
        self.g[i] = (self.round, g);
    }

    fn is_closed(&self, v: Voxel) -> bool {
        self.closed_in[self.index(v)] == self.round
    }

    fn close(&mut self, v: Voxel) {
        let i = self.index(v);
        self.closed_in[i] = self.round;
        self.closed.push(v);
    }

    fn h(&self, v: Voxel) -> Option<u32> {
        let (r, h) = self.h[self.index(v)];
        (r == self.round).then_some(h)
    }

    fn set_h(&mut self, v: Voxel, h: u32) {
        let i = self.index(v);
        self.h[i] = (self.round, h);
    }

    /// The value of `v`, looked up by `lookup` once a round.
    fn value(&mut self, v: Voxel, lookup: impl Fn(Voxel) -> u32) -> u32 {
        let i = self.index(v);
        match self.value[i] {
            (r, value) if r == self.round => value,
            _ => {
                let value = lookup(v);
                self.value[i] = (self.round, value);
                value
            }
        }
    }

    /// An empty queue on the kept storage.
    fn queue(&mut self) -> BinaryHeap<Reverse<u128>> {
        let mut q = std::mem::take(&mut self.queue);
        q.clear();
        BinaryHeap::from(q)
    }
}

fn distance(a: Voxel, b: Voxel) -> u32 {
    a.0.abs_diff(b.0) as u32 + a.1.abs_diff(b.1) as u32 + a.2.abs_diff(b.2) as u32
}

/// The voxels one move from `v` inside the belief's grid.
fn neighbours(belief: &Belief, v: Voxel) -> impl Iterator<Item = Voxel> + '_ {
    MOVES.iter().filter_map(move |m| {
        let (x, y, z) = (
            v.0 as i32 + m[0] as i32,
            v.1 as i32 + m[1] as i32,
            v.2 as i32 + m[2] as i32,
        );
        belief
            .in_grid(x, y, z)
            .then_some((x as u16, y as u16, z as u16))
    })
}

impl Engine {
    /// Values are kept in a frame this map is shifted by `frame` from.
    pub fn set_frame(&mut self, frame: (i32, i32)) {
        self.frame = frame;
        self.goal = None;
    }

    fn key(&self, (x, y, z): Voxel) -> Key {
        (x as i32 - self.frame.0, y as i32 - self.frame.1, z)
    }

    fn table(&self) -> Option<&HashMap<Key, u32>> {
        self.values.get(&self.key(self.goal?))
    }

    fn set(&mut self, v: Voxel, value: u32) {
        let (Some(goal), k) = (self.goal, self.key(v)) else {
            return;
        };
        let g = self.key(goal);
        self.values.entry(g).or_default().insert(k, value);
    }

    /// The cost of entering `n`, `None` if it is believed solid or blocked.
    fn enter(belief: &Belief, n: Voxel, goal: Voxel, blocked: &[Voxel]) -> Option<u32> {
        if n == goal {
            Some(1)
        } else if blocked.contains(&n) {
            None
        } else {
            belief.cost(n)
        }
    }

    /// A* from `here` for up to [`LOOKAHEAD`] expansions, then the values of the
    /// expanded voxels are raised to their cost to the frontier plus the
    /// frontier's value (Dijkstra backwards from the frontier).
    fn look_ahead(&mut self, belief: &Belief, here: Voxel, goal: Voxel, blocked: &[Voxel]) {
        if !belief.in_grid(here.0 as i32, here.1 as i32, here.2 as i32) {
            // Nothing to expand from (a state that does not fit the map).
            return;
        }
        let mut s = std::mem::take(&mut self.scratch);
        s.begin(belief);
        let table = self.table();
        let lookup = |v: Voxel| self.value_in(table, v, goal);
        s.set_g(here, 0);
        let mut open = s.queue();
        let start = s.value(here, lookup);
        open.push(entry(start, here));
        while let Some((_, v)) = open.pop().map(unpack) {
            if s.is_closed(v) {
                continue;
            }
            if v == goal || s.closed.len() >= LOOKAHEAD {
                break;
            }
            s.close(v);
            let gs = s.g(v).unwrap_or(u32::MAX);
            for n in neighbours(belief, v) {
                let Some(c) = Self::enter(belief, n, goal, blocked) else {
                    continue;
                };
                let ng = gs.saturating_add(c);
                if s.g(n).is_none_or(|old| ng < old) {
                    s.set_g(n, ng);
                    let f = ng.saturating_add(s.value(n, lookup));
                    open.push(entry(f, n));
                }
            }
        }
        // Backwards from the frontier (seen, not expanded) into the expanded voxels.
        for i in 0..s.closed.len() {
            let c = s.closed[i];
            s.set_h(c, u32::MAX);
        }
        let mut queue = open;
        queue.clear();
        for i in 0..s.seen.len() {
            let v = s.seen[i];
            if !s.is_closed(v) {
                let value = s.value(v, lookup);
                queue.push(entry(value, v));
            }
        }
        while let Some((hv, v)) = queue.pop().map(unpack) {
            if s.h(v).is_some_and(|known| hv > known) {
                continue;
            }
            let Some(c) = Self::enter(belief, v, goal, blocked) else {
                continue;
            };
            for p in neighbours(belief, v) {
                if !s.is_closed(p) {
                    continue;
                }
                let through = c.saturating_add(hv);
                if through < s.h(p).unwrap_or(u32::MAX) {
                    s.set_h(p, through);
                    queue.push(entry(through, p));
                }
            }
        }
        s.queue = queue.into_vec();
        // Values only rise; a voxel that reaches no frontier is a dead end.
        let mut raised = std::mem::take(&mut s.raised);
        raised.clear();
        for i in 0..s.closed.len() {
            let c = s.closed[i];
            let h = s.h(c).unwrap_or(u32::MAX).min(DEAD_END);
            raised.push((c, s.value(c, lookup).max(h)));
        }
        for &(c, v) in &raised {
            self.set(c, v);
        }
        s.raised = raised;
        self.scratch = s;
    }

    /// The value of `v` in `table` (the goal's), else the distance to `goal`.
    fn value_in(&self, table: Option<&HashMap<Key, u32>>, v: Voxel, goal: Voxel) -> u32 {
        table
            .and_then(|t| t.get(&self.key(v)))
            .copied()
            .unwrap_or_else(|| distance(v, goal))
    }

    /// The value of `v`: learned, or the optimistic distance to the goal.
    pub fn value(&self, v: Voxel) -> u32 {
        self.value_in(self.table(), v, self.goal.unwrap_or(v))
    }

    /// The next move from `here` towards `goal`, and the value update at `here`.
    /// `blocked` voxels (other grippers) are avoided for now without learning from
    /// them. `None` when every move is known to fail or blocked.
    pub fn step(
        &mut self,
        belief: &Belief,
        here: Voxel,
        goal: Voxel,
        blocked: &[Voxel],
        rng: &mut SplitMix64,
        explore: f64,
    ) -> Option<[i8; 3]> {
        // What was learnt for this goal (in this frame) is kept, for the next time.
        self.goal = Some(goal);
        self.look_ahead(belief, here, goal, blocked);
        let mut options: Vec<([i8; 3], u32)> = Vec::with_capacity(6);
        for m in MOVES {
            let (x, y, z) = (
                here.0 as i32 + m[0] as i32,
                here.1 as i32 + m[1] as i32,
                here.2 as i32 + m[2] as i32,
            );
            if !belief.in_grid(x, y, z) {
                continue;
            }
            let n = (x as u16, y as u16, z as u16);
            if n != goal && blocked.contains(&n) {
                continue;
            }
            let cost = if n == goal { Some(1) } else { belief.cost(n) };
            if let Some(c) = cost {
                options.push((m, c + self.value(n)));
            }
        }
        let best = options.iter().map(|o| o.1).min()?;
        // The value here is at least the best it leads to (values only rise).
        let v = self.value(here).max(best);
        self.set(here, v);
        if explore > 0.0 && rng.chance(explore) {
            return Some(options[rng.below(options.len())].0);
        }
        let ties: Vec<[i8; 3]> = options
            .iter()
            .filter(|o| o.1 == best)
            .map(|o| o.0)
            .collect();
        Some(ties[rng.below(ties.len())])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs trials from `start` to `goal` in a world whose solid voxels are
    /// `solid`, learning from bumps; returns the actions of each trial.
    fn trials(
        width: u16,
        height: u16,
        z: u16,
        solid: &[Voxel],
        start: Voxel,
        goal: Voxel,
        n: usize,
    ) -> Vec<u32> {
        let mut map = vec![0u8; width as usize * height as usize];
        for &(x, y, _) in solid {
            map[y as usize * width as usize + x as usize] = 1;
        }
        let mut belief = Belief::new(width, height, z, &map);
        let mut engine = Engine::default();
        let mut rng = SplitMix64::new(3);
        let mut out = Vec::new();
        for _ in 0..n {
            let mut here = start;
            let mut actions = 0;
            while here != goal && actions < 10_000 {
                let m = engine
                    .step(&belief, here, goal, &[], &mut rng, 0.0)
                    .expect("a move");
                actions += 1;
                let t = (
                    (here.0 as i32 + m[0] as i32) as u16,
                    (here.1 as i32 + m[1] as i32) as u16,
                    (here.2 as i32 + m[2] as i32) as u16,
                );
                if solid.contains(&t) {
                    belief.bumped(t); // punished: that move is known to fail
                } else {
                    here = t;
                    belief.visited(t);
                }
            }
            out.push(actions);
        }
        out
    }

    #[test]
    fn punishment_steers_it_away_from_a_known_collision() {
        // The straight way east is blocked at (1,0,0): after the bump the engine
        // never tries that move again from (0,0,0).
        let mut belief = Belief::new(4, 3, 1, &[0; 12]);
        let mut engine = Engine::default();
        let mut rng = SplitMix64::new(1);
        let goal = (3, 0, 0);
        assert_eq!(
            engine.step(&belief, (0, 0, 0), goal, &[], &mut rng, 0.0),
            Some([1, 0, 0])
        );
        belief.bumped((1, 0, 0));
        for _ in 0..20 {
            let m = engine
                .step(&belief, (0, 0, 0), goal, &[], &mut rng, 0.0)
                .expect("a move");
            assert_ne!(m, [1, 0, 0], "the punished move");
        }
    }

    #[test]
    fn values_of_a_goal_are_kept_in_their_frame_for_a_shifted_map() {
        let belief = Belief::new(8, 8, 1, &[0; 64]);
        let mut engine = Engine::default();
        let mut rng = SplitMix64::new(1);
        engine.step(&belief, (0, 0, 0), (5, 0, 0), &[], &mut rng, 0.0);
        let learnt = engine.value((0, 0, 0));
        engine.step(&belief, (0, 5, 0), (0, 7, 0), &[], &mut rng, 0.0);
        // The same goal on a map shifted by one cell: the value follows the shift.
        engine.set_frame((1, 0));
        engine.step(&belief, (3, 3, 0), (6, 0, 0), &[], &mut rng, 0.0);
        assert_eq!(engine.value((1, 0, 0)), learnt);
    }

    #[test]
    fn open_space_goes_straight_to_the_goal() {
        assert_eq!(trials(8, 8, 2, &[], (0, 0, 0), (5, 3, 1), 1), vec![9]);
    }

    #[test]
    fn converges_to_the_optimum_behind_a_wall_and_stops_bumping() {
        // A wall to the ceiling across x = 3 for y in 0..6 of a 8×8×2 world; the
        // goal is behind it. Optimum from (0,0,0) to (6,0,0): around through y = 6.
        let mut wall = Vec::new();
        for y in 0..6 {
            for z in 0..2 {
                wall.push((3, y, z));
            }
        }
        let t = trials(8, 8, 2, &wall, (0, 0, 0), (6, 0, 0), 40);
        let optimum = 6 + 2 * 6;
        assert!(t[0] > optimum, "the first trial searches: {t:?}");
        assert!(
            t[30..].iter().all(|&a| a == optimum),
            "it converges to the optimum: {t:?}"
        );
    }
}
