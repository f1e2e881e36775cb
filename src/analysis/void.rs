//! The void volume ΔV_void between a crumpled ball and its spherical wall.
//!
//! # Definition (as implemented)
//! The sheet's beads are spheres of radius `bead_radius` (h/2) centred at the bead positions; the
//! wall is the sphere of radius R centred at the origin. A *probe* is a sphere of radius r_p
//! (`probe_radius`, default 1) that must stay inside the wall (centre at distance ≤ R − r_p from
//! the origin) and may not overlap any bead (centre at distance ≥ r_p + h/2 from every bead
//! centre). The probe starts anywhere touching the wall (centre at distance R − r_p) and moves
//! continuously through the allowed probe-centre space. The **void** is the union of all probe
//! balls whose centres are reachable this way, i.e. the points within r_p of a reachable probe
//! centre — a morphological opening of the bead-free space restricted to the wall's inside and to
//! the component connected to the wall. Its boundary towards the ball is the ball's *outer
//! envelope*; ΔV_void is the volume of the void.
//!
//! # Discretisation
//! 1. Grid: cubic voxels of edge `voxel` (default h/4), an odd number n = 2m + 1 per axis with a
//!    voxel centre at the origin, centres at (i − m)·voxel, covering the cube [−R, R]³.
//! 2. A voxel centre c is a *free probe centre* if |c| ≤ R − r_p and |c − x_b| ≥ r_p + h/2 for
//!    every bead b (marked bead by bead, touching only the voxels near each bead).
//! 3. Reachable probe centres: 6-connected flood fill over free voxels, seeded at the free voxels
//!    of the outer shell R − r_p − √3·voxel < |c| ≤ R − r_p.
//! 4. A voxel is *void* if its centre is within r_p + [`DILATION_SLACK`]·voxel (a first-order
//!    discretisation correction, 1/4 voxel, see there) of a reached voxel centre and |c| ≤ R. This
//!    is evaluated with an exact, separable squared Euclidean distance transform in voxel units
//!    (1D distance along x, then Felzenszwalb–Huttenlocher lower envelopes along y and z),
//!    saturated just above (r_p/voxel + 1/4)² so that one byte per voxel suffices at default settings.
//! 5. ΔV_void = (number of void voxels)·voxel³. The result is a deterministic integer count,
//!    independent of the number of rayon threads.
//!
//! The discretisation error is of the order of the surface area times a fraction of a voxel; the
//! voxelized wall volume ([`VoidVolume::wall_voxel_volume`], voxel centres with |c| ≤ R) next to
//! the exact 4πR³/3 shows its size. With no beads the void is within ≈ 0.3 % of (and never above)
//! the voxelized wall volume at voxel h/4: the outermost voxels just inside the wall are not all
//! reached by the discretised probe.
//!
//! # Cost
//! O(N·(r_p + h/2)³/voxel³ + voxels) time; memory one byte per voxel of the (2m+1)³ grid when
//! (r_p/voxel + 1/4)² < 254 (default: 22.04), otherwise two or four bytes per voxel. The flood fill is
//! serial (breadth-first, queue holds only the front); all other steps run in parallel.
//!
//! # Errors
//! [`void_volume`] and [`void_cross_section`] return [`VoidError`] for non-positive or non-finite
//! sizes, `voxel > probe_radius`, `r_wall ≤ probe_radius`, non-finite bead positions, or a grid
//! of more than [`MAX_VOXELS`] voxels.

use std::collections::VecDeque;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::Vec3;

/// Discretisation correction, in voxels, added to the probe radius in the dilation step (4): a
/// voxel is void if its centre is within r_p + `DILATION_SLACK`·voxel of a reached probe centre.
/// Without it the void is biased low by ≈ 0.22 voxel of depth over every surface (measured: −1.3 %
/// for an empty R = 12 wall, −2.9 % for one big bead, and a 2.6 % change on halving the voxel
/// of a clump, all at voxel h/4), because the reached voxel centres lie on average inside the
/// continuous reachable set and lattice squared distances are integers. With 0.25 the same cases
/// are within ±0.4 % at every voxel from h/4 to h/16. It vanishes as voxel → 0.
pub const DILATION_SLACK: f64 = 0.25;

/// Largest grid (voxels in the cube) accepted.
pub const MAX_VOXELS: u64 = 2_000_000_000;

