//! Step 3 of the module doc: the reachable probe centres. The seed shell and the shell voxels
//! that are no seeds (`false_seeds`), the grid edges a bead cuts (`cut_edges`), and the flood
//! fill by runs of free voxels joined by a union–find (`run_fill`). The necks thinner than a
//! voxel are opened afterwards (`necks.rs`).

use rayon::prelude::*;

use super::bytes::next_open;
use super::grid::{offset_range, segment_near, Span};
use super::{BLOCKED, FREE, REACHED};
use crate::Vec3;

/// The seed shell: voxel centres c with `seed2` < |c|²/voxel² ≤ `probe2`, `r_probe` = R − r_p.
pub(super) struct Shell {
    pub(super) probe2: f64,
    pub(super) seed2: f64,
    pub(super) r_probe: f64,
}

/// Box indices of the free voxels of the seed shell whose radial segment out to the
/// sphere |c| = R − r_p (where the probe touches the wall) passes within `rb` of a bead: they lie
/// within √3·voxel of that sphere but are not joined to it there, so they are no seeds (they may
/// still be reached through the fill). Sorted, without repeats.
///
/// Without this test a pocket of probe space within √3·voxel of the wall's probe sphere, shut off
/// from it by the sheet pressed against the wall, was seeded at one voxel and not at its half
/// (R0 = 130, D1 = 0.3: reached probe centres −44% on halving the voxel). Outside the box I of
/// [`compute`](super::compute) no bead comes within `rb` of such a segment (I reaches two voxels
/// beyond `rb` and the segment is shorter than √3 voxels), so only beads near the wall need
/// looking at.
pub(super) fn false_seeds(
    x: &[Vec3],
    touches: &(impl Fn(&Vec3) -> bool + Sync),
    rb: f64,
    v: f64,
    boxed: [Span; 3],
    shell: &Shell,
    state: &[u8],
) -> Vec<usize> {
    let dims = boxed.map(Span::len);
    let reach = rb + 3f64.sqrt() * v;
    let inner = shell.seed2.max(0.0).sqrt() * v - rb;
    let (rb2, reach2) = (rb * rb, reach * reach);
    let mut out: Vec<usize> = x
        .par_iter()
        .filter(|p| touches(p) && p.length() > inner)
        .fold(Vec::new, |mut found, &p| {
            let (ilo, ihi) = offset_range(p.x, reach, v, boxed[0]);
            let (jlo, jhi) = offset_range(p.y, reach, v, boxed[1]);
            let (klo, khi) = offset_range(p.z, reach, v, boxed[2]);
            for j in jlo..=jhi {
                for i in ilo..=ihi {
                    let q = i * i + j * j;
                    let (dx, dy) = (i as f64 * v - p.x, j as f64 * v - p.y);
                    if q as f64 > shell.probe2 || dx * dx + dy * dy >= reach2 {
                        continue;
                    }
                    let row = ((j - boxed[1].lo) as usize) * dims[0] + (i - boxed[0].lo) as usize;
                    // The shell's offsets in this column, |k| in (√(seed2 − q), √(probe2 − q)],
                    // a voxel wider on each side (the test below is exact).
                    let k_in = (shell.seed2 - q as f64).max(0.0).sqrt().floor() as i64;
                    let k_out = (shell.probe2 - q as f64).sqrt().ceil() as i64;
                    let upper = (klo.max(k_in), khi.min(k_out));
                    let lower = (klo.max(-k_out), khi.min(-k_in).min(upper.0 - 1));
                    for k in (lower.0..=lower.1).chain(upper.0..=upper.1) {
                        let r2 = (q + k * k) as f64;
                        if r2 <= shell.seed2 || r2 > shell.probe2 {
                            continue;
                        }
                        let index = (k - boxed[2].lo) as usize * dims[0] * dims[1] + row;
                        if state[index] != FREE {
                            continue;
                        }
                        let c = Vec3::new(i as f64, j as f64, k as f64) * v;
                        if (c - p).length_squared() >= reach2 {
                            continue;
                        }
                        let out_to = c * (shell.r_probe / c.length()) - c;
                        if segment_near(c, out_to, p, rb2) {
                            found.push(index);
                        }
                    }
                }
            }
            found
        })
        .flatten_iter()
        .collect();
    out.par_sort_unstable();
    out.dedup();
    out
}

