//! `cellctl bench …`: benchmarks that print ratios against a baseline run in the
//! same process.

pub mod afs;
pub mod learning;
pub mod record;
pub mod transport;
