//! The force evaluation's worker threads: a team that stays alive with the simulation and runs
//! one closure per block in rounds, the calling thread taking block 0.
//!
//! Why not rayon: between two parallel phases of a substep the calling thread works alone
//! (pins, projection: tens of µs), and an idle rayon worker goes to sleep on a futex after a
//! few yields. Waking it again on this virtual machine cost 12 % of a 128² run (perf: futex
//! wake and sleep), every substep. A team worker spins for [`SPIN`] after a round before it
//! parks, which covers that gap, so a round costs two cache-line handoffs when a core is free,
//! and the team parks when the simulation is idle (between frames of a slow caller).
//!
//! Results do not depend on which thread runs a block: every block's work is fixed by its
//! index, so a run is bit-identical for a given block count.

use std::cell::UnsafeCell;
use std::marker::PhantomData;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

/// How long a waiting thread spins before it parks (worker) or yields (caller): longer than
/// the serial work between two rounds of a substep, far shorter than a frame.
pub const SPIN: Duration = Duration::from_micros(200);

/// Spins between clock reads.
const SPINS_PER_CHECK: u32 = 64;

/// One value alone in its cache lines (no false sharing between the flags).
#[repr(align(128))]
struct Padded<T>(T);

type Task = dyn Fn(usize) + Sync;

/// What the caller and the workers share.
struct Shared {
    /// The round (high 32 bits) and its next unclaimed block (low 32 bits): a block is claimed
    /// by a compare-exchange that also checks the round, so a late worker never takes a block
    /// of a round it did not read the task of.
    work: Padded<AtomicU64>,
    /// Blocks finished in the current round.
    done: Padded<AtomicUsize>,
    /// Blocks in the current round.
    blocks: AtomicUsize,
    /// Per worker: about to park or parked, and needs an unpark for the next round.
    sleeping: Vec<Padded<AtomicBool>>,
    /// The current round's closure: written by the caller before it starts the round, read
    /// by a thread only after it claimed a block of that round, and valid until every block
    /// is done.
    task: UnsafeCell<*const Task>,
    quit: AtomicBool,
    panicked: AtomicBool,
}

// SAFETY: `task` is written only by the caller while no block is claimed or running, and read
// only by a thread holding a claimed block; claims acquire the caller's release of `work`, and
// the caller acquires every block's `done` before it writes `task` again.
unsafe impl Sync for Shared {}
// SAFETY: as above (the pointer is only a handoff slot).
unsafe impl Send for Shared {}

const ROUND: u64 = 1 << 32;

impl Shared {
    /// Claim the next block of round `round` (the round's high bits), if any is left.
    fn claim(&self, round: u64) -> Option<usize> {
        let blocks = self.blocks.load(Ordering::Relaxed) as u64;
        let mut v = self.work.0.load(Ordering::Acquire);
        loop {
            if v & !(ROUND - 1) != round || v & (ROUND - 1) >= blocks {
                return None;
            }
            match self
                .work
                .0
                .compare_exchange_weak(v, v + 1, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return Some((v & (ROUND - 1)) as usize),
                Err(now) => v = now,
            }
        }
    }

    /// Run claimed block `b` of the current round and count it done; true if it panicked.
    fn run_block(&self, b: usize) -> Result<(), Box<dyn std::any::Any + Send>> {
        // SAFETY: a block of this round is claimed (the caller wrote `task` before starting
        // the round and keeps it valid until this block is counted done below).
        let task = unsafe { &**self.task.get() };
        let r = catch_unwind(AssertUnwindSafe(|| task(b)));
        self.done.0.fetch_add(1, Ordering::Release);
        r
    }
}

/// Persistent worker threads that run the blocks of a round with the calling thread.
///
/// Blocks are claimed, not assigned: the caller takes blocks too and never waits for a worker
/// that has not started (a worker without a core, on a busy machine, only costs the speed-up).
pub struct Team {
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Team")
            .field("threads", &self.threads())
            .finish()
    }
}

impl Default for Team {
    fn default() -> Self {
        Team::new(1)
    }
}