/// Grid edges between two free probe centres whose segment a bead cuts, as sorted keys
/// `3·index + axis` (the edge from voxel `index` to its neighbour at +1 along `axis`, 0 = x).
///
/// Both ends of such an edge lie outside every ball of radius `rb`, but the segment between them
/// passes through one: the segment is at distance < rb from a bead centre whose coordinate along
/// the edge lies strictly between the ends. The sagitta of a chord of length `v` is only
/// v²/(8·rb) (0.004 at the default voxel), so these edges are rare (a thin annulus of each
/// ball), but a neck of the probe-centre space that is closed in space yet lets two free voxel
/// centres face each other across it would otherwise join a pocket to the wall. With the cut
/// edges left out of the flood fill every path of the fill is a path of the continuous probe
/// (the probe-centre space inside the wall is the ball minus balls, and the wall's ball is
/// convex), and a path of the fill is one on the grid of half the voxel too (that grid holds the
/// coarse centres and the midpoints of the coarse edges).
pub(super) fn cut_edges(
    x: &[Vec3],
    touches: &(impl Fn(&Vec3) -> bool + Sync),
    rb: f64,
    v: f64,
    boxed: [Span; 3],
    state: &[u8],
) -> Vec<u64> {
    let dims = boxed.map(Span::len);
    let stride = [1, dims[0], dims[0] * dims[1]];
    let index = |off: [i64; 3]| -> usize {
        (0..3)
            .map(|a| (off[a] - boxed[a].lo) as usize * stride[a])
            .sum()
    };
    let rb2 = rb * rb;
    let mut cut: Vec<u64> = x
        .par_iter()
        .filter(|p| touches(p))
        .fold(Vec::new, |mut out, p| {
            for a in 0..3 {
                let (b, c) = ((a + 1) % 3, (a + 2) % 3);
                let i0 = (p[a] / v).floor() as i64;
                let (e0, e1) = (i0 as f64 * v - p[a], (i0 + 1) as f64 * v - p[a]);
                if !(e0 < 0.0 && e1 > 0.0 && boxed[a].contains(i0) && boxed[a].contains(i0 + 1)) {
                    continue;
                }
                // Only an annulus of the disc can hold such edges: rb² − min(e0², e1²) ≤ q < rb².
                let m = (e0 * e0).min(e1 * e1);
                let (jlo, jhi) = offset_range(p[b], rb, v, boxed[b]);
                for j in jlo..=jhi {
                    let db = j as f64 * v - p[b];
                    let hi2 = rb2 - db * db;
                    if hi2 <= 0.0 {
                        continue;
                    }
                    let (s_in, s_out) = ((hi2 - m).max(0.0).sqrt(), hi2.sqrt());
                    // The two intervals of dc = k·v − p[c] with s_in ≤ |dc| < s_out (one too wide
                    // on each side; the test below is exact).
                    let below = offset_range(
                        p[c] - 0.5 * (s_in + s_out),
                        0.5 * (s_out - s_in),
                        v,
                        boxed[c],
                    );
                    let above = offset_range(
                        p[c] + 0.5 * (s_in + s_out),
                        0.5 * (s_out - s_in),
                        v,
                        boxed[c],
                    );
                    let ks = (below.0..=below.1).chain((above.0.max(below.1 + 1))..=above.1);
                    for k in ks {
                        let dc = k as f64 * v - p[c];
                        let q = db * db + dc * dc;
                        if q < rb2 && e0 * e0 + q >= rb2 && e1 * e1 + q >= rb2 {
                            let mut off = [0i64; 3];
                            (off[a], off[b], off[c]) = (i0, j, k);
                            // Only edges between two free voxels matter to the fill (another
                            // bead may block an end).
                            let i = index(off);
                            if state[i] != BLOCKED && state[i + stride[a]] != BLOCKED {
                                out.push(3 * i as u64 + a as u64);
                            }
                        }
                    }
                }
            }
            out
        })
        .flatten_iter()
        .collect();
    cut.par_sort_unstable();
    cut.dedup();
    cut
}

