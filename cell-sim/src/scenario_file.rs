//! A scenario file: a structure of one's own as a text grid of heights.
//!
//! One line a row (y = 0 first), one character a cell (x = 0 first):
//! `.` or `0` free; `1`–`9` an obstacle that high (capped at the ceiling); `#` a
//! wall to the ceiling; `s` a feeder slot; `p` a pocket slot (roofed from z = 1: the
//! part is reached at floor level from a free side). Lines starting with `;` are
//! comments; blank lines are skipped. The rows must match the cell's grid.
//! Lines starting with `@` say what the grid cannot (openings in walls, roofed
//! pockets and their open side, how each part goes in, the order, holders): see
//! [`directives`]. Errors read `FILE:LINE:COLUMN: what is wrong`.

mod directives;

use crate::structure::{Slot, Structure};
use cell_shared::config::CellConfig;
use cell_shared::frames::MAX_TASKS;
use std::path::Path;

/// Why a scenario file was refused.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ScenarioFileError {
    /// The file could not be read.
    #[error("{file}: cannot read: {message}")]
    Read { file: String, message: String },
    /// A character, a row or the grid is wrong at a place.
    #[error("{file}:{line}:{column}: {message}")]
    At {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
}

/// Where a scenario file named in a cell file is: relative to the cell file's
/// folder (so a cell and its scenario travel together), or as given.
pub fn resolve(file: &str, cell_file: Option<&Path>) -> std::path::PathBuf {
    let path = Path::new(file);
    match cell_file.and_then(Path::parent) {
        Some(dir) if path.is_relative() => dir.join(path),
        _ => path.to_path_buf(),
    }
}

/// Reads and checks a scenario file against the cell.
pub fn load(path: &Path, cell: &CellConfig) -> Result<Structure, ScenarioFileError> {
    let text = std::fs::read_to_string(path).map_err(|e| ScenarioFileError::Read {
        file: path.display().to_string(),
        message: e.to_string(),
    })?;
    parse(&text, &path.display().to_string(), cell)
}

