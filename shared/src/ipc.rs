//! iceoryx2 plumbing shared by every process: the iceoryx2 config (passed
//! explicitly, so no config file is looked for), nodes named after the cell, ports
//! paired with their companion events, and dead-node cleanup.

use crate::services::{CellServices, EventService, FixedService, SliceService};
use crate::topics::{FixedFrame, Reader, SliceHeader, Topic};
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::waitset::{WaitSetRunError, WaitSetRunResult};

/// The iceoryx2 service flavour of the cell (inter-process, single-threaded ports).
pub type Ipc = iceoryx2::service::ipc::Service;

/// Environment variable with the iceoryx2 prefix of the cell's resources (tests give
/// each cell its own; default: iceoryx2's own, so the `iox2` CLI sees the cell).
pub const PREFIX_ENV: &str = "CELL_IOX2_PREFIX";

/// What went wrong talking to iceoryx2.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// The iceoryx2 config could not be made (a bad prefix).
    #[error("iceoryx2 config: {0}")]
    Config(String),
    /// The node could not be created.
    #[error("cannot create iceoryx2 node {name}: {message}")]
    Node { name: String, message: String },
    /// A service could not be opened or created (another QoS or type, or no room).
    #[error("service {service}: {message}")]
    Service { service: String, message: String },
    /// A port (publisher, subscriber, notifier, listener) could not be created.
    #[error("port on {service}: {message}")]
    Port { service: String, message: String },
    /// Sending, receiving or waiting failed.
    #[error("{service}: {message}")]
    Transfer { service: String, message: String },
    /// The contract does not let this reader open the service.
    #[error("{service} is not for a {reader:?} to read")]
    NotReadable { service: String, reader: Reader },
}

/// Refuses `reader` on `topic` when the registry does not let it read it.
fn readable(services: &CellServices, topic: Topic, reader: Reader) -> Result<(), IpcError> {
    if reader.may_read(topic) {
        Ok(())
    } else {
        Err(IpcError::NotReadable {
            service: services.name(topic),
            reader,
        })
    }
}

/// The iceoryx2 config of every process: defaults, and the prefix from
/// [`PREFIX_ENV`] when set.
pub fn iox_config() -> Result<Config, IpcError> {
    iox_config_with_prefix(std::env::var(PREFIX_ENV).ok().as_deref())
}

/// The iceoryx2 config with resource prefix `prefix` (`None` or empty:
/// iceoryx2's own).
pub fn iox_config_with_prefix(prefix: Option<&str>) -> Result<Config, IpcError> {
    let mut config = Config::default();
    if let Some(prefix) = prefix.filter(|p| !p.is_empty()) {
        config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| {
            IpcError::Config(format!(
                "{PREFIX_ENV}={prefix:?} is not a valid prefix: {e:?}"
            ))
        })?;
    }
    Ok(config)
}

/// How often a process that waits on frames from another host looks for them
/// without being woken. The Zenoh link carries a service's samples and its
/// event on separate channels, so an event can arrive, and wake its listener,
/// before the sample it announces; the sample then comes with no wake-up of
/// its own (BENCHMARKS.md, Hosts).
pub const LINK_POLL: std::time::Duration = std::time::Duration::from_millis(2);

/// The iceoryx2 prefix of a host other than the cell's first: the host's name
/// before the first host's prefix `base`, so that no host's prefix begins
/// another's (iceoryx2 finds a domain's files by their prefix).
pub fn host_prefix(base: &Config, host: &str) -> String {
    format!("{host}_{}", base.global.prefix)
}

/// The iceoryx2 config of the cell's host `index` (0: `base` itself).
pub fn host_config(
    base: &Config,
    cell: &crate::config::CellConfig,
    index: usize,
) -> Result<Config, IpcError> {
    match (index, cell.hosts.get(index)) {
        (0, _) | (_, None) => Ok(base.clone()),
        (_, Some(host)) => {
            let mut config = base.clone();
            let prefix = host_prefix(base, &host.name);
            // iceoryx2 finds a domain's resources by their prefix: one that
            // starts with another domain's would take that domain's for its own.
            let first = base.global.prefix.to_string();
            if prefix.starts_with(&first) || first.starts_with(&prefix) {
                return Err(IpcError::Config(format!(
                    "host {:?}: its prefix {prefix:?} and the first host's, {first:?}, start alike, so each domain would see the other's resources: name the host otherwise",
                    host.name
                )));
            }
            config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| {
                IpcError::Config(format!(
                    "host {:?}: {prefix:?} is not a valid prefix: {e:?}",
                    host.name
                ))
            })?;
            Ok(config)
        }
    }
}

