//! The AFS network (spec phases 1–3): cluster-centre seeking, training, working
//! mode and a read-only classify. Weights are kept flat, one row of n·m f64 per
//! output neuron, with each row's norm |W_k| beside it, so that a presentation
//! scans every class once (see `similarity`).

use super::shadow::{shadow, BinaryMap};
use super::similarity::{min_sum, sum, t_from};
use cell_shared::config::{AfsParams, ParamError};

/// Values within this of each other are tied (spec: Ties); the lowest index wins.
pub const TIE: f64 = 1e-9;

/// What went wrong with the network's input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AfsError {
    /// A parameter is out of range.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// A map of another size than the network's.
    #[error("map {name} is {got_n}x{got_m}, the network's maps are {n}x{m}")]
    SizeMismatch {
        name: String,
        n: usize,
        m: usize,
        got_n: usize,
        got_m: usize,
    },
    /// Training needs at least one map.
    #[error("no maps to train on")]
    NoMaps,
    /// A side outside 1..=1024.
    #[error("map size {n}x{m} is outside 1..=1024")]
    BadSize { n: usize, m: usize },
}

/// The outcome of one presentation (spec phase 2, steps 1–4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Presentation {
    pub class: usize,
    /// T of the winner; for a new class, the best existing similarity (0 if none).
    pub t: f64,
    pub new: bool,
}

/// A read-only classification (spec phase 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Classification {
    /// The best class when its T exceeds rho, else `None` (unknown).
    pub class: Option<usize>,
    /// The best class whatever its T (`None` for an empty network).
    pub best: Option<usize>,
    /// Its similarity (0 for an empty network).
    pub t: f64,
}

/// Index of the largest value, ties (within [`TIE`] of the largest) to the lowest.
pub fn pick_max(values: &[f64]) -> Option<usize> {
    let top = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    values.iter().position(|&v| v >= top - TIE)
}

/// Index of the least value, ties (within [`TIE`] of the least) to the lowest.
pub fn pick_min(values: &[f64]) -> Option<usize> {
    let low = values.iter().copied().fold(f64::INFINITY, f64::min);
    values.iter().position(|&v| v <= low + TIE)
}

#[derive(Debug, Clone, PartialEq)]
pub struct AfsNetwork {
    pub params: AfsParams,
    pub n: usize,
    pub m: usize,
    /// Row k: W_k, n·m values.
    weights: Vec<f64>,
    /// |W_k|.
    norms: Vec<f64>,
    /// How many presentations each class took (created or won).
    pub fired: Vec<u64>,
}

impl AfsNetwork {
    /// An empty network for n × m maps.
    pub fn new(params: AfsParams, n: usize, m: usize) -> Result<Self, AfsError> {
        if n == 0 || m == 0 || n > 1024 || m > 1024 {
            return Err(AfsError::BadSize { n, m });
        }
        params.validate(Some((n, m)))?;
        Ok(Self {
            params,
            n,
            m,
            weights: Vec::new(),
            norms: Vec::new(),
            fired: Vec::new(),
        })
    }

    /// A network from stored parts (the model file); the norms are recomputed.
    pub(super) fn from_parts(
        params: AfsParams,
        n: usize,
        m: usize,
        weights: Vec<f64>,
        fired: Vec<u64>,
    ) -> Result<Self, AfsError> {
        let mut net = Self::new(params, n, m)?;
        let cells = n * m;
        net.norms = weights.chunks_exact(cells).map(sum).collect();
        net.weights = weights;
        net.fired = fired;
        Ok(net)
    }

    pub fn classes(&self) -> usize {
        self.norms.len()
    }

    /// W_k.
    pub fn weights(&self, k: usize) -> &[f64] {
        let c = self.n * self.m;
        &self.weights[k * c..(k + 1) * c]
    }

    /// Every W_k, one row after the other.
    pub fn all_weights(&self) -> &[f64] {
        &self.weights
    }

    /// Checks a map's size against the network's.
    pub fn check(&self, name: &str, x: &BinaryMap) -> Result<(), AfsError> {
        if (x.n, x.m) != (self.n, self.m) {
            return Err(AfsError::SizeMismatch {
                name: name.to_string(),
                n: self.n,
                m: self.m,
                got_n: x.n,
                got_m: x.m,
            });
        }
        Ok(())
    }

    /// X* with this network's alpha and l_max.
    pub fn shadow(&self, x: &BinaryMap) -> Vec<f64> {
        shadow(x, self.params.alpha, self.params.l_max)
    }

    /// T_k of a shadowed map against every class.
    pub fn similarities(&self, xs: &[f64]) -> Vec<f64> {
        let norm_x = sum(xs);
        let c = self.n * self.m;
        self.weights
            .chunks_exact(c)
            .zip(&self.norms)
            .map(|(w, &nw)| t_from(min_sum(xs, w), norm_x, nw))
            .collect()
    }

    /// The best class of a shadowed map and its T.
    pub fn best(&self, xs: &[f64]) -> Option<(usize, f64)> {
        let t = self.similarities(xs);
        pick_max(&t).map(|k| (k, t[k]))
    }