impl Team {
    /// A team of `threads` threads, the caller's included: `threads - 1` workers.
    pub fn new(threads: usize) -> Self {
        let n = threads.max(1) - 1;
        let shared = Arc::new(Shared {
            work: Padded(AtomicU64::new(0)),
            done: Padded(AtomicUsize::new(0)),
            blocks: AtomicUsize::new(0),
            sleeping: (0..n).map(|_| Padded(AtomicBool::new(false))).collect(),
            task: UnsafeCell::new(std::ptr::null::<fn(usize)>() as *const Task),
            quit: AtomicBool::new(false),
            panicked: AtomicBool::new(false),
        });
        let workers = (0..n)
            .map(|w| {
                let s = Arc::clone(&shared);
                thread::Builder::new()
                    .name(format!("cloth-force-{}", w + 1))
                    .spawn(move || work(&s, w))
                    .expect("spawning a force-evaluation thread")
            })
            .collect();
        Team { shared, workers }
    }

    /// Threads, the caller's included.
    pub fn threads(&self) -> usize {
        self.workers.len() + 1
    }

    /// Run `task(b)` for every block `b in 0..blocks`, each exactly once, on the calling
    /// thread and the workers; returns when all are done. A panic in a block is re-raised here
    /// after every block has finished.
    pub fn run(&self, blocks: usize, task: &(dyn Fn(usize) + Sync)) {
        if self.workers.is_empty() || blocks <= 1 {
            (0..blocks).for_each(task);
            return;
        }
        assert!((blocks as u64) < ROUND);
        let sh = &*self.shared;
        let round = (sh.work.0.load(Ordering::Relaxed) & !(ROUND - 1)).wrapping_add(ROUND);
        // SAFETY: no block is claimed or running (the last round ended with all done), so no
        // thread reads `task`; it is used only until this call has waited for every block.
        unsafe {
            *sh.task.get() = std::mem::transmute::<*const (dyn Fn(usize) + Sync + '_), *const Task>(
                task as *const _,
            );
        }
        sh.blocks.store(blocks, Ordering::Relaxed);
        sh.done.0.store(0, Ordering::Relaxed);
        // Release: the task, block count and done reset before any claim of this round.
        sh.work.0.store(round, Ordering::SeqCst);
        self.wake();
        let mut failure = None;
        while let Some(b) = sh.claim(round) {
            if let Err(p) = sh.run_block(b) {
                failure = Some(p);
            }
        }
        wait_done(sh, blocks);
        if let Some(p) = failure {
            std::panic::resume_unwind(p);
        }
        if sh.panicked.swap(false, Ordering::Relaxed) {
            panic!("a force-evaluation worker panicked");
        }
    }

    /// Unpark the workers that went to sleep (pairs with the check in `wait_round`).
    fn wake(&self) {
        for (w, s) in self.shared.sleeping.iter().enumerate() {
            if s.0.swap(false, Ordering::SeqCst) {
                self.workers[w].thread().unpark();
            }
        }
    }
}

