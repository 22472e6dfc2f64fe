//! `agent/metrics`: what a robot reports of each task it finished.

use super::Header;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Class value when the work-space was not recognized.
pub const NO_CLASS: i32 = -1;

/// A class as frames carry it ([`NO_CLASS`] for none).
pub fn class_code(class: Option<u32>) -> i32 {
    class.map_or(NO_CLASS, |c| c as i32)
}

/// One finished task of one robot.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    ZeroCopySend,
    Serialize,
    Deserialize,
    schemars::JsonSchema,
)]
#[type_name("cell::TaskMetrics")]
#[repr(C)]
pub struct TaskMetrics {
    pub header: Header,
    pub episode: u32,
    /// The task's part.
    pub part: u8,
    /// 1 when a stored plan was followed.
    pub experience_used: u8,
    pub _pad: [u8; 2],
    /// The robot's class of the work-space ([`NO_CLASS`] if none).
    pub class: i32,
    /// Actions from choosing the task to inserting the part (no-ops excluded).
    pub actions: u32,
    pub faults: u32,
    /// Attempts: the first and one after each fault.
    pub trials: u32,
    /// Steps of the plans followed, and how many of them survived repair.
    pub plan_steps: u32,
    pub plan_kept: u32,
}
