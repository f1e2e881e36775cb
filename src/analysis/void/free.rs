//! Step 2 of the module doc: the free probe centres, voxel centres inside the probe sphere
//! |c| ≤ R − r_p and outside every bead's exclusion ball, marked bead by bead.

use rayon::prelude::*;

use super::bins::Bins;
use super::grid::{ball_rows, grid_buffer, half_height, Region, Zeroes};
use super::{BLOCKED, FREE};
use crate::Vec3;

/// The grid of `region`'s box with every voxel centre inside the discrete ball of squared radius
/// `probe2` (voxel units) FREE and every other BLOCKED, and then the voxels strictly within `rb`
/// (r_p + h/2) of a bead of `near` BLOCKED. The beads are binned by the z slabs they touch, so
/// that each slab, marked in parallel, touches only the rows near its own beads.
pub(super) fn free_centres(
    near: &[Vec3],
    region: &Region,
    probe2: f64,
    rb: f64,
    v: f64,
) -> Vec<u8> {
    let [nx, ny, nz] = region.dims;
    let nxy = nx * ny;
    let [bxs, bys, bzs] = region.boxed;
    const _: () = assert!(BLOCKED == 0); // beads are marked by `clear_run`

    let bins = Bins::new(near, 2, bzs, rb, v);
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
    state
}
