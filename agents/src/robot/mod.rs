//! The robot agent: its belief of the work-space, path planning, the strategy of
//! general procedures (pure), and the process that wraps them.

pub mod belief;
pub mod planner;
pub mod process;
pub mod recognizer;
pub mod strategy;
pub mod tracker;
