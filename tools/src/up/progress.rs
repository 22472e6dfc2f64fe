//! The progress line of `cellctl up`: on a terminal, redrawn in place (at most
//! every 250 ms); in a log, a new line whenever the episode, the tasks done or a
//! robot's faults change (at most every 500 ms), never the tick alone.

use crate::summary::Summary;
use cell_shared::frames::SimState;
use std::io::Write;
use std::time::{Duration, Instant};

/// What makes a new line in a log: the phase, the episode, the tasks done, each
/// robot's faults and presence.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Key {
    phase: u8,
    episode: u32,
    tasks_done: u32,
    robots: Vec<(u32, u32, u8)>,
}

impl Key {
    fn of(s: &SimState) -> Self {
        Self {
            phase: s.phase,
            episode: s.episode,
            tasks_done: s.tasks_done_total,
            robots: s
                .robots()
                .iter()
                .map(|r| (r.id, r.faults, r.registered))
                .collect(),
        }
    }
}

#[derive(Debug)]
pub struct Progress {
    quiet: bool,
    tty: bool,
    last: Option<Key>,
    last_print: Option<Instant>,
}

impl Progress {
    pub fn new(quiet: bool, tty: bool) -> Self {
        Self {
            quiet,
            tty,
            last: None,
            last_print: None,
        }
    }

    /// Whether the line for `state` is due at `now`; marks it printed when it is.
    fn due(&mut self, state: &SimState, now: Instant) -> bool {
        if self.quiet {
            return false;
        }
        let key = Key::of(state);
        let changed = self.last.as_ref() != Some(&key);
        let since = self.last_print.map(|t| now.saturating_duration_since(t));
        let due = if self.tty {
            changed || since.is_none_or(|d| d >= Duration::from_millis(250))
        } else {
            changed && since.is_none_or(|d| d >= Duration::from_millis(500))
        };
        if due {
            self.last = Some(key);
            self.last_print = Some(now);
        }
        due
    }

    /// Shows the progress of `state` when due (a change that comes while the line
    /// is throttled is shown by a later call: the timer calls too).
    pub fn show(&mut self, state: &SimState) {
        if !self.due(state, Instant::now()) {
            return;
        }
        let line = Summary::progress_line(state);
        if self.tty {
            eprint!("\r\x1b[2K{line}");
            let _ = std::io::stderr().flush();
        } else {
            eprintln!("{line}");
        }
    }

    /// Ends the line on a terminal before other output.
    pub fn interrupt(&self) {
        if self.tty && !self.quiet {
            eprintln!();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::frames::SimPhase;

    #[test]
    fn a_log_gets_a_line_per_change_not_per_tick() {
        let mut p = Progress::new(false, false);
        let t0 = Instant::now();
        let mut s = SimState {
            phase: SimPhase::Running as u8,
            ..Default::default()
        };
        assert!(p.due(&s, t0));
        s.header.tick = 5;
        s.episode_tick = 5;
        assert!(!p.due(&s, t0 + Duration::from_secs(2)), "the tick alone");
        s.tasks_done_total = 1;
        assert!(!p.due(&s, t0 + Duration::from_millis(100)), "throttled");
        assert!(p.due(&s, t0 + Duration::from_secs(1)), "shown later");
        assert!(!Progress::new(true, false).due(&s, t0), "quiet");
    }
}
