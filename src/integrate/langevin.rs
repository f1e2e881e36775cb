//! Langevin dynamics by the BAOAB splitting (Leimkuhler & Matthews, 2013): half kick (B), half
//! drift (A), exact Ornstein–Uhlenbeck velocity update (O), half drift (A), then forces at the
//! new positions and the second half kick (B). With γ = 0 it is velocity Verlet (NVE); with
//! T = 0 the O step is pure viscous damping v ← e^(−γdt) v.
//!
//! The O step draws one noise vector per bead per step from the counter-based generator keyed
//! by (seed, step, bead). The noise is uniform with unit variance, √12·U(−1/2, 1/2), as in
//! LAMMPS' `fix langevin`: the O step then keeps the exact second moment, so ⟨E_kin⟩ = (3/2)NT.

use crate::par::CHUNK;
use crate::rng::Noise;
use crate::Vec3;
use rayon::prelude::*;

#[derive(Debug, Clone, Copy)]
pub struct Langevin {
    pub dt: f64,
    pub gamma: f64,
    pub temperature: f64,
    pub noise: Noise,
}

impl Langevin {
    /// B A O A: from step `step` to `step + 1`, with the forces `f` of the current positions.
    pub fn first_half(&self, x: &mut [Vec3], v: &mut [Vec3], f: &[Vec3], step: u64) {
        let dt = self.dt;
        let h = 0.5 * dt;
        let c1 = (-self.gamma * dt).exp();
        let c2 = ((1.0 - c1 * c1) * self.temperature).sqrt() * 12f64.sqrt();
        let thermal = c2 > 0.0;
        let damped = self.gamma > 0.0;
        let noise = self.noise;
        x.par_chunks_mut(CHUNK)
            .zip(v.par_chunks_mut(CHUNK))
            .zip(f.par_chunks(CHUNK))
            .enumerate()
            .for_each(|(c, ((xc, vc), fc))| {
                let mut g = thermal.then(|| noise.at(step + 1, c * CHUNK));
                for ((xi, vi), fi) in xc.iter_mut().zip(vc.iter_mut()).zip(fc) {
                    *vi += *fi * h;
                    *xi += *vi * h;
                    if damped {
                        *vi *= c1;
                    }
                    if let Some(g) = g.as_mut() {
                        let [a, b, d] = g.next3();
                        *vi += Vec3::new(a, b, d) * c2;
                    }
                    *xi += *vi * h;
                }
            });
    }

    /// The closing half kick with the forces of the new positions.
    pub fn second_half(&self, v: &mut [Vec3], f: &[Vec3]) {
        let h = 0.5 * self.dt;
        v.par_iter_mut().with_min_len(CHUNK).zip(f.par_iter()).for_each(|(vi, fi)| *vi += *fi * h);
    }
}
