//! The social layer across real processes: each rule of the organization checked on
//! a recording of a running cell (robots, feeder, fixture, recorder), and the
//! redundancy of the contract net and the election under SIGKILL.

use cell_shared::config::{
    CellConfig, ClockMode, OrganizationForm, RestartPolicy, Role, RuleConfig,
};
use cell_shared::frames::*;
use cell_tests::*;
use std::process::Stdio;
use std::time::Duration;

/// Real-time cells need the machine's 2 cores: one of them at a time.
static ONE_CELL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_CELL.lock().unwrap_or_else(|p| p.into_inner())
}

/// The fixture agent of the default cell.
const FIXTURE: u32 = 9;

/// The default cell in real time (100 Hz, where the recorder loses nothing) with
/// `edit` applied, run for `episodes`; returns the summary and the recording.
fn run(
    test: &str,
    episodes: &str,
    edit: impl FnOnce(&mut CellConfig),
) -> (Summary, Vec<Recorded>, TestCell) {
    let cell = TestCell::with_cell(test, |c| {
        realtime_100hz(c);
        edit(c);
    });
    let s = cell.up_summary(&["--episodes", episodes]);
    let rec = cell.recording();
    (s, rec, cell)
}

fn status(t: &TaskState) -> Option<TaskStatus> {
    TaskStatus::from_code(t.status)
}