/// The node name of process `process` of cell `cell`: `cell/<cell>/<process>`.
pub fn node_name(cell: &str, process: &str) -> String {
    format!("cell/{cell}/{process}")
}

/// Creates the node of a process. Signals are left to iceoryx2's handling of
/// termination requests: a WaitSet wait then returns on SIGINT and SIGTERM.
pub fn create_node(
    config: &Config,
    cell: &str,
    process: &str,
) -> Result<Node<ipc::Service>, IpcError> {
    let name = node_name(cell, process);
    let node_name = NodeName::new(&name).map_err(|e| IpcError::Node {
        name: name.clone(),
        message: format!("{e:?}"),
    })?;
    NodeBuilder::new()
        .name(&node_name)
        .config(config)
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(|e| IpcError::Node {
            name,
            message: format!("{e:?}"),
        })
}

fn port_err(service: &str, e: impl core::fmt::Debug) -> IpcError {
    IpcError::Port {
        service: service.to_string(),
        message: format!("{e:?}"),
    }
}

fn transfer_err(service: &str, e: impl core::fmt::Debug) -> IpcError {
    IpcError::Transfer {
        service: service.to_string(),
        message: format!("{e:?}"),
    }
}

/// A publisher and the notifier of its companion event.
pub struct Outlet<T: ZeroCopySend + core::fmt::Debug + 'static> {
    pub service: String,
    pub publisher: Publisher<ipc::Service, T, ()>,
    pub notifier: Notifier<ipc::Service>,
    /// Published since the last notification (see [`Outlet::wake`]).
    unnotified: core::cell::Cell<bool>,
}

impl<T: ZeroCopySend + core::fmt::Debug + 'static> core::fmt::Debug for Outlet<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Outlet")
            .field("service", &self.service)
            .finish()
    }
}

impl<T: ZeroCopySend + core::fmt::Debug + 'static> Outlet<T> {
    pub fn new(
        service: &FixedService<T>,
        event: &EventService,
        name: String,
    ) -> Result<Self, IpcError> {
        let publisher = service
            .publisher_builder()
            .create()
            .map_err(|e| port_err(&name, e))?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| port_err(&name, e))?;
        Ok(Self {
            service: name,
            publisher,
            notifier,
            unnotified: core::cell::Cell::new(false),
        })
    }

    /// Sends `value` and wakes the listeners.
    pub fn send(&self, value: T) -> Result<(), IpcError> {
        self.publish(value)?;
        self.notify()
    }

    /// Sends `value` without waking anyone (a batch is followed by one
    /// [`Outlet::wake`]).
    pub fn publish(&self, value: T) -> Result<(), IpcError> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| transfer_err(&self.service, e))?;
        sample
            .write_payload(value)
            .send()
            .map_err(|e| transfer_err(&self.service, e))?;
        self.unnotified.set(true);
        Ok(())
    }

    pub fn notify(&self) -> Result<(), IpcError> {
        self.unnotified.set(false);
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|e| transfer_err(&self.service, e))
    }

    /// Notifies once if anything was published since the last notification.
    pub fn wake(&self) -> Result<(), IpcError> {
        match self.unnotified.get() {
            true => self.notify(),
            false => Ok(()),
        }
    }

    /// Delivers history to subscribers that joined since the last send.
    pub fn update_connections(&self) -> Result<(), IpcError> {
        use iceoryx2::port::update_connections::UpdateConnections;
        self.publisher
            .update_connections()
            .map_err(|e| transfer_err(&self.service, e))
    }
}

/// A `[u8]` publisher with a user header, and the notifier of its companion event.
pub struct SliceOutlet<H: ZeroCopySend + core::fmt::Debug + Default + 'static> {
    pub service: String,
    pub publisher: Publisher<ipc::Service, [u8], H>,
    pub notifier: Notifier<ipc::Service>,
    /// Published since the last notification (see [`SliceOutlet::wake`]).
    unnotified: core::cell::Cell<bool>,
}

