//! The impenetrable spherical wall: a sphere of radius R centred at the origin; each bead feels
//! the WCA form in its gap d = R − |r| (σ_w = h/2 by default). The wall pressure is the sum of
//! the beads' normal forces on the wall over its area, P = Σ(−U'(d)) / (4πR²) = −∂E_wall/∂V.

use super::{EnergyTerm, Fault, WcaForm};
use crate::par::{chunk, det_sum, team_chunks, SharedMut, CHUNK};
use crate::sheet::Topology;
use crate::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Debug, Clone)]
pub struct Wall {
    pub form: WcaForm,
    pub radius: f64,
    /// Σ(−U'(d)) of the last force evaluation: the total normal force on the wall.
    pub normal_force: f64,
    partial: Vec<f64>,
}

impl Wall {
    pub fn new(form: WcaForm, radius: f64) -> Self {
        Wall {
            form,
            radius,
            normal_force: 0.0,
            partial: Vec::new(),
        }
    }

    /// Pressure of the last force evaluation.
    pub fn last_pressure(&self) -> f64 {
        self.normal_force / (4.0 * std::f64::consts::PI * self.radius * self.radius)
    }

    /// (energy, −U'(d)) of a bead at distance r from the centre; zero outside the cut-off.
    #[inline(always)]
    fn eval(&self, r: f64) -> (f64, f64) {
        let d = self.radius - r;
        if d < self.form.cutoff() {
            let (e, f_over_d) = self.form.eval(d * d);
            (e, f_over_d * d)
        } else {
            (0.0, 0.0)
        }
    }

    /// The norm of the wall's 3×3 Hessian block at a bead at distance r from the centre,
    /// max(|U''(d)|, |U'(d)|/r) with d = R − r (zero outside the cut-off), for the time-step
    /// bound (`integrate::step_size`).
    #[inline]
    pub fn bead_curvature(&self, r: f64) -> f64 {
        let d = self.radius - r;
        if d < self.form.cutoff() && d > 0.0 {
            let (upp, up_over_d) = self.form.second_derivatives(d * d);
            upp.abs().max((up_over_d * d / r).abs())
        } else {
            0.0
        }
    }

    /// Instantaneous wall pressure of positions x.
    pub fn pressure(&self, x: &[Vec3]) -> f64 {
        let fsum = det_sum(x.len(), |i| self.eval(x[i].length()).1);
        fsum / (4.0 * std::f64::consts::PI * self.radius * self.radius)
    }

    /// Adds the wall forces and records the total normal force (deterministically summed).
    pub fn add_forces_checked(&mut self, x: &[Vec3], f: &mut [Vec3]) -> Result<(), Fault> {
        self.add_forces_then(x, f, None)
    }

    /// As [`Self::add_forces_checked`], and then, with `kick = (v, h)`, v += h·f for every bead
    /// with its final force: the wall is the last term of a step's forces, so the integrator's
    /// closing half kick rides on this sweep instead of a pass of its own (the same arithmetic
    /// as `Langevin::second_half`).
    pub fn add_forces_then(
        &mut self,
        x: &[Vec3],
        f: &mut [Vec3],
        kick: Option<(&mut [Vec3], f64)>,
    ) -> Result<(), Fault> {
        let kick = kick.map(|(v, h)| {
            assert_eq!(v.len(), f.len());
            (SharedMut(v.as_mut_ptr()), h)
        });
        let bad = AtomicUsize::new(usize::MAX);
        self.partial.resize(x.len().div_ceil(CHUNK), 0.0);
        let mut partial = std::mem::take(&mut self.partial);
        let me = &*self;
        // Beads well inside R − r_c feel nothing: one compare of |r|² instead of a square root
        // (the margin keeps every bead the exact test would give a force on the slow path).
        let inner = self.radius - self.form.cutoff();
        let skip2 = if inner > 0.0 {
            (inner * (1.0 - 1e-12)).powi(2)
        } else {
            -1.0
        };
        let n = x.len();
        assert_eq!(f.len(), n);
        let chunks = n.div_ceil(CHUNK);
        let (fs, ps) = (SharedMut(f.as_mut_ptr()), SharedMut(partial.as_mut_ptr()));
        team_chunks(chunks, |c| {
            // SAFETY: chunk c belongs to this call only; f has n entries, the partials
            // `chunks`.
            let (fc, part) = unsafe { (fs.slice(chunk(c, n)), ps.get(c)) };
            let mut sum = 0.0;
            for (k, fi) in fc.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let r2 = x[i].length_squared();
                if r2 >= skip2 {
                    let r = r2.sqrt();
                    if r < me.radius {
                        let (_, fn_) = me.eval(r);
                        if fn_ != 0.0 {
                            // Pushes toward the centre.
                            *fi -= x[i] * (fn_ / r);
                            sum += fn_;
                        }
                    } else {
                        bad.fetch_min(i, Ordering::Relaxed);
                    }
                }
                if let Some((v, h)) = kick {
                    // SAFETY: bead i belongs to this chunk only; v has f's length.
                    unsafe { *v.get(i) += *fi * h };
                }
            }
            *part = sum;
        });
        self.normal_force = partial.iter().sum();
        self.partial = partial;
        match bad.into_inner() {
            usize::MAX => Ok(()),
            bead if !x[bead].is_finite() => Err(Fault::NonFinite { bead }),
            bead => Err(Fault::Escaped {
                bead,
                r: x[bead].length(),
            }),
        }
    }
}

