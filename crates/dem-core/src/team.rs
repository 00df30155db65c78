//! The threads of a run held for its length: a step's passes hand out their pieces to threads
//! that spin between passes instead of sleeping.
//!
//! A step makes five parallel passes over the particles and contacts, about 2 ms in all for
//! 32 000 spheres on two threads. Between rayon's parallel loops an idle worker soon sleeps, and
//! waking it (or the thread waiting for it) took 20–30 µs each time on our two-core machine:
//! a tenth of the step. [`Simulation::step_n`](crate::Simulation::step_n) therefore holds the
//! pool's other workers in [`Team::help`] for the length of the call, each polling for the next
//! pass, and [`Team::run`] hands a pass's pieces out one by one to whoever asks first (the
//! caller too), so a thread that finishes early takes more. MPI codes spin the same way while
//! they wait for messages.
//!
//! Which thread runs a piece never changes a result: every pass writes each piece's results to
//! its own place, and whatever is summed across pieces is summed in piece order afterwards.
//! Helpers also run rayon's jobs (the list build's loops) while no pass is open. Without
//! helpers (one thread, or outside `step_n`) a pass runs as a rayon loop over its pieces.

use rayon::prelude::*;
use std::any::Any;
use std::sync::atomic::Ordering::{AcqRel, Acquire, Relaxed, Release};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU32, AtomicU64, AtomicUsize};
use std::sync::Mutex;

/// One open pass's work (on the stack of [`Team::run`]'s caller).
struct Pass<'a> {
    work: &'a (dyn Fn(usize) + Sync),
}

/// See the module documentation.
#[derive(Default)]
pub(crate) struct Team {
    /// The open pass: epoch (bits 32–63), piece count (16–31), next piece to hand out (0–15).
    state: AtomicU64,
    /// The open pass's work; valid while it has pieces left to hand out.
    pass: AtomicPtr<Pass<'static>>,
    /// Pieces of the open pass finished.
    done: AtomicU32,
    /// Helpers polling now.
    helpers: AtomicUsize,
    /// The rayon thread that opens the passes (the one running the body of
    /// [`Team::with_helpers`]), plus one; 0 for none.
    owner: AtomicUsize,
    /// Whether a pass is open (a pass opened from within one runs as a rayon loop instead).
    open: AtomicBool,
    stop: AtomicBool,
    /// A helper's panic, raised again by the caller of [`Team::run`].
    panic: Mutex<Option<Box<dyn Any + Send>>>,
}

/// Most pieces a pass can have.
pub(crate) const MAX_PASS_PIECES: usize = u16::MAX as usize;

impl Team {
    /// Runs `work(piece)` for every piece `0..pieces`, each once, on whichever thread takes it;
    /// returns when all are done.
    pub(crate) fn run(&self, pieces: usize, work: &(dyn Fn(usize) + Sync)) {
        assert!(pieces <= MAX_PASS_PIECES, "a pass of {pieces} pieces (at most {MAX_PASS_PIECES})");
        // Only the owner opens passes, one at a time: work run by a helper, or nested in a
        // pass, takes the plain road.
        let owner = rayon::current_thread_index().map_or(0, |t| t + 1) == self.owner.load(Relaxed);
        if pieces <= 1 || self.helpers.load(Relaxed) == 0 || !owner || self.open.swap(true, Relaxed) {
            (0..pieces).into_par_iter().for_each(work);
            return;
        }
        let pass = Pass { work };
        self.done.store(0, Relaxed);
        // SAFETY (of the helpers' use): the pointer is read only after a piece was handed out
        // under this pass's epoch, and this function returns only once every piece handed out
        // is done, so `pass` outlives every use.
        self.pass.store(&pass as *const Pass<'_> as *mut Pass<'static>, Relaxed);
        let epoch = (self.state.load(Relaxed) >> 32).wrapping_add(1) & 0xffff_ffff;
        self.state.store(epoch << 32 | (pieces as u64) << 16, Release);
        while self.take() {}
        let mut idle = Idle::default();
        while self.done.load(Acquire) < pieces as u32 {
            idle.wait();
        }
        self.open.store(false, Relaxed);
        let panic = self.panic.lock().map(|mut p| p.take()).unwrap_or(None);
        if let Some(p) = panic {
            std::panic::resume_unwind(p);
        }
    }

    /// [`Team::run`] over `0..len` in pieces of `chunk` items: `work(range)` for each.
    pub(crate) fn run_ranges(&self, len: usize, chunk: usize, work: &(dyn Fn(std::ops::Range<usize>) + Sync)) {
        let chunk = chunk.max(1);
        self.run(len.div_ceil(chunk), &|c| work(c * chunk..(c * chunk + chunk).min(len)));
    }

