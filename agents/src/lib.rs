//! `cell-agents`: the agents of the cell. Pure modules (recognition, learning, the
//! robot's belief, strategy and task tracker) apart from the process wrappers
//! (`robot::process`). The social layer gets modules of its own beside `robot`.

pub mod learning;
pub mod recognition;
pub mod robot;
