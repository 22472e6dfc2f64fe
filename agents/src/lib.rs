//! `cell-agents`: the agents of the cell. Pure modules (recognition, learning, the
//! robot's belief, strategy and task tracker) apart from the process wrappers
//! (`runtime` and each agent's `run`); the runtime's logic itself is pure
//! (`agent_loop`, driving a `brain::Brain`). The social layer (`social`) is pure too;
//! the feeder and the fixture are agents of their own.

pub mod agent_loop;
pub mod awaited;
pub mod brain;
pub mod feeder;
pub mod fixture;
pub mod learning;
pub mod recognition;
pub mod robot;
pub mod runtime;
pub mod social;
