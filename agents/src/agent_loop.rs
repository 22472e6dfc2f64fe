//! What every agent's runtime does between its ports and its [`Brain`], pure:
//! it registers with the sim (again when dropped or when the sim restarts), keeps
//! collaboration frames and taught plans in ordered inboxes until they are due,
//! takes state, maps and feedback, and once per tick asks the brain for its turn.
//! What it wants sent it leaves in order, headers stamped, for [`AgentLoop::take`].
//! The process (`runtime`) feeds it from iceoryx2; the tools' harness feeds it
//! from the sim core directly.

use crate::awaited::Awaited;
use crate::brain::{Brain, Taught};
use crate::social::inbox::Inbox;
use anyhow::Result;
use cell_shared::clock::Clock;
use cell_shared::frames::*;
use tracing::{info, warn};

/// A frame to send, header stamped.
#[derive(Debug, Clone, PartialEq)]
pub enum Outgoing {
    Cmd(ActuatorCmd),
    Collab(Collab),
    Teach(ExperienceHeader, Vec<u8>),
    /// Boxed: by far the largest frame, sent on change and heartbeat only.
    Social(Box<SocialState>),
    Metrics(TaskMetrics),
    Vision(VisionAgentHeader, Vec<u8>),
}

/// One header stamper per topic the agent publishes.
struct Stamps {
    cmd: HeaderStamper,
    collab: HeaderStamper,
    experience: HeaderStamper,
    social: HeaderStamper,
    metrics: HeaderStamper,
    vision: HeaderStamper,
}

impl Stamps {
    fn new(id: u32) -> Self {
        Self {
            cmd: HeaderStamper::new(id),
            collab: HeaderStamper::new(id),
            experience: HeaderStamper::new(id),
            social: HeaderStamper::new(id),
            metrics: HeaderStamper::new(id),
            vision: HeaderStamper::new(id),
        }
    }
}

/// The runtime of agent `id`, without ports.
pub struct AgentLoop {
    id: u32,
    stamps: Stamps,
    clock: Box<dyn Clock>,
    registered: bool,
    /// The sim's tick when it last answered our registration.
    registered_tick: u64,
    register_tries: u32,
    /// Tick of the last state answered.
    last_acted: Option<u64>,
    latest: Option<SimState>,
    /// Frames ignored (another contract version, another sender than the sim).
    ignored: u64,
    map_seq: Option<u64>,
    /// The map of this batch, applied after its feedback.
    pending_map: Option<(MapHeader, Vec<u8>)>,
    inbox: Inbox<Collab>,
    taught: Inbox<Taught>,
    lockstep: bool,
    started_ns: u64,
    out: Vec<Outgoing>,
    /// Wake-ups while the cell ran, and ticks answered (sent with every command).
    wakeups: u32,
    turns: u32,
    /// In a lockstep cell over several hosts: what a turn waits for.
    awaited: Option<Awaited>,
}

impl std::fmt::Debug for AgentLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AgentLoop")
            .field("id", &self.id)
            .field("registered", &self.registered)
            .finish_non_exhaustive()
    }
}

impl AgentLoop {
    /// The runtime of agent `id`; it asks the sim to register it at once.
    pub fn new(id: u32, lockstep: bool, clock: Box<dyn Clock>) -> Self {
        let started_ns = clock.now_ns();
        let mut l = Self {
            id,
            stamps: Stamps::new(id),
            clock,
            registered: false,
            registered_tick: 0,
            register_tries: 0,
            last_acted: None,
            latest: None,
            ignored: 0,
            map_seq: None,
            pending_map: None,
            inbox: Inbox::new(lockstep),
            taught: Inbox::new(lockstep),
            lockstep,
            started_ns,
            out: Vec::new(),
            wakeups: 0,
            turns: 0,
            awaited: None,
        };
        l.register();
        l
    }

    /// In lockstep, act on a state only once what it follows is in hand (the
    /// answer to our command, the peers' frames it counts, its map, and with
    /// `sensor` the fixture's sensor frame): for a cell over several hosts,
    /// where any of it may come after the state ([`Awaited`]).
    pub fn await_frames(&mut self, sensor: bool) {
        if self.lockstep {
            self.awaited = Some(Awaited::new(sensor));
        }
    }

