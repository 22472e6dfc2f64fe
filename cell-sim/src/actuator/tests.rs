//! One test per actuator rule.

use super::*;
use crate::requirement::Requirement;
use crate::structure::Structure;
use crate::world::{Part, Robot};
use cell_shared::frames::{Approach, Header, Motion, Procedure};

fn robot(id: u32, pos: Voxel) -> Robot {
    Robot {
        id,
        home: (pos.0, pos.1),
        pos,
        holding: None,
        registered: true,
        holding_fixture: false,
        actions: 0,
        faults: 0,
        tasks_done: 0,
        rejected: 0,
        came: None,
        move_ticks: 1,
        arm_busy: 0,
    }
}

fn part(pos: Voxel, order: u8) -> Part {
    Part {
        pos: Some(pos),
        rot: 0,
        need: Requirement::open(0, false),
        needs_hold: false,
        order,
        inserted: false,
        by: 0,
        queued: false,
    }
}

/// 10×10×4, a low box (z 0..2) at (5, 5), a ceiling wall at (7, 5), fixture at (8, 8).
fn world() -> World {
    let mut s = Structure::empty(10, 10, 4);
    s.fill(5, 5, 0, 2);
    s.fill(7, 5, 0, 4);
    World {
        jam: None,
        last_jam: None,
        inserted: None,
        last_inserted: None,
        structure: s,
        fixture: (8, 8),
        robots: vec![robot(1, (4, 5, 0)), robot(2, (0, 0, 3))],
        parts: vec![part((1, 1, 0), 0), part((2, 2, 0), 1)],
        next_order: 0,
    }
}

fn cmd(kind: CommandKind) -> ActuatorCmd {
    ActuatorCmd::new(Header::new(1, 0, 0, 0), 1, kind)
}

fn mv(d: [i8; 3]) -> ActuatorCmd {
    ActuatorCmd::moving(Header::new(1, 0, 0, 0), 1, d)
}

#[test]
fn move_by_one_on_one_axis() {
    let mut w = world();
    let e = apply(&mut w, 0, &mv([-1, 0, 0]), false);
    assert_eq!(e.outcome, Outcome::Ok);
    assert_eq!(w.robots[0].pos, (3, 5, 0));
    assert_eq!(w.robots[0].actions, 1);
}

#[test]
fn moves_other_than_unit_steps_are_rejected_not_carried_out() {
    for d in [[2, 0, 0], [1, 1, 0], [0, 0, 0], [-1, 0, 1], [i8::MIN, 0, 0]] {
        let mut w = world();
        let e = apply(&mut w, 0, &mv(d), false);
        assert_eq!(e, Effect::rejected(RejectReason::OutOfRange), "{d:?}");
        assert_eq!(w.robots[0].pos, (4, 5, 0));
        assert_eq!((w.robots[0].rejected, w.robots[0].actions), (1, 0));
    }
}

#[test]
fn obstacle_below_its_height_collides_above_it_passes() {
    let mut w = world();
    let e = apply(&mut w, 0, &mv([1, 0, 0]), false);
    assert_eq!(
        (e.outcome, e.detail),
        (Outcome::Collision, CollisionWith::Obstacle as u8)
    );
    assert_eq!(w.robots[0].faults, 1);
    w.robots[0].pos = (4, 5, 2);
    assert_eq!(apply(&mut w, 0, &mv([1, 0, 0]), false).outcome, Outcome::Ok);
    assert_eq!(w.robots[0].pos, (5, 5, 2));
}

#[test]
fn ceiling_wall_collides_at_every_height() {
    let mut w = world();
    for z in 0..4 {
        w.robots[0].pos = (6, 5, z);
        let e = apply(&mut w, 0, &mv([1, 0, 0]), false);
        assert_eq!(e.detail, CollisionWith::Obstacle as u8, "z {z}");
    }
}

#[test]
fn bounds_collide() {
    let mut w = world();
    w.robots[0].pos = (0, 0, 0);
    for d in [[-1, 0, 0], [0, -1, 0], [0, 0, -1]] {
        let e = apply(&mut w, 0, &mv(d), false);
        assert_eq!(
            (e.outcome, e.detail),
            (Outcome::Collision, CollisionWith::Bounds as u8)
        );
    }
    w.robots[0].pos = (9, 9, 3);
    for d in [[1, 0, 0], [0, 1, 0], [0, 0, 1]] {
        assert_eq!(
            apply(&mut w, 0, &mv(d), false).detail,
            CollisionWith::Bounds as u8
        );
    }
}

#[test]
fn other_robots_collide_and_are_named() {
    let mut w = world();
    w.robots[1].pos = (3, 5, 0);
    let e = apply(&mut w, 0, &mv([-1, 0, 0]), false);
    assert_eq!(
        (e.outcome, e.detail, e.other),
        (Outcome::Collision, CollisionWith::Robot as u8, 2)
    );
}

