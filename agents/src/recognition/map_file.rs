//! Map files (spec: Map files): maps as text, `.`/`0` empty and `#`/`1` obstacle,
//! a `> NAME` line naming the next map, a blank line ending one. Errors read
//! `FILE:LINE:COLUMN: what is wrong`, 1-based.

use super::shadow::BinaryMap;
use std::path::Path;

/// Largest side of a map.
pub const MAX_SIDE: usize = 1024;

/// What is wrong with a map file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MapFileError {
    /// The file cannot be read.
    #[error("{file}: cannot read: {message}")]
    Read { file: String, message: String },
    /// Something at a place in the file.
    #[error("{file}:{line}:{column}: {message}")]
    At {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
}

/// Reads a map file.
pub fn load(path: &Path) -> Result<Vec<(String, BinaryMap)>, MapFileError> {
    let text = std::fs::read(path).map_err(|e| MapFileError::Read {
        file: path.display().to_string(),
        message: e.to_string(),
    })?;
    let text = String::from_utf8(text).map_err(|e| {
        let upto = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = upto.iter().filter(|&&b| b == b'\n').count() + 1;
        let column = upto.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
        MapFileError::At {
            file: path.display().to_string(),
            line,
            column,
            message: "not UTF-8 text".into(),
        }
    })?;
    parse(&text, &path.display().to_string())
}

struct Building {
    name: Option<String>,
    /// Line of the `>` (or the first row).
    line: usize,
    /// Line of the last row so far.
    last_row: usize,
    rows: Vec<Vec<u8>>,
}

fn rows(n: usize) -> String {
    format!("{n} row{}", if n == 1 { "" } else { "s" })
}

