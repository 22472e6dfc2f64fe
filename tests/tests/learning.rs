//! A robot that solved a structure solves a shifted variant in the next episode
//! with fewer faults (lockstep, fixed seed), against the same robot meeting that
//! variant without experience of its family.

use cell_tests::*;

/// One robot, family 0 only: `first` then `shift`; returns the faults of the
/// tasks of episode 1 (the shifted variant) and whether experience was used.
fn faults_on_the_shift(test: &str, first: &str) -> (u64, bool) {
    let cell = TestCell::one_robot(test, |t| {
        *t = t
            .replace("families = 2", "families = 1")
            .replace(
                "sequence = [\"base\", \"shift\", \"rotate\", \"reshape\", \"rot90\"]",
                &format!("sequence = [\"{first}\", \"shift\"]"),
            )
            .replace("unrelated = 2", "unrelated = 0");
    });
    let s = cell.up_summary(&["--episodes", "2"]);
    let records = s["task_records"].as_array().expect("task records").clone();
    let shifted: Vec<_> = records.iter().filter(|r| r["episode"] == 1).collect();
    assert_eq!(
        shifted.len(),
        3,
        "every task of the shifted variant is done: {s}"
    );
    let faults = shifted
        .iter()
        .map(|r| r["faults"].as_u64().unwrap_or(0))
        .sum();
    let used = shifted.iter().any(|r| r["experience_used"] == true);
    (faults, used)
}

#[test]
fn experience_of_a_structure_means_fewer_faults_on_its_shifted_variant() {
    // The control meets the same shifted variant (same tasks) after a structure of
    // another class (the base turned by 90°, which the network does not match).
    let (with, used) = faults_on_the_shift("learn-with", "base");
    let (without, used_control) = faults_on_the_shift("learn-without", "rot90");
    assert!(used, "the robot followed its plans on the variant");
    assert!(!used_control, "the control had no experience of the family");
    assert!(
        with < without,
        "faults with experience {with}, without {without}"
    );
}