#[test]
fn fixture_body_collides() {
    let mut w = world();
    w.robots[0].pos = (8, 7, 0);
    let e = apply(&mut w, 0, &mv([0, 1, 0]), false);
    assert_eq!(e.detail, CollisionWith::Fixture as u8);
}

#[test]
fn grasp_takes_the_part_here_and_fails_elsewhere_or_when_full() {
    let mut w = world();
    w.robots[0].pos = (3, 3, 0);
    let e = apply(&mut w, 0, &cmd(CommandKind::Grasp), false);
    assert_eq!(
        (e.outcome, e.detail),
        (Outcome::GraspFailed, GraspFailure::NoPart as u8)
    );
    w.robots[0].pos = (1, 1, 0);
    let e = apply(&mut w, 0, &cmd(CommandKind::Grasp), false);
    assert_eq!((e.outcome, e.other), (Outcome::Grasped, 0));
    assert_eq!(w.parts[0].pos, None);
    w.robots[0].pos = (2, 2, 0);
    let e = apply(&mut w, 0, &cmd(CommandKind::Grasp), false);
    assert_eq!(
        (e.outcome, e.detail),
        (Outcome::GraspFailed, GraspFailure::HandFull as u8)
    );
}

#[test]
fn release_drops_the_part_to_the_floor() {
    let mut w = world();
    w.robots[0].holding = Some(0);
    w.parts[0].pos = None;
    w.robots[0].pos = (3, 3, 3);
    let e = apply(&mut w, 0, &cmd(CommandKind::Release), false);
    assert_eq!(e.outcome, Outcome::Released);
    assert_eq!(w.parts[0].pos, Some((3, 3, 0)));
    // Onto the low box: it lands on top (z 2).
    w.robots[0].holding = Some(0);
    w.robots[0].pos = (5, 5, 3);
    apply(&mut w, 0, &cmd(CommandKind::Release), false);
    assert_eq!(w.parts[0].pos, Some((5, 5, 2)));
    let e = apply(&mut w, 0, &cmd(CommandKind::Release), false);
    assert_eq!(e, Effect::rejected(RejectReason::NothingHeld));
}

#[test]
fn parts_stack_one_to_a_voxel() {
    let mut w = world();
    // Part 1 lies at (2, 2, 0); part 0, let go above it, rests on it.
    w.robots[0].holding = Some(0);
    w.parts[0].pos = None;
    w.robots[0].pos = (2, 2, 3);
    let e = apply(&mut w, 0, &cmd(CommandKind::Release), false);
    assert_eq!(e.outcome, Outcome::Released);
    assert_eq!(w.parts[0].pos, Some((2, 2, 1)));
    // A grasp at the bottom takes the part lying there.
    w.robots[0].pos = (2, 2, 0);
    let e = apply(&mut w, 0, &cmd(CommandKind::Grasp), false);
    assert_eq!((e.outcome, e.other), (Outcome::Grasped, 1));
    // Letting go where a part lies is refused; a robot that dies there drops its
    // part on top of the stack.
    w.robots[0].pos = (2, 2, 1);
    let e = apply(&mut w, 0, &cmd(CommandKind::Release), false);
    assert_eq!(e, Effect::rejected(RejectReason::PartThere));
    assert_eq!(w.robots[0].holding, Some(1));
    let_go(&mut w, 0);
    assert_eq!(w.robots[0].holding, None);
    assert_eq!(w.parts[1].pos, Some((2, 2, 2)));
}

#[test]
fn rotate_turns_the_held_part_and_checks_its_argument() {
    let mut w = world();
    assert_eq!(
        apply(&mut w, 0, &cmd(CommandKind::Rotate).with_arg(1), false),
        Effect::rejected(RejectReason::NothingHeld)
    );
    w.robots[0].holding = Some(0);
    assert_eq!(
        apply(&mut w, 0, &cmd(CommandKind::Rotate).with_arg(3), false).outcome,
        Outcome::Ok
    );
    assert_eq!(w.parts[0].rot, 3);
    for bad in [0, 4, -1] {
        assert_eq!(
            apply(&mut w, 0, &cmd(CommandKind::Rotate).with_arg(bad), false),
            Effect::rejected(RejectReason::OutOfRange)
        );
    }
}

fn at_fixture_holding(w: &mut World, p: usize) {
    w.robots[0].pos = w.insertion_point();
    w.robots[0].came = Some(Approach::Above);
    w.robots[0].holding = Some(p);
    w.parts[p].pos = None;
}

