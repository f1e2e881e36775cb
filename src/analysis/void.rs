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
//!    voxel centre at the origin, centres at (i − m)·voxel, covering the cube [−R, R]³. Only a box
//!    of it around the beads is allocated: the bounding box of the beads near the wall's inside,
//!    widened by r_p + h/2 + 2 voxels (the box I, which holds every blocked voxel) and then by
//!    2D + 1 voxels (D = ⌊r_p/voxel + 1/4⌋, the dilation's reach), clipped to the cube. Outside I
//!    the beads block nothing and every free voxel is reached (see `compute` for the argument);
//!    outside I widened by D the void is that of the empty wall, counted column by column. The
//!    counts are exactly those of the whole cube (tested on six configurations, and the same
//!    `density.csv` on two runs).
//! 2. A voxel centre c is a *free probe centre* if |c| ≤ R − r_p and |c − x_b| ≥ r_p + h/2 for
//!    every bead b (marked bead by bead, touching only the voxels near each bead).
//! 3. Reachable probe centres: 6-connected flood fill over free voxels, seeded at the free voxels
//!    of the outer shell R − r_p − √3·voxel < |c| ≤ R − r_p whose radial segment out to
//!    |c| = R − r_p no bead cuts (`false_seeds`; and, in the box, at the free voxels outside I),
//!    as connected components of the free runs along x (see `run_fill`). Two free
//!    neighbours are joined only if the segment between them is free too (`cut_edges`): every
//!    path of the fill is then a path of the continuous probe. Necks and slits of the probe
//!    space thinner than a voxel, which no voxel centre may lie in, are passed by a local test
//!    on a finer grid (`open_necks`).
//! 4. A voxel is *void* if its centre is within r_p + [`DILATION_SLACK`]·voxel (a first-order
//!    discretisation correction, 1/4 voxel, see there) of a reached voxel centre and |c| ≤ R. This
//!    is evaluated with an exact, separable squared Euclidean distance transform in voxel units,
//!    saturated just above kmax = ⌊(r_p/voxel + 1/4)²⌋ so that one byte per voxel suffices at
//!    default settings: with one byte, min-plus filters with the kernel t², |t| ≤ D, along x, y
//!    and z (exact under the saturation, vectorisable; each pass only where the next one, or
//!    the count inside the wall, reads it); with wider types, 1D distance along x and
//!    Felzenszwalb–Huttenlocher lower envelopes along y and z (the two agree, tested).
//!    Two exact additions (docs/density.md, "Why the small sheet converges
//!    slowly"): (4b, always) a voxel centre c with R − 2r_p ≤ |c| ≤ R is void if the probe that
//!    touches the wall at (R − r_p)·ĉ is free (no bead within r_p + h/2 of it): every free
//!    wall-touching position is a start of the probe, and the dilation of the voxel centres
//!    alone left a shell just inside the wall (≈ 0.3 % of an empty wall at h/4) uncovered;
//!    (3b, with [`VoidOptions::corners`], the default) the probe centres that touch three
//!    beads at once — the corners of the probe space, above every lattice triangle of the sheet
//!    and where layers meet — computed exactly, kept when free and joined by a free segment to
//!    a reached voxel centre near them, and their probe balls painted into the void.
//! 5. ΔV_void = (number of void voxels)·voxel³. The result is a deterministic integer count,
//!    independent of the number of rayon threads.
//!
//! The discretisation error is of the order of the surface area times a fraction of a voxel; the
//! voxelized wall volume ([`VoidVolume::wall_voxel_volume`], voxel centres with |c| ≤ R) next to
//! the exact 4πR³/3 shows its size. With no beads the void is the voxelized wall volume exactly
//! (step 4b).
//!
//! # Cost
//! O(N·(r_p + h/2)³/voxel³ + B·D + n²) time, B the voxels of the box, n² the wall cube's
//! columns; memory one byte per voxel of the box when (r_p/voxel + 1/4)² < 254 (default: 22.04),
//! otherwise two or four bytes per voxel, plus 4n² bytes for the columns. Every step runs in
//! parallel but the union–find over the free runs of the flood fill. With
//! `CRUMPLE_LOG=crumple::analysis::void=debug` each call logs its box and the seconds of its
//! phases. Figures: docs/performance.md, "D2 analysis cost". The corners (3b) add
//! O(N_exposed·n_nb²) for the triples (n_nb the beads within 2(r_p + h/2) whose circle with the
//! bead no single bead covers, a few in a sheet) and one painted probe ball per corner:
//! 0.2–0.35 s of a paper-size snapshot's D2 below D1 = 0.3, little above (247 172 corners on the
//! flat sheet; docs/performance.md). The byte grid is kept from call to
//! call (the largest so far, until the process ends: 2.3 × 10⁸ bytes for a flat paper-size
//! sheet), so that a run's snapshots do not each fault in and zero a fresh one.
//!
//! # Errors
//! [`void_volume`] and [`void_cross_section`] return [`VoidError`] for non-positive or non-finite
//! sizes, `voxel > probe_radius`, `r_wall ≤ probe_radius`, non-finite bead positions, or a grid
//! of more than [`MAX_VOXELS`] voxels and columns.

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

/// Largest grid accepted: voxels of the allocated box plus columns of the wall cube.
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
    /// Add the exact probe centres touching three beads (step 3b; on by default, `crumple
    /// analyze --no-corners` leaves them out): the void converges faster with the voxel, at a
    /// cost of ≈ 0.2–0.35 s per 62k-bead snapshot below D1 = 0.3 (docs/density.md). Absent in a
    /// stored record (written before the corners existed) it reads as false.
    #[serde(default)]
    pub corners: bool,
}

impl VoidOptions {
    /// Defaults for sheet thickness (bead diameter) `h`: r_p = 1, voxel = h/4, bead radius h/2,
    /// with the corners.
    pub fn for_thickness(h: f64) -> Self {
        Self {
            probe_radius: 1.0,
            voxel: h / 4.0,
            bead_radius: h / 2.0,
            corners: true,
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
    /// Size of the wall cube's grid (voxels along x, y, z; odd, a voxel centre at the origin).
    pub grid: [usize; 3],
    /// Size of the box of that grid actually allocated around the beads (see [`void_volume`]).
    pub box_grid: [usize; 3],
    /// Reached probe centres touching three beads (step 3b), whose probe balls were added.
    #[serde(default)]
    pub corners: u64,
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
        "void grid of {voxels} voxels and columns (wall cube {n}³) exceeds the limit of {MAX_VOXELS}; use a larger voxel"
    )]
    GridTooLarge { n: u64, voxels: u64 },
}

/// Computes ΔV_void of beads `x` inside the wall of radius `r_wall` (see the module doc).
pub fn void_volume(x: &[Vec3], r_wall: f64, opts: &VoidOptions) -> Result<VoidVolume, VoidError> {
    Ok(compute(x, r_wall, opts, false, false)?.0)
}

