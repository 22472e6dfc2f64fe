//! A taught plan on `collab/experience`: the class prototype (the map the plan was
//! learned on, one byte a cell) followed by the plan — part, phase, and its path —
//! and by what the class's experience holds beside its ways: how each part went
//! in (turns, side, motion), the order they went in, which needed a holder, and
//! the voxels the top view hides that were found solid or free. A frame with no
//! path (phase 0, no steps) carries the knowledge alone: what a robot finds while
//! it searches goes out before it has a whole way to teach. Phase 3 with no steps
//! says the voxels were found on the prototype map itself, a map its class's
//! structure does not lay over (turned, say): they hold for that map only.
//! Class numbers are private to each network, so the receiver recognizes the
//! prototype with its own and files the plan under its own class.

use crate::learning::experience::{Knowledge, Phase};
use crate::robot::belief::Voxel;
use cell_shared::frames::{
    Approach, ExperienceHeader, Header, Motion, Procedure, BROADCAST, MAX_TASKS,
};

/// A plan as taught (an empty path: the class's knowledge alone).
#[derive(Debug, Clone, PartialEq)]
pub struct TaughtPlan {
    pub width: u16,
    pub height: u16,
    pub prototype: Vec<u8>,
    pub part: u8,
    pub phase: Phase,
    pub path: Vec<Voxel>,
    pub successes: u32,
    pub failures: u32,
    /// The class's procedures, order and holders.
    pub knowledge: Knowledge,
    /// The knowledge's voxels were found on `prototype` itself and hold for that
    /// map only, not for its class (no path then).
    pub this_map: bool,
}

/// Why a received plan was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TeachError {
    /// The lengths in the header do not add up to the payload.
    #[error("lengths do not add up: prototype {prototype} + plan {plan} bytes, payload {payload}")]
    Lengths {
        prototype: u32,
        plan: u32,
        payload: usize,
    },
    /// The prototype is not width × height cells of 0 and 1.
    #[error("the prototype is not {0}x{1} cells of 0 and 1")]
    Prototype(u16, u16),
    /// The plan's encoding is broken.
    #[error("the plan is malformed: {0}")]
    Plan(&'static str),
}

/// The most bytes a plan's knowledge takes: a procedure, a place in the order
/// and a holder flag for every part of an episode (the publisher's slice is sized
/// with it).
pub const MAX_KNOWLEDGE_BYTES: usize = 3 + 6 * MAX_TASKS + 2 * (2 + 6 * MAX_TAUGHT_VOXELS);

/// The most voxels of each kind (solid, free) a frame carries; beyond it the
/// first ones in (x, y, z) order go out.
pub const MAX_TAUGHT_VOXELS: usize = 1024;

/// Phase byte of a frame without a path.
const PHASE_NONE: u8 = 0;
const PHASE_FETCH: u8 = 1;
const PHASE_CARRY: u8 = 2;
/// Phase byte of what was found on the prototype map itself.
const PHASE_MAP: u8 = 3;

