//! Order statistics, one rule for every figure the tools print: the p-th
//! quantile is the linear interpolation between the closest ranks at (n − 1)·p
//! of the sorted values (so the median of an even count is the mean of the
//! middle two). Empty input has none.

/// The `p`-quantile (0..=1) of `values`, `None` when there are none.
pub fn quantile(values: &[f64], p: f64) -> Option<f64> {
    let mut v = values.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    quantile_of_sorted(&v, p)
}

/// [`quantile`] of values already sorted ascending.
pub fn quantile_of_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    let last = sorted.len().checked_sub(1)?;
    let at = last as f64 * p.clamp(0.0, 1.0);
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    Some(sorted[lo] + (sorted[hi] - sorted[lo]) * (at - lo as f64))
}

/// The median of `values`, `None` when there are none.
pub fn median(values: &[f64]) -> Option<f64> {
    quantile(values, 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_rule_for_medians_and_percentiles() {
        assert_eq!(median(&[]), None);
        assert_eq!(median(&[3.0]), Some(3.0));
        assert_eq!(median(&[4.0, 1.0, 3.0]), Some(3.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5), "the middle two");
        let hundred: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(quantile(&hundred, 0.0), Some(1.0));
        assert_eq!(quantile(&hundred, 1.0), Some(100.0));
        let p99 = quantile(&hundred, 0.99).expect("some");
        assert!((p99 - 99.01).abs() < 1e-9, "{p99}");
        assert_eq!(quantile_of_sorted(&[1.0, 2.0], 0.5), Some(1.5));
    }
}