/// Wait until `blocks` blocks are done: spin, then yield (a worker lost its core mid-block).
fn wait_done(sh: &Shared, blocks: usize) {
    let start = Instant::now();
    let mut spins = 0u32;
    while sh.done.0.load(Ordering::Acquire) < blocks {
        spins = spins.wrapping_add(1);
        if spins % SPINS_PER_CHECK == 0 && start.elapsed() > SPIN {
            thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}

/// A slice lent to a round in disjoint chunks of `chunk` elements, chunk `b` to block `b`.
pub struct Chunks<'a, T> {
    ptr: *mut T,
    len: usize,
    chunk: usize,
    _borrow: PhantomData<&'a mut [T]>,
}

// SAFETY: the chunks are disjoint, and `take`'s contract gives each to one block only, so
// sharing the lender among threads shares no element.
unsafe impl<T: Send> Sync for Chunks<'_, T> {}

impl<'a, T> Chunks<'a, T> {
    /// Lend `s` in chunks of `chunk` (> 0) elements; the last may be shorter or empty.
    pub fn new(s: &'a mut [T], chunk: usize) -> Self {
        assert!(chunk > 0);
        Chunks {
            ptr: s.as_mut_ptr(),
            len: s.len(),
            chunk,
            _borrow: PhantomData,
        }
    }

    /// Chunk `b`.
    ///
    /// # Safety
    /// Each `b` is taken at most once while the lender lives (one block per index:
    /// [`Team::run`] runs each block exactly once).
    pub unsafe fn take(&self, b: usize) -> &'a mut [T] {
        let lo = (b * self.chunk).min(self.len);
        let hi = (lo + self.chunk).min(self.len);
        // SAFETY: lo..hi lies in the lent slice; the caller takes each chunk once.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(lo), hi - lo) }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.quit.store(true, Ordering::SeqCst);
        self.shared.work.0.fetch_add(ROUND, Ordering::SeqCst);
        for w in &self.workers {
            w.thread().unpark();
        }
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}

/// A worker's life: wait for a round, take its blocks while any is left.
fn work(sh: &Shared, w: usize) {
    let mut seen = 0;
    loop {
        seen = wait_round(sh, w, seen);
        if sh.quit.load(Ordering::SeqCst) {
            return;
        }
        while let Some(b) = sh.claim(seen) {
            if sh.run_block(b).is_err() {
                sh.panicked.store(true, Ordering::Relaxed);
            }
        }
    }
}

/// Spin until a round other than `seen` starts, parking after [`SPIN`]; returns its round.
fn wait_round(sh: &Shared, w: usize, seen: u64) -> u64 {
    let start = Instant::now();
    let mut spins = 0u32;
    loop {
        let r = sh.work.0.load(Ordering::Acquire) & !(ROUND - 1);
        if r != seen {
            return r;
        }
        spins = spins.wrapping_add(1);
        if spins % SPINS_PER_CHECK == 0 && start.elapsed() > SPIN {
            // Announce the sleep, then look once more: the caller starts a round before it
            // reads `sleeping` (both SeqCst), so one of the two sees the other.
            sh.sleeping[w].0.store(true, Ordering::SeqCst);
            let r = sh.work.0.load(Ordering::SeqCst) & !(ROUND - 1);
            if r != seen {
                sh.sleeping[w].0.store(false, Ordering::Relaxed);
                return r;
            }
            thread::park();
        } else {
            std::hint::spin_loop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU32;

    #[test]
    fn every_block_runs_once_per_round() {
        for (threads, size) in [(1, 1), (1, 3), (2, 2), (2, 5), (3, 3), (4, 2)] {
            let team = Team::new(threads);
            assert_eq!(team.threads(), threads);
            let hits: Vec<AtomicU32> = (0..size).map(|_| AtomicU32::new(0)).collect();
            for round in 1..=1000u32 {
                team.run(size, &|b| {
                    hits[b].fetch_add(1, Ordering::Relaxed);
                });
                assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == round));
            }
        }
    }

    #[test]
    fn parked_workers_wake_for_the_next_round() {
        let team = Team::new(3);
        let sum = AtomicU32::new(0);
        for _ in 0..3 {
            // Longer than SPIN: the workers park between rounds.
            thread::sleep(SPIN * 5);
            team.run(3, &|b| {
                sum.fetch_add(b as u32 + 1, Ordering::Relaxed);
            });
        }
        assert_eq!(sum.load(Ordering::Relaxed), 3 * (1 + 2 + 3));
    }

    #[test]
    fn a_panic_in_a_block_reaches_the_caller_and_the_team_stays_usable() {
        let team = Team::new(2);
        let r = catch_unwind(AssertUnwindSafe(|| {
            team.run(2, &|b| {
                if b == 1 {
                    panic!("block 1");
                }
            })
        }));
        assert!(r.is_err(), "the worker's panic was lost");
        let ran = AtomicU32::new(0);
        team.run(2, &|_| {
            ran.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(ran.load(Ordering::Relaxed), 2);
    }
}