/// Cross-section cell: centre outside the wall.
pub const CELL_OUTSIDE: u8 = 0;
/// Cross-section cell: void (reachable by the probe).
pub const CELL_VOID: u8 = 1;
/// Cross-section cell: inside a bead (distance < bead radius to a bead centre).
pub const CELL_BEAD: u8 = 2;
/// Cross-section cell: inside the wall, neither void nor bead (the ball's inside and its
/// unreachable pores).
pub const CELL_OTHER: u8 = 3;

/// Parameters of the void computation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VoidOptions {
    /// Probe sphere radius r_p.
    pub probe_radius: f64,
    /// Voxel edge length; must satisfy 0 < voxel ≤ probe_radius.
    pub voxel: f64,
    /// Bead radius (h/2).
    pub bead_radius: f64,
}

impl VoidOptions {
    /// Defaults for sheet thickness (bead diameter) `h`: r_p = 1, voxel = h/4, bead radius h/2.
    pub fn for_thickness(h: f64) -> Self {
        Self {
            probe_radius: 1.0,
            voxel: h / 4.0,
            bead_radius: h / 2.0,
        }
    }
}

/// Result of [`void_volume`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VoidVolume {
    /// ΔV_void = void voxels · voxel³.
    pub void_volume: f64,
    /// Exact wall volume 4πR³/3.
    pub wall_volume: f64,
    /// Voxelized wall volume: voxels with centre |c| ≤ R, times voxel³.
    pub wall_voxel_volume: f64,
    /// Volume of the free probe centres (voxels allowed to a probe centre, reached or not).
    pub free_centre_volume: f64,
    /// Volume of the probe centres reached from the wall (the flood fill's result).
    pub reached_centre_volume: f64,
    /// Voxel edge used.
    pub voxel: f64,
    /// Grid size (voxels along x, y, z).
    pub grid: [usize; 3],
}

/// A z = 0 cross-section of the classification, for pictures.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossSection {
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Cell edge (the voxel).
    pub voxel: f64,
    /// Coordinate of the centre of cell 0 along x and along y (cell (i, j) has its centre at
    /// (origin + i·voxel, origin + j·voxel, 0)).
    pub origin: f64,
    /// Row-major (x fastest) cells: [`CELL_OUTSIDE`], [`CELL_VOID`], [`CELL_BEAD`], [`CELL_OTHER`].
    pub cells: Vec<u8>,
    /// The volumes computed on the way.
    pub volume: VoidVolume,
}

/// Invalid input for the void computation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VoidError {
    /// A size parameter is not a positive finite number (or violates its constraint).
    #[error("invalid void option {name} = {value}: {reason}")]
    InvalidOption {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// A bead position is not finite.
    #[error("bead {index} has a non-finite position")]
    NonFiniteBead { index: usize },
    /// The grid would be too large.
    #[error(
        "void grid of {n}³ = {voxels} voxels exceeds the limit of {MAX_VOXELS}; use a larger voxel"
    )]
    GridTooLarge { n: u64, voxels: u64 },
}

/// Computes ΔV_void of beads `x` inside the wall of radius `r_wall` (see the module doc).
pub fn void_volume(x: &[Vec3], r_wall: f64, opts: &VoidOptions) -> Result<VoidVolume, VoidError> {
    Ok(compute(x, r_wall, opts, false)?.0)
}

/// As [`void_volume`], and also returns the z = 0 cross-section of void / bead / other cells.
pub fn void_cross_section(
    x: &[Vec3],
    r_wall: f64,
    opts: &VoidOptions,
) -> Result<CrossSection, VoidError> {
    let (volume, slice) = compute(x, r_wall, opts, true)?;
    let n = volume.grid[0];
    let m = (n / 2) as i64;
    let v = opts.voxel;
    let mut cells = slice.expect("slice requested");
    // Mark bead cells (pixel centre strictly inside a bead) at z = 0.
    let rb = opts.bead_radius;
    for p in x.iter().filter(|p| p.z.abs() < rb) {
        let rem_z = rb * rb - p.z * p.z;
        let (jlo, jhi) = index_range(p.y, rem_z.sqrt(), v, m, n);
        for j in jlo..=jhi {
            let dy = (j as i64 - m) as f64 * v - p.y;
            let rem = rem_z - dy * dy;
            if rem <= 0.0 {
                continue;
            }
            let (ilo, ihi) = index_range(p.x, rem.sqrt(), v, m, n);
            for i in ilo..=ihi {
                let dx = (i as i64 - m) as f64 * v - p.x;
                if dx * dx + dy * dy + p.z * p.z < rb * rb && cells[j * n + i] != CELL_OUTSIDE {
                    cells[j * n + i] = CELL_BEAD;
                }
            }
        }
    }
    Ok(CrossSection {
        width: n,
        height: n,
        voxel: v,
        origin: -(m as f64) * v,
        cells,
        volume,
    })
}