#[test]
fn insert_in_order_at_the_fixture() {
    let mut w = world();
    at_fixture_holding(&mut w, 1);
    let e = apply(&mut w, 0, &cmd(CommandKind::Insert), false);
    assert_eq!(
        (e.outcome, e.detail),
        (Outcome::Jammed, JamReason::OutOfOrder as u8)
    );
    assert_eq!(w.robots[0].faults, 0, "waiting for one's turn is no fault");
    at_fixture_holding(&mut w, 0);
    let e = apply(&mut w, 0, &cmd(CommandKind::Insert), false);
    assert_eq!(e.outcome, Outcome::Inserted);
    assert!(w.parts[0].inserted && w.robots[0].holding.is_none());
    assert_eq!((w.next_order, w.robots[0].tasks_done), (1, 1));
}

#[test]
fn insert_away_from_the_fixture_or_empty_handed_jams() {
    let mut w = world();
    let e = apply(&mut w, 0, &cmd(CommandKind::Insert), false);
    assert_eq!(e.detail, JamReason::NotAtFixture as u8);
    w.robots[0].holding = Some(0);
    let e = apply(&mut w, 0, &cmd(CommandKind::Insert), false);
    assert_eq!(e.detail, JamReason::NotAtFixture as u8);
}

#[test]
fn misaligned_part_jams_until_rotated() {
    let mut w = world();
    w.parts[0].need = Requirement::open(2, false);
    at_fixture_holding(&mut w, 0);
    assert_eq!(
        apply(&mut w, 0, &cmd(CommandKind::Insert), false).detail,
        JamReason::Misfit as u8
    );
    apply(&mut w, 0, &cmd(CommandKind::Rotate).with_arg(2), false);
    assert_eq!(
        apply(&mut w, 0, &cmd(CommandKind::Insert), false).outcome,
        Outcome::Inserted
    );
}

#[test]
fn tight_part_jams_unless_wiggled() {
    let mut w = world();
    w.parts[0].need = Requirement::open(0, true);
    at_fixture_holding(&mut w, 0);
    assert_eq!(
        apply(&mut w, 0, &cmd(CommandKind::Insert), false).detail,
        JamReason::Misfit as u8
    );
    assert_eq!(
        apply(&mut w, 0, &cmd(CommandKind::Insert).with_arg(1), false).outcome,
        Outcome::Inserted
    );
}

#[test]
fn two_robot_insertion_needs_a_holder_beside_the_fixture() {
    let mut w = world();
    w.parts[0].needs_hold = true;
    at_fixture_holding(&mut w, 0);
    // Off: no holder needed.
    let mut off = w.clone();
    assert_eq!(
        apply(&mut off, 0, &cmd(CommandKind::Insert), false).outcome,
        Outcome::Inserted
    );
    // On: jams without a holder.
    assert_eq!(
        apply(&mut w, 0, &cmd(CommandKind::Insert), true).detail,
        JamReason::NeedsHold as u8
    );
    // Robot 2 away from the fixture cannot hold.
    let hold = ActuatorCmd::new(Header::new(2, 0, 0, 0), 2, CommandKind::Hold);
    assert_eq!(
        apply(&mut w, 1, &hold, true).detail,
        JamReason::NotAtFixture as u8
    );
    w.robots[1].pos = (7, 8, 1);
    assert_eq!(apply(&mut w, 1, &hold, true).outcome, Outcome::Ok);
    assert_eq!(
        apply(&mut w, 0, &cmd(CommandKind::Insert), true).outcome,
        Outcome::Inserted
    );
}

#[test]
fn a_hold_ends_with_the_next_command() {
    let mut w = world();
    w.robots[1].pos = (7, 8, 1);
    let hold = ActuatorCmd::new(Header::new(2, 0, 0, 0), 2, CommandKind::Hold);
    apply(&mut w, 1, &hold, true);
    assert!(w.robots[1].holding_fixture);
    apply(
        &mut w,
        1,
        &ActuatorCmd::new(Header::new(2, 0, 0, 0), 2, CommandKind::Noop),
        true,
    );
    assert!(!w.robots[1].holding_fixture);
}

#[test]
fn unknown_command_code_is_rejected() {
    let mut w = world();
    let mut c = cmd(CommandKind::Noop);
    c.kind = 200;
    assert_eq!(
        apply(&mut w, 0, &c, false),
        Effect::rejected(RejectReason::UnknownCommand)
    );
    assert_eq!(w.robots[0].rejected, 1);
}

#[test]
fn noop_is_no_action() {
    let mut w = world();
    assert_eq!(
        apply(&mut w, 0, &cmd(CommandKind::Noop), false).outcome,
        Outcome::Ok
    );
    assert_eq!(w.robots[0].actions, 0);
}

#[test]
fn digest_changes_with_the_world_and_only_with_it() {
    let a = world();
    let mut b = world();
    assert_eq!(a.digest(3), b.digest(3));
    assert_ne!(a.digest(3), a.digest(4));
    apply(&mut b, 0, &mv([-1, 0, 0]), false);
    assert_ne!(a.digest(3), b.digest(3));
}

