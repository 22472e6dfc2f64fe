//! `cell-tools`: what `cellctl` does, apart from its command line. Launching and
//! supervising a cell, stopping it, soaking it, and the benchmarks.

pub mod affinity;
pub mod afs;
pub mod afs_eval;
pub mod bench;
pub mod children;
pub mod down;
pub mod duration;
pub mod harness;
pub mod inspect;
pub mod plot;
pub mod procfs;
pub mod progress;
pub mod record;
pub mod scene;
pub mod soak;
pub mod stats;
pub mod summary;
pub mod up;
pub mod view;
pub mod world_arg;
