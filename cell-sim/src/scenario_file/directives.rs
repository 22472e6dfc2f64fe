//! A scenario file's `@` lines: what the grid of heights cannot say. Each names
//! cells by `X Y` (x to the east, y to the south, from 0) and parts by their slot's
//! index (0 first, in reading order of `s` and `p`):
//!
//! * `@opening X Y LO HI`: the wall (`#`) at (X, Y) is open at levels LO..=HI;
//! * `@pocket X Y SIDE ROOF`: the pocket slot (`p`) at (X, Y) opens to SIDE
//!   (`north`, `east`, `south`, `west`) through a tunnel; the 3×3 cells around it
//!   are walled or roofed from level ROOF, so the top view shows a square;
//! * `@part K turns T from SIDE motion M [holder]`: part K goes in turned by T
//!   quarter turns, brought in from SIDE (`above` or a side), with motion M
//!   (`plain`, `wiggle`, `press`); `holder`: it needs a second robot holding (when
//!   two-robot insertions are on);
//! * `@order K K …`: the parts in the order they go in, each once.
//!
//! With a `@part` or `@order` line, every part's procedure is fixed (a part with no
//! `@part` line goes in from above, plain, unturned); the order, when not given, is
//! the slots' reading order.

use crate::layout::Side;
use crate::structure::{PartRules, Partition, Structure};
use cell_shared::frames::{Approach, Motion, Procedure};

/// One `@` line: its number and its words with their columns.
pub struct Directive {
    pub line: usize,
    pub words: Vec<(usize, String)>,
}

impl Directive {
    /// Splits `text` (the line without its `@`, which stood at column 1).
    pub fn parse(line: usize, text: &str) -> Self {
        let mut words = Vec::new();
        let mut start = None;
        for (i, ch) in text.char_indices().chain([(text.len(), ' ')]) {
            match (ch.is_whitespace(), start) {
                (false, None) => start = Some(i),
                (true, Some(s)) => {
                    words.push((s + 2, text[s..i].to_string()));
                    start = None;
                }
                _ => {}
            }
        }
        Self { line, words }
    }
}

/// A directive's error: line, column, what.
pub type At = (usize, usize, String);

struct Words<'d> {
    d: &'d Directive,
    next: usize,
}

impl<'d> Words<'d> {
    fn column(&self) -> usize {
        self.d
            .words
            .get(self.next)
            .map_or(self.d.words.last().map_or(1, |(c, w)| c + w.len()), |w| w.0)
    }

    fn err(&self, message: String) -> At {
        (self.d.line, self.column(), message)
    }

    fn word(&mut self, what: &str) -> Result<&'d str, At> {
        let w = self
            .d
            .words
            .get(self.next)
            .ok_or_else(|| self.err(format!("{what} is missing")))?;
        self.next += 1;
        Ok(&w.1)
    }

    fn number(&mut self, what: &str, below: u32) -> Result<u16, At> {
        let col = self.column();
        let w = self.word(what)?;
        match w.parse::<u32>() {
            Ok(n) if n < below => Ok(n as u16),
            _ => Err((
                self.d.line,
                col,
                format!("{what} {w:?} is not a number below {below}"),
            )),
        }
    }

    fn keyword(&mut self, want: &str) -> Result<(), At> {
        let col = self.column();
        match self.word(want)? {
            w if w == want => Ok(()),
            w => Err((self.d.line, col, format!("expected {want:?}, found {w:?}"))),
        }
    }

    fn done(&self) -> Result<(), At> {
        match self.d.words.get(self.next) {
            None => Ok(()),
            Some((c, w)) => Err((self.d.line, *c, format!("unexpected {w:?} at the end"))),
        }
    }
}

fn side(w: &str) -> Option<Side> {
    Some(match w {
        "north" => Side::North,
        "east" => Side::East,
        "south" => Side::South,
        "west" => Side::West,
        _ => return None,
    })
}

fn approach(w: &str) -> Option<Approach> {
    Some(match w {
        "above" => Approach::Above,
        "north" => Approach::North,
        "east" => Approach::East,
        "south" => Approach::South,
        "west" => Approach::West,
        _ => return None,
    })
}

fn motion(w: &str) -> Option<Motion> {
    Some(match w {
        "plain" => Motion::Plain,
        "wiggle" => Motion::Wiggle,
        "press" => Motion::Press,
        _ => return None,
    })
}