    /// Takes the next piece of the open pass and runs it; false if none is left.
    fn take(&self) -> bool {
        let mut s = self.state.load(Acquire);
        loop {
            let (pieces, next) = ((s >> 16) & 0xffff, s & 0xffff);
            if next >= pieces {
                return false;
            }
            match self.state.compare_exchange_weak(s, s + 1, AcqRel, Acquire) {
                Ok(_) => break,
                Err(now) => s = now,
            }
        }
        // SAFETY: piece `next` of the pass of epoch `s >> 32` is handed out to this thread and
        // not yet done, so that pass is open and its caller waits in `run` (see there).
        let pass = unsafe { &*self.pass.load(Acquire) };
        if let Err(p) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (pass.work)((s & 0xffff) as usize))) {
            if let Ok(mut slot) = self.panic.lock() {
                slot.get_or_insert(p);
            }
        }
        self.done.fetch_add(1, Release);
        true
    }

    /// A helper's loop: takes pieces of passes (and rayon's jobs) until [`Team::stop`].
    pub(crate) fn help(&self) {
        let mut idle = Idle::default();
        while !self.stop.load(Acquire) {
            if self.take() || rayon::yield_now() == Some(rayon::Yield::Executed) {
                idle = Idle::default();
                continue;
            }
            idle.wait();
        }
    }

    /// Runs `body` with `threads - 1` helpers polling this team (on the current rayon pool).
    pub(crate) fn with_helpers<R: Send>(threads: usize, body: impl FnOnce(&Team) -> R + Send) -> R {
        let team = Team::default();
        team.owner.store(rayon::current_thread_index().map_or(0, |t| t + 1), Relaxed);
        if threads <= 1 {
            return body(&team);
        }
        // Stops the helpers however `body` ends (a panic too), or the scope would wait on them.
        struct Stop<'a>(&'a Team);
        impl Drop for Stop<'_> {
            fn drop(&mut self) {
                self.0.stop.store(true, Release);
            }
        }
        rayon::scope(|sc| {
            for _ in 1..threads {
                sc.spawn(|_| {
                    team.helpers.fetch_add(1, AcqRel);
                    team.help();
                    team.helpers.fetch_sub(1, AcqRel);
                });
            }
            let _stop = Stop(&team);
            body(&team)
        })
    }
}

/// A spinning wait that gives the core away now and then: with more threads than cores (asked
/// for, or two simulations at once) the thread waited for may need this one's core.
#[derive(Default)]
struct Idle(u32);

impl Idle {
    #[inline(always)]
    fn wait(&mut self) {
        self.0 = self.0.wrapping_add(1);
        if self.0 % 64 == 0 {
            std::thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}

/// A vector written by several pieces of a pass at places that the pass keeps apart: no
/// locks, no atomics.
pub(crate) struct Disjoint<T>(*mut T, usize);

// SAFETY: shared between threads only while each element is written by one piece (each user
// states why); T itself is sent between threads.
unsafe impl<T: Send> Sync for Disjoint<T> {}

impl<T> Disjoint<T> {
    pub(crate) fn new(v: &mut [T]) -> Self {
        Disjoint(v.as_mut_ptr(), v.len())
    }

    /// # Safety
    /// No other thread may touch index `k` while the reference lives.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn at(&self, k: usize) -> &mut T {
        assert!(k < self.1, "index {k} out of {}", self.1);
        // SAFETY: in bounds (checked); exclusive per the caller's contract.
        unsafe { &mut *self.0.add(k) }
    }

    /// # Safety
    /// No other thread may touch `r` while the slice lives.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn slice(&self, r: std::ops::Range<usize>) -> &mut [T] {
        assert!(r.start <= r.end && r.end <= self.1, "range {r:?} out of {}", self.1);
        // SAFETY: in bounds (checked); exclusive per the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.0.add(r.start), r.len()) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every piece runs exactly once, on either thread, pass after pass, and a helper's panic
    /// reaches the caller.
    #[test]
    fn passes_run_every_piece_once_and_panics_reach_the_caller() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        pool.install(|| {
            Team::with_helpers(2, |team| {
                for pieces in [0usize, 1, 2, 7, 1000] {
                    let runs: Vec<AtomicU32> = (0..pieces).map(|_| AtomicU32::new(0)).collect();
                    for _ in 0..50 {
                        team.run(pieces, &|k| {
                            runs[k].fetch_add(1, Relaxed);
                        });
                    }
                    assert!(runs.iter().all(|r| r.load(Relaxed) == 50), "{pieces} pieces");
                }
                let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    team.run(64, &|k| {
                        if k == 40 {
                            panic!("piece 40");
                        }
                    })
                }));
                assert!(caught.is_err());
                // A pass opened from within a pass runs too.
                let nested = AtomicU64::new(0);
                team.run(8, &|_| {
                    team.run(4, &|k| {
                        nested.fetch_add(k as u64 + 1, Relaxed);
                    })
                });
                assert_eq!(nested.load(Relaxed), 8 * 10);
                // The team still works after it.
                let sum = AtomicU64::new(0);
                team.run(100, &|k| {
                    sum.fetch_add(k as u64, Relaxed);
                });
                assert_eq!(sum.load(Relaxed), 4950);
            })
        });
    }
}
