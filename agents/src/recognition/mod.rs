//! Recognition: the Adaptive Fuzzy Shadowed (AFS) network of `../shared/spec/afs.md`,
//! pure (no IPC): the shadowed hidden layer, similarity, the network's phases, its
//! model file and the map file format. The command line and the robots use the
//! same code.

pub mod map_file;
pub mod model_file;
pub mod network;
pub mod shadow;
pub mod similarity;

pub use cell_shared::config::{AfsParams, ParamError};
pub use network::{AfsError, AfsNetwork, Classification, Presentation};
pub use shadow::BinaryMap;
