//! The threads of a run held for its length: a step's passes hand out their pieces to threads
//! that spin between passes instead of sleeping.
//!
//! A step makes four parallel passes over the particles and contacts (the first half step, the
//! contact test, the pair loop with the wall contacts, the sums with the second half kick),
//! about 2 ms in all for 32 000 spheres on two threads. Between rayon's parallel loops an idle worker soon sleeps, and
//! waking it (or the thread waiting for it) took 20–30 µs each time on our two-core machine:
//! a tenth of the step. [`Simulation::step_n`](crate::Simulation::step_n) therefore holds the
//! pool's other workers in [`Team::help`] for the length of the call, each polling for the next
//! pass. MPI codes spin the same way while they wait for messages.
//!
//! [`Team::run`] cuts a pass's pieces into one share per thread, in order: thread t (the caller
//! is 0) takes the pieces of share t first, front to back, then those left at the back of the
//! other shares. Pieces are numbered in particle order in every pass, so a thread works on the
//! same particles pass after pass and finds their data in its own cache (on two threads the
//! contact test ran 1.3× faster than when the first thread to ask took the next piece), while
//! a thread that finishes early still takes work off the others.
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

/// One open pass's work (on the stack of [`Team::run_both`]'s caller): `a` pieces of a first
/// kind and `b` of a second.
struct Pass<'a> {
    work: &'a (dyn Fn(usize) + Sync),
    a: usize,
    b: usize,
}

impl Pass<'_> {
    /// The piece at place `q` of the pass, in share `t` of `threads`: share t holds the first
    /// kind's pieces `t·a/threads..(t + 1)·a/threads`, then the second kind's likewise.
    fn piece(&self, t: usize, q: usize, threads: usize) -> usize {
        let (a0, a1, b0) = (t * self.a / threads, (t + 1) * self.a / threads, t * self.b / threads);
        let o = q - (a0 + b0);
        if o < a1 - a0 {
            a0 + o
        } else {
            self.a + b0 + (o - (a1 - a0))
        }
    }
}

/// One thread's share of the open pass: the pass's epoch (bits 32–63), the end (16–31) and the
/// next piece (0–15) of the share. On a cache line of its own: its thread takes from the front
/// while the others look at it only once theirs are done.
#[derive(Default)]
#[repr(align(128))]
struct Share(AtomicU64);

/// See the module documentation.
#[derive(Default)]
pub(crate) struct Team {
    /// One share per thread of the team (none without helpers).
    shares: Vec<Share>,
    /// The epoch of the last pass opened.
    epoch: AtomicU32,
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

/// Piece `c` of `0..len` cut in pieces of `chunk` items (the last one shorter).
#[inline(always)]
pub(crate) fn piece_range(c: usize, chunk: usize, len: usize) -> std::ops::Range<usize> {
    (c * chunk).min(len)..(c * chunk + chunk).min(len)
}

/// Most pieces a pass can have.
pub(crate) const MAX_PASS_PIECES: usize = u16::MAX as usize;

impl Team {
    /// Runs `work(piece)` for every piece `0..pieces`, each once, on whichever thread takes it;
    /// returns when all are done.
    pub(crate) fn run(&self, pieces: usize, work: &(dyn Fn(usize) + Sync)) {
        self.run_both(pieces, 0, work)
    }

    /// [`Team::run`] of `a + b` pieces of two kinds, `0..a` and `a..a + b`, that do not depend
    /// on each other: each thread's share holds its share of both, the first kind first. The
    /// second kind's pieces thus fill in behind a thread's share of the first, and are what the
    /// threads take over from each other: a pass of a few long pieces (the pair loop's, one per
    /// thread) ends balanced by the short ones of an independent pass (the wall contacts').
    pub(crate) fn run_both(&self, a: usize, b: usize, work: &(dyn Fn(usize) + Sync)) {
        let pieces = a + b;
        assert!(pieces <= MAX_PASS_PIECES, "a pass of {pieces} pieces (at most {MAX_PASS_PIECES})");
        // Only the owner opens passes, one at a time: work run by a helper, or nested in a
        // pass, takes the plain road.
        let owner = rayon::current_thread_index().map_or(0, |t| t + 1) == self.owner.load(Relaxed);
        if pieces <= 1 || self.helpers.load(Relaxed) == 0 || !owner || self.open.swap(true, Relaxed) {
            (0..pieces).into_par_iter().for_each(work);
            return;
        }
        let pass = Pass { work, a, b };
        self.done.store(0, Relaxed);
        // SAFETY (of the helpers' use): the pointer is read only after a piece was handed out
        // under this pass's epoch, and this function returns only once every piece handed out
        // is done, so `pass` outlives every use.
        self.pass.store(&pass as *const Pass<'_> as *mut Pass<'static>, Relaxed);
        let epoch = self.epoch.load(Relaxed).wrapping_add(1);
        self.epoch.store(epoch, Relaxed);
        let threads = self.shares.len();
        for (t, share) in self.shares.iter().enumerate() {
            let (front, end) = (t * a / threads + t * b / threads, (t + 1) * a / threads + (t + 1) * b / threads);
            share.0.store((epoch as u64) << 32 | (end as u64) << 16 | front as u64, Release);
        }
        while self.take(0) {}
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
        self.run(len.div_ceil(chunk), &|c| work(piece_range(c, chunk, len)));
    }

