//! The recorder's writing thread. The receiving loop hands each message to a
//! queue (bounded in bytes) and a thread of its own compresses and writes them, so
//! a chunk being compressed or a slow disk does not keep the loop from taking
//! samples out of shared memory. A write that fails (a full disk) stops the
//! writer; the next hand-over says so, and the recorder stops with that error.

use super::Files;
use anyhow::{anyhow, Result};
use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;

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

#[derive(Default)]
struct Queue {
    jobs: VecDeque<Job>,
    bytes: usize,
    closed: bool,
    error: Option<String>,
}

struct Shared {
    queue: Mutex<Queue>,
    /// Signalled when a job was queued or the queue closed.
    work: Condvar,
    /// Signalled when the writer took jobs out (room again) or failed.
    room: Condvar,
}

pub struct Writer {
    shared: Arc<Shared>,
    budget: usize,
    thread: Option<JoinHandle<Files>>,
}

fn lock(shared: &Shared) -> std::sync::MutexGuard<'_, Queue> {
    shared.queue.lock().unwrap_or_else(|p| p.into_inner())
}

impl Writer {
    /// Starts the thread on `files`; at most `budget` bytes wait in the queue.
    pub fn start(files: Files, budget: usize) -> Result<Self> {
        let shared = Arc::new(Shared {
            queue: Mutex::new(Queue::default()),
            work: Condvar::new(),
            room: Condvar::new(),
        });
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name("record-writer".into())
            .spawn(move || write_loop(files, &s))?;
        Ok(Self {
            shared,
            budget,
            thread: Some(thread),
        })
    }

    /// Queues a job, waiting while the queue is over its budget (the loop then
    /// falls behind, and what it misses is counted). Fails once the writer failed.
    pub fn push(&self, job: Job) -> Result<()> {
        let mut q = lock(&self.shared);
        while q.bytes > self.budget && q.error.is_none() {
            q = self.shared.room.wait(q).unwrap_or_else(|p| p.into_inner());
        }
        if let Some(e) = &q.error {
            return Err(anyhow!("{e}"));
        }
        q.bytes += job.bytes();
        q.jobs.push_back(job);
        self.shared.work.notify_one();
        Ok(())
    }

    /// Writes what is queued and hands the files back; the writer's error, if any.
    pub fn finish(mut self) -> Result<Files> {
        {
            let mut q = lock(&self.shared);
            q.closed = true;
            self.shared.work.notify_one();
        }
        let files = self
            .thread
            .take()
            .ok_or_else(|| anyhow!("the writer is gone"))?
            .join()
            .map_err(|_| anyhow!("the recording's writer thread panicked"))?;
        match lock(&self.shared).error.take() {
            Some(e) => Err(anyhow!("{e}")),
            None => Ok(files),
        }
    }
}

fn write_loop(mut files: Files, shared: &Shared) -> Files {
    loop {
        let batch: Vec<Job> = {
            let mut q = lock(shared);
            while q.jobs.is_empty() && !q.closed {
                q = shared.work.wait(q).unwrap_or_else(|p| p.into_inner());
            }
            if q.jobs.is_empty() {
                return files;
            }
            q.bytes = 0;
            shared.room.notify_all();
            q.jobs.drain(..).collect()
        };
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
                let mut q = lock(shared);
                q.error = Some(format!("cannot write the recording: {e:#}"));
                q.jobs.clear();
                shared.room.notify_all();
                return files;
            }
        }
    }
}
