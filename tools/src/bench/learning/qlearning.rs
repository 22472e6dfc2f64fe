//! The baseline: tabular Q-learning on the first part of an episode, in the
//! action-penalty representation (every action −1, the goal ends the run, no
//! discount), with values starting at minus the Manhattan distance still to go
//! from where the action leads (to the part, then from it to the insertion
//! point, plus the grasp and the insert), and a collision known like the robot's
//! belief knows it (a voxel hit is not tried again). Epsilon-greedy (0.1), learning rate 0.5, over the robot's
//! own actions: the six moves, grasp, insert with each motion, a quarter turn,
//! release. The state is the gripper's voxel and the part held, and at the
//! insertion point, where the outcome depends on them, the part's turns and the
//! side the gripper came in from.

use cell_agents::learning::engine::MOVES;
use cell_shared::frames::*;
use cell_shared::rng::SplitMix64;
use cell_sim::actuator;
use cell_sim::world::World;
use std::collections::{HashMap, HashSet};

const ACTIONS: usize = 12;
const GRASP: usize = 6;
const RELEASE: usize = 11;
const EPSILON: f64 = 0.1;
const ALPHA: f64 = 0.5;

/// How a run went.
#[derive(Debug, Clone, Copy)]
pub struct Run {
    pub actions: u64,
    pub reached: bool,
}

/// The part that goes in first.
pub fn first_part(world: &World) -> usize {
    world.parts.iter().position(|p| p.order == 0).unwrap_or(0)
}

fn manhattan(a: (u16, u16, u16), b: (u16, u16, u16)) -> f64 {
    (a.0.abs_diff(b.0) as u32 + a.1.abs_diff(b.1) as u32 + a.2.abs_diff(b.2) as u32) as f64
}

/// The voxel move `a` goes into from `here`.
fn into(here: (u16, u16, u16), a: usize) -> (i32, i32, i32) {
    (
        here.0 as i32 + MOVES[a][0] as i32,
        here.1 as i32 + MOVES[a][1] as i32,
        here.2 as i32 + MOVES[a][2] as i32,
    )
}

fn command(id: u32, a: usize) -> ActuatorCmd {
    let h = Header::new(id, 0, 0, 0);
    match a {
        0..=5 => ActuatorCmd::moving(h, id, MOVES[a]),
        6 => ActuatorCmd::new(h, id, CommandKind::Grasp),
        7..=9 => ActuatorCmd::new(h, id, CommandKind::Insert).with_arg((a - 7) as i8),
        10 => ActuatorCmd::new(h, id, CommandKind::Rotate).with_arg(1),
        _ => ActuatorCmd::new(h, id, CommandKind::Release),
    }
}

