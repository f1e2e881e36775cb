//! Step 4 of the module doc: the saturated squared Euclidean distance transform of the reached
//! probe centres and the count of the void voxels of the core C. One-byte distances by min-plus
//! windows (`window_count`), wider ones by Felzenszwalb–Huttenlocher lower envelopes
//! (`edt_count`); both paint the corner balls of step 3b and ask the wall probe of step 4b.

use rayon::prelude::*;

use super::bins::Bins;
use super::bytes::{any_nonzero, count_at_most, min_add};
use super::corners::corner_rows;
use super::grid::{half_height, Region, RowSink, Span, Zeroes};
use super::wall::WallProbe;
use super::{CELL_OTHER, CELL_OUTSIDE, CELL_VOID, REACHED};
use crate::Vec3;

/// Storage type of the saturated squared distances.
pub(super) trait Cell: Copy + Send + Sync + 'static {
    fn to_u32(self) -> u32;
    fn from_u32(v: u32) -> Self;
}
impl Cell for u8 {
    fn to_u32(self) -> u32 {
        self as u32
    }
    fn from_u32(v: u32) -> Self {
        v as u8
    }
}
impl Cell for u16 {
    fn to_u32(self) -> u32 {
        self as u32
    }
    fn from_u32(v: u32) -> Self {
        v as u16
    }
}
impl Cell for u32 {
    fn to_u32(self) -> u32 {
        self
    }
    fn from_u32(v: u32) -> Self {
        v
    }
}

pub(super) struct Geometry<'a> {
    pub(super) region: &'a Region,
    pub(super) wall2: f64,
    pub(super) kmax: u32,
    pub(super) inf: u32,
    pub(super) wall_probe: &'a WallProbe,
    /// Step 3b's corner centres, their probe radius and voxel.
    pub(super) corners: &'a [Vec3],
    pub(super) probe_radius: f64,
    pub(super) voxel: f64,
}

impl Geometry<'_> {
    /// The corner balls (of `bins`, binned along `axes[2]`) in the plane at offset `k` along
    /// `axes[2]`, as runs of its rows (along `axes[0]`, one per offset along `axes[1]`) within
    /// `spans`: `run(row, a, b)` with the row and the run's ends counted from the spans' starts.
    fn corner_runs(
        &self,
        bins: &Bins,
        axes: [usize; 3],
        k: i64,
        spans: [Span; 2],
        sink: &mut impl RowSink,
    ) {
        for &c in bins.get(k) {
            corner_rows(
                self.corners[c as usize],
                axes,
                k,
                self.probe_radius,
                self.voxel,
                spans,
                sink,
            );
        }
    }
}

/// Exact 1D squared distance transform with saturation (Felzenszwalb & Huttenlocher 2012):
/// out[q] = min(inf, min_p (q − p)² + f[p]) over p with f[p] < inf.
fn fh_1d(f: &[u32], out: &mut [u32], inf: u32, v: &mut Vec<usize>, z: &mut Vec<f64>) {
    v.clear();
    z.clear();
    let val = |p: usize| f[p] as f64 + (p * p) as f64;
    for (q, &fv) in f.iter().enumerate() {
        if fv >= inf {
            continue;
        }
        let fq = val(q);
        loop {
            match v.last() {
                None => {
                    v.push(q);
                    z.push(f64::NEG_INFINITY);
                    break;
                }
                Some(&p) => {
                    let s = (fq - val(p)) / (2.0 * (q - p) as f64);
                    if s <= *z.last().unwrap() {
                        v.pop();
                        z.pop();
                    } else {
                        v.push(q);
                        z.push(s);
                        break;
                    }
                }
            }
        }
    }
    if v.is_empty() {
        out.iter_mut().for_each(|o| *o = inf);
        return;
    }
    let mut k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while k + 1 < v.len() && z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let d = (q.abs_diff(p) as u64).pow(2) + f[p] as u64;
        *o = d.min(inf as u64) as u32;
    }
}

