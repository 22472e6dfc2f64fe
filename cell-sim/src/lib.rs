//! `cell-sim`: the world of the cell and the process that owns it. Pure parts
//! (structures, generator, actuator rules, episodes, lockstep gate, intake, and
//! the sim's lifecycle in `sim_core`) are apart from the process plumbing in `process`.

pub mod actuator;
pub mod episode;
pub mod generator;
pub mod hidden;
pub mod intake;
pub mod layout;
pub mod optimal;
pub mod process;
pub mod recorder_wait;
pub mod requirement;
pub mod scenario_file;
pub mod sim_core;
pub mod structure;
pub mod tick_gate;
pub mod world;
