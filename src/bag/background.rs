//! A [`BagWriter`] on its own thread, so that whoever produces the messages (the replay's
//! simulation) does not wait for the MCAP encoding, the kernel's copies and the disk.
//!
//! Messages go through a bounded queue in order, so the file has the same bytes as a direct
//! writer's. Payload buffers come back once written and are handed out again, so a steady
//! stream allocates nothing. While writing, every [`SYNC_EVERY`] bytes the data written so
//! far is pushed to the disk, which leaves [`BackgroundWriter::finish`]'s `fsync` only the
//! tail (that sync was most of a replay's last 40 ms). The first error stops the thread: it
//! is returned by the next call, and the temporary output is removed as a dropped writer's is.

use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

use super::writer::{BagWriter, TopicId, WriteSummary};
use super::BagError;

/// Bytes of payload between two syncs of the data written so far.
pub const SYNC_EVERY: u64 = 8 << 20;

/// Messages that may wait in the queue (a replay frame is three).
const QUEUE: usize = 48;

/// One message for the thread.
struct Job {
    topic: TopicId,
    log_time_ns: u64,
    publish_time_ns: u64,
    data: Vec<u8>,
}

/// A bag writer running on a thread of its own (see the module docs).
pub struct BackgroundWriter {
    jobs: Option<SyncSender<Job>>,
    spent: Receiver<(TopicId, Vec<u8>)>,
    /// Written buffers by topic: a topic's messages are alike in size, so a buffer handed out
    /// again for its own topic does not grow.
    pools: Vec<Vec<Vec<u8>>>,
    thread: Option<JoinHandle<Result<BagWriter, BagError>>>,
}

impl BackgroundWriter {
    /// Moves `writer` (topics added) onto a new thread.
    pub fn spawn(writer: BagWriter) -> Result<Self, BagError> {
        let (jobs, queue) = sync_channel::<Job>(QUEUE);
        let (give_back, spent) = sync_channel::<(TopicId, Vec<u8>)>(QUEUE + 1);
        let thread = std::thread::Builder::new()
            .name("bag writer".into())
            .spawn(move || write_all(writer, queue, give_back))
            .map_err(|e| BagError::io("bag writer thread", e))?;
        Ok(BackgroundWriter {
            jobs: Some(jobs),
            spent,
            pools: Vec::new(),
            thread: Some(thread),
        })
    }

    /// An empty payload buffer for a message on `topic`: one of that topic the thread has
    /// written and given back, or a new one.
    pub fn buffer(&mut self, topic: TopicId) -> Vec<u8> {
        while let Ok((t, b)) = self.spent.try_recv() {
            if self.pools.len() <= t.0 {
                self.pools.resize_with(t.0 + 1, Vec::new);
            }
            self.pools[t.0].push(b);
        }
        let mut b = self
            .pools
            .get_mut(topic.0)
            .and_then(|p| p.pop())
            .unwrap_or_default();
        b.clear();
        b
    }

    /// Queues one CDR payload (as [`BagWriter::write`]); waits while the queue is full. An
    /// error of an earlier message is returned here.
    pub fn write(
        &mut self,
        topic: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: Vec<u8>,
    ) -> Result<(), BagError> {
        let job = Job {
            topic,
            log_time_ns,
            publish_time_ns,
            data,
        };
        let sent = self.jobs.as_ref().map(|j| j.send(job).is_ok());
        if sent == Some(true) {
            return Ok(());
        }
        // The thread stopped: on an error (a panic is reported as one).
        match self.join() {
            Err(e) => Err(e),
            Ok(_) => Err(BagError::io(
                "bag writer thread",
                std::io::Error::other("the writer stopped before the output was finished"),
            )),
        }
    }

    /// Writes what is queued, then finishes the bag as [`BagWriter::finish`].
    pub fn finish(mut self) -> Result<WriteSummary, BagError> {
        self.join()?.finish()
    }

    fn join(&mut self) -> Result<BagWriter, BagError> {
        self.jobs = None;
        let thread = self.thread.take().ok_or_else(|| {
            BagError::io(
                "bag writer thread",
                std::io::Error::other("the writer already stopped"),
            )
        })?;
        thread.join().unwrap_or_else(|_| {
            Err(BagError::io(
                "bag writer thread",
                std::io::Error::other("the writer thread panicked"),
            ))
        })
    }
}

impl Drop for BackgroundWriter {
    /// Without `finish`, the thread drops its writer, which removes the temporary output.
    fn drop(&mut self) {
        let _ = self.join();
    }
}

/// The thread: every queued message in order, a sync every [`SYNC_EVERY`] bytes; the writer
/// back once the queue closes (it is dropped, output removed, on an error).
fn write_all(
    mut writer: BagWriter,
    queue: Receiver<Job>,
    give_back: SyncSender<(TopicId, Vec<u8>)>,
) -> Result<BagWriter, BagError> {
    let mut unsynced = 0u64;
    for job in queue {
        writer.write(job.topic, job.log_time_ns, job.publish_time_ns, &job.data)?;
        unsynced += job.data.len() as u64;
        if unsynced >= SYNC_EVERY {
            writer.sync_written()?;
            unsynced = 0;
        }
        // A full return queue only means the producer has buffers enough.
        let _ = give_back.try_send((job.topic, job.data));
    }
    Ok(writer)
}
