//! Step 4b of the module doc: the void the probe covers while it touches the wall.

use super::bins::CellList;
use super::grid::half_height;
use super::VoidOptions;
use crate::Vec3;

/// Step 4b: the void the probe covers while it touches the wall, decided exactly per voxel.
/// A voxel centre c with R − 2r_p ≤ |c| ≤ R lies within r_p of the wall-touching probe centre
/// c' = (R − r_p)·ĉ; every free wall-touching centre is a start of the probe, so c is void if no
/// bead is within r_p + h/2 of c'. (The grid's dilation alone misses a shell just inside the
/// wall: the union of the probe balls at the voxel centres inside R − r_p reaches the wall only
/// at those centres' directions — ≈ 0.3 % of an empty wall at voxel h/4, the larger part of the
/// change on halving the voxel of loose sheets.)
pub(super) struct WallProbe {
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
    pub(super) fn new(x: &[Vec3], r_wall: f64, opts: &VoidOptions) -> Self {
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
    pub(super) fn none() -> Self {
        WallProbe {
            shell2: f64::INFINITY,
            r_probe: 0.0,
            rb2: 0.0,
            cells: CellList::new(Vec::new(), 1.0),
        }
    }

    /// The largest |di| of a row at squared offset `q` (dj² + dk²) still inside the shell's
    /// inner sphere (strictly: those voxels are not tested), or −1.
    pub(super) fn inner_half_width(&self, q: i64) -> i64 {
        if self.shell2.is_infinite() {
            return i64::MAX / 4;
        }
        half_height(q, self.shell2.ceil() - 1.0)
    }

    /// Whether the voxel at offsets (di, dj, dk), inside the wall, is covered by a free
    /// wall-touching probe.
    pub(super) fn covers(&self, di: i64, dj: i64, dk: i64) -> bool {
        let q = (di * di + dj * dj + dk * dk) as f64;
        if q < self.shell2 || q == 0.0 {
            return false;
        }
        let c = Vec3::new(di as f64, dj as f64, dk as f64) * (self.r_probe / q.sqrt());
        !self.cells.any_within(c, self.rb2)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{SplitMix, H};
    use super::super::void_volume;
    use super::*;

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
}
