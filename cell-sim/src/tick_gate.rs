//! Lockstep: a tick advances when every registered robot has sent its command for
//! it. The gate collects them and hands them out in robot id order.

use cell_shared::frames::{ActuatorCmd, RejectReason};
use std::collections::{BTreeMap, BTreeSet};

#[derive(Debug, Default, Clone)]
pub struct TickGate {
    registered: BTreeSet<u32>,
    pending: BTreeMap<u32, ActuatorCmd>,
}

impl TickGate {
    pub fn register(&mut self, robot: u32) {
        self.registered.insert(robot);
    }

    /// Takes a robot out of the tick (it left or went silent); its pending command
    /// is dropped.
    pub fn unregister(&mut self, robot: u32) {
        self.registered.remove(&robot);
        self.pending.remove(&robot);
    }

    pub fn is_registered(&self, robot: u32) -> bool {
        self.registered.contains(&robot)
    }

    pub fn registered(&self) -> impl Iterator<Item = u32> + '_ {
        self.registered.iter().copied()
    }

    /// Offers the command of a registered robot for the current tick.
    pub fn offer(&mut self, cmd: ActuatorCmd) -> Result<(), RejectReason> {
        if !self.registered.contains(&cmd.robot) {
            return Err(RejectReason::NotRegistered);
        }
        if self.pending.contains_key(&cmd.robot) {
            return Err(RejectReason::Duplicate);
        }
        self.pending.insert(cmd.robot, cmd);
        Ok(())
    }

    /// Real time: the latest command of a registered robot in the period counts;
    /// the one it supersedes, if any, is returned (it gets no answer).
    pub fn replace(&mut self, cmd: ActuatorCmd) -> Result<Option<ActuatorCmd>, RejectReason> {
        if !self.registered.contains(&cmd.robot) {
            return Err(RejectReason::NotRegistered);
        }
        Ok(self.pending.insert(cmd.robot, cmd))
    }

    /// Every registered robot has its command in (and there is at least one).
    pub fn ready(&self) -> bool {
        !self.registered.is_empty() && self.registered.iter().all(|r| self.pending.contains_key(r))
    }

    /// Registered robots whose command is missing.
    pub fn missing(&self) -> Vec<u32> {
        self.registered
            .iter()
            .copied()
            .filter(|r| !self.pending.contains_key(r))
            .collect()
    }

    /// The commands of this tick in robot id order; the gate is empty after.
    pub fn take(&mut self) -> Vec<ActuatorCmd> {
        std::mem::take(&mut self.pending).into_values().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::frames::{CommandKind, Header};

    fn cmd(robot: u32) -> ActuatorCmd {
        ActuatorCmd::new(Header::new(robot, 0, 0, 0), robot, CommandKind::Noop)
    }

    #[test]
    fn ready_only_when_every_registered_robot_sent() {
        let mut g = TickGate::default();
        assert!(!g.ready(), "no robot, no tick");
        g.register(2);
        g.register(1);
        g.offer(cmd(2)).expect("registered");
        assert!(!g.ready());
        assert_eq!(g.missing(), vec![1]);
        g.offer(cmd(1)).expect("registered");
        assert!(g.ready());
        let order: Vec<_> = g.take().iter().map(|c| c.robot).collect();
        assert_eq!(order, vec![1, 2], "id order, whatever the arrival order");
        assert!(!g.ready());
    }

    #[test]
    fn duplicates_and_strangers_are_refused() {
        let mut g = TickGate::default();
        g.register(1);
        assert_eq!(g.offer(cmd(3)), Err(RejectReason::NotRegistered));
        g.offer(cmd(1)).expect("first");
        assert_eq!(g.offer(cmd(1)), Err(RejectReason::Duplicate));
    }

    #[test]
    fn real_time_keeps_the_latest_command_of_registered_robots_only() {
        let mut g = TickGate::default();
        assert_eq!(g.replace(cmd(1)), Err(RejectReason::NotRegistered));
        g.register(1);
        assert_eq!(g.replace(cmd(1)), Ok(None));
        let mut later = cmd(1);
        later.kind = CommandKind::Grasp as u8;
        assert_eq!(
            g.replace(later),
            Ok(Some(cmd(1))),
            "the first is superseded"
        );
        assert_eq!(g.take(), vec![later]);
    }

    #[test]
    fn unregistering_a_silent_robot_lets_the_tick_go() {
        let mut g = TickGate::default();
        g.register(1);
        g.register(2);
        g.offer(cmd(1)).expect("registered");
        g.unregister(2);
        assert!(g.ready());
    }
}
