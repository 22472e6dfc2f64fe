//! What the sim does with a received `actuator/cmd` frame before any rule applies:
//! frames of another contract version or from an unknown sender are ignored (and
//! counted); commands for an unknown robot, for another robot than the sender, or
//! for a stale tick are rejected with feedback.

use cell_shared::frames::{
    ActuatorCmd, CommandKind, RejectReason, CONTRACT_VERSION, TOOL_SENDER_BASE,
};

/// Why a frame was ignored without an answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ignored {
    /// Another contract version: its layout cannot be trusted.
    ContractVersion(u32),
    /// A sender that is neither a configured agent nor a tool.
    UnknownSender(u32),
}

/// The sim's decision on one command frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Intake {
    Ignore(Ignored),
    /// Answer with `Rejected` and this reason.
    Reject(RejectReason),
    Register,
    Deregister,
    /// A command for the tick: to the gate.
    Turn,
}

/// The clock's rule for a command's tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickRule {
    /// Lockstep: a command names the current tick exactly.
    Exact(u64),
    /// Real time: a command acts at the next tick, whichever tick it saw.
    Next,
    /// No episode runs.
    NotRunning,
}

/// Decides what to do with `cmd`. `known_robot` tells whether an id is a robot of
/// the cell.
pub fn classify(cmd: &ActuatorCmd, known_robot: impl Fn(u32) -> bool, tick: TickRule) -> Intake {
    let h = &cmd.header;
    if h.contract_version != CONTRACT_VERSION {
        return Intake::Ignore(Ignored::ContractVersion(h.contract_version));
    }
    let tool = h.sender >= TOOL_SENDER_BASE;
    if !tool && !known_robot(h.sender) {
        return Intake::Ignore(Ignored::UnknownSender(h.sender));
    }
    if !known_robot(cmd.robot) {
        return Intake::Reject(RejectReason::UnknownRobot);
    }
    if cmd.robot != h.sender {
        return Intake::Reject(RejectReason::NotOwner);
    }
    match CommandKind::from_code(cmd.kind) {
        Some(CommandKind::Register) => Intake::Register,
        Some(CommandKind::Deregister) => Intake::Deregister,
        _ => match tick {
            TickRule::NotRunning => Intake::Reject(RejectReason::NotRunning),
            TickRule::Exact(t) if t != h.tick => Intake::Reject(RejectReason::WrongTick),
            // Unknown codes are the actuator's to reject: they still take the turn.
            TickRule::Exact(_) | TickRule::Next => Intake::Turn,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::frames::Header;

    fn cmd(sender: u32, robot: u32, kind: CommandKind, tick: u64) -> ActuatorCmd {
        ActuatorCmd::new(Header::new(sender, 0, tick, 0), robot, kind)
    }

    fn known(id: u32) -> bool {
        (1..=3).contains(&id)
    }

    #[test]
    fn other_contract_version_is_ignored() {
        let mut c = cmd(1, 1, CommandKind::Noop, 0);
        c.header.contract_version = 99;
        assert_eq!(
            classify(&c, known, TickRule::Exact(0)),
            Intake::Ignore(Ignored::ContractVersion(99))
        );
    }

    #[test]
    fn unknown_sender_is_ignored_but_a_tool_is_answered() {
        assert_eq!(
            classify(&cmd(9, 1, CommandKind::Noop, 0), known, TickRule::Exact(0)),
            Intake::Ignore(Ignored::UnknownSender(9))
        );
        let tool = TOOL_SENDER_BASE + 1;
        assert_eq!(
            classify(
                &cmd(tool, 7, CommandKind::Noop, 0),
                known,
                TickRule::Exact(0)
            ),
            Intake::Reject(RejectReason::UnknownRobot)
        );
        assert_eq!(
            classify(
                &cmd(tool, 1, CommandKind::Noop, 0),
                known,
                TickRule::Exact(0)
            ),
            Intake::Reject(RejectReason::NotOwner)
        );
    }

    #[test]
    fn unknown_robot_and_foreign_commands_are_rejected() {
        assert_eq!(
            classify(&cmd(1, 8, CommandKind::Noop, 0), known, TickRule::Exact(0)),
            Intake::Reject(RejectReason::UnknownRobot)
        );
        assert_eq!(
            classify(&cmd(1, 2, CommandKind::Noop, 0), known, TickRule::Exact(0)),
            Intake::Reject(RejectReason::NotOwner)
        );
    }

    #[test]
    fn registration_any_time_commands_only_for_the_current_tick() {
        assert_eq!(
            classify(
                &cmd(1, 1, CommandKind::Register, 0),
                known,
                TickRule::NotRunning
            ),
            Intake::Register
        );
        assert_eq!(
            classify(
                &cmd(1, 1, CommandKind::Deregister, 5),
                known,
                TickRule::Exact(2)
            ),
            Intake::Deregister
        );
        assert_eq!(
            classify(
                &cmd(1, 1, CommandKind::Move, 0),
                known,
                TickRule::NotRunning
            ),
            Intake::Reject(RejectReason::NotRunning)
        );
        assert_eq!(
            classify(&cmd(1, 1, CommandKind::Move, 4), known, TickRule::Exact(5)),
            Intake::Reject(RejectReason::WrongTick)
        );
        assert_eq!(
            classify(&cmd(1, 1, CommandKind::Move, 4), known, TickRule::Next),
            Intake::Turn,
            "in real time a command acts at the next tick"
        );
        assert_eq!(
            classify(&cmd(1, 1, CommandKind::Move, 5), known, TickRule::Exact(5)),
            Intake::Turn
        );
        let mut garbage = cmd(1, 1, CommandKind::Noop, 5);
        garbage.kind = 77;
        assert_eq!(classify(&garbage, known, TickRule::Exact(5)), Intake::Turn);
    }
}
