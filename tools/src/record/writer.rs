//! The recorder's writing thread. The receiving loop hands each message to a
//! queue (bounded in bytes) and a thread of its own compresses and writes them, so
//! a chunk being compressed or a slow disk does not keep the loop from taking
//! samples out of shared memory. A write that fails (a full disk) stops the
//! writer; the next hand-over says so, and the recorder stops with that error.

use super::Files;
use anyhow::{anyhow, Result};
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::Duration;

/// What the writing thread does, in order.
pub enum Job {
    /// A channel: schema (id, name, encoding, data), channel id, topic, message
    /// encoding.
    Channel {
        schema: (u16, String, String, Vec<u8>),
        channel_id: u16,
        topic: String,
        message_encoding: String,
    },
    Message(mcap::records::MessageHeader, Vec<u8>),
}

impl Job {
    fn bytes(&self) -> usize {
        match self {
            Job::Channel { schema, .. } => schema.3.len(),
            Job::Message(_, data) => data.len(),
        }
    }
}

/// What both sides see: the bytes handed over and not yet taken, and the
/// writer's error once it failed (set once; read without a lock on every push).
#[derive(Default)]
struct Shared {
    queued: AtomicUsize,
    error: OnceLock<String>,
}

impl Shared {
    fn failed(&self) -> Result<()> {
        self.error.get().map_or(Ok(()), |e| Err(anyhow!("{e}")))
    }
}

/// The hand-over: jobs go through a crossbeam channel (unbounded in jobs, bounded
/// in bytes by `budget`: a map is 64 KiB, a state a few hundred bytes), and the
/// writer says on `room` when it took some.
pub struct Writer {
    jobs: Option<Sender<Job>>,
    room: Receiver<()>,
    shared: Arc<Shared>,
    budget: usize,
    thread: Option<JoinHandle<Files>>,
}

impl Writer {
    /// Starts the thread on `files`; at most `budget` bytes wait in the queue.
    pub fn start(files: Files, budget: usize) -> Result<Self> {
        let (jobs, jobs_rx) = crossbeam_channel::unbounded();
        let (room_tx, room) = crossbeam_channel::bounded(1);
        let shared = Arc::new(Shared::default());
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name("record-writer".into())
            .spawn(move || write_loop(files, &jobs_rx, &room_tx, &s))?;
        Ok(Self {
            jobs: Some(jobs),
            room,
            shared,
            budget,
            thread: Some(thread),
        })
    }

    /// Queues a job, waiting while the queue is over its budget (the loop then
    /// falls behind, and what it misses is counted). Fails once the writer failed.
    pub fn push(&self, job: Job) -> Result<()> {
        while self.shared.queued.load(Ordering::Acquire) > self.budget {
            self.shared.failed()?;
            // Woken when the writer takes jobs; the timeout only guards a
            // token taken before this wait began.
            match self.room.recv_timeout(Duration::from_millis(10)) {
                Ok(()) | Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
        }
        self.shared.failed()?;
        self.shared.queued.fetch_add(job.bytes(), Ordering::AcqRel);
        self.jobs
            .as_ref()
            .ok_or_else(|| anyhow!("the writer is gone"))?
            .send(job)
            .map_err(|_| anyhow!("the recording's writer thread is gone"))
    }

    /// Writes what is queued and hands the files back; the writer's error, if any.
    pub fn finish(mut self) -> Result<Files> {
        // The channel closes: the writer takes what is in it, then ends.
        self.jobs = None;
        let files = self
            .thread
            .take()
            .ok_or_else(|| anyhow!("the writer is gone"))?
            .join()
            .map_err(|_| anyhow!("the recording's writer thread panicked"))?;
        self.shared.failed().map(|()| files)
    }
}

fn write_loop(mut files: Files, jobs: &Receiver<Job>, room: &Sender<()>, shared: &Shared) -> Files {
    // Every job waiting is taken at once, and the room it leaves said.
    while let Ok(first) = jobs.recv() {
        let batch: Vec<Job> = std::iter::once(first).chain(jobs.try_iter()).collect();
        let bytes: usize = batch.iter().map(Job::bytes).sum();
        shared.queued.fetch_sub(bytes, Ordering::AcqRel);
        let _ = room.try_send(());
        for job in batch {
            let r = match job {
                Job::Channel {
                    schema,
                    channel_id,
                    topic,
                    message_encoding,
                } => files.add_encoded(
                    (schema.0, &schema.1, &schema.2, &schema.3),
                    channel_id,
                    &topic,
                    &message_encoding,
                ),
                Job::Message(header, data) => files.write(&header, &data),
            };
            if let Err(e) = r {
                let _ = shared
                    .error
                    .set(format!("cannot write the recording: {e:#}"));
                let _ = room.try_send(());
                return files;
            }
        }
    }
    files
}
