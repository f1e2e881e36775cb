//! Where the energy is stored: each hinge's bending energy and each bond's stretching energy
//! go to the nearest ridge within the band half-width `band` (on the reference lattice, from the
//! hinge's shared edge or the bond to the ridge's polyline); energy farther from every ridge
//! stays with the facets.

use super::fields::SheetFields;
use super::mesh::{midpoint, Mesh};
use super::network::{polyline, Ridge};
use crate::Vec3;
use std::collections::HashMap;

/// Per grid cell, the (x, y, ridge id) of the samples in it.
type Bins = HashMap<(i64, i64), Vec<(f64, f64, u32)>>;

/// Points along each ridge's reference polyline at most 0.25 apart, binned in cells of side
/// `band`.
struct Samples {
    cell: f64,
    bins: Bins,
}

impl Samples {
    fn new(mesh: &Mesh, ridges: &[Ridge], cell: f64) -> Samples {
        let mut bins = Bins::new();
        for r in ridges {
            let p = polyline(&r.beads, |b| mesh.flat[b as usize]);
            let mut add = |q: Vec3| {
                bins.entry(((q.x / cell).floor() as i64, (q.y / cell).floor() as i64))
                    .or_default()
                    .push((q.x, q.y, r.id as u32));
            };
            add(p[0]);
            for w in p.windows(2) {
                let k = (w[0].distance(w[1]) / 0.25).ceil().max(1.0) as usize;
                for j in 1..=k {
                    add(w[0].lerp(w[1], j as f64 / k as f64));
                }
            }
        }
        Samples { cell, bins }
    }

    /// The nearest ridge within `band` of (x, y); ties to the lower ridge id.
    fn nearest(&self, x: f64, y: f64, band: f64) -> Option<u32> {
        let (cx, cy) = (
            (x / self.cell).floor() as i64,
            (y / self.cell).floor() as i64,
        );
        let mut best: Option<(f64, u32)> = None;
        for i in cx - 1..=cx + 1 {
            for j in cy - 1..=cy + 1 {
                for &(px, py, id) in self.bins.get(&(i, j)).map_or(&[][..], |v| v) {
                    let d2 = (px - x).powi(2) + (py - y).powi(2);
                    if d2 <= band * band
                        && best.is_none_or(|(bd, bid)| d2 < bd || (d2 == bd && id < bid))
                    {
                        best = Some((d2, id));
                    }
                }
            }
        }
        best.map(|b| b.1)
    }
}

/// Fills `e_bend` and `e_stretch` of every ridge; returns the energy left to the facets
/// (bending, stretching).
pub fn assign(mesh: &Mesh, fields: &SheetFields, ridges: &mut [Ridge], band: f64) -> (f64, f64) {
    let samples = Samples::new(mesh, ridges, band.max(0.5));
    let mut eb = vec![0.0; ridges.len()];
    let mut es = vec![0.0; ridges.len()];
    let (mut fb, mut fs) = (0.0, 0.0);
    for (h, &[_, b, c, _]) in mesh.hinges.iter().enumerate() {
        let m = midpoint(mesh.flat, b, c);
        match samples.nearest(m[0], m[1], band) {
            Some(id) => eb[id as usize] += fields.e_hinge[h],
            None => fb += fields.e_hinge[h],
        }
    }
    for (k, &[i, j]) in mesh.bonds.iter().enumerate() {
        let m = midpoint(mesh.flat, i, j);
        match samples.nearest(m[0], m[1], band) {
            Some(id) => es[id as usize] += fields.e_bond[k],
            None => fs += fields.e_bond[k],
        }
    }
    for r in ridges.iter_mut() {
        r.e_bend = eb[r.id];
        r.e_stretch = es[r.id];
    }
    (fb, fs)
}
