//! The sim's optimum is a lower bound on every task a robot does: counted from
//! where the robot that did the task was when its part became available, no
//! task of the default cell (hidden world, three robots and a feeder) takes
//! fewer actions than it says.

use cell_shared::config::{CellConfig, WorldKind};
use cell_tools::harness::Harness;
use std::collections::BTreeMap;

#[test]
fn no_task_beats_the_sims_optimum() {
    for (seed, world) in [
        (1, WorldKind::Hidden),
        (2, WorldKind::Hidden),
        (3, WorldKind::Open),
    ] {
        let mut cell = CellConfig::default_cell();
        cell.seed = seed;
        cell.scenario.world = world;
        cell.scenario.episodes = Some(5);
        let mut h = Harness::new(&cell).expect("harness");
        h.run(10_000_000).expect("runs");
        // The last truth of each episode holds the optimum of every task done.
        let truth: BTreeMap<u32, _> = h.record.truth.iter().map(|t| (t.episode, *t)).collect();
        assert!(!h.record.metrics.is_empty());
        for m in &h.record.metrics {
            let optimal = truth[&m.episode].optimal_actions[m.part as usize];
            assert!(
                optimal > 0 && m.actions >= optimal,
                "seed {seed} {world:?}: episode {} part {}: {} actions, optimum {optimal}",
                m.episode,
                m.part,
                m.actions
            );
        }
    }
}