    /// Takes a piece of the open pass for thread `me` and runs it: the next of its own share,
    /// else the last of another's (see the module documentation); false if none is left.
    fn take(&self, me: usize) -> bool {
        let threads = self.shares.len();
        let Some((t, q)) = (0..threads).find_map(|k| {
            let t = (me + k) % threads;
            self.claim(t, k > 0).map(|q| (t, q))
        }) else {
            return false;
        };
        // SAFETY: place `q` of the pass of the share's epoch is handed out to this thread and not
        // yet done, so that pass is open and its caller waits in `run_both` (see there).
        let pass = unsafe { &*self.pass.load(Acquire) };
        let piece = pass.piece(t, q, threads);
        if let Err(p) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (pass.work)(piece))) {
            if let Ok(mut slot) = self.panic.lock() {
                slot.get_or_insert(p);
            }
        }
        self.done.fetch_add(1, Release);
        true
    }

    /// Hands out the front piece of share `t` (or its back piece, `back`), if it has one left.
    fn claim(&self, t: usize, back: bool) -> Option<usize> {
        let share = &self.shares[t].0;
        let mut s = share.load(Acquire);
        loop {
            let (end, front) = ((s >> 16) & 0xffff, s & 0xffff);
            if front >= end {
                return None;
            }
            let (next, piece) = if back { (s - (1 << 16), end - 1) } else { (s + 1, front) };
            match share.compare_exchange_weak(s, next, AcqRel, Acquire) {
                Ok(_) => return Some(piece as usize),
                Err(now) => s = now,
            }
        }
    }

    /// The loop of helper `me` (1, 2, …): takes pieces of passes (and rayon's jobs) until
    /// [`Team::stop`].
    pub(crate) fn help(&self, me: usize) {
        let mut idle = Idle::default();
        while !self.stop.load(Acquire) {
            if self.take(me) || rayon::yield_now() == Some(rayon::Yield::Executed) {
                idle = Idle::default();
                continue;
            }
            idle.wait();
        }
    }

    /// Runs `body` with `threads - 1` helpers polling this team (on the current rayon pool).
    pub(crate) fn with_helpers<R: Send>(threads: usize, body: impl FnOnce(&Team) -> R + Send) -> R {
        let team = Team { shares: (0..threads.max(1)).map(|_| Share::default()).collect(), ..Team::default() };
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
            for me in 1..threads {
                let team = &team;
                sc.spawn(move |_| {
                    team.helpers.fetch_add(1, AcqRel);
                    team.help(me);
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

    /// Every piece runs exactly once, on any thread, pass after pass (fewer pieces than
    /// threads too, and shares taken over by other threads), and a helper's panic reaches the
    /// caller.
    #[test]
    fn passes_run_every_piece_once_and_panics_reach_the_caller() {
        for threads in [2, 3] {
            passes_on(threads);
        }
    }

    fn passes_on(threads: usize) {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            Team::with_helpers(threads, |team| {
                // The first share's pieces are slow: the other threads take them from its back.
                let taken = AtomicU32::new(0);
                team.run(40, &|k| {
                    if k < 40 / threads {
                        std::thread::sleep(std::time::Duration::from_micros(200));
                    }
                    taken.fetch_add(1, Relaxed);
                });
                assert_eq!(taken.load(Relaxed), 40);
                // Two kinds in one pass: every piece of both, once.
                for (a, b) in [(2usize, 37usize), (threads, 0), (0, 5), (1, 1), (5, 2)] {
                    let runs: Vec<AtomicU32> = (0..a + b).map(|_| AtomicU32::new(0)).collect();
                    team.run_both(a, b, &|k| {
                        runs[k].fetch_add(1, Relaxed);
                    });
                    assert!(runs.iter().all(|r| r.load(Relaxed) == 1), "{a} + {b} pieces on {threads} threads");
                }
                for pieces in [0usize, 1, 2, 7, 1000] {
                    let runs: Vec<AtomicU32> = (0..pieces).map(|_| AtomicU32::new(0)).collect();
                    for _ in 0..50 {
                        team.run(pieces, &|k| {
                            runs[k].fetch_add(1, Relaxed);
                        });
                    }
                    assert!(runs.iter().all(|r| r.load(Relaxed) == 50), "{pieces} pieces on {threads} threads");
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