/// Storage type of the saturated squared distances.
trait Cell: Copy + Send + Sync + 'static {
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

const BLOCKED: u8 = 0;
const FREE: u8 = 1;
const REACHED: u8 = 2;

fn check_pos(name: &'static str, value: f64) -> Result<(), VoidError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(VoidError::InvalidOption {
            name,
            value,
            reason: "must be positive and finite",
        })
    }
}

/// Voxel index range [lo, hi] (clamped to the grid) of centres (i − m)·v within (c − s, c + s),
/// possibly one too wide on each side (callers check exactly).
fn index_range(c: f64, s: f64, v: f64, m: i64, n: usize) -> (usize, usize) {
    let lo = ((c - s) / v).floor() as i64 + m;
    let hi = ((c + s) / v).ceil() as i64 + m;
    let lo = lo.clamp(0, n as i64 - 1) as usize;
    let hi = hi.clamp(0, n as i64 - 1) as usize;
    (lo, hi)
}

/// The whole pipeline; returns the volumes and, if asked, the z = 0 slice (outside / void /
/// other, beads not yet marked).
fn compute(
    x: &[Vec3],
    r_wall: f64,
    opts: &VoidOptions,
    want_slice: bool,
) -> Result<(VoidVolume, Option<Vec<u8>>), VoidError> {
    check_pos("probe_radius", opts.probe_radius)?;
    check_pos("voxel", opts.voxel)?;
    check_pos("r_wall", r_wall)?;
    if !(opts.bead_radius.is_finite() && opts.bead_radius >= 0.0) {
        return Err(VoidError::InvalidOption {
            name: "bead_radius",
            value: opts.bead_radius,
            reason: "must be non-negative and finite",
        });
    }
    if opts.voxel > opts.probe_radius {
        return Err(VoidError::InvalidOption {
            name: "voxel",
            value: opts.voxel,
            reason: "must not exceed probe_radius",
        });
    }
    if r_wall <= opts.probe_radius {
        return Err(VoidError::InvalidOption {
            name: "r_wall",
            value: r_wall,
            reason: "must exceed probe_radius",
        });
    }
    if let Some(index) = x.iter().position(|p| !p.is_finite()) {
        return Err(VoidError::NonFiniteBead { index });
    }
    let v = opts.voxel;
    let m_f = (r_wall / v - 0.5).ceil().max(0.0);
    let n_u64 = 2 * (m_f as u64) + 1;
    let voxels = n_u64.saturating_mul(n_u64).saturating_mul(n_u64);
    if m_f > 1e7 || voxels > MAX_VOXELS {
        return Err(VoidError::GridTooLarge { n: n_u64, voxels });
    }
    let m = m_f as i64;
    let n = n_u64 as usize;
    let nn = n * n;

    // Squared radii in voxel units (compared with integer squared offsets).
    let r_probe = r_wall - opts.probe_radius;
    let probe2 = (r_probe / v).powi(2);
    let seed_in = r_probe - 3f64.sqrt() * v;
    let seed2 = if seed_in > 0.0 {
        (seed_in / v).powi(2)
    } else {
        -1.0
    };
    let wall2 = (r_wall / v).powi(2);
    let rb = opts.probe_radius + opts.bead_radius;

    // --- Step 2: free probe centres. Beads binned by the z slabs they touch. ---
    let mut bin_count = vec![0usize; n + 1];
    let slab_range = |p: &Vec3| index_range(p.z, rb, v, m, n);
    let touches = |p: &Vec3| p.length_squared() < (r_probe + rb + v).powi(2);
    for p in x.iter().filter(|p| touches(p)) {
        let (lo, hi) = slab_range(p);
        for k in lo..=hi {
            bin_count[k + 1] += 1;
        }
    }
    for k in 0..n {
        bin_count[k + 1] += bin_count[k];
    }
    let mut bins = vec![0u32; bin_count[n]];
    {
        let mut fill = bin_count.clone();
        for (b, p) in x.iter().enumerate().filter(|(_, p)| touches(p)) {
            let (lo, hi) = slab_range(p);
            for k in lo..=hi {
                bins[fill[k]] = b as u32;
                fill[k] += 1;
            }
        }
    }
    let mut state = vec![BLOCKED; n * nn];
    state.par_chunks_mut(nn).enumerate().for_each(|(k, slab)| {
        let dk = k as i64 - m;
        if (dk * dk) as f64 > probe2 {
            return;
        }
        for j in 0..n {
            let dj = j as i64 - m;
            let q = dk * dk + dj * dj;
            if q as f64 > probe2 {
                continue;
            }
            let row = &mut slab[j * n..(j + 1) * n];
            for (i, s) in row.iter_mut().enumerate() {
                let di = i as i64 - m;
                if ((q + di * di) as f64) <= probe2 {
                    *s = FREE;
                }
            }
        }
        let zk = dk as f64 * v;
        for &b in &bins[bin_count[k]..bin_count[k + 1]] {
            let p = x[b as usize];
            let dz = zk - p.z;
            let rem_z = rb * rb - dz * dz;
            if rem_z <= 0.0 {
                continue;
            }
            let (jlo, jhi) = index_range(p.y, rem_z.sqrt(), v, m, n);
            for j in jlo..=jhi {
                let dy = (j as i64 - m) as f64 * v - p.y;
                let rem = rem_z - dy * dy;
                if rem <= 0.0 {
                    continue;
                }
                let (ilo, ihi) = index_range(p.x, rem.sqrt(), v, m, n);
                let row = &mut slab[j * n..(j + 1) * n];
                for (i, s) in row.iter_mut().enumerate().take(ihi + 1).skip(ilo) {
                    let dx = (i as i64 - m) as f64 * v - p.x;
                    if dx * dx + dy * dy + dz * dz < rb * rb {
                        *s = BLOCKED;
                    }
                }
            }
        }
    });
    drop(bins);
    let free_count = state.par_iter().filter(|&&s| s == FREE).count() as u64;

    // --- Step 3: flood fill from the outer shell. ---
    let seeds: Vec<Vec<u32>> = state
        .par_chunks_mut(nn)
        .enumerate()
        .map(|(k, slab)| {
            let dk = k as i64 - m;
            let mut out = Vec::new();
            for j in 0..n {
                let dj = j as i64 - m;
                for i in 0..n {
                    let s = &mut slab[j * n + i];
                    if *s != FREE {
                        continue;
                    }
                    let di = i as i64 - m;
                    if ((dk * dk + dj * dj + di * di) as f64) > seed2 {
                        *s = REACHED;
                        out.push((k * nn + j * n + i) as u32);
                    }
                }
            }
            out
        })
        .collect();
    let mut queue: VecDeque<u32> = seeds.into_iter().flatten().collect();
    let mut reached_count = queue.len() as u64;
    // Free voxels satisfy |c| ≤ R − r_p < m·voxel (voxel ≤ r_p), so they are never on the grid's
    // boundary and all six neighbour indices are in range.
    let steps = [1usize, n, nn];
    while let Some(c) = queue.pop_front() {
        let c = c as usize;
        for &s in &steps {
            for nb in [c - s, c + s] {
                if state[nb] == FREE {
                    state[nb] = REACHED;
                    reached_count += 1;
                    queue.push_back(nb as u32);
                }
            }
        }
    }
    drop(queue);

    // --- Step 4: saturated squared distance transform of the reached set, and counting. ---
    let kmax = ((opts.probe_radius / v + DILATION_SLACK).powi(2) * (1.0 + 1e-12)).floor() as u64;
    let inf = kmax + 1;
    let geo = Geometry {
        n,
        m,
        wall2,
        kmax: kmax as u32,
        inf: inf as u32,
    };
    let (void_count, slice) = if inf <= u8::MAX as u64 {
        state.par_iter_mut().for_each(|s| {
            *s = if *s == REACHED { 0 } else { inf as u8 };
        });
        edt_count(&mut state, &geo, want_slice)
    } else if inf <= u16::MAX as u64 {
        let mut g: Vec<u16> = state
            .par_iter()
            .map(|&s| if s == REACHED { 0 } else { inf as u16 })
            .collect();
        drop(state);
        edt_count(&mut g, &geo, want_slice)
    } else {
        let inf32 = inf.min(u32::MAX as u64) as u32;
        let geo = Geometry { inf: inf32, ..geo };
        let mut g: Vec<u32> = state
            .par_iter()
            .map(|&s| if s == REACHED { 0 } else { inf32 })
            .collect();
        drop(state);
        edt_count(&mut g, &geo, want_slice)
    };

    // Voxelized wall.
    let wall_count: u64 = (0..n)
        .into_par_iter()
        .map(|j| {
            let dj = j as i64 - m;
            let mut c = 0u64;
            for i in 0..n {
                let di = i as i64 - m;
                c += column_wall_count(di * di + dj * dj, wall2, m);
            }
            c
        })
        .sum();
    let v3 = v * v * v;
    Ok((
        VoidVolume {
            void_volume: void_count as f64 * v3,
            wall_volume: 4.0 / 3.0 * std::f64::consts::PI * r_wall.powi(3),
            wall_voxel_volume: wall_count as f64 * v3,
            free_centre_volume: free_count as f64 * v3,
            reached_centre_volume: reached_count as f64 * v3,
            voxel: v,
            grid: [n, n, n],
        },
        slice,
    ))
}

