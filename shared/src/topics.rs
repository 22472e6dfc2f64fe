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
    ZeroCopySend + core::fmt::Debug + Copy + Default + Serialize + DeserializeOwned + 'static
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
}

/// Called by [`Topic::visit`] with the topic's type.
pub trait TopicVisitor {
    type Output;
    fn fixed<T: FixedFrame>(self) -> Self::Output;
    fn slice<H: SliceHeader>(self) -> Self::Output;
}

macro_rules! topics {
    ($( $(#[$doc:meta])* $variant:ident = $path:literal, $shape:ident $ty:ty, $owners:ident, history $history:literal; )*) => {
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
    VisionMap = "vision/map", slice MapHeader, Sim, history true;
    /// The sim's state every tick: robots, tasks, phase, counters, world digest.
    SimState = "sim/state", fixed SimState, Sim, history true;
    /// Ground truth per episode (family, variant, optimum): for tools only.
    SimTruth = "sim/truth", fixed SimTruth, Sim, history true;
    /// Every agent's command of a tick: agents → sim.
    ActuatorCmd = "actuator/cmd", fixed ActuatorCmd, Agents, history false;
    /// The sim's answer to each command: sim → agents.
    ActuatorFeedback = "actuator/feedback", fixed ActuatorFeedback, Sim, history false;
    /// What a robot made of a map (class, similarity, the shadowed map).
    VisionAgent = "vision/agent", slice VisionAgentHeader, Agents, history false;
    /// Collaboration frames between agents.
    Collab = "collab", fixed Collab, Agents, history false;
    /// A taught plan with its class prototype.
    CollabExperience = "collab/experience", slice ExperienceHeader, Agents, history false;
    /// A robot's account of each finished task.
    AgentMetrics = "agent/metrics", fixed TaskMetrics, Agents, history false;
    /// Every agent's social state (roles, leader, motivation, counts).
    AgentSocial = "agent/social", fixed SocialState, Agents, history false;
}

impl Topic {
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
}
