//! Lockstep with the recorder as a participant: the next tick waits until the
//! recorder has taken the latest state (by its sequence number: states of one
//! tick are published more than once, at registrations and episode starts) and
//! everything sent before it, so a lockstep recording holds every frame by
//! construction. A recorder silent past the stall timeout is waited for no
//! more, until it speaks again.

use tracing::{info, warn};

#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecorderWait {
    /// The sequence number of the latest state the recorder says it took.
    taken: Option<u64>,
    /// Given up on (silent past the stall timeout).
    absent: bool,
}

impl RecorderWait {
    /// The recorder took every frame up to the state of sequence number `seq`.
    pub fn took(&mut self, seq: u64) {
        if self.absent {
            info!("the recorder takes part again (it took state {seq})");
            self.absent = false;
        }
        self.taken = Some(seq);
    }

    /// Whether the next tick may start, the latest state being number `seq`.
    pub fn ready(&self, seq: u64) -> bool {
        self.absent || self.taken.is_some_and(|t| t >= seq)
    }

    /// The recorder said nothing of `tick` for `waited_ms`: go on without it.
    pub fn give_up(&mut self, tick: u64, waited_ms: u64) {
        if !self.absent {
            warn!(
                "the recorder took nothing of tick {tick} in {waited_ms} ms: going on without waiting for it (what it misses is counted as lost)"
            );
            self.absent = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_next_tick_waits_for_the_recorder_to_take_the_latest_state_until_it_is_given_up() {
        let mut w = RecorderWait::default();
        assert!(!w.ready(0), "nothing taken yet");
        w.took(0);
        assert!(w.ready(0) && !w.ready(1));
        w.give_up(1, 2000);
        assert!(w.ready(1) && w.ready(7), "not waited for while absent");
        w.took(5);
        assert!(w.ready(5) && !w.ready(6), "waited for again once it speaks");
    }
}
