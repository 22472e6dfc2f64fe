//! The topic registry: every topic of a cell once, with its frame type, its kind
//! (a fixed-size frame, or a `[u8]` slice with a header type), who publishes it
//! and whether late joiners get history. Services (`services`), ports (`ipc`),
//! inspection, recording and replay all read it; adding a topic is one entry in
//! the `topics!` list below.
//!
//! Each frame type belongs to one topic (`Frame::TOPIC`), so a port opened for a
//! type is on its topic by construction. Code that must handle "any topic" (a tap,
//! the recorder, replay) passes a [`TopicVisitor`] to [`Topic::visit`], which calls
//! it with the topic's type: the one place where a topic value becomes a type.

use crate::frames::*;
use iceoryx2::prelude::ZeroCopySend;
use iceoryx2::service::static_config::message_type_details::{TypeDetail, TypeVariant};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// A frame of the contract: it carries the common [`Header`] and travels on one topic.
pub trait Frame:
    ZeroCopySend
    + core::fmt::Debug
    + Copy
    + Default
    + Serialize
    + DeserializeOwned
    + schemars::JsonSchema
    + 'static
{
    /// The topic whose frames (or slice headers) are of this type.
    const TOPIC: Topic;
    fn header(&self) -> &Header;
}

/// The frame of a fixed-size topic.
pub trait FixedFrame: Frame {}

/// The user header of a `[u8]` topic.
pub trait SliceHeader: Frame {}

/// Whether a topic carries fixed frames or `[u8]` slices with a header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    Fixed,
    Slice,
}

/// Who publishes a topic (tools and fault fixtures aside).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Owners {
    Sim,
    Agents,
    /// The recorder `cellctl up` starts.
    Recorder,
}

/// Who may read a topic: what an agent may know is what it can open.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Readers {
    /// Every agent and tool.
    All,
    /// The fixture agent (its own sensor) and tools.
    Fixture,
    /// Tools only (the ground truth).
    Tools,
}

/// Who opens a topic to read it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reader {
    Robot,
    Feeder,
    Fixture,
    /// The sim, the recorder, inspectors, benches, tests.
    Tool,
}

/// What the registry says of a topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicSpec {
    /// The name after `cell/<cell>/`.
    pub path: &'static str,
    pub shape: Shape,
    pub owners: Owners,
    /// Late joiners get the last sample(s).
    pub history: bool,
    pub readers: Readers,
}

/// Called by [`Topic::visit`] with the topic's type.
pub trait TopicVisitor {
    type Output;
    fn fixed<T: FixedFrame>(self) -> Self::Output;
    fn slice<H: SliceHeader>(self) -> Self::Output;
}