/// The same as [`edt_count`] for one-byte distances, by min-plus filtering with the kernel t²,
/// |t| ≤ `reach` (the saturation makes larger offsets irrelevant: reach² ≤ kmax < (reach + 1)²),
/// one axis after the other, on whole rows and slabs at a time (vectorisable). `g` holds the
/// flood fill's states (REACHED is distance 0, every other state `inf`), turned into distances
/// row by row in the x pass (no pass of its own over the box).
pub(super) fn window_count(
    g: &mut [u8],
    geo: &Geometry,
    reach: usize,
    want_slice: bool,
) -> (u64, Option<Vec<u8>>) {
    let region = geo.region;
    let [nx, ny, nz] = region.dims;
    let nxy = nx * ny;
    let [bxs, bys, bzs] = region.boxed;
    let [cxs, cys, czs] = region.core;
    let want_slice = want_slice && czs.contains(0);
    let ci0 = (cxs.lo - bxs.lo) as usize;
    let cw = cxs.len();
    let cj0 = (cys.lo - bys.lo) as usize;
    let ch = cys.len();
    let kernel: Vec<u8> = (0..=reach).map(|t| (t * t).min(255) as u8).collect();
    // Where each pass must be exact, per row (dj, dk), as C-local x indices: the z pass inside
    // the wall (nothing else is counted or drawn), the y pass where the z pass reads it (the
    // rows dk ± D), the x pass where the y pass reads it (the rows dj ± D). Outside them the
    // values are never read; in a loose ball most of the box lies outside the wall.
    let towards = |d: i64| (d.abs() - reach as i64).max(0);
    let span = |dj: i64, dk: i64| -> Option<(usize, usize)> {
        let h = half_height(dj * dj + dk * dk, geo.wall2);
        let (a, b) = ((-h).max(cxs.lo), h.min(cxs.hi));
        (h >= 0 && a <= b).then(|| ((a - cxs.lo) as usize, (b - cxs.lo) as usize))
    };
    // x pass: each row's span, from the row's reached flags within D of it. A part without a
    // zero stays infinite, one of zeros stays zero.
    let inf = geo.inf as u8;
    // The copies a pass reads from live in buffers kept per rayon job: one allocation per job
    // instead of one per row and per slab (a flat start's slab is 1.4 MB).
    g.par_chunks_mut(nx)
        .enumerate()
        .for_each_init(Vec::new, |src, (r, row)| {
            let (dj, dk) = (bys.lo + (r % ny) as i64, bzs.lo + (r / ny) as i64);
            let Some((a, b)) = span(towards(dj), towards(dk)) else {
                return;
            };
            let (a, b) = (a + ci0, b + ci0);
            let (sa, sb) = (a.saturating_sub(reach), (b + reach).min(nx - 1));
            let part = &mut row[sa..=sb];
            for s in part.iter_mut() {
                *s = if *s == REACHED { 0 } else { inf };
            }
            if !part.contains(&0) || !any_nonzero(part) {
                return;
            }
            src.clear();
            src.extend_from_slice(part);
            let src = &src[..];
            let o = a - sa;
            let out = &mut part[o..=b - sa];
            for (t, &c) in kernel.iter().enumerate().skip(1) {
                if o >= t {
                    min_add(out, &src[o - t..], c);
                } else if let Some(out) = out.get_mut(t - o..) {
                    min_add(out, src, c);
                }
                if let Some(right) = src.get(o + t..) {
                    min_add(out, right, c);
                }
            }
        });
    // y pass: per slab, row by row. Only rows holding a nonzero distance in their span can
    // change (most rows of a loose ball are all reached, all zero); which rows those are, per
    // slab, is kept for the z pass (a row of zeros stays one: the z pass's span lies in it).
    let mut busy = vec![false; nz * ny];
    g.par_chunks_mut(nxy)
        .zip(busy.par_chunks_mut(ny))
        .enumerate()
        .for_each_init(Vec::new, |src, (kb, (slab, busy))| {
            let dk = towards(bzs.lo + kb as i64);
            let spans: Vec<Option<(usize, usize)>> =
                (0..ny).map(|j| span(bys.lo + j as i64, dk)).collect();
            for (j, b) in busy.iter_mut().enumerate() {
                *b = spans[j]
                    .is_some_and(|(a, b)| any_nonzero(&slab[j * nx + ci0 + a..=j * nx + ci0 + b]));
            }
            if !busy.contains(&true) {
                return;
            }
            src.clear();
            src.extend_from_slice(slab);
            for r in (0..ny).filter(|&r| busy[r]) {
                let Some((a, b)) = spans[r] else { continue };
                let (a, len) = (ci0 + a, b - a + 1);
                let row = &mut slab[r * nx + a..][..len];
                for (t, &c) in kernel.iter().enumerate().take(ny).skip(1) {
                    for q in [r.checked_sub(t), Some(r + t).filter(|&q| q < ny)]
                        .into_iter()
                        .flatten()
                    {
                        min_add(row, &src[q * nx + a..][..len], c);
                    }
                }
            }
        });
    // z pass: per slab of C, the minimum over the slabs within reach (a row of zeros in the
    // slab itself is the result), the corner balls painted, counted in C.
    let g: &[u8] = g;
    let kmax = geo.kmax as u8;
    let corner_bins = Bins::new(geo.corners, 2, czs, geo.probe_radius, geo.voxel);
    let results: Vec<(u64, Vec<u8>)> = (czs.lo..=czs.hi)
        .into_par_iter()
        .map(|dk| {
            let kb = (dk - bzs.lo) as usize;
            let mut acc = vec![0u8; cw * ch + 16];
            let lo = kb.saturating_sub(reach);
            let hi = (kb + reach).min(nz - 1);
            for (jc, out) in acc[..cw * ch].chunks_mut(cw).enumerate() {
                if !busy[kb * ny + cj0 + jc] {
                    continue;
                }
                let Some((a, b)) = span(cys.lo + jc as i64, dk) else {
                    continue;
                };
                let out = &mut out[a..=b];
                out.fill(u8::MAX);
                for k2 in lo..=hi {
                    let c = kernel[k2.abs_diff(kb)];
                    min_add(out, &g[k2 * nxy + (cj0 + jc) * nx + ci0 + a..], c);
                }
            }
            let mut painted = Zeroes {
                buf: &mut acc,
                row: cw,
                x0: cxs.lo,
                y0: cys.lo,
                at_most: kmax,
            };
            geo.corner_runs(&corner_bins, [0, 1, 2], dk, [cxs, cys], &mut painted);
            let mut count = 0u64;
            for (jc, dj) in (cys.lo..=cys.hi).enumerate() {
                let hw = half_height(dk * dk + dj * dj, geo.wall2);
                if hw < 0 {
                    continue;
                }
                let (a, b) = ((-hw).max(cxs.lo), hw.min(cxs.hi));
                if a > b {
                    continue;
                }
                let row = &mut acc[jc * cw..(jc + 1) * cw];
                // Inside the wall probe's shell the distance decides (a vectorisable count);
                // the row's ends in the shell are tested one by one.
                let k_in = geo.wall_probe.inner_half_width(dk * dk + dj * dj);
                let (ia, ib) = (a.max(-k_in), b.min(k_in));
                let at = |di: i64| (di - cxs.lo) as usize;
                if ia <= ib {
                    count += count_at_most(&row[at(ia)..=at(ib)], kmax);
                }
                let ends = if ia <= ib {
                    [(a, ia - 1), (ib + 1, b)]
                } else {
                    [(a, b), (1, 0)]
                };
                for di in ends.into_iter().flat_map(|(lo, hi)| lo..=hi) {
                    let d = &mut row[at(di)];
                    if *d > kmax && geo.wall_probe.covers(di, dj, dk) {
                        *d = 0;
                    }
                    count += u64::from(*d <= kmax);
                }
            }
            let srow = if want_slice && dk == 0 {
                let mut out = vec![CELL_OUTSIDE; cw * ch];
                for (jc, dj) in (cys.lo..=cys.hi).enumerate() {
                    for (ii, di) in (cxs.lo..=cxs.hi).enumerate() {
                        if ((di * di + dj * dj) as f64) <= geo.wall2 {
                            out[jc * cw + ii] = if acc[jc * cw + ii] <= kmax {
                                CELL_VOID
                            } else {
                                CELL_OTHER
                            };
                        }
                    }
                }
                out
            } else {
                Vec::new()
            };
            (count, srow)
        })
        .collect();
    let count = results.iter().map(|r| r.0).sum();
    let slice = want_slice.then(|| results.into_iter().flat_map(|r| r.1).collect());
    (count, slice)
}