    /// Turns that went on without all their state followed (see [`Awaited`]).
    pub fn gave_up_waiting(&self) -> u64 {
        self.awaited.as_ref().map_or(0, |a| a.gave_up)
    }

    /// What to send, in order, since the last call.
    pub fn take(&mut self) -> Vec<Outgoing> {
        std::mem::take(&mut self.out)
    }

    pub fn registered(&self) -> bool {
        self.registered
    }

    /// Queues a command; returns its sequence number.
    fn send_cmd(&mut self, kind: CommandKind, d: [i8; 3], arg: i8, tick: u64) -> u64 {
        self.send_cmd_with(kind, d, arg, tick, (0, 0))
    }

    /// Queues a command sent with `(collab, taught)` frames of its tick.
    fn send_cmd_with(
        &mut self,
        kind: CommandKind,
        d: [i8; 3],
        arg: i8,
        tick: u64,
        sent: (usize, usize),
    ) -> u64 {
        let mut c = ActuatorCmd::new(
            self.stamps.cmd.next(tick, self.clock.as_ref()),
            self.id,
            kind,
        );
        (c.dx, c.dy, c.dz, c.arg) = (d[0], d[1], d[2], arg);
        (c.wakeups, c.turns) = (self.wakeups, self.turns);
        c.collab_sent = u16::try_from(sent.0).unwrap_or(u16::MAX);
        c.taught_sent = u16::try_from(sent.1).unwrap_or(u16::MAX);
        self.out.push(Outgoing::Cmd(c));
        c.header.seq
    }

    fn register(&mut self) {
        self.register_tries += 1;
        if self.register_tries.is_multiple_of(20) {
            info!(
                agent = self.id,
                "still no answer from the sim after {} tries; waiting", self.register_tries
            );
        }
        self.send_cmd(CommandKind::Register, [0; 3], 0, 0);
    }

    /// The process woke up (for `wakeups_per_tick`; counted while the cell runs).
    pub fn woke(&mut self) {
        if self
            .latest
            .is_some_and(|s| s.phase() == Some(SimPhase::Running))
        {
            self.wakeups = self.wakeups.wrapping_add(1);
        }
    }

    /// Leaving on purpose: the sim does not wait for it any more.
    pub fn leave(&mut self) {
        self.send_cmd(CommandKind::Deregister, [0; 3], 0, 0);
    }

    /// Now and then: ask again while unregistered, and while no episode runs send
    /// the social state (so an inspector attaching to an idle cell sees it).
    pub fn timer(&mut self, brain: &mut dyn Brain) {
        if !self.registered {
            self.register();
        }
        let running = self
            .latest
            .is_some_and(|s| s.phase() == Some(SimPhase::Running));
        if self.registered && !running {
            if let Some(mut s) = brain.social() {
                let tick = self.latest.map_or(0, |l| l.header.tick);
                s.header = self.stamps.social.next(tick, self.clock.as_ref());
                s.idle = 1;
                self.out.push(Outgoing::Social(Box::new(s)));
            }
        }
    }

    /// Passes frames of the sim that speak our contract version; ignores and
    /// counts the rest, with a log line now and then.
    fn is_from_sim(&mut self, header: &Header, what: &str) -> bool {
        if header.is_current() && header.sender == SIM_SENDER {
            return true;
        }
        self.ignored += 1;
        if self.ignored.is_power_of_two() {
            let why = if header.is_current() {
                format!("from sender {} (not the sim)", header.sender)
            } else {
                format!(
                    "of contract version {} (this agent speaks {CONTRACT_VERSION})",
                    header.contract_version
                )
            };
            warn!(
                agent = self.id,
                "ignored {} frame(s); latest a {what} {why}", self.ignored
            );
        }
        false
    }

    /// A collaboration frame: it waits in the inbox until it is due.
    pub fn collab(&mut self, c: Collab) {
        if let Some(a) = &mut self.awaited {
            a.collab(c.header.tick);
        }
        self.inbox
            .push(c.header.tick, c.header.sender, c.header.seq, c);
    }

    /// A taught plan: it waits until it is due, like a collaboration frame.
    pub fn taught(&mut self, h: ExperienceHeader, payload: Vec<u8>) {
        if let Some(a) = &mut self.awaited {
            a.taught(h.header.tick);
        }
        self.taught
            .push(h.header.tick, h.header.sender, h.header.seq, (h, payload));
    }