macro_rules! topics {
    ($( $(#[$doc:meta])* $variant:ident = $path:literal, $shape:ident $ty:ty, $owners:ident, history $history:literal, read by $readers:ident; )*) => {
        /// The topics of a cell.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Topic {
            $( $(#[$doc])* $variant, )*
        }

        impl Topic {
            pub const ALL: &'static [Topic] = &[$(Topic::$variant),*];

            pub fn spec(self) -> TopicSpec {
                match self {
                    $(Topic::$variant => TopicSpec {
                        path: $path,
                        shape: topics!(@shape $shape),
                        owners: Owners::$owners,
                        history: $history,
                        readers: Readers::$readers,
                    },)*
                }
            }

            /// Calls `visitor` with this topic's frame type.
            pub fn visit<V: TopicVisitor>(self, visitor: V) -> V::Output {
                match self {
                    $(Topic::$variant => topics!(@visit $shape visitor $ty),)*
                }
            }
        }

        $(
            impl Frame for $ty {
                const TOPIC: Topic = Topic::$variant;
                fn header(&self) -> &Header {
                    &self.header
                }
            }
            topics!(@kind $shape $ty);
        )*
    };
    (@shape fixed) => { Shape::Fixed };
    (@shape slice) => { Shape::Slice };
    (@visit fixed $v:ident $ty:ty) => { $v.fixed::<$ty>() };
    (@visit slice $v:ident $ty:ty) => { $v.slice::<$ty>() };
    (@kind fixed $ty:ty) => { impl FixedFrame for $ty {} };
    (@kind slice $ty:ty) => { impl SliceHeader for $ty {} };
}

topics! {
    /// The top-view map, n×m cells (1 = obstacle): sim → all, at every episode start.
    VisionMap = "vision/map", slice MapHeader, Sim, history true, read by All;
    /// The sim's state every tick: robots, tasks, phase, counters, world digest.
    SimState = "sim/state", fixed SimState, Sim, history true, read by All;
    /// Ground truth per episode (family, variant, optimum, the hidden features).
    SimTruth = "sim/truth", fixed SimTruth, Sim, history true, read by Tools;
    /// The real structure per episode, voxel by voxel (for the live view's 3-D).
    SimStructure = "sim/structure", slice StructureHeader, Sim, history true, read by Tools;
    /// The fixture's own sensor: what sits at its insertion point, how a jam felt,
    /// the order and the holders its role knows.
    FixtureSensor = "fixture/sensor", fixed FixtureSensor, Sim, history true, read by Fixture;
    /// Every agent's command of a tick: agents → sim.
    ActuatorCmd = "actuator/cmd", fixed ActuatorCmd, Agents, history false, read by All;
    /// The sim's answer to each command: sim → agents.
    ActuatorFeedback = "actuator/feedback", fixed ActuatorFeedback, Sim, history false, read by All;
    /// What a robot made of a map (class, similarity, the shadowed map).
    VisionAgent = "vision/agent", slice VisionAgentHeader, Agents, history false, read by All;
    /// Collaboration frames between agents.
    Collab = "collab", fixed Collab, Agents, history false, read by All;
    /// A taught plan with its class prototype.
    CollabExperience = "collab/experience", slice ExperienceHeader, Agents, history false, read by All;
    /// A robot's account of each finished task.
    AgentMetrics = "agent/metrics", fixed TaskMetrics, Agents, history false, read by All;
    /// Every agent's social state (roles, leader, motivation, counts).
    AgentSocial = "agent/social", fixed SocialState, Agents, history false, read by All;
    /// How far the recorder got: in lockstep the sim waits for it (a whole recording).
    RecordTaken = "record/taken", fixed RecordTaken, Recorder, history false, read by All;
}

impl Reader {
    /// What an agent of `kind` reads topics as.
    pub fn agent(kind: crate::config::AgentKind) -> Self {
        use crate::config::AgentKind;
        match kind {
            AgentKind::Robot => Reader::Robot,
            AgentKind::Feeder => Reader::Feeder,
            AgentKind::Fixture => Reader::Fixture,
        }
    }

    /// Whether this reader may open `topic`.
    pub fn may_read(self, topic: Topic) -> bool {
        match topic.spec().readers {
            Readers::All => true,
            Readers::Fixture => matches!(self, Reader::Fixture | Reader::Tool),
            Readers::Tools => self == Reader::Tool,
        }
    }
}

impl Topic {
    /// What an agent's runtime reads (the sensor only a fixture's): with what
    /// agents publish, what must reach an agent on another host.
    pub const AGENT_READS: &'static [Topic] = &[
        Topic::SimState,
        Topic::ActuatorFeedback,
        Topic::VisionMap,
        Topic::Collab,
        Topic::CollabExperience,
        Topic::FixtureSensor,
    ];

    pub fn path(self) -> &'static str {
        self.spec().path
    }

    pub fn from_path(path: &str) -> Option<Topic> {
        Topic::ALL.iter().copied().find(|t| t.path() == path)
    }

    /// The frame type's name as iceoryx2 knows it (its `#[type_name]`): `cell::SimState`,
    /// or `[u8] with cell::MapHeader` for a slice topic.
    pub fn type_name(self) -> String {
        struct Name;
        impl TopicVisitor for Name {
            type Output = String;
            fn fixed<T: FixedFrame>(self) -> String {
                TypeDetail::new::<T>(TypeVariant::FixedSize)
                    .type_name()
                    .to_string()
            }
            fn slice<H: SliceHeader>(self) -> String {
                let header = TypeDetail::new::<H>(TypeVariant::FixedSize);
                format!("[u8] with {}", header.type_name())
            }
        }
        self.visit(Name)
    }

    /// Position in [`Topic::ALL`] (stable: a recording's channel ids).
    pub fn index(self) -> usize {
        Topic::ALL.iter().position(|&t| t == self).unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_is_found_by_its_path_and_its_type_knows_it() {
        for &t in Topic::ALL {
            assert_eq!(Topic::from_path(t.path()), Some(t));
            assert_eq!(Topic::ALL[t.index()], t);
        }
        assert_eq!(<SimState as Frame>::TOPIC, Topic::SimState);
        assert_eq!(<MapHeader as Frame>::TOPIC, Topic::VisionMap);
    }

    #[test]
    fn type_names_come_from_the_types() {
        assert_eq!(Topic::SimState.type_name(), "cell::SimState");
        assert_eq!(Topic::AgentMetrics.type_name(), "cell::TaskMetrics");
        assert_eq!(Topic::VisionMap.type_name(), "[u8] with cell::MapHeader");
        assert_eq!(Topic::VisionMap.spec().shape, Shape::Slice);
        assert_eq!(Topic::Collab.spec().owners, Owners::Agents);
    }

    #[test]
    fn robots_may_not_read_the_fixtures_sensor_nor_the_truth() {
        assert!(!Reader::Robot.may_read(Topic::FixtureSensor));
        assert!(!Reader::Robot.may_read(Topic::SimTruth));
        assert!(!Reader::Feeder.may_read(Topic::FixtureSensor));
        assert!(Reader::Fixture.may_read(Topic::FixtureSensor));
        assert!(!Reader::Fixture.may_read(Topic::SimTruth));
        assert!(Reader::Tool.may_read(Topic::SimTruth));
        assert!(!Reader::Robot.may_read(Topic::SimStructure));
        assert!(!Reader::Fixture.may_read(Topic::SimStructure));
        assert!(Reader::Tool.may_read(Topic::SimStructure));
        assert!(Reader::Robot.may_read(Topic::SimState));
    }
}
