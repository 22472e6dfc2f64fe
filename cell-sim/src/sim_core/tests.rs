//! The sim's lifecycle without a process: registration, the lockstep tick, drops,
//! rollover and real time, on a hand-moved clock.

use super::*;
use cell_shared::clock::ManualClock;
use cell_shared::config::{AgentKind, HostConfig};
use std::sync::Arc;
use std::time::Duration;

/// Two robots (ids 1 and 2), no feeder or fixture agent, 2 episodes.
fn cell() -> CellConfig {
    let mut c = CellConfig::default_cell();
    c.agents.retain(|a| a.kind == AgentKind::Robot && a.id <= 2);
    c.scenario.two_robot_insertions = false;
    c.scenario.episodes = Some(2);
    c
}

fn core(cell: CellConfig) -> (SimCore, Arc<ManualClock>) {
    let clock = Arc::new(ManualClock::default());
    let mut core = SimCore::new(cell, None, Box::new(clock.clone()));
    core.take();
    (core, clock)
}

fn cmd(robot: u32, kind: CommandKind, tick: u64) -> ActuatorCmd {
    ActuatorCmd::new(Header::new(robot, 0, tick, 0), robot, kind)
}

fn node(robot: u32) -> u128 {
    1000 + robot as u128
}

/// Registers `robots` in order; returns what the last registration emitted.
fn register(core: &mut SimCore, robots: &[u32]) -> Vec<Emit> {
    let mut out = Vec::new();
    for &r in robots {
        core.command(cmd(r, CommandKind::Register, 0), node(r));
        core.commands_taken();
        out = core.take();
    }
    out
}

/// Every robot's no-op for the current tick.
fn noops(core: &mut SimCore, robots: &[u32]) -> Vec<Emit> {
    let tick = core.tick();
    for &r in robots {
        core.command(cmd(r, CommandKind::Noop, tick), node(r));
    }
    core.commands_taken();
    core.take()
}

fn feedback(out: &[Emit]) -> Vec<(u32, Outcome, u8)> {
    out.iter()
        .filter_map(|e| match e {
            Emit::Feedback(f) => Some((f.robot, f.outcome().expect("a known outcome"), f.detail)),
            _ => None,
        })
        .collect()
}

fn states(out: &[Emit]) -> Vec<SimState> {
    out.iter()
        .filter_map(|e| match e {
            Emit::State(s) => Some(*s),
            _ => None,
        })
        .collect()
}

#[test]
fn it_waits_for_every_agent_then_starts_the_first_episode() {
    let (mut core, _) = core(cell());
    let out = register(&mut core, &[2]);
    assert_eq!(feedback(&out), vec![(2, Outcome::Registered, 0)]);
    assert_eq!(states(&out)[0].phase(), Some(SimPhase::Waiting));
    assert_eq!(core.phase(), SimPhase::Waiting);
    let out = register(&mut core, &[1]);
    // The answer, then the episode: map, truth, state.
    let kinds: Vec<&str> = out
        .iter()
        .map(|e| match e {
            Emit::Feedback(_) => "feedback",
            Emit::Map(..) => "map",
            Emit::Truth(_) => "truth",
            Emit::Structure(..) => "structure",
            Emit::Sensor(_) => "sensor",
            Emit::State(_) => "state",
            _ => "other",
        })
        .collect();
    assert_eq!(
        kinds,
        vec!["feedback", "map", "structure", "truth", "sensor", "state"]
    );
    // The structure says voxel by voxel what the top view flattens.
    let (map, columns) = match (&out[1], &out[2]) {
        (Emit::Map(m, cells), Emit::Structure(h, payload)) => {
            assert_eq!(
                (h.width, h.height, h.map_seq),
                (m.width, m.height, m.map_seq)
            );
            (
                cells.clone(),
                h.columns(payload).expect("a whole structure"),
            )
        }
        other => panic!("map and structure expected, got {other:?}"),
    };
    let flat: Vec<u8> = columns.iter().map(|&c| u8::from(c != 0)).collect();
    assert_eq!(flat, map);
    assert!(
        columns.iter().any(|&c| c != 0 && c != 1),
        "heights beyond the floor level"
    );
    assert_eq!(core.phase(), SimPhase::Running);
    assert_eq!(states(&out)[0].episode_tick, 0);
}

#[test]
fn it_starts_without_an_agent_that_never_registers() {
    let c = cell();
    let timeout = c.clock.register_timeout_ms;
    let (mut core, clock) = core(c);
    register(&mut core, &[1]);
    clock.advance(Duration::from_millis(timeout - 1));
    core.timer();
    assert_eq!(core.phase(), SimPhase::Waiting, "not yet");
    clock.advance(Duration::from_millis(1));
    core.timer();
    assert_eq!(core.phase(), SimPhase::Running);
    assert_eq!(core.registered(), vec![1]);
}

