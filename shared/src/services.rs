//! Service names and the QoS of every service: fixed here and nowhere else (the
//! first process to create a service fixes it, and a later one asking for more
//! fails), sized from the cell file and the topic registry (`topics`).
//!
//! Every pub/sub service has a companion event service of the same name: a
//! publisher notifies it after each send so that subscribers can block on a
//! listener in a WaitSet.

use crate::config::CellConfig;
use crate::ipc::IpcError;
pub use crate::topics::{FixedFrame, Frame, Owners, Shape, SliceHeader, Topic};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

/// `cell/<cell>/<topic>`.
pub fn service_name(cell: &str, topic: Topic) -> String {
    format!("cell/{cell}/{}", topic.path())
}

/// Prefix of every service and node name of a cell.
pub fn cell_prefix(cell: &str) -> String {
    format!("cell/{cell}/")
}

/// How many of each participant a cell's services must make room for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sizing {
    /// Agent processes (robots and, later, feeder and fixture).
    pub agents: usize,
    /// Inspectors and tools beside the agents, the sim, the recorder and the
    /// supervisor's monitor.
    pub inspectors: usize,
    /// Subscriber buffer in samples (at least enough for one tick of every agent).
    pub buffer: usize,
    /// The most a `[u8]` topic's subscriber may buffer: room for the recorder,
    /// bounded so that a publisher's segment stays within [`SLICE_SEGMENT_BYTES`].
    pub slice_buffer: usize,
    /// History for late joiners on the map, state and truth services.
    pub history: usize,
    /// Links to other hosts in each host's domain (0 or 1): a link holds a
    /// publisher and a subscriber of every service it bridges, and two listeners
    /// of its event (one to bridge it, one to wake on it).
    pub links: usize,
}

impl Sizing {
    pub fn from_config(cell: &CellConfig) -> Self {
        let agents = cell.agents.len();
        let buffer = (cell.ipc.buffer as usize).max(2 * agents + 2);
        let mut sizing = Self {
            agents,
            inspectors: cell.ipc.inspectors as usize,
            buffer,
            slice_buffer: buffer,
            history: (cell.ipc.history as usize).max(1),
            links: usize::from(cell.multi_host()),
        };
        // The largest slice a cell sends: the structure (4 bytes a cell) or a
        // taught plan (a map and its steps), whichever is larger.
        let cells = cell.grid.width as usize * cell.grid.height as usize;
        let largest = 4 * cells + (64 << 10);
        sizing.slice_buffer = (SLICE_SEGMENT_BYTES / (largest * sizing.subscribers()))
            .clamp(buffer, buffer * RECORDER_BUFFER_FACTOR);
        sizing
    }

    /// Nodes: agents, sim, recorder, supervisor monitor, inspectors, the link.
    pub fn nodes(&self) -> usize {
        self.agents + 3 + self.inspectors + self.links
    }

    /// Every node may hold one subscriber of a service.
    pub fn subscribers(&self) -> usize {
        self.nodes()
    }

    /// Publishers of a topic: its owners plus room for tools (replay, fault fixtures).
    pub fn publishers(&self, topic: Topic) -> usize {
        let owners = match topic.spec().owners {
            Owners::Sim | Owners::Recorder => 1,
            Owners::Agents => self.agents,
        };
        owners + self.inspectors + self.links
    }

    /// Listeners of an event: one a node, and the link's second.
    pub fn listeners(&self) -> usize {
        self.nodes() + self.links
    }

    fn history(&self, topic: Topic) -> usize {
        if topic.spec().history {
            self.history
        } else {
            0
        }
    }
}

/// Fixed-size topics let a subscriber buffer this many times the agents' buffer:
/// room for the recorder, which must not fall behind while agents keep theirs small.
pub const RECORDER_BUFFER_FACTOR: usize = 32;

