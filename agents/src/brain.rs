//! What an agent is to the runtime: a [`Brain`] that is told what arrives (maps,
//! feedback) and asked, once per tick, for its [`Turn`].

use anyhow::Result;
use cell_shared::frames::*;

/// Most steps of a taught plan (bounds the `collab/experience` sample size).
pub const MAX_TAUGHT_STEPS: usize = 4096;

/// A taught plan as received: its header and payload.
pub type Taught = (ExperienceHeader, Vec<u8>);

/// What an agent does in one tick.
#[derive(Debug, Clone, Default)]
pub struct Turn {
    pub kind: Option<CommandKind>,
    pub d: [i8; 3],
    pub arg: i8,
    /// Collaboration frames to send (header filled in by the runtime).
    pub collab: Vec<Collab>,
    /// Plans to teach: header (its `header` filled in by the runtime) and payload.
    pub teach: Vec<Taught>,
    /// The agent's social state to publish, if it changed.
    pub social: Option<SocialState>,
}

/// What a robot made of a map, for `vision/agent`.
#[derive(Debug, Clone)]
pub struct VisionOut {
    pub header: VisionAgentHeader,
    pub shadow: Vec<u8>,
}

/// The agent's mind; the runtime does the talking.
pub trait Brain {
    /// A new work-space map of the sim.
    fn on_map(&mut self, _header: &MapHeader, _cells: &[u8]) -> Result<Option<VisionOut>> {
        Ok(None)
    }
    /// The sim's answer to one of this agent's commands.
    fn on_feedback(&mut self, feedback: &ActuatorFeedback);
    /// What the fixture's own sensor tells (only a fixture can open it).
    fn on_sensor(&mut self, _sensor: &FixtureSensor) {}
    /// The turn's command went out with this sequence number (feedback names it:
    /// in real time an answer can come for an older command than the last).
    fn on_command_sent(&mut self, _seq: u64) {}
    /// After each batch of frames: what to report (task metrics, each with the
    /// sim tick it belongs to in its header; the loop stamps the rest), saved state.
    fn after_frames(&mut self) -> Vec<TaskMetrics> {
        Vec::new()
    }
    /// The turn for the tick of `state`, with the frames due. `now` counts ticks in
    /// lockstep and milliseconds in real time (for heartbeat deadlines).
    fn on_tick(
        &mut self,
        state: &SimState,
        due: Vec<Collab>,
        taught: Vec<Taught>,
        now: u64,
    ) -> Turn;
    /// The social state as it stands, published now and then while no episode
    /// runs (so an inspector attaching to an idle cell sees every agent).
    fn social(&self) -> Option<SocialState> {
        None
    }
}

/// A borrowed brain is a brain (a harness drives one that its caller keeps).
impl<B: Brain + ?Sized> Brain for &mut B {
    fn on_map(&mut self, header: &MapHeader, cells: &[u8]) -> Result<Option<VisionOut>> {
        (**self).on_map(header, cells)
    }
    fn on_feedback(&mut self, feedback: &ActuatorFeedback) {
        (**self).on_feedback(feedback)
    }
    fn on_sensor(&mut self, sensor: &FixtureSensor) {
        (**self).on_sensor(sensor)
    }
    fn on_command_sent(&mut self, seq: u64) {
        (**self).on_command_sent(seq)
    }
    fn after_frames(&mut self) -> Vec<TaskMetrics> {
        (**self).after_frames()
    }
    fn on_tick(
        &mut self,
        state: &SimState,
        due: Vec<Collab>,
        taught: Vec<Taught>,
        now: u64,
    ) -> Turn {
        (**self).on_tick(state, due, taught, now)
    }
    fn social(&self) -> Option<SocialState> {
        (**self).social()
    }
}
