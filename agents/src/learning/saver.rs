//! Experience written off the tick: a writer thread replaces the file while the
//! agent goes on. At most one write is in flight; what changes meanwhile waits
//! for the next free moment (so a robot that learns every tick writes as often as
//! the disk allows, not once a tick). Where a write must be on disk before the
//! agent goes on (a task's record, which a kill right after it must not lose),
//! [`Saver::save_now`] waits for the write in flight and writes in the caller.
//! Without a writer (no thread could be started) every write is the caller's.

use crossbeam_channel::{bounded, Receiver, Sender};
use std::path::{Path, PathBuf};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tracing::warn;

/// A file to replace with these bytes.
struct Job {
    path: PathBuf,
    bytes: Vec<u8>,
}

#[derive(Debug)]
pub struct Saver {
    jobs: Option<Sender<Job>>,
    /// One message per finished job.
    done: Receiver<()>,
    in_flight: bool,
    thread: Option<JoinHandle<()>>,
    /// Least time between two writes handed over (the disk and the other core
    /// are shared with the cell; what waits is written with the next one).
    every: Duration,
    last: Option<Instant>,
}

impl Saver {
    /// A saver with its writer thread named `name`, handing over at most one
    /// write each `every`.
    pub fn new(name: &str, every: Duration) -> Self {
        let (jobs, job_rx) = bounded::<Job>(1);
        let (done_tx, done) = bounded::<()>(1);
        let thread = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || {
                for job in job_rx {
                    if let Err(e) =
                        cell_shared::atomic_file::write_atomically(&job.path, &job.bytes)
                    {
                        warn!("cannot write {}: {e}", job.path.display());
                    }
                    if done_tx.send(()).is_err() {
                        return;
                    }
                }
            });
        let thread = match thread {
            Ok(t) => Some(t),
            Err(e) => {
                warn!("no writer thread ({e}): files are written in the caller");
                None
            }
        };
        Self {
            jobs: thread.as_ref().map(|_| jobs),
            done,
            in_flight: false,
            thread,
            every,
            last: None,
        }
    }

    /// Whether a write is still under way.
    pub fn busy(&mut self) -> bool {
        if self.in_flight && self.done.try_recv().is_ok() {
            self.in_flight = false;
        }
        self.in_flight
    }

    /// Hands `bytes` for `path` to the writer when it is free and the last
    /// write was handed over long enough ago: `false` (nothing handed, `make`
    /// not called) otherwise.
    pub fn save_later(&mut self, path: &Path, make: impl FnOnce() -> Vec<u8>) -> bool {
        if self.busy() || self.last.is_some_and(|t| t.elapsed() < self.every) {
            return false;
        }
        self.last = Some(Instant::now());
        let job = Job {
            path: path.to_path_buf(),
            bytes: make(),
        };
        let unsent = match &self.jobs {
            Some(jobs) => match jobs.send(job) {
                Ok(()) => {
                    self.in_flight = true;
                    return true;
                }
                // The writer is gone (it cannot be, short of a panic).
                Err(e) => e.into_inner(),
            },
            None => job,
        };
        if let Err(e) = cell_shared::atomic_file::write_atomically(&unsent.path, &unsent.bytes) {
            warn!("cannot write {}: {e}", unsent.path.display());
        }
        true
    }

    /// Waits for the write under way, then writes `bytes` to `path` here: on
    /// disk when it returns.
    pub fn save_now(&mut self, path: &Path, bytes: &[u8]) -> std::io::Result<()> {
        self.wait();
        cell_shared::atomic_file::write_atomically(path, bytes)
    }

    /// Waits for the write under way, if any.
    pub fn wait(&mut self) {
        if self.in_flight {
            let _ = self.done.recv();
            self.in_flight = false;
        }
    }
}

impl Drop for Saver {
    fn drop(&mut self) {
        self.wait();
        drop(self.jobs.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_write_at_a_time_and_the_latest_lands() {
        let dir = std::env::temp_dir().join(format!("cell-saver-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a folder");
        let path = dir.join("e.json");
        let mut s = Saver::new("saver-test", Duration::ZERO);
        assert!(s.save_later(&path, || b"one".to_vec()));
        // Busy until the first is written: the second is not even made.
        let mut made = false;
        if !s.save_later(&path, || {
            made = true;
            b"two".to_vec()
        }) {
            assert!(!made, "nothing is made while a write is under way");
        }
        s.save_now(&path, b"three").expect("written");
        assert_eq!(std::fs::read(&path).expect("read"), b"three");
        assert!(!s.busy());
        assert!(s.save_later(&path, || b"four".to_vec()));
        drop(s);
        assert_eq!(
            std::fs::read(&path).expect("read"),
            b"four",
            "drop waits for the write"
        );
        std::fs::remove_dir_all(&dir).expect("removed");
    }

    #[test]
    fn a_write_soon_after_the_last_waits() {
        let dir = std::env::temp_dir().join(format!("cell-saver-every-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a folder");
        let path = dir.join("e.json");
        let mut s = Saver::new("saver-test", Duration::from_secs(3600));
        assert!(s.save_later(&path, || b"one".to_vec()));
        s.wait();
        assert!(!s.save_later(&path, || b"two".to_vec()), "too soon");
        drop(s);
        assert_eq!(std::fs::read(&path).expect("read"), b"one");
        std::fs::remove_dir_all(&dir).expect("removed");
    }
}
