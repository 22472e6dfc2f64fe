//! The variants the reuse figures are measured on, per family: the base shifted by
//! one cell and by two (in a direction drawn per family), turned by a small angle,
//! reshaped, and turned by 90° — the kinds `cellctl afs eval` recognizes.

use cell_shared::config::{CellConfig, SequenceStep};
use cell_shared::frames::VariantKind;
use cell_shared::rng::SplitMix64;
use cell_sim::episode::{Episode, EpisodePlanner};
use cell_sim::generator::{self, VariantInfo};
use cell_sim::layout::Transform;

/// The variant kinds, by name, in the order the figures list them.
pub const KINDS: [&str; 5] = ["shift-1", "shift-2", "rotate", "reshape", "rot90"];
/// The kinds whose figures are pooled.
pub const POOLED: [&str; 3] = ["shift-1", "shift-2", "reshape"];

/// One variant: its kind's name and its episode.
pub struct Variant {
    pub kind: &'static str,
    pub episode: Episode,
}

/// The variants of `family`; each episode numbered `index` (they run one at a
/// time) with the parts the sequence step of its kind would give it.
pub fn variants(
    cell: &CellConfig,
    planner: &EpisodePlanner,
    family: u32,
    index: u32,
) -> Vec<Variant> {
    let (w, h) = (cell.grid.width, cell.grid.height);
    let base = generator::family_base(cell, family);
    let mut rng = SplitMix64::new(cell.seed).fork(0xBE7C_0000 + family as u64);
    let direction = rng.below(4);
    let step_of = |kind: SequenceStep| {
        cell.scenario
            .sequence
            .iter()
            .position(|&s| s == kind)
            .unwrap_or(0) as u32
    };
    let info = |kind, shift, angle_deg, reshaped_cells| VariantInfo {
        family,
        kind,
        shift,
        angle_deg,
        reshaped_cells,
    };
    let mut out = Vec::new();
    let mut push = |name, step, layout, info| {
        out.push(Variant {
            kind: name,
            episode: planner.episode_of(index, step_of(step), layout, info),
        })
    };
    for (name, d) in [("shift-1", 1), ("shift-2", 2)] {
        let (dx, dy) = [(d, 0), (-d, 0), (0, d), (0, -d)][direction];
        let t = Transform {
            dx,
            dy,
            ..Default::default()
        };
        push(
            name,
            SequenceStep::Shift,
            base.transformed(&t, w, h),
            info(VariantKind::Shift, (dx, dy), 0, 0),
        );
    }
    let angle = rng.range_i32(5, 20) * if rng.chance(0.5) { 1 } else { -1 };
    let t = Transform {
        angle_deg: angle as f64,
        ..Default::default()
    };
    push(
        "rotate",
        SequenceStep::Rotate,
        base.transformed(&t, w, h),
        info(VariantKind::Rotate, (0, 0), angle, 0),
    );
    let mut reshaped = base.clone();
    let cells = generator::reshape(&mut rng, &mut reshaped);
    push(
        "reshape",
        SequenceStep::Reshape,
        reshaped,
        info(VariantKind::Reshape, (0, 0), 0, cells),
    );
    let t = Transform {
        quarter_turns: 1,
        ..Default::default()
    };
    push(
        "rot90",
        SequenceStep::Rot90,
        base.transformed(&t, w, h),
        info(VariantKind::Rot90, (0, 0), 90, 0),
    );
    out
}