pub fn encode(plan: &TaughtPlan, header: Header) -> (ExperienceHeader, Vec<u8>) {
    let mut bytes = plan.prototype.clone();
    bytes.push(plan.part);
    bytes.push(match plan.phase {
        _ if plan.this_map => PHASE_MAP,
        _ if plan.path.is_empty() => PHASE_NONE,
        Phase::Fetch => PHASE_FETCH,
        Phase::Carry => PHASE_CARRY,
    });
    bytes.extend_from_slice(&(plan.path.len() as u16).to_le_bytes());
    for &(x, y, z) in &plan.path {
        for v in [x, y, z] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    encode_knowledge(&plan.knowledge, &mut bytes);
    let h = ExperienceHeader {
        header,
        to: BROADCAST,
        width: plan.width,
        height: plan.height,
        prototype_len: plan.prototype.len() as u32,
        plan_len: (bytes.len() - plan.prototype.len()) as u32,
        cost: plan.path.len().saturating_sub(1) as u32,
        successes: plan.successes,
        failures: plan.failures,
        _pad: 0,
    };
    (h, bytes)
}

pub fn decode(h: &ExperienceHeader, payload: &[u8]) -> Result<TaughtPlan, TeachError> {
    let lengths = TeachError::Lengths {
        prototype: h.prototype_len,
        plan: h.plan_len,
        payload: payload.len(),
    };
    let (p, n) = (h.prototype_len as usize, h.plan_len as usize);
    if p.checked_add(n) != Some(payload.len()) {
        return Err(lengths);
    }
    if p != h.width as usize * h.height as usize || payload[..p].iter().any(|&c| c > 1) {
        return Err(TeachError::Prototype(h.width, h.height));
    }
    let plan = &payload[p..];
    if plan.len() < 4 {
        return Err(TeachError::Plan("shorter than its head"));
    }
    let phase = match plan[1] {
        PHASE_NONE | PHASE_MAP | PHASE_FETCH => Phase::Fetch,
        PHASE_CARRY => Phase::Carry,
        _ => return Err(TeachError::Plan("unknown phase")),
    };
    let steps = u16::from_le_bytes([plan[2], plan[3]]) as usize;
    let path_end = 4 + 6 * steps;
    let steps_fit = match plan[1] {
        PHASE_NONE | PHASE_MAP => steps == 0,
        _ => steps >= 2,
    };
    if plan.len() < path_end || !steps_fit {
        return Err(TeachError::Plan("the path length does not match"));
    }
    let knowledge = decode_knowledge(&plan[path_end..], h.width, h.height)?;
    let word = |i: usize| u16::from_le_bytes([plan[i], plan[i + 1]]);
    let path: Vec<Voxel> = (0..steps)
        .map(|k| {
            let at = 4 + 6 * k;
            (word(at), word(at + 2), word(at + 4))
        })
        .collect();
    if path.iter().any(|v| v.0 >= h.width || v.1 >= h.height) {
        return Err(TeachError::Plan("a step lies outside the map"));
    }
    Ok(TaughtPlan {
        width: h.width,
        height: h.height,
        prototype: payload[..p].to_vec(),
        part: plan[0],
        phase,
        path,
        successes: h.successes,
        failures: h.failures,
        knowledge,
        this_map: plan[1] == PHASE_MAP,
    })
}

/// Procedures (count, then part, turns, side, motion each), the order (count,
/// parts), holders (count, parts).
fn encode_knowledge(k: &Knowledge, bytes: &mut Vec<u8>) {
    let procedures: Vec<_> = k.procedures.iter().take(MAX_TASKS).collect();
    bytes.push(procedures.len() as u8);
    for (&part, p) in procedures {
        bytes.extend_from_slice(&[part, p.turns, p.approach as u8, p.motion as u8]);
    }
    for parts in [k.order.clone(), k.holders.iter().copied().collect()] {
        let parts = &parts[..parts.len().min(MAX_TASKS)];
        bytes.push(parts.len() as u8);
        bytes.extend_from_slice(parts);
    }
    for voxels in [&k.hidden.solid, &k.hidden.free] {
        let n = voxels.len().min(MAX_TAUGHT_VOXELS);
        bytes.extend_from_slice(&(n as u16).to_le_bytes());
        for &(x, y, z) in voxels.iter().take(n) {
            for v in [x, y, z] {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
}

fn decode_knowledge(mut b: &[u8], width: u16, height: u16) -> Result<Knowledge, TeachError> {
    let short = TeachError::Plan("the knowledge is cut short");
    let mut take = |n: usize| -> Result<&[u8], TeachError> {
        if b.len() < n {
            return Err(short.clone());
        }
        let (head, rest) = b.split_at(n);
        b = rest;
        Ok(head)
    };
    let mut k = Knowledge::default();
    let n = take(1)?[0] as usize;
    for _ in 0..n {
        let e = take(4)?;
        let (Some(approach), Some(motion)) = (Approach::from_code(e[2]), Motion::from_code(e[3]))
        else {
            return Err(TeachError::Plan("an unknown side or motion"));
        };
        if e[1] > 3 {
            return Err(TeachError::Plan("more than three quarter turns"));
        }
        let p = Procedure {
            turns: e[1],
            approach,
            motion,
        };
        k.procedures.insert(e[0], p);
    }
    let n = take(1)?[0] as usize;
    k.order = take(n)?.to_vec();
    let n = take(1)?[0] as usize;
    k.holders = take(n)?.iter().copied().collect();
    for solid in [true, false] {
        let n = take(2)?;
        let n = u16::from_le_bytes([n[0], n[1]]) as usize;
        let e = take(6 * n)?;
        for v in e.chunks_exact(6) {
            let word = |i: usize| u16::from_le_bytes([v[i], v[i + 1]]);
            let voxel = (word(0), word(2), word(4));
            if voxel.0 >= width || voxel.1 >= height {
                return Err(TeachError::Plan("a voxel lies outside the map"));
            }
            match solid {
                true => k.hidden.solid.insert(voxel),
                false => k.hidden.free.insert(voxel),
            };
        }
    }
    if !b.is_empty() {
        return Err(TeachError::Plan("bytes after the knowledge"));
    }
    Ok(k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::experience::Hidden;

    fn plan() -> TaughtPlan {
        TaughtPlan {
            width: 4,
            height: 2,
            prototype: vec![0, 1, 0, 0, 1, 1, 0, 0],
            part: 2,
            phase: Phase::Carry,
            path: vec![(0, 0, 3), (1, 0, 3), (1, 1, 3)],
            successes: 3,
            failures: 1,
            knowledge: Knowledge {
                procedures: [(
                    2,
                    Procedure {
                        turns: 1,
                        approach: Approach::West,
                        motion: Motion::Press,
                    },
                )]
                .into(),
                order: vec![1, 2, 0],
                holders: [0].into(),
                hidden: Hidden {
                    solid: [(1, 1, 2), (3, 0, 0)].into(),
                    free: [(1, 0, 0)].into(),
                },
            },
            this_map: false,
        }
    }

    #[test]
    fn the_fullest_plan_fits_the_publishers_slice() {
        let all = |n: usize| (0..n as u8).collect::<Vec<u8>>();
        let mut p = plan();
        p.path = vec![(0, 0, 0); crate::brain::MAX_TAUGHT_STEPS];
        p.knowledge.procedures = all(MAX_TASKS + 3)
            .into_iter()
            .map(|k| (k, p.knowledge.procedures[&2]))
            .collect();
        p.knowledge.order = all(MAX_TASKS + 3);
        p.knowledge.holders = all(MAX_TASKS + 3).into_iter().collect();
        let voxels = |z: u16| (0..MAX_TAUGHT_VOXELS as u16 + 9).map(move |i| (0, 0, i + z));
        p.knowledge.hidden.solid = voxels(0).collect();
        p.knowledge.hidden.free = voxels(20_000).collect();
        let (_, bytes) = encode(&p, Header::default());
        let most = p.prototype.len() + 4 + 6 * crate::brain::MAX_TAUGHT_STEPS + MAX_KNOWLEDGE_BYTES;
        assert!(bytes.len() <= most, "{} > {most}", bytes.len());
    }

    #[test]
    fn a_plan_round_trips() {
        let (h, bytes) = encode(&plan(), Header::new(1, 0, 0, 0));
        assert_eq!(h.cost, 2);
        assert_eq!(decode(&h, &bytes), Ok(plan()));
    }

    #[test]
    fn knowledge_alone_round_trips_and_a_pathless_plan_does_not_pass_for_one() {
        let mut alone = plan();
        alone.path.clear();
        alone.phase = Phase::Fetch;
        let (h, bytes) = encode(&alone, Header::new(1, 0, 0, 0));
        assert_eq!(bytes[9], PHASE_NONE);
        assert_eq!(decode(&h, &bytes), Ok(alone.clone()));
        alone.this_map = true;
        let (h, bytes) = encode(&alone, Header::new(1, 0, 0, 0));
        assert_eq!(bytes[9], PHASE_MAP);
        assert_eq!(decode(&h, &bytes), Ok(alone));
        let mut bad = bytes.clone();
        bad[9] = PHASE_CARRY;
        assert_eq!(
            decode(&h, &bad),
            Err(TeachError::Plan("the path length does not match"))
        );
    }

    #[test]
    fn no_received_plan_makes_the_decoder_panic() {
        let mut rng = cell_shared::rng::SplitMix64::new(8);
        let (h, bytes) = encode(&plan(), Header::new(1, 0, 0, 0));
        for _ in 0..2000 {
            let mut hh = h;
            hh.prototype_len = rng.next_u64() as u32 % 16;
            hh.plan_len = rng.next_u64() as u32 % 64;
            hh.width = rng.below(6) as u16;
            hh.height = rng.below(6) as u16;
            let _ = decode(&hh, &rng.mutate(&bytes));
            let _ = decode(&h, &rng.mutate(&bytes));
        }
    }

    #[test]
    fn broken_plans_are_refused_not_trusted() {
        let (h, bytes) = encode(&plan(), Header::new(1, 0, 0, 0));
        assert!(matches!(
            decode(&h, &bytes[..bytes.len() - 1]),
            Err(TeachError::Lengths { .. })
        ));
        let mut bad = bytes.clone();
        bad[0] = 7;
        assert_eq!(decode(&h, &bad), Err(TeachError::Prototype(4, 2)));
        let mut bad = bytes.clone();
        bad[9] = 9;
        assert_eq!(decode(&h, &bad), Err(TeachError::Plan("unknown phase")));
        let mut bad = bytes.clone();
        let x = 8 + 4;
        bad[x] = 40;
        assert_eq!(
            decode(&h, &bad),
            Err(TeachError::Plan("a step lies outside the map"))
        );
        let mut short = h;
        short.width = 0;
        assert!(decode(&short, &bytes).is_err());
        // The knowledge: part, turns, side, motion follow the count and the path.
        let at = 8 + 4 + 6 * 3 + 1;
        let mut bad = bytes.clone();
        bad[at + 1] = 4;
        assert_eq!(
            decode(&h, &bad),
            Err(TeachError::Plan("more than three quarter turns"))
        );
        let mut bad = bytes.clone();
        bad[at + 3] = 9;
        assert_eq!(
            decode(&h, &bad),
            Err(TeachError::Plan("an unknown side or motion"))
        );
        // The voxels close the knowledge: solid (count, x y z each), then free.
        let free_x = bytes.len() - 6;
        let mut bad = bytes.clone();
        bad[free_x] = 4;
        assert_eq!(
            decode(&h, &bad),
            Err(TeachError::Plan("a voxel lies outside the map"))
        );
        let mut long = bytes.clone();
        long.push(0);
        let mut hh = h;
        hh.plan_len += 1;
        assert_eq!(
            decode(&hh, &long),
            Err(TeachError::Plan("bytes after the knowledge"))
        );
    }
}
