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
//! (`thermo.csv` column `limited`), so no run is silently altered; a run whose limit acts
//! interval after interval warns that its time step is too large (`run::LimiterWatch`).
//!
//! **Heat.** The velocity update factors into a kick, a friction-and-noise step and a kick:
//! v½ = v + (dt/2)f, v′ = a·v½ + b·β, v_{n+1} = v′ + (dt/2)f′, and the positions move by
//! x_{n+1} − x_n = dt·v̄ with v̄ = (v½ + v′)/2 = b(v + (dt/2)f + β/2). Since
//! v′ − v½ = −γ·dt·v̄ + β exactly (a Crank–Nicolson friction step), the kinetic energy the
//! middle step takes out of a bead is, exactly,
//!
//! q = ½|v½|² − ½|v′|² = γ·dt·|v̄|² − β·v̄,
//!
//! friction minus the noise's input. crumple sums it over beads and steps as the heat given to
//! the bath (`q_bath` in thermo.csv; 0 at γ = 0). With it the energy balance
//! ΔE + q_bath = W (W the work of the moving wall, see `run.rs`) holds up to velocity Verlet's own
//! error: the kicks' kinetic change against the trapezoid work −½(f + f′)·Δx differs by
//! (dt²/8)(|f′|² − |f|²), which telescopes, plus O(dt³) per step, so the mismatch over a run is
//! O(dt²) (`tests/energy_balance.rs` measures it). At T > 0 the stationary mean of q is zero
//! exactly for harmonic modes (⟨|v̄|²⟩ = 3bT per bead, the 2GJ identity above).
//!
//! The displacement limit scales v′ by s < 1: the kinetic energy it removes, ½(1 − s²)|v′|², is
//! summed separately (`q_limit`). The balance is then only approximate, because the kicks were
//! computed for the full displacement: the error of a limited bead-step is of the order of
//! (dt/2)·f·(1 − s)·v̄, comparable to what the limiter removes (docs/validation.md).
//!
//! The noise is drawn per bead per step from the counter-based generator keyed by
//! (seed, step, bead) and is uniform with the right variance, √12·U(−1/2, 1/2), as in LAMMPS'
//! `fix langevin`: the second moments, which set temperatures, are those of Gaussian noise.

use crate::par::{chunk, team_chunks, SharedMut, CHUNK};
use crate::rng::Noise;
use crate::Vec3;
use rayon::prelude::*;