impl EnergyTerm for Wall {
    fn name(&self) -> &'static str {
        "wall"
    }

    fn energy(&self, _topo: &Topology, x: &[Vec3]) -> f64 {
        det_sum(x.len(), |i| self.eval(x[i].length()).0)
    }

    fn add_forces(&self, _topo: &Topology, x: &[Vec3], f: &mut [Vec3]) {
        let _ = self.clone().add_forces_checked(x, f);
    }

    fn add_bead_energies(&self, _topo: &Topology, x: &[Vec3], e: &mut [f64]) {
        e.par_iter_mut()
            .enumerate()
            .for_each(|(i, ei)| *ei += self.eval(x[i].length()).0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::energy::testing::*;
    use crate::sheet::Sheet;
    use proptest::prelude::*;

    fn pressed(seed: u64) -> (Sheet, Vec<Vec3>, Wall) {
        let s = Sheet::disc(3.5);
        let x = crate::system::jiggled(&s.flat, 0.3, seed);
        let rmax = x.iter().map(|p| p.length()).fold(0.0, f64::max);
        let wall = Wall::new(
            WcaForm {
                epsilon: 3.0,
                sigma: 0.45,
            },
            rmax + 0.3,
        );
        (s, x, wall)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        #[test]
        fn forces_are_minus_gradient(seed in 0u64..1000) {
            let (s, x, wall) = pressed(seed);
            prop_assert!(wall.energy(&s.topology, &x) > 0.0);
            prop_assert_eq!(check_term(&wall, &s.topology, &x, 1e-7), Ok(()));
        }

        /// P = −∂E_wall/∂V on a frozen configuration.
        #[test]
        fn pressure_is_minus_volume_derivative(seed in 0u64..1000) {
            let (s, x, mut wall) = pressed(seed);
            let p = wall.pressure(&x);
            let r = wall.radius;
            let dr = 1e-6;
            let vol = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
            wall.radius = r + dr;
            let ep = wall.energy(&s.topology, &x);
            wall.radius = r - dr;
            let em = wall.energy(&s.topology, &x);
            let fd = -(ep - em) / (vol(r + dr) - vol(r - dr));
            prop_assert!(p > 0.0);
            let mut f = vec![Vec3::ZERO; x.len()];
            wall.radius = r;
            wall.add_forces_checked(&x, &mut f).unwrap();
            prop_assert!((wall.last_pressure() - p).abs() <= 1e-12 * p);
            prop_assert!((fd - p).abs() < 1e-6 * p, "{} vs {}", fd, p);
        }
    }

    #[test]
    fn bead_outside_is_a_fault() {
        let (_, mut x, mut wall) = pressed(1);
        x[3] = Vec3::new(wall.radius + 0.1, 0.0, 0.0);
        let mut f = vec![Vec3::ZERO; x.len()];
        assert!(matches!(
            wall.add_forces_checked(&x, &mut f),
            Err(Fault::Escaped { bead: 3, .. })
        ));
    }
}
