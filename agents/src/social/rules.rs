//! Communication rules, enforced on both sides: a sender asks [`Organization::may_send`]
//! before it sends; a receiver asks [`Organization::admit`] before it acts, and
//! counts what it drops by reason.

use cell_shared::config::{Addressing, AgentKind, CellConfig, Role, RuleConfig};
use cell_shared::frames::{
    heard_slot, Collab, CollabKind, DropReason, Message, SocialState, BROADCAST, CELL_WIDE,
};
use std::collections::BTreeMap;

/// What one agent may do: the union of its roles' rules.
#[derive(Debug, Clone, PartialEq)]
pub struct Permissions {
    pub roles: Vec<Role>,
    pub initiate: bool,
    pub send: Vec<CollabKind>,
    pub to: Vec<Addressing>,
    /// City-block cells; `None`: the whole grid.
    pub range: Option<u32>,
}

impl Permissions {
    fn of(roles: &[Role], rule: impl Fn(Role) -> RuleConfig, range: Option<u32>) -> Self {
        let mut p = Permissions {
            roles: roles.to_vec(),
            initiate: false,
            send: Vec::new(),
            to: Vec::new(),
            range,
        };
        for &role in roles {
            let r = rule(role);
            p.initiate |= r.initiate;
            for k in r.send {
                if !p.send.contains(&k) {
                    p.send.push(k);
                }
            }
            for a in r.to {
                if !p.to.contains(&a) {
                    p.to.push(a);
                }
            }
        }
        p
    }

    pub fn role_bits(&self) -> u8 {
        self.roles.iter().fold(0, |b, r| b | r.bit())
    }
}

/// Why a sender did not send.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Suppressed {
    /// Its roles do not allow the kind.
    Kind,
    /// It may not start a conversation.
    Initiate,
    /// Its roles do not allow the addressing.
    Addressing,
    /// The addressee is out of range.
    Range,
}

/// The addressing of a frame.
pub fn addressing(frame: &Collab) -> Addressing {
    if frame.to != BROADCAST {
        Addressing::One
    } else if frame.group != 0 {
        Addressing::Group
    } else {
        Addressing::Broadcast
    }
}

/// City-block distance on the grid.
pub fn distance(a: [u16; 2], b: [u16; 2]) -> u32 {
    a[0].abs_diff(b[0]) as u32 + a[1].abs_diff(b[1]) as u32
}

/// The cell's organization as every agent knows it from the cell file.
#[derive(Debug, Clone)]
pub struct Organization {
    agents: BTreeMap<u32, (AgentKind, Permissions, Vec<u32>)>,
    /// Agents that may lead, lowest id first.
    pub leader_capable: Vec<u32>,
}

impl Organization {
    pub fn new(cell: &CellConfig) -> Self {
        let agents = cell
            .agents
            .iter()
            .map(|a| {
                let p =
                    Permissions::of(&cell.roles_of(a), |r| cell.social.rule(r), cell.range_of(a));
                (a.id, (a.kind, p, a.groups.clone()))
            })
            .collect();
        Self {
            agents,
            leader_capable: cell.leader_capable(),
        }
    }

    pub fn permissions(&self, id: u32) -> Option<&Permissions> {
        self.agents.get(&id).map(|(_, p, _)| p)
    }

    pub fn kind(&self, id: u32) -> Option<AgentKind> {
        self.agents.get(&id).map(|(k, _, _)| *k)
    }