/// Flood fill by runs: every FREE voxel 6-connected through FREE voxels to one of the `seeds`
/// becomes REACHED, except across the edges of `cut` (sorted keys `3·index + axis`, see
/// [`cut_edges`]); returns how many did and how many FREE voxels there were. The grid is rows of
/// `nx` voxels (x fastest), `ny` rows a slab, holding only BLOCKED and FREE.
///
/// A voxel fill touches every voxel several times, branch by branch (≈ 3 ns a voxel, the largest
/// phase of a loose sheet's void). Here the unit is the *run*, a maximal stretch of a row that is
/// not BLOCKED: (1) the runs of every row, found with `memchr` (parallel over slabs); (2) the
/// components of the graph whose edges join overlapping runs of the rows y ± 1 and z ± 1 in the
/// same slab and the next (union–find, roots the smallest run index, serial over the runs, which
/// are ~1 per 10³ voxels for a loose sheet); (3) the runs of components holding a seed are filled
/// (parallel). The seeds are decided per run in (1) from the row's kept interval, not marked in
/// the grid beforehand: that was a pass over every row of the box (0.04 s of a flat start). The
/// reached set is the connected components' and so the same whatever the method and the thread
/// count.
pub(super) fn run_fill<K: Fn(usize) -> (usize, usize) + Sync>(
    state: &mut [u8],
    nx: usize,
    ny: usize,
    cut: &[u64],
    seeds: &Seeds<K>,
) -> (u64, u64) {
    let nxy = nx * ny;
    // The cut edges leaving the voxels [start, end) of the grid.
    let cut_in = |start: usize, end: usize| -> &[u64] {
        let lo = cut.partition_point(|&e| e < 3 * start as u64);
        let hi = cut.partition_point(|&e| e < 3 * end as u64);
        &cut[lo..hi]
    };
    // (1) Runs, half-open [lo, hi) within their row, split where a cut x edge joins two voxels;
    // per slab, the run count of each row.
    type SlabRuns = (Vec<[u32; 2]>, Vec<bool>, Vec<u32>, u64);
    let slabs: Vec<SlabRuns> = state
        .par_chunks(nxy)
        .enumerate()
        .map(|(k, slab)| {
            let (mut runs, mut seeded, mut per_row) =
                (Vec::new(), Vec::new(), Vec::with_capacity(ny));
            let mut free = 0u64;
            let mut slab_cut = cut_in(k * nxy, (k + 1) * nxy);
            let mut slab_false = seeds.false_in(k * nxy, (k + 1) * nxy);
            let mut splits = Vec::new();
            for (jr, row) in slab.chunks(nx).enumerate() {
                let base = k * nxy + jr * nx;
                let (keep_lo, keep_hi) = (seeds.keep)(k * ny + jr);
                let here = slab_false.partition_point(|&f| f < base + nx);
                let row_false = &slab_false[..here];
                slab_false = &slab_false[here..];
                // Whether [lo, hi) holds a voxel that is not a false seed (all are free).
                let seeds_in = |lo: usize, hi: usize| {
                    lo < hi
                        && row_false
                            .iter()
                            .filter(|&&f| base + lo <= f && f < base + hi)
                            .count()
                            < hi - lo
                };
                let here = slab_cut.partition_point(|&e| e < 3 * (base + nx) as u64);
                splits.clear();
                splits.extend(
                    slab_cut[..here]
                        .iter()
                        .filter(|&&e| e % 3 == 0)
                        .map(|&e| (e / 3) as usize - base + 1),
                );
                slab_cut = &slab_cut[here..];
                let (mut i, before) = (0, runs.len());
                let mut next_split = splits.iter().copied().peekable();
                while i < nx {
                    i = next_open(row, i);
                    if i == nx {
                        break;
                    }
                    let mut end = memchr::memchr(BLOCKED, &row[i..]).map_or(nx, |e| i + e);
                    while next_split.next_if(|&s| s <= i).is_some() {}
                    if let Some(s) = next_split.next_if(|&s| s < end) {
                        end = s;
                    }
                    free += (end - i) as u64;
                    seeded.push(if keep_lo > keep_hi {
                        seeds_in(i, end)
                    } else {
                        seeds_in(i, end.min(keep_lo)) || seeds_in(i.max(keep_hi + 1), end)
                    });
                    runs.push([i as u32, end as u32]);
                    i = end;
                }
                per_row.push((runs.len() - before) as u32);
            }
            (runs, seeded, per_row, free)
        })
        .collect();
    let free: u64 = slabs.iter().map(|s| s.3).sum();
    let rows = slabs.len() * ny;
    let mut row_start = Vec::with_capacity(rows + 1);
    row_start.push(0usize);
    for (_, _, per_row, _) in &slabs {
        for &c in per_row {
            row_start.push(row_start.last().unwrap() + c as usize);
        }
    }
    let total = *row_start.last().unwrap();
    let mut runs = Vec::with_capacity(total);
    let mut seeded = Vec::with_capacity(total);
    for (r, s, _, _) in slabs {
        runs.extend(r);
        seeded.extend(s);
    }

    // (2) Components. parent[i] ≤ i always, so one forward pass flattens the forest.
    let mut parent: Vec<u32> = (0..total as u32).collect();
    fn find(parent: &mut [u32], mut a: u32) -> u32 {
        while parent[a as usize] != a {
            let up = parent[parent[a as usize] as usize];
            parent[a as usize] = up;
            a = up;
        }
        a
    }
    let mut rest = cut;
    let mut row_cut: [Vec<u32>; 2] = [Vec::new(), Vec::new()];
    for row in 0..rows {
        let (s, e) = (row_start[row], row_start[row + 1]);
        // This row's cut y and z edges (x positions, ascending).
        let here = rest.partition_point(|&c| c < 3 * ((row + 1) * nx) as u64);
        for (axis, list) in row_cut.iter_mut().enumerate() {
            list.clear();
            list.extend(
                rest[..here]
                    .iter()
                    .filter(|&&c| c % 3 == axis as u64 + 1)
                    .map(|&c| ((c / 3) as usize - row * nx) as u32),
            );
        }
        rest = &rest[here..];
        // The rows y + 1 (same slab) and z + 1 (next slab).
        for (axis, next) in [
            (row % ny + 1 < ny).then_some(row + 1),
            (row + ny < rows).then_some(row + ny),
        ]
        .into_iter()
        .enumerate()
        {
            let Some(next) = next else { continue };
            let cuts = &row_cut[axis];
            let (mut i, mut j, f) = (s, row_start[next], row_start[next + 1]);
            while i < e && j < f {
                let (a, b) = (runs[i], runs[j]);
                let (lo, hi) = (a[0].max(b[0]), a[1].min(b[1]));
                // Joined unless every edge of the overlap is cut.
                if lo < hi
                    && cuts.iter().filter(|&&x| lo <= x && x < hi).count() < (hi - lo) as usize
                {
                    let (ra, rb) = (find(&mut parent, i as u32), find(&mut parent, j as u32));
                    if ra != rb {
                        parent[ra.max(rb) as usize] = ra.min(rb);
                    }
                }
                if a[1] < b[1] {
                    i += 1;
                } else {
                    j += 1;
                }
            }
        }
    }
    for i in 0..total {
        parent[i] = parent[parent[i] as usize];
    }
    let mut root_seeded = vec![false; total];
    for i in 0..total {
        if seeded[i] {
            root_seeded[parent[i] as usize] = true;
        }
    }

    // (3) Fill the reached runs, slab by slab.
    let (runs, parent, root_seeded, row_start) = (&runs, &parent, &root_seeded, &row_start);
    let reached = state
        .par_chunks_mut(nxy)
        .enumerate()
        .map(|(k, slab)| {
            let mut count = 0u64;
            for jr in 0..ny {
                let row = k * ny + jr;
                for i in row_start[row]..row_start[row + 1] {
                    if root_seeded[parent[i] as usize] {
                        let [lo, hi] = runs[i].map(|v| v as usize);
                        count += (hi - lo) as u64;
                        slab[jr * nx + lo..jr * nx + hi].fill(REACHED);
                    }
                }
            }
            count
        })
        .sum::<u64>();
    (reached, free)
}

