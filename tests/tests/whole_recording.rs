//! In lockstep the recorder `cellctl up` starts takes part in the tick: the sim
//! does not start a tick before the recorder has taken the last one, so the
//! recording is whole however busy the machine is; a recorder that dies is
//! waited for no longer than the stall timeout, and the cell goes on.

use cell_tests::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Threads that keep both cores busy until dropped.
struct Load {
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl Load {
    fn start(threads: usize) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let threads = (0..threads)
            .map(|_| {
                let stop = stop.clone();
                std::thread::spawn(move || {
                    let mut x = 0u64;
                    while !stop.load(Ordering::Relaxed) {
                        x = std::hint::black_box(
                            x.wrapping_mul(6364136223846793005).wrapping_add(1),
                        );
                    }
                })
            })
            .collect();
        Self { stop, threads }
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

#[test]
fn a_lockstep_recording_of_the_default_cell_beside_load_loses_nothing() {
    let cell = TestCell::new("wholerec");
    let load = Load::start(2);
    let s = cell.up_summary(&["--episodes", "12"]);
    drop(load);
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    assert_eq!(s.episodes, s.episodes_total, "every episode: {s:?}");
    // One wake-up an agent a tick (the timer's aside), busy machine or not.
    let wakeups = s.wakeups_per_tick.expect("the agents' wake-ups");
    assert!((0.9..=1.5).contains(&wakeups), "wake-ups a tick: {wakeups}");
    let rec = s.recording.clone().expect("the recorder's account");
    assert_eq!(rec.lost, 0, "a lockstep recording is whole: {rec:?}");
    // It took part: the sim heard how far it got, tick after tick.
    let recorded = cell.recording();
    let taken = frames::<serde_json::Value>(&recorded, "record/taken").len() as u64;
    assert!(
        taken >= s.ticks,
        "the recorder said it took each of the {} ticks ({taken} said)",
        s.ticks
    );
}

#[test]
fn a_cell_whose_recorder_dies_goes_on_without_waiting_for_it() {
    let cell = TestCell::with_cell("deadrec", |c| c.clock.stall_timeout_ms = 500);
    let mut watch = cell.watch();
    let mut up = cell.spawn_up(&["--episodes", "2"]);
    watch.first_episode();
    let recorder = cell.pid_of("recorder");
    // SAFETY: the recorder is a child of the cellctl up this test started.
    unsafe { libc::kill(recorder, libc::SIGKILL) };
    drop(watch);
    let status = up.wait(Duration::from_secs(240));
    let err = up.stderr_text();
    assert!(
        !status.success(),
        "a run that lost its recorder says so: {err}"
    );
    let s = cell.summary();
    assert_eq!(
        s.tasks_done, s.tasks_total,
        "the sim stopped waiting for the dead recorder: {s:?}\n{err}"
    );
    assert!(
        s.deaths
            .iter()
            .any(|d| d.contains(&format!("pid {recorder}"))),
        "{s:?}"
    );
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "stale shared memory: {left:?}");
}
