//! The cell as Foxglove shows it: what a tool reads of a cell, turned into
//! Foxglove's well-known messages — the top-view map as `foxglove.Grid`, the
//! work-space in 3-D as `foxglove.SceneUpdate` (the real structure, the robots'
//! grippers, the parts and the fixture) — and into plot channels (tasks and
//! faults, motivation). Pure: `cellctl view` serves these channels over
//! Foxglove's WebSocket protocol and the recorder writes them into its file, so a
//! recording opened in Foxglove looks like the live view.

mod plots;
mod shapes;

pub use plots::{AgentDrives, MotivationPlot, RobotCounts, TaskPlot};

use crate::inspect::tap::TapFrame;
use cell_shared::frames::{MapHeader, SimState, SocialState, StructureHeader};
use foxglove::messages::{Grid, SceneUpdate};
use foxglove::Encode;
use std::collections::BTreeMap;

/// The frame every view message is drawn in: the cell's grid, one metre a cell.
pub const FRAME: &str = "cell";

/// A channel of the view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SceneChannel {
    /// The top-view map (`foxglove.Grid`), whenever its cells change.
    Map,
    /// The real structure in 3-D (`foxglove.SceneUpdate`), once an episode.
    Structure,
    /// Grippers, parts and the fixture (`foxglove.SceneUpdate`), every state.
    Bodies,
    /// Tasks done and faults, in all and per robot (JSON), every state.
    Tasks,
    /// Every agent's drives to help and to persist (JSON), at each of its
    /// social frames.
    Motivation,
}

impl SceneChannel {
    pub const ALL: [SceneChannel; 5] = [
        SceneChannel::Map,
        SceneChannel::Structure,
        SceneChannel::Bodies,
        SceneChannel::Tasks,
        SceneChannel::Motivation,
    ];

    /// The channel's topic after `cell/<name>/`.
    pub fn path(self) -> &'static str {
        match self {
            SceneChannel::Map => "view/map",
            SceneChannel::Structure => "view/structure",
            SceneChannel::Bodies => "view/bodies",
            SceneChannel::Tasks => "view/plot/tasks",
            SceneChannel::Motivation => "view/plot/motivation",
        }
    }

    /// The channel's topic in cell `cell`.
    pub fn topic(self, cell: &str) -> String {
        format!("cell/{cell}/{}", self.path())
    }

    /// Its schema: Foxglove's own for the well-known messages (a protobuf
    /// descriptor set), a JSON Schema for the plots.
    pub fn schema(self) -> foxglove::Schema {
        let well_known = match self {
            SceneChannel::Map => Grid::get_schema(),
            SceneChannel::Structure | SceneChannel::Bodies => SceneUpdate::get_schema(),
            SceneChannel::Tasks => return plots::schema::<TaskPlot>("cell.view.TaskPlot"),
            SceneChannel::Motivation => {
                return plots::schema::<MotivationPlot>("cell.view.MotivationPlot")
            }
        };
        well_known.unwrap_or_else(|| foxglove::Schema::new("", "", Vec::new()))
    }

    /// How its messages are encoded: `protobuf` or `json`.
    pub fn message_encoding(self) -> &'static str {
        match self {
            SceneChannel::Map | SceneChannel::Structure | SceneChannel::Bodies => "protobuf",
            SceneChannel::Tasks | SceneChannel::Motivation => "json",
        }
    }
}

/// Whether `topic` (`cell/<name>/…`) is one of the view's channels, not a
/// service of the cell.
pub fn is_view_topic(topic: &str) -> bool {
    topic
        .splitn(3, '/')
        .nth(2)
        .is_some_and(|rest| rest.starts_with("view/"))
}

/// One message of a view channel, encoded.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneMessage {
    pub channel: SceneChannel,
    pub data: Vec<u8>,
}

/// Turns the cell's frames into view messages. It keeps what a message needs
/// from earlier frames: the last grid's cells (a grid is sent when they
/// change) and every agent's latest drives (one motivation plot holds them all).
#[derive(Debug, Default)]
pub struct Scene {
    grid: Option<Vec<u8>>,
    drives: BTreeMap<u32, AgentDrives>,
}

impl Scene {
    pub fn new() -> Self {
        Self::default()
    }

    /// A top-view map: a grid, when its cells differ from the last one's.
    pub fn map(&mut self, h: &MapHeader, cells: &[u8], now_ns: u64) -> Option<SceneMessage> {
        if self.grid.as_deref() == Some(cells) {
            return None;
        }
        self.grid = Some(cells.to_vec());
        Some(encode(SceneChannel::Map, &shapes::grid(h, cells, now_ns)))
    }

    /// The structure of an episode, as cubes (nothing when the payload does not
    /// match its header).
    pub fn structure(
        &mut self,
        h: &StructureHeader,
        payload: &[u8],
        now_ns: u64,
    ) -> Option<SceneMessage> {
        let columns = h.columns(payload).ok()?;
        Some(encode(
            SceneChannel::Structure,
            &shapes::structure(h, &columns, now_ns),
        ))
    }

    /// The sim's state: where grippers and parts are, and the counts to plot.
    pub fn state(&mut self, s: &SimState, now_ns: u64) -> [SceneMessage; 2] {
        [
            encode(SceneChannel::Bodies, &shapes::bodies(s, now_ns)),
            json(SceneChannel::Tasks, &TaskPlot::of(s)),
        ]
    }

    /// What the view draws of any frame a tap received: the structure, the
    /// state, an agent's social frame (the map comes through [`Scene::map`],
    /// with its cells as they are); nothing of the rest.
    pub fn frame(&mut self, frame: TapFrame<'_>, now_ns: u64) -> Vec<SceneMessage> {
        match frame {
            TapFrame::Fixed(f) => {
                if let Some(s) = f.downcast_ref::<SimState>() {
                    return self.state(s, now_ns).into();
                }
                if let Some(s) = f.downcast_ref::<SocialState>() {
                    return vec![self.social(s)];
                }
                Vec::new()
            }
            TapFrame::Slice(h, payload) => {
                if let Some(h) = h.downcast_ref::<StructureHeader>() {
                    return self.structure(h, payload, now_ns).into_iter().collect();
                }
                if let Some(h) = h.downcast_ref::<MapHeader>() {
                    return self.map(h, payload, now_ns).into_iter().collect();
                }
                Vec::new()
            }
        }
    }

    /// An agent's social frame: the drives of every agent heard from so far.
    pub fn social(&mut self, s: &SocialState) -> SceneMessage {
        self.drives.insert(s.header.sender, AgentDrives::of(s));
        json(
            SceneChannel::Motivation,
            &MotivationPlot::of(s.header.tick, &self.drives),
        )
    }
}

fn encode(channel: SceneChannel, msg: &impl Encode) -> SceneMessage {
    let mut data = Vec::with_capacity(msg.encoded_len().unwrap_or(256));
    // Encoding into a growing Vec cannot run out of room.
    let _ = msg.encode(&mut data);
    SceneMessage { channel, data }
}

fn json(channel: SceneChannel, msg: &impl serde::Serialize) -> SceneMessage {
    SceneMessage {
        channel,
        data: serde_json::to_vec(msg).unwrap_or_default(),
    }
}

/// A `foxglove` time stamp of nanoseconds since the epoch.
fn timestamp(ns: u64) -> foxglove::messages::Timestamp {
    foxglove::messages::Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

#[cfg(test)]
mod tests;