    /// A state of the sim; the latest counts.
    pub fn state(&mut self, s: SimState) {
        if !self.is_from_sim(&s.header, "sim/state") {
            return;
        }
        if self.latest.is_some_and(|l| s.header.seq < l.header.seq) && self.registered {
            // A new sim counts from 0: it does not know us yet.
            warn!(agent = self.id, "the sim restarted; registering again");
            self.registered = false;
            self.last_acted = None;
            self.map_seq = None;
            self.register();
        }
        self.latest = Some(s);
    }

    /// The fixture's sensor (only a fixture's runtime can open it): to the brain
    /// at once, ahead of the state it comes with.
    pub fn sensor(&mut self, s: FixtureSensor, brain: &mut dyn Brain) {
        if self.is_from_sim(&s.header, "fixture/sensor") {
            if let Some(a) = &mut self.awaited {
                a.sensor(s.header.tick);
            }
            brain.on_sensor(&s);
        }
    }

    /// A map: taken now but applied after the feedback of the batch (the sim
    /// answers a tick before it sends the next episode's map).
    pub fn map(&mut self, h: MapHeader, cells: &[u8]) {
        if !self.is_from_sim(&h.header, "vision/map") {
            return;
        }
        match h.validate(cells) {
            Ok(()) => self.pending_map = Some((h, cells.to_vec())),
            Err(e) => warn!(agent = self.id, "ignored a malformed map: {e}"),
        }
    }

    /// The sim's answer to a command (anyone's: only ours count).
    pub fn feedback(&mut self, f: ActuatorFeedback, brain: &mut dyn Brain) {
        if f.cmd_sender != self.id || !self.is_from_sim(&f.header, "actuator/feedback") {
            return;
        }
        if let Some(a) = &mut self.awaited {
            a.answered(f.cmd_seq);
        }
        match f.outcome() {
            Some(Outcome::Registered) => {
                // Only a new registration lets the agent answer the current tick
                // again (a late answer to a retry must not).
                if !self.registered {
                    if let Some(a) = &mut self.awaited {
                        a.registered();
                    }
                    info!(agent = self.id, "registered with the sim");
                    self.registered = true;
                    self.registered_tick = f.header.tick;
                    self.last_acted = None;
                }
            }
            Some(Outcome::Rejected)
                if RejectReason::from_code(f.detail) == Some(RejectReason::NotRegistered) =>
            {
                warn!(
                    agent = self.id,
                    "the sim no longer counts this agent; registering again"
                );
                self.registered = false;
                self.register();
            }
            // A slow arm's refused move is the robot's to count, not a fault.
            Some(Outcome::Rejected) if f.arm_was_busy() => brain.on_feedback(&f),
            Some(Outcome::Rejected) => warn!(
                agent = self.id,
                "command {} rejected: {:?}",
                f.cmd_seq,
                RejectReason::from_code(f.detail)
            ),
            _ => brain.on_feedback(&f),
        }
    }

    /// The end of a batch of frames: the map (when new), the reports, the turn.
    pub fn end_batch(&mut self, brain: &mut dyn Brain) -> Result<()> {
        if let Some((h, cells)) = self
            .pending_map
            .take()
            .filter(|(h, _)| Some(h.map_seq) != self.map_seq)
        {
            self.map_seq = Some(h.map_seq);
            self.report(brain);
            if let Some(mut v) = brain.on_map(&h, &cells)? {
                v.header.header = self.stamps.vision.next(h.header.tick, self.clock.as_ref());
                self.out.push(Outgoing::Vision(v.header, v.shadow));
            }
        }
        self.report(brain);
        self.act(brain);
        Ok(())
    }

    fn report(&mut self, brain: &mut dyn Brain) {
        for mut m in brain.after_frames() {
            m.header = self.stamps.metrics.next(m.header.tick, self.clock.as_ref());
            self.out.push(Outgoing::Metrics(m));
        }
    }

