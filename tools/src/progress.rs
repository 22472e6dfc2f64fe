//! Progress of long work (the soak, the benches) through indicatif: drawn in
//! place on a terminal, nothing when stderr is not one (indicatif hides the bar),
//! so a log gets only the lines the work prints itself.

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `len` steps counted in `unit`, prefixed by `what`.
pub fn bar(len: u64, what: &str, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    let template = format!("{what} [{{bar:30}}] {{pos:>4}}/{{len}} {unit} | {{msg}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style.progress_chars("#> "));
    }
    bar
}

/// A counter of steps whose number is not known beforehand (a search), in
/// `unit`, prefixed by `what`.
pub fn spinner(what: &str, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    let template = format!("{what} {{spinner}} {{pos}} {unit} | {{msg}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style);
    }
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    bar
}

/// Prints a line of the work's own, above the bar on a terminal.
pub fn line(bar: &ProgressBar, text: &str) {
    bar.suspend(|| eprintln!("{text}"));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bar_counts_its_steps() {
        let b = bar(3, "runs", "runs");
        line(&b, "a line");
        b.inc(2);
        assert_eq!(b.position(), 2);
        assert_eq!(b.length(), Some(3));
        let s = spinner("rates", "steps");
        s.inc(1);
        assert_eq!((s.position(), s.length()), (1, None));
        s.finish_and_clear();
    }
}
