//! Deterministic parallel helpers.
//!
//! Floating-point sums depend on the order of additions, and rayon's reductions split work
//! according to the number of threads. Every reduction in crumple therefore goes through
//! [`det_sum`], which sums fixed-size chunks (independent of the thread count) and then adds the
//! chunk sums in order: the same bits on 1 or 64 threads.
//!
//! The sweeps of a step (integrator, WCA, the two hinge classes, the wall with the closing kick,
//! and the neighbour rebuilds) run on a [`Team`] instead of rayon: threads that wait *actively*
//! (spinning, for [`SPIN`], then asleep, as OpenMP's do by default) between sweeps, each
//! starting on the same stretch of the beads in every sweep and taking pieces of the other's
//! stretch when done. rayon's idle workers sleep within microseconds of a region's end, and a
//! virtual core that sleeps is slow to wake, five times a step; measured, the team helps the
//! short per-bead passes most (docs/performance.md, "The thread team").

use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

/// Chunk length of deterministic reductions and of per-bead parallel loops.
pub const CHUNK: usize = 1024;

/// The items of chunk `c` of `0..n`.
#[inline(always)]
pub fn chunk(c: usize, n: usize) -> Range<usize> {
    c * CHUNK..((c + 1) * CHUNK).min(n)
}

/// Σ f(i) for i in 0..n, bit-identical for any number of threads.
pub fn det_sum<F>(n: usize, f: F) -> f64
where
    F: Fn(usize) -> f64 + Sync,
{
    let chunks = n.div_ceil(CHUNK);
    let parts: Vec<f64> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let mut s = 0.0;
            for i in chunk(c, n) {
                s += f(i);
            }
            s
        })
        .collect();
    parts.iter().sum()
}

/// max f(i) for i in 0..n (0 when n = 0); max is order-independent so any split is exact.
pub fn par_max<F>(n: usize, f: F) -> f64
where
    F: Fn(usize) -> f64 + Sync + Send,
{
    (0..n)
        .into_par_iter()
        .with_min_len(CHUNK)
        .map(f)
        .reduce(|| 0.0, f64::max)
}

/// A raw pointer that may be shared between threads for writes to provably disjoint indices
/// (see the hinge colouring in [`crate::sheet::Topology`]).
#[derive(Clone, Copy)]
pub struct SharedMut<T>(pub *mut T);
unsafe impl<T> Send for SharedMut<T> {}
unsafe impl<T> Sync for SharedMut<T> {}

impl<T> SharedMut<T> {
    /// # Safety
    /// No other thread may access index `i` while the returned reference lives.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get(&self, i: usize) -> &mut T {
        &mut *self.0.add(i)
    }

    /// # Safety
    /// `r` lies inside the allocation, and no other thread may access it while the slice lives.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn slice(&self, r: Range<usize>) -> &mut [T] {
        std::slice::from_raw_parts_mut(self.0.add(r.start), r.len())
    }
}

/// How long an idle team worker spins before it sleeps: longer than the gaps between the sweeps
/// of a step (a few microseconds), short enough that a worker does not hold a core for long
/// through the serial work between steps (output, checkpoints) or work on rayon.
pub const SPIN: Duration = Duration::from_micros(200);

/// Relative sizes of the pieces of one thread's stretch of a [`Team`] sweep, in the order the
/// thread computes them: the largest first, the smallest last, where the sweep ends and where
/// another thread takes pieces from. The end of a sweep is then balanced to 1/33 of a stretch
/// instead of 1/8, with as few claims as equal pieces.
const PIECE_SIZES: [u64; PIECES_PER_THREAD] = [8, 8, 6, 4, 3, 2, 1, 1];