/// What the directives say, applied to `s` (the grid's structure; `walls` are the
/// cells the grid drew as `#`). `insertion` is the fixture's insertion point.
pub fn apply(
    directives: &[Directive],
    s: &mut Structure,
    walls: &[(u16, u16)],
    insertion: (u16, u16, u16),
) -> Result<(), At> {
    let (w, h, z) = (s.width as u32, s.height as u32, s.z_levels as u32);
    let n = s.slots.len();
    let mut procedures: Vec<Option<Procedure>> = vec![None; n];
    let mut holders = vec![false; n];
    let mut order: Option<Vec<u8>> = None;
    let mut part_lines: Vec<Option<(usize, usize)>> = vec![None; n];
    for d in directives {
        let mut ws = Words { d, next: 0 };
        let kind_col = ws.column();
        match ws.word("a directive")? {
            "opening" => {
                let (xc, x) = (ws.column(), ws.number("x", w)?);
                let y = ws.number("y", h)?;
                if !walls.contains(&(x, y)) {
                    return Err((
                        d.line,
                        xc,
                        format!("an opening outside its partition: ({x}, {y}) is not a wall ('#')"),
                    ));
                }
                let lo = ws.number("the lowest level", z)?;
                let hi_col = ws.column();
                let hi_word = ws.word("the highest level")?;
                let hi: u32 = hi_word.parse().map_err(|_| {
                    (
                        d.line,
                        hi_col,
                        format!("the highest level {hi_word:?} is not a number"),
                    )
                })?;
                if hi >= z {
                    return Err((
                        d.line,
                        hi_col,
                        format!(
                            "an opening above the ceiling: level {hi}, the levels are 0 to {}",
                            z - 1
                        ),
                    ));
                }
                if (hi as u16) < lo {
                    return Err((
                        d.line,
                        hi_col,
                        format!("the highest level {hi} is below the lowest {lo}"),
                    ));
                }
                ws.done()?;
                s.clear(x, y);
                s.fill(x as i32, y as i32, 0, lo);
                s.fill(x as i32, y as i32, hi as u16 + 1, s.z_levels);
                s.features.partitions.push(Partition {
                    cells: vec![(x, y)],
                    opening: vec![(x, y)],
                    z_lo: lo,
                    z_hi: hi as u16 + 1,
                });
            }
            "pocket" => {
                let (xc, x) = (ws.column(), ws.number("x", w)?);
                let y = ws.number("y", h)?;
                if !s.slots.iter().any(|sl| sl.pocket && (sl.x, sl.y) == (x, y)) {
                    return Err((d.line, xc, format!("({x}, {y}) is not a pocket slot ('p')")));
                }
                let side_col = ws.column();
                let open = side(ws.word("the open side")?).ok_or_else(|| {
                    (
                        d.line,
                        side_col,
                        "the open side is one of north, east, south, west".to_string(),
                    )
                })?;
                let roof_col = ws.column();
                let roof = ws.number("the roof's level", z)?;
                if roof == 0 {
                    return Err((d.line, roof_col, "the roof's level is 1 or more".into()));
                }
                ws.done()?;
                let r = crate::layout::roofed_pocket(s, x as i32, y as i32, open, roof);
                s.features.roofs.push(r);
            }
            "part" => {
                let k_col = ws.column();
                let k = ws.number("the part", 256)? as usize;
                if k >= n {
                    return Err((
                        d.line,
                        k_col,
                        format!("no part {k}: the grid has {n} slots"),
                    ));
                }
                if part_lines[k].is_some() {
                    return Err((d.line, k_col, format!("part {k} is named twice")));
                }
                ws.keyword("turns")?;
                let turns = ws.number("the quarter turns", 4)? as u8;
                ws.keyword("from")?;
                let a_col = ws.column();
                let a_word = ws.word("the side it comes from")?;
                let approach = approach(a_word).ok_or_else(|| {
                    (d.line, a_col, format!("no insertion procedure comes from {a_word:?}: use above, north, east, south or west"))
                })?;
                ws.keyword("motion")?;
                let m_col = ws.column();
                let m_word = ws.word("the motion")?;
                let motion = motion(m_word).ok_or_else(|| {
                    (d.line, m_col, format!("no insertion procedure has the motion {m_word:?}: use plain, wiggle or press"))
                })?;
                if ws.d.words.get(ws.next).is_some_and(|(_, w)| w == "holder") {
                    holders[k] = true;
                    ws.next += 1;
                }
                ws.done()?;
                procedures[k] = Some(Procedure {
                    turns,
                    approach,
                    motion,
                });
                part_lines[k] = Some((d.line, a_col));
            }
            "order" => {
                let mut seen = vec![false; n];
                let mut parts = Vec::new();
                while ws.d.words.get(ws.next).is_some() {
                    let col = ws.column();
                    let k = ws.number("a part", 256)? as usize;
                    if k >= n {
                        return Err((d.line, col, format!("no part {k}: the grid has {n} slots")));
                    }
                    if seen[k] {
                        return Err((d.line, col, format!("the order names part {k} twice")));
                    }
                    seen[k] = true;
                    parts.push(k as u8);
                }
                if let Some(k) = seen.iter().position(|&s| !s) {
                    return Err((d.line, ws.column(), format!("the order skips part {k}")));
                }
                order = Some(parts);
            }
            other => {
                return Err((
                    d.line,
                    kind_col,
                    format!("unknown directive @{other}: use @opening, @pocket, @part or @order"),
                ))
            }
        }
    }
    // A part must be able to come in the way it must: from a free voxel.
    for (k, p) in procedures.iter().enumerate() {
        let (Some(p), Some((line, col))) = (p, part_lines[k]) else {
            continue;
        };
        let from = p.approach.from_voxel(insertion);
        let free = from.is_some_and(|(x, y, zz)| {
            s.in_bounds(x as i32, y as i32) && zz < s.z_levels && !s.is_solid(x, y, zz)
        });
        if !free {
            return Err((
                line,
                col,
                format!("part {k} cannot be brought in from {:?}: that side of the insertion point is solid", p.approach),
            ));
        }
    }
    if order.is_some() || procedures.iter().any(Option::is_some) {
        let in_order = order.unwrap_or_else(|| (0..n as u8).collect());
        let mut place = vec![0u8; n];
        for (i, &k) in in_order.iter().enumerate() {
            place[k as usize] = i as u8;
        }
        let plain = Procedure {
            turns: 0,
            approach: Approach::Above,
            motion: Motion::Plain,
        };
        s.features.rules = Some(PartRules {
            procedures: procedures.into_iter().map(|p| p.unwrap_or(plain)).collect(),
            order: place,
            holders,
        });
    }
    Ok(())
}