#[test]
fn no_command_makes_the_actuator_panic() {
    // Any bit pattern a command frame may hold, through intake and the rules.
    let mut rng = cell_shared::rng::SplitMix64::new(6);
    let mut w = world();
    for _ in 0..5000 {
        let r = |rng: &mut cell_shared::rng::SplitMix64| rng.next_u64() as i8;
        let mut c = ActuatorCmd::new(
            Header::new(
                1 + rng.below(3) as u32,
                rng.next_u64(),
                rng.below(3) as u64,
                0,
            ),
            1 + rng.below(3) as u32,
            CommandKind::Noop,
        );
        c.kind = rng.below(16) as u8;
        (c.dx, c.dy, c.dz, c.arg) = (r(&mut rng), r(&mut rng), r(&mut rng), r(&mut rng));
        let known = |id: u32| id == 1 || id == 2;
        let intake = crate::intake::classify(&c, known, crate::intake::TickRule::Exact(1));
        if intake == crate::intake::Intake::Turn {
            if let Some(i) = w.robot_index(c.robot) {
                apply(&mut w, i, &c, true);
            } else {
                apply_device(&mut w, &c, true);
            }
        }
    }
}

#[test]
fn a_hidden_part_goes_in_only_its_way_and_the_fixture_feels_how_it_did_not() {
    let mut w = world();
    w.parts[0].need = Requirement::exactly(Procedure {
        turns: 1,
        approach: Approach::West,
        motion: Motion::Press,
    });
    // Carried in from above, unturned, plainly: the side is wrong first.
    at_fixture_holding(&mut w, 0);
    let e = apply(&mut w, 0, &cmd(CommandKind::Insert), false);
    assert_eq!(
        (e.detail, e.felt),
        (JamReason::Misfit as u8, Some(JamKind::Blocked))
    );
    // Out to the west, back in moving east: now it is tilted.
    apply(&mut w, 0, &mv([0, 0, 1]), false);
    apply(&mut w, 0, &mv([-1, 0, 0]), false);
    apply(&mut w, 0, &mv([0, 0, -1]), false);
    apply(&mut w, 0, &mv([1, 0, 0]), false);
    assert_eq!(w.robots[0].came, Some(Approach::West));
    let e = apply(&mut w, 0, &cmd(CommandKind::Insert), false);
    assert_eq!(e.felt, Some(JamKind::Tilted));
    apply(&mut w, 0, &cmd(CommandKind::Rotate).with_arg(1), false);
    let e = apply(&mut w, 0, &cmd(CommandKind::Insert).with_arg(1), false);
    assert_eq!(
        (e.detail, e.felt),
        (JamReason::Misfit as u8, Some(JamKind::Stuck))
    );
    assert!(w
        .jam
        .is_some_and(|j| j.part == 0 && j.kind == JamKind::Stuck && j.attempt.motion == 1));
    let e = apply(&mut w, 0, &cmd(CommandKind::Insert).with_arg(2), false);
    assert_eq!(e.outcome, Outcome::Inserted);
    // A motion that is none is refused.
    let mut w = world();
    at_fixture_holding(&mut w, 1);
    let e = apply(&mut w, 0, &cmd(CommandKind::Insert).with_arg(7), false);
    assert_eq!(e.outcome, Outcome::Rejected);
}

#[test]
fn a_slow_arm_moves_once_every_move_ticks_and_refuses_moves_between() {
    let mut w = world();
    w.robots[0].move_ticks = 3;
    let start = w.robots[0].pos;
    let mut moved_at = Vec::new();
    for tick in 0..9 {
        let e = apply(&mut w, 0, &mv([0, 1, 0]), false);
        match e.outcome {
            Outcome::Ok => moved_at.push(tick),
            other => assert_eq!(
                (other, e.detail),
                (Outcome::Rejected, RejectReason::ArmBusy as u8),
                "tick {tick}"
            ),
        }
        // A busy arm still grasps, turns and holds: only its moves wait.
        assert_ne!(
            apply(&mut w, 0, &cmd(CommandKind::Grasp), false).detail,
            RejectReason::ArmBusy as u8
        );
        w.arms_move_on();
    }
    assert_eq!(moved_at, vec![0, 3, 6]);
    assert_eq!(w.robots[0].pos.1, start.1 + 3);
    assert_eq!(
        w.robots[0].actions as usize,
        3 + 9,
        "refused moves are no actions"
    );
    assert_eq!(w.robots[0].rejected, 0, "nor errors of the command");
    assert_eq!(apply(&mut w, 0, &mv([0, 1, 0]), false).outcome, Outcome::Ok);
    let busy = w.digest(1);
    w.arms_move_on();
    assert_ne!(busy, w.digest(1), "a slow arm's wait is part of the world");
}
