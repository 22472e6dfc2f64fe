//! A tap on one service of a running cell: a subscriber and its companion event's
//! listener, opened (never created), that hands out every received frame as its
//! header, its JSON and its size in bytes, whatever the topic's type.

use anyhow::{Context, Result};
use cell_shared::frames::*;
use cell_shared::ipc::{Inlet, Ipc, SliceInlet};
use cell_shared::services::{CellServices, Topic};
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;
use serde_json::{json, Value};

/// Frames that carry the common header.
pub trait Framed {
    fn frame_header(&self) -> &Header;
}

macro_rules! framed {
    ($($t:ty),*) => { $(impl Framed for $t { fn frame_header(&self) -> &Header { &self.header } })* };
}
framed!(
    SimState,
    SimTruth,
    ActuatorCmd,
    ActuatorFeedback,
    Collab,
    TaskMetrics,
    SocialState,
    MapHeader,
    VisionAgentHeader,
    ExperienceHeader
);

/// One received frame.
#[derive(Debug, Clone)]
pub struct Received {
    pub header: Header,
    pub json: Value,
    /// Bytes of the frame: the fixed type, or the user header plus the payload.
    pub bytes: usize,
    /// The iceoryx2 id of the publisher port it came from.
    pub publisher: u128,
}

/// A subscriber of any topic of the cell.
pub trait Tap {
    fn listener(&self) -> &Listener<Ipc>;
    /// Hands every frame waiting to `f`.
    fn drain(&self, f: &mut dyn FnMut(Received)) -> Result<()>;

    /// Hands every frame waiting to `f` as its header and JSON text (for the
    /// recorder: fixed frames go to text directly, without a JSON tree between).
    fn drain_text(&self, f: &mut dyn FnMut(Header, u128, String)) -> Result<()> {
        self.drain(&mut |r| f(r.header, r.publisher, r.json.to_string()))
    }
}

struct FixedTap<T: ZeroCopySend + core::fmt::Debug + 'static> {
    inlet: Inlet<T>,
}

impl<T> Tap for FixedTap<T>
where
    T: ZeroCopySend + core::fmt::Debug + Serialize + Framed + Copy + 'static,
{
    fn listener(&self) -> &Listener<Ipc> {
        &self.inlet.listener
    }

    fn drain(&self, f: &mut dyn FnMut(Received)) -> Result<()> {
        self.inlet.clear_events()?;
        while let Some(s) = self.inlet.receive()? {
            let v = *s.payload();
            let publisher = s.header().publisher_id().value();
            drop(s);
            f(Received {
                header: *v.frame_header(),
                json: serde_json::to_value(v)?,
                bytes: std::mem::size_of::<T>(),
                publisher,
            });
        }
        Ok(())
    }

    fn drain_text(&self, f: &mut dyn FnMut(Header, u128, String)) -> Result<()> {
        self.inlet.clear_events()?;
        while let Some(s) = self.inlet.receive()? {
            let v = *s.payload();
            let port = s.header().publisher_id().value();
            drop(s);
            f(*v.frame_header(), port, serde_json::to_string(&v)?);
        }
        Ok(())
    }
}

struct SliceTap<H: ZeroCopySend + core::fmt::Debug + 'static> {
    inlet: SliceInlet<H>,
    payload: bool,
}

impl<H> Tap for SliceTap<H>
where
    H: ZeroCopySend + core::fmt::Debug + Serialize + Framed + Copy + 'static,
{
    fn listener(&self) -> &Listener<Ipc> {
        &self.inlet.listener
    }

    fn drain(&self, f: &mut dyn FnMut(Received)) -> Result<()> {
        self.inlet.clear_events()?;
        while let Some(s) = self.inlet.receive()? {
            let h = *s.user_header();
            let data = s.payload();
            let mut j = json!({ "user_header": serde_json::to_value(h)?, "len": data.len() });
            if self.payload {
                j["payload"] = json!(data);
            }
            let bytes = std::mem::size_of::<H>() + data.len();
            let publisher = s.header().publisher_id().value();
            drop(s);
            f(Received {
                header: *h.frame_header(),
                json: j,
                bytes,
                publisher,
            });
        }
        Ok(())
    }
}

fn fixed<T>(node: &Node<Ipc>, services: &CellServices, topic: Topic) -> Result<Box<dyn Tap>>
where
    T: ZeroCopySend + core::fmt::Debug + Serialize + Framed + Copy + 'static,
{
    let service = services.open_fixed::<T>(node, topic)?;
    let event = services.open_event(node, topic)?;
    Ok(Box::new(FixedTap {
        inlet: Inlet::new(&service, &event, services.name(topic))?,
    }))
}

