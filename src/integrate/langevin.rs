//! Langevin dynamics by the Grønbech-Jensen–Farago (GJF) Verlet-type integrator
//! (Mol. Phys. 111, 983, 2013), with unit masses:
//!
//! x ← x + b·dt·v + (b·dt²/2)·f + (b·dt/2)·β
//! v ← a·v + (dt/2)(a·f + f') + b·β
//!
//! a = (1 − γdt/2)/(1 + γdt/2), b = 1/(1 + γdt/2), f' the force at the new positions and β a noise
//! vector of variance 2γT·dt per component. For γ = 0 it is velocity Verlet (NVE); for T = 0 it
//! is deterministic viscous damping. GJF samples the configurational distribution exactly for
//! harmonic systems at any stable time step, and its on-site kinetic temperature is
//! T(1 − γdt/2), for every mode, independently of the mode's stiffness (BAOAB and the
//! LAMMPS-style Verlet-with-friction are biased by the stiff bond modes at dt near stability).
//!
//! GJF's on-site velocity v is what velocity Verlet conserves energy with, but its kinetic
//! temperature is biased by the stiff modes at dt near stability (by about −3% for this sheet at
//! the default dt). The "2GJ" half-step velocity u = (x_{n+1} − x_n)/(√b·dt) (Grønbech-Jensen,
//! Mol. Phys. 118, e1662506, 2020) has the exact kinetic temperature for harmonic modes at any dt:
//! crumple reports the temperature from u and the kinetic energy (for energy balances) from v.
//!
//! **Displacement limit.** A bead may move at most `max_step` per step (default 0.05, a twentieth
//! of a bond); a faster one is slowed to that (its velocity scaled with its displacement), as in
//! LAMMPS' `fix nve/limit`. In ordinary crumpling beads move ~10⁻³ per step and the limit never
//! acts; it acts in violent snap-throughs (a thick sheet held in an axisymmetric cup by the wall
//! releases ~10² energy units per bead at once), where it removes kinetic energy instead of
//! letting stiff contacts blow the integration up. Every step reports how many beads it slowed
//! (`thermo.csv` column `limited`), so no run is silently altered.
//!
//! The noise is drawn per bead per step from the counter-based generator keyed by
//! (seed, step, bead) and is uniform with the right variance, √12·U(−1/2, 1/2), as in LAMMPS'
//! `fix langevin`: the second moments, which set temperatures, are those of Gaussian noise.

use crate::par::CHUNK;
use crate::rng::Noise;
use crate::Vec3;
use rayon::prelude::*;

#[derive(Debug, Clone)]
pub struct Langevin {
    pub dt: f64,
    pub gamma: f64,
    pub temperature: f64,
    pub noise: Noise,
    /// Largest displacement of a bead in one step (`f64::INFINITY`: no limit).
    pub max_step: f64,
    /// ½Σu² of the last step (half-step 2GJ velocities).
    pub half_step_kinetic: f64,
    /// Beads slowed by the displacement limit in the last step.
    pub limited: u64,
    partial: Vec<(f64, u64)>,
}

impl Langevin {
    pub fn new(dt: f64, gamma: f64, temperature: f64, noise: Noise, max_step: f64) -> Self {
        Langevin {
            dt,
            gamma,
            temperature,
            noise,
            max_step,
            half_step_kinetic: 0.0,
            limited: 0,
            partial: Vec::new(),
        }
    }

    fn coefficients(&self) -> (f64, f64) {
        let g = 0.5 * self.gamma * self.dt;
        ((1.0 - g) / (1.0 + g), 1.0 / (1.0 + g))
    }

    /// Position update and the first part of the velocity update, from step `step` to
    /// `step + 1`, with the forces `f` of the current positions.
    pub fn first_half(&mut self, x: &mut [Vec3], v: &mut [Vec3], f: &[Vec3], step: u64) {
        let dt = self.dt;
        let (a, b) = self.coefficients();
        let sigma = (2.0 * self.gamma * self.temperature * dt).sqrt() * 12f64.sqrt();
        let thermal = sigma > 0.0;
        let noise = self.noise;
        // |Δx|² / (b dt²) = |u|².
        let u_scale = 1.0 / (b * dt * dt);
        let max2 = self.max_step * self.max_step;
        let max_step = self.max_step;
        self.partial.resize(x.len().div_ceil(CHUNK), (0.0, 0));
        x.par_chunks_mut(CHUNK)
            .zip(v.par_chunks_mut(CHUNK))
            .zip(f.par_chunks(CHUNK))
            .zip(self.partial.par_iter_mut())
            .enumerate()
            .for_each(|(c, (((xc, vc), fc), part))| {
                let mut g = thermal.then(|| noise.at(step + 1, c * CHUNK));
                let mut u2 = 0.0;
                let mut limited = 0;
                for ((xi, vi), fi) in xc.iter_mut().zip(vc.iter_mut()).zip(fc) {
                    let beta = match g.as_mut() {
                        Some(g) => {
                            let [p, q, r] = g.next3();
                            Vec3::new(p, q, r) * sigma
                        }
                        None => Vec3::ZERO,
                    };
                    let mut dx = (*vi * dt + *fi * (0.5 * dt * dt) + beta * (0.5 * dt)) * b;
                    *vi = *vi * a + *fi * (0.5 * dt * a) + beta * b;
                    let d2 = dx.length_squared();
                    if d2 > max2 {
                        let s = max_step / d2.sqrt();
                        dx *= s;
                        *vi *= s;
                        limited += 1;
                    }
                    *xi += dx;
                    u2 += dx.length_squared();
                }
                *part = (u2 * u_scale, limited);
            });
        self.half_step_kinetic = 0.5 * self.partial.iter().map(|p| p.0).sum::<f64>();
        self.limited = self.partial.iter().map(|p| p.1).sum();
    }

    /// The closing velocity update with the forces of the new positions.
    pub fn second_half(&self, v: &mut [Vec3], f: &[Vec3]) {
        let h = 0.5 * self.dt;
        v.par_iter_mut()
            .with_min_len(CHUNK)
            .zip(f.par_iter())
            .for_each(|(vi, fi)| *vi += *fi * h);
    }
}