/// Where [`run_fill`] starts: per row of the grid (k·ny + j), the free voxels outside the x
/// indices `keep(row)` = (a, b) (inclusive; the whole row when a > b), but the `false_seeds`
/// (grid indices, ascending: the shell voxels whose way out to the wall a bead cuts).
pub(super) struct Seeds<'a, K> {
    pub(super) keep: K,
    pub(super) false_seeds: &'a [usize],
}

impl<K> Seeds<'_, K> {
    /// The false seeds among the grid indices [start, end).
    fn false_in(&self, start: usize, end: usize) -> &[usize] {
        let lo = self.false_seeds.partition_point(|&f| f < start);
        let hi = self.false_seeds.partition_point(|&f| f < end);
        &self.false_seeds[lo..hi]
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{fibonacci_shell, shell_with_hole, SplitMix, H};
    use super::super::{void_volume, VoidOptions};
    use super::*;
    use std::f64::consts::PI;

    /// The run fill reaches exactly the voxels a breadth-first fill over 6-neighbours reaches,
    /// on random grids from sparse to dense obstacles, with seeded row ends and rows (false
    /// seeds among them) and with none, some or many cut edges, and counts the free voxels.
    #[test]
    fn run_fill_matches_breadth_first_fill() {
        let mut rng = SplitMix(7);
        let (mut some_reached, mut some_left) = (false, false);
        for (case, &blocked) in [0.05, 0.3, 0.55, 0.7].iter().cycle().take(12).enumerate() {
            let (nx, ny, nz) = (17 + case % 5, 9 + case % 3, 11 + case % 4);
            let mut grid: Vec<u8> = (0..nx * ny * nz)
                .map(|_| if rng.next() < blocked { BLOCKED } else { FREE })
                .collect();
            // Seeds: per row the voxels outside a kept interval (mostly the whole row kept, a
            // few rows with a short seeded end or two, or seeded whole), but some false seeds.
            let keeps: Vec<(usize, usize)> = (0..ny * nz)
                .map(|_| match (rng.next() * 40.0) as usize {
                    0 => (1, 0),
                    1 => (1 + (rng.next() * 3.0) as usize, nx - 1),
                    2 => (0, nx - 2 - (rng.next() * 3.0) as usize),
                    3 => (2, nx - 3),
                    _ => (0, nx - 1),
                })
                .collect();
            let in_seeds = |i: usize| {
                let (a, b) = keeps[i / nx];
                a > b || i % nx < a || i % nx > b
            };
            let false_seeds: Vec<usize> = (0..grid.len())
                .filter(|&i| in_seeds(i) && grid[i] == FREE && rng.next() < 0.3)
                .collect();
            // Cut edges between free voxels: none in the first cases, then up to a third.
            let stride = [1, nx, nx * ny];
            let ends = [nx, ny, nz];
            let cut_share = [0.0, 0.1, 0.33][case % 3];
            let mut cut = Vec::new();
            for i in 0..grid.len() {
                let at = [i % nx, i / nx % ny, i / (nx * ny)];
                for a in 0..3 {
                    if at[a] + 1 < ends[a]
                        && grid[i] != BLOCKED
                        && grid[i + stride[a]] != BLOCKED
                        && rng.next() < cut_share
                    {
                        cut.push(3 * i as u64 + a as u64);
                    }
                }
            }
            let is_cut = |i: usize, a: usize| cut.binary_search(&(3 * i as u64 + a as u64)).is_ok();
            let mut reference = grid.clone();
            let mut queue: Vec<usize> = (0..grid.len())
                .filter(|&i| {
                    grid[i] == FREE && in_seeds(i) && false_seeds.binary_search(&i).is_err()
                })
                .collect();
            for &i in &queue {
                reference[i] = REACHED;
            }
            let mut added = queue.len() as u64;
            while let Some(i) = queue.pop() {
                let at = [i % nx, i / nx % ny, i / (nx * ny)];
                for a in 0..3 {
                    let mut visit = |j: usize| {
                        if reference[j] == FREE {
                            reference[j] = REACHED;
                            added += 1;
                            queue.push(j);
                        }
                    };
                    if at[a] > 0 && !is_cut(i - stride[a], a) {
                        visit(i - stride[a]);
                    }
                    if at[a] + 1 < ends[a] && !is_cut(i, a) {
                        visit(i + stride[a]);
                    }
                }
            }
            let free = grid.iter().filter(|&&c| c == FREE).count() as u64;
            let seeds = Seeds {
                keep: |row: usize| keeps[row],
                false_seeds: &false_seeds,
            };
            let (count, counted_free) = run_fill(&mut grid, nx, ny, &cut, &seeds);
            assert_eq!(count, added, "case {case}");
            assert_eq!(counted_free, free, "case {case}");
            assert!(grid == reference, "case {case}");
            some_reached |= added > 0;
            some_left |= grid.contains(&FREE);
        }
        // Both outcomes occur: voxels the fill reaches and free voxels it cannot.
        assert!(some_reached && some_left);
    }

    /// `cut_edges` finds exactly the edges between free voxels whose segment passes within the
    /// dilated radius of a bead (closest point of the segment, brute force over all beads).
    #[test]
    fn cut_edges_match_brute_force() {
        let mut rng = SplitMix(11);
        // A coarse voxel (deep sagittae, many cut edges); beads overlapping the box's faces.
        let (v, rb) = (0.7, 1.45);
        let boxed = [
            Span { lo: -14, hi: 12 },
            Span { lo: -11, hi: 13 },
            Span { lo: -12, hi: 11 },
        ];
        let dims = boxed.map(Span::len);
        let beads: Vec<Vec3> = (0..40).map(|_| rng.in_ball(9.0)).collect();
        let centre = |i: usize| {
            let at = [i % dims[0], i / dims[0] % dims[1], i / (dims[0] * dims[1])];
            Vec3::new(
                (boxed[0].lo + at[0] as i64) as f64 * v,
                (boxed[1].lo + at[1] as i64) as f64 * v,
                (boxed[2].lo + at[2] as i64) as f64 * v,
            )
        };
        let n = dims.iter().product::<usize>();
        let state: Vec<u8> = (0..n)
            .map(|i| {
                let c = centre(i);
                if beads.iter().any(|&p| (c - p).length_squared() < rb * rb) {
                    BLOCKED
                } else {
                    FREE
                }
            })
            .collect();
        let cut = cut_edges(&beads, &|_: &Vec3| true, rb, v, boxed, &state);
        let stride = [1, dims[0], dims[0] * dims[1]];
        let mut expected = Vec::new();
        for i in 0..n {
            let at = [i % dims[0], i / dims[0] % dims[1], i / (dims[0] * dims[1])];
            for a in 0..3 {
                if at[a] + 1 == dims[a] || state[i] == BLOCKED || state[i + stride[a]] == BLOCKED {
                    continue;
                }
                let (c, e) = (centre(i), centre(i + stride[a]) - centre(i));
                let hit = beads.iter().any(|&p| segment_near(c, e, p, rb * rb));
                if hit {
                    expected.push(3 * i as u64 + a as u64);
                }
            }
        }
        assert!(
            expected.len() > 20,
            "too few cut edges to test: {}",
            expected.len()
        );
        assert_eq!(cut, expected);
    }

    /// A pocket closed by a ring of beads whose opening is just too narrow for the probe centre:
    /// the two voxel centres on the ring's axis either side of its plane are free, but the
    /// segment between them is not. The probe must not get in; with an opening just wide enough
    /// it must.
    #[test]
    fn a_closed_neck_stays_closed() {
        let opts = VoidOptions::for_thickness(H);
        let (v, rho) = (opts.voxel, opts.probe_radius + opts.bead_radius);
        // A closed shell of radius 6 with a polar cap of chord radius 3 removed, and a plate in
        // the plane of the cap's rim (halfway between two voxel planes) that seals it but for a
        // central hole of radius `a` lined by a ring of beads.
        let zr = ((5.25 / v - 0.5).round() + 0.5) * v;
        let pocket = |a: f64| {
            let mut x = shell_with_hole(3.0);
            let mut r = a;
            while r < 3.6 {
                let count = (2.0 * PI * r / 0.6).ceil() as usize;
                x.extend((0..count).map(|k| {
                    let phi = 2.0 * PI * k as f64 / count as f64;
                    Vec3::new(r * phi.cos(), r * phi.sin(), zr)
                }));
                r += 0.6;
            }
            x
        };
        let rw = 9.0;
        let closed = void_volume(&shell_with_hole(0.0), rw, &opts).unwrap();
        let narrow_a = (rho * rho - v * v / 8.0).sqrt();
        // The axis voxels at zr ± v/2 are free probe centres (distance² a² + v²/4 > ρ²).
        assert!(narrow_a * narrow_a + v * v / 4.0 > rho * rho);
        let narrow = void_volume(&pocket(narrow_a), rw, &opts).unwrap();
        let wide = void_volume(&pocket(rho + 0.01), rw, &opts).unwrap();
        let inner = 4.0 * PI / 3.0 * (6.0 - H / 2.0).powi(3);
        println!(
            "closed {:.2}, narrow neck {:.2}, wide neck {:.2}, inner {inner:.2}",
            closed.void_volume, narrow.void_volume, wide.void_volume
        );
        assert!((narrow.void_volume - closed.void_volume).abs() < 0.02 * inner);
        assert!(wide.void_volume - closed.void_volume > 0.8 * inner);
    }

    /// A pocket just under the wall: a shell of radius 3 pressed against the wall (R = 9) with its
    /// top closed by a ring of beads touching the wall. The pocket's top reaches into the seed
    /// shell (within √3 voxels of the probe sphere R − r_p), but the ring shuts it off from that
    /// sphere: the probe must not get in, as when a bead plugs the top; without the ring it must.
    #[test]
    fn a_pocket_under_the_wall_is_no_seed() {
        let opts = VoidOptions::for_thickness(H);
        let rho = opts.probe_radius + opts.bead_radius;
        let rw = 9.0;
        let (ring_r, ring_z): (f64, f64) = (1.2, rw - H / 2.0);
        let zc = ring_z - (9.0 - ring_r * ring_r).sqrt();
        let cup: Vec<Vec3> = fibonacci_shell(3.0, 0.6)
            .into_iter()
            .filter(|p| !(p.z > 0.0 && (p.x * p.x + p.y * p.y).sqrt() < 1.5))
            .map(|p| p + Vec3::new(0.0, 0.0, zc))
            .collect();
        let ring: Vec<Vec3> = (0..14)
            .map(|k| {
                let phi = 2.0 * PI * k as f64 / 14.0;
                Vec3::new(ring_r * phi.cos(), ring_r * phi.sin(), ring_z)
            })
            .collect();
        // The pocket's top on the axis lies inside the seed shell; the probe sphere's pole is
        // blocked by the ring.
        let top = ring_z - (rho * rho - ring_r * ring_r).sqrt();
        let r_probe = rw - opts.probe_radius;
        assert!(top > r_probe - 3f64.sqrt() * opts.voxel && top < r_probe);
        assert!(ring_r * ring_r + (ring_z - r_probe).powi(2) < rho * rho);
        let closed: Vec<Vec3> = cup.iter().chain(&ring).copied().collect();
        let plugged: Vec<Vec3> = closed
            .iter()
            .copied()
            .chain([Vec3::new(0.0, 0.0, 7.9)])
            .collect();
        let [open, closed, plugged] =
            [&cup, &closed, &plugged].map(|x| void_volume(x, rw, &opts).unwrap().void_volume);
        let pocket = 4.0 * PI / 3.0 * (3.0 - H / 2.0).powi(3);
        println!("open {open:.2}, ring {closed:.2}, plugged {plugged:.2}, pocket {pocket:.2}");
        assert!((closed - plugged).abs() < 0.05 * pocket);
        assert!(open - closed > 0.8 * pocket);
    }
}
