//! `cell-agents`: the agents of the cell. Pure decision modules (belief, planner,
//! strategy) apart from the process wrappers. Recognition (AFS), learning and the
//! social layer get modules of their own beside `robot`.

pub mod learning;
pub mod recognition;
pub mod robot;
