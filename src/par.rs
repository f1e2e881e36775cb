//! Deterministic parallel helpers.
//!
//! Floating-point sums depend on the order of additions, and rayon's reductions split work
//! according to the number of threads. Every reduction in crumple therefore goes through
//! [`det_sum`], which sums fixed-size chunks (independent of the thread count) and then adds the
//! chunk sums in order: the same bits on 1 or 64 threads.

use rayon::prelude::*;

/// Chunk length of deterministic reductions and of per-bead parallel loops.
pub const CHUNK: usize = 1024;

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
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn det_sum_is_thread_count_independent() {
        let f = |i: usize| ((i as f64) * 0.37).sin() * 1e-3 + 1.0 / (1.0 + i as f64);
        let n = 10 * CHUNK + 17;
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let a = one.install(|| det_sum(n, f));
        let b = two.install(|| det_sum(n, f));
        assert_eq!(a.to_bits(), b.to_bits());
        let naive: f64 = (0..n).map(f).sum();
        assert!((a - naive).abs() < 1e-9 * naive.abs());
    }
}