#[test]
fn the_rules_of_the_organization_hold_in_a_run_of_the_default_cell() {
    let _one = one_at_a_time();
    let (s, rec, cell) = run("social", "3", |_| {});
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    assert_eq!(cell.record_summary().lost, 0, "the recording is whole");
    let collab = messages(&rec);
    let from = |c: &Collab| c.header.sender;

    // Only the leader calls for proposals; robot 3 (follower, helper, opponent:
    // none may initiate) answers but never calls.
    let callers: std::collections::BTreeSet<u32> = collab
        .iter()
        .filter(|(_, m)| *m == Message::CallForProposals)
        .map(|(c, _)| from(c))
        .collect();
    assert_eq!(
        callers.into_iter().collect::<Vec<_>>(),
        vec![1],
        "only the leader calls"
    );
    assert!(
        collab
            .iter()
            .any(|(c, m)| from(c) == 3 && matches!(m, Message::Propose { .. })),
        "robot 3 bids"
    );
    for (c, m) in collab.iter().filter(|(c, _)| from(c) == 3) {
        assert!(
            !m.kind().initiates(),
            "robot 3 may not initiate, yet sent {m:?} ({c:?})"
        );
    }

    // Each two-robot insertion is held by the robot the fixture accepted after
    // its request for help, and inserted by another.
    let states: Vec<SimState> = frames(&rec, "sim/state");
    let sensors: Vec<FixtureSensor> = frames(&rec, "fixture/sensor");
    let requests = collab
        .iter()
        .filter(|(c, m)| from(c) == FIXTURE && *m == Message::RequestHelp(Help::Hold))
        .count();
    assert!(requests > 0, "the fixture asked for holders");
    // A call for a task goes first to the fixture's crew (group 1); only a call
    // again goes to all.
    let mut crew_called = std::collections::BTreeSet::new();
    for (c, _) in collab
        .iter()
        .filter(|(c, m)| from(c) == FIXTURE && *m == Message::RequestHelp(Help::Hold))
        .filter(|(c, _)| c.to == BROADCAST)
    {
        match c.group {
            1 => crew_called.insert(c.task),
            0 => {
                assert!(
                    crew_called.contains(&c.task),
                    "task {}: its crew first",
                    c.task
                );
                true
            }
            g => panic!("a call to group {g}, not the crew"),
        };
    }
    assert!(!crew_called.is_empty(), "the crew was called");
    let feedback: Vec<ActuatorFeedback> = frames(&rec, "actuator/feedback");
    let mut held = 0;
    for f in feedback
        .iter()
        .filter(|f| f.outcome() == Some(Outcome::Inserted))
    {
        // The state the inserting robot acted on shows who held.
        let Some(before) = states.iter().find(|s| s.header.tick == f.header.tick) else {
            continue;
        };
        let part = f.other as u8;
        let needs_hold = sensors
            .iter()
            .any(|s| s.header.tick == f.header.tick && s.needs_hold(part));
        if !needs_hold {
            continue;
        }
        let task = task_id(before.episode, part);
        let accepted: Vec<u32> = collab
            .iter()
            .filter(|(c, m)| {
                from(c) == FIXTURE && matches!(m, Message::Accept { .. }) && c.task == task
            })
            .map(|(c, _)| c.to)
            .collect();
        let holder = *accepted
            .last()
            .unwrap_or_else(|| panic!("no holder accepted for task {task}"));
        assert!(
            collab.iter().any(|(c, m)| from(c) == holder
                && matches!(m, Message::OfferHelp { .. })
                && c.task == task
                && c.to == FIXTURE),
            "the holder {holder} answered the request for task {task}"
        );
        let holders: Vec<u32> = before
            .robots()
            .iter()
            .filter(|r| r.holds_fixture == 1)
            .map(|r| r.id)
            .collect();
        assert!(
            holders.contains(&holder),
            "robot {holder} held task {task}: {holders:?}"
        );
        assert_ne!(f.robot, holder, "another robot inserted task {task}");
        held += 1;
    }
    assert_eq!(held, 3, "one two-robot insertion an episode");

    // Roles differ: only a helper offers to hold. Robot 1 (leader, teacher)
    // heard every request for help and never answered one; the helpers did.
    let helpers: Vec<u32> = cell
        .config()
        .robots()
        .filter(|a| a.roles.contains(&Role::Helper))
        .map(|a| a.id)
        .collect();
    assert!(!helpers.contains(&1), "robot 1 is no helper: {helpers:?}");
    let offers: Vec<u32> = collab
        .iter()
        .filter(|(_, m)| matches!(m, Message::OfferHelp { .. }))
        .map(|(c, _)| from(c))
        .collect();
    assert!(!offers.is_empty(), "helpers offered to hold");
    assert!(
        offers.iter().all(|id| helpers.contains(id)),
        "only helpers offer: {offers:?} (helpers {helpers:?})"
    );
    let hold_calls: std::collections::BTreeSet<u32> = collab
        .iter()
        .filter(|(c, m)| from(c) == FIXTURE && *m == Message::RequestHelp(Help::Hold))
        .map(|(c, _)| c.task)
        .collect();
    assert!(
        !collab.iter().any(|(c, m)| from(c) == 1
            && c.to == FIXTURE
            && hold_calls.contains(&c.task)
            && matches!(m, Message::OfferHelp { .. } | Message::Refuse)),
        "robot 1 never answered a request for help"
    );
    let heard = &s.social["agent-1"].heard_from;
    assert!(
        heard.get("agent-9").is_some_and(|&n| n > 0),
        "robot 1 heard the fixture: {heard:?}"
    );
    let held_by_helpers: u32 = helpers
        .iter()
        .map(|id| s.social[&format!("agent-{id}")].helped)
        .sum();
    assert!(
        held_by_helpers >= 1,
        "the summary counts the holds: {:?}",
        s.social
    );

    // A jam ends after the fixture's advice is accepted: for every misfit, the
    // fixture advised the carrier, which accepted, and the part went in after.
    let mut jams = 0;
    for j in feedback.iter().filter(|f| {
        f.outcome() == Some(Outcome::Jammed)
            && JamReason::from_code(f.detail) == Some(JamReason::Misfit)
    }) {
        let (robot, part, t) = (j.robot, j.holding, j.header.tick);
        let Some(ep) = states
            .iter()
            .find(|s| s.header.tick >= t)
            .map(|s| s.episode)
        else {
            continue;
        };
        let task = task_id(ep, part);
        let advice = collab
            .iter()
            .find(|(c, m)| {
                from(c) == FIXTURE
                    && matches!(m, Message::RequestHelp(h) if *h != Help::Hold)
                    && c.to == robot
                    && c.task == task
                    && c.header.tick >= t
            })
            .unwrap_or_else(|| {
                panic!("no advice for robot {robot}'s jam of task {task} at tick {t}")
            });
        let accept = collab
            .iter()
            .find(|(c, m)| {
                from(c) == robot
                    && matches!(m, Message::Accept { .. })
                    && c.to == FIXTURE
                    && c.task == task
                    && c.header.tick >= advice.0.header.tick
            })
            .unwrap_or_else(|| panic!("robot {robot} did not accept the advice for task {task}"));
        assert!(
            feedback.iter().any(|f| f.robot == robot
                && f.outcome() == Some(Outcome::Inserted)
                && f.other == part as u32
                && f.header.tick >= accept.0.header.tick),
            "task {task} went in after the advice was accepted"
        );
        jams += 1;
    }
    assert!(jams >= 1, "misaligned and tight parts jammed at least once");

    // Inhibition stops the carrier of a later part near the fixture: in the
    // ticks after an inhibition (and before any excitation) it does nothing, and
    // no robot ever tried to insert out of order.
    let cmds: Vec<ActuatorCmd> = frames(&rec, "actuator/cmd");
    let mut stopped = 0;
    for (i, _) in collab
        .iter()
        .filter(|(c, m)| from(c) == FIXTURE && matches!(m, Message::Inhibit { .. }))
    {
        let (robot, t) = (i.to, i.header.tick);
        let excited = collab.iter().any(|(c, m)| {
            matches!(m, Message::Excite { .. })
                && c.to == robot
                && (t..t + 6).contains(&c.header.tick)
        });
        if excited {
            continue;
        }
        let after: Vec<Option<CommandKind>> = cmds
            .iter()
            .filter(|c| c.header.sender == robot && (t + 3..=t + 5).contains(&c.header.tick))
            .map(|c| CommandKind::from_code(c.kind))
            .collect();
        assert!(
            after.iter().all(|&k| k == Some(CommandKind::Noop)),
            "robot {robot} inhibited at tick {t} went on: {after:?}"
        );
        stopped += !after.is_empty() as u32;
    }
    assert!(stopped >= 1, "a carrier was inhibited and stopped");
    assert!(
        !feedback.iter().any(|f| f.outcome() == Some(Outcome::Jammed)
            && JamReason::from_code(f.detail) == Some(JamReason::OutOfOrder)),
        "no insertion out of order"
    );
    cell.assert_nothing_left();
}

