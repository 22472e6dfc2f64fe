//! Accounting for every sequence number the recorder expected and did not get,
//! per service and sender. Each publisher port (iceoryx2's id of it) is followed
//! on its own: a publisher that restarts is a new port counting from 0 again,
//! noted as a restart, not as a gap; a process that sends in another's name is a
//! port of its own too and cannot muddle the real one's count. Frames of another
//! host come through its link's ports: a link started again is a new port whose
//! numbers go on, and only what it skipped counts as lost.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Counts of one publisher on one service.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PublisherCounts {
    pub received: u64,
    /// Sequence numbers skipped (samples published but never recorded).
    pub lost: u64,
    /// Times a new publisher port sent in this sender's name (it restarted), or
    /// a port's sequence went back.
    pub restarts: u64,
    pub last_seq: u64,
    /// The last sequence number of each of its publisher ports.
    #[serde(skip)]
    ports: BTreeMap<u128, u64>,
}

/// Per (service, sender) counts.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Gaps {
    pub by_service: BTreeMap<String, BTreeMap<u32, PublisherCounts>>,
}

impl Gaps {
    /// A sample of `sender` with `seq` arrived on `service` from publisher `port`.
    pub fn saw(&mut self, service: &str, sender: u32, port: u128, seq: u64) {
        let c = self
            .by_service
            .entry(service.to_string())
            .or_default()
            .entry(sender)
            .or_default();
        match c.ports.get(&port).copied() {
            // Sequence numbers come in frames: no arithmetic on them may overflow.
            Some(last) if seq > last.saturating_add(1) => {
                c.lost = c.lost.saturating_add(seq - last - 1)
            }
            Some(last) if seq <= last => c.restarts += 1,
            Some(_) => {}
            None if c.received > 0 => {
                c.restarts += 1;
                // A restarted publisher counts from 0 again and may have sent
                // before we saw it: those are lost. A new port whose numbers go
                // on from the sender's last is the sender's frames through a new
                // port (a link between hosts started again): only the numbers
                // it skipped are lost.
                let skipped = match seq.checked_sub(c.last_seq) {
                    Some(ahead) if ahead > 0 => ahead - 1,
                    _ => seq,
                };
                c.lost = c.lost.saturating_add(skipped);
            }
            // Joined late: what came before we subscribed is not ours to miss.
            None => {}
        }
        c.ports.insert(port, seq);
        c.received += 1;
        c.last_seq = seq;
    }

    pub fn total_lost(&self) -> u64 {
        self.by_service
            .values()
            .flat_map(|m| m.values())
            .map(|c| c.lost)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_gaps_and_restarts_per_publisher() {
        let mut g = Gaps::default();
        for s in [0, 1, 2, 5, 6] {
            g.saw("a", 1, 100, s);
        }
        g.saw("a", 2, 200, 10); // another publisher, joined late: no loss
        g.saw("a", 2, 200, 11);
        g.saw("a", 1, 101, 0); // publisher 1 restarted: a new port
        g.saw("a", 1, 101, 1);
        let c1 = &g.by_service["a"][&1];
        assert_eq!((c1.received, c1.lost, c1.restarts), (7, 2, 1));
        let c2 = &g.by_service["a"][&2];
        assert_eq!((c2.received, c2.lost), (2, 0));
        assert_eq!(g.total_lost(), 2);
    }

    #[test]
    fn a_link_started_again_counts_only_what_it_skipped() {
        let mut g = Gaps::default();
        for s in 0..100 {
            g.saw("a", 3, 100, s);
        }
        // The link died after 99 and its successor carries 105 on.
        g.saw("a", 3, 101, 105);
        g.saw("a", 3, 101, 106);
        let c = &g.by_service["a"][&3];
        assert_eq!((c.received, c.lost, c.restarts), (102, 5, 1));
    }

    #[test]
    fn a_process_sending_in_anothers_name_does_not_muddle_its_count() {
        let mut g = Gaps::default();
        for s in 0..5 {
            g.saw("a", 1, 100, s);
            g.saw("a", 1, 999, s % 2); // an impostor with its own numbers
        }
        let c = &g.by_service["a"][&1];
        assert_eq!(c.lost, 0, "{c:?}");
        let mut g = Gaps::default();
        for seq in [u64::MAX, 0, u64::MAX, 3] {
            g.saw("b", 7, 1, seq);
            g.saw("b", 7, 2, seq);
        }
    }
}
