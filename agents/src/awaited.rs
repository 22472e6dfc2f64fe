//! What a lockstep turn waits for in a cell over several hosts. On one host
//! everything a state follows (the sim's answer to our command, the fixture's
//! sensor, the collaboration frames and plans the peers sent with their
//! commands) is published before it, so it is in hand when the state is. A link
//! between hosts carries each service on its own channel, so any of it can come
//! after the state: the turn waits until the state's counts are met, and so acts
//! on what it would have acted on with every agent on one host.

use cell_shared::config::HOLD_LIMIT_MS;
use cell_shared::frames::SimState;
use std::collections::BTreeMap;
use tracing::warn;

/// How long a state waits for what it follows before the turn goes on without
/// it (a frame lost with a link that died never comes).
pub const HOLD_LIMIT_NS: u64 = HOLD_LIMIT_MS * 1_000_000;

#[derive(Debug, Default)]
pub struct Awaited {
    /// Collaboration frames received, by the tick they are stamped with.
    collab: BTreeMap<u64, u32>,
    /// Taught plans received, by tick.
    taught: BTreeMap<u64, u32>,
    /// Our last command, not answered yet.
    answer: Option<u64>,
    /// For an agent that reads the fixture's sensor: the tick of the latest
    /// sensor frame (the sim sends one with every state).
    sensor: Option<Option<u64>>,
    /// Since when a state has been held without a turn. The clock runs on
    /// across states: one sent again for its tick, or a later tick (the sim went
    /// on without us, our command lost with a link that died), is held on the
    /// first one's clock, else a sim ticking faster than the limit holds us for
    /// ever.
    held: Option<u64>,
    /// Registrations so far.
    registrations: u32,
    /// Registered again and not acted since: the peers' frames of the tick
    /// before came while the way to us was down (a link restarted), so they
    /// are not waited for.
    rejoined: bool,
    /// Turns that went on after [`HOLD_LIMIT_NS`] without all of it.
    pub gave_up: u64,
}

impl Awaited {
    /// For an agent that reads the fixture's sensor when `sensor`.
    pub fn new(sensor: bool) -> Self {
        Self {
            sensor: sensor.then_some(None),
            ..Self::default()
        }
    }

    pub fn collab(&mut self, tick: u64) {
        *self.collab.entry(tick).or_default() += 1;
    }

    pub fn taught(&mut self, tick: u64) {
        *self.taught.entry(tick).or_default() += 1;
    }

    pub fn sensor(&mut self, tick: u64) {
        if let Some(latest) = &mut self.sensor {
            *latest = (*latest).max(Some(tick));
        }
    }

    /// The sim answered our command `seq`.
    pub fn answered(&mut self, seq: u64) {
        if self.answer == Some(seq) {
            self.answer = None;
        }
    }

    /// The sim counts us anew (a registration): no older answer is owed.
    pub fn registered(&mut self) {
        self.answer = None;
        self.held = None;
        self.registrations += 1;
        self.rejoined = self.registrations > 1;
    }

    /// We sent command `seq` for `tick`: its answer is owed, and what came
    /// before the tick is no longer looked at.
    pub fn sent(&mut self, seq: u64, tick: u64) {
        self.answer = Some(seq);
        self.held = None;
        self.rejoined = false;
        self.collab = self.collab.split_off(&tick);
        self.taught = self.taught.split_off(&tick);
    }

    /// Whether everything state `s` follows is in hand; `map` says whether its
    /// map is.
    pub fn complete(&self, s: &SimState, map: bool) -> bool {
        let before = s.header.tick.wrapping_sub(1);
        let count = |m: &BTreeMap<u64, u32>| m.get(&before).copied().unwrap_or(0);
        map && self.answer.is_none()
            && (self.rejoined
                || (count(&self.collab) >= s.collab_sent && count(&self.taught) >= s.taught_sent))
            && self
                .sensor
                .is_none_or(|latest| latest.is_some_and(|t| t >= s.header.tick))
    }

