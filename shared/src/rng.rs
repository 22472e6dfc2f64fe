//! Seeded randomness: SplitMix64, small and the same on every machine, so that a run
//! is a pure function of its seed. Each user forks its own stream by a tag.

/// A SplitMix64 generator.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// An independent stream for `tag`, derived from this generator's seed state.
    pub fn fork(&self, tag: u64) -> Self {
        let mut mixer = Self::new(self.state ^ tag.wrapping_mul(0xA24B_AED4_963E_E407));
        Self::new(mixer.next_u64())
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `lo..=hi`; `lo` when the range is empty (hi < lo).
    pub fn range_i32(&mut self, lo: i32, hi: i32) -> i32 {
        if hi <= lo {
            return lo;
        }
        let span = (hi as i64 - lo as i64 + 1) as u64;
        (lo as i64 + (self.next_u64() % span) as i64) as i32
    }

    /// Uniform in `0..n` (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// Fisher–Yates shuffle.
    /// `bytes` corrupted a few times over: bytes changed, dropped, doubled, or
    /// the end cut off — outside input as it may come (for robustness tests).
    pub fn mutate(&mut self, bytes: &[u8]) -> Vec<u8> {
        let mut out = bytes.to_vec();
        for _ in 0..1 + self.below(4) {
            if out.is_empty() {
                out.push(self.next_u64() as u8);
                continue;
            }
            let at = self.below(out.len());
            match self.below(4) {
                0 => out[at] = self.next_u64() as u8,
                1 => {
                    out.remove(at);
                }
                2 => out.insert(at, out[at]),
                _ => out.truncate(at),
            }
        }
        out
    }

    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = self.below(i + 1);
            items.swap(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_and_forks_differ() {
        let mut a = SplitMix64::new(42);
        let mut b = SplitMix64::new(42);
        assert_eq!(a.next_u64(), b.next_u64());
        let mut f1 = a.fork(1);
        let mut f2 = a.fork(2);
        assert_ne!(f1.next_u64(), f2.next_u64());
    }

    #[test]
    fn ranges_stay_inside() {
        let mut r = SplitMix64::new(1);
        for _ in 0..1000 {
            let v = r.range_i32(-3, 3);
            assert!((-3..=3).contains(&v));
            assert!(r.unit() < 1.0);
        }
        assert_eq!(r.range_i32(5, 2), 5, "an empty range gives its low end");
    }
}
