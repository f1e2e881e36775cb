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
//!    `density.csv` on two runs). The spans, the region and the byte grid: `grid.rs`.
//! 2. A voxel centre c is a *free probe centre* if |c| ≤ R − r_p and |c − x_b| ≥ r_p + h/2 for
//!    every bead b (marked bead by bead, touching only the voxels near each bead: `free.rs`).
//! 3. Reachable probe centres: 6-connected flood fill over free voxels, seeded at the free voxels
//!    of the outer shell R − r_p − √3·voxel < |c| ≤ R − r_p whose radial segment out to
//!    |c| = R − r_p no bead cuts (`false_seeds`; and, in the box, at the free voxels outside I),
//!    as connected components of the free runs along x (see `run_fill`). Two free
//!    neighbours are joined only if the segment between them is free too (`cut_edges`): every
//!    path of the fill is then a path of the continuous probe. Necks and slits of the probe
//!    space thinner than a voxel, which no voxel centre may lie in, are passed by a local test
//!    on a finer grid (`open_necks`). The seeds, the cut edges and the fill: `fill.rs`; the
//!    necks: `necks.rs`.
//! 4. A voxel is *void* if its centre is within r_p + [`DILATION_SLACK`]·voxel (a first-order
//!    discretisation correction, 1/4 voxel, see there) of a reached voxel centre and |c| ≤ R. This
//!    is evaluated with an exact, separable squared Euclidean distance transform in voxel units,
//!    saturated just above kmax = ⌊(r_p/voxel + 1/4)²⌋ so that one byte per voxel suffices at
//!    default settings: with one byte, min-plus filters with the kernel t², |t| ≤ D, along x, y
//!    and z (exact under the saturation, vectorisable; each pass only where the next one, or
//!    the count inside the wall, reads it); with wider types, 1D distance along x and
//!    Felzenszwalb–Huttenlocher lower envelopes along y and z (the two agree, tested; both in
//!    `dilate.rs`). Two exact additions (docs/density.md, "Why the small sheet converges
//!    slowly"): (4b, always, `wall.rs`) a voxel centre c with R − 2r_p ≤ |c| ≤ R is void if the
//!    probe that touches the wall at (R − r_p)·ĉ is free (no bead within r_p + h/2 of it):
//!    every free wall-touching position is a start of the probe, and the dilation of the voxel
//!    centres alone left a shell just inside the wall (≈ 0.3 % of an empty wall at h/4)
//!    uncovered; (3b, with [`VoidOptions::corners`], the default, `corners.rs`) the probe
//!    centres that touch three beads at once — the corners of the probe space, above every
//!    lattice triangle of the sheet and where layers meet — computed exactly, kept when free and
//!    joined by a free segment to a reached voxel centre near them, and their probe balls
//!    painted into the void by the transforms.
//! 5. ΔV_void = (number of void voxels)·voxel³, counted in the core by the transforms and per
//!    column outside it by `compute`. The result is a deterministic integer count, independent
//!    of the number of rayon threads.
//!
//! The discretisation error is of the order of the surface area times a fraction of a voxel; the
//! voxelized wall volume ([`VoidVolume::wall_voxel_volume`], voxel centres with |c| ≤ R) next to
//! the exact 4πR³/3 shows its size. With no beads the void is the voxelized wall volume exactly
//! (step 4b).
//!
//! Besides the steps' files: `bins.rs` bins points for the steps' searches (per voxel plane,
//! per cubic cell), `bytes.rs` holds the word-at-a-time scans and updates of the grid's rows,
//! `section.rs` assembles the cross-section of [`void_cross_section`], and `tests.rs` the tests of
//! the whole computation and the helpers the files' tests share.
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

mod bins;
mod bytes;
mod corners;
mod dilate;
mod fill;
mod free;
mod grid;
mod necks;
mod section;
mod wall;

#[cfg(test)]
mod tests;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::Vec3;
use corners::corner_centres;
use dilate::{edt_count, window_count, Geometry};
use fill::{cut_edges, false_seeds, run_fill, Seeds, Shell};
use grid::{fast_floor, half_height, keep_grid_buffer, Region, Span};
use necks::open_necks;
use wall::WallProbe;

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
    section::mark_beads(&mut cells, x, opts.bead_radius, v, m);
    Ok(CrossSection {
        width: n,
        height: n,
        voxel: v,
        origin: -(m as f64) * v,
        cells,
        volume,
    })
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
    let [bxs, bys, bzs] = region.boxed;

    // --- Step 2: free probe centres. ---
    let near: Vec<Vec3> = x.iter().copied().filter(|p| touches(p)).collect();
    let mut state = free::free_centres(&near, &region, probe2, rb, v);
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
            section::paste_core(&mut s, &core, region.core, m);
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
