//! Site-centred disc of a triangular lattice with unit spacing, in the z = 0 plane.
//! Site (i, j) sits at i·a₁ + j·a₂ with a₁ = (1, 0) and a₂ = (1/2, √3/2).

use crate::Vec3;

/// Positions and lattice coordinates of every site with |r| ≤ `cut_radius`, ordered by (j, i).
pub fn disc_sites(cut_radius: f64) -> (Vec<Vec3>, Vec<(i32, i32)>) {
    let s3 = 3f64.sqrt() / 2.0;
    let jmax = (cut_radius / s3).floor() as i32 + 1;
    let r2 = cut_radius * cut_radius;
    let mut pos = Vec::new();
    let mut ij = Vec::new();
    for j in -jmax..=jmax {
        let y = j as f64 * s3;
        let imin = (-cut_radius - 0.5 * j as f64).floor() as i32 - 1;
        let imax = (cut_radius - 0.5 * j as f64).ceil() as i32 + 1;
        for i in imin..=imax {
            let x = i as f64 + 0.5 * j as f64;
            if x * x + y * y <= r2 {
                pos.push(Vec3::new(x, y, 0.0));
                ij.push((i, j));
            }
        }
    }
    (pos, ij)
}
