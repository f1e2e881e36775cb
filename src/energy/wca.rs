//! Weeks–Chandler–Andersen self-avoidance: 4ε[(σ/r)¹² − (σ/r)⁶] + ε for r < 2^(1/6)σ, between
//! every pair of beads not joined by a bond. Pairs come from a Verlet list (`crate::neighbor`);
//! each bead sums its own pair forces over its sorted list (a full list: every pair is evaluated
//! twice, once per bead, in exchange for a deterministic, atomics-free parallel loop).

use super::{EnergyTerm, Fault};
use crate::neighbor::NeighborList;
use crate::par::{det_sum, weighted_piece, SharedMut, Team};
use crate::sheet::Topology;
use crate::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// The cost of visiting a bead in the pair loop, besides its pairs, in pairs (for the split of
/// the loop between threads).
const BEAD_COST_IN_PAIRS: usize = 2;

/// 2^(1/6), where the Lennard-Jones force vanishes (a constant: `powf` in a hot loop costs more
/// than the rest of a triangle's barrier test).
pub const TWO_POW_SIXTH: f64 = 1.122_462_048_309_373;

/// The WCA functional form, shared by the pair term and the wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WcaForm {
    pub epsilon: f64,
    pub sigma: f64,
}

impl WcaForm {
    /// Cut-off 2^(1/6)σ, where the force and the shifted energy vanish.
    #[inline(always)]
    pub fn cutoff(&self) -> f64 {
        TWO_POW_SIXTH * self.sigma
    }

    /// (energy, −(dU/dr)/r) at squared distance r2 (< cutoff²).
    #[inline(always)]
    pub fn eval(&self, r2: f64) -> (f64, f64) {
        let s2 = self.sigma * self.sigma / r2;
        let s6 = s2 * s2 * s2;
        let s12 = s6 * s6;
        let e = 4.0 * self.epsilon * (s12 - s6) + self.epsilon;
        let f_over_r = 24.0 * self.epsilon * (2.0 * s12 - s6) / r2;
        (e, f_over_r)
    }

    /// (U''(r), U'(r)/r) at squared distance r2 (< cutoff²), for the time-step bound
    /// (`integrate::step_size`).
    #[inline(always)]
    pub fn second_derivatives(&self, r2: f64) -> (f64, f64) {
        let s2 = self.sigma * self.sigma / r2;
        let s6 = s2 * s2 * s2;
        let s12 = s6 * s6;
        let upp = 24.0 * self.epsilon * (26.0 * s12 - 7.0 * s6) / r2;
        let up_over_r = -24.0 * self.epsilon * (2.0 * s12 - s6) / r2;
        (upp, up_over_r)
    }

    /// The larger of |U''(r)| and |U'(r)|/r: the norm of the pair's 3×3 Hessian block
    /// U''·r̂r̂ + (U'/r)(1 − r̂r̂).
    #[inline(always)]
    pub fn curvature(&self, r2: f64) -> f64 {
        let (upp, up_over_r) = self.second_derivatives(r2);
        upp.abs().max(up_over_r.abs())
    }
}

#[derive(Debug, Clone)]
pub struct Wca {
    pub form: WcaForm,
    pub nlist: NeighborList,
    /// A pair closer than `overlap_limit`·σ is a fault.
    pub overlap_limit: f64,
}

impl Wca {
    pub fn new(form: WcaForm, skin: f64, overlap_limit: f64) -> Self {
        Wca {
            form,
            nlist: NeighborList::new(form.cutoff(), skin),
            overlap_limit,
        }
    }

    #[inline(always)]
    fn bead_energy(&self, x: &[Vec3], i: usize) -> f64 {
        let rc2 = self.form.cutoff().powi(2);
        let mut e = 0.0;
        for &j in self.nlist.neighbors(i) {
            let r2 = (x[i] - x[j as usize]).length_squared();
            if r2 < rc2 {
                e += self.form.eval(r2).0;
            }
        }
        0.5 * e
    }

    /// Σ over bead i's pairs within the cut-off of [`WcaForm::curvature`]: the norm of the
    /// diagonal block of the WCA Hessian at bead i, bounded by the block norms. The list must be
    /// current (as after any force evaluation: it holds every pair within the cut-off).
    #[inline]
    pub fn bead_curvature(&self, x: &[Vec3], i: usize) -> f64 {
        let rc2 = self.form.cutoff().powi(2);
        let mut c = 0.0;
        for &j in self.nlist.neighbors(i) {
            let r2 = (x[i] - x[j as usize]).length_squared();
            if r2 < rc2 {
                c += self.form.curvature(r2);
            }
        }
        c
    }

    /// Adds the pair forces to `f`; the first overlap below the limit is a fault.
    pub fn add_forces_checked(
        &self,
        _topo: &Topology,
        x: &[Vec3],
        f: &mut [Vec3],
    ) -> Result<(), Fault> {
        self.pair_forces::<true>(x, f)
    }

    /// As [`Self::add_forces_checked`], but overwriting `f` with the pair forces (the first
    /// term of a step's force evaluation).
    pub fn set_forces_checked(&self, x: &[Vec3], f: &mut [Vec3]) -> Result<(), Fault> {
        self.pair_forces::<false>(x, f)
    }

