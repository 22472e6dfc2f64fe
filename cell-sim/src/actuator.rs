//! The actuator rules: what one command does to the world, and the feedback it
//! earns. Commands of one tick are applied one robot after the other, in id order.

use crate::optimal::Voxel;
use crate::world::{Jam, World};
use cell_shared::frames::{
    ActuatorCmd, ActuatorFeedback, Approach, Attempt, CollisionWith, CommandKind, GraspFailure,
    Header, JamKind, JamReason, Motion, Outcome, RejectReason, NO_PART,
};

/// What became of a command (the feedback frame's body).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Effect {
    pub outcome: Outcome,
    /// Detail code (see the detail enums of `cell_shared::frames`).
    pub detail: u8,
    /// Robot collided with, or part grasped or inserted.
    pub other: u32,
    /// How the fixture felt a jam (its sensor's; the robot's feedback has `detail`).
    pub felt: Option<JamKind>,
}

impl Effect {
    pub fn ok() -> Self {
        Self::with(Outcome::Ok, 0, 0)
    }

    pub fn with(outcome: Outcome, detail: u8, other: u32) -> Self {
        Self {
            outcome,
            detail,
            other,
            felt: None,
        }
    }

    pub fn rejected(reason: RejectReason) -> Self {
        Self::with(Outcome::Rejected, reason as u8, 0)
    }

    fn collision(with: CollisionWith, other: u32) -> Self {
        Self::with(Outcome::Collision, with as u8, other)
    }

    fn jammed(reason: JamReason) -> Self {
        Self::with(Outcome::Jammed, reason as u8, 0)
    }

    fn felt(reason: JamReason, kind: JamKind) -> Self {
        Self {
            felt: Some(kind),
            ..Self::jammed(reason)
        }
    }
}

/// The feedback frame answering `cmd` with `effect`, with the robot's position
/// and hold after it.
pub fn feedback_frame(
    world: &World,
    header: Header,
    cmd: &ActuatorCmd,
    effect: &Effect,
) -> ActuatorFeedback {
    let robot = world.robot_index(cmd.robot).map(|r| &world.robots[r]);
    let (pos, holding) = robot.map_or(((0, 0, 0), NO_PART), |r| {
        (r.pos, r.holding.map_or(NO_PART, |p| p as u8))
    });
    ActuatorFeedback {
        header,
        robot: cmd.robot,
        cmd_seq: cmd.header.seq,
        cmd_sender: cmd.header.sender,
        cmd_kind: cmd.kind,
        outcome: effect.outcome as u8,
        detail: effect.detail,
        holding,
        other: effect.other,
        x: pos.0,
        y: pos.1,
        z: pos.2,
        _pad: [0; 2],
    }
}

/// Applies `cmd` of robot number `r` (an index into `world.robots`, already checked
/// to be the sender's own and registered) and counts it.
pub fn apply(world: &mut World, r: usize, cmd: &ActuatorCmd, two_robot_insertions: bool) -> Effect {
    let Some(kind) = CommandKind::from_code(cmd.kind) else {
        world.robots[r].rejected += 1;
        return Effect::rejected(RejectReason::UnknownCommand);
    };
    let effect = match kind {
        CommandKind::Noop => Effect::ok(),
        CommandKind::Move => move_gripper(world, r, [cmd.dx, cmd.dy, cmd.dz]),
        CommandKind::Grasp => grasp(world, r),
        CommandKind::Release => release(world, r),
        CommandKind::Rotate => rotate(world, r, cmd.arg),
        CommandKind::Insert => match Motion::from_code(cmd.arg as u8).filter(|_| cmd.arg >= 0) {
            Some(motion) => insert(world, r, motion, two_robot_insertions),
            None => Effect::rejected(RejectReason::OutOfRange),
        },
        CommandKind::Hold => hold(world, r),
        CommandKind::Deliver => Effect::rejected(RejectReason::WrongAgent),
        // Registration is the sim's business, not the world's.
        CommandKind::Register | CommandKind::Deregister => Effect::ok(),
    };
    if kind == CommandKind::Insert {
        // What the fixture felt of the attempt: its sensor reports it.
        let robot = &world.robots[r];
        let attempt = |p: usize| Attempt {
            turns: world.parts[p].rot,
            approach: robot.came.map_or(u8::MAX, |a| a as u8),
            motion: cmd.arg as u8,
            _pad: 0,
        };
        match (effect.outcome, robot.holding, effect.felt) {
            (Outcome::Jammed, Some(p), Some(felt)) => {
                world.jam = Some(Jam {
                    robot: robot.id,
                    part: p,
                    kind: felt,
                    attempt: attempt(p),
                })
            }
            (Outcome::Inserted, _, _) => {
                let p = effect.other as usize;
                world.inserted = Some((p, attempt(p)));
            }
            _ => {}
        }
    }
    let robot = &mut world.robots[r];
    robot.holding_fixture = kind == CommandKind::Hold && effect.outcome == Outcome::Ok;
    match effect.outcome {
        // A slow arm's wait is no error of the command's.
        Outcome::Rejected if effect.detail == RejectReason::ArmBusy as u8 => {}
        Outcome::Rejected => robot.rejected += 1,
        _ if kind == CommandKind::Noop => {}
        outcome => {
            robot.actions += 1;
            if outcome.is_fault(effect.detail) {
                robot.faults += 1;
            }
        }
    }
    effect
}