/// Runs the x, y, z passes on `g` (the box B; 0 at reached probe centres, `inf` elsewhere) and
/// counts the voxels of the core C with squared distance ≤ kmax inside the wall. Returns also the
/// z = 0 cells of C's footprint (row by row, x fastest) if asked and z = 0 is in C.
pub(super) fn edt_count<T: Cell>(
    g: &mut [T],
    geo: &Geometry,
    want_slice: bool,
) -> (u64, Option<Vec<u8>>) {
    let region = geo.region;
    let [nx, ny, nz] = region.dims;
    let nxy = nx * ny;
    let inf = geo.inf;
    let [bxs, bys, bzs] = region.boxed;
    let [cxs, cys, czs] = region.core;
    let want_slice = want_slice && czs.contains(0);
    let ci0 = (cxs.lo - bxs.lo) as usize;
    let cw = cxs.len();
    // x pass: distance along the row to the nearest 0 (binary input), two sweeps.
    g.par_chunks_mut(nx).for_each(|row| {
        let mut d = vec![u32::MAX; nx];
        let mut last: Option<usize> = None;
        for i in 0..nx {
            if row[i].to_u32() == 0 {
                last = Some(i);
            }
            if let Some(l) = last {
                d[i] = (i - l) as u32;
            }
        }
        last = None;
        for i in (0..nx).rev() {
            if row[i].to_u32() == 0 {
                last = Some(i);
            }
            if let Some(l) = last {
                d[i] = d[i].min((l - i) as u32);
            }
        }
        for i in 0..nx {
            let dd = (d[i] as u64).pow(2).min(inf as u64);
            row[i] = T::from_u32(dd as u32);
        }
    });
    // y pass: per slab, the columns along y of C's x range.
    g.par_chunks_mut(nxy).for_each(|slab| {
        let mut f = vec![0u32; ny];
        let mut o = vec![0u32; ny];
        let (mut v, mut z) = (Vec::with_capacity(ny), Vec::with_capacity(ny));
        for i in ci0..ci0 + cw {
            let mut any = false;
            for j in 0..ny {
                f[j] = slab[j * nx + i].to_u32();
                any |= f[j] < inf;
            }
            if !any {
                continue;
            }
            fh_1d(&f, &mut o, inf, &mut v, &mut z);
            for j in 0..ny {
                slab[j * nx + i] = T::from_u32(o[j]);
            }
        }
    });
    // z pass: per y row of C, gather the xz plane of C's x range, transform columns along z,
    // count in C (no write back).
    let g: &[T] = g;
    let corner_bins = Bins::new(geo.corners, 1, cys, geo.probe_radius, geo.voxel);
    let czl = czs.len();
    let results: Vec<(u64, Vec<u8>)> = (cys.lo..=cys.hi)
        .into_par_iter()
        .map(|dj| {
            // The corner balls in this xz plane (z rows, x fastest, over C).
            let mut painted = vec![false; czl * cw];
            geo.corner_runs(&corner_bins, [0, 2, 1], dj, [cxs, czs], &mut |k, lo, hi| {
                let (r, a, b) = (k - czs.lo, lo - cxs.lo, hi - cxs.lo);
                painted[r as usize * cw + a as usize..=r as usize * cw + b as usize].fill(true);
                false
            });
            let jb = (dj - bys.lo) as usize;
            let mut plane = vec![0u32; nz * cw];
            for kb in 0..nz {
                let base = kb * nxy + jb * nx + ci0;
                for (p, s) in plane[kb * cw..(kb + 1) * cw]
                    .iter_mut()
                    .zip(&g[base..base + cw])
                {
                    *p = s.to_u32();
                }
            }
            let mut f = vec![0u32; nz];
            let mut o = vec![0u32; nz];
            let (mut v, mut z) = (Vec::with_capacity(nz), Vec::with_capacity(nz));
            let mut count = 0u64;
            let mut srow = if want_slice {
                vec![CELL_OUTSIDE; cw]
            } else {
                Vec::new()
            };
            for ii in 0..cw {
                let di = cxs.lo + ii as i64;
                let q = di * di + dj * dj;
                if q as f64 > geo.wall2 {
                    continue;
                }
                let mut any = false;
                for kb in 0..nz {
                    f[kb] = plane[kb * cw + ii];
                    any |= f[kb] < inf;
                }
                if want_slice {
                    srow[ii] = CELL_OTHER;
                }
                if any {
                    fh_1d(&f, &mut o, inf, &mut v, &mut z);
                } else {
                    o.fill(inf);
                }
                for dk in czs.lo..=czs.hi {
                    let d = &mut o[(dk - bzs.lo) as usize];
                    if ((q + dk * dk) as f64) <= geo.wall2
                        && (*d <= geo.kmax
                            || painted[(dk - czs.lo) as usize * cw + ii]
                            || geo.wall_probe.covers(di, dj, dk))
                    {
                        *d = 0;
                        count += 1;
                    }
                }
                if want_slice && o[(-bzs.lo) as usize] <= geo.kmax {
                    srow[ii] = CELL_VOID;
                }
            }
            (count, srow)
        })
        .collect();
    let count = results.iter().map(|r| r.0).sum();
    let slice = want_slice.then(|| results.into_iter().flat_map(|r| r.1).collect());
    (count, slice)
}