/// Where the boundary `k` (0..=pieces) between the pieces of a team sweep lies, as the fraction
/// num/den of the sweep's work: each thread's stretch is an equal part, cut by [`PIECE_SIZES`]
/// (equal pieces when `pieces` is not a whole number of stretches).
fn piece_cut(k: usize, pieces: usize) -> (u128, u128) {
    if !pieces.is_multiple_of(PIECES_PER_THREAD) {
        return (k as u128, pieces as u128);
    }
    let stretch: u64 = PIECE_SIZES.iter().sum();
    let (t, j) = (k / PIECES_PER_THREAD, k % PIECES_PER_THREAD);
    let within: u64 = PIECE_SIZES[..j].iter().sum();
    (
        (t as u64 * stretch + within) as u128,
        (pieces / PIECES_PER_THREAD) as u128 * stretch as u128,
    )
}

/// Piece `piece` of a team sweep of `pieces` over the items `0..n` (see [`piece_cut`]).
pub fn piece_share(n: usize, piece: usize, pieces: usize) -> Range<usize> {
    let at = |k: usize| {
        let (num, den) = piece_cut(k, pieces);
        (n as u128 * num / den) as usize
    };
    at(piece)..at(piece + 1)
}

/// [`piece_share`] of items `0..n` whose costs have the prefix sums `cum(k)` (the cost of items
/// `0..k`; `cum(0) = 0`, non-decreasing): contiguous, holding about the piece's fraction of the
/// total cost.
pub fn weighted_piece(
    n: usize,
    cum: impl Fn(usize) -> u64,
    piece: usize,
    pieces: usize,
) -> Range<usize> {
    let total = cum(n) as u128;
    let cut = |k: usize| -> usize {
        // The last share ends at n even when the last items cost nothing.
        if k == pieces {
            return n;
        }
        let (num, den) = piece_cut(k, pieces);
        let goal = (total * num / den) as u64;
        // The first k with cum(k) ≥ goal.
        let (mut lo, mut hi) = (0, n);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if cum(mid) < goal {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    };
    cut(piece)..cut(piece + 1)
}

/// Runs `f(c)` for every chunk `c` of `0..chunks` on the current [`Team`], each piece of the
/// sweep taking a contiguous stretch of chunks.
pub fn team_chunks(chunks: usize, f: impl Fn(usize) + Sync) {
    let team = Team::current();
    let pieces = team.pieces();
    team.run(|piece| piece_share(chunks, piece, pieces).for_each(&f));
}

/// `out[i] = f(i)` for every i, on the current [`Team`] in chunks of [`CHUNK`].
pub fn team_fill<T: Send>(out: &mut [T], f: impl Fn(usize) -> T + Sync) {
    let n = out.len();
    let dst = SharedMut(out.as_mut_ptr());
    team_chunks(n.div_ceil(CHUNK), |c| {
        let r = chunk(c, n);
        let first = r.start;
        // SAFETY: chunk c's stretch belongs to this call only, inside `out`.
        for (k, o) in unsafe { dst.slice(r) }.iter_mut().enumerate() {
            *o = f(first + k);
        }
    });
}

/// `out[k] = f(k)` for every k, each entry its own unit of the team's sweep: for entries that
/// each stand for a chunk of work (per-chunk partials), which [`team_fill`]'s chunks of
/// [`CHUNK`] entries would put on one thread.
pub fn team_map<T: Send>(out: &mut [T], f: impl Fn(usize) -> T + Sync) {
    let dst = SharedMut(out.as_mut_ptr());
    team_chunks(out.len(), |k| {
        // SAFETY: entry k is this call's only, inside `out`.
        unsafe { *dst.get(k) = f(k) };
    });
}

/// Pieces of a sweep per team thread: few enough that a piece is long; the last ones are small
/// parts of a thread's share ([`PIECE_SIZES`]: the balance at the end of a sweep).
pub const PIECES_PER_THREAD: usize = 8;

/// A fixed set of threads that compute the pieces 0..pieces of one closure together
/// (`Team::run`). Thread t owns the pieces t·P..(t+1)·P (P = [`PIECES_PER_THREAD`]) and computes
/// them from the first up; a thread that has run out takes another's pieces from the last down.
/// So in a steady run each thread keeps the same stretch of the beads from sweep to sweep (its
/// caches stay warm), the end of a sweep is balanced, and a worker that is asleep or descheduled
/// (a machine shared with other work) holds nothing up. Results never depend on who computes a
/// piece.
pub struct Team {
    threads: usize,
    busy: AtomicBool,
    shared: &'static Shared,
}

struct Shared {
    /// The number of the current sweep.
    sweep: AtomicU64,
    /// Per thread: the sweep's number (bits 32–63) and the range lo..hi of the thread's pieces
    /// not yet claimed (bits 16–31 and 0–15).
    ranges: Vec<AtomicU64>,
    job: AtomicPtr<()>,
    call: AtomicUsize,
    finished: AtomicUsize,
    panicked: AtomicBool,
    sleepers: AtomicUsize,
    lock: Mutex<()>,
    wake: Condvar,
}

type Call = unsafe fn(*const (), usize);

unsafe fn trampoline<F: Fn(usize) + Sync>(job: *const (), piece: usize) {
    (*(job as *const F))(piece)
}

fn pack(sweep: u64, lo: usize, hi: usize) -> u64 {
    (sweep << 32) | ((lo as u64) << 16) | hi as u64
}

impl Shared {
    /// Claims one piece of thread `t`'s range in sweep `sweep`: the first if `own`, else the
    /// last.
    fn claim(&self, t: usize, sweep: u64, own: bool) -> Option<usize> {
        let r = &self.ranges[t];
        let mut w = r.load(Ordering::Acquire);
        loop {
            let (lo, hi) = (((w >> 16) & 0xffff) as usize, (w & 0xffff) as usize);
            if w >> 32 != sweep || lo >= hi {
                return None;
            }
            let (next, piece) = if own {
                (pack(sweep, lo + 1, hi), lo)
            } else {
                (pack(sweep, lo, hi - 1), hi - 1)
            };
            match r.compare_exchange_weak(w, next, Ordering::AcqRel, Ordering::Acquire) {
                Ok(_) => return Some(piece),
                Err(now) => w = now,
            }
        }
    }

    /// Computes pieces of sweep `sweep` as thread `t` until none is left (or another sweep has
    /// begun).
    fn help(&self, t: usize, sweep: u64) {
        let nt = self.ranges.len();
        loop {
            let piece = self
                .claim(t, sweep, true)
                .or_else(|| (1..nt).find_map(|k| self.claim((t + k) % nt, sweep, false)));
            let Some(piece) = piece else { return };
            // SAFETY: the claim succeeded while `sweep` was current, so its caller waits for
            // this piece before its closure goes; `call` is the trampoline of `job`'s type,
            // both stored before the sweep was published.
            let (job, call) = (
                self.job.load(Ordering::Relaxed),
                self.call.load(Ordering::Relaxed),
            );
            let call: Call = unsafe { std::mem::transmute::<usize, Call>(call) };
            let r = std::panic::catch_unwind(|| unsafe { call(job as *const (), piece) });
            if r.is_err() {
                self.panicked.store(true, Ordering::Relaxed);
            }
            self.finished.fetch_add(1, Ordering::Release);
        }
    }
}

impl Team {
    /// The team with as many threads as the current rayon pool (made on first use, kept for
    /// the process).
    pub fn current() -> &'static Team {
        static TEAMS: Mutex<Vec<&'static Team>> = Mutex::new(Vec::new());
        let threads = rayon::current_num_threads().max(1);
        let mut teams = TEAMS.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(t) = teams.iter().find(|t| t.threads == threads) {
            return t;
        }
        let team: &'static Team = Box::leak(Box::new(Team::new(threads)));
        teams.push(team);
        team
    }

    fn new(threads: usize) -> Team {
        let shared: &'static Shared = Box::leak(Box::new(Shared {
            sweep: AtomicU64::new(0),
            ranges: (0..threads).map(|_| AtomicU64::new(0)).collect(),
            job: AtomicPtr::new(std::ptr::null_mut()),
            call: AtomicUsize::new(0),
            finished: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            sleepers: AtomicUsize::new(0),
            lock: Mutex::new(()),
            wake: Condvar::new(),
        }));
        for member in 1..threads {
            std::thread::Builder::new()
                .name(format!("crumple-team-{member}"))
                .spawn(move || worker(shared, member))
                .expect("cannot start a team thread");
        }
        Team {
            threads,
            busy: AtomicBool::new(false),
            shared,
        }
    }

    /// The number of pieces of a sweep (the closure of [`Self::run`] gets 0..pieces).
    pub fn pieces(&self) -> usize {
        self.threads * PIECES_PER_THREAD
    }

    /// Computes `f(piece)` for every piece 0..pieces, on the team's threads, and returns when
    /// all are done. A panic in any piece is raised here.
    pub fn run<F: Fn(usize) + Sync>(&self, f: F) {
        if self.threads == 1 || self.busy.swap(true, Ordering::Acquire) {
            (0..self.pieces()).for_each(&f);
            return;
        }
        let s = self.shared;
        let sweep = s.sweep.load(Ordering::Relaxed).wrapping_add(1) & 0xffff_ffff;
        s.finished.store(0, Ordering::Relaxed);
        s.job.store(&f as *const F as *mut (), Ordering::Relaxed);
        s.call
            .store(trampoline::<F> as Call as usize, Ordering::Relaxed);
        for (t, r) in s.ranges.iter().enumerate() {
            r.store(
                pack(sweep, t * PIECES_PER_THREAD, (t + 1) * PIECES_PER_THREAD),
                Ordering::Relaxed,
            );
        }
        s.sweep.store(sweep, Ordering::SeqCst);
        if s.sleepers.load(Ordering::SeqCst) > 0 {
            let _g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
            s.wake.notify_all();
        }
        s.help(0, sweep);
        // `f` lives on this stack: wait for every claimed piece before returning.
        let mut spins = 0u32;
        while s.finished.load(Ordering::Acquire) != self.pieces() {
            spins = spins.saturating_add(1);
            if spins < 1 << 14 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        let panicked = s.panicked.swap(false, Ordering::Relaxed);
        self.busy.store(false, Ordering::Release);
        if panicked {
            panic!("a piece of a team sweep panicked");
        }
    }
}