    fn pair_forces<const ADD: bool>(&self, x: &[Vec3], f: &mut [Vec3]) -> Result<(), Fault> {
        let form = self.form;
        let rc2 = form.cutoff().powi(2);
        let lim2 = (self.overlap_limit * form.sigma).powi(2);
        // Packed (bead, partner) of the first overlap found, u64::MAX if none.
        let bad = AtomicU64::new(u64::MAX);
        // Each piece is a contiguous stretch of beads holding about its share of the pairs
        // (a crumpled ball's contacts gather in layers, so equal bead counts are unequal work);
        // a bead costs about as much as two pairs besides its pairs.
        let n = x.len();
        assert_eq!(f.len(), n);
        let fs = SharedMut(f.as_mut_ptr());
        let nl = &self.nlist;
        let team = Team::current();
        team.run(|piece| {
            let beads = weighted_piece(
                n,
                |k| (nl.offset(k) + BEAD_COST_IN_PAIRS * k) as u64,
                piece,
                team.pieces(),
            );
            let first = beads.start;
            // SAFETY: the pieces' stretches are disjoint and inside f.
            let fc = unsafe { fs.slice(beads) };
            for (k, fi) in fc.iter_mut().enumerate() {
                let i = first + k;
                let xi = x[i];
                let mut acc = Vec3::ZERO;
                for &j in nl.neighbors(i) {
                    let d = xi - x[j as usize];
                    let r2 = d.length_squared();
                    if r2 < rc2 {
                        if r2 < lim2 {
                            bad.fetch_min(((i as u64) << 32) | j as u64, Ordering::Relaxed);
                        }
                        acc += d * form.eval(r2).1;
                    }
                }
                if ADD {
                    *fi += acc;
                } else {
                    *fi = acc;
                }
            }
        });
        match bad.into_inner() {
            u64::MAX => Ok(()),
            p => {
                let (i, j) = ((p >> 32) as usize, (p & 0xffff_ffff) as usize);
                Err(Fault::Overlap {
                    i,
                    j,
                    r: x[i].distance(x[j]),
                })
            }
        }
    }
}

impl EnergyTerm for Wca {
    fn name(&self) -> &'static str {
        "wca"
    }

    fn energy(&self, _topo: &Topology, x: &[Vec3]) -> f64 {
        det_sum(x.len(), |i| self.bead_energy(x, i))
    }

    fn add_forces(&self, topo: &Topology, x: &[Vec3], f: &mut [Vec3]) {
        let _ = self.add_forces_checked(topo, x, f);
    }

    fn add_bead_energies(&self, _topo: &Topology, x: &[Vec3], e: &mut [f64]) {
        e.par_iter_mut()
            .enumerate()
            .for_each(|(i, ei)| *ei += self.bead_energy(x, i));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::energy::testing::*;
    use crate::sheet::Sheet;
    use proptest::prelude::*;

    /// Two beads: exact energy and force, zero beyond the cut-off.
    #[test]
    fn single_pair() {
        let form = WcaForm {
            epsilon: 2.0,
            sigma: 0.9,
        };
        let rc = form.cutoff();
        let (e, f) = form.eval((rc * 0.999999999).powi(2));
        assert!(e.abs() < 1e-7 && f.abs() < 1e-6);
        let r: f64 = 0.85;
        let (e, f) = form.eval(r * r);
        let sr6 = (0.9 / r).powi(6);
        assert!((e - (4.0 * 2.0 * (sr6 * sr6 - sr6) + 2.0)).abs() < 1e-12);
        let h = 1e-6;
        let de = (form.eval((r + h).powi(2)).0 - form.eval((r - h).powi(2)).0) / (2.0 * h);
        assert!((f * r + de).abs() < 1e-5 * de.abs());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        #[test]
        fn forces_are_minus_gradient(seed in 0u64..1000) {
            // A sheet folded onto itself: layers 0.95 apart, displaced at random.
            let s = Sheet::disc(3.5);
            let mut x = s.flat.clone();
            for p in &mut x {
                if p.x > 0.2 {
                    *p = Vec3::new(-p.x + 0.4, p.y + 0.3, 0.8);
                }
            }
            let x = crate::system::jiggled(&x, 0.08, seed);
            let mut t = Wca::new(WcaForm { epsilon: 1.5, sigma: 0.9 }, 0.4, 0.0);
            t.nlist.build(&s.topology, &x);
            prop_assert!(t.energy(&s.topology, &x) > 0.0);
            prop_assert_eq!(check_term(&t, &s.topology, &x, 1e-7), Ok(()));
        }
    }

    #[test]
    fn flat_sheet_beads_do_not_interact() {
        let s = Sheet::disc(5.5);
        let mut t = Wca::new(
            WcaForm {
                epsilon: 1.0,
                sigma: 0.9,
            },
            0.3,
            0.5,
        );
        t.nlist.build(&s.topology, &s.flat);
        assert_eq!(t.energy(&s.topology, &s.flat), 0.0);
    }
}

#[cfg(test)]
mod cutoff_tests {
    #[test]
    fn two_pow_sixth_is_the_force_zero() {
        assert_eq!(super::TWO_POW_SIXTH, 2f64.powf(1.0 / 6.0));
    }
}