impl<H: ZeroCopySend + core::fmt::Debug + Default + 'static> core::fmt::Debug for SliceOutlet<H> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SliceOutlet")
            .field("service", &self.service)
            .finish()
    }
}

impl<H: ZeroCopySend + core::fmt::Debug + Default + 'static> SliceOutlet<H> {
    /// A publisher that can loan slices of up to `max_len` bytes.
    pub fn new(
        service: &SliceService<H>,
        event: &EventService,
        name: String,
        max_len: usize,
    ) -> Result<Self, IpcError> {
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(max_len.max(1))
            .allocation_strategy(AllocationStrategy::Static)
            .create()
            .map_err(|e| port_err(&name, e))?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| port_err(&name, e))?;
        Ok(Self {
            service: name,
            publisher,
            notifier,
            unnotified: core::cell::Cell::new(false),
        })
    }

    /// Sends `payload` with `header` and wakes the listeners.
    pub fn send(&self, header: H, payload: &[u8]) -> Result<(), IpcError> {
        self.publish(header, payload)?;
        self.notify()
    }

    /// Sends `payload` with `header` without waking anyone.
    pub fn publish(&self, header: H, payload: &[u8]) -> Result<(), IpcError> {
        let mut sample = self
            .publisher
            .loan_slice_uninit(payload.len())
            .map_err(|e| transfer_err(&self.service, e))?;
        *sample.user_header_mut() = header;
        sample
            .write_from_slice(payload)
            .send()
            .map_err(|e| transfer_err(&self.service, e))?;
        self.unnotified.set(true);
        Ok(())
    }

    pub fn notify(&self) -> Result<(), IpcError> {
        self.unnotified.set(false);
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|e| transfer_err(&self.service, e))
    }

    /// Notifies once if anything was published since the last notification.
    pub fn wake(&self) -> Result<(), IpcError> {
        match self.unnotified.get() {
            true => self.notify(),
            false => Ok(()),
        }
    }

    pub fn update_connections(&self) -> Result<(), IpcError> {
        use iceoryx2::port::update_connections::UpdateConnections;
        self.publisher
            .update_connections()
            .map_err(|e| transfer_err(&self.service, e))
    }
}

macro_rules! inlet_type {
    ($(#[$m:meta])* $name:ident, $payload:ty, $gp:ident, $h:ty) => {
        $(#[$m])*
        pub struct $name<$gp: ZeroCopySend + core::fmt::Debug + 'static> {
            pub service: String,
            pub subscriber: Subscriber<ipc::Service, $payload, $h>,
            pub listener: Listener<ipc::Service>,
        }

        impl<$gp: ZeroCopySend + core::fmt::Debug + 'static> core::fmt::Debug for $name<$gp> {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.debug_struct(stringify!($name)).field("service", &self.service).finish()
            }
        }

        impl<$gp: ZeroCopySend + core::fmt::Debug + 'static> $name<$gp> {
            pub fn new(
                service: &iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, $payload, $h>,
                event: &EventService,
                name: String,
            ) -> Result<Self, IpcError> {
                Self::with_buffer(service, event, name, None)
            }

            /// Like `new`, with a buffer of `buffer` samples (default: the most the
            /// service allows).
            pub fn with_buffer(
                service: &iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, $payload, $h>,
                event: &EventService,
                name: String,
                buffer: Option<usize>,
            ) -> Result<Self, IpcError> {
                let builder = service.subscriber_builder();
                let builder = match buffer {
                    Some(b) => builder.buffer_size(b),
                    None => builder,
                };
                let subscriber = builder.create().map_err(|e| port_err(&name, e))?;
                let listener = event.listener_builder().create().map_err(|e| port_err(&name, e))?;
                Ok(Self { service: name, subscriber, listener })
            }

            /// Consumes the pending wake-ups of the listener (so a WaitSet does not
            /// wake again for them).
            pub fn clear_events(&self) -> Result<(), IpcError> {
                self.listener.try_wait(|_| {}).map(|_| ()).map_err(|e| transfer_err(&self.service, e))
            }

            /// Receives one sample, if any.
            pub fn receive(&self) -> Result<Option<iceoryx2::sample::Sample<ipc::Service, $payload, $h>>, IpcError> {
                self.subscriber.receive().map_err(|e| transfer_err(&self.service, e))
            }
        }
    };
}