#[test]
fn a_lockstep_tick_waits_for_every_command_and_answers_in_id_order() {
    let (mut core, _) = core(cell());
    register(&mut core, &[1, 2]);
    core.command(cmd(2, CommandKind::Noop, 0), node(2));
    core.commands_taken();
    assert!(core.take().is_empty(), "robot 1 is missing");
    core.command(cmd(1, CommandKind::Noop, 0), node(1));
    core.commands_taken();
    let out = core.take();
    assert_eq!(
        feedback(&out),
        vec![(1, Outcome::Ok, 0), (2, Outcome::Ok, 0)],
        "id order, whatever the arrival order"
    );
    assert!(matches!(out[2], Emit::Digest { tick: 1, .. }));
    assert!(
        matches!(out[3], Emit::Sensor(s) if s.header.tick == 1),
        "the sensor before the state"
    );
    assert_eq!(states(&out)[0].header.tick, 1);
}

#[test]
fn a_command_for_another_tick_or_a_second_one_is_rejected() {
    let (mut core, _) = core(cell());
    register(&mut core, &[1, 2]);
    core.command(cmd(1, CommandKind::Noop, 5), node(1));
    core.command(cmd(2, CommandKind::Noop, 0), node(2));
    core.command(cmd(2, CommandKind::Noop, 0), node(2));
    let out = core.take();
    assert_eq!(
        feedback(&out),
        vec![
            (1, Outcome::Rejected, RejectReason::WrongTick as u8),
            (2, Outcome::Rejected, RejectReason::Duplicate as u8)
        ]
    );
}

#[test]
fn a_silent_agent_is_dropped_after_the_stall_timeout_and_told_so() {
    let c = cell();
    let stall = c.clock.stall_timeout_ms;
    let (mut core, clock) = core(c);
    register(&mut core, &[1, 2]);
    core.command(cmd(1, CommandKind::Noop, 0), node(1));
    core.commands_taken();
    core.take();
    clock.advance(Duration::from_millis(stall));
    core.timer();
    let out = core.take();
    assert_eq!(
        feedback(&out)[0],
        (2, Outcome::Rejected, RejectReason::NotRegistered as u8)
    );
    assert_eq!(core.registered(), vec![1]);
    assert_eq!(core.tick(), 1, "the tick went on without it");
    assert!(!core.world().robots[1].registered);
}

#[test]
fn an_agent_whose_node_died_is_dropped_at_once_one_unseen_twice() {
    let (mut core, _) = core(cell());
    register(&mut core, &[1, 2]);
    let alive = |r: u32| NodeInfo {
        id: node(r),
        name: format!("robot-{r}"),
        pid: None,
        alive: true,
    };
    let dead = NodeInfo {
        alive: false,
        ..alive(2)
    };
    core.nodes_seen(&[alive(1), dead]);
    assert_eq!(core.registered(), vec![1], "a dead node drops its agent");
    assert_eq!(
        feedback(&core.take()),
        vec![(2, Outcome::Rejected, RejectReason::NotRegistered as u8)]
    );
    let out = register(&mut core, &[2]);
    assert_eq!(feedback(&out), vec![(2, Outcome::Registered, 0)]);
    core.nodes_seen(&[alive(1)]);
    assert_eq!(
        core.registered(),
        vec![1, 2],
        "one sweep without it is not enough"
    );
    core.nodes_seen(&[alive(1)]);
    assert_eq!(core.registered(), vec![1]);
}

#[test]
fn an_episode_ends_at_its_tick_limit_and_the_last_one_leaves_the_cell_idle() {
    let mut c = cell();
    c.scenario.max_ticks_per_episode = 3;
    let (mut core, _) = core(c);
    register(&mut core, &[1, 2]);
    let mut ends = Vec::new();
    let mut maps = 0;
    for _ in 0..6 {
        for e in noops(&mut core, &[1, 2]) {
            match e {
                Emit::EpisodeOver { episode } => ends.push(episode),
                Emit::Map(h, _) => maps += h.episode + 1,
                _ => {}
            }
        }
    }
    assert_eq!(ends, vec![0, 1]);
    assert_eq!(maps, 2, "the second episode's map went out");
    assert_eq!(core.phase(), SimPhase::Finished);
    assert!(noops(&mut core, &[1, 2])
        .iter()
        .all(|e| matches!(e, Emit::Feedback(f) if f.outcome() == Some(Outcome::Rejected))));
}

#[test]
fn a_robot_that_registers_again_gets_the_map_and_the_state() {
    let (mut core, _) = core(cell());
    register(&mut core, &[1, 2]);
    noops(&mut core, &[1, 2]);
    let out = register(&mut core, &[2]);
    assert!(matches!(out[0], Emit::Feedback(f) if f.outcome() == Some(Outcome::Registered)));
    assert!(matches!(out[1], Emit::Map(..)));
    assert_eq!(states(&out)[0].header.tick, 1);
}

