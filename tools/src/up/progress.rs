//! The progress of `cellctl up`: on a terminal, a bar of the tasks done with the
//! state's line beside it (`crate::progress`, drawn in place); in a log, a new
//! line whenever the episode, the tasks done or a robot's faults change (at most
//! every 500 ms), never the tick alone.

use crate::summary::Summary;
use cell_shared::frames::SimState;
use indicatif::ProgressBar;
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
    /// The bar, on a terminal.
    bar: Option<ProgressBar>,
    last: Option<Key>,
    last_print: Option<Instant>,
}

impl Progress {
    pub fn new(quiet: bool, tty: bool) -> Self {
        Self {
            quiet,
            bar: (tty && !quiet).then(|| crate::progress::bar(0, "tasks", "done")),
            last: None,
            last_print: None,
        }
    }

    /// Whether a log's line for `state` is due at `now`; marks it printed when
    /// it is.
    fn due(&mut self, state: &SimState, now: Instant) -> bool {
        if self.quiet {
            return false;
        }
        let key = Key::of(state);
        let changed = self.last.as_ref() != Some(&key);
        let since = self.last_print.map(|t| now.saturating_duration_since(t));
        let due = changed && since.is_none_or(|d| d >= Duration::from_millis(500));
        if due {
            self.last = Some(key);
            self.last_print = Some(now);
        }
        due
    }

    /// Shows the progress of `state`: on the bar (which draws itself at its own
    /// pace), or as a log's line when one is due (a change that comes while the
    /// lines are throttled is shown by a later call: the timer calls too).
    pub fn show(&mut self, state: &SimState) {
        if let Some(bar) = &self.bar {
            bar.set_length(u64::from(state.tasks_total));
            bar.set_position(u64::from(state.tasks_done_total));
            bar.set_message(Summary::progress_line(state));
        } else if self.due(state, Instant::now()) {
            eprintln!("{}", Summary::progress_line(state));
        }
    }

    /// Prints a line of `cellctl up`'s own (above the bar on a terminal).
    pub fn line(&self, text: &str) {
        match &self.bar {
            Some(bar) => crate::progress::line(bar, text),
            None => eprintln!("{text}"),
        }
    }

    /// Leaves the bar as it last was, before the summary.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.abandon();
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

    #[test]
    fn a_terminal_gets_a_bar_of_the_tasks() {
        let mut p = Progress::new(false, true);
        let s = SimState {
            tasks_total: 36,
            tasks_done_total: 4,
            ..Default::default()
        };
        p.show(&s);
        let bar = p.bar.as_ref().expect("a bar on a terminal");
        assert_eq!((bar.position(), bar.length()), (4, Some(36)));
        assert!(Progress::new(true, true).bar.is_none(), "quiet");
        assert!(Progress::new(false, false).bar.is_none(), "a log");
    }
}
