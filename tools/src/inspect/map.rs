//! `cellctl map [CELL]`: the current work-space in the terminal: obstacles as the
//! global vision system sees them, the fixture, the parts and the robots' grippers,
//! and (from `sim/truth`, which no robot reads) what the top view does not show:
//! the openings of ceiling-high walls and the way into roofed pockets.

use anyhow::{bail, Result};
use cell_shared::frames::*;
use cell_shared::ipc::{self, Inlet, SliceInlet};
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct MapArgs {
    /// Cell name.
    #[arg(default_value = "default")]
    pub cell: String,
    /// Draw once and exit (default: redraw every half second until Ctrl-C).
    #[arg(long)]
    pub once: bool,
}

/// The work-space as text: `#` obstacle, `F` fixture, `a`.. a waiting part,
/// `1`–`9` a robot's gripper (by id; `*` above 9), `.` free; with the episode's
/// truth, `o` a wall's opening and `^>v<` the way under a pocket's roof.
pub fn render(map: &MapHeader, cells: &[u8], state: &SimState, truth: Option<&SimTruth>) -> String {
    let (w, h) = (map.width as usize, map.height as usize);
    let mut grid: Vec<Vec<char>> = (0..h)
        .map(|y| {
            (0..w)
                .map(|x| {
                    if cells.get(y * w + x).copied().unwrap_or(0) != 0 {
                        '#'
                    } else {
                        '.'
                    }
                })
                .collect()
        })
        .collect();
    let mut put = |x: u16, y: u16, c: char| {
        if let Some(row) = grid.get_mut(y as usize) {
            if let Some(cell) = row.get_mut(x as usize) {
                *cell = c;
            }
        }
    };
    let truth = truth.filter(|t| t.episode == state.episode);
    const SIDES: [(&str, char, i32, i32); 4] = [
        ("east", '<', 1, 0),
        ("south", '^', 0, 1),
        ("west", '>', -1, 0),
        ("north", 'v', 0, -1),
    ];
    for o in truth.map_or(&[][..], |t| t.openings()) {
        put(o.x, o.y, 'o');
    }
    for r in truth.map_or(&[][..], |t| t.roofs()) {
        let (_, arrow, dx, dy) = SIDES[(r.open as usize).min(3)];
        let (x, y) = (r.x as i32 + dx, r.y as i32 + dy);
        if x >= 0 && y >= 0 {
            put(x as u16, y as u16, arrow);
        }
    }
    put(state.fixture_x, state.fixture_y, 'F');
    for t in state.tasks() {
        if TaskStatus::from_code(t.status) == Some(TaskStatus::Waiting) {
            put(t.part_x, t.part_y, (b'a' + t.part.min(25)) as char);
        }
    }
    for r in state.robots() {
        let c = char::from_digit(r.id, 10)
            .filter(|_| r.id < 10)
            .unwrap_or('*');
        put(r.x, r.y, c);
    }
    let mut out = String::new();
    for row in grid {
        out.extend(row);
        out.push('\n');
    }
    out.push_str(&format!(
        "episode {}/{} tick {}, tasks {}/{}\n",
        state.episode + 1,
        state.episodes_total,
        state.episode_tick,
        state.tasks_done_total,
        state.tasks_total,
    ));
    if let Some(t) = truth {
        for o in t.openings() {
            out.push_str(&format!(
                "opening at ({}, {}), levels {} to {} (the top view shows a wall)\n",
                o.x,
                o.y,
                o.z_lo,
                o.z_hi.saturating_sub(1)
            ));
        }
        for r in t.roofs() {
            out.push_str(&format!(
                "pocket at ({}, {}) open to the {} under a roof at level {} (the top view shows a square)\n",
                r.x,
                r.y,
                SIDES[(r.open as usize).min(3)].0,
                r.z
            ));
        }
    }
    for r in state.robots() {
        let holding = if r.holding == NO_PART {
            "-".to_string()
        } else {
            ((b'a' + r.holding.min(25)) as char).to_string()
        };
        out.push_str(&format!(
            "robot-{} at ({}, {}, z {}), holding {holding}, {} actions, {} faults{}\n",
            r.id,
            r.x,
            r.y,
            r.z,
            r.actions,
            r.faults,
            if r.registered == 0 { " (away)" } else { "" }
        ));
    }
    out
}

