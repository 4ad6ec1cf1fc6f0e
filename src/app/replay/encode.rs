//! Stage "encode": each frame's cloud and markers encoded, and the frame's three messages
//! queued to the bag writer, on a thread of their own, so that the simulation does not wait
//! for the encoding (a tenth of the replay's main thread, whose caches it also cooled).
//!
//! Frames go through a bounded queue in order and are encoded by the node's own
//! [`OutputBuilder`] from a copy of what the messages show ([`FrameCopy`]), so the output has
//! the same bytes as when the main thread encoded them. Copies and buffers come back once
//! used and are filled again, so a steady stream allocates nothing. The first error stops the
//! thread: it is returned by the next call, and the writer it owned is dropped, which removes
//! the temporary output.

use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

use super::ReplayError;
use crate::app::driver::FrameEvent;
use crate::app::output::{FrameView, OutputBuilder};
use crate::bag::{BackgroundWriter, BagError, TopicId};
use crate::ros::msgs::write_cdr_bytes;
use crate::sim::contact::Capsule;
use crate::sim::{Real, Simulation};

/// Frames that may wait in the queue.
const QUEUE: usize = 16;

/// What a frame's cloud and markers show, copied out of the simulation at the frame.
#[derive(Default)]
pub(super) struct FrameCopy {
    uv: Vec<[Real; 2]>,
    triangles: Vec<[u32; 3]>,
    pos: [Vec<Real>; 3],
    vel: [Vec<Real>; 3],
    penetration: Vec<Real>,
    capsules: Vec<Capsule>,
    active: Vec<bool>,
}

fn copy_into<T: Copy>(to: &mut Vec<T>, from: &[T]) {
    to.clear();
    to.extend_from_slice(from);
}

impl FrameCopy {
    /// Copies the frame `sim` is at (into the buffers it has).
    pub fn fill(&mut self, sim: &Simulation) {
        let f = FrameView::of(sim);
        copy_into(&mut self.uv, f.uv);
        copy_into(&mut self.triangles, f.triangles);
        for a in 0..3 {
            copy_into(&mut self.pos[a], f.pos[a]);
            copy_into(&mut self.vel[a], f.vel[a]);
        }
        copy_into(&mut self.penetration, f.penetration);
        copy_into(&mut self.capsules, f.capsules);
        copy_into(&mut self.active, f.active);
    }

    fn view(&self) -> FrameView<'_> {
        let [px, py, pz] = &self.pos;
        let [vx, vy, vz] = &self.vel;
        FrameView {
            uv: &self.uv,
            triangles: &self.triangles,
            pos: [px, py, pz],
            vel: [vx, vy, vz],
            penetration: &self.penetration,
            capsules: &self.capsules,
            active: &self.active,
        }
    }
}

/// One frame for the thread: its copy, its event, its encoded diagnostics and its stamp.
pub(super) struct EncodeJob {
    pub copy: FrameCopy,
    pub event: FrameEvent,
    pub diagnostics: Vec<u8>,
    pub stamp_ns: u64,
}

/// A copy and a diagnostics buffer to fill for the next frame.
pub(super) type Spare = (FrameCopy, Vec<u8>);

type Outcome = Result<BackgroundWriter, ReplayError>;

/// The encoding thread (see the module docs), which owns the output's writer.
pub(super) struct Encoder {
    jobs: Option<SyncSender<EncodeJob>>,
    spent: Receiver<Spare>,
    thread: Option<JoinHandle<Outcome>>,
}

impl Encoder {
    /// Moves `out` (texture set) and `writer` (topics `ids`: points, markers, diagnostics)
    /// onto a new thread.
    pub fn spawn(
        out: OutputBuilder,
        writer: BackgroundWriter,
        ids: [TopicId; 3],
    ) -> Result<Self, ReplayError> {
        let (jobs, queue) = sync_channel::<EncodeJob>(QUEUE);
        let (give_back, spent) = sync_channel::<Spare>(QUEUE + 1);
        let thread = std::thread::Builder::new()
            .name("replay encoder".into())
            .spawn(move || encode_all(out, writer, ids, queue, give_back))
            .map_err(|e| BagError::io("replay encoder thread", e))?;
        Ok(Encoder {
            jobs: Some(jobs),
            spent,
            thread: Some(thread),
        })
    }

    /// A copy and a diagnostics buffer (empty) that the thread has used, or new ones.
    pub fn spare(&mut self) -> Spare {
        let (copy, mut diagnostics) = self.spent.try_recv().unwrap_or_default();
        diagnostics.clear();
        (copy, diagnostics)
    }

    /// Queues one frame; waits while the queue is full. An error of an earlier frame is
    /// returned here.
    pub fn send(&mut self, job: EncodeJob) -> Result<(), ReplayError> {
        if self.jobs.as_ref().is_some_and(|j| j.send(job).is_ok()) {
            return Ok(());
        }
        // The thread stopped: on an error (a panic is reported as one).
        self.join()?;
        Err(stopped("the encoder stopped before the output was finished").into())
    }

    /// Encodes and writes what is queued, then finishes the output's writer.
    pub fn finish(mut self) -> Result<(), ReplayError> {
        self.join()?.finish()?;
        Ok(())
    }

    fn join(&mut self) -> Outcome {
        self.jobs = None;
        let thread = self
            .thread
            .take()
            .ok_or_else(|| stopped("the encoder already stopped"))?;
        thread
            .join()
            .unwrap_or_else(|_| Err(stopped("the encoder thread panicked").into()))
    }
}

impl Drop for Encoder {
    /// Without `finish`, the thread drops its writer, which removes the temporary output.
    fn drop(&mut self) {
        let _ = self.join();
    }
}

fn stopped(why: &str) -> BagError {
    BagError::io(
        "replay encoder thread",
        std::io::Error::other(why.to_string()),
    )
}

/// The thread: every queued frame in order, its cloud and markers encoded, then its three
/// messages queued to the writer; the writer back once the queue closes.
fn encode_all(
    mut out: OutputBuilder,
    mut writer: BackgroundWriter,
    ids: [TopicId; 3],
    queue: Receiver<EncodeJob>,
    give_back: SyncSender<Spare>,
) -> Outcome {
    for job in queue {
        let frame = job.copy.view();
        let mut cloud = writer.buffer(ids[0]);
        write_cdr_bytes(out.cloud(frame, job.event.time), &mut cloud)?;
        let mut markers = writer.buffer(ids[1]);
        write_cdr_bytes(out.markers(frame, &job.event), &mut markers)?;
        let ns = job.stamp_ns;
        writer.write(ids[0], ns, ns, cloud)?;
        writer.write(ids[1], ns, ns, markers)?;
        // The diagnostics' buffer goes to the writer; one it wrote takes its place.
        let spare = writer.buffer(ids[2]);
        writer.write(ids[2], ns, ns, job.diagnostics)?;
        // A full return queue only means the producer has spares enough.
        let _ = give_back.try_send((job.copy, spare));
    }
    Ok(writer)
}
