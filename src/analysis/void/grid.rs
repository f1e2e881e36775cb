//! The voxel grid of step 1 of the module doc: spans of voxel offsets and the allocated region,
//! the rows of a ball in a plane of voxel centres (the bead marking, the corner balls, the
//! cross-section), column half-heights of discrete balls, and the byte buffer kept from call to
//! call.

use super::bytes::{all_at_most, clear_run};
use super::BLOCKED;
use crate::Vec3;

/// An inclusive range [lo, hi] of voxel offsets (voxel centre d·voxel) along one axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Span {
    pub(super) lo: i64,
    pub(super) hi: i64,
}

impl Span {
    pub(super) fn len(self) -> usize {
        (self.hi - self.lo + 1) as usize
    }
    pub(super) fn contains(self, d: i64) -> bool {
        self.lo <= d && d <= self.hi
    }
    /// Widened by `by` on each side, clipped to [−m, m].
    pub(super) fn grow(self, by: i64, m: i64) -> Span {
        Span {
            lo: (self.lo - by).max(-m),
            hi: (self.hi + by).min(m),
        }
    }
    /// Number of offsets of [−h, h] (h ≥ 0) inside the span.
    pub(super) fn overlap(self, h: i64) -> u64 {
        let lo = self.lo.max(-h);
        let hi = self.hi.min(h);
        if hi >= lo {
            (hi - lo + 1) as u64
        } else {
            0
        }
    }
}

/// Whether the segment from `c` to `c + e` comes closer than √`r2` to `p` (its closest point;
/// a zero-length segment is the point `c`).
pub(super) fn segment_near(c: Vec3, e: Vec3, p: Vec3, r2: f64) -> bool {
    let len2 = e.length_squared();
    let t = if len2 > 0.0 {
        ((p - c).dot(e) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (c + e * t - p).length_squared() < r2
}

/// ⌊t⌋ for |t| < 2⁶³ without a libm call (the default x86-64 target has no rounding
/// instruction; `floor` is a function call in the marking and painting loops).
pub(super) fn fast_floor(t: f64) -> i64 {
    let i = t as i64;
    i - i64::from(t < i as f64)
}

/// ⌈t⌉ for |t| < 2⁶³ (see [`fast_floor`]).
pub(super) fn fast_ceil(t: f64) -> i64 {
    let i = t as i64;
    i + i64::from(t > i as f64)
}

/// Offsets [lo, hi] (clamped to `span`) of voxel centres d·v within (c − s, c + s), possibly one
/// too wide on each side (callers check exactly).
pub(super) fn offset_range(c: f64, s: f64, v: f64, span: Span) -> (i64, i64) {
    // A product by the inverse, not a quotient: the inverse is hoisted out of the callers' row
    // loops, a division per call is not; the rounding difference (an ulp or two) stays within
    // the one-offset margin the callers' exact tests allow for.
    let inv = 1.0 / v;
    let lo = fast_floor((c - s) * inv);
    let hi = fast_ceil((c + s) * inv);
    (lo.clamp(span.lo, span.hi), hi.clamp(span.lo, span.hi))
}

/// Where the rows of a ball are painted (the bead marking, the corner balls): `paint(j, lo, hi)`
/// with the cells lo..=hi of row j inside the ball, true to stop. `done(j, lo, hi)`, asked first
/// for a range that holds every cell of the row inside the ball, may answer that painting would
/// change nothing there: the row's exact ends are then not computed. In a sheet each voxel lies
/// in several beads' balls and each corner ball mostly in its neighbours' and in the dilation of
/// the reached voxels, so most rows are skipped for one short load.
pub(super) trait RowSink {
    fn done(&self, _j: i64, _lo: i64, _hi: i64) -> bool {
        false
    }
    fn paint(&mut self, j: i64, lo: i64, hi: i64) -> bool;
}

impl<F: FnMut(i64, i64, i64) -> bool> RowSink for F {
    fn paint(&mut self, j: i64, lo: i64, hi: i64) -> bool {
        self(j, lo, hi)
    }
}

/// Rows of a byte grid (`row` bytes each; offsets (`x0`, `y0`) at index 0) whose cells a ball
/// sets to 0 — blocked by a bead in the marking, at distance 0 for a corner ball in the byte
/// transform — and that need nothing where every cell already is at most `at_most` (0 in the
/// marking, kmax in the transform, where only ≤ kmax is read afterwards).
pub(super) struct Zeroes<'a> {
    pub(super) buf: &'a mut [u8],
    pub(super) row: usize,
    pub(super) x0: i64,
    pub(super) y0: i64,
    pub(super) at_most: u8,
}

impl RowSink for Zeroes<'_> {
    fn done(&self, j: i64, lo: i64, hi: i64) -> bool {
        let start = (j - self.y0) as usize * self.row + (lo - self.x0) as usize;
        all_at_most(self.buf, start, (hi - lo + 1) as usize, self.at_most)
    }
    fn paint(&mut self, j: i64, lo: i64, hi: i64) -> bool {
        let start = (j - self.y0) as usize * self.row + (lo - self.x0) as usize;
        clear_run(self.buf, start, (hi - lo + 1) as usize);
        false
    }
}

