//! Anchoring experience on a map: the shift that lays the class prototype (the map
//! a plan was learned on) best over the current map, so that a plan learned on one
//! variant is followed, shifted, on another.

/// The shift (dx, dy), each within ±`reach`, that maximizes the obstacle cells the
/// shifted prototype shares with `map` less those it puts on free cells. Ties go to
/// the smaller shift (then the lower dy, dx), so an unshifted match stays (0, 0).
pub fn best_shift(
    prototype: &[u8],
    map: &[u8],
    width: usize,
    height: usize,
    reach: i32,
) -> (i32, i32) {
    let mut best = (i64::MIN, 0i32, 0i32, 0i32);
    for dy in -reach..=reach {
        for dx in -reach..=reach {
            let mut score: i64 = 0;
            for y in 0..height as i32 {
                for x in 0..width as i32 {
                    if prototype[y as usize * width + x as usize] == 0 {
                        continue;
                    }
                    let (tx, ty) = (x + dx, y + dy);
                    let hit = tx >= 0
                        && ty >= 0
                        && tx < width as i32
                        && ty < height as i32
                        && map[ty as usize * width + tx as usize] != 0;
                    score += if hit { 1 } else { -1 };
                }
            }
            let size = dx.abs() + dy.abs();
            if score > best.0 || (score == best.0 && size < best.3) {
                best = (score, dx, dy, size);
            }
        }
    }
    (best.1, best.2)
}

/// How well `prototype` shifted by `shift` lays over `map`: obstacle cells they
/// share ÷ obstacle cells of either (1: the same structure; near 0: unrelated).
pub fn overlap(
    prototype: &[u8],
    map: &[u8],
    width: usize,
    height: usize,
    shift: (i32, i32),
) -> f64 {
    let (mut shared, mut either) = (0u32, 0u32);
    for y in 0..height as i32 {
        for x in 0..width as i32 {
            let (px, py) = (x - shift.0, y - shift.1);
            let p = px >= 0
                && py >= 0
                && px < width as i32
                && py < height as i32
                && prototype[py as usize * width + px as usize] != 0;
            let m = map[y as usize * width + x as usize] != 0;
            shared += (p && m) as u32;
            either += (p || m) as u32;
        }
    }
    match either {
        0 => 1.0,
        n => shared as f64 / n as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_shift_of_a_moved_structure() {
        let (w, h) = (16, 12);
        let mut proto = vec![0u8; w * h];
        for (x, y) in [(3, 3), (4, 3), (5, 3), (5, 4), (5, 5), (9, 8), (10, 8)] {
            proto[y * w + x] = 1;
        }
        for (dx, dy) in [(0, 0), (2, 0), (-1, 3), (0, -2)] {
            let mut moved = vec![0u8; w * h];
            for y in 0..h as i32 {
                for x in 0..w as i32 {
                    if proto[y as usize * w + x as usize] == 1 {
                        moved[((y + dy) as usize) * w + (x + dx) as usize] = 1;
                    }
                }
            }
            assert_eq!(best_shift(&proto, &moved, w, h, 4), (dx, dy));
        }
        assert_eq!(
            best_shift(&proto, &vec![0; w * h], w, h, 3),
            (0, 0),
            "nothing to match: no shift"
        );
    }

    #[test]
    fn overlap_is_one_for_the_same_structure_shifted_and_falls_as_it_differs() {
        let (w, h) = (8, 6);
        let mut proto = vec![0u8; w * h];
        for x in 1..5 {
            proto[2 * w + x] = 1;
        }
        let mut moved = vec![0u8; w * h];
        for x in 2..6 {
            moved[3 * w + x] = 1;
        }
        assert_eq!(overlap(&proto, &moved, w, h, (1, 1)), 1.0);
        assert_eq!(overlap(&proto, &moved, w, h, (0, 0)), 0.0);
        moved[3 * w + 5] = 0;
        assert_eq!(overlap(&proto, &moved, w, h, (1, 1)), 0.75);
    }
}