#[test]
fn an_out_of_range_helper_does_not_act_on_a_help_request_and_counts_the_drop() {
    let _one = one_at_a_time();
    // Robot 3 is only a helper, and helpers listen 3 cells far: it waits far
    // from the fixture (at (16, 1)). Robot 1 helps too, from a home by the
    // fixture, so that a part robot 2 carries has a holder in range (and a call
    // seldom has to go cell-wide, the one way robot 3 could hear it).
    let (s, rec, _cell) = run("range", "2", |c| {
        for a in c.agents.iter_mut() {
            match a.id {
                3 => {
                    a.roles = vec![Role::Helper];
                    a.home = Some([16, 1]);
                }
                1 => {
                    a.roles.push(Role::Helper);
                    a.home = Some([28, 4]);
                }
                _ => {}
            }
        }
        c.social.rules.insert(
            Role::Helper.name().into(),
            RuleConfig {
                range: Some(3),
                ..c.social.rule(Role::Helper)
            },
        );
    });
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    let collab = messages(&rec);
    assert!(
        collab
            .iter()
            .any(|(c, m)| c.header.sender == FIXTURE && matches!(m, Message::RequestHelp(_))),
        "help was asked for"
    );
    // Only a call that went cell-wide (nobody in reach answered) could reach it.
    for (c, m) in collab
        .iter()
        .filter(|(c, _)| c.header.sender == 3 && c.to == FIXTURE)
    {
        assert_eq!(
            c.flags, CELL_WIDE,
            "robot 3 answered a call in range only: {m:?}"
        );
    }
    let last = frames::<SocialState>(&rec, "agent/social")
        .into_iter()
        .rfind(|f| f.header.sender == 3)
        .expect("robot 3's social state");
    assert!(
        last.dropped[DropReason::OutOfRange as usize] > 0,
        "robot 3 counted what it dropped: {last:?}"
    );
}

/// A follower that is no helper (robot 3 of the default cell, its helper role
/// taken away, still in the fixture's crew) hears the fixture's calls for a
/// holder to its group and never offers: its rules do not let it; robot 2, the
/// crew's helper, does.
#[test]
fn a_follower_never_answers_a_help_request() {
    let _one = one_at_a_time();
    let (s, rec, _cell) = run("follower", "3", |c| {
        let robot = c.agents.iter_mut().find(|a| a.id == 3).expect("robot 3");
        robot.roles = vec![Role::Follower, Role::Opponent];
        assert_eq!(robot.groups, vec![1], "robot 3 is in the fixture's crew");
    });
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    let collab = messages(&rec);
    let calls = collab
        .iter()
        .filter(|(c, m)| c.header.sender == FIXTURE && *m == Message::RequestHelp(Help::Hold))
        .filter(|(c, _)| c.to == BROADCAST && (c.group == 1 || c.group == 0))
        .count();
    assert!(calls > 0, "the fixture called its crew for a holder");
    let offers = |robot: u32| {
        collab
            .iter()
            .filter(|(c, m)| c.header.sender == robot && matches!(m, Message::OfferHelp { .. }))
            .count()
    };
    assert_eq!(offers(3), 0, "the follower offered to hold");
    assert!(offers(2) > 0, "the helper offers");
}

