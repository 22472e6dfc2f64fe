//! The ordered inbox: in lockstep, a frame sent in tick t is acted on at tick t+1,
//! and frames of one tick in sender order (then sequence), so a run does not
//! depend on which process the scheduler ran first. In real time every frame
//! received is due at once, in the same order.

use std::collections::BTreeMap;

/// A frame and the keys it is ordered by.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct Key {
    tick: u64,
    sender: u32,
    seq: u64,
    /// Arrival order: two frames claiming the same sender and sequence (a faulty
    /// or foreign process) are both kept.
    arrival: u64,
}

#[derive(Debug, Clone)]
pub struct Inbox<T> {
    waiting: BTreeMap<Key, T>,
    lockstep: bool,
    arrivals: u64,
}

impl<T> Inbox<T> {
    pub fn new(lockstep: bool) -> Self {
        Self {
            waiting: BTreeMap::new(),
            lockstep,
            arrivals: 0,
        }
    }

    pub fn push(&mut self, tick: u64, sender: u32, seq: u64, frame: T) {
        self.arrivals += 1;
        let arrival = self.arrivals;
        self.waiting.insert(
            Key {
                tick,
                sender,
                seq,
                arrival,
            },
            frame,
        );
    }

    /// Frames due at tick `now`, in order: those sent before it (lockstep), or all.
    pub fn due(&mut self, now: u64) -> Vec<T> {
        let later = if self.lockstep {
            self.waiting.split_off(&Key {
                tick: now,
                sender: 0,
                seq: 0,
                arrival: 0,
            })
        } else {
            BTreeMap::new()
        };
        std::mem::replace(&mut self.waiting, later)
            .into_values()
            .collect()
    }

    pub fn len(&self) -> usize {
        self.waiting.len()
    }

    pub fn is_empty(&self) -> bool {
        self.waiting.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lockstep_acts_on_the_previous_ticks_frames_in_sender_order() {
        let mut inbox = Inbox::new(true);
        inbox.push(5, 3, 0, "c");
        inbox.push(5, 1, 7, "a2");
        inbox.push(6, 0, 0, "later");
        inbox.push(5, 1, 6, "a1");
        inbox.push(4, 9, 0, "old");
        inbox.push(4, 9, 0, "old twin");
        assert_eq!(inbox.due(6), vec!["old", "old twin", "a1", "a2", "c"]);
        assert_eq!(inbox.due(6), Vec::<&str>::new());
        assert_eq!(inbox.due(7), vec!["later"]);
    }

    #[test]
    fn real_time_acts_on_everything_received() {
        let mut inbox = Inbox::new(false);
        inbox.push(9, 2, 0, "b");
        inbox.push(9, 1, 0, "a");
        assert_eq!(inbox.due(0), vec!["a", "b"]);
    }
}
