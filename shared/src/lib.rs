//! `cell-shared`: the contract every process of the cell shares. Frame types,
//! the topic registry, service names and QoS (in one place), the cell
//! file, ipc helpers, errors and the clock.

pub mod atomic_file;
pub mod clock;
pub mod config;
pub mod frames;
pub mod ipc;
pub mod lock;
pub mod logging;
pub mod paths;
pub mod rng;
pub mod services;
pub mod signals;
pub mod topics;
