//! Logging of every process: `tracing` to stderr and, when given, to a log file in
//! the run folder. `RUST_LOG` filters (default `info`). iceoryx2 logs through
//! `tracing` too (its `tracing` feature).

use std::path::Path;
use tracing_subscriber::{fmt, prelude::*, EnvFilter};

/// Set by a supervisor that sends a child's stderr into the child's log file
/// already: the child then logs to stderr only, and everything it prints (panics
/// too) lands in one file.
pub const STDERR_IS_LOG_ENV: &str = "CELL_STDERR_IS_LOG";

/// Installs the subscriber. A log file that cannot be opened is reported on stderr
/// and logging goes on to stderr alone.
pub fn init(log_file: Option<&Path>) {
    let log_file = log_file.filter(|_| std::env::var_os(STDERR_IS_LOG_ENV).is_none());
    let filter = || EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let ansi = std::env::var_os(STDERR_IS_LOG_ENV).is_none();
    let stderr = fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(ansi)
        .with_target(false)
        .with_filter(filter());
    let file = log_file.and_then(|path| {
        if let Some(parent) = path.parent() {
            let _ = crate::paths::create_private_dir(parent);
        }
        match std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
        {
            Ok(f) => Some(
                fmt::layer()
                    .with_ansi(false)
                    .with_writer(std::sync::Mutex::new(f))
                    .with_filter(filter()),
            ),
            Err(e) => {
                eprintln!(
                    "cannot open log file {}: {e}; logging to stderr only",
                    path.display()
                );
                None
            }
        }
    });
    let _ = tracing_subscriber::registry()
        .with(stderr)
        .with(file)
        .try_init();
}

/// Installs a subscriber that logs to `log_file` only: for a supervisor whose
/// stderr is for people (progress lines).
pub fn init_file_only(log_file: &Path) {
    if let Some(parent) = log_file.parent() {
        let _ = crate::paths::create_private_dir(parent);
    }
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    if let Ok(f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(log_file)
    {
        let layer = fmt::layer()
            .with_ansi(false)
            .with_writer(std::sync::Mutex::new(f))
            .with_filter(filter);
        let _ = tracing_subscriber::registry().with(layer).try_init();
    }
}