/// Parses a scenario file's text; `file` names it in errors.
pub fn parse(text: &str, file: &str, cell: &CellConfig) -> Result<Structure, ScenarioFileError> {
    let at = |line: usize, column: usize, message: String| ScenarioFileError::At {
        file: file.to_string(),
        line,
        column,
        message,
    };
    let g = cell.grid;
    let mut s = Structure::empty(g.width, g.height, g.z_levels);
    let mut y = 0usize;
    let mut last_line = 0;
    let mut slot_at: Vec<(usize, usize)> = Vec::new();
    let mut walls: Vec<(u16, u16)> = Vec::new();
    let mut said = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        last_line = line_no;
        let line = raw.trim_end();
        if line.trim().is_empty() || line.starts_with(';') {
            continue;
        }
        if let Some(rest) = line.strip_prefix('@') {
            said.push(directives::Directive::parse(line_no, rest));
            continue;
        }
        if y >= g.height as usize {
            return Err(at(
                line_no,
                1,
                format!("more than {} rows (the grid's height)", g.height),
            ));
        }
        let chars: Vec<char> = line.chars().collect();
        if chars.len() != g.width as usize {
            return Err(at(
                line_no,
                chars.len().min(g.width as usize) + 1,
                format!(
                    "row has {} cells, the grid is {} wide",
                    chars.len(),
                    g.width
                ),
            ));
        }
        for (x, &ch) in chars.iter().enumerate() {
            let (xi, yi) = (x as i32, y as i32);
            match ch {
                '.' | '0' => {}
                '1'..='9' => s.fill(xi, yi, 0, ch as u16 - '0' as u16),
                '#' => {
                    s.fill(xi, yi, 0, g.z_levels);
                    walls.push((x as u16, y as u16));
                }
                's' | 'p' => {
                    if s.slots.len() == MAX_TASKS {
                        return Err(at(line_no, x + 1, format!("more than {MAX_TASKS} slots")));
                    }
                    if ch == 'p' {
                        s.fill(xi, yi, 1, g.z_levels);
                    }
                    s.slots.push(Slot {
                        x: x as u16,
                        y: y as u16,
                        pocket: ch == 'p',
                    });
                    slot_at.push((line_no, x + 1));
                }
                other => {
                    return Err(at(
                        line_no,
                        x + 1,
                        format!("unknown cell {other:?}: use . 0-9 # s p"),
                    ))
                }
            }
            let free_needed = cell
                .robots()
                .any(|r| cell.home_of(r) == [x as u16, y as u16])
                || (cell.fixture.x as usize, cell.fixture.y as usize) == (x, y);
            if free_needed && ch != '.' && ch != '0' {
                return Err(at(
                    line_no,
                    x + 1,
                    format!(
                        "cell ({x}, {y}) is a robot home or the fixture and must be free ('.')"
                    ),
                ));
            }
        }
        y += 1;
    }
    if y < g.height as usize {
        return Err(at(
            last_line + 1,
            1,
            format!("{y} rows, the grid has {}", g.height),
        ));
    }
    if s.slots.is_empty() {
        return Err(at(
            last_line.max(1),
            1,
            "no feeder slot ('s' or 'p'): nothing to do".into(),
        ));
    }
    let insertion = (cell.fixture.x, cell.fixture.y, 1);
    directives::apply(&said, &mut s, &walls, insertion)
        .map_err(|(line, column, message)| at(line, column, message))?;
    let keep = crate::generator::KeepOut::from_config(cell);
    if let Some(i) = crate::generator::unreachable_slot(&s, &keep) {
        let (line, column) = slot_at[i];
        let sl = s.slots[i];
        return Err(at(
            line,
            column,
            format!(
                "the part at ({}, {}) cannot be reached from the robots' homes",
                sl.x, sl.y
            ),
        ));
    }
    if !crate::generator::all_reachable(&s, &keep) {
        return Err(at(
            1,
            1,
            "the fixture or a robot home cannot be reached from the first robot's home".into(),
        ));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::config::GridConfig;
    use cell_shared::frames::{Approach, Motion, Procedure};

    fn small_cell() -> CellConfig {
        let mut c = CellConfig::default_cell();
        c.grid = GridConfig {
            width: 8,
            height: 8,
            z_levels: 4,
        };
        c.fixture.x = 7;
        c.fixture.y = 7;
        c.agents.truncate(1);
        c.agents[0].home = Some([0, 0]);
        c
    }

    const GOOD: &str = "; a wall and a pocket\n........\n..#.....\n..#..3..\n..#.....\n.....#..\n....#p#.\n........\n......s.\n";

    #[test]
    fn no_corruption_of_a_scenario_file_makes_the_parser_panic() {
        let mut rng = cell_shared::rng::SplitMix64::new(3);
        let cell = small_cell();
        let directed = with(
            "@opening 2 2 0 1\n@pocket 5 5 south 1\n@part 1 turns 2 from west motion press holder\n@order 1 0\n",
        );
        for _ in 0..500 {
            for text in [GOOD, directed.as_str()] {
                let bytes = rng.mutate(text.as_bytes());
                let _ = parse(&String::from_utf8_lossy(&bytes), "fuzz.txt", &cell);
            }
        }
    }

    #[test]
    fn parses_heights_slots_and_pockets() {
        let s = parse(GOOD, "g.txt", &small_cell()).expect("valid");
        assert_eq!(s.column(2, 1), s.full_column());
        assert!(s.is_solid(5, 2, 2) && !s.is_solid(5, 2, 3));
        assert_eq!(s.slots.len(), 2);
        assert!(s.slots[0].pocket && !s.is_solid(5, 5, 0) && s.is_solid(5, 5, 1));
    }

    #[test]
    fn errors_name_line_and_column() {
        let bad_char = GOOD.replace("..#..3..", "..#..x..");
        let e = parse(&bad_char, "g.txt", &small_cell()).expect_err("bad char");
        assert_eq!(
            e.to_string(),
            "g.txt:4:6: unknown cell 'x': use . 0-9 # s p"
        );
        let short = GOOD.replace("..#..3..", "..#..3.");
        assert!(parse(&short, "g.txt", &small_cell())
            .expect_err("short")
            .to_string()
            .starts_with("g.txt:4:8:"));
        let missing_row = GOOD.replace("......s.\n", "");
        assert!(parse(&missing_row, "g.txt", &small_cell())
            .expect_err("rows")
            .to_string()
            .contains("7 rows"));
        let on_home = GOOD.replacen("........", "#.......", 1);
        assert!(parse(&on_home, "g.txt", &small_cell())
            .expect_err("home")
            .to_string()
            .starts_with("g.txt:2:1:"));
        let no_slot = GOOD.replace(['s', 'p'], ".");
        assert!(parse(&no_slot, "g.txt", &small_cell())
            .expect_err("no slot")
            .to_string()
            .contains("no feeder slot"));
    }

    #[test]
    fn an_unreachable_part_is_refused_at_its_slot() {
        // The pocket at (5, 5) walled in on every side.
        let walled = GOOD.replace(
            ".....#..\n....#p#.\n........",
            ".....#..\n....#p#.\n.....#..",
        );
        let e = parse(&walled, "g.txt", &small_cell()).expect_err("unreachable");
        assert_eq!(
            e.to_string(),
            "g.txt:7:6: the part at (5, 5) cannot be reached from the robots' homes"
        );
    }

    /// GOOD with directives from line 10 on.
    fn with(directives: &str) -> String {
        format!("{GOOD}{directives}")
    }

    #[test]
    fn directives_open_walls_roof_pockets_and_fix_how_parts_go_in() {
        let text = with(
            "@opening 2 2 0 1\n@pocket 5 5 south 1\n@part 1 turns 2 from west motion press holder\n@order 1 0\n",
        );
        let s = parse(&text, "g.txt", &small_cell()).expect("valid");
        // The wall at (2, 2) is open at levels 0 and 1 only.
        assert!(!s.is_solid(2, 2, 0) && !s.is_solid(2, 2, 1) && s.is_solid(2, 2, 2));
        assert_eq!(s.features.partitions[0].opening, vec![(2, 2)]);
        // The pocket opens south under a roof at level 1; its other sides are walls.
        assert!(!s.is_solid(5, 6, 0) && s.is_solid(5, 6, 1));
        assert!(s.is_solid(4, 5, 0) && s.is_solid(6, 5, 0) && s.is_solid(5, 4, 0));
        assert_eq!(s.features.roofs[0].open, crate::layout::Side::South);
        let rules = s.features.rules.clone().expect("rules");
        assert_eq!(rules.order, vec![1, 0], "part 1 goes in first");
        assert_eq!(rules.holders, vec![false, true]);
        assert_eq!(
            rules.procedures[1],
            Procedure {
                turns: 2,
                approach: Approach::West,
                motion: Motion::Press
            }
        );
        // The episodes' parts are the file's.
        let mut cell = small_cell();
        cell.scenario.two_robot_insertions = true;
        let e = crate::episode::EpisodePlanner::new(&cell, Some(s)).episode(0);
        assert_eq!(e.world.parts[1].order, 0);
        assert!(e.world.parts[1].needs_hold && !e.world.parts[0].needs_hold);
        assert_eq!(e.world.parts[1].need.only().map(|p| p.turns), Some(2));
    }

    #[test]
    fn every_directive_error_names_its_line_and_column() {
        let cases = [
            ("@opening 3 3 0 1", "g.txt:10:10: an opening outside its partition: (3, 3) is not a wall ('#')"),
            ("@opening 2 2 1 4", "g.txt:10:16: an opening above the ceiling: level 4, the levels are 0 to 3"),
            ("@opening 2 2 1", "g.txt:10:15: the highest level is missing"),
            ("@pocket 3 3 south 1", "g.txt:10:9: (3, 3) is not a pocket slot ('p')"),
            ("@pocket 5 5 up 1", "g.txt:10:13: the open side is one of north, east, south, west"),
            ("@part 0 turns 1 from below motion plain", "g.txt:10:22: no insertion procedure comes from \"below\": use above, north, east, south or west"),
            ("@part 0 turns 1 from north motion twist", "g.txt:10:35: no insertion procedure has the motion \"twist\": use plain, wiggle or press"),
            ("@part 0 turns 4 from north motion plain", "g.txt:10:15: the quarter turns \"4\" is not a number below 4"),
            ("@part 2 turns 0 from north motion plain", "g.txt:10:7: no part 2: the grid has 2 slots"),
            ("@part 0 turns 0 from east motion plain", "g.txt:10:22: part 0 cannot be brought in from East: that side of the insertion point is solid"),
            ("@part 0 turns 0 from north motion plain extra", "g.txt:10:41: unexpected \"extra\" at the end"),
            ("@order 1", "g.txt:10:9: the order skips part 0"),
            ("@order 1 1", "g.txt:10:10: the order names part 1 twice"),
            ("@order 0 5", "g.txt:10:10: no part 5: the grid has 2 slots"),
            ("@roof 1 1 2", "g.txt:10:2: unknown directive @roof: use @opening, @pocket, @part or @order"),
        ];
        for (line, want) in cases {
            let e = parse(&with(&format!("{line}\n")), "g.txt", &small_cell()).expect_err(line);
            assert_eq!(e.to_string(), want, "{line}");
        }
    }

    #[test]
    fn relative_files_resolve_beside_the_cell_file() {
        assert_eq!(
            resolve("g.txt", Some(Path::new("/a/b/cell.toml"))),
            Path::new("/a/b/g.txt")
        );
        assert_eq!(
            resolve("/x/g.txt", Some(Path::new("/a/b/cell.toml"))),
            Path::new("/x/g.txt")
        );
        assert_eq!(resolve("g.txt", None), Path::new("g.txt"));
    }

    #[test]
    fn missing_file_says_so() {
        let e = load(Path::new("/nonexistent/s.txt"), &small_cell()).expect_err("missing");
        assert!(matches!(e, ScenarioFileError::Read { .. }));
    }
}