/// A `[u8]` topic's publisher preallocates room for every subscriber's whole
/// buffer, so slice buffers are sized to keep that under this many bytes. The
/// room is address space: shared-memory pages are only taken as samples are
/// used (a 297 MB segment held 156 KB, BENCHMARKS.md, Recorder), so the bound
/// keeps the largest grids' segments sane rather than saving memory.
pub const SLICE_SEGMENT_BYTES: usize = 256 << 20;

/// The services of one cell: its name and its sizing.
#[derive(Debug, Clone)]
pub struct CellServices {
    pub cell: String,
    pub sizing: Sizing,
}

/// A pub/sub service with a fixed-size payload.
pub type FixedService<T> = PubSubFactory<ipc::Service, T, ()>;
/// A pub/sub service with a `[u8]` payload and a user header.
pub type SliceService<H> = PubSubFactory<ipc::Service, [u8], H>;
/// A companion event service.
pub type EventService = EventFactory<ipc::Service>;

impl CellServices {
    pub fn new(cell: &CellConfig) -> Self {
        Self {
            cell: cell.name.clone(),
            sizing: Sizing::from_config(cell),
        }
    }

    pub fn name(&self, topic: Topic) -> String {
        service_name(&self.cell, topic)
    }

    fn service_name(&self, topic: Topic) -> Result<ServiceName, IpcError> {
        let name = self.name(topic);
        ServiceName::new(&name).map_err(|e| IpcError::Service {
            service: name.clone(),
            message: format!("not a valid service name: {e:?}"),
        })
    }

    fn failed(&self, topic: Topic, e: impl core::fmt::Debug) -> IpcError {
        IpcError::Service {
            service: self.name(topic),
            message: format!("{e:?}"),
        }
    }

