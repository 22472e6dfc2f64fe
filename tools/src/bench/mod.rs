//! `cellctl bench …`: benchmarks that print ratios against a baseline run in the
//! same process.

mod ablation;
pub mod afs;
pub mod learning;
pub mod record;
pub mod social;
pub mod transport;

/// The median (the mean of the middle two for an even count; NaN when empty).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        f64::NAN
    } else if v.len() % 2 == 1 {
        v[v.len() / 2]
    } else {
        (v[v.len() / 2 - 1] + v[v.len() / 2]) / 2.0
    }
}
