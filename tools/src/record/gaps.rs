//! Accounting for every sequence number the recorder expected and did not get,
//! per service and publisher. A publisher that restarts counts from 0 again: that
//! is noted as a restart, not as a gap.

use serde::Serialize;
use std::collections::BTreeMap;

/// Counts of one publisher on one service.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct PublisherCounts {
    pub received: u64,
    /// Sequence numbers skipped (samples published but never recorded).
    pub lost: u64,
    /// Times the sequence went back (the publisher restarted).
    pub restarts: u64,
    pub last_seq: u64,
}

/// Per (service, sender) counts.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Gaps {
    pub by_service: BTreeMap<String, BTreeMap<u32, PublisherCounts>>,
}

impl Gaps {
    /// A sample of `sender` with `seq` arrived on `service`.
    pub fn saw(&mut self, service: &str, sender: u32, seq: u64) {
        let c = self
            .by_service
            .entry(service.to_string())
            .or_default()
            .entry(sender)
            .or_default();
        if c.received > 0 {
            if seq > c.last_seq + 1 {
                c.lost += seq - c.last_seq - 1;
            } else if seq <= c.last_seq {
                c.restarts += 1;
                // A restarted publisher may have sent before we saw it again.
                c.lost += seq;
            }
        } else if seq > 0 {
            // Joined late: what came before we subscribed is not ours to miss,
            // except where the service keeps history (the first sample says).
        }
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
            g.saw("a", 1, s);
        }
        g.saw("a", 2, 10); // another publisher, joined late: no loss
        g.saw("a", 2, 11);
        g.saw("a", 1, 0); // publisher 1 restarted
        g.saw("a", 1, 1);
        let c1 = &g.by_service["a"][&1];
        assert_eq!((c1.received, c1.lost, c1.restarts), (7, 2, 1));
        let c2 = &g.by_service["a"][&2];
        assert_eq!((c2.received, c2.lost), (2, 0));
        assert_eq!(g.total_lost(), 2);
    }
}