inlet_type!(
    /// A subscriber of a fixed-size topic and the listener of its companion event.
    Inlet, T, T, ()
);
inlet_type!(
    /// A subscriber of a `[u8]` topic and the listener of its companion event.
    SliceInlet, [u8], H, H
);

impl<T: FixedFrame> Outlet<T> {
    /// The publishing side of `T`'s topic (the service made if it does not exist).
    pub fn open(node: &Node<ipc::Service>, services: &CellServices) -> Result<Self, IpcError> {
        Self::new(
            &services.fixed::<T>(node)?,
            &services.event(node, T::TOPIC)?,
            services.name(T::TOPIC),
        )
    }
}

impl<H: SliceHeader> SliceOutlet<H> {
    /// The publishing side of `H`'s topic, for slices up to `max_len` bytes.
    pub fn open(
        node: &Node<ipc::Service>,
        services: &CellServices,
        max_len: usize,
    ) -> Result<Self, IpcError> {
        Self::new(
            &services.slice::<H>(node)?,
            &services.event(node, H::TOPIC)?,
            services.name(H::TOPIC),
            max_len,
        )
    }
}

impl<T: FixedFrame> Inlet<T> {
    /// The subscribing side of `T`'s topic with the cell's subscriber buffer.
    pub fn open(node: &Node<ipc::Service>, services: &CellServices) -> Result<Self, IpcError> {
        Self::open_with_buffer(node, services, Some(services.sizing.buffer))
    }

    /// [`Inlet::open`] for an agent: refused when the contract does not let
    /// `reader` know what the topic carries.
    pub fn open_for(
        node: &Node<ipc::Service>,
        services: &CellServices,
        reader: Reader,
        buffer: Option<usize>,
    ) -> Result<Self, IpcError> {
        readable(services, T::TOPIC, reader)?;
        Self::open_with_buffer(node, services, buffer.or(Some(services.sizing.buffer)))
    }

    /// Like [`Inlet::open`] with a buffer of `buffer` samples (`None`: the most
    /// the service allows).
    pub fn open_with_buffer(
        node: &Node<ipc::Service>,
        services: &CellServices,
        buffer: Option<usize>,
    ) -> Result<Self, IpcError> {
        Self::with_buffer(
            &services.fixed::<T>(node)?,
            &services.event(node, T::TOPIC)?,
            services.name(T::TOPIC),
            buffer,
        )
    }

    /// Attaches to `T`'s topic of a running cell without creating anything (for
    /// inspectors).
    pub fn attach(node: &Node<ipc::Service>, services: &CellServices) -> Result<Self, IpcError> {
        Self::attach_with_buffer(node, services, None)
    }

    /// Like [`Inlet::attach`] with a buffer of `buffer` samples.
    pub fn attach_with_buffer(
        node: &Node<ipc::Service>,
        services: &CellServices,
        buffer: Option<usize>,
    ) -> Result<Self, IpcError> {
        Self::with_buffer(
            &services.open_fixed::<T>(node)?,
            &services.open_event(node, T::TOPIC)?,
            services.name(T::TOPIC),
            buffer,
        )
    }
}

impl<H: SliceHeader> SliceInlet<H> {
    /// [`SliceInlet::open`] for an agent: refused when the contract does not let
    /// `reader` know what the topic carries.
    pub fn open_for(
        node: &Node<ipc::Service>,
        services: &CellServices,
        reader: Reader,
    ) -> Result<Self, IpcError> {
        readable(services, H::TOPIC, reader)?;
        Self::open(node, services)
    }

    /// The subscribing side of `H`'s topic.
    pub fn open(node: &Node<ipc::Service>, services: &CellServices) -> Result<Self, IpcError> {
        Self::new(
            &services.slice::<H>(node)?,
            &services.event(node, H::TOPIC)?,
            services.name(H::TOPIC),
        )
    }