    pub fn robots(&self) -> impl Iterator<Item = u32> + '_ {
        self.agents
            .iter()
            .filter(|(_, (k, _, _))| *k == AgentKind::Robot)
            .map(|(id, _)| *id)
    }

    /// How far agents `a` and `b` hear each other: the shorter of their ranges
    /// (`None`: over the whole grid).
    pub fn reach(&self, a: u32, b: u32) -> Option<u32> {
        let range = |id| self.permissions(id).and_then(|p| p.range);
        match (range(a), range(b)) {
            (Some(x), Some(y)) => Some(x.min(y)),
            (x, y) => x.or(y),
        }
    }

    /// Whether agents `a` at `pa` and `b` at `pb` hear each other.
    pub fn in_reach(&self, a: u32, pa: [u16; 2], b: u32, pb: [u16; 2]) -> bool {
        self.reach(a, b).is_none_or(|r| distance(pa, pb) <= r)
    }

    pub fn in_group(&self, id: u32, group: u32) -> bool {
        self.agents
            .get(&id)
            .is_some_and(|(_, _, g)| g.contains(&group))
    }

    /// Whether `from` may send `kind` with this addressing, and — for a message to
    /// one agent whose position is known — whether it is in range.
    pub fn may_send(
        &self,
        from: u32,
        kind: CollabKind,
        how: Addressing,
        distance_to: Option<u32>,
    ) -> Result<(), Suppressed> {
        let Some(p) = self.permissions(from) else {
            return Err(Suppressed::Kind);
        };
        if !p.send.contains(&kind) {
            return Err(Suppressed::Kind);
        }
        if kind.initiates() && !p.initiate {
            return Err(Suppressed::Initiate);
        }
        if !p.to.contains(&how) {
            return Err(Suppressed::Addressing);
        }
        if let (Some(r), Some(d)) = (p.range, distance_to) {
            if d > r {
                return Err(Suppressed::Range);
            }
        }
        Ok(())
    }

    /// Sends `c` from agent `from` standing at `here` (into `out`, stamped with
    /// `here` for the receivers' range rule) when its rules allow it; counts it as
    /// sent or suppressed in `stats`. `to_pos`: where the addressee stands, if
    /// known (for the range). Returns whether it was sent.
    pub fn send(
        &self,
        from: u32,
        here: [u16; 2],
        mut c: Collab,
        to_pos: Option<[u16; 2]>,
        stats: &mut SocialState,
        out: &mut Vec<Collab>,
    ) -> bool {
        let Some(kind) = c.kind() else { return false };
        let d = to_pos.map(|p| distance(here, p));
        match self.may_send(from, kind, addressing(&c), d) {
            Ok(()) => {
                c.x = here[0];
                c.y = here[1];
                out.push(c);
                stats.sent += 1;
                true
            }
            Err(why) => {
                tracing::debug!(agent = from, "not sent ({why:?}): {kind:?}");
                stats.suppressed += 1;
                false
            }
        }
    }

    /// What agent `me` at `here` acts on in `frame`: the message of one meant for
    /// it and admitted; a frame meant for it but refused is counted in `stats` by
    /// reason.
    pub fn receive(
        &self,
        frame: &Collab,
        me: u32,
        here: [u16; 2],
        stats: &mut SocialState,
    ) -> Option<Message> {
        if !self.addressed_to(frame, me) {
            return None;
        }
        match self.admit(frame, me, here) {
            Ok(m) => {
                stats.received += 1;
                stats.heard[heard_slot(frame.header.sender)] += 1;
                Some(m)
            }
            Err(why) => {
                stats.dropped[why as usize] += 1;
                None
            }
        }
    }

    /// Whether the frame is meant for agent `me` at all (not counted when not).
    pub fn addressed_to(&self, frame: &Collab, me: u32) -> bool {
        frame.header.sender != me
            && match addressing(frame) {
                Addressing::One => frame.to == me,
                Addressing::Group => self.in_group(me, frame.group),
                Addressing::Broadcast => true,
            }
    }

    /// What agent `me`, standing at `here`, acts on in `frame`. Checks the
    /// version, that the frame decodes, the sender, its rules, and — but for a
    /// heartbeat or a frame marked cell-wide — the range (the shorter of the
    /// sender's and the receiver's).
    pub fn admit(&self, frame: &Collab, me: u32, here: [u16; 2]) -> Result<Message, DropReason> {
        if !frame.header.is_current() {
            return Err(DropReason::ContractVersion);
        }
        let message = frame.message().map_err(|why| {
            tracing::debug!(
                agent = me,
                from = frame.header.sender,
                "malformed collab: {why}"
            );
            DropReason::Malformed
        })?;
        let kind = message.kind();
        let Some(sender) = self.permissions(frame.header.sender) else {
            return Err(DropReason::UnknownSender);
        };
        if !sender.send.contains(&kind)
            || (kind.initiates() && !sender.initiate)
            || !sender.to.contains(&addressing(frame))
        {
            return Err(DropReason::NotAllowed);
        }
        // A heartbeat goes cell-wide: it is how agents know who is alive (and the
        // coordinator's names the part it takes next). Were it cut by range, an
        // agent out of reach would count as gone, and a second leader would rise.
        // A frame marked cell-wide (a call for a holder nobody in reach answered,
        // and the talk about it) is heard everywhere too.
        let wide = kind == CollabKind::Heartbeat || frame.flags & CELL_WIDE != 0;
        let from = frame.header.sender;
        if !wide && !self.in_reach(from, [frame.x, frame.y], me, here) {
            return Err(DropReason::OutOfRange);
        }
        Ok(message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::frames::{Header, Help};

    fn cell(extra: &str) -> CellConfig {
        let text = format!(
            "[scenario]\ntwo_robot_insertions = false\n[[agents]]\nkind = \"robot\"\nid = 1\nroles = [\"leader\"]\nhome = [0, 0]\n\
             [[agents]]\nkind = \"robot\"\nid = 2\nroles = [\"follower\"]\nhome = [20, 0]\n\
             [[agents]]\nkind = \"fixture\"\nid = 9\nroles = [\"coordinator\"]\n{extra}"
        );
        CellConfig::from_toml_str(&text, "t").expect("valid")
    }

    fn frame(from: u32, message: Message, to: u32, at: [u16; 2]) -> Collab {
        let mut c = Collab::carrying(to, 0, message);
        c.header = Header::new(from, 0, 0, 0);
        c.x = at[0];
        c.y = at[1];
        c
    }

    const BID: Message = Message::Propose { cost: 1.0 };

    #[test]
    fn a_follower_may_answer_but_not_call_for_proposals() {
        let org = Organization::new(&cell(""));
        use Addressing::*;
        assert_eq!(
            org.may_send(2, CollabKind::CallForProposals, Broadcast, None),
            Err(Suppressed::Kind)
        );
        assert_eq!(org.may_send(2, CollabKind::Propose, One, None), Ok(()));
        assert_eq!(
            org.may_send(1, CollabKind::CallForProposals, Broadcast, None),
            Ok(())
        );
        // A receiver drops a call the sender's roles do not allow.
        let cfp = frame(2, Message::CallForProposals, BROADCAST, [20, 0]);
        assert_eq!(org.admit(&cfp, 1, [0, 0]), Err(DropReason::NotAllowed));
    }

    #[test]
    fn a_rule_that_may_send_a_kind_but_not_initiate_still_may_not_start() {
        let org = Organization::new(&cell(
            "[social.rules.follower]\ninitiate = false\nsend = [\"call_for_proposals\", \"propose\"]\nto = [\"broadcast\", \"one\"]\n",
        ));
        assert_eq!(
            org.may_send(2, CollabKind::CallForProposals, Addressing::Broadcast, None),
            Err(Suppressed::Initiate)
        );
    }

    #[test]
    fn range_is_the_narrower_of_sender_and_receiver() {
        let org = Organization::new(&cell(
            "[social.rules.follower]\ninitiate = false\nsend = [\"propose\"]\nto = [\"one\", \"broadcast\"]\nrange = 5\n",
        ));
        let help = frame(9, Message::RequestHelp(Help::Hold), BROADCAST, [28, 16]);
        assert!(org.admit(&help, 2, [26, 14]).is_ok());
        assert_eq!(org.admit(&help, 2, [20, 0]), Err(DropReason::OutOfRange));
        // The leader listens over the whole grid, but the fixture's words reach
        // 16 cells (the coordinator's range); its heartbeat reaches every agent.
        assert!(org.admit(&help, 1, [20, 8]).is_ok());
        assert_eq!(org.admit(&help, 1, [20, 7]), Err(DropReason::OutOfRange));
        let beat = Message::Heartbeat {
            load: 0.0,
            leader: 1,
            roles: 0,
            lacks_plans: false,
        };
        assert!(org
            .admit(&frame(9, beat, BROADCAST, [28, 16]), 1, [0, 0])
            .is_ok());
        assert_eq!(
            org.may_send(2, CollabKind::Propose, Addressing::One, Some(6)),
            Err(Suppressed::Range)
        );
    }

    #[test]
    fn a_frame_marked_cell_wide_is_heard_over_any_range_and_unknown_flags_are_malformed() {
        let org = Organization::new(&cell(""));
        let mut help = frame(9, Message::RequestHelp(Help::Hold), BROADCAST, [28, 16]);
        assert_eq!(org.admit(&help, 1, [0, 0]), Err(DropReason::OutOfRange));
        help.flags = CELL_WIDE;
        assert!(org.admit(&help, 1, [0, 0]).is_ok());
        help.flags = 2;
        assert_eq!(org.admit(&help, 1, [27, 16]), Err(DropReason::Malformed));
        help.flags = 0;
        help._pad = [0, 1];
        assert_eq!(org.admit(&help, 1, [27, 16]), Err(DropReason::Malformed));
    }

    #[test]
    fn with_the_range_rule_switched_off_range_decides_nothing() {
        let org = Organization::new(&cell(
            "[social]\nrange_rule = false\n[social.rules.follower]\ninitiate = false\nsend = [\"propose\"]\nto = [\"one\", \"broadcast\"]\nrange = 5\n",
        ));
        let help = frame(9, Message::RequestHelp(Help::Hold), BROADCAST, [28, 16]);
        assert!(org.admit(&help, 2, [20, 0]).is_ok());
        assert!(org
            .may_send(2, CollabKind::Propose, Addressing::One, Some(6))
            .is_ok());
    }

    #[test]
    fn unknown_kinds_senders_and_versions_are_dropped_by_reason() {
        let org = Organization::new(&cell(""));
        let mut bad = frame(1, BID, 2, [0, 0]);
        bad.kind = 200;
        assert_eq!(org.admit(&bad, 2, [0, 0]), Err(DropReason::Malformed));
        let stranger = frame(77, BID, 2, [0, 0]);
        assert_eq!(
            org.admit(&stranger, 2, [0, 0]),
            Err(DropReason::UnknownSender)
        );
        let mut old = frame(1, BID, 2, [0, 0]);
        old.header.contract_version = 0;
        assert_eq!(org.admit(&old, 2, [0, 0]), Err(DropReason::ContractVersion));
        let mut nan = frame(1, BID, 2, [0, 0]);
        nan.value = f32::NAN;
        assert_eq!(org.admit(&nan, 2, [0, 0]), Err(DropReason::Malformed));
    }

    #[test]
    fn in_a_flat_team_every_robot_is_a_peer_that_holds_and_none_calls_or_teaches() {
        let org = Organization::new(&cell("[social]\norganization = \"flat\"\n"));
        use Addressing::*;
        for robot in [1, 2] {
            assert_eq!(
                org.may_send(robot, CollabKind::OfferHelp, One, None),
                Ok(())
            );
            for kind in [CollabKind::CallForProposals, CollabKind::ShareExperience] {
                assert_eq!(
                    org.may_send(robot, kind, Broadcast, None),
                    Err(Suppressed::Kind)
                );
            }
        }
        assert!(org.leader_capable.is_empty());
        // The fixture still coordinates.
        assert_eq!(
            org.may_send(9, CollabKind::RequestHelp, Broadcast, None),
            Ok(())
        );
        // With the roles switch off, the follower may criticize and offer too.
        let org = Organization::new(&cell("[social]\nroles = false\n"));
        assert_eq!(org.may_send(2, CollabKind::Criticize, One, None), Ok(()));
        assert_eq!(org.leader_capable, [1]);
    }

    #[test]
    fn only_frames_for_me_are_addressed_to_me() {
        let org = Organization::new(&cell(""));
        let one = frame(1, Message::Accept { price: 0.0 }, 2, [0, 0]);
        assert!(org.addressed_to(&one, 2));
        assert!(!org.addressed_to(&one, 9));
        let all = frame(1, Message::CallForProposals, BROADCAST, [0, 0]);
        assert!(org.addressed_to(&all, 2) && !org.addressed_to(&all, 1));
    }
}
