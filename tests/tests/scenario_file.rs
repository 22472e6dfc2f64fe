//! A cell whose `scenario.file` names a structure of one's own, with what the
//! grid cannot say (an opening, a roofed pocket, how each part goes in, the
//! order), runs with `cellctl up` to its end; the second run of the structure
//! uses what the first taught the robot.

use cell_shared::config::{AgentKind, GridConfig, Role};
use cell_tests::*;

const ROOM: &str = include_str!("../scenarios/room.txt");

#[test]
fn a_scenario_file_with_openings_pockets_and_procedures_runs_to_its_end() {
    let cell = TestCell::with_cell("scenfile", |c| {
        c.agents
            .retain(|a| a.id == 1 || a.kind == AgentKind::Fixture);
        c.agents[0].roles = vec![Role::Leader];
        c.agents[0].home = Some([0, 0]);
        c.grid = GridConfig {
            width: 12,
            height: 8,
            z_levels: 4,
        };
        c.fixture.x = 10;
        c.fixture.y = 4;
        c.scenario.two_robot_insertions = false;
        c.scenario.file = Some("room.txt".into());
        c.scenario.max_ticks_per_episode = 20_000;
    });
    std::fs::write(cell.dir.join("room.txt"), ROOM).expect("scenario file");
    let s = cell.up_summary(&["--episodes", "2"]);
    assert_eq!(s.task_records.len(), 4, "every task of both runs: {s:?}");
    for r in &s.task_records {
        let ratio = r.actions_vs_optimal.expect("the optimum is known");
        assert!(ratio >= 1.0, "no task beats the sim's optimum: {r:?}");
    }
    // Part 1 goes in first (the file's order); the second episode is the same
    // structure, done with experience and fewer actions.
    let first: Vec<_> = s.task_records.iter().filter(|r| r.episode == 0).collect();
    let second: Vec<_> = s.task_records.iter().filter(|r| r.episode == 1).collect();
    assert_eq!(first[0].part, 1, "{first:?}");
    let actions =
        |rs: &[&cell_tools::summary::TaskRecord]| rs.iter().map(|r| r.actions).sum::<u32>();
    assert!(second.iter().any(|r| r.experience_used), "{second:?}");
    assert!(
        actions(&second) < actions(&first),
        "with experience {second:?}, without {first:?}"
    );
}