/// Per-chunk sums of one step: Σ|u|², limited beads, Σ|Δx|² and Σβ·Δx before the limit (for
/// the heat), the limiter's heat.
#[derive(Debug, Clone, Copy, Default)]
struct Partial {
    u2: f64,
    limited: u64,
    dx2: f64,
    beta_dx: f64,
    limit_heat: f64,
    moved2: f64,
}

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
    /// Energy the friction and noise took out of the beads in the last step,
    /// Σ(γ·dt·|v̄|² − β·v̄) (module doc).
    pub heat: f64,
    /// Kinetic energy the displacement limit removed in the last step, Σ½(1 − s²)|v′|².
    pub limit_heat: f64,
    /// max |x − x_ref|² after the last position update, when given reference positions.
    pub moved2: f64,
    partial: Vec<Partial>,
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
            heat: 0.0,
            limit_heat: 0.0,
            moved2: 0.0,
            partial: Vec::new(),
        }
    }

    fn coefficients(&self) -> (f64, f64) {
        let g = 0.5 * self.gamma * self.dt;
        ((1.0 - g) / (1.0 + g), 1.0 / (1.0 + g))
    }

    /// Position update and the first part of the velocity update, from step `step` to
    /// `step + 1`, with the forces `f` of the current positions. With `x_ref` (as long as `x`),
    /// also the largest |x − x_ref|² of the new positions, in [`Self::moved2`] (the neighbour
    /// list's displacement check, done here while the positions are in registers).
    pub fn first_half(
        &mut self,
        x: &mut [Vec3],
        v: &mut [Vec3],
        f: &[Vec3],
        step: u64,
        x_ref: Option<&[Vec3]>,
    ) {
        let x_ref = x_ref.filter(|r| r.len() == x.len());
        let dt = self.dt;
        let (a, b) = self.coefficients();
        let sigma = (2.0 * self.gamma * self.temperature * dt).sqrt() * 12f64.sqrt();
        let thermal = sigma > 0.0;
        let noise = self.noise;
        // |Δx|² / (b dt²) = |u|².
        let u_scale = 1.0 / (b * dt * dt);
        let max2 = self.max_step * self.max_step;
        let max_step = self.max_step;
        let n = x.len();
        assert!(v.len() == n && f.len() == n);
        let chunks = n.div_ceil(CHUNK);
        self.partial.resize(chunks, Partial::default());
        let (xs, vs, ps) = (
            SharedMut(x.as_mut_ptr()),
            SharedMut(v.as_mut_ptr()),
            SharedMut(self.partial.as_mut_ptr()),
        );
        team_chunks(chunks, |c| {
            let beads = chunk(c, n);
            // SAFETY: chunk c belongs to this call only; x, v and the partials have
            // `n` and `chunks` entries.
            let (xc, vc, part) =
                unsafe { (xs.slice(beads.clone()), vs.slice(beads.clone()), ps.get(c)) };
            let fc = &f[beads];
            let mut g = thermal.then(|| noise.at(step + 1, c * CHUNK));
            let mut p = Partial::default();
            for (k, ((xi, vi), fi)) in xc.iter_mut().zip(vc.iter_mut()).zip(fc).enumerate() {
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
                // The heat q = γ·dt·|v̄|² − β·v̄ with v̄ = Δx/dt (module doc), summed as
                // Σ|Δx|² and Σβ·Δx and scaled once per step.
                p.dx2 += d2;
                if thermal {
                    p.beta_dx += beta.dot(dx);
                }
                if d2 > max2 {
                    let s = max_step / d2.sqrt();
                    // The kinetic energy removed, less what the first kick gave for the
                    // cut-off half of the displacement (module doc).
                    p.limit_heat +=
                        0.5 * (1.0 - s * s) * vi.length_squared() - 0.5 * (1.0 - s) * fi.dot(dx);
                    dx *= s;
                    *vi *= s;
                    p.limited += 1;
                }
                *xi += dx;
                p.u2 += dx.length_squared();
                if let Some(xr) = x_ref {
                    let i = c * CHUNK + k;
                    p.moved2 = p.moved2.max((*xi - xr[i]).length_squared());
                }
            }
            p.u2 *= u_scale;
            *part = p;
        });
        self.half_step_kinetic = 0.5 * self.partial.iter().map(|p| p.u2).sum::<f64>();
        self.limited = self.partial.iter().map(|p| p.limited).sum();
        // q = γ·dt·Σ|Δx/dt|² − Σβ·Δx/dt.
        let (dx2, beta_dx) = self
            .partial
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p.dx2, b + p.beta_dx));
        self.heat = self.gamma / dt * dx2 - beta_dx / dt;
        self.limit_heat = self.partial.iter().map(|p| p.limit_heat).sum();
        self.moved2 = self.partial.iter().map(|p| p.moved2).fold(0.0, f64::max);
    }

    /// The factor h of the closing velocity update v += h·f.
    pub fn kick_factor(&self) -> f64 {
        0.5 * self.dt
    }

    /// The closing velocity update with the forces of the new positions. (A run applies it in
    /// the wall's force sweep, `Model::forces_then`, with the same arithmetic.)
    pub fn second_half(&self, v: &mut [Vec3], f: &[Vec3]) {
        let h = self.kick_factor();
        v.par_iter_mut()
            .with_min_len(CHUNK)
            .zip(f.par_iter())
            .for_each(|(vi, fi)| *vi += *fi * h);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Harmonic beads (f = −k·x) under GJF: returns (E_n − E_0 + Σq, Σ γ·dt·|v̄|²) after `steps`.
    fn harmonic_balance(dt: f64, gamma: f64, temperature: f64, steps: usize) -> (f64, f64) {
        let k = 4.0;
        let n = 64;
        let mut x: Vec<Vec3> = (0..n)
            .map(|i| Vec3::new(1.0, 0.3 * i as f64 / n as f64, -0.5))
            .collect();
        let mut v = vec![Vec3::new(0.0, 0.5, 0.2); n];
        let force = |x: &[Vec3], f: &mut Vec<Vec3>| {
            f.clear();
            f.extend(x.iter().map(|p| *p * -k));
        };
        let energy = |x: &[Vec3], v: &[Vec3]| -> f64 {
            x.iter()
                .zip(v)
                .map(|(p, u)| 0.5 * k * p.length_squared() + 0.5 * u.length_squared())
                .sum()
        };
        let mut f = Vec::new();
        force(&x, &mut f);
        let mut lv = Langevin::new(dt, gamma, temperature, Noise::new(5), f64::INFINITY);
        let e0 = energy(&x, &v);
        let (mut q, mut gross) = (0.0, 0.0);
        for s in 0..steps {
            let x0 = x.clone();
            lv.first_half(&mut x, &mut v, &f, s as u64, None);
            force(&x, &mut f);
            lv.second_half(&mut v, &f);
            q += lv.heat;
            gross += x
                .iter()
                .zip(&x0)
                .map(|(a, b)| gamma * dt * ((*a - *b) / dt).length_squared())
                .sum::<f64>();
        }
        (energy(&x, &v) - e0 + q, gross)
    }

    /// At T = 0 the heat accounts for the energy lost to O(dt²): the mismatch falls by ~4 per
    /// halving of dt (for the same physical time).
    #[test]
    fn heat_closes_the_energy_balance_to_dt_squared() {
        let (m1, g1) = harmonic_balance(0.02, 0.5, 0.0, 500);
        let (m2, _) = harmonic_balance(0.01, 0.5, 0.0, 1000);
        let (m4, _) = harmonic_balance(0.005, 0.5, 0.0, 2000);
        assert!(g1 > 1.0, "nothing was dissipated: {g1}");
        assert!(m1.abs() < 1e-2 * g1, "mismatch {m1} of {g1}");
        let (r1, r2) = (m1 / m2, m2 / m4);
        eprintln!("harmonic GJF balance: mismatch {m1:.3e}, {m2:.3e}, {m4:.3e} of heat {g1:.3e}");
        assert!(
            (3.5..4.5).contains(&r1) && (3.5..4.5).contains(&r2),
            "mismatch {m1:e}, {m2:e}, {m4:e}: ratios {r1}, {r2}"
        );
    }

    /// At T > 0 friction and noise cancel on average: over a long run the net heat is a small
    /// fraction of the friction alone, and the balance still closes.
    #[test]
    fn thermal_heat_averages_out() {
        let (mismatch, gross) = harmonic_balance(0.02, 1.0, 0.5, 20_000);
        eprintln!("thermal: net mismatch {mismatch:.3e}, friction {gross:.3e}");
        assert!(gross > 100.0, "{gross}");
        assert!(mismatch.abs() < 1e-2 * gross, "{mismatch} of {gross}");
    }

    /// Without friction there is no heat, bit for bit.
    #[test]
    fn no_heat_without_friction() {
        let mut x = vec![Vec3::new(1.0, 2.0, 3.0); 10];
        let mut v = vec![Vec3::new(0.1, -0.2, 0.3); 10];
        let f = vec![Vec3::new(-1.0, 0.5, 0.0); 10];
        let mut lv = Langevin::new(0.01, 0.0, 1.0, Noise::new(1), f64::INFINITY);
        lv.first_half(&mut x, &mut v, &f, 0, None);
        assert_eq!(lv.heat, 0.0);
        assert_eq!(lv.limit_heat, 0.0);
    }

    /// The displacement reported for the neighbour list is exactly the check's own maximum,
    /// over more beads than one chunk, on several threads.
    #[test]
    fn moved_is_the_exact_largest_displacement() {
        let n = 3 * CHUNK + 5;
        let x_ref: Vec<Vec3> = (0..n).map(|i| Vec3::new(i as f64, 0.5, -1.0)).collect();
        let mut x = x_ref.clone();
        let mut v: Vec<Vec3> = (0..n)
            .map(|i| Vec3::new((i % 7) as f64 * 0.1, -((i % 5) as f64) * 0.2, 0.05))
            .collect();
        let f = vec![Vec3::new(0.3, 0.1, -0.2); n];
        let mut lv = Langevin::new(0.01, 1.0, 0.5, Noise::new(3), f64::INFINITY);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        pool.install(|| lv.first_half(&mut x, &mut v, &f, 0, Some(&x_ref)));
        let direct = x
            .iter()
            .zip(&x_ref)
            .map(|(a, b)| (*a - *b).length_squared())
            .fold(0.0, f64::max);
        assert!(direct > 0.0);
        assert_eq!(lv.moved2, direct);
    }
}