    /// The service of fixed-size topic `T::TOPIC`, created with the cell's QoS if
    /// it does not exist yet.
    pub fn fixed<T: FixedFrame>(
        &self,
        node: &Node<ipc::Service>,
    ) -> Result<FixedService<T>, IpcError> {
        let (s, topic) = (&self.sizing, T::TOPIC);
        node.service_builder(&self.service_name(topic)?)
            .publish_subscribe::<T>()
            .max_publishers(s.publishers(topic))
            .max_subscribers(s.subscribers())
            .max_nodes(s.nodes())
            .subscriber_max_buffer_size(s.buffer * RECORDER_BUFFER_FACTOR)
            .subscriber_max_borrowed_samples(2)
            .history_size(s.history(topic))
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| self.failed(topic, e))
    }

    /// The service of `[u8]` topic `H::TOPIC`, created with the cell's QoS if it
    /// does not exist yet.
    pub fn slice<H: SliceHeader>(
        &self,
        node: &Node<ipc::Service>,
    ) -> Result<SliceService<H>, IpcError> {
        let (s, topic) = (&self.sizing, H::TOPIC);
        node.service_builder(&self.service_name(topic)?)
            .publish_subscribe::<[u8]>()
            .user_header::<H>()
            .max_publishers(s.publishers(topic))
            .max_subscribers(s.subscribers())
            .max_nodes(s.nodes())
            .subscriber_max_buffer_size(s.slice_buffer)
            .subscriber_max_borrowed_samples(2)
            .history_size(s.history(topic))
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| self.failed(topic, e))
    }

    /// Creates every service of the cell (each topic and its event) with its QoS,
    /// as the cell's processes would: held by the recorder so that it is
    /// subscribed from the first sample, and by `cellctl up` in each host's
    /// domain so that a link's mirror never makes one with iceoryx2's defaults.
    /// The factories keep the services while they live.
    pub fn create_all(
        &self,
        node: &Node<ipc::Service>,
    ) -> Result<Vec<Box<dyn std::any::Any>>, IpcError> {
        struct Create<'a>(&'a Node<ipc::Service>, &'a CellServices);
        impl crate::topics::TopicVisitor for Create<'_> {
            type Output = Result<Box<dyn std::any::Any>, IpcError>;
            fn fixed<T: FixedFrame>(self) -> Self::Output {
                Ok(Box::new(self.1.fixed::<T>(self.0)?))
            }
            fn slice<H: SliceHeader>(self) -> Self::Output {
                Ok(Box::new(self.1.slice::<H>(self.0)?))
            }
        }
        let mut keep: Vec<Box<dyn std::any::Any>> = Vec::new();
        for &topic in Topic::ALL {
            keep.push(Box::new(self.event(node, topic)?));
            keep.push(topic.visit(Create(node, self))?);
        }
        Ok(keep)
    }

    /// Opens (never creates) a fixed-size topic's service, for inspectors: a cell
    /// that is not up gets no services made for it. QoS is the creator's.
    pub fn open_fixed<T: FixedFrame>(
        &self,
        node: &Node<ipc::Service>,
    ) -> Result<FixedService<T>, IpcError> {
        node.service_builder(&self.service_name(T::TOPIC)?)
            .publish_subscribe::<T>()
            .open()
            .map_err(|e| self.failed(T::TOPIC, e))
    }

    /// Opens (never creates) a `[u8]` topic's service, for inspectors.
    pub fn open_slice<H: SliceHeader>(
        &self,
        node: &Node<ipc::Service>,
    ) -> Result<SliceService<H>, IpcError> {
        node.service_builder(&self.service_name(H::TOPIC)?)
            .publish_subscribe::<[u8]>()
            .user_header::<H>()
            .open()
            .map_err(|e| self.failed(H::TOPIC, e))
    }

    /// Opens (never creates) the companion event service of `topic`.
    pub fn open_event(
        &self,
        node: &Node<ipc::Service>,
        topic: Topic,
    ) -> Result<EventService, IpcError> {
        node.service_builder(&self.service_name(topic)?)
            .event()
            .open()
            .map_err(|e| IpcError::Service {
                service: format!("{} (event)", self.name(topic)),
                message: format!("{e:?}"),
            })
    }

    /// The companion event service of `topic`.
    pub fn event(&self, node: &Node<ipc::Service>, topic: Topic) -> Result<EventService, IpcError> {
        let s = &self.sizing;
        node.service_builder(&self.service_name(topic)?)
            .event()
            .max_notifiers(s.publishers(topic))
            .max_listeners(s.listeners())
            .max_nodes(s.nodes())
            .open_or_create()
            .map_err(|e| IpcError::Service {
                service: format!("{} (event)", self.name(topic)),
                message: format!("{e:?}"),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_scheme() {
        assert_eq!(
            service_name("default", Topic::VisionMap),
            "cell/default/vision/map"
        );
    }

    #[test]
    fn sizing_makes_room_for_everyone() {
        let cell = CellConfig::default_cell();
        let s = Sizing::from_config(&cell);
        assert_eq!(s.agents, 5);
        assert!(s.subscribers() >= 3 + 1 + 1 + 4);
        assert!(s.publishers(Topic::ActuatorCmd) >= 3);
        assert!(s.buffer >= 2 * 3);
    }

    #[test]
    fn slice_buffers_are_deep_where_their_segments_stay_bounded() {
        let mut cell = CellConfig::default_cell();
        let s = Sizing::from_config(&cell);
        assert!(s.slice_buffer >= 16 * s.buffer, "small maps: {s:?}");
        let segment =
            |s: &Sizing, cells: usize| (4 * cells + (64 << 10)) * s.subscribers() * s.slice_buffer;
        for side in [256u16, 1024] {
            cell.grid.width = side;
            cell.grid.height = side;
            let s = Sizing::from_config(&cell);
            assert!(s.slice_buffer >= s.buffer, "never below the agents' buffer");
            let cells = side as usize * side as usize;
            assert!(
                s.slice_buffer == s.buffer || segment(&s, cells) <= SLICE_SEGMENT_BYTES,
                "{side}: {s:?}"
            );
        }
        cell.grid.width = 256;
        cell.grid.height = 256;
        assert!(Sizing::from_config(&cell).slice_buffer > 4 * s.buffer);
    }
}
