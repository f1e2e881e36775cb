//! Step 3 of the module doc, after the fill: the pockets that a neck or slit of the probe space
//! thinner than a voxel joins to the reached set, found and filled by a local test on a finer
//! grid.

use rayon::prelude::*;

use super::grid::{segment_near, Region};
use super::{BLOCKED, FREE, REACHED};
use crate::Vec3;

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
pub(super) fn open_necks(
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

#[cfg(test)]
mod tests {
    use super::super::tests::{fibonacci_shell, H};
    use super::super::{void_volume, VoidOptions};
    use super::*;
    use std::f64::consts::PI;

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
}