fn slice<H>(
    node: &Node<Ipc>,
    services: &CellServices,
    topic: Topic,
    payload: bool,
) -> Result<Box<dyn Tap>>
where
    H: ZeroCopySend + core::fmt::Debug + Serialize + Framed + Copy + Default + 'static,
{
    let service = services.open_slice::<H>(node, topic)?;
    let event = services.open_event(node, topic)?;
    Ok(Box::new(SliceTap {
        inlet: SliceInlet::new(&service, &event, services.name(topic))?,
        payload,
    }))
}

/// The frame type name of a topic (as `#[type_name]` gives it).
pub fn type_name(topic: Topic) -> &'static str {
    match topic {
        Topic::VisionMap => "[u8] with cell::MapHeader",
        Topic::SimState => "cell::SimState",
        Topic::SimTruth => "cell::SimTruth",
        Topic::ActuatorCmd => "cell::ActuatorCmd",
        Topic::ActuatorFeedback => "cell::ActuatorFeedback",
        Topic::VisionAgent => "[u8] with cell::VisionAgentHeader",
        Topic::Collab => "cell::Collab",
        Topic::CollabExperience => "[u8] with cell::ExperienceHeader",
        Topic::AgentMetrics => "cell::TaskMetrics",
        Topic::AgentSocial => "cell::SocialState",
    }
}

/// A topic from what a person typed: `sim/state`, or `cell/NAME/sim/state`.
pub fn parse_topic(cell: &str, service: &str) -> Result<Topic> {
    let path = service
        .strip_prefix(&format!("cell/{cell}/"))
        .unwrap_or(service);
    Topic::from_path(path).with_context(|| {
        let known: Vec<&str> = Topic::ALL.iter().map(|t| t.path()).collect();
        format!(
            "no service {service:?} in a cell: the services are {}",
            known.join(", ")
        )
    })
}

/// Opens a tap on `topic` of the cell; the error says when the cell is not up.
pub fn open(
    node: &Node<Ipc>,
    services: &CellServices,
    topic: Topic,
    payload: bool,
) -> Result<Box<dyn Tap>> {
    let tap = match topic {
        Topic::VisionMap => slice::<MapHeader>(node, services, topic, payload),
        Topic::VisionAgent => slice::<VisionAgentHeader>(node, services, topic, payload),
        Topic::CollabExperience => slice::<ExperienceHeader>(node, services, topic, payload),
        Topic::SimState => fixed::<SimState>(node, services, topic),
        Topic::SimTruth => fixed::<SimTruth>(node, services, topic),
        Topic::ActuatorCmd => fixed::<ActuatorCmd>(node, services, topic),
        Topic::ActuatorFeedback => fixed::<ActuatorFeedback>(node, services, topic),
        Topic::Collab => fixed::<Collab>(node, services, topic),
        Topic::AgentMetrics => fixed::<TaskMetrics>(node, services, topic),
        Topic::AgentSocial => fixed::<SocialState>(node, services, topic),
    };
    tap.with_context(|| {
        format!(
            "cannot attach to {}: is cell {:?} up (and has anything used this service yet)?",
            services.name(topic),
            services.cell
        )
    })
}

/// Live publisher and subscriber counts of `topic`, `None` if the service does not exist.
pub fn counts(node: &Node<Ipc>, services: &CellServices, topic: Topic) -> Option<(usize, usize)> {
    use iceoryx2::prelude::PortFactory;
    macro_rules! c {
        ($f:expr) => {
            $f.ok().map(|s| {
                (
                    s.dynamic_config().number_of_publishers(),
                    s.dynamic_config().number_of_subscribers(),
                )
            })
        };
    }
    match topic {
        Topic::VisionMap => c!(services.open_slice::<MapHeader>(node, topic)),
        Topic::VisionAgent => c!(services.open_slice::<VisionAgentHeader>(node, topic)),
        Topic::CollabExperience => c!(services.open_slice::<ExperienceHeader>(node, topic)),
        Topic::SimState => c!(services.open_fixed::<SimState>(node, topic)),
        Topic::SimTruth => c!(services.open_fixed::<SimTruth>(node, topic)),
        Topic::ActuatorCmd => c!(services.open_fixed::<ActuatorCmd>(node, topic)),
        Topic::ActuatorFeedback => c!(services.open_fixed::<ActuatorFeedback>(node, topic)),
        Topic::Collab => c!(services.open_fixed::<Collab>(node, topic)),
        Topic::AgentMetrics => c!(services.open_fixed::<TaskMetrics>(node, topic)),
        Topic::AgentSocial => c!(services.open_fixed::<SocialState>(node, topic)),
    }
}
