//! A robot that solved a structure does its shifted variant in the next episode
//! with fewer actions and no more faults (lockstep, fixed seeds), against the same
//! robot meeting that variant without experience of its family. (The tabula-rasa
//! robot is near the optimum already — see BENCHMARKS.md — so the margin is small;
//! two seeds together keep the comparison from resting on one layout.)

use cell_shared::config::SequenceStep;
use cell_tests::*;

/// One robot, family 0 only: `first` then `shift`, six tasks an episode; returns
/// the actions and faults of the tasks of episode 1 (the shifted variant) and
/// whether experience was used.
fn on_the_shift(test: &str, seed: u64, first: SequenceStep) -> (u32, u32, bool) {
    let cell = TestCell::one_robot(test, |c| {
        c.seed = seed;
        c.scenario.families = 1;
        c.scenario.tasks_per_episode = 6;
        c.scenario.sequence = vec![first, SequenceStep::Shift];
        c.scenario.unrelated = 0;
    });
    let s = cell.up_summary(&["--episodes", "2"]);
    let shifted: Vec<_> = s.task_records.iter().filter(|r| r.episode == 1).collect();
    assert_eq!(
        shifted.len(),
        6,
        "every task of the shifted variant is done: {s:?}"
    );
    let actions = shifted.iter().map(|r| r.actions).sum();
    let faults = shifted.iter().map(|r| r.faults).sum();
    let used = shifted.iter().any(|r| r.experience_used);
    (actions, faults, used)
}

#[test]
fn experience_of_a_structure_means_fewer_actions_on_its_shifted_variant() {
    // The control meets the same shifted variant (same tasks) after a structure of
    // another class (the base turned by 90°, which the network does not match).
    let (mut with, mut without) = ((0, 0), (0, 0));
    for seed in [7, 11] {
        let (a, f, used) = on_the_shift(&format!("learn-with-{seed}"), seed, SequenceStep::Base);
        let (ca, cf, used_control) =
            on_the_shift(&format!("learn-without-{seed}"), seed, SequenceStep::Rot90);
        assert!(
            used,
            "seed {seed}: the robot followed its plans on the variant"
        );
        assert!(
            !used_control,
            "seed {seed}: the control had no experience of the family"
        );
        with = (with.0 + a, with.1 + f);
        without = (without.0 + ca, without.1 + cf);
    }
    assert!(
        with.0 < without.0 && with.1 <= without.1,
        "actions and faults with experience {with:?}, without {without:?}"
    );
}