#[test]
fn the_flat_team_does_every_task_with_no_leader_no_contract_net_and_no_roles() {
    let _one = one_at_a_time();
    let (s, rec, _cell) = run("flat", "2", |c| {
        c.social.organization = OrganizationForm::Flat;
    });
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    let collab = messages(&rec);
    assert!(
        !collab
            .iter()
            .any(|(_, m)| matches!(m, Message::CallForProposals | Message::Evaluation { .. })),
        "nobody called for proposals or judged"
    );
    // No roles: robot 1, the default cell's teacher, teaches nothing here.
    let taught = rec
        .iter()
        .filter(|r| r.topic.ends_with("collab/experience"))
        .count();
    assert_eq!(taught, 0, "nobody taught");
    let peer = Role::Follower.bit() | Role::Helper.bit();
    for f in frames::<SocialState>(&rec, "agent/social") {
        assert_eq!(f.leading, 0, "agent {} led", f.header.sender);
        if (1..=3).contains(&f.header.sender) {
            assert_eq!(f.roles, peer, "robot {} is a peer", f.header.sender);
        }
    }
    let inserted_by: std::collections::BTreeSet<u32> = frames::<SimState>(&rec, "sim/state")
        .iter()
        .flat_map(|st| {
            st.tasks()
                .iter()
                .filter(|t| status(t) == Some(TaskStatus::Inserted))
                .map(|t| t.by)
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(
        inserted_by.len() > 1,
        "the robots shared the parts: {inserted_by:?}"
    );
}

/// The bench's teaching cell on `seed` (its name and clock the test's), with
/// `edit` applied.
fn teaching_test_cell(test: &str, seed: u64, edit: impl FnOnce(&mut CellConfig)) -> TestCell {
    TestCell::with_cell(test, |c| {
        let (name, clock) = (c.name.clone(), c.clock);
        *c = cell_tools::bench::social::teaching_cell(seed, true);
        (c.name, c.clock) = (name, clock);
        edit(c);
    })
}

/// The agents that called for proposals: the leaders of the run.
fn leaders(collab: &[(Collab, Message)]) -> std::collections::BTreeSet<u32> {
    collab
        .iter()
        .filter(|(_, m)| *m == Message::CallForProposals)
        .map(|(c, _)| c.header.sender)
        .collect()
}

/// The highest `count` of `robot`'s social frames before `tick` (0 with none).
fn count_before(
    social: &[SocialState],
    robot: u32,
    tick: u64,
    count: impl Fn(&SocialState) -> u32,
) -> u32 {
    social
        .iter()
        .filter(|f| f.header.sender == robot && f.header.tick < tick)
        .map(count)
        .max()
        .unwrap_or(0)
}

/// The bench's teaching cell (`cellctl bench social --ablate`: 4 robots, robots 3
/// and 4 opponents, six episodes of one family) on seed 3, in lockstep, with the
/// roles as they are or switched off (every robot may criticize). Every criticism
/// is about a task its critic lost, below the price it lost at; the summary counts
/// each one sent and each one the leader took (an award at the price the critic
/// named), whose task the critic then did. Returns the critics and how many won.
/// (Lockstep makes the run the same every time; another world may need another
/// seed.)
fn criticism_in_the_teaching_cell(test: &str, roles: bool) -> (Vec<u32>, usize) {
    let cell = teaching_test_cell(test, 3, |c| c.social.roles = roles);
    let s = cell.up_summary(&["--episodes", "6"]);
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    let collab = messages(&cell.recording());
    let leaders = leaders(&collab);
    let mut critics = Vec::new();
    let mut won = 0;
    // Frames of one tick from different publishers are recorded in no set order:
    // what came before or after is told by the tick (lockstep: an answer comes on
    // the next one).
    for (f, m) in &collab {
        let Message::Criticize { cost } = *m else {
            continue;
        };
        let critic = f.header.sender;
        critics.push(critic);
        // It lost the task to the leader's award before, at a price above this.
        let lost_at = collab
            .iter()
            .filter(|(r, _)| r.header.tick < f.header.tick && r.task == f.task && r.to == critic)
            .filter(|(r, _)| leaders.contains(&r.header.sender))
            .filter_map(|(r, m)| match m {
                Message::Reject {
                    price,
                    cancel: false,
                } => Some((r.header.tick, *price)),
                _ => None,
            })
            .max_by_key(|(tick, _)| *tick)
            .map(|(_, price)| price);
        assert!(
            lost_at.is_some_and(|p| cost < p),
            "robot {critic} criticized task {} at {cost}, having lost it at {lost_at:?}",
            f.task
        );
        // Given the task, on the next tick, at the price it named.
        let given = collab.iter().any(|(a, m)| {
            a.header.tick == f.header.tick + 1
                && a.task == f.task
                && a.to == critic
                && *m == Message::Accept { price: cost }
        });
        if given {
            won += 1;
            let (episode, part) = task_parts(f.task);
            let done = s
                .task_records
                .iter()
                .find(|r| r.episode == episode && r.part == part);
            assert!(
                done.is_some_and(|r| r.robot == format!("robot-{critic}")),
                "task {} won by criticism is done by robot {critic}: {done:?}",
                f.task
            );
        }
    }
    assert!(!critics.is_empty(), "criticism fires in this run");
    assert_eq!(
        s.criticism.proposed as usize,
        critics.len(),
        "each one counted"
    );
    assert_eq!(won, s.criticism.accepted as usize, "each one taken counted");
    (critics, won)
}

#[test]
fn criticism_comes_only_from_opponents_that_lost_and_each_one_is_counted() {
    let (critics, _) = criticism_in_the_teaching_cell("criticism", true);
    assert!(
        critics.iter().all(|c| [3, 4].contains(c)),
        "only the opponents criticize: {critics:?}"
    );
}

#[test]
fn criticism_that_wins_is_counted_and_its_task_is_done_by_the_critic() {
    let (_, won) = criticism_in_the_teaching_cell("criticism-all", false);
    assert!(won > 0, "with every robot an opponent, a criticism wins");
}

/// The bench's ablation cell (`cellctl bench social --ablate`, default
/// `--slow-arm 3:3`: robot 3's arm takes 3 ticks a move) on seed 1, with
/// arbitration on or off: its summary and recording.
fn slow_arm_run(test: &str, arbitration: bool) -> (Summary, Vec<Recorded>) {
    let cell = teaching_test_cell(test, 1, |c| {
        let robot = c.agents.iter_mut().find(|a| a.id == 3).expect("robot 3");
        robot.move_ticks = Some(3);
        c.social.arbitration = arbitration;
    });
    let s = cell.up_summary(&["--episodes", "6"]);
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    (s, cell.recording())
}

/// The sim refuses robot 3's moves between as `ArmBusy` (and nobody else's);
/// its reports of tasks done carry those waits (2 a move: the ticks an action
/// of it takes, measured, come to 1.5..=3) and no other robot's do; and the
/// leader weighing bids by that pace gives the slow arm fewer tasks than the
/// same cell with arbitration off, the arbiter's record deciding awards. (In
/// lockstep the runs are the same every time; another world may need another
/// seed: BENCHMARKS.md has the figures of eight.)
#[test]
fn a_slow_arms_waits_are_reported_and_its_bids_weighed_by_its_pace() {
    let (on, rec) = slow_arm_run("slow-arm", true);
    let busy: Vec<u32> = frames::<ActuatorFeedback>(&rec, "actuator/feedback")
        .iter()
        .filter(|f| f.arm_was_busy())
        .map(|f| f.robot)
        .collect();
    assert!(!busy.is_empty(), "robot 3's arm kept it waiting");
    assert!(busy.iter().all(|&r| r == 3), "only robot 3's: {busy:?}");
    let mut reports = 0;
    for (f, m) in &messages(&rec) {
        let Message::InformDone {
            actions, arm_waits, ..
        } = *m
        else {
            continue;
        };
        let robot = f.header.sender;
        if robot == 3 && actions >= 4.0 {
            let pace = (actions + arm_waits as f32) / actions;
            assert!(
                (1.5..=3.0).contains(&pace),
                "robot 3's task {}: {actions} actions, {arm_waits} waits",
                f.task
            );
            reports += 1;
        } else if robot != 3 {
            assert_eq!(arm_waits, 0, "robot {robot} has a quick arm");
        }
    }
    assert!(reports > 0, "robot 3 reported tasks with moves in them");
    let (off, _) = slow_arm_run("slow-arm-off", false);
    let by_robot_3 = |s: &Summary| {
        s.task_records
            .iter()
            .filter(|r| r.robot == "robot-3")
            .count()
    };
    assert!(
        by_robot_3(&on) < by_robot_3(&off),
        "the slow arm did {} tasks with its bids weighed, {} without",
        by_robot_3(&on),
        by_robot_3(&off)
    );
}

/// Every verdict a robot files on a plan lands on the class it gave that task's
/// own map (its `agent/metrics` account of the task), also when the verdict comes
/// while it works on a map of another class. (A verdict after a retraining of the
/// robot's recognition, the initiation, lands where its classes were filed again:
/// those are counted, not compared.)
#[test]
fn a_verdict_lands_on_the_class_of_the_tasks_map() {
    let cell = TestCell::new("verdicts");
    let s = cell.up_summary(&["--episodes", "12"]);
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    let rec = cell.recording();
    let collab = messages(&rec);
    let socials: Vec<SocialState> = frames(&rec, "agent/social");
    // How often `robot` had been retrained in its frames before `tick`.
    let retrained_before =
        |robot: u32, tick: u64| count_before(&socials, robot, tick, |x| x.retrained);
    let metrics: Vec<TaskMetrics> = frames(&rec, "agent/metrics");
    let mut before: std::collections::BTreeMap<u32, u32> = Default::default();
    let (mut filed, mut compared, mut elsewhere, mut refiled) = (0, 0, 0, 0);
    for st in &socials {
        let robot = st.header.sender;
        let was = before.insert(robot, st.judged).unwrap_or(0);
        if st.judged == was {
            continue;
        }
        assert!(
            st.judged > was,
            "robot {robot}'s count of verdicts fell: {st:?}"
        );
        filed += st.judged - was;
        let (task, tick) = (st.judged_task, st.header.tick);
        let (episode, part) = task_parts(task);
        let done = metrics
            .iter()
            .find(|m| m.header.sender == robot && m.episode == episode && m.part == part)
            .unwrap_or_else(|| panic!("robot {robot} judged task {task}, which it never did"));
        assert!(
            done.header.tick <= tick,
            "task {task} judged before it was done"
        );
        // The leader sent it, or it is the leader's own on its own task (it did
        // the task: its metrics above).
        assert!(
            st.leading == 1
                || collab.iter().any(|(c, m)| c.to == robot
                    && c.task == task
                    && c.header.tick <= tick
                    && matches!(m, Message::Evaluation { verdict, .. } if *verdict != Verdict::Neutral)),
            "robot {robot} filed a verdict on task {task} that nobody sent"
        );
        if st.retrained > retrained_before(robot, done.header.tick) {
            // Its classes were filed again in between.
            refiled += 1;
            continue;
        }
        assert_eq!(
            st.judged_class, done.class,
            "robot {robot}: the verdict on task {task} is filed under class {}, its map's is {}",
            st.judged_class, done.class
        );
        compared += 1;
        // By then the robot may work on a map of another class.
        elsewhere += (st.judged_in_view != done.class && st.judged_in_view != NO_CLASS) as u32;
    }
    eprintln!(
        "{filed} verdicts filed, {compared} compared, {elsewhere} with another class's map in view, {refiled} after a retraining"
    );
    // The summary shows each robot's count as one of its frames did (the last it
    // took before the run ended; a later idle frame may still be recorded).
    for (robot, last) in before.iter().filter(|(_, &last)| last > 0) {
        let shown = s
            .social
            .get(&format!("agent-{robot}"))
            .unwrap_or_else(|| panic!("robot {robot} filed verdicts: the summary has it"))
            .judged;
        assert!(
            shown <= *last
                && socials
                    .iter()
                    .any(|x| x.header.sender == *robot && x.judged == shown),
            "robot {robot}: the summary shows {shown} verdicts, its frames up to {last}"
        );
    }
    assert!(
        compared >= 5,
        "verdicts were filed and compared: {filed} filed, {compared} compared, {refiled} after a retraining"
    );
    assert!(
        elsewhere >= 1,
        "a verdict came with another class's map in view ({filed} filed)"
    );
    cell.assert_nothing_left();
}

/// The bench's teaching cell on seed 1, in lockstep, with the leader inhibiting
/// the drive to help of every robot with a task in hand (`inhibit_loaded_at =
/// 1`; the default, 2, never meets a call in this cell). A helper so inhibited
/// refuses the fixture's call for a holder with its hands free: its drive to
/// help is below `help_below` then, a leader's inhibition came within the ticks
/// the drive takes to recover, and `agent/social` counts the refusal on that
/// tick; rested helpers still offer.
#[test]
fn an_inhibited_helper_refuses_to_hold() {
    let cell = teaching_test_cell("inhibited", 1, |c| {
        c.social.motivation.inhibit_loaded_at = 1;
    });
    let config = cell.config();
    let fixture = config.fixture_agent().expect("a fixture").id;
    let help_below = config.social.motivation.help_below as f32;
    // One tick's decay back toward the baseline, which the drive may have made
    // between the refusal and the state published on that tick.
    let m = config.social.motivation;
    let decay = (m.baseline as f32 - help_below) * m.decay as f32;
    // Ticks a drive inhibited to 0 takes to decay back to `help_below`: a refusal
    // for want of motivation comes within them of an inhibition.
    let recovers = ((1.0 - m.help_below / m.baseline).ln() / (1.0 - m.decay).ln()).ceil() as u64;
    let s = cell.up_summary(&["--episodes", "6"]);
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    let rec = cell.recording();
    let collab = messages(&rec);
    let leaders = leaders(&collab);
    let helpers: std::collections::BTreeSet<u32> = config
        .robots()
        .filter(|a| a.roles.contains(&Role::Helper))
        .map(|a| a.id)
        .collect();
    let social = frames::<SocialState>(&rec, "agent/social");
    let social_at = |robot: u32, tick: u64| {
        social
            .iter()
            .find(|f| f.header.sender == robot && f.header.tick == tick)
    };
    let unwilling_before =
        |robot: u32, tick: u64| count_before(&social, robot, tick, |f| f.unwilling);
    let states = frames::<SimState>(&rec, "sim/state");
    let free_hands = |robot: u32, tick: u64| {
        states
            .iter()
            .find(|st| st.header.tick == tick)
            .and_then(|st| st.robot(robot).copied())
            .is_some_and(|r| r.holding == NO_PART && r.holds_fixture == 0)
    };
    let inhibited_before = |robot: u32, tick: u64| {
        collab.iter().any(|(c, m)| {
            leaders.contains(&c.header.sender)
                && c.to == robot
                && c.header.tick < tick
                && tick <= c.header.tick + recovers
                && matches!(
                    m,
                    Message::Inhibit {
                        drive: Drive::Help,
                        ..
                    }
                )
        })
    };
    let (mut refused, mut offered) = (0, 0);
    for (c, m) in collab
        .iter()
        .filter(|(c, _)| helpers.contains(&c.header.sender) && c.to == fixture)
    {
        let robot = c.header.sender;
        match m {
            Message::OfferHelp { .. } => offered += 1,
            Message::Refuse => {
                // A refusal with busy hands says nothing of motivation.
                let tick = c.header.tick;
                let Some(st) = social_at(robot, tick) else {
                    continue;
                };
                if !free_hands(robot, tick) || st.help >= help_below + decay {
                    continue;
                }
                assert!(
                    inhibited_before(robot, tick),
                    "robot {robot} refused at tick {tick} with drive {}, inhibited by no leader within {recovers} ticks",
                    st.help
                );
                assert!(
                    st.unwilling > unwilling_before(robot, tick),
                    "robot {robot}'s refusal at tick {tick} is counted"
                );
                refused += 1;
            }
            _ => {}
        }
    }
    println!("{refused} refusals for want of motivation, {offered} offers");
    assert!(refused > 0, "an inhibited helper refused to hold");
    assert!(offered > 0, "rested helpers offered");
    let inhibited: u32 = s.social.values().map(|a| a.help_inhibited).sum();
    assert!(inhibited > 0, "inhibitions of the drive to help counted");
    cell.assert_nothing_left();
}

/// At the end of the recorded run, `part` is in, inserted by another robot than `lost`.
fn assert_in_by_another(rec: &[Recorded], part: u8, lost: u32) {
    let last = frames::<SimState>(rec, "sim/state").pop().expect("states");
    let t = &last.tasks()[part as usize];
    assert_eq!(status(t), Some(TaskStatus::Inserted), "part {part} is in");
    assert_ne!(t.by, lost, "another robot inserted part {part}");
}

/// Starts `cellctl up` in the background for one episode.
fn start(cell: &TestCell) -> Guarded {
    cell.spawn_up(&["--episodes", "1"])
}

/// Real time, and a killed agent stays down (the others must do its work).
fn realtime(test: &str) -> TestCell {
    TestCell::with_cell(test, |c| {
        c.clock.mode = ClockMode::Realtime;
        c.supervision.restart = RestartPolicy::Never;
    })
}

/// As [`realtime`], and a stopped agent is not taken for dead: no heartbeat
/// deadline and no health check that a test's run could reach.
fn realtime_stopped_alive(test: &str) -> TestCell {
    TestCell::with_cell(test, |c| {
        c.clock.mode = ClockMode::Realtime;
        c.supervision.restart = RestartPolicy::Never;
        c.social.heartbeat_deadline_ms = 600_000;
        c.supervision.health_timeout_ms = 600_000;
    })
}

#[test]
fn a_killed_task_winners_task_is_done_by_another() {
    let _one = one_at_a_time();
    let cell = realtime("winner");
    let mut watch = cell.watch();
    let mut up = start(&cell);
    // Wait until a robot other than the leader carries a part, then kill it.
    let (victim, part) = watch
        .until(Duration::from_secs(90), |w| {
            let s = w.states.last()?;
            s.tasks().iter().find_map(|t| {
                (status(t) == Some(TaskStatus::Carried) && t.by != 1).then_some((t.by, t.part))
            })
        })
        .expect("a follower carries a part");
    drop(watch);
    let pid = cell.pid_of(&format!("robot-{victim}"));
    // SAFETY: a child of the cellctl up this test started.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let status_up = up.wait(Duration::from_secs(240));
    assert!(
        !status_up.success(),
        "a run that lost an agent does not exit 0"
    );
    let s = cell.summary();
    assert_eq!(
        s.tasks_done, s.tasks_total,
        "every task done all the same: {s:?}"
    );
    assert_in_by_another(&cell.recording(), part, victim);
    cell.assert_nothing_left();
}

#[test]
fn a_holder_whose_carrier_is_killed_lets_go_and_the_part_still_goes_in() {
    let _one = one_at_a_time();
    // The carrier is stopped first, so the hold surely begins before it dies;
    // silence alone must not end it.
    let cell = realtime_stopped_alive("holder");
    let mut watch = cell.watch();
    let mut up = start(&cell);
    let (carrier, part) = watch
        .until(Duration::from_secs(90), |w| {
            let s = w.states.last()?;
            let sensor = w.sensors.last()?;
            s.tasks().iter().find_map(|t| {
                (status(t) == Some(TaskStatus::Carried) && sensor.needs_hold(t.part))
                    .then_some((t.by, t.part))
            })
        })
        .expect("a robot carries a part that needs a holder");
    let pid = cell.pid_of(&format!("robot-{carrier}"));
    // SAFETY: a child of the cellctl up this test started.
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    let holder = watch.until(Duration::from_secs(120), |w| {
        let s = w.states.last()?;
        s.robots()
            .iter()
            .find(|r| r.holds_fixture == 1 && r.id != carrier)
            .map(|r| r.id)
    });
    drop(watch);
    // SAFETY: as above; SIGKILL ends a stopped process too.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let holder = holder.expect("another robot holds for the stopped carrier's part");
    let status_up = up.wait(Duration::from_secs(240));
    assert!(
        !status_up.success(),
        "a run that lost an agent does not exit 0"
    );
    let s = cell.summary();
    assert_eq!(s.tasks_done, s.tasks_total, "every task done: {s:?}");
    let rec = cell.recording();
    let task = task_id(0, part); // one episode
    assert!(
        messages(&rec)
            .iter()
            .any(|(c, m)| c.header.sender == FIXTURE
                && *m
                    == Message::Reject {
                        price: 0.0,
                        cancel: true
                    }
                && c.to == holder
                && c.task == task),
        "the fixture called robot {holder}'s hold off"
    );
    assert_in_by_another(&rec, part, carrier);
    cell.assert_nothing_left();
}

#[test]
fn a_stalled_winners_task_is_taken_back_and_done_by_another() {
    let _one = one_at_a_time();
    // The winner is stopped, not killed, and its silence must not count as death:
    // only the stall rule can take its task back.
    let cell = realtime_stopped_alive("stall");
    let mut watch = cell.watch();
    let mut up = start(&cell);
    // A follower whose task's part still lies a few cells away: it is on its way,
    // so stopping it now leaves the part untouched. Should it grasp the part
    // before the signal lands, it goes on and another is chosen.
    let mut chosen = None;
    for _ in 0..5 {
        let (victim, task) = watch
            .until(Duration::from_secs(90), |w| {
                let s = w.states.last()?;
                w.socials.iter().rev().find_map(|f| {
                    let (ep, part) = task_parts(f.task);
                    let robot = s.robot(f.header.sender)?;
                    let t = s.tasks().iter().find(|t| t.part == part)?;
                    let far = robot.x.abs_diff(t.part_x) + robot.y.abs_diff(t.part_y) >= 5;
                    (f.leading == 0
                        && f.task != NO_TASK
                        && ep == s.episode
                        && status(t) == Some(TaskStatus::Waiting)
                        && far)
                        .then_some((f.header.sender, f.task))
                })
            })
            .expect("a follower goes for its task's part");
        let pid = cell.pid_of(&format!("robot-{victim}"));
        // SAFETY: a child of the cellctl up this test started.
        unsafe { libc::kill(pid, libc::SIGSTOP) };
        let seen = watch.seen.states.len();
        let grasped = watch
            .until(Duration::from_secs(30), |w| {
                // A few ticks on, what it sent before the stop has been acted on.
                let s = w.states.get(seen + 5..)?.last()?;
                let t = s.tasks().iter().find(|t| t.part == task_parts(task).1)?;
                Some(status(t) == Some(TaskStatus::Carried) && t.by == victim)
            })
            .expect("the cell goes on");
        if !grasped {
            chosen = Some((victim, task, pid));
            break;
        }
        // SAFETY: as above.
        unsafe { libc::kill(pid, libc::SIGCONT) };
    }
    let (victim, task, pid) = chosen.expect("a winner stopped before it grasped its part");
    let (_, part) = task_parts(task);
    let taker = watch.until(Duration::from_secs(120), |w| {
        let s = w.states.last()?;
        let t = s.tasks().iter().find(|t| t.part == part)?;
        (task_parts(task).0 == s.episode
            && status(t) != Some(TaskStatus::Waiting)
            && t.by != victim)
            .then_some(t.by)
    });
    drop(watch);
    // SAFETY: as above. It goes on, and finds its task gone.
    unsafe { libc::kill(pid, libc::SIGCONT) };
    let taker = taker.expect("another robot takes the stalled task");
    up.wait(Duration::from_secs(240));
    let s = cell.summary();
    assert_eq!(s.tasks_done, s.tasks_total, "every task done: {s:?}");
    let rec = cell.recording();
    let collab = messages(&rec);
    let cancel = Message::Reject {
        price: 0.0,
        cancel: true,
    };
    assert!(
        collab
            .iter()
            .any(|(c, m)| *m == cancel && c.to == victim && c.task == task),
        "the leader took task {task} back from robot {victim}"
    );
    assert!(
        collab
            .iter()
            .any(|(c, m)| matches!(m, Message::Accept { .. }) && c.to == taker && c.task == task),
        "robot {taker} was awarded task {task}"
    );
    assert_in_by_another(&rec, part, victim);
    cell.assert_nothing_left();
}

#[test]
fn a_killed_leader_is_replaced_and_the_run_still_finishes() {
    let _one = one_at_a_time();
    let cell = realtime("leader");
    let mut watch = cell.watch();
    let mut up = start(&cell);
    watch
        .state(Duration::from_secs(90), |s| {
            s.phase() == Some(SimPhase::Running) && s.episode_tick > 20
        })
        .expect("the episode runs");
    drop(watch);
    let pid = cell.pid_of("robot-1");
    // SAFETY: a child of the cellctl up this test started.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let status_up = up.wait(Duration::from_secs(240));
    assert!(
        !status_up.success(),
        "a run that lost an agent does not exit 0"
    );
    let s = cell.summary();
    assert_eq!(s.tasks_done, s.tasks_total, "the run finished: {s:?}");
    let rec = cell.recording();
    assert!(
        messages(&rec)
            .iter()
            .any(|(c, m)| c.header.sender == 2 && *m == Message::CallForProposals),
        "robot 2 (leader-capable) took over and announced tasks"
    );
    let social = frames::<SocialState>(&rec, "agent/social")
        .into_iter()
        .rfind(|f| f.header.sender == 3)
        .expect("robot 3's state");
    assert_eq!(social.leader, 2, "robot 3 follows the new leader");
    cell.assert_nothing_left();
}

#[test]
fn malformed_and_foreign_collaboration_frames_are_dropped_and_counted() {
    let _one = one_at_a_time();
    let cell = TestCell::with_cell("garbage", realtime_100hz);
    let mut watch = cell.watch();
    let mut up = start(&cell);
    watch.first_episode();
    drop(watch);
    let mut g = cell.command("collab-garbage");
    g.arg(&cell.cell_file).arg("20").stderr(Stdio::piped());
    let mut garbage = Guarded::spawn("collab-garbage", g);
    garbage.wait_ok(Duration::from_secs(60));
    up.wait_ok(Duration::from_secs(240));
    let s = cell.summary();
    assert_eq!(s.tasks_done, s.tasks_total, "the cell went on: {s:?}");
    let rec = cell.recording();
    for agent in [2, 3, 9] {
        let last = frames::<SocialState>(&rec, "agent/social")
            .into_iter()
            .rfind(|f| f.header.sender == agent)
            .expect("a social state");
        let d = &last.dropped;
        assert!(
            d[DropReason::Malformed as usize] > 0
                && d[DropReason::ContractVersion as usize] > 0
                && d[DropReason::UnknownSender as usize] > 0,
            "agent {agent} counted malformed, other-version and unknown-sender frames: {d:?}"
        );
    }
}
