//! Learning and experience (pure, no IPC). The trial-and-error engine
//! (`engine`): real-time value learning in a deterministic world (LRTA*, i.e.
//! reinforcement learning with the action-penalty representation): every action
//! costs 1, a fault makes the move it tried known to fail (the belief of
//! `robot::belief`), the goal ends the trial; values start at the distance to the
//! goal (the strategic prior) and rise where that was wrong; a small share of
//! moves is random. What worked is synthesized into plans (`synthesis`), anchored
//! on the class prototype (`align`) and kept by class (`experience`).

pub mod align;
pub mod engine;
pub mod experience;
pub mod saver;
pub mod synthesis;
