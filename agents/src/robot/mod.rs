//! The robot agent: its belief of the work-space, the strategy of general
//! procedures with the learning engine and experience (pure), its recognizer,
//! and the process that wraps them.

pub mod belief;
pub mod brain;
pub mod insertion;
pub mod process;
pub mod recognizer;
pub mod society;
pub mod strategy;
pub mod tracker;