    fn act(&mut self, brain: &mut dyn Brain) {
        let Some(state) = self.latest else {
            return;
        };
        if !self.registered || state.phase() != Some(SimPhase::Running) {
            return;
        }
        let tick = state.header.tick;
        if self.last_acted == Some(tick) {
            return;
        }
        if state.robot(self.id).is_some_and(|r| r.registered == 0) {
            if tick > self.registered_tick {
                // Dropped since (silent past the sim's stall timeout), and the
                // sim's one notice lost among everyone's feedback: the state says
                // so, and waiting for a fresh one would wait for ever.
                warn!(
                    agent = self.id,
                    "the sim's state of tick {tick} no longer counts this agent; registering again"
                );
                self.registered = false;
                self.register();
            }
            // Else the state predates our registration; the sim sends a fresh one.
            return;
        }
        if let Some(a) = &mut self.awaited {
            let map = state.map_seq == 0 || self.map_seq == Some(state.map_seq);
            if !a.ready(&state, map, self.clock.now_ns()) {
                return;
            }
        }
        let now = if self.lockstep {
            tick
        } else {
            self.clock.now_ns().saturating_sub(self.started_ns) / 1_000_000
        };
        let due = self.inbox.due(tick);
        let taught = self.taught.due(tick);
        let turn = brain.on_tick(&state, due, taught, now);
        self.last_acted = Some(tick);
        self.turns = self.turns.wrapping_add(1);
        let sent = (turn.collab.len(), turn.teach.len());
        // Collaboration first: a peer acting on tick t+1 must have it in hand.
        for mut c in turn.collab {
            c.header = self.stamps.collab.next(tick, self.clock.as_ref());
            self.out.push(Outgoing::Collab(c));
        }
        for (mut h, payload) in turn.teach {
            h.header = self.stamps.experience.next(tick, self.clock.as_ref());
            self.out.push(Outgoing::Teach(h, payload));
        }
        if let Some(mut s) = turn.social {
            s.header = self.stamps.social.next(tick, self.clock.as_ref());
            self.out.push(Outgoing::Social(Box::new(s)));
        }
        let seq = self.send_cmd_with(
            turn.kind.unwrap_or(CommandKind::Noop),
            turn.d,
            turn.arg,
            tick,
            sent,
        );
        if let Some(a) = &mut self.awaited {
            a.sent(seq, tick);
        }
        brain.on_command_sent(seq);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brain::Turn;
    use cell_shared::clock::ManualClock;

    struct Idle;
    impl Brain for Idle {
        fn on_feedback(&mut self, _: &ActuatorFeedback) {}
        fn on_tick(&mut self, _: &SimState, _: Vec<Collab>, _: Vec<Taught>, _: u64) -> Turn {
            Turn::default()
        }
    }

    fn state(tick: u64, seq: u64, registered: u8) -> SimState {
        let mut s = SimState {
            header: Header::new(SIM_SENDER, seq, tick, 0),
            phase: SimPhase::Running as u8,
            lockstep: 1,
            robot_count: 1,
            ..Default::default()
        };
        s.robots[0].id = 1;
        s.robots[0].registered = registered;
        s
    }

    fn registers(out: &[Outgoing]) -> bool {
        out.iter()
            .any(|o| matches!(o, Outgoing::Cmd(c) if c.kind == CommandKind::Register as u8))
    }

    #[test]
    fn an_agent_the_sim_dropped_registers_again_though_the_notice_was_lost() {
        let mut brain = Idle;
        let mut l = AgentLoop::new(1, true, Box::new(ManualClock::default()));
        assert!(registers(&l.take()));
        let answer = ActuatorFeedback {
            header: Header::new(SIM_SENDER, 0, 4, 0),
            robot: 1,
            cmd_sender: 1,
            cmd_kind: CommandKind::Register as u8,
            outcome: Outcome::Registered as u8,
            ..Default::default()
        };
        l.feedback(answer, &mut brain);
        // A state of the tick it registered in, from before: wait for the next.
        l.state(state(4, 1, 0));
        l.end_batch(&mut brain).expect("a turn");
        assert!(l.take().is_empty() && l.registered());
        l.state(state(5, 2, 1));
        l.end_batch(&mut brain).expect("a turn");
        assert!(!l.take().is_empty(), "it answers tick 5");
        // Dropped at tick 9; the NotRegistered notice never came.
        l.state(state(9, 3, 0));
        l.end_batch(&mut brain).expect("a turn");
        assert!(registers(&l.take()), "registers again at once");
        assert!(!l.registered());
    }
}
