//! A tap on one service of a running cell: a subscriber and its companion event's
//! listener, opened (never created), that hands out every received frame as its
//! header, its JSON and its size in bytes, whatever the topic's type.

use anyhow::{Context, Result};
use cell_shared::frames::Header;
use cell_shared::ipc::{Inlet, Ipc, SliceInlet};
use cell_shared::services::CellServices;
use cell_shared::topics::{FixedFrame, SliceHeader, Topic, TopicVisitor};
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use serde_json::{json, Value};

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

    /// Hands every frame waiting to `f` as its header, its JSON text and the
    /// frame itself (for the recorder and the view: fixed frames go to text
    /// directly, without a JSON tree between; the frame is for what they draw),
    /// after consuming the listener's pending wake-ups.
    fn drain_text(&self, f: &mut dyn FnMut(Header, u128, String, TapFrame<'_>)) -> Result<()> {
        self.clear()?;
        self.receive_text(f)
    }

    /// [`Tap::drain_text`] leaving the listener as it is: for a reader that
    /// never waits on it. A listener left notified costs its notifiers nothing
    /// (iceoryx2 sends no datagram to a listener already notified), where one
    /// cleared every tick costs them a datagram and the reader its system calls.
    fn receive_text(&self, f: &mut dyn FnMut(Header, u128, String, TapFrame<'_>)) -> Result<()>;

    /// Consumes the listener's pending wake-ups.
    fn clear(&self) -> Result<()>;
}

/// A received frame as its type, for a reader that knows the types it wants
/// (`downcast_ref`).
#[derive(Debug, Clone, Copy)]
pub enum TapFrame<'a> {
    Fixed(&'a dyn std::any::Any),
    /// A `[u8]` topic's user header, and its payload.
    Slice(&'a dyn std::any::Any, &'a [u8]),
}

struct FixedTap<T: FixedFrame> {
    inlet: Inlet<T>,
}

impl<T: FixedFrame> Tap for FixedTap<T> {
    fn listener(&self) -> &Listener<Ipc> {
        &self.inlet.listener
    }

    fn clear(&self) -> Result<()> {
        Ok(self.inlet.clear_events()?)
    }

    fn drain(&self, f: &mut dyn FnMut(Received)) -> Result<()> {
        self.clear()?;
        while let Some(s) = self.inlet.receive()? {
            let v = *s.payload();
            let publisher = s.header().publisher_id().value();
            drop(s);
            f(Received {
                header: *v.header(),
                json: serde_json::to_value(v)?,
                bytes: std::mem::size_of::<T>(),
                publisher,
            });
        }
        Ok(())
    }

    fn receive_text(&self, f: &mut dyn FnMut(Header, u128, String, TapFrame<'_>)) -> Result<()> {
        while let Some(s) = self.inlet.receive()? {
            let v = *s.payload();
            let port = s.header().publisher_id().value();
            drop(s);
            f(
                *v.header(),
                port,
                serde_json::to_string(&v)?,
                TapFrame::Fixed(&v),
            );
        }
        Ok(())
    }
}

struct SliceTap<H: SliceHeader> {
    inlet: SliceInlet<H>,
    payload: bool,
}

impl<H: SliceHeader> Tap for SliceTap<H> {
    fn listener(&self) -> &Listener<Ipc> {
        &self.inlet.listener
    }

    fn clear(&self) -> Result<()> {
        Ok(self.inlet.clear_events()?)
    }

    fn drain(&self, f: &mut dyn FnMut(Received)) -> Result<()> {
        self.clear()?;
        self.receive_slices(&mut |h, publisher, json, data| {
            f(Received {
                header: *h.header(),
                json,
                bytes: std::mem::size_of::<H>() + data.len(),
                publisher,
            })
        })
    }

    fn receive_text(&self, f: &mut dyn FnMut(Header, u128, String, TapFrame<'_>)) -> Result<()> {
        self.receive_slices(&mut |h, publisher, json, data| {
            f(
                *h.header(),
                publisher,
                json.to_string(),
                TapFrame::Slice(&h, data),
            )
        })
    }
}

/// Takes a slice: its user header, publisher port, JSON (the payload in it only
/// when the tap was opened with it) and payload.
type TakeSlice<'a, H> = dyn FnMut(H, u128, Value, &[u8]) + 'a;

impl<H: SliceHeader> SliceTap<H> {
    /// Hands every slice waiting to `f` (the listener left as it is).
    fn receive_slices(&self, f: &mut TakeSlice<'_, H>) -> Result<()> {
        while let Some(s) = self.inlet.receive()? {
            let h = *s.user_header();
            let data = s.payload();
            let mut j = json!({ "user_header": serde_json::to_value(h)?, "len": data.len() });
            if self.payload {
                j["payload"] = json!(data);
            }
            let publisher = s.header().publisher_id().value();
            f(h, publisher, j, data);
        }
        Ok(())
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
    struct Open<'a> {
        node: &'a Node<Ipc>,
        services: &'a CellServices,
        payload: bool,
    }
    impl TopicVisitor for Open<'_> {
        type Output = Result<Box<dyn Tap>>;
        fn fixed<T: FixedFrame>(self) -> Self::Output {
            let inlet = Inlet::<T>::attach(self.node, self.services)?;
            Ok(Box::new(FixedTap { inlet }))
        }
        fn slice<H: SliceHeader>(self) -> Self::Output {
            let inlet = SliceInlet::<H>::attach(self.node, self.services)?;
            Ok(Box::new(SliceTap {
                inlet,
                payload: self.payload,
            }))
        }
    }
    topic
        .visit(Open {
            node,
            services,
            payload,
        })
        .with_context(|| {
            format!(
                "cannot attach to {}: is cell {:?} up (and has anything used this service yet)?",
                services.name(topic),
                services.cell
            )
        })
}