fn move_gripper(world: &mut World, r: usize, d: [i8; 3]) -> Effect {
    let unit_axes = d.iter().filter(|&&v| v == 1 || v == -1).count();
    let zeros = d.iter().filter(|&&v| v == 0).count();
    if unit_axes != 1 || zeros != 2 {
        return Effect::rejected(RejectReason::OutOfRange);
    }
    if world.robots[r].arm_busy > 0 {
        return Effect::rejected(RejectReason::ArmBusy);
    }
    let (x, y, z) = world.robots[r].pos;
    let (nx, ny, nz) = (
        x as i32 + d[0] as i32,
        y as i32 + d[1] as i32,
        z as i32 + d[2] as i32,
    );
    let s = &world.structure;
    if !s.in_bounds(nx, ny) || nz < 0 || nz >= s.z_levels as i32 {
        return Effect::collision(CollisionWith::Bounds, 0);
    }
    let target: Voxel = (nx as u16, ny as u16, nz as u16);
    if s.is_solid(target.0, target.1, target.2) {
        return Effect::collision(CollisionWith::Obstacle, 0);
    }
    if target.2 == 0 && (target.0, target.1) == world.fixture {
        return Effect::collision(CollisionWith::Fixture, 0);
    }
    if let Some(other) = world.robot_at(target) {
        return Effect::collision(CollisionWith::Robot, other.id);
    }
    let robot = &mut world.robots[r];
    robot.pos = target;
    robot.came = Approach::of_move(d);
    // A slow arm is on its way for its move's ticks: counted down at the end of
    // every tick, this one included, so its next move goes at tick + move_ticks.
    if robot.move_ticks > 1 {
        robot.arm_busy = robot.move_ticks;
    }
    Effect::ok()
}

fn grasp(world: &mut World, r: usize) -> Effect {
    if world.robots[r].holding.is_some() {
        return Effect::with(Outcome::GraspFailed, GraspFailure::HandFull as u8, 0);
    }
    let here = world.robots[r].pos;
    let Some(p) = world
        .parts
        .iter()
        .position(|p| !p.inserted && !p.queued && p.pos == Some(here))
    else {
        return Effect::with(Outcome::GraspFailed, GraspFailure::NoPart as u8, 0);
    };
    let id = world.robots[r].id;
    world.parts[p].pos = None;
    world.parts[p].by = id;
    world.robots[r].holding = Some(p);
    Effect::with(Outcome::Grasped, 0, p as u32)
}

/// A command of a device agent (the feeder, the fixture): the feeder delivers;
/// both may pass the tick.
pub fn apply_device(world: &mut World, cmd: &ActuatorCmd, feeder: bool) -> Effect {
    match CommandKind::from_code(cmd.kind) {
        Some(CommandKind::Noop) => Effect::ok(),
        Some(CommandKind::Deliver) if feeder => deliver(world, cmd.arg),
        Some(_) => Effect::rejected(RejectReason::WrongAgent),
        None => Effect::rejected(RejectReason::UnknownCommand),
    }
}

fn deliver(world: &mut World, part: i8) -> Effect {
    let Some(p) = usize::try_from(part)
        .ok()
        .filter(|&p| p < world.parts.len() && world.parts[p].queued)
    else {
        return Effect::rejected(RejectReason::NothingToDeliver);
    };
    world.parts[p].queued = false;
    Effect::with(Outcome::Ok, 0, p as u32)
}

