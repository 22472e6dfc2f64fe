//! `cellctl bench …`: benchmarks that print ratios against a baseline run in the
//! same process.

mod ablation;
pub mod afs;
mod args;
pub mod learning;
pub mod link;
pub mod record;
mod semaphore_service;
pub mod social;
pub mod transport;

/// The median (the mean of the middle two for an even count; NaN when empty).
pub fn median(v: Vec<f64>) -> f64 {
    crate::stats::median(&v).unwrap_or(f64::NAN)
}
