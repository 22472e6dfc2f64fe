//! Learning and experience (pure, no IPC). The robot's engine is model-based
//! reinforcement learning in a deterministic world: it learns the transition model
//! (which moves end in a collision: the belief of `robot::belief`) from faults,
//! pays a cost per action, and is rewarded at the goal; the value of every voxel
//! under that model is computed by the planner (value iteration by Dijkstra, with
//! unknown voxels optimistic but dearer: the strategic prior of the general
//! procedures), and a small share of attempts is random (exploration). What worked
//! is synthesized into plans (`synthesis`), anchored on the class prototype
//! (`align`) and kept by class (`experience`).

pub mod align;
pub mod engine;
pub mod experience;
pub mod synthesis;