/// The robot left the cell (or died): its gripper lets go of what it held, which
/// drops where it is, and it stops holding the fixture.
pub fn let_go(world: &mut World, r: usize) {
    world.robots[r].holding_fixture = false;
    let Some(p) = world.robots[r].holding else {
        return;
    };
    if release(world, r).outcome != Outcome::Released {
        // A part lies where it lets go: this one rests on top of it.
        world.robots[r].holding = None;
        let (x, y, mut z) = world.robots[r].pos;
        while part_lies(world, (x, y, z))
            && z + 1 < world.structure.z_levels
            && !world.structure.is_solid(x, y, z + 1)
        {
            z += 1;
        }
        world.parts[p].pos = Some((x, y, z));
        world.parts[p].by = 0;
    }
}

fn part_lies(world: &World, at: (u16, u16, u16)) -> bool {
    world.parts.iter().any(|q| !q.inserted && q.pos == Some(at))
}

fn release(world: &mut World, r: usize) -> Effect {
    if world.robots[r].holding.is_none() {
        return Effect::rejected(RejectReason::NothingHeld);
    }
    let (x, y, mut z) = world.robots[r].pos;
    let lies = |w: &World, z: u16| part_lies(w, (x, y, z));
    if lies(world, z) {
        return Effect::rejected(RejectReason::PartThere);
    }
    let Some(p) = world.robots[r].holding.take() else {
        return Effect::rejected(RejectReason::NothingHeld);
    };
    // The part drops to the floor or onto what is below it: the structure, the
    // fixture, or a part lying there (parts stack: one voxel holds one part, so
    // a grasp there takes the one the robot came for).
    let rests_on = |w: &World, z: u16| {
        w.structure.is_solid(x, y, z) || ((x, y) == w.fixture && z == 0) || lies(w, z)
    };
    while z > 0 && !rests_on(world, z - 1) {
        z -= 1;
    }
    world.parts[p].pos = Some((x, y, z));
    world.parts[p].by = 0;
    Effect::with(Outcome::Released, 0, p as u32)
}

fn rotate(world: &mut World, r: usize, turns: i8) -> Effect {
    if !(1..=3).contains(&turns) {
        return Effect::rejected(RejectReason::OutOfRange);
    }
    let Some(p) = world.robots[r].holding else {
        return Effect::rejected(RejectReason::NothingHeld);
    };
    let part = &mut world.parts[p];
    part.rot = (part.rot + turns as u8) % 4;
    Effect::ok()
}

/// An insert with `motion`: the fixture takes the part when it is its next, turned,
/// brought in and moved as it must be, and held when it needs a holder. The robot
/// feels only that it did not fit; the fixture's sensor feels how (`felt`).
fn insert(world: &mut World, r: usize, motion: Motion, two_robot_insertions: bool) -> Effect {
    let Some(p) = world.robots[r].holding else {
        return Effect::jammed(JamReason::NotAtFixture);
    };
    if world.robots[r].pos != world.insertion_point() {
        return Effect::jammed(JamReason::NotAtFixture);
    }
    let part = &world.parts[p];
    if part.order != world.next_order {
        return Effect::felt(JamReason::OutOfOrder, JamKind::OutOfOrder);
    }
    if let Err(kind) = part.need.check(part.rot, world.robots[r].came, motion) {
        return Effect::felt(JamReason::Misfit, kind);
    }
    if two_robot_insertions && part.needs_hold {
        let id = world.robots[r].id;
        let held = world.robots.iter().any(|o| o.id != id && o.holding_fixture);
        if !held {
            return Effect::felt(JamReason::NeedsHold, JamKind::NeedsHold);
        }
    }
    let id = world.robots[r].id;
    let part = &mut world.parts[p];
    part.inserted = true;
    part.by = id;
    world.robots[r].holding = None;
    world.robots[r].tasks_done += 1;
    world.next_order += 1;
    Effect::with(Outcome::Inserted, 0, p as u32)
}

/// A hold: from beside the fixture's body (on the floor) or beside its insertion
/// point, with empty hands.
fn hold(world: &mut World, r: usize) -> Effect {
    let robot = &world.robots[r];
    let (fx, fy, fz) = world.insertion_point();
    let (x, y, z) = robot.pos;
    let beside = z <= fz && (x.abs_diff(fx) + y.abs_diff(fy)) == 1;
    if !beside || robot.holding.is_some() {
        return Effect::jammed(JamReason::NotAtFixture);
    }
    Effect::ok()
}

#[cfg(test)]
mod tests;
