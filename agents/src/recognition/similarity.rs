//! Fuzzy similarity (spec eq. 7–9): |A ∧ B| = Σ min, |A ∨ B| = Σ max,
//! T = |A ∧ B| / |A ∨ B| (1 when |A ∨ B| = 0). Sums in f64.
//!
//! The classifier needs only one pass per class: |A ∨ B| = |A| + |B| − |A ∧ B|
//! (min + max = a + b), with |B| kept beside the weights. The pass keeps eight
//! partial sums so the compiler can vectorize it; the order of additions differs
//! from a plain left-to-right sum only in the last bits (the spec's ties absorb it).

/// min for values that are never NaN (shadows and weights are in [0, 1]): the
/// plain comparison compiles to one `minpd`, where `f64::min` adds NaN handling.
#[inline(always)]
fn min(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// Σ min(a, b) in eight lanes.
pub fn min_sum(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let mut lanes = [0.0f64; 8];
    let (ca, ra) = a.split_at(a.len() - a.len() % 8);
    let (cb, rb) = b.split_at(ca.len());
    for (x, y) in ca.chunks_exact(8).zip(cb.chunks_exact(8)) {
        for k in 0..8 {
            lanes[k] += min(x[k], y[k]);
        }
    }
    let mut total = lanes.iter().sum::<f64>();
    for (x, y) in ra.iter().zip(rb) {
        total += min(*x, *y);
    }
    total
}

/// Σ a in eight lanes.
pub fn sum(a: &[f64]) -> f64 {
    let mut lanes = [0.0f64; 8];
    let (c, r) = a.split_at(a.len() - a.len() % 8);
    for x in c.chunks_exact(8) {
        for k in 0..8 {
            lanes[k] += x[k];
        }
    }
    // The same order of additions as `min_sum`, so that T(A, A) is exactly 1.
    let mut total = lanes.iter().sum::<f64>();
    for x in r {
        total += x;
    }
    total
}

/// T from |A ∧ B| and the two norms.
pub fn t_from(and: f64, norm_a: f64, norm_b: f64) -> f64 {
    let or = norm_a + norm_b - and;
    if or <= 0.0 {
        1.0
    } else {
        (and / or).clamp(0.0, 1.0)
    }
}

/// T(A, B) from scratch.
pub fn similarity(a: &[f64], b: &[f64]) -> f64 {
    t_from(min_sum(a, b), sum(a), sum(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_worked() {
        let a = [1.0, 0.5, 0.0];
        let b = [0.5, 0.5, 0.25];
        // ∧ = 0.5 + 0.5 + 0 = 1; ∨ = 1 + 0.5 + 0.25 = 1.75.
        assert!((similarity(&a, &b) - 1.0 / 1.75).abs() < 1e-15);
        assert_eq!(
            similarity(&[0.0; 3], &[0.0; 3]),
            1.0,
            "T = 1 when |A ∨ B| = 0"
        );
        assert_eq!(similarity(&[0.0, 0.0], &[0.0, 1.0]), 0.0);
    }

    #[test]
    fn lanes_agree_with_a_plain_sum() {
        let mut rng = cell_shared::rng::SplitMix64::new(9);
        for len in [0, 1, 7, 8, 9, 63, 64, 100] {
            let a: Vec<f64> = (0..len).map(|_| rng.unit()).collect();
            let b: Vec<f64> = (0..len).map(|_| rng.unit()).collect();
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| x.min(*y)).sum();
            assert!((min_sum(&a, &b) - plain).abs() < 1e-12);
            let or: f64 = a.iter().zip(&b).map(|(x, y)| x.max(*y)).sum();
            if or > 0.0 {
                assert!((similarity(&a, &b) - plain / or).abs() < 1e-12);
            }
        }
    }
}