/// The cells of the plane z = `z` strictly inside the ball of radius `rb` at `p`, row by row:
/// for every row offset j in `spans[1]`, `sink.paint(j, ilo, ihi)` with the cells ilo..=ihi
/// (offsets in `spans[0]`) whose centres (i·v, j·v, z) satisfy |c − p|² < rb², unless
/// `sink.done` for the plane's widest range. The ball meets a row in an interval, so only its
/// ends are tested one by one; the bead marking of the void and of its cross-section and the
/// corners' exposure test all use this, with the same comparison. Returns whether `paint`
/// stopped it.
pub(super) fn ball_rows(
    p: Vec3,
    z: f64,
    rb: f64,
    v: f64,
    spans: [Span; 2],
    sink: &mut impl RowSink,
) -> bool {
    let dz = z - p.z;
    let rem_z = rb * rb - dz * dz;
    if rem_z <= 0.0 {
        return false;
    }
    let (jlo, jhi) = offset_range(p.y, rem_z.sqrt(), v, spans[1]);
    // Every row's range below lies in this one (the same rounding of a larger half-width).
    let (plo, phi) = offset_range(p.x, rem_z.sqrt(), v, spans[0]);
    for j in jlo..=jhi {
        if sink.done(j, plo, phi) {
            continue;
        }
        let dy = j as f64 * v - p.y;
        let rem = rem_z - dy * dy;
        if rem <= 0.0 {
            continue;
        }
        let (mut ilo, mut ihi) = offset_range(p.x, rem.sqrt(), v, spans[0]);
        let inside = |i: i64| {
            let dx = i as f64 * v - p.x;
            dx * dx + dy * dy + dz * dz < rb * rb
        };
        while ilo <= ihi && !inside(ilo) {
            ilo += 1;
        }
        while ihi >= ilo && !inside(ihi) {
            ihi -= 1;
        }
        if ilo <= ihi && sink.paint(j, ilo, ihi) {
            return true;
        }
    }
    false
}

/// Largest k ≥ 0 with q + k² ≤ r2 (compared as f64, like every radius test here), or −1 if
/// q > r2: the half-height of the column at squared in-plane offset q of the discrete ball r2.
pub(super) fn half_height(q: i64, r2: f64) -> i64 {
    if q as f64 > r2 {
        return -1;
    }
    let mut k = (r2 - q as f64).max(0.0).sqrt().floor() as i64;
    while ((q + (k + 1) * (k + 1)) as f64) <= r2 {
        k += 1;
    }
    while k > 0 && ((q + k * k) as f64) > r2 {
        k -= 1;
    }
    k
}

/// The voxel grid actually allocated: the wall cube's offsets restricted to `boxed`, with the
/// sub-box `core` where the void is read off the distance transform (see
/// [`compute`](super::compute)).
pub(super) struct Region {
    pub(super) boxed: [Span; 3],
    pub(super) core: [Span; 3],
    pub(super) dims: [usize; 3],
}

/// The byte grid of the last [`compute`](super::compute), kept for the next: a paper-size box is
/// 2 × 10⁸ bytes, and taken afresh from the system its pages are faulted in and zeroed by the
/// kernel on every call (≈ 10⁵ page faults, a tenth of a loose snapshot's D2). Calls that overlap
/// take their own.
static GRID: std::sync::Mutex<Vec<u8>> = std::sync::Mutex::new(Vec::new());

/// A byte buffer of `len` for the grid, of unspecified content: the kept one when it is large
/// enough, else a new one (zeroed lazily by the system: faster than writing a reused one).
pub(super) fn grid_buffer(len: usize) -> Vec<u8> {
    let mut kept = std::mem::take(&mut *GRID.lock().unwrap_or_else(|e| e.into_inner()));
    if kept.capacity() < len {
        return vec![BLOCKED; len];
    }
    // Within the capacity: no reallocation; only a part beyond the last length is written here.
    kept.resize(len, BLOCKED);
    kept
}

/// Keeps `grid` for the next call unless a larger one is kept already.
pub(super) fn keep_grid_buffer(grid: Vec<u8>) {
    let mut kept = GRID.lock().unwrap_or_else(|e| e.into_inner());
    if grid.capacity() > kept.capacity() {
        *kept = grid;
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{clump, fibonacci_shell, H};
    use super::super::{void_volume, VoidOptions, VoidVolume};
    use super::*;

    #[test]
    fn half_height_is_exact() {
        for r2 in [0.0, 0.5, 1.0, 2.0, 24.999, 25.0, 25.001, 1e6 + 0.3] {
            for q in [0i64, 1, 2, 5, 9, 24, 25, 26, 999_999] {
                let brute = (0..2000i64)
                    .filter(|k| ((q + k * k) as f64) <= r2)
                    .max()
                    .unwrap_or(-1);
                assert_eq!(half_height(q, r2), brute, "q {q}, r2 {r2}");
            }
        }
    }

    /// The kept grid buffer holds the last call's bytes: a call after a larger or a different
    /// one gives what it gives alone.
    #[test]
    fn a_kept_grid_does_not_leak_into_the_next_call() {
        let opts = VoidOptions::for_thickness(H);
        let cases = [
            (clump(3), 8.0),
            (fibonacci_shell(4.0, 0.8), 6.0),
            (clump(4), 9.0),
        ];
        let first: Vec<VoidVolume> = cases
            .iter()
            .map(|(x, r)| void_volume(x, *r, &opts).unwrap())
            .collect();
        for order in [[2, 0, 1], [1, 2, 0], [0, 0, 2]] {
            for k in order {
                assert_eq!(
                    void_volume(&cases[k].0, cases[k].1, &opts).unwrap(),
                    first[k]
                );
            }
        }
    }
}