    /// Attaches to `H`'s topic of a running cell without creating anything.
    pub fn attach(node: &Node<ipc::Service>, services: &CellServices) -> Result<Self, IpcError> {
        Self::new(
            &services.open_slice::<H>(node)?,
            &services.open_event(node, H::TOPIC)?,
            services.name(H::TOPIC),
        )
    }
}

/// A node seen in the system.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    /// iceoryx2's unique node id.
    pub id: u128,
    pub name: String,
    pub pid: Option<i32>,
    pub alive: bool,
}

/// Lists the nodes whose name starts with `prefix`; dead ones are cleaned up (their
/// stale resources removed) when `clean_dead` is set, and so are the domain's
/// listener segments no node knows any more. Returns the nodes seen and how many
/// dead ones were cleaned.
pub fn list_nodes(
    config: &Config,
    prefix: &str,
    clean_dead: bool,
) -> Result<(Vec<NodeInfo>, usize), IpcError> {
    let mut seen = Vec::new();
    let mut cleaned = 0;
    Node::<ipc::Service>::list(config, |state| {
        match state {
            NodeState::Alive(view) => {
                let name = view
                    .details()
                    .as_ref()
                    .map(|d| d.name().as_str().to_string())
                    .unwrap_or_default();
                if name.starts_with(prefix) {
                    let pid = view.id().pid::<ipc::Service>().ok().map(|p| p.value());
                    seen.push(NodeInfo {
                        id: view.id().value(),
                        name,
                        pid,
                        alive: true,
                    });
                }
            }
            NodeState::Dead(view) => {
                let name = view
                    .details()
                    .as_ref()
                    .map(|d| d.name().as_str().to_string())
                    .unwrap_or_default();
                if name.starts_with(prefix) || name.is_empty() {
                    let pid = view.id().pid::<ipc::Service>().ok().map(|p| p.value());
                    seen.push(NodeInfo {
                        id: view.id().value(),
                        name,
                        pid,
                        alive: false,
                    });
                    if clean_dead {
                        let id = view.id().value();
                        let removed = if view.details().is_none() && details_gone(config, id) {
                            remove_orphan_monitor(config, id)
                        } else {
                            view.try_remove_stale_resources().is_ok()
                        };
                        cleaned += usize::from(removed);
                    }
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    })
    .map_err(|e| IpcError::Transfer {
        service: "node list".into(),
        message: format!("{e:?}"),
    })?;
    if clean_dead {
        let orphans = remove_orphan_listener_segments(config);
        if orphans > 0 {
            tracing::info!("removed the shared memory of {orphans} listener(s) left half removed");
        }
    }
    Ok((seen, cleaned))
}

/// Whether dead node `id` has no details left: its details folder is gone, or
/// empty (then it is removed: a death between its last file and the folder).
/// Details that are there and cannot be read (another iceoryx2 version, say)
/// are not gone.
fn details_gone(config: &Config, id: u128) -> bool {
    let folder = std::path::Path::new(&config.global.node_dir().to_string()).join(id.to_string());
    match std::fs::read_dir(&folder) {
        Ok(mut entries) => entries.next().is_none() && std::fs::remove_dir(&folder).is_ok(),
        Err(e) => e.kind() == std::io::ErrorKind::NotFound,
    }
}

/// Removes the monitor files of dead node `id` whose details are gone: what a
/// process leaves that died between removing its node's details and its
/// monitor, or while cleaning up another dead node (the details go first in
/// both). iceoryx2 0.10 cleans such a node with its global config, whose prefix
/// is not the cell's, so it would be left for ever. The monitor is dead: its
/// owner is gone. (A cleaner in another process at its last step, details
/// removed and monitor not yet, looks the same to iceoryx2's list; removing the
/// files under it leaves what it would have left: nothing.) Returns whether
/// any was removed.
fn remove_orphan_monitor(config: &Config, id: u128) -> bool {
    let dir = config.global.node_dir().to_string();
    let monitor = format!(
        "{}{id}{}",
        config.global.prefix, config.global.node.monitor_suffix
    );
    // The state file first, as iceoryx2 removes them: without it the node is
    // gone to anyone who looks, whatever is left of the other two.
    ["", "_owner_lock", "_context"]
        .iter()
        .filter(|suffix| {
            let file = std::path::Path::new(&dir).join(format!("{monitor}{suffix}"));
            std::fs::remove_file(file).is_ok()
        })
        .count()
        > 0
}

/// Notes SIGINT and SIGTERM from now on, as iceoryx2 does once a process first
/// waits (its handler installs itself then): the first WaitSet wait after it
/// returns a termination request. Called first thing in every process of the
/// cell, so that a signal during start-up (a Ctrl-C right after `cellctl up`,
/// the parent-death signal of a child still starting) stops the process at its
/// first wait, its ports removed, instead of killing it half made, which leaves
/// its node for others to clean and, half removed, for no one.
pub fn note_termination_requests() {
    // The first look installs the handler and then takes what came: a signal
    // between the two would be lost, so it is sent again, to this process.
    if termination_requested() {
        let _ = crate::signals::send(std::process::id() as i32, crate::signals::Signal::TERM);
    }
}

/// Whether SIGINT or SIGTERM came since the last look (it takes what it finds,
/// as a WaitSet's wait does), for a wait that is no WaitSet's. Installs
/// iceoryx2's handler on the first call.
pub fn termination_requested() -> bool {
    iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
}

/// A WaitSet that returns on SIGINT and SIGTERM (its run result says which).
pub fn waitset() -> Result<WaitSet<ipc::Service>, IpcError> {
    WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(|e| IpcError::Transfer {
            service: "wait set".into(),
            message: format!("{e:?}"),
        })
}

/// Runs `waitset` with `callback` until the callback stops it or SIGINT or
/// SIGTERM arrives. A stopped and continued process (SIGSTOP or Ctrl-Z, then
/// SIGCONT; a debugger) has its wait interrupted too, which iceoryx2 reports as
/// an interrupt: then it waits again, and a real SIGINT is told at once, since
/// the WaitSet looks for a termination request before it waits.
pub fn run_waitset<F>(
    waitset: &WaitSet<ipc::Service>,
    mut callback: F,
) -> Result<WaitSetRunResult, WaitSetRunError>
where
    F: FnMut(WaitSetAttachmentId<ipc::Service>) -> CallbackProgression,
{
    loop {
        match waitset.wait_and_process(&mut callback)? {
            WaitSetRunResult::Interrupt => continue,
            other => return Ok(other),
        }
    }
}

/// How a tool's [`run_waitset`] loop ended: `Ok(true)` when SIGINT or SIGTERM
/// asks it to stop, `Ok(false)` when its own callback stopped it (to look for
/// new services, say), or the wait's failure.
pub fn terminated(result: Result<WaitSetRunResult, WaitSetRunError>) -> Result<bool, IpcError> {
    match result {
        Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => Ok(true),
        Ok(_) => Ok(false),
        Err(e) => Err(IpcError::Transfer {
            service: "wait set".into(),
            message: format!("waiting failed: {e:?}"),
        }),
    }
}

/// Removes the shared memory of the domain's listeners whose socket is gone:
/// what a listener leaves when its process is killed while dropping it (the
/// socket goes first, and a dead node's sweep no longer finds the listener).
/// What guards a live listener: its socket, under the same root (a listener is
/// made segment first, socket next, so only segments older than 5 s go), and a
/// name of exactly this domain's form (another domain's prefix may start with
/// this one's). Returns how many were removed.
fn remove_orphan_listener_segments(config: &Config) -> usize {
    let prefix = config.global.prefix.to_string();
    let socket_suffix = config.global.service.event_connection_suffix.to_string();
    let suffix = format!("{socket_suffix}_mgmt");
    let root = std::path::PathBuf::from(config.global.root_path().to_string());
    let mut removed = 0;
    for e in shm_entries() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(id) = name
            .strip_prefix(&prefix)
            .and_then(|n| n.strip_suffix(&suffix))
            .and_then(listener_id)
        else {
            continue;
        };
        let socket = root.join(format!("{prefix}{id}{socket_suffix}"));
        let settled = e.metadata().and_then(|m| m.modified()).is_ok_and(|t| {
            t.elapsed()
                .is_ok_and(|age| age > std::time::Duration::from_secs(5))
        });
        if settled && !socket.exists() && std::fs::remove_file(e.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// What is in /dev/shm, where iceoryx2's shared memory lives on Linux.
fn shm_entries() -> impl Iterator<Item = std::fs::DirEntry> {
    std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
}

/// The listener id of a segment named `<type hash>_<id>` after the prefix (the
/// hash: 40 hex digits, the SHA-1 of iceoryx2's storage type; the id: decimal).
fn listener_id(stem: &str) -> Option<&str> {
    let (hash, id) = stem.split_once('_')?;
    let hex = hash.len() == 40 && hash.bytes().all(|b| b.is_ascii_hexdigit());
    let decimal = !id.is_empty() && id.bytes().all(|b| b.is_ascii_digit());
    (hex && decimal).then_some(id)
}

/// Removes the management segment iceoryx2 keeps for the domain of `prefix` (its
/// node counter, left on purpose when the last node goes). Only for a prefix that
/// is one owner's alone (a test's, a soak's) once its processes are gone: else
/// every such run leaves one in /dev/shm.
pub fn remove_management_segment(prefix: &str) {
    for e in shm_entries() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(prefix) && name.ends_with("global_mgmt") {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{CellConfig, HostConfig};

    fn with_host(name: &str) -> CellConfig {
        let mut cell = CellConfig::default_cell();
        cell.hosts = vec![
            HostConfig {
                name: "main".into(),
                agents: vec![],
                ..Default::default()
            },
            HostConfig {
                name: name.into(),
                agents: vec![3],
                ..Default::default()
            },
        ];
        cell
    }

    #[test]
    fn a_listeners_segment_without_its_socket_is_removed_and_one_with_it_kept() {
        let root = std::env::temp_dir().join(format!("ipc-orphan-{}", std::process::id()));
        std::fs::create_dir_all(&root).expect("a root folder");
        let prefix = format!("orphan{}_", std::process::id());
        let mut config = Config::default();
        config.global.prefix = FileName::new(prefix.as_bytes()).expect("a prefix");
        config
            .global
            .set_root_path(&Path::new(root.to_string_lossy().as_bytes()).expect("a path"));
        const HASH: &str = "33c1ac61b54bf6edd0a0a8390f0c2fd7cf74d745";
        // 11: orphaned; 22: its socket is there; 33: being made (new); 44: of
        // the domain `<prefix>x_`, whose prefix starts like this one's.
        let segments = [
            ("11", format!("{prefix}{HASH}_11")),
            ("22", format!("{prefix}{HASH}_22")),
            ("33", format!("{prefix}{HASH}_33")),
            ("44", format!("{prefix}x_{HASH}_44")),
        ];
        let path = |stem: &str| std::path::PathBuf::from(format!("/dev/shm/{stem}.event_mgmt"));
        let old = std::time::SystemTime::now() - std::time::Duration::from_secs(60);
        for (id, stem) in &segments {
            let f = std::fs::File::create(path(stem)).expect("a segment");
            if *id != "33" {
                f.set_modified(old).expect("an old one");
            }
        }
        std::fs::write(root.join(format!("{prefix}22.event")), b"").expect("a socket");
        assert_eq!(remove_orphan_listener_segments(&config), 1);
        for (id, stem) in &segments {
            assert_eq!(path(stem).exists(), *id != "11", "segment {id}");
            let _ = std::fs::remove_file(path(stem));
        }
        let _ = std::fs::remove_dir_all(&root);
        assert_eq!(listener_id(&format!("{HASH}_123")), Some("123"));
        assert_eq!(listener_id(&format!("x_{HASH}_123")), None);
        assert_eq!(listener_id(&format!("{HASH}_")), None);
    }

    #[test]
    fn a_host_gets_a_prefix_of_its_own_and_none_that_starts_like_the_first_hosts() {
        let mut base = Config::default();
        base.global.prefix = FileName::new(b"iox2_").expect("a prefix");
        let config = host_config(&base, &with_host("vision"), 1).expect("a prefix of its own");
        assert_eq!(config.global.prefix.to_string(), "vision_iox2_");
        assert_eq!(
            host_config(&base, &with_host("vision"), 0)
                .expect("the first")
                .global
                .prefix,
            base.global.prefix
        );
        let e = host_config(&base, &with_host("iox2"), 1).expect_err("iox2_iox2_ starts as iox2_");
        assert!(e.to_string().contains("start alike"), "{e}");
    }
}