#[test]
fn in_real_time_the_timer_ticks_and_a_later_command_replaces_an_earlier_one() {
    let mut c = cell();
    c.clock.mode = ClockMode::Realtime;
    let (mut core, _) = core(c);
    register(&mut core, &[1, 2]);
    core.command(cmd(1, CommandKind::Grasp, 0), node(1));
    core.command(cmd(1, CommandKind::Noop, 0), node(1));
    core.commands_taken();
    assert!(core.take().is_empty(), "the clock, not the commands, ticks");
    core.timer();
    let out = core.take();
    assert_eq!(feedback(&out), vec![(1, Outcome::Ok, 0)], "the no-op, once");
    assert_eq!(core.tick(), 1);
}

#[test]
fn in_real_time_an_agent_on_another_host_silent_past_the_stall_timeout_is_dropped() {
    let mut c = cell();
    c.clock.mode = ClockMode::Realtime;
    c.hosts = vec![
        HostConfig {
            name: "main".into(),
            agents: vec![],
            ..Default::default()
        },
        HostConfig {
            name: "arm".into(),
            agents: vec![2],
            ..Default::default()
        },
    ];
    let stall = Duration::from_millis(c.clock.stall_timeout_ms);
    let (mut core, clock) = core(c);
    register(&mut core, &[1, 2]);
    clock.advance(stall / 2);
    core.command(cmd(2, CommandKind::Noop, 0), node(2));
    core.timer();
    core.take();
    // Robot 1 is judged by its node here; robot 2, on the other host, by what it sends.
    clock.advance(stall / 2);
    core.timer();
    assert_eq!(
        core.registered(),
        vec![1, 2],
        "robot 2 was heard {:?} ago",
        stall / 2
    );
    clock.advance(stall / 2);
    core.timer();
    assert_eq!(core.registered(), vec![1], "robot 2 silent for {stall:?}");
    assert!(feedback(&core.take()).contains(&(
        2,
        Outcome::Rejected,
        RejectReason::NotRegistered as u8
    )));
}

#[test]
fn commands_from_strangers_or_of_another_version_are_counted_not_answered() {
    let (mut core, _) = core(cell());
    register(&mut core, &[1, 2]);
    core.command(cmd(77, CommandKind::Noop, 0), 1);
    let mut old = cmd(1, CommandKind::Noop, 0);
    old.header.contract_version = 0;
    core.command(old, node(1));
    assert!(core.take().is_empty());
    let out = noops(&mut core, &[1, 2]);
    assert_eq!(states(&out)[0].frames_ignored, 2);
}

#[test]
fn a_done_task_has_its_optimum_from_where_its_robot_was_when_the_part_came() {
    // Robot 1 starts on part 0, right above the insertion point: grasp, down,
    // insert is the least it can do, far less than from a robot home.
    let c = cell();
    let (fx, fy) = (c.fixture.x, c.fixture.y);
    let mut ep = EpisodePlanner::new(&c, None).episode(0);
    let p = &mut ep.world.parts[0];
    p.pos = Some((fx, fy, 2));
    p.need = crate::requirement::Requirement::open(0, false);
    p.needs_hold = false;
    for (i, q) in ep.world.parts.iter_mut().enumerate() {
        q.order = i as u8;
    }
    ep.world.robots[0].pos = (fx, fy, 2);
    let clock = Arc::new(ManualClock::default());
    let mut core = SimCore::new(c, None, Box::new(clock.clone())).playing_episode(ep);
    core.take();
    let truths = |out: &[Emit]| -> Vec<SimTruth> {
        out.iter()
            .filter_map(|e| match e {
                Emit::Truth(t) => Some(*t),
                _ => None,
            })
            .collect()
    };
    let first = truths(&register(&mut core, &[1, 2]));
    assert!(
        first[0].optimal_actions[0] > 3,
        "{:?}",
        first[0].optimal_actions
    );
    let mut out = Vec::new();
    for c1 in [
        ActuatorCmd::new(Header::default(), 1, CommandKind::Grasp),
        ActuatorCmd::moving(Header::default(), 1, [0, 0, -1]),
        ActuatorCmd::new(Header::default(), 1, CommandKind::Insert).with_arg(0),
    ] {
        let tick = core.tick();
        let mut c1 = c1;
        c1.header = Header::new(1, 0, tick, 0);
        core.command(c1, node(1));
        core.command(cmd(2, CommandKind::Noop, tick), node(2));
        core.commands_taken();
        out = core.take();
    }
    assert_eq!(feedback(&out)[0].1, Outcome::Inserted);
    let again = truths(&out);
    assert_eq!(again.len(), 1, "the truth again, once the task is done");
    assert_eq!(again[0].optimal_actions[0], 3);
    assert_eq!(again[0].optimal_actions[1], first[0].optimal_actions[1]);
}
