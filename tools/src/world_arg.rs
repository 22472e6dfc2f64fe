//! `--world hidden|open` of the benches and the recognition evaluation: the
//! generator's world to build the suites in.

use cell_shared::config::WorldKind;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum WorldArg {
    /// Partitions with openings, roofed pockets, procedures fixed per family.
    Hidden,
    /// The open world (what the top view shows is all there is).
    Open,
}

impl WorldArg {
    pub fn kind(self) -> WorldKind {
        match self {
            WorldArg::Hidden => WorldKind::Hidden,
            WorldArg::Open => WorldKind::Open,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            WorldArg::Hidden => "hidden",
            WorldArg::Open => "open",
        }
    }
}