#[cfg(test)]
mod tests {
    use super::super::tests::{clump, SplitMix, H};
    use super::super::{void_volume, VoidOptions, FREE};
    use super::*;

    fn brute_1d(f: &[u32], inf: u32) -> Vec<u32> {
        (0..f.len())
            .map(|q| {
                (0..f.len())
                    .filter(|&p| f[p] < inf)
                    .map(|p| (q.abs_diff(p) as u64).pow(2) + f[p] as u64)
                    .min()
                    .unwrap_or(inf as u64)
                    .min(inf as u64) as u32
            })
            .collect()
    }

    #[test]
    fn fh_matches_brute_force() {
        let mut rng = SplitMix(7);
        let (mut v, mut z) = (Vec::new(), Vec::new());
        for trial in 0..500 {
            let n = 1 + (rng.next() * 40.0) as usize;
            let inf = 1 + (rng.next() * 60.0) as u32;
            let f: Vec<u32> = (0..n)
                .map(|_| {
                    if rng.next() < 0.3 + 0.4 * (trial % 2) as f64 {
                        inf
                    } else {
                        (rng.next() * inf as f64) as u32
                    }
                })
                .collect();
            let mut out = vec![0; n];
            fh_1d(&f, &mut out, inf, &mut v, &mut z);
            assert_eq!(out, brute_1d(&f, inf), "f = {f:?}, inf = {inf}");
        }
    }