/// Q-learning until the first part is in, or `cap` actions.
pub fn first_success(mut world: World, cap: u64, seed: u64) -> Run {
    let mut rng = SplitMix64::new(seed).fork(0x0E1E_u64);
    for r in &mut world.robots {
        r.registered = true;
    }
    let target = first_part(&world);
    let insertion = world.insertion_point();
    let id = world.robots[0].id;
    let key = |w: &World| {
        let r = &w.robots[0];
        let (x, y, z) = r.pos;
        let held = r.holding.map_or(0u64, |p| p as u64 + 1);
        // The turns and the side come in from matter only at the insertion point:
        // only there are they in the state (elsewhere a turn would put the learner
        // in a layer of states it knows nothing of).
        let at_point = r.pos == insertion;
        let rot = match at_point {
            true => r.holding.map_or(0u64, |p| w.parts[p].rot as u64),
            false => 0,
        };
        let came = match at_point {
            true => r.came.map_or(6, |a| a as u64 + 1),
            false => 0,
        };
        // Where the part lies is in the state too: once it was put down
        // elsewhere, the way to it is another one.
        let lies = w.parts[target].pos.map_or(0u128, |(x, y, z)| {
            1 | (x as u128) << 1 | (y as u128) << 17 | (z as u128) << 33
        });
        let robot =
            (x as u64) | (y as u64) << 16 | (z as u64) << 32 | held << 40 | rot << 48 | came << 52;
        robot as u128 | lies << 64
    };
    // The distance still to go from voxel `at`, holding `held` (or nothing), the
    // part lying at `lies` (else where it lies): a wrong part put down, to the
    // part, the grasp, to the insertion point, the insert.
    let to_go = |w: &World,
                 at: (u16, u16, u16),
                 held: Option<usize>,
                 lies: Option<(u16, u16, u16)>| {
        match (held, lies.or(w.parts[target].pos)) {
            (Some(p), _) if p == target => manhattan(at, insertion) + 1.0,
            (_, None) => manhattan(at, insertion) + 1.0,
            (other, Some(p)) => {
                other.is_some() as u32 as f64
                    + manhattan(at, p)
                    + 1.0
                    + manhattan(p, insertion)
                    + 1.0
            }
        }
    };
    // Start values: minus one and the distance to go from where each action
    // leads, as the learner would guess it (a move goes one voxel, a grasp on a
    // part takes it, an insert at the point ends it, a release puts it down).
    let start = |w: &World| -> [f64; ACTIONS] {
        let r = &w.robots[0];
        let (pos, held) = (r.pos, r.holding);
        let lying = w
            .parts
            .iter()
            .position(|p| !p.inserted && p.pos == Some(pos));
        std::array::from_fn(|a| {
            let h = match a {
                0..=5 => {
                    let (x, y, z) = into(pos, a);
                    let inside =
                        w.structure.in_bounds(x, y) && z >= 0 && z < w.structure.z_levels as i32;
                    let at = if inside {
                        (x as u16, y as u16, z as u16)
                    } else {
                        pos
                    };
                    to_go(w, at, held, None)
                }
                6 if held.is_none() && lying.is_some() => to_go(w, pos, lying, None),
                7..=9 if held == Some(target) && pos == insertion => 0.0,
                11 if held == Some(target) => to_go(w, pos, None, Some(pos)),
                11 if held.is_some() => to_go(w, pos, None, None),
                _ => to_go(w, pos, held, None),
            };
            -1.0 - h
        })
    };
    let mut q: HashMap<u128, [f64; ACTIONS]> = HashMap::new();
    let mut solid: HashSet<(i32, i32, i32)> = HashSet::new();
    let mut s = key(&world);
    // The actions not known to fail from the gripper's voxel.
    let allowed = |w: &World, solid: &HashSet<(i32, i32, i32)>| -> Vec<usize> {
        let r = &w.robots[0];
        let here = r.pos;
        let other_lies = w
            .parts
            .iter()
            .enumerate()
            .any(|(i, p)| i != target && !p.inserted && p.pos == Some(here));
        (0..ACTIONS)
            .filter(|&a| match a {
                0..=5 => !solid.contains(&into(here, a)),
                GRASP => r.holding.is_some() || !other_lies,
                RELEASE => r.holding != Some(target),
                _ => true,
            })
            .collect()
    };
    for step in 1..=cap {
        let here = world.robots[0].pos;
        let options = allowed(&world, &solid);
        let v0 = start(&world);
        let row = *q.entry(s).or_insert(v0);
        let a = if rng.chance(EPSILON) {
            options[rng.below(options.len())]
        } else {
            let best = options
                .iter()
                .map(|&a| row[a])
                .fold(f64::NEG_INFINITY, f64::max);
            let ties: Vec<usize> = options
                .iter()
                .copied()
                .filter(|&a| row[a] == best)
                .collect();
            ties[rng.below(ties.len())]
        };
        let effect = actuator::apply(&mut world, 0, &command(id, a), false);
        if effect.outcome == Outcome::Collision
            && CollisionWith::from_code(effect.detail) != Some(CollisionWith::Robot)
            && a < MOVES.len()
        {
            solid.insert(into(here, a));
        }
        let done = world.parts[target].inserted;
        let s2 = key(&world);
        let next = if done {
            0.0
        } else {
            let row = q.get(&s2).copied().unwrap_or_else(|| start(&world));
            allowed(&world, &solid)
                .into_iter()
                .map(|a| row[a])
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let e = q.entry(s).or_insert(v0);
        e[a] += ALPHA * (-1.0 + next - e[a]);
        if done {
            return Run {
                actions: step,
                reached: true,
            };
        }
        s = s2;
    }
    Run {
        actions: cap,
        reached: false,
    }
}