    /// One working-mode presentation of a shadowed map (steps 2–4).
    pub fn present_shadowed(&mut self, xs: &[f64]) -> Presentation {
        let best = self.best(xs);
        let presentation = match best {
            Some((k, t)) if t > self.params.rho => {
                let beta = self.params.beta;
                let c = self.n * self.m;
                let w = &mut self.weights[k * c..(k + 1) * c];
                for (wi, &xi) in w.iter_mut().zip(xs) {
                    *wi -= beta * (*wi - xi);
                }
                self.norms[k] = sum(w);
                Presentation {
                    class: k,
                    t,
                    new: false,
                }
            }
            other => {
                self.weights.extend_from_slice(xs);
                self.norms.push(sum(xs));
                self.fired.push(0);
                Presentation {
                    class: self.norms.len() - 1,
                    t: other.map_or(0.0, |(_, t)| t),
                    new: true,
                }
            }
        };
        self.fired[presentation.class] += 1;
        presentation
    }

    /// One working-mode presentation (spec phase 3; the network learns).
    pub fn present(&mut self, name: &str, x: &BinaryMap) -> Result<Presentation, AfsError> {
        self.check(name, x)?;
        let xs = self.shadow(x);
        Ok(self.present_shadowed(&xs))
    }

    /// A read-only classification of a shadowed map.
    pub fn classify_shadowed(&self, xs: &[f64]) -> Classification {
        match self.best(xs) {
            Some((k, t)) => Classification {
                class: (t > self.params.rho).then_some(k),
                best: Some(k),
                t,
            },
            None => Classification {
                class: None,
                best: None,
                t: 0.0,
            },
        }
    }

    /// A read-only classification: no update, no new neuron.
    pub fn classify(&self, name: &str, x: &BinaryMap) -> Result<Classification, AfsError> {
        self.check(name, x)?;
        Ok(self.classify_shadowed(&self.shadow(x)))
    }
}

/// Phase 1: the indices of the cluster centres, in the order chosen.
pub fn seek_centres(maps: &[BinaryMap], shadows: &[Vec<f64>], c_max: usize) -> Vec<usize> {
    if maps.is_empty() || c_max == 0 {
        return Vec::new();
    }
    let densities: Vec<usize> = maps.iter().map(BinaryMap::density).collect();
    let low = *densities.iter().min().unwrap_or(&0);
    let first = densities.iter().position(|&d| d == low).unwrap_or(0);
    let mut centres = vec![first];
    let norms: Vec<f64> = shadows.iter().map(|s| sum(s)).collect();
    // acc[p] = Σ over chosen centres of Σ_ij X*_p · X*_c.
    let mut acc = vec![0.0f64; maps.len()];
    let dot = |a: &[f64], b: &[f64]| -> f64 { a.iter().zip(b).map(|(x, y)| x * y).sum() };
    while centres.len() < c_max {
        let newest = *centres.last().unwrap_or(&first);
        for (p, a) in acc.iter_mut().enumerate() {
            *a += dot(&shadows[p], &shadows[newest]);
        }
        let c = centres.len() as f64;
        let candidates: Vec<usize> = (0..maps.len())
            .filter(|&p| {
                !centres.contains(&p) && centres.iter().all(|&k| maps[k].cells != maps[p].cells)
            })
            .collect();
        if candidates.is_empty() {
            break;
        }
        let s: Vec<f64> = candidates
            .iter()
            .map(|&p| {
                if norms[p] == 0.0 {
                    0.0
                } else {
                    acc[p] / (c * norms[p])
                }
            })
            .collect();
        let Some(pick) = pick_min(&s) else { break };
        centres.push(candidates[pick]);
    }
    centres
}

/// The result of phases 1 and 2.
#[derive(Debug, Clone)]
pub struct Training {
    pub centres: Vec<usize>,
    /// One per training map, its presentation in the second pass, in order.
    pub assignments: Vec<Presentation>,
    pub network: AfsNetwork,
}

/// Phases 1 and 2: seek centres, present them, then every map in order.
pub fn train(params: AfsParams, maps: &[(String, BinaryMap)]) -> Result<Training, AfsError> {
    let Some((_, first)) = maps.first() else {
        return Err(AfsError::NoMaps);
    };
    let mut network = AfsNetwork::new(params, first.n, first.m)?;
    for (name, x) in maps {
        network.check(name, x)?;
    }
    let shadows: Vec<Vec<f64>> = maps.iter().map(|(_, x)| network.shadow(x)).collect();
    let binaries: Vec<BinaryMap> = maps.iter().map(|(_, x)| x.clone()).collect();
    let centres = seek_centres(&binaries, &shadows, params.c_max as usize);
    for &c in &centres {
        network.present_shadowed(&shadows[c]);
    }
    let assignments = shadows
        .iter()
        .map(|s| network.present_shadowed(s))
        .collect();
    Ok(Training {
        centres,
        assignments,
        network,
    })
}

#[cfg(test)]
mod tests;