fn worker(s: &'static Shared, member: usize) {
    let mut seen = 0u64;
    loop {
        let start = Instant::now();
        let mut spins = 0u32;
        while s.sweep.load(Ordering::Acquire) == seen {
            std::hint::spin_loop();
            spins = spins.wrapping_add(1);
            if spins.is_multiple_of(256) && start.elapsed() > SPIN {
                let mut g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
                s.sleepers.fetch_add(1, Ordering::SeqCst);
                while s.sweep.load(Ordering::SeqCst) == seen {
                    g = s.wake.wait(g).unwrap_or_else(|e| e.into_inner());
                }
                s.sleepers.fetch_sub(1, Ordering::SeqCst);
            }
        }
        seen = s.sweep.load(Ordering::Acquire);
        s.help(member, seen);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    }

    #[test]
    fn det_sum_is_thread_count_independent() {
        let f = |i: usize| ((i as f64) * 0.37).sin() * 1e-3 + 1.0 / (1.0 + i as f64);
        let n = 10 * CHUNK + 17;
        let one = pool(1);
        let two = pool(2);
        let a = one.install(|| det_sum(n, f));
        let b = two.install(|| det_sum(n, f));
        assert_eq!(a.to_bits(), b.to_bits());
        let naive: f64 = (0..n).map(f).sum();
        assert!((a - naive).abs() < 1e-9 * naive.abs());
    }

    #[test]
    fn shares_cover_the_items_in_order() {
        for (n, nt) in [(0, 1), (1, 2), (7, 2), (100, 3), (5, 8)] {
            let mut next = 0;
            for t in 0..nt {
                let r = piece_share(n, t, nt);
                assert_eq!(r.start, next);
                next = r.end;
            }
            assert_eq!(next, n);
        }
        // Costs 1, 1, 1, 10, 1, 1: two shares split where the cost is halved.
        let cum = [0, 1, 2, 3, 13, 14, 15];
        assert_eq!(weighted_piece(6, |k| cum[k], 0, 2), 0..4);
        assert_eq!(weighted_piece(6, |k| cum[k], 1, 2), 4..6);
        let mut next = 0;
        for t in 0..4 {
            let r = weighted_piece(50, |k| (k * k) as u64, t, 4);
            assert_eq!(r.start, next);
            next = r.end;
        }
        assert_eq!(next, 50);
    }

    /// A sweep's pieces cover the items in order, each thread's stretch an equal part cut
    /// largest piece first, and the weighted pieces split the cost the same way.
    #[test]
    fn pieces_shrink_towards_the_end_of_each_stretch() {
        let stretch: u64 = PIECE_SIZES.iter().sum();
        for (n, threads) in [(0, 1), (5, 2), (3300, 1), (6600, 2), (1000, 3)] {
            let pieces = threads * PIECES_PER_THREAD;
            let mut next = 0;
            for p in 0..pieces {
                let r = piece_share(n, p, pieces);
                assert_eq!(r.start, next);
                next = r.end;
                if (n as u64).is_multiple_of(threads as u64 * stretch) {
                    let size =
                        n as u64 / (threads as u64 * stretch) * PIECE_SIZES[p % PIECES_PER_THREAD];
                    assert_eq!(r.len() as u64, size, "piece {p} of {n} items");
                }
            }
            assert_eq!(next, n);
            // Unit costs: the weighted pieces are the plain ones.
            for p in 0..pieces {
                assert_eq!(
                    weighted_piece(n, |k| k as u64, p, pieces),
                    piece_share(n, p, pieces)
                );
            }
        }
        // Not a whole number of stretches: equal pieces.
        assert_eq!(piece_share(10, 1, 5), 2..4);
    }

    /// Every piece is computed once per sweep, many sweeps in a row, and after the workers have
    /// gone to sleep; a busy team (a sweep inside a sweep) computes the pieces on the caller.
    #[test]
    fn team_computes_every_piece_once() {
        let pool = pool(3);
        pool.install(|| {
            let team = Team::current();
            assert_eq!(team.pieces(), 3 * PIECES_PER_THREAD);
            let hits: Vec<AtomicUsize> = (0..team.pieces()).map(|_| AtomicUsize::new(0)).collect();
            for _ in 0..2000 {
                team.run(|m| {
                    hits[m].fetch_add(1, Ordering::Relaxed);
                });
            }
            // Sleep past the spin so that the workers park, then wake them.
            std::thread::sleep(SPIN * 5);
            team.run(|m| {
                hits[m].fetch_add(1, Ordering::Relaxed);
                let inner = AtomicUsize::new(0);
                team.run(|_| {
                    inner.fetch_add(1, Ordering::Relaxed);
                });
                assert_eq!(inner.into_inner(), team.pieces());
            });
            for h in &hits {
                assert_eq!(h.load(Ordering::Relaxed), 2001);
            }
        });
    }

    /// `team_map` computes each entry once, a short array (fewer entries than a team_fill
    /// chunk) and a long one alike.
    #[test]
    fn team_map_computes_each_entry_once() {
        let pool = pool(2);
        pool.install(|| {
            for n in [0, 1, 61, 3 * CHUNK + 5] {
                let calls = AtomicUsize::new(0);
                let mut out = vec![usize::MAX; n];
                team_map(&mut out, |k| {
                    calls.fetch_add(1, Ordering::Relaxed);
                    3 * k + 1
                });
                assert_eq!(calls.into_inner(), n);
                assert!(
                    out.iter().enumerate().all(|(k, &v)| v == 3 * k + 1),
                    "{n} entries"
                );
            }
        });
    }

    #[test]
    fn a_panic_in_a_piece_reaches_the_caller() {
        let pool = pool(2);
        pool.install(|| {
            let team = Team::current();
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                team.run(|m| assert!(m != 1, "piece 1 fails"));
            }));
            assert!(r.is_err());
            // The team still works.
            let n = AtomicUsize::new(0);
            team.run(|_| {
                n.fetch_add(1, Ordering::Relaxed);
            });
            assert_eq!(n.into_inner(), team.pieces());
        });
    }
}
