//! The shadowed hidden layer (spec eq. 1–3): X*[i][j] = 1 on an obstacle,
//! alpha / d where 0 < d ≤ l_max (d: Manhattan distance to the nearest obstacle),
//! 0 elsewhere. Computed in O(n·m) by a two-pass city-block distance transform.

/// A binary map: `cells[i * m + j]` for row i (of n) and column j (of m).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct BinaryMap {
    pub n: usize,
    pub m: usize,
    pub cells: Vec<u8>,
}

impl BinaryMap {
    pub fn new(n: usize, m: usize, cells: Vec<u8>) -> Self {
        debug_assert_eq!(cells.len(), n * m);
        Self { n, m, cells }
    }

    /// Σ X: the number of obstacle cells.
    pub fn density(&self) -> usize {
        self.cells.iter().filter(|&&c| c != 0).count()
    }
}

/// City-block distance from every cell to the nearest obstacle; `u32::MAX` when
/// the map has none. Two passes: down-right, then up-left.
pub fn distance_transform(map: &BinaryMap) -> Vec<u32> {
    let (n, m) = (map.n, map.m);
    const INF: u32 = u32::MAX / 2;
    let mut d: Vec<u32> = map
        .cells
        .iter()
        .map(|&c| if c != 0 { 0 } else { INF })
        .collect();
    for i in 0..n {
        for j in 0..m {
            let k = i * m + j;
            let mut v = d[k];
            if i > 0 {
                v = v.min(d[k - m] + 1);
            }
            if j > 0 {
                v = v.min(d[k - 1] + 1);
            }
            d[k] = v;
        }
    }
    for i in (0..n).rev() {
        for j in (0..m).rev() {
            let k = i * m + j;
            let mut v = d[k];
            if i + 1 < n {
                v = v.min(d[k + m] + 1);
            }
            if j + 1 < m {
                v = v.min(d[k + 1] + 1);
            }
            d[k] = v;
        }
    }
    for v in &mut d {
        if *v >= INF {
            *v = u32::MAX;
        }
    }
    d
}

/// X* of `map` by the distance transform.
pub fn shadow(map: &BinaryMap, alpha: f64, l_max: u32) -> Vec<f64> {
    let d = distance_transform(map);
    d.iter()
        .map(|&d| match d {
            0 => 1.0,
            d if d <= l_max => alpha / d as f64,
            _ => 0.0,
        })
        .collect()
}

/// X* by eq. 2 itself: for each cell, the max over every cell of its l_max diamond
/// of x·u (u = 1 at distance 0, alpha / d beyond), no early exit. For tests and
/// the benchmark's baseline.
pub fn shadow_brute_force(map: &BinaryMap, alpha: f64, l_max: u32) -> Vec<f64> {
    let (n, m) = (map.n as i64, map.m as i64);
    let l = l_max as i64;
    let mut out = vec![0.0; map.cells.len()];
    for i in 0..n {
        for j in 0..m {
            let mut best: f64 = 0.0;
            for di in -l..=l {
                let rest = l - di.abs();
                for dj in -rest..=rest {
                    let (a, b) = (i + di, j + dj);
                    if a < 0 || b < 0 || a >= n || b >= m {
                        continue;
                    }
                    if map.cells[(a * m + b) as usize] != 0 {
                        let d = di.abs() + dj.abs();
                        let u = if d == 0 { 1.0 } else { alpha / d as f64 };
                        best = best.max(u);
                    }
                }
            }
            out[(i * m + j) as usize] = best;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(rows: &[&str]) -> BinaryMap {
        let n = rows.len();
        let m = rows[0].len();
        let cells = rows
            .iter()
            .flat_map(|r| r.bytes().map(|b| u8::from(b == b'#')))
            .collect();
        BinaryMap::new(n, m, cells)
    }

    #[test]
    fn hand_worked_shadow() {
        // One obstacle in the middle of 5×5, alpha 0.5, l_max 2.
        let x = map(&[".....", ".....", "..#..", ".....", "....."]);
        let s = shadow(&x, 0.5, 2);
        assert_eq!(s[2 * 5 + 2], 1.0);
        assert_eq!(s[2 * 5 + 1], 0.5);
        assert_eq!(s[5 + 1], 0.25, "row 1, column 1");
        assert_eq!(s[0], 0.0, "distance 4 is beyond l_max 2");
        assert_eq!(s[2 * 5], 0.25, "distance 2");
    }

    #[test]
    fn no_obstacle_no_shadow_and_l_max_zero_is_the_map() {
        let empty = map(&["...", "..."]);
        assert!(shadow(&empty, 0.5, 3).iter().all(|&v| v == 0.0));
        let x = map(&["#..", ".#."]);
        assert_eq!(shadow(&x, 0.7, 0), vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    }

    #[test]
    fn the_nearest_obstacle_decides() {
        let x = map(&["#....#"]);
        let s = shadow(&x, 0.9, 5);
        assert_eq!(s, vec![1.0, 0.9, 0.45, 0.45, 0.9, 1.0]);
    }

    #[test]
    fn matches_brute_force_on_random_maps() {
        let mut rng = cell_shared::rng::SplitMix64::new(5);
        for _ in 0..60 {
            let (n, m) = (1 + rng.below(17), 1 + rng.below(17));
            let p = rng.unit() * 0.3;
            let cells = (0..n * m).map(|_| u8::from(rng.chance(p))).collect();
            let x = BinaryMap::new(n, m, cells);
            let l_max = rng.below(n + m + 1) as u32;
            let alpha = 0.05 + rng.unit() * 0.9;
            assert_eq!(
                shadow(&x, alpha, l_max),
                shadow_brute_force(&x, alpha, l_max),
                "{n}x{m} l_max {l_max}"
            );
        }
    }
}
