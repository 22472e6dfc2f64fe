//! An iceoryx2 service type of our own for the transport bench: the cell's
//! (`ipc::Service`) in every part but its event, which is an unnamed POSIX
//! semaphore in shared memory (a futex) instead of a unix datagram socket. The
//! bench measures it as one of the alternatives to the event the cell uses.
//!
//! Such a listener has no file descriptor, so it cannot sit in a WaitSet, and
//! its timed wait polls (iceoryx2's adaptive wait: yields, then sleeps); only its
//! blocking wait (`sem_wait`) sleeps in the kernel until notified.

use anyhow::{anyhow, Result};
use cell_shared::frames::MapHeader;
use core::fmt::Debug;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use iceoryx2_cal::shm_allocator::bump_allocator::BumpAllocator;
use iceoryx2_cal::shm_allocator::pool_allocator::PoolAllocator;
use iceoryx2_cal::*;

#[derive(Debug, Clone)]
pub struct SemaphoreIpc {}

impl iceoryx2::service::Service for SemaphoreIpc {
    type StaticStorage = static_storage::recommended::Ipc;
    type ConfigSerializer = serialize::recommended::Recommended;
    type PersistentDynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        dynamic_storage::recommended::PersistentIpc<T>;
    type Bag = bag::recommended::Recommended;
    type DynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        dynamic_storage::recommended::Ipc<T>;
    type ServiceNameHasher = hash::recommended::Recommended;
    type SharedMemory = shared_memory::recommended::Ipc<PoolAllocator>;
    type ResizableSharedMemory = resizable_shared_memory::recommended::Ipc<PoolAllocator>;
    type Connection = zero_copy_connection::recommended::Ipc;
    /// The one difference from `ipc::Service`.
    type Event = event::SemaphoreShmCountingBitSet;
    type Monitoring = monitoring::recommended::Ipc;
    type Reactor = reactor::recommended::Ipc;
    type ArcThreadSafetyPolicy<T: Send + Debug + Abandonable> =
        arc_sync_policy::single_threaded::SingleThreaded<T>;
    type BlackboardMgmt<KeyType: Send + Sync + Debug + ZeroCopySend + 'static> =
        dynamic_storage::recommended::Ipc<KeyType>;
    type BlackboardPayload = shared_memory::recommended::Ipc<BumpAllocator>;
    type UniqueId = iceoryx2::unique_id_generator::unique_system_id::UniqueSystemId;
}

impl iceoryx2::service::internal::ServiceInternal<SemaphoreIpc> for SemaphoreIpc {}

/// The sending end: frames and the notifier that wakes the receiver.
pub type Sending = (
    Publisher<SemaphoreIpc, [u8], MapHeader>,
    Notifier<SemaphoreIpc>,
);
/// The receiving end: frames and the listener that is woken.
pub type Receiving = (
    Subscriber<SemaphoreIpc, [u8], MapHeader>,
    Listener<SemaphoreIpc>,
);

/// The bench's frame topic (the cell's map frame: bytes with a `MapHeader`) and
/// its event, on [`SemaphoreIpc`], for one end of a measurement.
pub struct SemaphoreTopic {
    _node: Node<SemaphoreIpc>,
    pub_sub: iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        SemaphoreIpc,
        [u8],
        MapHeader,
    >,
    event: iceoryx2::service::port_factory::event::PortFactory<SemaphoreIpc>,
}

impl SemaphoreTopic {
    /// Opens (or creates) the topic of bench cell `cell` as `process`.
    pub fn open(cell: &str, process: &str) -> Result<Self> {
        let config = cell_shared::ipc::iox_config()?;
        let name = NodeName::new(&cell_shared::ipc::node_name(cell, process))
            .map_err(|e| anyhow!("bad node name: {e:?}"))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .create::<SemaphoreIpc>()
            .map_err(|e| anyhow!("cannot create the node: {e:?}"))?;
        let service = |suffix: &str| {
            ServiceName::new(&format!("cell/{cell}/bench/semaphore-{suffix}"))
                .map_err(|e| anyhow!("bad service name: {e:?}"))
        };
        let pub_sub = node
            .service_builder(&service("map")?)
            .publish_subscribe::<[u8]>()
            .user_header::<MapHeader>()
            .subscriber_max_buffer_size(2)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| anyhow!("cannot open the frame service: {e:?}"))?;
        let event = node
            .service_builder(&service("event")?)
            .event()
            .open_or_create()
            .map_err(|e| anyhow!("cannot open the frame event: {e:?}"))?;
        Ok(Self {
            _node: node,
            pub_sub,
            event,
        })
    }

    pub fn publisher(&self, max_len: usize) -> Result<Sending> {
        let publisher = self
            .pub_sub
            .publisher_builder()
            .initial_max_slice_len(max_len.max(1))
            .allocation_strategy(AllocationStrategy::Static)
            .create()
            .map_err(|e| anyhow!("cannot create the publisher: {e:?}"))?;
        let notifier = self
            .event
            .notifier_builder()
            .create()
            .map_err(|e| anyhow!("cannot create the notifier: {e:?}"))?;
        Ok((publisher, notifier))
    }

    pub fn subscriber(&self) -> Result<Receiving> {
        let subscriber = self
            .pub_sub
            .subscriber_builder()
            .create()
            .map_err(|e| anyhow!("cannot create the subscriber: {e:?}"))?;
        let listener = self
            .event
            .listener_builder()
            .create()
            .map_err(|e| anyhow!("cannot create the listener: {e:?}"))?;
        Ok((subscriber, listener))
    }
}