/// Parses a map file's text; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<Vec<(String, BinaryMap)>, MapFileError> {
    let at = |line: usize, column: usize, message: String| MapFileError::At {
        file: file.to_string(),
        line,
        column,
        message,
    };
    let mut maps: Vec<(String, BinaryMap)> = Vec::new();
    let mut size: Option<(usize, usize)> = None;
    let mut current: Option<Building> = None;

    let finish = |b: Building,
                  maps: &mut Vec<(String, BinaryMap)>,
                  size: &mut Option<(usize, usize)>| {
        let name_shown = b
            .name
            .clone()
            .unwrap_or_else(|| format!("map-{}", maps.len()));
        if b.rows.is_empty() {
            return Err(at(b.line, 1, format!("map {name_shown:?} has no rows")));
        }
        let (n, m) = (b.rows.len(), b.rows[0].len());
        match *size {
            // (More rows than the file's maps is caught at the first extra row.)
            Some((fn_, fm)) if fn_ != n => {
                return Err(at(
                    b.last_row,
                    1,
                    format!(
                        "map {name_shown:?} ends after {}; the file's maps have {} (all maps of a file are {fn_}x{fm})",
                        rows(n),
                        rows(fn_)
                    ),
                ));
            }
            None => *size = Some((n, m)),
            _ => {}
        }
        let cells = b.rows.into_iter().flatten().collect();
        maps.push((name_shown, BinaryMap::new(n, m, cells)));
        Ok(())
    };

    for (i, raw) in text.split('\n').enumerate() {
        let line_no = i + 1;
        let line = raw.trim_end_matches(['\r', ' ', '\t', '\x0b', '\x0c']);
        if line.trim().is_empty() {
            // A blank line ends a map (a trailing empty piece after the last \n too).
            if let Some(b) = current.take() {
                finish(b, &mut maps, &mut size)?;
            }
            continue;
        }
        if let Some(rest) = line.strip_prefix('>') {
            if let Some(b) = current.take() {
                finish(b, &mut maps, &mut size)?;
            }
            let name = rest.trim();
            current = Some(Building {
                name: (!name.is_empty()).then(|| name.to_string()),
                line: line_no,
                last_row: line_no,
                rows: Vec::new(),
            });
            continue;
        }
        let mut row = Vec::with_capacity(line.len());
        for (c, ch) in line.chars().enumerate() {
            row.push(match ch {
                '.' | '0' => 0,
                '#' | '1' => 1,
                other => {
                    return Err(at(
                        line_no,
                        c + 1,
                        format!(
                            "{other:?} is not a map cell: use . or 0 (empty), # or 1 (obstacle)"
                        ),
                    ))
                }
            });
        }
        if row.len() > MAX_SIDE {
            return Err(at(
                line_no,
                MAX_SIDE + 1,
                format!("row of {} cells, at most {MAX_SIDE}", row.len()),
            ));
        }
        let b = current.get_or_insert_with(|| Building {
            name: None,
            line: line_no,
            last_row: line_no,
            rows: Vec::new(),
        });
        let expected = b.rows.first().map(Vec::len).or(size.map(|(_, m)| m));
        if let Some(m) = expected {
            if row.len() != m {
                let whose = if b.rows.is_empty() {
                    "the file's maps have"
                } else {
                    "this map's rows have"
                };
                return Err(at(
                    line_no,
                    row.len().min(m) + 1,
                    format!("row of {} cells, {whose} {m}", row.len()),
                ));
            }
        }
        let limit = size.map_or(MAX_SIDE, |(n, _)| n);
        if b.rows.len() == limit {
            let name = b
                .name
                .clone()
                .unwrap_or_else(|| format!("map-{}", maps.len()));
            let why = match size {
                Some((n, m)) => format!(
                    "the file's maps have {} (all maps of a file are {n}x{m})",
                    rows(n)
                ),
                None => format!("at most {MAX_SIDE} rows"),
            };
            return Err(at(
                line_no,
                1,
                format!("map {name:?}: one row too many: {why}"),
            ));
        }
        b.last_row = line_no;
        b.rows.push(row);
    }
    if let Some(b) = current.take() {
        finish(b, &mut maps, &mut size)?;
    }
    if maps.is_empty() {
        return Err(at(1, 1, "no map in the file".into()));
    }
    Ok(maps)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        parse(text, "f.txt")
            .expect_err("must be refused")
            .to_string()
    }

    #[test]
    fn no_corruption_of_a_map_file_makes_the_parser_panic() {
        let mut rng = cell_shared::rng::SplitMix64::new(4);
        let good = "> first\n#.\n01\n> second\n..\n1#\n";
        for _ in 0..500 {
            let bytes = rng.mutate(good.as_bytes());
            let _ = parse(&String::from_utf8_lossy(&bytes), "fuzz.txt");
        }
    }

    #[test]
    fn names_blank_lines_crlf_and_mixed_cells() {
        let text = "> first\r\n#.\r\n01  \r\n\r\n\r\n..\n..\n> \n1#\n#1\n> last\n.#\n#.";
        let maps = parse(text, "f.txt").expect("valid");
        let names: Vec<_> = maps.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, vec!["first", "map-1", "map-2", "last"]);
        assert_eq!(maps[0].1, BinaryMap::new(2, 2, vec![1, 0, 0, 1]));
        assert_eq!(maps[2].1.cells, vec![1, 1, 1, 1]);
    }

    #[test]
    fn a_name_line_starts_a_new_map_without_a_blank_line() {
        let maps = parse("> a\n#.\n> a\n.#\n", "f.txt").expect("valid");
        assert_eq!(maps.len(), 2);
        assert_eq!(maps[0].0, maps[1].0, "names need not be unique");
    }

    #[test]
    fn every_error_names_line_and_column() {
        assert_eq!(err(""), "f.txt:1:1: no map in the file");
        assert_eq!(err("\n  \n\t\n"), "f.txt:1:1: no map in the file");
        assert_eq!(
            err("#.\n#x\n"),
            "f.txt:2:2: 'x' is not a map cell: use . or 0 (empty), # or 1 (obstacle)"
        );
        assert_eq!(
            err(" #\n"),
            "f.txt:1:1: ' ' is not a map cell: use . or 0 (empty), # or 1 (obstacle)"
        );
        assert_eq!(
            err("#..\n#.\n"),
            "f.txt:2:3: row of 2 cells, this map's rows have 3"
        );
        assert_eq!(
            err("#.\n\n#..\n"),
            "f.txt:3:3: row of 3 cells, the file's maps have 2"
        );
        assert_eq!(err("#.\n..\n\n#.\n"), "f.txt:4:1: map \"map-1\" ends after 1 row; the file's maps have 2 rows (all maps of a file are 2x2)");
        assert_eq!(err("#.\n\n#.\n..\n"), "f.txt:4:1: map \"map-1\": one row too many: the file's maps have 1 row (all maps of a file are 1x2)");
        let tall = "#\n".repeat(1025);
        assert!(err(&tall)
            .starts_with("f.txt:1025:1: map \"map-0\": one row too many: at most 1024 rows"));
        assert_eq!(
            err("> lonely\n\n#.\n"),
            "f.txt:1:1: map \"lonely\" has no rows"
        );
        assert_eq!(err("> a\n> b\n#\n"), "f.txt:1:1: map \"a\" has no rows");
        let wide = ".".repeat(1025);
        assert!(err(&wide).starts_with("f.txt:1:1025: row of 1025 cells"));
    }

    #[test]
    fn unreadable_files_say_so() {
        let e = load(Path::new("/nonexistent/maps.txt")).expect_err("missing");
        assert!(matches!(e, MapFileError::Read { .. }));
    }
}
