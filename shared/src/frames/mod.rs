//! Frame types of the contract. Fixed-size `#[repr(C)]` types travel as they are;
//! maps and other variable payloads travel as `[u8]` slices with a user header.
//! Serde is for tools and the recorder, never for transport.

mod actuator;
mod collab;
mod header;
mod map;
pub mod map_proto;
mod message;
mod metrics;
mod procedure;
mod record;
mod sensor;
mod social;
mod state;
mod structure;
mod truth;
mod vision_agent;

pub use actuator::*;
pub use collab::*;
pub use header::*;
pub use map::*;
pub use message::*;
pub use metrics::*;
pub use procedure::*;
pub use record::*;
pub use sensor::*;
pub use social::*;
pub use state::*;
pub use structure::*;
pub use truth::*;
pub use vision_agent::*;
