//! Fields on the sheet that the ridge analysis reads: per hinge the signed dihedral angle θ and
//! its bending energy, per bond its stretching energy, per bead its shares of both, and per
//! triangle the curvature field the watershed floods.

use super::mesh::{Dual, Mesh};
use crate::energy::dihedral::hinge_geometry;
use crate::Vec3;
use rayon::prelude::*;

/// The model parameters the energies need (lattice constants, see [`crate::moduli`]).
#[derive(Debug, Clone, Copy)]
pub struct Moduli {
    /// Dihedral constant κ̃: a hinge stores κ̃(1 − cos(θ − θ_p)).
    pub kappa: f64,
    /// Spring constant k: a bond stores (k/2)(r − 1)².
    pub k: f64,
}

impl Moduli {
    /// The lattice constants of a set of moduli.
    pub fn of(m: &crate::moduli::Moduli) -> Moduli {
        Moduli {
            kappa: m.kappa_lattice,
            k: m.k_lattice,
        }
    }

    /// The paper's model: k_B and k_S = 32 k_B/(3h²) (Poisson ratio 1/3), on the lattice.
    pub fn paper(k_bend: f64, h: f64) -> Moduli {
        Moduli::of(&crate::moduli::Moduli::from_continuum(
            k_bend,
            crate::moduli::k_stretch_from_k_bend(k_bend, h),
            h,
        ))
    }
}

/// Per-hinge, per-bond and per-bead fields of one state.
#[derive(Debug, Clone)]
pub struct SheetFields {
    /// Signed hinge angle θ (radians, 0 when flat; a degenerate hinge has 0).
    pub theta: Vec<f64>,
    /// Bending energy of each hinge, κ̃(1 − cos(θ − θ_p)).
    pub e_hinge: Vec<f64>,
    /// Stretching energy of each bond.
    pub e_bond: Vec<f64>,
}

impl SheetFields {
    /// The fields of positions `x` on `mesh`; `theta_p` the plastic rest angles per hinge
    /// (`None`: elastic, all 0).
    pub fn new(mesh: &Mesh, x: &[Vec3], moduli: Moduli, theta_p: Option<&[f64]>) -> SheetFields {
        let (theta, e_hinge): (Vec<f64>, Vec<f64>) = mesh
            .hinges
            .par_iter()
            .enumerate()
            .map(|(h, hinge)| {
                let [a, b, c, d] = hinge.map(|k| x[k as usize]);
                match hinge_geometry(a, b, c, d) {
                    Some(g) => {
                        let tp = theta_p.map_or(0.0, |t| t[h]);
                        let (sp, cp) = tp.sin_cos();
                        (g.theta(), moduli.kappa * (1.0 - (g.cos * cp + g.sin * sp)))
                    }
                    None => (0.0, 0.0),
                }
            })
            .unzip();
        let e_bond = mesh
            .bonds
            .par_iter()
            .map(|&[i, j]| {
                let s = x[i as usize].distance(x[j as usize]) - 1.0;
                0.5 * moduli.k * s * s
            })
            .collect();
        SheetFields {
            theta,
            e_hinge,
            e_bond,
        }
    }

    /// Per bead: (bending, stretching) energy, each hinge's shared equally by its four beads and
    /// each bond's by its two, so that they sum to the totals.
    pub fn bead_energies(&self, mesh: &Mesh) -> (Vec<f64>, Vec<f64>) {
        let n = mesh.flat.len();
        let mut eb = vec![0.0; n];
        let mut es = vec![0.0; n];
        for (h, beads) in mesh.hinges.iter().enumerate() {
            for &b in beads {
                eb[b as usize] += 0.25 * self.e_hinge[h];
            }
        }
        for (k, &[i, j]) in mesh.bonds.iter().enumerate() {
            es[i as usize] += 0.5 * self.e_bond[k];
            es[j as usize] += 0.5 * self.e_bond[k];
        }
        (eb, es)
    }
}

/// Sum of a few values in ascending order: the same bits whatever order they came in.
fn canonical_sum(v: &mut [f64]) -> f64 {
    v.sort_unstable_by(f64::total_cmp);
    v.iter().sum()
}

/// The watershed's field per triangle: the mean |θ| of its hinges, then `passes` rounds of
/// averaging each triangle with its neighbours across hinges (a fold one hinge wide becomes a
/// valley-free crest a few triangles wide, so that its two sides fall into different basins).
pub fn curvature(dual: &Dual, theta: &[f64], passes: usize) -> Vec<f64> {
    let nt = dual.triangles();
    let mut f: Vec<f64> = (0..nt)
        .into_par_iter()
        .map(|t| {
            let hs = dual.hinges_of(t);
            let mut v: Vec<f64> = hs.iter().map(|&h| theta[h as usize].abs()).collect();
            if v.is_empty() {
                0.0
            } else {
                canonical_sum(&mut v) / v.len() as f64
            }
        })
        .collect();
    for _ in 0..passes {
        f = (0..nt)
            .into_par_iter()
            .map(|t| {
                let mut v: Vec<f64> = dual
                    .hinges_of(t)
                    .iter()
                    .map(|&h| f[dual.across(h, t as u32) as usize])
                    .collect();
                let k = v.len() as f64;
                (f[t] + canonical_sum(&mut v)) / (1.0 + k)
            })
            .collect();
    }
    f
}