    /// Whether to act on state `s` at `now_ns`: when it is complete, or when it
    /// has waited [`HOLD_LIMIT_NS`] (counted in `gave_up`).
    pub fn ready(&mut self, s: &SimState, map: bool, now_ns: u64) -> bool {
        if self.complete(s, map) {
            return true;
        }
        let since = *self.held.get_or_insert(now_ns);
        if now_ns.saturating_sub(since) < HOLD_LIMIT_NS {
            return false;
        }
        self.gave_up += 1;
        warn!(
            tick = s.header.tick,
            "acting without all the state follows after {} ms (answer owed: {}, collaboration frames {} of {}, plans {} of {})",
            HOLD_LIMIT_NS / 1_000_000,
            self.answer.is_some(),
            self.collab.get(&s.header.tick.wrapping_sub(1)).unwrap_or(&0),
            s.collab_sent,
            self.taught.get(&s.header.tick.wrapping_sub(1)).unwrap_or(&0),
            s.taught_sent
        );
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::frames::{Header, SIM_SENDER};

    fn state(tick: u64, seq: u64, collab: u32, taught: u32) -> SimState {
        SimState {
            header: Header::new(SIM_SENDER, seq, tick, 0),
            collab_sent: collab,
            taught_sent: taught,
            ..Default::default()
        }
    }

    #[test]
    fn a_state_waits_for_the_answer_the_frames_and_the_map_it_follows() {
        let mut a = Awaited::new(false);
        a.sent(7, 4);
        let s = state(5, 10, 2, 1);
        assert!(
            !a.complete(&s, true),
            "our command of tick 4 is not answered"
        );
        a.answered(7);
        a.collab(4);
        a.taught(4);
        a.collab(5); // a frame of the next tick does not count for this one
        assert!(!a.complete(&s, true), "one collaboration frame of two");
        a.collab(4);
        assert!(
            !a.complete(&s, false),
            "the map of the state is not in hand"
        );
        assert!(a.complete(&s, true));
        a.sent(8, 5);
        assert_eq!(
            a.collab.get(&4),
            None,
            "what came before the tick is let go"
        );
        assert_eq!(a.collab.get(&5), Some(&1));
    }

    #[test]
    fn the_fixture_waits_for_the_sensor_frame_of_the_state() {
        let mut a = Awaited::new(true);
        let s = state(3, 1, 0, 0);
        assert!(!a.complete(&s, true));
        a.sensor(2);
        assert!(!a.complete(&s, true), "an older sensor frame");
        a.sensor(3);
        assert!(a.complete(&s, true));
        assert!(
            Awaited::new(false).complete(&s, true),
            "a robot reads no sensor"
        );
    }

    #[test]
    fn a_state_held_past_the_limit_goes_on_and_is_counted() {
        let mut a = Awaited::new(false);
        a.sent(1, 0);
        let s = state(1, 2, 0, 0);
        assert!(!a.ready(&s, true, 100));
        assert!(!a.ready(&s, true, 100 + HOLD_LIMIT_NS - 1));
        assert!(a.ready(&s, true, 100 + HOLD_LIMIT_NS));
        assert_eq!(a.gave_up, 1);
        a.registered();
        assert!(
            a.ready(&state(2, 3, 0, 0), true, 0),
            "no answer owed after registering"
        );
    }

    #[test]
    fn a_state_sent_again_for_its_tick_is_held_on_the_same_clock() {
        let mut a = Awaited::new(false);
        a.sent(1, 0);
        assert!(!a.ready(&state(1, 2, 0, 0), true, 100));
        assert!(
            a.ready(&state(1, 3, 0, 0), true, 100 + HOLD_LIMIT_NS),
            "the same tick, a new sequence number: held since the first"
        );
    }

    #[test]
    fn states_of_later_ticks_are_held_on_the_first_ones_clock() {
        // Our command was lost with a link and the sim dropped us: it ticks on
        // faster than the limit, and each new state must not start it again.
        let mut a = Awaited::new(true);
        a.sent(1, 0);
        let step = HOLD_LIMIT_NS / 4;
        for (i, tick) in (1..5).enumerate() {
            a.sensor(tick);
            assert!(!a.ready(&state(tick, tick + 1, 0, 0), true, i as u64 * step));
        }
        assert!(a.ready(&state(5, 6, 0, 0), true, 4 * step));
        assert_eq!(a.gave_up, 1);
    }

    #[test]
    fn an_agent_that_registers_again_does_not_wait_for_the_frames_of_the_tick_before() {
        let mut a = Awaited::new(false);
        a.registered();
        let s = state(4, 9, 2, 0);
        assert!(!a.complete(&s, true), "the first registration waits");
        a.sent(1, 4);
        a.answered(1);
        a.registered();
        assert!(
            a.complete(&s, true),
            "rejoined: the frames came while it was cut off"
        );
        assert!(!a.complete(&s, false), "the map it still needs");
        a.sent(2, 5);
        a.answered(2);
        assert!(
            !a.complete(&state(6, 10, 1, 0), true),
            "once it acted, it waits again"
        );
    }
}
