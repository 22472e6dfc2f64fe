//! A cell over two hosts on this machine: robot 3 and the fixture in an
//! iceoryx2 domain of their own, joined to the first host's by the link
//! (`cell-link`, built by `scripts/build-link`).

use cell_shared::config::HostConfig;
use cell_shared::frames::{ActuatorCmd, Collab};
use cell_tests::*;
use cell_tools::up::policy::EndReason;

fn two_hosts(test: &str) -> TestCell {
    TestCell::with_cell(test, |c| {
        c.hosts = vec![
            HostConfig {
                name: "main".into(),
                agents: vec![],
            },
            HostConfig {
                name: "vision".into(),
                agents: vec![3, 9],
            },
        ];
    })
}

#[test]
fn a_cell_over_two_hosts_does_every_task_and_the_first_host_records_the_other() {
    let cell = two_hosts("hosts");
    assert_eq!(cell.prefixes().len(), 2, "a domain a host");
    let s = cell.up_summary(&["--episodes", "2"]);
    assert_eq!(s.ended, EndReason::Episodes);
    assert_eq!(s.tasks_total, 6);
    assert_eq!(s.tasks_done, s.tasks_total, "every task done: {s:?}");
    let robot3 = &s.agents["robot-3"];
    assert!(
        robot3.actions > 0,
        "robot 3 acted from the other host: {s:?}"
    );
    // The recorder, on the first host, has what the other host's agents sent.
    let rec = cell.recording();
    for sender in [3, 9] {
        assert!(
            frames::<Collab>(&rec, "collab")
                .iter()
                .any(|c| c.header.sender == sender),
            "collaboration frames of agent {sender} crossed"
        );
        assert!(
            frames::<ActuatorCmd>(&rec, "actuator/cmd")
                .iter()
                .any(|c| c.header.sender == sender),
            "commands of agent {sender} crossed"
        );
    }
    // Both links ran as the cell's children, and nothing of either domain is left.
    let pids = run_pids(&cell);
    for link in ["link-main", "link-vision"] {
        assert!(pids.iter().any(|(n, _)| n == link), "{link} in {pids:?}");
    }
    cell.assert_nothing_left();
}