pub fn run(args: MapArgs) -> Result<u8> {
    let (node, services) = super::attach(&args.cell, "map")?;
    let attach_err = |e: ipc::IpcError| anyhow::anyhow!("{e}: is cell {:?} up?", args.cell);
    let map_in = SliceInlet::<MapHeader>::attach(&node, &services).map_err(attach_err)?;
    let state_in = Inlet::<SimState>::attach(&node, &services).map_err(attach_err)?;
    let truth_in = Inlet::<SimTruth>::attach(&node, &services).map_err(attach_err)?;
    let mut truth: Option<SimTruth> = None;
    let mut map: Option<(MapHeader, Vec<u8>)> = None;
    let mut state: Option<SimState> = None;
    let waited = Instant::now();
    loop {
        while let Some(m) = map_in.receive()? {
            if m.user_header().validate(m.payload()).is_ok() {
                map = Some((*m.user_header(), m.payload().to_vec()));
            }
        }
        while let Some(s) = state_in.receive()? {
            state = Some(*s.payload());
        }
        while let Some(t) = truth_in.receive()? {
            truth = Some(*t.payload());
        }
        match (&map, &state) {
            (Some((h, cells)), Some(s)) => {
                if !args.once {
                    print!("\x1b[2J\x1b[H");
                }
                print!("{}", render(h, cells, s, truth.as_ref()));
                if args.once {
                    return Ok(0);
                }
            }
            _ if waited.elapsed() > Duration::from_secs(10) => {
                bail!(
                    "no map and state from cell {:?} within 10 s: is it up?",
                    args.cell
                )
            }
            _ => {}
        }
        if node
            .wait(Duration::from_millis(if map.is_some() && state.is_some() {
                500
            } else {
                50
            }))
            .is_err()
        {
            return Ok(0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_obstacles_fixture_parts_and_robots() {
        let map = MapHeader {
            width: 4,
            height: 3,
            ..Default::default()
        };
        let cells = [0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0];
        let mut state = SimState {
            fixture_x: 3,
            fixture_y: 2,
            robot_count: 1,
            task_count: 1,
            ..Default::default()
        };
        state.robots[0] = RobotState {
            id: 2,
            x: 0,
            y: 0,
            z: 3,
            holding: NO_PART,
            registered: 1,
            ..Default::default()
        };
        state.tasks[0] = TaskState {
            part: 0,
            status: TaskStatus::Waiting as u8,
            part_x: 2,
            part_y: 1,
            ..Default::default()
        };
        let text = render(&map, &cells, &state, None);
        let rows: Vec<&str> = text.lines().take(3).collect();
        assert_eq!(rows, vec!["2#..", ".#a.", "...F"]);
        assert!(text.contains("robot-2 at (0, 0, z 3), holding -"));
        // What the sim knows: the wall at (1, 1) is open low; a pocket at (3, 0)
        // opens south.
        let mut truth = SimTruth {
            opening_count: 1,
            roof_count: 1,
            ..Default::default()
        };
        truth.openings[0] = TruthOpening {
            x: 1,
            y: 1,
            z_lo: 0,
            z_hi: 2,
        };
        truth.roofs[0] = TruthRoof {
            x: 3,
            y: 0,
            open: 1,
            _pad: 0,
            z: 1,
        };
        let text = render(&map, &cells, &state, Some(&truth));
        let rows: Vec<&str> = text.lines().take(3).collect();
        assert_eq!(rows, vec!["2#..", ".oa^", "...F"]);
        assert!(text.contains("opening at (1, 1), levels 0 to 1"), "{text}");
        assert!(text.contains("pocket at (3, 0) open to the south under a roof at level 1"));
    }
}