/// Number of k in [0, 2m] with q + (k − m)² ≤ wall2.
fn column_wall_count(q: i64, wall2: f64, m: i64) -> u64 {
    (-m..=m)
        .filter(|dk| ((q + dk * dk) as f64) <= wall2)
        .count() as u64
}

struct Geometry {
    n: usize,
    m: i64,
    wall2: f64,
    kmax: u32,
    inf: u32,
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

/// Runs the x, y, z passes on `g` (0 at reached probe centres, `inf` elsewhere) and counts the
/// voxels with squared distance ≤ kmax inside the wall. Returns also the z = 0 slice if asked.
fn edt_count<T: Cell>(g: &mut [T], geo: &Geometry, want_slice: bool) -> (u64, Option<Vec<u8>>) {
    let (n, m, inf) = (geo.n, geo.m, geo.inf);
    let nn = n * n;
    // x pass: distance along the row to the nearest 0 (binary input), two sweeps.
    g.par_chunks_mut(n).for_each(|row| {
        let mut d = vec![u32::MAX; n];
        let mut last: Option<usize> = None;
        for i in 0..n {
            if row[i].to_u32() == 0 {
                last = Some(i);
            }
            if let Some(l) = last {
                d[i] = (i - l) as u32;
            }
        }
        last = None;
        for i in (0..n).rev() {
            if row[i].to_u32() == 0 {
                last = Some(i);
            }
            if let Some(l) = last {
                d[i] = d[i].min((l - i) as u32);
            }
        }
        for i in 0..n {
            let dd = (d[i] as u64).pow(2).min(inf as u64);
            row[i] = T::from_u32(dd as u32);
        }
    });
    // y pass: per slab, columns along y.
    g.par_chunks_mut(nn).for_each(|slab| {
        let mut f = vec![0u32; n];
        let mut o = vec![0u32; n];
        let (mut v, mut z) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for i in 0..n {
            let mut any = false;
            for j in 0..n {
                f[j] = slab[j * n + i].to_u32();
                any |= f[j] < inf;
            }
            if !any {
                continue;
            }
            fh_1d(&f, &mut o, inf, &mut v, &mut z);
            for j in 0..n {
                slab[j * n + i] = T::from_u32(o[j]);
            }
        }
    });
    // z pass: per y row, gather the xz plane, transform columns along z, count (no write back).
    let g: &[T] = g;
    let results: Vec<(u64, Vec<u8>)> = (0..n)
        .into_par_iter()
        .map(|j| {
            let dj = j as i64 - m;
            let mut plane = vec![0u32; nn];
            for k in 0..n {
                let src = &g[k * nn + j * n..k * nn + (j + 1) * n];
                for i in 0..n {
                    plane[k * n + i] = src[i].to_u32();
                }
            }
            let mut f = vec![0u32; n];
            let mut o = vec![0u32; n];
            let (mut v, mut z) = (Vec::with_capacity(n), Vec::with_capacity(n));
            let mut count = 0u64;
            let mut srow = if want_slice {
                vec![CELL_OUTSIDE; n]
            } else {
                Vec::new()
            };
            for i in 0..n {
                let di = i as i64 - m;
                let q = di * di + dj * dj;
                if q as f64 > geo.wall2 {
                    continue;
                }
                let mut any = false;
                for k in 0..n {
                    f[k] = plane[k * n + i];
                    any |= f[k] < inf;
                }
                if want_slice {
                    srow[i] = CELL_OTHER;
                }
                if !any {
                    continue;
                }
                fh_1d(&f, &mut o, inf, &mut v, &mut z);
                for (k, &ok) in o.iter().enumerate() {
                    let dk = k as i64 - m;
                    if ok <= geo.kmax && ((q + dk * dk) as f64) <= geo.wall2 {
                        count += 1;
                    }
                }
                if want_slice && o[m as usize] <= geo.kmax {
                    srow[i] = CELL_VOID;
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
    use super::*;
    use std::f64::consts::PI;

    const H: f64 = 0.9;

    struct SplitMix(u64);
    impl SplitMix {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64
        }
        fn in_ball(&mut self, r: f64) -> Vec3 {
            loop {
                let p = Vec3::new(self.next(), self.next(), self.next()) * 2.0 - Vec3::ONE;
                if p.length_squared() <= 1.0 {
                    return p * r;
                }
            }
        }
    }

    /// Fibonacci sphere of radius r with about the given nearest-neighbour spacing.
    fn fibonacci_shell(r: f64, spacing: f64) -> Vec<Vec3> {
        let count = (4.0 * PI * r * r / (3f64.sqrt() / 2.0 * spacing * spacing)).ceil() as usize;
        let golden = PI * (3.0 - 5f64.sqrt());
        (0..count)
            .map(|k| {
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / count as f64;
                let rho = (1.0 - z * z).sqrt();
                let phi = golden * k as f64;
                Vec3::new(rho * phi.cos(), rho * phi.sin(), z) * r
            })
            .collect()
    }

    /// A random clump: random beads in a ball (with a dense core) — pores the probe partly enters.
    fn clump(seed: u64) -> Vec<Vec3> {
        let mut rng = SplitMix(seed);
        let mut x: Vec<Vec3> = (0..1500).map(|_| rng.in_ball(5.0)).collect();
        x.extend(fibonacci_shell(3.0, 0.8));
        x
    }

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

    #[test]
    fn no_beads_is_whole_voxelized_wall() {
        let opts = VoidOptions::for_thickness(H);
        let r = void_volume(&[], 6.0, &opts).unwrap();
        println!(
            "no beads: {r:?}; void/voxelized wall - 1 = {:+.5}",
            r.void_volume / r.wall_voxel_volume - 1.0
        );
        assert!(r.void_volume <= r.wall_voxel_volume);
        assert!(r.void_volume / r.wall_voxel_volume > 0.995);
        assert!((r.wall_voxel_volume / r.wall_volume - 1.0).abs() < 0.01);
        assert_eq!(r.grid[0] % 2, 1);
    }

    #[test]
    fn concentric_sphere_of_beads() {
        // Dense Fibonacci shell of radius r_s = 8 (spacing 0.6 < h: neighbouring beads overlap,
        // the probe cannot pass) plus a random interior, wall R = 12. Expected void: the shell
        // between r_s + h/2 and R, plus what the probe reaches of the dimples between beads. At
        // spacing a the envelope dips between beads by up to 0.45 + 1 − √(1.45² − a²/3)
        // (0.04 at a = 0.6, 0.07 at a = 0.8); measured at voxels h/8–h/16 (where discretisation
        // is ≲ 0.3 %) the dimples add ≈ +1.5 % at a = 0.8, less at 0.6. Voxel h/4 adds ±0.4 %
        // (see `one_big_bead_is_exact`). Hence |rel| < 2 % and rel > −0.5 %.
        let (rs, rw) = (8.0, 12.0);
        let mut x = fibonacci_shell(rs, 0.6);
        let mut rng = SplitMix(3);
        x.extend((0..2000).map(|_| rng.in_ball(rs - 1.0)));
        let opts = VoidOptions::for_thickness(H);
        let r = void_volume(&x, rw, &opts).unwrap();
        let expected = 4.0 * PI / 3.0 * (rw.powi(3) - (rs + H / 2.0).powi(3));
        let rel = r.void_volume / expected - 1.0;
        println!(
            "concentric: void {:.2}, expected {:.2}, rel {:+.4}, wall voxelized/exact {:.5}",
            r.void_volume,
            expected,
            rel,
            r.wall_voxel_volume / r.wall_volume
        );
        assert!(rel.abs() < 0.02);
        assert!(rel > -0.005);
    }

    #[test]
    fn one_big_bead_is_exact() {
        // A single bead of radius 8.45 off-centre by 0.37: no dimples, the void is exactly the
        // wall ball minus the ball of radius 8.45 (it lies inside the wall), up to discretisation.
        let opts = VoidOptions {
            bead_radius: 8.45,
            ..VoidOptions::for_thickness(H)
        };
        let rw: f64 = 12.0;
        let r = void_volume(&[Vec3::new(0.1, 0.2, 0.3)], rw, &opts).unwrap();
        let expected = 4.0 * PI / 3.0 * (rw.powi(3) - 8.45f64.powi(3));
        let rel = r.void_volume / expected - 1.0;
        println!(
            "one big bead: void {:.2}, expected {:.2}, rel {:+.5}",
            r.void_volume, expected, rel
        );
        assert!(rel.abs() < 0.005);
    }

    #[test]
    fn voxel_convergence() {
        let x = clump(11);
        let rw = 8.0;
        let coarse = VoidOptions::for_thickness(H);
        let fine = VoidOptions {
            voxel: H / 8.0,
            ..coarse
        };
        let a = void_volume(&x, rw, &coarse).unwrap();
        let b = void_volume(&x, rw, &fine).unwrap();
        let rel = a.void_volume / b.void_volume - 1.0;
        println!(
            "convergence: voxel {} -> {:.3}, voxel {} -> {:.3}, rel {:+.5}; wall {:.3} / {:.3} / exact {:.3}",
            a.voxel, a.void_volume, b.voxel, b.void_volume, rel,
            a.wall_voxel_volume, b.wall_voxel_volume, a.wall_volume
        );
        assert!(rel.abs() < 0.01);
        assert!(a.void_volume > 0.0 && a.void_volume < a.wall_voxel_volume);
    }

    #[test]
    fn rotation_invariance() {
        let x = clump(5);
        let rw = 8.0;
        let opts = VoidOptions::for_thickness(H);
        let mut rng = SplitMix(99);
        let axis = (rng.in_ball(1.0) + Vec3::new(0.1, 0.2, 0.3)).normalize();
        let rot = glam::DQuat::from_axis_angle(axis, 1.0 + rng.next() * 4.0);
        let y: Vec<Vec3> = x.iter().map(|&p| rot * p).collect();
        let a = void_volume(&x, rw, &opts).unwrap();
        let b = void_volume(&y, rw, &opts).unwrap();
        let rel = b.void_volume / a.void_volume - 1.0;
        println!(
            "rotation: {:.3} vs {:.3}, rel {:+.5}",
            a.void_volume, b.void_volume, rel
        );
        assert!(rel.abs() < 0.01);
    }

    /// Closed shell of radius 6 with a polar cap of angular radius `hole` removed at +z.
    fn shell_with_hole(hole_radius: f64) -> Vec<Vec3> {
        let rs = 6.0;
        fibonacci_shell(rs, 0.7)
            .into_iter()
            .filter(|p| {
                // Chord distance from the pole, for points in the upper hemisphere.
                !(p.z > 0.0 && Vec3::new(p.x, p.y, p.z - rs).length() < hole_radius)
            })
            .collect()
    }

    #[test]
    fn shell_with_hole_lets_probe_in_only_if_big() {
        let rw = 9.0;
        let opts = VoidOptions::for_thickness(H);
        let closed = void_volume(&shell_with_hole(0.0), rw, &opts).unwrap();
        // The hole's opening is the removed radius minus the bead radius; the probe centre
        // needs an opening of r_p + h/2 = 1.45 to pass.
        let big = void_cross_section(&shell_with_hole(3.0), rw, &opts).unwrap();
        let small = void_cross_section(&shell_with_hole(1.0), rw, &opts).unwrap();
        let inner = 4.0 * PI / 3.0 * (6.0 - H / 2.0 - 1e-9_f64).powi(3);
        let outer = 4.0 * PI / 3.0 * (rw.powi(3) - (6.0 + H / 2.0).powi(3));
        println!(
            "hole: closed {:.2} (outer shell {:.2}), big hole {:.2}, small hole {:.2}, inner {:.2}",
            closed.void_volume, outer, big.volume.void_volume, small.volume.void_volume, inner
        );
        assert!((closed.void_volume / outer - 1.0).abs() < 0.02);
        assert!(big.volume.void_volume - closed.void_volume > 0.9 * inner);
        assert!((small.volume.void_volume - closed.void_volume).abs() < 0.02 * inner);
        // The centre cell of the z = 0 section: void with the big hole, "other" without.
        let c = big.width / 2;
        assert_eq!(big.cells[c * big.width + c], CELL_VOID);
        assert_eq!(small.cells[c * small.width + c], CELL_OTHER);
        // Bead cells exist on the shell's equator; corners are outside.
        assert!(small.cells.contains(&CELL_BEAD));
        assert_eq!(small.cells[0], CELL_OUTSIDE);
        assert_eq!(small.origin, -((small.width / 2) as f64) * small.voxel);
    }

    #[test]
    fn independent_of_thread_count() {
        let x = clump(2);
        let opts = VoidOptions::for_thickness(H);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| void_volume(&x, 8.0, &opts).unwrap())
        };
        let a = run(1);
        assert_eq!(a, run(2));
        assert_eq!(a, run(3));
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
        };
        let b = void_volume(&y, 8.0 * s, &scaled).unwrap();
        assert!((a.void_volume - b.void_volume / s.powi(3)).abs() < 1e-6 * a.void_volume);
        // Now a genuinely u16 run: probe 4 voxels → 16 voxels.
        let big = VoidOptions {
            probe_radius: 16.0 * 0.25,
            voxel: 0.25,
            bead_radius: 0.45,
        };
        let r = void_volume(&[], 8.0, &big).unwrap();
        assert!(r.void_volume <= r.wall_voxel_volume);
        assert!(r.void_volume / r.wall_voxel_volume > 0.99);
        let r1 = void_volume(&x, 8.0, &big).unwrap();
        assert!(r1.void_volume < r.void_volume);
    }

    #[test]
    fn invalid_inputs_are_errors() {
        let opts = VoidOptions::for_thickness(H);
        assert!(void_volume(&[], -1.0, &opts).is_err());
        assert!(void_volume(&[], 0.5, &opts).is_err());
        let bad = VoidOptions { voxel: 0.0, ..opts };
        assert!(void_volume(&[], 5.0, &bad).is_err());
        let bad = VoidOptions { voxel: 2.0, ..opts };
        assert!(void_volume(&[], 5.0, &bad).is_err());
        let bad = VoidOptions {
            bead_radius: f64::NAN,
            ..opts
        };
        assert!(void_volume(&[], 5.0, &bad).is_err());
        assert_eq!(
            void_volume(&[Vec3::new(f64::NAN, 0.0, 0.0)], 5.0, &opts),
            Err(VoidError::NonFiniteBead { index: 0 })
        );
        let tiny = VoidOptions {
            voxel: 0.001,
            ..opts
        };
        assert!(matches!(
            void_volume(&[], 10.0, &tiny),
            Err(VoidError::GridTooLarge { .. })
        ));
    }

    /// Paper size: 62k beads packed randomly in a ball of radius 40, wall at 44.
    /// `cargo test --release --lib analysis::void::tests::timing_paper_size -- --ignored --nocapture`
    #[test]
    #[ignore]
    fn timing_paper_size() {
        let mut rng = SplitMix(1);
        let x: Vec<Vec3> = (0..62_000).map(|_| rng.in_ball(40.0)).collect();
        let opts = VoidOptions::for_thickness(H);
        let t = std::time::Instant::now();
        let r = void_volume(&x, 44.0, &opts).unwrap();
        let dt = t.elapsed();
        println!(
            "paper size: {:?} in {:.3} s on {} threads; shell estimate {:.0}",
            r,
            dt.as_secs_f64(),
            rayon::current_num_threads(),
            4.0 * PI / 3.0 * (44f64.powi(3) - 40.45f64.powi(3))
        );
    }
}