/// As [`void_volume`], and also returns the z = 0 cross-section of void / bead / other cells.
pub fn void_cross_section(
    x: &[Vec3],
    r_wall: f64,
    opts: &VoidOptions,
) -> Result<CrossSection, VoidError> {
    let (volume, slice) = compute(x, r_wall, opts, true, false)?;
    let n = volume.grid[0];
    let m = (n / 2) as i64;
    let v = opts.voxel;
    let mut cells = slice.expect("slice requested");
    // Mark bead cells (pixel centre strictly inside a bead) at z = 0.
    let rb = opts.bead_radius;
    let whole = Span { lo: -m, hi: m };
    for p in x {
        ball_rows(*p, 0.0, rb, v, [whole, whole], &mut |dj, ilo, ihi| {
            let row = (dj + m) as usize * n;
            for cell in &mut cells[row + (ilo + m) as usize..=row + (ihi + m) as usize] {
                if *cell != CELL_OUTSIDE {
                    *cell = CELL_BEAD;
                }
            }
            false
        });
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

/// An inclusive range [lo, hi] of voxel offsets (voxel centre d·voxel) along one axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Span {
    lo: i64,
    hi: i64,
}

impl Span {
    fn len(self) -> usize {
        (self.hi - self.lo + 1) as usize
    }
    fn contains(self, d: i64) -> bool {
        self.lo <= d && d <= self.hi
    }
    /// Widened by `by` on each side, clipped to [−m, m].
    fn grow(self, by: i64, m: i64) -> Span {
        Span {
            lo: (self.lo - by).max(-m),
            hi: (self.hi + by).min(m),
        }
    }
    /// Number of offsets of [−h, h] (h ≥ 0) inside the span.
    fn overlap(self, h: i64) -> u64 {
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
fn segment_near(c: Vec3, e: Vec3, p: Vec3, r2: f64) -> bool {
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
fn fast_floor(t: f64) -> i64 {
    let i = t as i64;
    i - i64::from(t < i as f64)
}

/// ⌈t⌉ for |t| < 2⁶³ (see [`fast_floor`]).
fn fast_ceil(t: f64) -> i64 {
    let i = t as i64;
    i + i64::from(t > i as f64)
}

/// Offsets [lo, hi] (clamped to `span`) of voxel centres d·v within (c − s, c + s), possibly one
/// too wide on each side (callers check exactly).
fn offset_range(c: f64, s: f64, v: f64, span: Span) -> (i64, i64) {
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
trait RowSink {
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
struct Zeroes<'a> {
    buf: &'a mut [u8],
    row: usize,
    x0: i64,
    y0: i64,
    at_most: u8,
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
fn ball_rows(p: Vec3, z: f64, rb: f64, v: f64, spans: [Span; 2], sink: &mut impl RowSink) -> bool {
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

/// The cells of the plane at offset `k` (along `axes[2]`) inside a corner's probe ball, row by
/// row along `axes[0]`, for the rows `axes[1]` in `spans[1]`: `row(j, ilo, ihi)` with the cells
/// whose centres lie within r of p, as |dx|/v ≤ √(r² − (dy² + dz²))/v (d = c − p) rounds. The
/// expression is symmetric in the two plane axes, so the window and the Felzenszwalb paths,
/// which cut the ball along different axes, paint the same cells. One square root, no division
/// and no branch on the row's ends: the corner balls are the most numerous balls of the void.
fn corner_rows(
    p: Vec3,
    axes: [usize; 3],
    k: i64,
    r: f64,
    v: f64,
    spans: [Span; 2],
    sink: &mut impl RowSink,
) {
    let inv = 1.0 / v;
    let dz = k as f64 * v - p[axes[2]];
    let dz2 = dz * dz;
    let rem_z = r * r - dz2;
    if rem_z <= 0.0 {
        return;
    }
    let (px, py) = (p[axes[0]], p[axes[1]]);
    let wz = rem_z.sqrt() * inv;
    let jlo = (fast_floor(py * inv - wz) - 1).max(spans[1].lo);
    let jhi = (fast_ceil(py * inv + wz) + 1).min(spans[1].hi);
    // Every row's cells lie in the plane's widest range (the same rounding of a larger width).
    let plo = fast_ceil(px * inv - wz).max(spans[0].lo);
    let phi = fast_floor(px * inv + wz).min(spans[0].hi);
    if plo > phi {
        return;
    }
    for j in jlo..=jhi {
        if sink.done(j, plo, phi) {
            continue;
        }
        let dy = j as f64 * v - py;
        let rem = r * r - (dy * dy + dz2);
        if rem <= 0.0 {
            continue;
        }
        let w = rem.sqrt() * inv;
        let ilo = fast_ceil(px * inv - w).max(spans[0].lo);
        let ihi = fast_floor(px * inv + w).min(spans[0].hi);
        if ilo <= ihi {
            sink.paint(j, ilo, ihi);
        }
    }
}

/// Largest k ≥ 0 with q + k² ≤ r2 (compared as f64, like every radius test here), or −1 if
/// q > r2: the half-height of the column at squared in-plane offset q of the discrete ball r2.
fn half_height(q: i64, r2: f64) -> i64 {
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
/// sub-box `core` where the void is read off the distance transform (see [`compute`]).
struct Region {
    boxed: [Span; 3],
    core: [Span; 3],
    dims: [usize; 3],
}

/// The whole pipeline; returns the volumes and, if asked, the z = 0 slice (outside / void /
/// other, beads not yet marked).
///
/// Only a box around the beads is allocated. Let I be the box of offsets (inclusive) that holds
/// every voxel centre within `probe_radius + bead_radius` of a bead (those near the wall only),
/// widened by one voxel, and D the largest integer with D² ≤ kmax (the dilation's reach in
/// voxels). The grid is the box B = I widened by 2D + 1 (clipped to the wall cube); the void is
/// read off the distance transform in the core C = I widened by D, and counted per column
/// outside C. This gives exactly the counts of the whole-cube grid (`full`, kept for the tests),
/// because:
///
/// * No bead blocks a voxel outside I, so there the free voxels are those of the discrete ball
///   E = {|c| ≤ R − r_p}. Each of them is reached: it lies beyond I along some axis a, and the
///   voxels from it outwards along a (away from I) are all in E (a column of E is an interval)
///   and outside I, hence free, up to the column's last voxel d, whose neighbour is outside E, so
///   |d| > R − r_p − voxel: a seed of the outer shell. So the flood fill in B, seeded with the
///   shell and with every free voxel of B outside I, reaches in B exactly what the full grid's
///   does (a path from a seed into I enters I from a free voxel of B \ I, which is seeded).
/// * For q in C every voxel within the reach D of q lies in B, so the transform in B is exact
///   there. A voxel q outside C lies farther than r_p + h/2 + 1 voxel from every bead: if
///   |q| ≤ R − r_p it is a free centre of E, else the wall-touching probe (R − r_p)·q̂, within
///   r_p of q, is free (step 4b). So every voxel of the wall outside C is void, counted per
///   column.
/// * Free and reached voxels outside B are all of E there, counted per column too.
fn compute(
    x: &[Vec3],
    r_wall: f64,
    opts: &VoidOptions,
    want_slice: bool,
    full: bool,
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
    let clock = std::time::Instant::now();
    let m_f = (r_wall / v - 0.5).ceil().max(0.0);
    let n_u64 = 2 * (m_f as u64) + 1;
    if m_f > 1e7 {
        return Err(VoidError::GridTooLarge {
            n: n_u64,
            voxels: n_u64.saturating_mul(n_u64).saturating_mul(n_u64),
        });
    }
    let m = m_f as i64;
    let n = n_u64 as usize;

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
    let kmax = ((opts.probe_radius / v + DILATION_SLACK).powi(2) * (1.0 + 1e-12)).floor() as u64;
    let reach = half_height(0, kmax as f64);

    // --- The region: the beads' box I, the core C and the allocated box B. ---
    let touches = |p: &Vec3| p.length_squared() < (r_probe + rb + v).powi(2);
    let whole = Span { lo: -m, hi: m };
    let inner: [Span; 3] = if full {
        [whole; 3]
    } else {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in x.iter().filter(|p| touches(p)) {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        std::array::from_fn(|a| {
            if lo[a] > hi[a] {
                // No bead near the wall's inside: any box will do.
                Span { lo: 0, hi: 0 }
            } else {
                Span {
                    lo: (((lo[a] - rb) / v).floor() as i64 - 1).clamp(-m, m),
                    hi: (((hi[a] + rb) / v).ceil() as i64 + 1).clamp(-m, m),
                }
            }
        })
    };
    let region = {
        let boxed = inner.map(|s| s.grow(2 * reach + 1, m));
        Region {
            boxed,
            core: inner.map(|s| s.grow(reach, m)),
            dims: boxed.map(Span::len),
        }
    };
    let [nx, ny, nz] = region.dims;
    let box_voxels = (nx as u64) * (ny as u64) * (nz as u64);
    let voxels = box_voxels + n_u64 * n_u64;
    if voxels > MAX_VOXELS {
        return Err(VoidError::GridTooLarge { n: n_u64, voxels });
    }
    let nxy = nx * ny;
    let [bxs, bys, bzs] = region.boxed;
    const _: () = assert!(BLOCKED == 0); // beads are marked by `clear_run`

    // --- Step 2: free probe centres. Beads binned by the z slabs they touch. ---
    let near: Vec<Vec3> = x.iter().copied().filter(|p| touches(p)).collect();
    let bins = Bins::new(&near, 2, bzs, rb, v);
    let mut state = grid_buffer(nx * ny * nz);
    state
        .par_chunks_mut(nxy)
        .enumerate()
        .for_each(|(kb, slab)| {
            let dk = bzs.lo + kb as i64;
            // Every byte is written: the buffer may hold the last call's grid.
            for (jb, row) in slab.chunks_mut(nx).enumerate() {
                let dj = bys.lo + jb as i64;
                let h = half_height(dk * dk + dj * dj, probe2);
                let (lo, hi) = ((-h).max(bxs.lo), h.min(bxs.hi));
                if h < 0 || lo > hi {
                    row.fill(BLOCKED);
                    continue;
                }
                let (a, b) = ((lo - bxs.lo) as usize, (hi - bxs.lo) as usize);
                row[..a].fill(BLOCKED);
                row[a..=b].fill(FREE);
                row[b + 1..].fill(BLOCKED);
            }
            let zk = dk as f64 * v;
            let mut blocked = Zeroes {
                buf: slab,
                row: nx,
                x0: bxs.lo,
                y0: bys.lo,
                at_most: BLOCKED,
            };
            for &b in bins.get(dk) {
                ball_rows(near[b as usize], zk, rb, v, [bxs, bys], &mut blocked);
            }
        });
    drop(bins);
    let t_beads = clock.elapsed().as_secs_f64();
    let cut = cut_edges(x, &touches, rb, v, region.boxed, &state);
    let cut_count = cut.len();
    let shell = Shell {
        probe2,
        seed2,
        r_probe,
    };
    let false_seeds = false_seeds(x, &touches, rb, v, region.boxed, &shell, &state);
    let t_mark = clock.elapsed().as_secs_f64();

    // --- Step 3: flood fill, seeded with the outer shell and the free voxels outside I. ---
    let [ixs, iys, izs] = inner;
    // Per row, the voxels that are not seeds (when free): inside I and inside the shell's inner
    // sphere, as x indices of the box (empty: a > b).
    let keep = |row: usize| -> (usize, usize) {
        let (dj, dk) = (bys.lo + (row % ny) as i64, bzs.lo + (row / ny) as i64);
        if !(iys.contains(dj) && izs.contains(dk)) {
            return (1, 0);
        }
        let hs = half_height(dk * dk + dj * dj, seed2);
        let (lo, hi) = ((-hs).max(ixs.lo), hs.min(ixs.hi));
        if lo > hi {
            (1, 0)
        } else {
            ((lo - bxs.lo) as usize, (hi - bxs.lo) as usize)
        }
    };
    let seeds = Seeds {
        keep,
        false_seeds: &false_seeds,
    };
    let (mut reached_in_box, free_in_box) = run_fill(&mut state, nx, ny, &cut, &seeds);
    let t_runs = clock.elapsed().as_secs_f64() - t_mark;
    let (necks, neck_voxels) = open_necks(&mut state, &region, x, &touches, rb, v, r_probe, &cut);
    reached_in_box += neck_voxels;
    drop(cut);
    let t_corners = clock.elapsed().as_secs_f64();
    let corners = if opts.corners {
        let mut c = corner_centres(&near, rb, v, r_probe, region.boxed, &state);
        // Painted slab by slab: the corners of a slab are those of the few z layers around it,
        // each layer a stretch of the array read in order (not one scattered load, a cache
        // miss, per corner and slab), in (y, x) order so that consecutive corners write
        // neighbouring rows of the slab.
        let layer = |p: &Vec3| fast_floor(p.z / v);
        c.par_sort_unstable_by(|a, b| {
            (layer(a).cmp(&layer(b)))
                .then(a.y.total_cmp(&b.y))
                .then(a.x.total_cmp(&b.x))
                .then(a.z.total_cmp(&b.z))
        });
        c
    } else {
        Vec::new()
    };
    let t_corners = clock.elapsed().as_secs_f64() - t_corners;
    let t_fill = clock.elapsed().as_secs_f64() - t_mark;

    // --- Step 4: saturated squared distance transform of the reached set, counting in C. ---
    let inf = kmax + 1;
    let wall_probe = WallProbe::new(x, r_wall, opts);
    let geo = Geometry {
        region: &region,
        wall2,
        kmax: kmax as u32,
        inf: inf as u32,
        wall_probe: &wall_probe,
        corners: &corners,
        probe_radius: opts.probe_radius,
        voxel: v,
    };
    let (core_count, core_slice) = if inf <= u8::MAX as u64 {
        let counted = window_count(&mut state, &geo, reach as usize, want_slice);
        keep_grid_buffer(state);
        counted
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

    let t_edt = clock.elapsed().as_secs_f64() - t_fill - t_mark;
    // --- Per column: the wall, E outside B, and the void outside C. ---
    let [cxs, cys, czs] = region.core;
    // E's column half-heights, all columns (row dj + m, column di + m).
    let e_table: Vec<i32> = (-m..=m)
        .into_par_iter()
        .flat_map_iter(|dj| (-m..=m).map(move |di| half_height(di * di + dj * dj, probe2) as i32))
        .collect();
    let e_at = |di: i64, dj: i64| -> i64 {
        if di.abs() > m || dj.abs() > m {
            -1
        } else {
            e_table[(dj + m) as usize * n + (di + m) as usize] as i64
        }
    };
    let columns: Vec<([u64; 3], Vec<u8>)> = (-m..=m)
        .into_par_iter()
        .map(|dj| {
            let mut c = [0u64; 3]; // wall, E outside B, void outside C
            let mut srow = if want_slice {
                vec![CELL_OUTSIDE; n]
            } else {
                Vec::new()
            };
            for di in -m..=m {
                let q = di * di + dj * dj;
                let hw = half_height(q, wall2).min(m);
                if hw < 0 {
                    continue;
                }
                c[0] += (2 * hw + 1) as u64;
                let he = e_at(di, dj);
                if he >= 0 {
                    c[1] += (2 * he + 1) as u64;
                    if bxs.contains(di) && bys.contains(dj) {
                        c[1] -= bzs.overlap(he);
                    }
                }
                // Outside C the whole inside of the wall is void: a free probe centre itself
                // (reached from the wall outside I) or within r_p of a free wall-touching one
                // (step 4b).
                let in_core = cxs.contains(di) && cys.contains(dj);
                c[2] += (2 * hw + 1) as u64;
                if in_core {
                    c[2] -= czs.overlap(hw);
                }
                if want_slice && !(in_core && czs.contains(0)) {
                    srow[(di + m) as usize] = CELL_VOID;
                }
            }
            (c, srow)
        })
        .collect();
    let [wall_count, free_out, void_out] = columns.iter().fold([0u64; 3], |acc, (c, _)| {
        [acc[0] + c[0], acc[1] + c[1], acc[2] + c[2]]
    });
    let slice = want_slice.then(|| {
        let mut s: Vec<u8> = columns.into_iter().flat_map(|c| c.1).collect();
        if let Some(core) = core_slice {
            // The core's z = 0 cells, row by row (x fastest) over C's footprint.
            let cw = cxs.len();
            for (jc, dj) in (cys.lo..=cys.hi).enumerate() {
                let dst = (dj + m) as usize * n + (cxs.lo + m) as usize;
                s[dst..dst + cw].copy_from_slice(&core[jc * cw..(jc + 1) * cw]);
            }
        }
        s
    });
    tracing::debug!(
        "void: box {:?} of {n}³, {cut_count} cut edges, {} false seeds, {necks} necks opened ({neck_voxels} voxels), {} corners ({t_corners:.3} s), phases (s): mark {:.3} (beads {t_beads:.3}), fill {:.3} (runs {t_runs:.3}), transform {:.3}, columns {:.3}",
        region.dims,
        false_seeds.len(),
        corners.len(),
        t_mark,
        t_fill,
        t_edt,
        clock.elapsed().as_secs_f64() - t_edt - t_fill - t_mark
    );
    let v3 = v * v * v;
    Ok((
        VoidVolume {
            void_volume: (core_count + void_out) as f64 * v3,
            wall_volume: 4.0 / 3.0 * std::f64::consts::PI * r_wall.powi(3),
            wall_voxel_volume: wall_count as f64 * v3,
            free_centre_volume: (free_in_box + free_out) as f64 * v3,
            reached_centre_volume: (reached_in_box + free_out) as f64 * v3,
            corners: corners.len() as u64,
            voxel: v,
            grid: [n, n, n],
            box_grid: region.dims,
        },
        slice,
    ))
}

/// The byte grid of the last [`compute`], kept for the next: a paper-size box is 2 × 10⁸ bytes,
/// and taken afresh from the system its pages are faulted in and zeroed by the kernel on every
/// call (≈ 10⁵ page faults, a tenth of a loose snapshot's D2). Calls that overlap take their own.
static GRID: std::sync::Mutex<Vec<u8>> = std::sync::Mutex::new(Vec::new());

/// A byte buffer of `len` for the grid, of unspecified content: the kept one when it is large
/// enough, else a new one (zeroed lazily by the system: faster than writing a reused one).
fn grid_buffer(len: usize) -> Vec<u8> {
    let mut kept = std::mem::take(&mut *GRID.lock().unwrap_or_else(|e| e.into_inner()));
    if kept.capacity() < len {
        return vec![BLOCKED; len];
    }
    // Within the capacity: no reallocation; only a part beyond the last length is written here.
    kept.resize(len, BLOCKED);
    kept
}

/// Keeps `grid` for the next call unless a larger one is kept already.
fn keep_grid_buffer(grid: Vec<u8>) {
    let mut kept = GRID.lock().unwrap_or_else(|e| e.into_inner());
    if grid.capacity() > kept.capacity() {
        *kept = grid;
    }
}

/// The seed shell: voxel centres c with `seed2` < |c|²/voxel² ≤ `probe2`, `r_probe` = R − r_p.
struct Shell {
    probe2: f64,
    seed2: f64,
    r_probe: f64,
}

/// Box indices of the free voxels of the seed shell whose radial segment out to the
/// sphere |c| = R − r_p (where the probe touches the wall) passes within `rb` of a bead: they lie
/// within √3·voxel of that sphere but are not joined to it there, so they are no seeds (they may
/// still be reached through the fill). Sorted, without repeats.
///
/// Without this test a pocket of probe space within √3·voxel of the wall's probe sphere, shut off
/// from it by the sheet pressed against the wall, was seeded at one voxel and not at its half
/// (R0 = 130, D1 = 0.3: reached probe centres −44% on halving the voxel). Outside the box I of
/// [`compute`] no bead comes within `rb` of such a segment (I reaches two voxels beyond `rb` and
/// the segment is shorter than √3 voxels), so only beads near the wall need looking at.
fn false_seeds(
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

/// Fine cells per voxel edge in the local test of [`open_necks`].
const NECK_REFINE: usize = 4;
/// How far (Chebyshev, in voxels) from the reached set [`open_necks`] looks for free voxels. At
/// R0 = 130, D1 = 0.1, halving the voxel changed D2 by +9.7% with no neck test, +1.30% with a
/// reach of 2 and +0.57% with 3 (the test's cost 0.10 → 0.15 s).
const NECK_REACH: i64 = 3;

/// Joins to the reached set the unreached free components that a neck narrower than the voxel
/// joins to it in space; returns (necks opened, voxels added).
///
/// The 6-connected fill passes a neck of the probe-centre space only if voxel centres lie in it,
/// so a pocket joined to the wall through a waist thinner than about a voxel was reached at one
/// voxel and not at another (R0 = 130, D1 = 0.1: reached probe centres +3.7% on halving the
/// voxel). Such a pocket has free voxels within [`NECK_REACH`] voxels (Chebyshev) of reached
/// ones. Each of
/// them, in index order, is tested against its nearest reached voxel on a local grid
/// `NECK_REFINE` times finer (the box of the two centres widened by one voxel; free points and
/// uncut segments tested exactly against the beads and the wall); if the two are joined there,
/// the voxel's component is filled through uncut edges and the free voxels near what was added
/// become candidates in turn. Every join is a path of the continuous probe, so the reached set
/// stays inside the continuous one. The candidates are few (≈ 10³ voxels at R0 = 130, D1 = 0.1)
/// and the work list is serial, so the result does not depend on the thread count.
#[allow(clippy::too_many_arguments)]
fn open_necks(
    state: &mut [u8],
    region: &Region,
    x: &[Vec3],
    touches: &(impl Fn(&Vec3) -> bool + Sync),
    rb: f64,
    v: f64,
    r_probe: f64,
    cut: &[u64],
) -> (u64, u64) {
    let [nx, ny, nz] = region.dims;
    let nxy = nx * ny;
    let lo = region.boxed.map(|s| s.lo);
    let stride = [1, nx, nxy];
    let dims = [nx, ny, nz];
    let at = |i: usize| [i % nx, i / nx % ny, i / nxy];
    let centre = |i: usize| {
        let a = at(i);
        Vec3::new(
            (lo[0] + a[0] as i64) as f64 * v,
            (lo[1] + a[1] as i64) as f64 * v,
            (lo[2] + a[2] as i64) as f64 * v,
        )
    };
    // The voxels within NECK_REACH (Chebyshev) of voxel i, nearest first (then in index order).
    let w = NECK_REACH;
    let mut ring: Vec<[i64; 3]> = (-w..=w)
        .flat_map(|k| (-w..=w).flat_map(move |j| (-w..=w).map(move |i| [i, j, k])))
        .filter(|d| *d != [0, 0, 0])
        .collect();
    ring.sort_by_key(|d| d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    let ring_step: Vec<isize> = ring
        .iter()
        .map(|d| d[0] as isize + d[1] as isize * nx as isize + d[2] as isize * nxy as isize)
        .collect();
    // The first voxel around i (nearest first) for which `hit` holds.
    let find_around = |i: usize, hit: &mut dyn FnMut(usize) -> bool| -> Option<usize> {
        let a = at(i);
        if (0..3).all(|ax| a[ax] as i64 >= w && a[ax] as i64 + w < dims[ax] as i64) {
            ring_step
                .iter()
                .map(|&d| (i as isize + d) as usize)
                .find(|&j| hit(j))
        } else {
            ring.iter()
                .filter_map(|d| {
                    let b: [i64; 3] = std::array::from_fn(|ax| a[ax] as i64 + d[ax]);
                    (0..3)
                        .all(|ax| b[ax] >= 0 && b[ax] < dims[ax] as i64)
                        .then(|| (b[2] as usize * ny + b[1] as usize) * nx + b[0] as usize)
                })
                .find(|&j| hit(j))
        }
    };
    // Beads near the wall's inside, in cells of edge rb.
    let cell_of = |p: Vec3| [p.x, p.y, p.z].map(|c| (c / rb).floor() as i64);
    let mut cells: std::collections::HashMap<[i64; 3], Vec<Vec3>> = Default::default();
    for p in x.iter().filter(|p| touches(p)) {
        cells.entry(cell_of(*p)).or_default().push(*p);
    }
    let (rb2, probe2) = (rb * rb, r_probe * r_probe);
    // Are the free points a and b joined in the box of the two widened by a voxel?
    let joined = |a: Vec3, b: Vec3| -> bool {
        let f = v / NECK_REFINE as f64;
        let origin = a.min(b) - Vec3::splat(v);
        let span = (b - a).abs() + Vec3::splat(2.0 * v);
        let n = [span.x, span.y, span.z].map(|s| (s / f).round() as usize + 1);
        let (c0, c1) = (
            cell_of(origin - Vec3::splat(rb)),
            cell_of(origin + span + Vec3::splat(rb)),
        );
        let mut near = Vec::new();
        for k in c0[2]..=c1[2] {
            for j in c0[1]..=c1[1] {
                for i in c0[0]..=c1[0] {
                    if let Some(list) = cells.get(&[i, j, k]) {
                        near.extend_from_slice(list);
                    }
                }
            }
        }
        let fine_at = |i: usize| [i % n[0], i / n[0] % n[1], i / (n[0] * n[1])];
        let point = |i: usize| {
            let a = fine_at(i);
            origin + Vec3::new(a[0] as f64, a[1] as f64, a[2] as f64) * f
        };
        let free = |c: Vec3| {
            c.length_squared() <= probe2 && near.iter().all(|&p| (c - p).length_squared() >= rb2)
        };
        let segment_free = |c: Vec3, d: Vec3| near.iter().all(|&p| !segment_near(c, d - c, p, rb2));
        let index = |p: Vec3| {
            let o = ((p - origin) / f).round();
            (o.z as usize * n[1] + o.y as usize) * n[0] + o.x as usize
        };
        let (start, goal) = (index(a), index(b));
        let fine_stride = [1, n[0], n[0] * n[1]];
        // 0 not yet seen, 1 blocked, 2 reached.
        let mut mark = vec![0u8; n[0] * n[1] * n[2]];
        mark[start] = 2;
        let mut queue = vec![start];
        while let Some(i) = queue.pop() {
            let (ci, ai) = (point(i), fine_at(i));
            for ax in 0..3 {
                let down = (ai[ax] > 0).then(|| i - fine_stride[ax]);
                let up = (ai[ax] + 1 < n[ax]).then(|| i + fine_stride[ax]);
                for j in [down, up].into_iter().flatten() {
                    if mark[j] != 0 {
                        continue;
                    }
                    let cj = point(j);
                    if !free(cj) {
                        mark[j] = 1;
                    } else if segment_free(ci, cj) {
                        if j == goal {
                            return true;
                        }
                        mark[j] = 2;
                        queue.push(j);
                    }
                }
            }
        }
        false
    };
    let is_cut = |i: usize, ax: usize| cut.binary_search(&(3 * i as u64 + ax as u64)).is_ok();
    // Initial candidates: free voxels with a reached one within NECK_REACH voxels.
    let state_ro: &[u8] = state;
    let mut work: std::collections::VecDeque<usize> = (0..nz)
        .into_par_iter()
        .flat_map_iter(|k| {
            memchr::memchr_iter(FREE, &state_ro[k * nxy..(k + 1) * nxy])
                .map(|i| k * nxy + i)
                .filter(|&i| find_around(i, &mut |j| state_ro[j] == REACHED).is_some())
                .collect::<Vec<_>>()
        })
        .collect();
    let mut tested = std::collections::HashSet::new();
    let (mut necks, mut added) = (0u64, 0u64);
    while let Some(u) = work.pop_front() {
        if state[u] != FREE {
            continue;
        }
        let Some(r) = find_around(u, &mut |j| state[j] == REACHED) else {
            continue;
        };
        if !tested.insert((u, r)) || !joined(centre(u), centre(r)) {
            continue;
        }
        necks += 1;
        // Fill u's component through uncut edges; the free voxels near its surface (voxels with
        // a blocked neighbour) become candidates.
        state[u] = REACHED;
        let mut queue = vec![u];
        let mut surface = Vec::new();
        while let Some(i) = queue.pop() {
            added += 1;
            let ai = at(i);
            if (0..3).any(|ax| {
                (ai[ax] > 0 && state[i - stride[ax]] == BLOCKED)
                    || (ai[ax] + 1 < dims[ax] && state[i + stride[ax]] == BLOCKED)
            }) {
                surface.push(i);
            }
            for ax in 0..3 {
                if ai[ax] > 0 && state[i - stride[ax]] == FREE && !is_cut(i - stride[ax], ax) {
                    state[i - stride[ax]] = REACHED;
                    queue.push(i - stride[ax]);
                }
                if ai[ax] + 1 < dims[ax] && state[i + stride[ax]] == FREE && !is_cut(i, ax) {
                    state[i + stride[ax]] = REACHED;
                    queue.push(i + stride[ax]);
                }
            }
        }
        for i in surface {
            find_around(i, &mut |j| {
                if state[j] == FREE {
                    work.push_back(j);
                }
                false
            });
        }
    }
    (necks, added)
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
fn cut_edges(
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

/// The first index ≥ `i` of `row` that is not [`BLOCKED`] (zero), or `row.len()`: eight bytes
/// at a time, since most of a row's blocked voxels come in long stretches (beyond the wall,
/// inside the beads).
fn next_open(row: &[u8], mut i: usize) -> usize {
    const _: () = assert!(BLOCKED == 0);
    while let Some(w) = row.get(i..i + 8) {
        let w = u64::from_le_bytes(w.try_into().expect("8 bytes"));
        if w != 0 {
            return i + (w.trailing_zeros() / 8) as usize;
        }
        i += 8;
    }
    while i < row.len() && row[i] == BLOCKED {
        i += 1;
    }
    i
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
fn run_fill<K: Fn(usize) -> (usize, usize) + Sync>(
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
struct Seeds<'a, K> {
    keep: K,
    false_seeds: &'a [usize],
}

impl<K> Seeds<'_, K> {
    /// The false seeds among the grid indices [start, end).
    fn false_in(&self, start: usize, end: usize) -> &[usize] {
        let lo = self.false_seeds.partition_point(|&f| f < start);
        let hi = self.false_seeds.partition_point(|&f| f < end);
        &self.false_seeds[lo..hi]
    }
}

struct Geometry<'a> {
    region: &'a Region,
    wall2: f64,
    kmax: u32,
    inf: u32,
    wall_probe: &'a WallProbe,
    /// Step 3b's corner centres, their probe radius and voxel.
    corners: &'a [Vec3],
    probe_radius: f64,
    voxel: f64,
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

/// Step 4b: the void the probe covers while it touches the wall, decided exactly per voxel.
/// A voxel centre c with R − 2r_p ≤ |c| ≤ R lies within r_p of the wall-touching probe centre
/// c' = (R − r_p)·ĉ; every free wall-touching centre is a start of the probe, so c is void if no
/// bead is within r_p + h/2 of c'. (The grid's dilation alone misses a shell just inside the
/// wall: the union of the probe balls at the voxel centres inside R − r_p reaches the wall only
/// at those centres' directions — ≈ 0.3 % of an empty wall at voxel h/4, the larger part of the
/// change on halving the voxel of loose sheets.)
struct WallProbe {
    /// (R − 2r_p)² in voxel units: voxels at or beyond it are tested.
    shell2: f64,
    /// R − r_p, in length units.
    r_probe: f64,
    /// r_p + h/2, squared.
    rb2: f64,
    /// Beads within r_p + h/2 of the sphere R − r_p, binned in cubic cells of edge 2(r_p + h/2)
    /// (a ball of radius r_p + h/2 meets at most two cells per axis).
    cells: CellList,
}

impl WallProbe {
    fn new(x: &[Vec3], r_wall: f64, opts: &VoidOptions) -> Self {
        let rb = opts.probe_radius + opts.bead_radius;
        let r_probe = r_wall - opts.probe_radius;
        let near: Vec<Vec3> = x
            .iter()
            .copied()
            .filter(|p| (p.length() - r_probe).abs() < rb)
            .collect();
        let shell_in = (r_wall - 2.0 * opts.probe_radius).max(0.0) / opts.voxel;
        WallProbe {
            shell2: shell_in * shell_in,
            r_probe,
            rb2: rb * rb,
            cells: CellList::new(near, 2.0 * rb),
        }
    }

    /// A wall probe that covers nothing (for tests of the transforms alone).
    #[cfg(test)]
    fn none() -> Self {
        WallProbe {
            shell2: f64::INFINITY,
            r_probe: 0.0,
            rb2: 0.0,
            cells: CellList::new(Vec::new(), 1.0),
        }
    }

    /// The largest |di| of a row at squared offset `q` (dj² + dk²) still inside the shell's
    /// inner sphere (strictly: those voxels are not tested), or −1.
    fn inner_half_width(&self, q: i64) -> i64 {
        if self.shell2.is_infinite() {
            return i64::MAX / 4;
        }
        half_height(q, self.shell2.ceil() - 1.0)
    }

    /// Whether the voxel at offsets (di, dj, dk), inside the wall, is covered by a free
    /// wall-touching probe.
    fn covers(&self, di: i64, dj: i64, dk: i64) -> bool {
        let q = (di * di + dj * dj + dk * dk) as f64;
        if q < self.shell2 || q == 0.0 {
            return false;
        }
        let c = Vec3::new(di as f64, dj as f64, dk as f64) * (self.r_probe / q.sqrt());
        !self.cells.any_within(c, self.rb2)
    }
}

/// Step 3b: the probe centres that touch three beads at once. Where three beads' exclusion
/// spheres (radius r_p + h/2) meet, the space of probe centres ends in a corner — above every
/// lattice triangle of the sheet, the probe sitting in the hollow between its three beads. The
/// grid's reached centres stop a fraction of a voxel short of such a corner, and the probe ball
/// there reaches deepest into the hollow, so the dilation alone misses a layer of every hollow:
/// the larger part of the change on halving the voxel of a crumpled small sheet (docs/density.md,
/// "Why the small sheet converges slowly"). The corners are computed exactly, for every triple
/// of `near` beads (those touching the wall's inside) closer than 2(r_p + h/2) to each other
/// pairwise (the sheet's triangles and the contacts between layers) with a reached voxel centre
/// near each; a corner inside the wall's probe sphere, farther than r_p + h/2 from every other
/// bead and joined by a free segment to a reached voxel centre of the (2·`JOIN_REACH`)³ around
/// it is a reached probe centre, and its probe ball is added to the void in step 4.
///
/// Cost (the same corners as the plain enumeration, tested against a brute force): the pairs
/// (i, j) whose circle of points at r_p + h/2 from both one bead covers are dropped before their
/// triples (five times fewer triples to try at D1 = 0.1), a corner is
/// tested only against the beads within 2(r_p + h/2) of bead i, the last blocker first, and the
/// buried beads are recognised by blocks of `EXPOSE_BLOCK`³ voxels without a reached one.
fn corner_centres(
    near: &[Vec3],
    rb: f64,
    v: f64,
    r_probe: f64,
    boxed: [Span; 3],
    state: &[u8],
) -> Vec<Vec3> {
    let rb2 = rb * rb;
    let pair2 = (2.0 * rb).powi(2);
    // The farthest a joining voxel centre lies from its corner.
    let join_len = 3f64.sqrt() * JOIN_REACH as f64 * v;
    // Every bead that can block a corner of bead i (within rb of it) or the segment joining it
    // (within rb of that) lies within 2·rb + join_len of bead i.
    let r_nb = 2.0 * rb + join_len;
    let cells = CellList::new(near.to_vec(), r_nb);
    // The corners lie exactly on three spheres: compare with a relative tolerance.
    let tight = rb2 * (1.0 - 1e-9);
    let [nx, ny, _] = boxed.map(Span::len);
    let reached_at = |d: [i64; 3]| -> bool {
        (0..3).all(|a| boxed[a].contains(d[a]))
            && state[((d[2] - boxed[2].lo) as usize * ny + (d[1] - boxed[1].lo) as usize) * nx
                + (d[0] - boxed[0].lo) as usize]
                == REACHED
    };
    // Whether a bead of `close` is within rb of c (the blocker found goes to the front: see
    // `to_front`).
    let blocked = |close: &mut [Vec3], c: Vec3| -> bool {
        to_front(close, |p| p.distance_squared(c) < tight)
    };
    // Whether one bead of `close` is within rb of every point at rb from both pi and pj (the
    // farthest point of that circle from bead p is at |w|² + ρ² + 2ρ|w⊥|, w = p − the circle's
    // centre), with a margin so that every corner computed on the circle is `blocked` by it.
    let covered2 = tight * (1.0 - 1e-9);
    let ring_covered = |close: &mut [Vec3], pi: Vec3, pj: Vec3| -> bool {
        let m = (pi + pj) * 0.5;
        let axis = pj - pi;
        let a2 = axis.length_squared();
        let rho2 = rb2 - 0.25 * a2;
        if rho2 <= 0.0 {
            return false;
        }
        to_front(close, |&p| {
            let w = p - m;
            let w2 = w.length_squared();
            let wa = w.dot(axis);
            let perp2 = (w2 - wa * wa / a2).max(0.0);
            // |w|² + ρ² + 2ρ|w⊥| < covered2, without the square root when it cannot hold.
            let rest = covered2 - w2 - rho2;
            rest > 0.0 && 4.0 * rho2 * perp2 < rest * rest
        })
    };
    // The (2·JOIN_REACH)³ voxel offsets from ⌊c/v⌋, nearest to c's voxel cube first: the
    // nearest are the likeliest joined.
    let side = 2 * JOIN_REACH as i64;
    let mut offsets: Vec<[i64; 3]> = (0..side.pow(3))
        .map(|k| [0, 1, 2].map(|a| (k / side.pow(a)) % side + 1 - JOIN_REACH as i64))
        .collect();
    offsets.sort_by_key(|o| o.iter().map(|&t| (2 * t - 1).pow(2)).sum::<i64>());
    let joined = |c: Vec3, nb: &[(u32, Vec3)]| -> bool {
        let base = (c / v).floor(); // once per corner
        offsets.iter().any(|off| {
            let d = [0, 1, 2].map(|a| base[a] as i64 + off[a]);
            if !reached_at(d) {
                return false;
            }
            let u = Vec3::new(d[0] as f64, d[1] as f64, d[2] as f64) * v;
            // Only a bead within rb + |c − u| of c can come within rb of the segment.
            let reach2 = (rb + (c - u).length()).powi(2);
            !nb.iter()
                .any(|&(_, p)| p.distance_squared(c) < reach2 && segment_near(u, c - u, p, tight))
        })
    };
    // A bead of a reached corner has a reached voxel centre within rb + join_len of it (the
    // corner's joined one); the others (buried in a dense ball) are skipped.
    let r_exp = rb + join_len;
    // Blocks of EXPOSE_BLOCK³ voxels holding a reached one: a bead whose ball meets none is
    // buried without the scan of its ball's rows (most beads of a dense ball).
    let nb_blocks = [nx, ny, boxed[2].len()].map(|n| n.div_ceil(EXPOSE_BLOCK));
    let block_reached: Vec<bool> = (0..nb_blocks[2])
        .into_par_iter()
        .flat_map_iter(|bk| {
            let mut flags = vec![false; nb_blocks[0] * nb_blocks[1]];
            let k_end = ((bk + 1) * EXPOSE_BLOCK).min(boxed[2].len());
            for k in bk * EXPOSE_BLOCK..k_end {
                for j in 0..ny {
                    let row = &state[(k * ny + j) * nx..][..nx];
                    let f = &mut flags[(j / EXPOSE_BLOCK) * nb_blocks[0]..][..nb_blocks[0]];
                    for (flag, chunk) in f.iter_mut().zip(row.chunks(EXPOSE_BLOCK)) {
                        *flag |= contains_byte(chunk, REACHED);
                    }
                }
            }
            flags
        })
        .collect();
    // A bead is exposed if a reached voxel centre lies within r_exp of it: its ball's rows are
    // scanned only inside the blocks holding a reached one (a bead at the edge of a dense
    // ball meets a few; a buried one none, and needs no scan at all).
    let block_span = |a: usize, b: usize| Span {
        lo: boxed[a].lo + (b * EXPOSE_BLOCK) as i64,
        hi: (boxed[a].lo + ((b + 1) * EXPOSE_BLOCK) as i64 - 1).min(boxed[a].hi),
    };
    // Whether a reached voxel centre within r_exp of `p` lies in block `b` (indices along x, y, z).
    let reached_in_block = |p: Vec3, b: [usize; 3]| -> bool {
        if !block_reached[(b[2] * nb_blocks[1] + b[1]) * nb_blocks[0] + b[0]] {
            return false;
        }
        let [xs, ys, zs] = [0, 1, 2].map(|a| block_span(a, b[a]));
        let (klo, khi) = offset_range(p.z, r_exp, v, zs);
        (klo..=khi).any(|k| {
            ball_rows(p, k as f64 * v, r_exp, v, [xs, ys], &mut |j, lo, hi| {
                let row = ((k - boxed[2].lo) as usize * ny + (j - boxed[1].lo) as usize) * nx;
                let at = |i: i64| row + (i - boxed[0].lo) as usize;
                contains_byte(&state[at(lo)..=at(hi)], REACHED)
            })
        })
    };
    let exposed: Vec<bool> = near
        .par_iter()
        .map(|&p| {
            let range = |a: usize| {
                let (lo, hi) = offset_range(p[a], r_exp, v, boxed[a]);
                let b = |d: i64| (d - boxed[a].lo) as usize / EXPOSE_BLOCK;
                b(lo)..=b(hi)
            };
            let mut blocks = range(2)
                .flat_map(|bk| range(1).flat_map(move |bj| range(0).map(move |bi| [bi, bj, bk])));
            blocks.any(|b| reached_in_block(p, b))
        })
        .collect();
    // The neighbour lists live in buffers kept per rayon job: a bead's own vectors, grown push
    // by push, made the two threads contend for the allocator's lock.
    #[derive(Default)]
    struct Scratch {
        nb: Vec<(u32, Vec3)>,
        close: Vec<Vec3>,
        later: Vec<Vec3>,
        out: Vec<Vec3>,
    }
    let found: Vec<Vec<Vec3>> = (0..near.len())
        .into_par_iter()
        .filter(|&i| exposed[i])
        .fold(Scratch::default, |mut s, i| {
            let pi = near[i];
            // All neighbours within r_nb (the blockers), those after i within 2·rb (the triples).
            let Scratch {
                nb,
                close,
                later,
                out,
            } = &mut s;
            nb.clear();
            cells.find_within(pi, r_nb * r_nb, |id, p| {
                nb.push((id, p));
                false
            });
            // A bead within rb of a corner (which is at rb from bead i) lies within 2·rb of i.
            close.clear();
            close.extend(
                nb.iter()
                    .filter(|&&(_, p)| p.distance_squared(pi) < pair2)
                    .map(|e| e.1),
            );
            // A pair (i, j) whose circle of points at rb from both lies wholly within rb of one
            // bead has no free corner: its beads j are dropped before the triples.
            later.clear();
            later.extend(
                nb.iter()
                    .filter(|&&(id, p)| {
                        id as usize > i && exposed[id as usize] && p.distance_squared(pi) < pair2
                    })
                    .map(|e| e.1)
                    .filter(|&pj| !ring_covered(close, pi, pj)),
            );
            for (a, &pj) in later.iter().enumerate() {
                for &pk in &later[a + 1..] {
                    if pj.distance_squared(pk) >= pair2 {
                        continue;
                    }
                    // Circumcentre o and circumradius of the triangle (pi, pj, pk).
                    let (e1, e2) = (pj - pi, pk - pi);
                    let n = e1.cross(e2);
                    let n2 = n.length_squared();
                    if n2 < 1e-12 {
                        continue;
                    }
                    let o = pi
                        + (n.cross(e1) * e2.length_squared() + e2.cross(n) * e1.length_squared())
                            / (2.0 * n2);
                    let h2 = rb2 - o.distance_squared(pi);
                    if h2 <= 0.0 {
                        continue;
                    }
                    let up = n * (h2 / n2).sqrt();
                    for c in [o + up, o - up] {
                        if c.length() <= r_probe && !blocked(close, c) && joined(c, nb) {
                            out.push(c);
                        }
                    }
                }
            }
            s
        })
        .map(|s| s.out)
        .collect();
    found.concat()
}

/// Whether an element of `list` satisfies `pred`; the first that does is swapped to the front.
/// The corners and circles tried one after the other are near each other, so the bead that
/// blocked the last one is the likeliest to block the next.
fn to_front(list: &mut [Vec3], pred: impl Fn(&Vec3) -> bool) -> bool {
    match list.iter().position(pred) {
        Some(b) => {
            list.swap(0, b);
            true
        }
        None => false,
    }
}

/// Edge in voxels of the blocks by which the corners' exposure test skips buried beads.
const EXPOSE_BLOCK: usize = 8;

/// A corner is joined to the reached voxel centres of the cube of (2·`JOIN_REACH`)³ voxel
/// centres around it.
const JOIN_REACH: usize = 2;

/// Points binned by the voxel offsets along one axis (within `span`) that their balls of radius
/// `r` reach: for offset d, `get(d)` lists the points with |p_axis − d·v| < r.
struct Bins {
    span: Span,
    start: Vec<u32>,
    idx: Vec<u32>,
}

impl Bins {
    fn new(points: &[Vec3], axis: usize, span: Span, r: f64, v: f64) -> Self {
        let range = |p: &Vec3| offset_range(p[axis], r, v, span);
        let mut start = vec![0u32; span.len() + 1];
        for p in points {
            let (lo, hi) = range(p);
            for d in lo..=hi {
                start[(d - span.lo) as usize + 1] += 1;
            }
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let mut fill = start.clone();
        let mut idx = vec![0u32; *start.last().unwrap() as usize];
        for (k, p) in points.iter().enumerate() {
            let (lo, hi) = range(p);
            for d in lo..=hi {
                let b = (d - span.lo) as usize;
                idx[fill[b] as usize] = k as u32;
                fill[b] += 1;
            }
        }
        Bins { span, start, idx }
    }

    fn get(&self, d: i64) -> &[u32] {
        if !self.span.contains(d) {
            return &[];
        }
        let b = (d - self.span.lo) as usize;
        &self.idx[self.start[b] as usize..self.start[b + 1] as usize]
    }
}

/// Points binned in a dense grid of cubic cells of edge `edge` over their bounding box.
struct CellList {
    lo: Vec3,
    edge: f64,
    dims: [usize; 3],
    /// Start of each cell's points in `points` (CSR), one more entry than cells.
    start: Vec<u32>,
    points: Vec<Vec3>,
    /// The index in the input of each of `points`.
    ids: Vec<u32>,
}

impl CellList {
    fn new(pts: Vec<Vec3>, edge: f64) -> Self {
        let lo = pts
            .iter()
            .fold(Vec3::splat(f64::INFINITY), |a, p| a.min(*p));
        let hi = pts
            .iter()
            .fold(Vec3::splat(f64::NEG_INFINITY), |a, p| a.max(*p));
        if pts.is_empty() {
            return CellList {
                lo: Vec3::ZERO,
                edge,
                dims: [0; 3],
                start: vec![0],
                points: pts,
                ids: Vec::new(),
            };
        }
        let dims: [usize; 3] = std::array::from_fn(|a| ((hi[a] - lo[a]) / edge) as usize + 1);
        let cell = |p: &Vec3| -> usize {
            let i: [usize; 3] =
                std::array::from_fn(|a| (((p[a] - lo[a]) / edge) as usize).min(dims[a] - 1));
            (i[2] * dims[1] + i[1]) * dims[0] + i[0]
        };
        let mut start = vec![0u32; dims.iter().product::<usize>() + 1];
        for p in &pts {
            start[cell(p) + 1] += 1;
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let mut fill = start.clone();
        let mut points = vec![Vec3::ZERO; pts.len()];
        let mut ids = vec![0u32; pts.len()];
        for (k, p) in pts.iter().enumerate() {
            let c = cell(p);
            points[fill[c] as usize] = *p;
            ids[fill[c] as usize] = k as u32;
            fill[c] += 1;
        }
        CellList {
            lo,
            edge,
            dims,
            start,
            points,
            ids,
        }
    }

    /// Whether a point lies strictly within √`r2` of `c`.
    fn any_within(&self, c: Vec3, r2: f64) -> bool {
        self.find_within(c, r2, |_, _| true)
    }

    /// Calls `f` on the points strictly within √`r2` of `c` (with their input index) until it
    /// returns true; returns whether it did.
    fn find_within(&self, c: Vec3, r2: f64, mut f: impl FnMut(u32, Vec3) -> bool) -> bool {
        if self.points.is_empty() {
            return false;
        }
        let r = r2.sqrt();
        let mut range = [(0usize, 0usize); 3];
        for a in 0..3 {
            let lo = (fast_floor((c[a] - r - self.lo[a]) / self.edge) as f64).max(0.0);
            let hi = (fast_floor((c[a] + r - self.lo[a]) / self.edge) as f64)
                .min(self.dims[a] as f64 - 1.0);
            if lo > hi {
                return false;
            }
            range[a] = (lo as usize, hi as usize);
        }
        for k in range[2].0..=range[2].1 {
            for j in range[1].0..=range[1].1 {
                for i in range[0].0..=range[0].1 {
                    let cell = (k * self.dims[1] + j) * self.dims[0] + i;
                    let (s, e) = (self.start[cell] as usize, self.start[cell + 1] as usize);
                    for (&p, &id) in self.points[s..e].iter().zip(&self.ids[s..e]) {
                        if p.distance_squared(c) < r2 && f(id, p) {
                            return true;
                        }
                    }
                }
            }
        }
        false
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
fn window_count(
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

/// The number of bytes of `cells` that are ≤ `kmax`: for kmax < 128 (the default is 22) eight
/// at a time, the high bit of ((d & 0x7f) + 127 − kmax) | d being set exactly when d > kmax (no
/// carry leaves a byte), then one population count.
fn count_at_most(cells: &[u8], kmax: u8) -> u64 {
    if kmax >= 128 {
        return cells.iter().filter(|&&d| d <= kmax).count() as u64;
    }
    let low = u64::from_ne_bytes([0x7f; 8]);
    let high = u64::from_ne_bytes([0x80; 8]);
    let lift = u64::from_ne_bytes([127 - kmax; 8]);
    let words = cells.chunks_exact(8);
    let rest = words.remainder();
    let above: u64 = words
        .map(|w| {
            let w = u64::from_ne_bytes(w.try_into().expect("8 bytes"));
            u64::from(((((w & low) + lift) | w) & high).count_ones())
        })
        .sum();
    (cells.len() - rest.len()) as u64 - above + rest.iter().filter(|&&d| d <= kmax).count() as u64
}

/// Zeroes `buf[start..start + len]`. The runs of the bead and corner balls are short (at most
/// 2(r_p + h/2)/voxel + 1 cells): one 16-byte masked store where `buf` has 16 bytes from `start`
/// (the corner painting's buffer is padded so that it always has), instead of a call to memset.
fn clear_run(buf: &mut [u8], start: usize, len: usize) {
    if len < 16 {
        if let Some(w) = buf.get_mut(start..start + 16) {
            let keep = !((1u128 << (8 * len)) - 1);
            let x = u128::from_le_bytes((&*w).try_into().expect("16 bytes")) & keep;
            w.copy_from_slice(&x.to_le_bytes());
            return;
        }
    }
    buf[start..start + len].fill(0);
}

/// Whether every byte of `buf[start..start + len]` is at most `t`: one 16-byte load where the
/// run is no longer and `buf` has 16 bytes from `start` (a row of a bead or corner ball), the
/// high bit of ((d & 0x7f) + 127 − t) | d being set exactly when d > t (t < 128, see
/// [`count_at_most`]).
fn all_at_most(buf: &[u8], start: usize, len: usize, t: u8) -> bool {
    if (1..=16).contains(&len) && t < 128 {
        if let Some(w) = buf.get(start..start + 16) {
            let w = u128::from_le_bytes(w.try_into().expect("16 bytes"));
            let low = u128::from_le_bytes([0x7f; 16]);
            let high = u128::from_le_bytes([0x80; 16]);
            let lift = u128::from_le_bytes([127 - t; 16]);
            let mask = if len == 16 {
                !0
            } else {
                (1u128 << (8 * len)) - 1
            };
            return (((w & low) + lift) | w) & high & mask == 0;
        }
    }
    buf[start..start + len].iter().all(|&d| d <= t)
}

/// Whether `cells` holds the byte `b`: eight bytes at a time (the word w ^ b·0x01…01 has a zero
/// byte exactly when (x − 0x01…01) & !x & 0x80…80 ≠ 0), where `contains` calls memchr once per
/// short slice (the exposure blocks' 8-byte chunks).
fn contains_byte(cells: &[u8], b: u8) -> bool {
    let ones = u64::from_ne_bytes([1; 8]);
    let high = u64::from_ne_bytes([0x80; 8]);
    let pat = u64::from(b) * ones;
    let mut words = cells.chunks_exact(8);
    for w in &mut words {
        let x = u64::from_ne_bytes(w.try_into().expect("8 bytes")) ^ pat;
        if x.wrapping_sub(ones) & !x & high != 0 {
            return true;
        }
    }
    // The tail is shorter than a word: a loop, not a memchr call.
    let mut found = false;
    for &c in words.remainder() {
        found |= c == b;
    }
    found
}

/// Whether a byte of `cells` is not zero: the OR of 64 bytes at a time (vectorised), where a
/// byte-by-byte search scans the all-zero rows of a loose ball to their end.
fn any_nonzero(cells: &[u8]) -> bool {
    let mut chunks = cells.chunks_exact(64);
    for c in &mut chunks {
        if c.iter().fold(0u8, |a, &d| a | d) != 0 {
            return true;
        }
    }
    chunks.remainder().iter().any(|&d| d != 0)
}

/// `out[i] = min(out[i], src[i] + c)` (saturating) over the common length: the one operation of
/// the byte transform's passes. Picks the widest vector instructions the CPU has; the result is
/// the same byte for byte.
fn min_add(out: &mut [u8], src: &[u8], c: u8) {
    #[inline(always)]
    fn lanes(out: &mut [u8], src: &[u8], c: u8) {
        for (o, &s) in out.iter_mut().zip(src) {
            *o = (*o).min(s.saturating_add(c));
        }
    }
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx512bw")]
        fn wide(out: &mut [u8], src: &[u8], c: u8) {
            lanes(out, src, c)
        }
        #[target_feature(enable = "avx2")]
        fn half(out: &mut [u8], src: &[u8], c: u8) {
            lanes(out, src, c)
        }
        if std::arch::is_x86_feature_detected!("avx512bw") {
            // SAFETY: the CPU has the feature.
            return unsafe { wide(out, src, c) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has the feature.
            return unsafe { half(out, src, c) };
        }
    }
    lanes(out, src, c)
}

/// Runs the x, y, z passes on `g` (the box B; 0 at reached probe centres, `inf` elsewhere) and
/// counts the voxels of the core C with squared distance ≤ kmax inside the wall. Returns also the
/// z = 0 cells of C's footprint (row by row, x fastest) if asked and z = 0 is in C.
fn edt_count<T: Cell>(g: &mut [T], geo: &Geometry, want_slice: bool) -> (u64, Option<Vec<u8>>) {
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

    /// A flat triangular patch of beads (spacing `a`, radius `r`) centred at `c` in the plane
    /// with normal (0, 0.3, 1).
    fn patch(c: Vec3, r: f64, a: f64) -> Vec<Vec3> {
        let e1 = Vec3::X;
        let e2 = Vec3::new(0.0, 1.0, -0.3).normalize();
        let k = (r / a).ceil() as i64 + 1;
        let mut out = Vec::new();
        for j in -k..=k {
            for i in -k..=k {
                let u = (i as f64 + 0.5 * j as f64) * a;
                let w = j as f64 * a * 3f64.sqrt() / 2.0;
                if u * u + w * w <= r * r {
                    out.push(c + e1 * u + e2 * w);
                }
            }
        }
        out
    }

    /// The restricted grid (box around the beads) against the whole wall cube: identical counts
    /// and identical z = 0 cross-sections.
    #[test]
    fn box_grid_equals_full_grid() {
        let opts = VoidOptions::for_thickness(H);
        let mut rng = SplitMix(21);
        // Beads pressed against the wall: a cap of beads at |p| = R − h/2 plus a loose clump.
        let rw = 9.0;
        let mut touching: Vec<Vec3> = fibonacci_shell(rw - H / 2.0, 0.8)
            .into_iter()
            .filter(|p| p.x > 5.0)
            .collect();
        touching.extend((0..400).map(|_| rng.in_ball(2.5) + Vec3::new(4.0, 0.0, 0.0)));
        let cases: Vec<(&str, Vec<Vec3>, f64)> = vec![
            ("empty wall", Vec::new(), 6.0),
            (
                "small sheet, big wall",
                patch(Vec3::new(0.3, -0.2, 0.1), 2.5, 0.8),
                11.0,
            ),
            (
                "off-centre patch",
                patch(Vec3::new(-4.0, 3.0, 2.5), 3.0, 0.7),
                10.0,
            ),
            (
                "off-centre clump",
                clump(8)
                    .into_iter()
                    .map(|p| p * 0.6 + Vec3::new(3.0, -2.5, 1.5))
                    .collect(),
                9.0,
            ),
            ("beads touching the wall", touching, rw),
            ("clump filling the wall", clump(3), 8.0),
        ];
        for (name, x, rw) in cases {
            let full = compute(&x, rw, &opts, true, true).unwrap();
            let boxed = compute(&x, rw, &opts, true, false).unwrap();
            println!(
                "{name}: box {:?} of {:?}, void {:.3}",
                boxed.0.box_grid, boxed.0.grid, boxed.0.void_volume
            );
            let mut fv = full.0;
            fv.box_grid = boxed.0.box_grid;
            assert_eq!(fv, boxed.0, "{name}");
            assert_eq!(full.1, boxed.1, "{name}: z = 0 section");
            assert_eq!(full.0.box_grid, full.0.grid);
            if !x.is_empty() && name != "clump filling the wall" {
                assert!(
                    boxed.0.box_grid[0] < boxed.0.grid[0],
                    "{name}: box not smaller"
                );
            }
        }
        // The wide (u16) distance type on a box too.
        let big = VoidOptions {
            probe_radius: 16.0 * 0.25,
            voxel: 0.25,
            bead_radius: 0.45,
            corners: false,
        };
        let x = patch(Vec3::new(1.0, 0.5, -0.5), 3.0, 0.8);
        let full = compute(&x, 12.0, &big, false, true).unwrap().0;
        let boxed = compute(&x, 12.0, &big, false, false).unwrap().0;
        assert_eq!(full.void_volume, boxed.void_volume);
        assert_eq!(full.reached_centre_volume, boxed.reached_centre_volume);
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

    /// The byte helpers of the passes against their plain definitions.
    #[test]
    fn byte_helpers_match_plain_loops() {
        let mut rng = SplitMix(7);
        for len in 0..40 {
            let cells: Vec<u8> = (0..len).map(|_| (rng.next() * 256.0) as u8).collect();
            for kmax in [0u8, 5, 22, 127, 128, 200, 255] {
                let plain = cells.iter().filter(|&&d| d <= kmax).count() as u64;
                assert_eq!(count_at_most(&cells, kmax), plain, "{cells:?} {kmax}");
            }
            for b in [0u8, 1, 2, 0x80, 0xff] {
                assert_eq!(
                    contains_byte(&cells, b),
                    cells.contains(&b),
                    "{cells:?} {b}"
                );
            }
            let sparse: Vec<u8> = cells.iter().map(|&c| if c < 250 { 0 } else { c }).collect();
            assert_eq!(any_nonzero(&sparse), sparse.iter().any(|&d| d != 0));
            assert!(!any_nonzero(&vec![0u8; len]));
        }
        for len in [63usize, 64, 65, 130, 200] {
            for at in 0..len {
                let mut one = vec![0u8; len];
                one[at] = 1 + (at % 255) as u8;
                assert!(any_nonzero(&one), "{len} {at}");
                let mut row = vec![3u8; len];
                row[at] = REACHED;
                assert!(contains_byte(&row, REACHED) && !contains_byte(&row, 4));
            }
        }
        for len in 0..40 {
            let cells: Vec<u8> = (0..len).map(|_| (rng.next() * 256.0) as u8).collect();
            let states: Vec<u8> = cells.iter().map(|c| c % 4).collect();
            for i in 0..=len {
                let plain = (i..len).find(|&k| states[k] != BLOCKED).unwrap_or(len);
                assert_eq!(next_open(&states, i), plain);
            }
            for start in 0..len {
                for n in 0..=(len - start).min(17) {
                    let mut buf = cells.clone();
                    clear_run(&mut buf, start, n);
                    let mut want = cells.clone();
                    want[start..start + n].fill(0);
                    assert_eq!(buf, want);
                }
                // Runs of small values (mostly at most t) with a larger byte here and there.
                let low: Vec<u8> = cells
                    .iter()
                    .map(|&c| if c < 200 { c % 24 } else { c })
                    .collect();
                for n in 1..=(len - start).min(20) {
                    for t in [0u8, 21, 22, 127, 128, 255] {
                        let plain = low[start..start + n].iter().all(|&d| d <= t);
                        assert_eq!(
                            all_at_most(&low, start, n, t),
                            plain,
                            "{low:?} {start} {n} {t}"
                        );
                    }
                }
            }
        }
    }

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
        // Every voxel inside the wall is within r_p of a wall-touching probe or a free centre.
        assert_eq!(r.void_volume, r.wall_voxel_volume);
        assert!((r.wall_voxel_volume / r.wall_volume - 1.0).abs() < 0.01);
        assert_eq!(r.grid[0] % 2, 1);
    }

    /// Step 4b's cell list against all beads: a voxel in the shell R − 2r_p ≤ |c| ≤ R is covered
    /// iff no bead is within r_p + h/2 of (R − r_p)·ĉ.
    #[test]
    fn wall_probe_matches_brute_force() {
        let opts = VoidOptions::for_thickness(H);
        let r_wall = 9.0;
        let rb = opts.probe_radius + opts.bead_radius;
        let mut rng = SplitMix(11);
        // Beads scattered through the ball, denser near the wall.
        let beads: Vec<Vec3> = (0..400)
            .map(|k| {
                let p = rng.in_ball(1.0);
                let len = if k % 2 == 0 {
                    r_wall - 0.45 - 2.0 * rng.next()
                } else {
                    r_wall * p.length()
                };
                p.normalize_or_zero() * len
            })
            .collect();
        let probe = WallProbe::new(&beads, r_wall, &opts);
        let m = (r_wall / opts.voxel).ceil() as i64;
        let (mut covered, mut tested) = (0, 0);
        for _ in 0..20_000 {
            let d = [0, 1, 2].map(|_| (rng.next() * (2 * m + 1) as f64) as i64 - m);
            let c = Vec3::new(d[0] as f64, d[1] as f64, d[2] as f64) * opts.voxel;
            if c.length() > r_wall || c.length() < r_wall - 2.0 * opts.probe_radius {
                assert!(c.length() > r_wall || !probe.covers(d[0], d[1], d[2]));
                continue;
            }
            let cp = c * ((r_wall - opts.probe_radius) / c.length());
            let brute = beads.iter().all(|b| b.distance(cp) >= rb);
            assert_eq!(probe.covers(d[0], d[1], d[2]), brute, "voxel {d:?}");
            tested += 1;
            covered += usize::from(brute);
        }
        assert!(
            tested > 1000 && covered > 100 && covered < tested - 100,
            "{covered} of {tested}"
        );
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

    /// A hexagonal patch of the triangular lattice (bond 1) of `rings` rings about `centre`, in
    /// the plane spanned by `e1` and `e2` (orthonormal).
    fn lattice_patch(rings: i64, centre: Vec3, e1: Vec3, e2: Vec3) -> Vec<Vec3> {
        let mut x = Vec::new();
        for i in -rings..=rings {
            for j in -rings..=rings {
                if (i + j).abs() <= rings {
                    let (a, b) = (i as f64 + 0.5 * j as f64, 3f64.sqrt() / 2.0 * j as f64);
                    x.push(centre + e1 * a + e2 * b);
                }
            }
        }
        x
    }

    /// Step 3b finds every probe centre touching three beads that is free: on a lattice patch
    /// in open space (all of them reachable), the corners are the free vertices of all bead
    /// triples, found here by brute force over every triple — two per lattice triangle and those
    /// of wider triangles at the patch's edge.
    #[test]
    fn corners_are_the_free_triple_vertices() {
        let opts = VoidOptions {
            corners: true,
            ..VoidOptions::for_thickness(H)
        };
        let rb = opts.probe_radius + opts.bead_radius;
        let (e1, e2) = (Vec3::new(0.6, 0.8, 0.0), Vec3::new(-0.48, 0.36, 0.8));
        let x = lattice_patch(3, Vec3::new(0.3, -0.2, 0.1), e1, e2);
        let r_wall = 9.0;
        let mut brute = 0u64;
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                for k in j + 1..x.len() {
                    let (e1, e2) = (x[j] - x[i], x[k] - x[i]);
                    let n = e1.cross(e2);
                    let n2 = n.length_squared();
                    if n2 < 1e-12 {
                        continue;
                    }
                    let o = x[i]
                        + (n.cross(e1) * e2.length_squared() + e2.cross(n) * e1.length_squared())
                            / (2.0 * n2);
                    let h2 = rb * rb - o.distance_squared(x[i]);
                    if h2 <= 0.0 {
                        continue;
                    }
                    for c in [o + n * (h2 / n2).sqrt(), o - n * (h2 / n2).sqrt()] {
                        let free = x
                            .iter()
                            .all(|p| p.distance_squared(c) >= rb * rb * (1.0 - 1e-9));
                        brute += u64::from(free && c.length() <= r_wall - opts.probe_radius);
                    }
                }
            }
        }
        let triangles = 6 * 3 * 3; // 6·rings² elementary triangles
        let r = void_volume(&x, r_wall, &opts).unwrap();
        assert!(brute >= 2 * triangles, "{brute}");
        assert_eq!(r.corners, brute);
    }

    /// On the lattice patch the void converges: halving the voxel changes it by less than
    /// 0.1 % (without the corners of step 3b it moved by ≈ 0.3 %, the hollows' layer).
    #[test]
    fn lattice_patch_void_converges() {
        let (e1, e2) = (Vec3::new(0.6, 0.8, 0.0), Vec3::new(-0.48, 0.36, 0.8));
        let x = lattice_patch(5, Vec3::new(0.3, -0.2, 0.1), e1, e2);
        let change = |corners: bool| {
            let coarse = VoidOptions {
                corners,
                ..VoidOptions::for_thickness(H)
            };
            let fine = VoidOptions {
                voxel: H / 8.0,
                ..coarse
            };
            let a = void_volume(&x, 8.0, &coarse).unwrap();
            let b = void_volume(&x, 8.0, &fine).unwrap();
            b.void_volume / a.void_volume - 1.0
        };
        let (without, with) = (change(false), change(true));
        println!("lattice patch, h/4 -> h/8: {without:+.5} without corners, {with:+.5} with");
        assert!(with.abs() < without.abs(), "{with} vs {without}");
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
        // The section's void is the void (`crumple analyze` takes the last snapshot's from it).
        for hole in [1.0, 3.0] {
            let cs = void_cross_section(&shell_with_hole(hole), rw, &opts).unwrap();
            assert_eq!(
                cs.volume,
                void_volume(&shell_with_hole(hole), rw, &opts).unwrap()
            );
        }
        // The centre cell of the z = 0 section: void with the big hole, "other" without.
        let c = big.width / 2;
        assert_eq!(big.cells[c * big.width + c], CELL_VOID);
        assert_eq!(small.cells[c * small.width + c], CELL_OTHER);
        // Bead cells exist on the shell's equator; corners are outside.
        assert!(small.cells.contains(&CELL_BEAD));
        assert_eq!(small.cells[0], CELL_OUTSIDE);
        assert_eq!(small.origin, -((small.width / 2) as f64) * small.voxel);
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

    /// A cavity the probe reaches only through a slit thinner than the voxel: two concentric
    /// shells of beads, 2(r_p + h/2) + 0.15 apart, the outer open at +z, the inner at −z. The
    /// 6-connected fill meets the slit only in islands of voxel centres; the fine local test
    /// joins them. With the inner shell closed the cavity stays out.
    #[test]
    fn a_slit_thinner_than_the_voxel_is_passed() {
        let opts = VoidOptions::for_thickness(H);
        let rho = opts.probe_radius + opts.bead_radius;
        let (r_in, slit) = (4.0, 0.15);
        assert!(slit < opts.voxel);
        let r_out = r_in + 2.0 * rho + slit;
        let shell = |r: f64, cap_z: Option<f64>| -> Vec<Vec3> {
            fibonacci_shell(r, 0.3)
                .into_iter()
                .filter(|p| cap_z.is_none_or(|z| (p.z / r) * z.signum() < z.abs()))
                .collect()
        };
        let outer = shell(r_out, Some(0.8));
        let open: Vec<Vec3> = outer
            .iter()
            .copied()
            .chain(shell(r_in, Some(-0.8)))
            .collect();
        let closed: Vec<Vec3> = outer.iter().copied().chain(shell(r_in, None)).collect();
        let rw = r_out + 2.0;
        let [open, closed] =
            [&open, &closed].map(|x| void_volume(x, rw, &opts).unwrap().void_volume);
        let cavity = 4.0 * PI / 3.0 * (r_in - H / 2.0).powi(3);
        println!("open {open:.2}, closed {closed:.2}, cavity {cavity:.2}");
        assert!(open - closed > 0.8 * cavity);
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