    /// The one-byte min-plus filter against the lower-envelope transform, on random grids.
    #[test]
    fn window_filter_matches_envelope_transform() {
        let mut rng = SplitMix(17);
        for trial in 0..40 {
            let m = 9 + (trial % 5) as i64;
            let dims = [
                2 * m as usize + 1 - trial % 3,
                2 * m as usize + 1,
                2 * m as usize - 1,
            ];
            let boxed = [
                Span {
                    lo: -m,
                    hi: -m + dims[0] as i64 - 1,
                },
                Span { lo: -m, hi: m },
                Span {
                    lo: -m + 1,
                    hi: m - 1,
                },
            ];
            let core = boxed.map(|s| Span {
                lo: s.lo + 3,
                hi: s.hi - 2 - trial as i64 % 2,
            });
            let region = Region { boxed, core, dims };
            let kmax = 5 + (trial % 20) as u32;
            let reach = half_height(0, kmax as f64) as usize;
            // Corner balls (voxel units), some across C's faces.
            let corners: Vec<Vec3> = (0..trial % 4)
                .map(|_| {
                    Vec3::new(rng.next(), rng.next(), rng.next()) * (2 * m) as f64
                        - Vec3::splat(m as f64)
                })
                .collect();
            let geo = Geometry {
                region: &region,
                wall2: ((m as f64) - 0.7).powi(2),
                kmax,
                inf: kmax + 1,
                wall_probe: &WallProbe::none(),
                corners: &corners,
                probe_radius: 2.3,
                voxel: 1.0,
            };
            let density = 0.002 + 0.05 * rng.next();
            let g: Vec<u8> = (0..dims.iter().product::<usize>())
                .map(|_| {
                    if rng.next() < density {
                        0
                    } else {
                        kmax as u8 + 1
                    }
                })
                .collect();
            // window_count takes the fill's states: reached where the distance grid is 0.
            let mut b: Vec<u8> = g
                .iter()
                .map(|&d| if d == 0 { REACHED } else { FREE })
                .collect();
            let mut a = g;
            let ra = edt_count(&mut a, &geo, true);
            let rb = window_count(&mut b, &geo, reach, true);
            assert_eq!(ra, rb, "trial {trial}");
        }
    }

    #[test]
    fn wide_distance_types_agree() {
        // (r_p/voxel)² ≥ 255 forces u16 storage; compare with the u8 path at the same voxel by
        // scaling everything (geometry is scale-invariant in voxel units).
        let x = clump(4);
        let opts = VoidOptions::for_thickness(H);
        let a = void_volume(&x, 8.0, &opts).unwrap();
        let s = 0.5;
        let y: Vec<Vec3> = x.iter().map(|&p| p * s).collect();
        let scaled = VoidOptions {
            probe_radius: opts.probe_radius * s,
            voxel: opts.voxel * s,
            bead_radius: opts.bead_radius * s,
            ..opts
        };
        let b = void_volume(&y, 8.0 * s, &scaled).unwrap();
        assert!((a.void_volume - b.void_volume / s.powi(3)).abs() < 1e-6 * a.void_volume);
        // Now a genuinely u16 run: probe 4 voxels → 16 voxels.
        let big = VoidOptions {
            probe_radius: 16.0 * 0.25,
            voxel: 0.25,
            bead_radius: 0.45,
            corners: false,
        };
        let r = void_volume(&[], 8.0, &big).unwrap();
        assert!(r.void_volume <= r.wall_voxel_volume);
        assert!(r.void_volume / r.wall_voxel_volume > 0.99);
        let r1 = void_volume(&x, 8.0, &big).unwrap();
        assert!(r1.void_volume < r.void_volume);
    }
}
