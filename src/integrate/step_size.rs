//! The adaptive time step: dt follows the stiffest bead, and the clock that adds the steps up.
//!
//! Velocity Verlet, and the GJF Langevin scheme built on it, is stable for a harmonic mode of
//! angular frequency ω while ω·dt < 2. The flat sheet's stiffest mode is bounded by
//! λ_sheet = max(6k, 32κ̃) per unit mass (`config::stability_dt`; 6k is the norm of a bead's
//! diagonal spring block, Σ over its six bonds of k·êê). A crumpled sheet adds its contacts:
//! a bead pressed by WCA neighbours and the wall has the diagonal Hessian block
//! Σ_j [U''·r̂r̂ + (U'/r)(1 − r̂r̂)], whose norm is at most
//!
//! c_i = Σ_j max(|U''(r_ij)|, |U'(r_ij)|/r_ij) + (the same for the wall, in the bead's gap),
//!
//! so the run's stiffest local frequency is estimated by λ(t) = λ_sheet + max_i c_i (the same
//! diagonal-block convention as λ_sheet), and the adaptive step is
//!
//! dt = min(dt_ceiling, θ/√λ(t), dt_move),   θ = `dynamics.adaptive_omega_dt` (default 1.2),
//!
//! dt_move the step in which a bead of the largest speed v and the largest force f would move
//! ½·max_step, v·dt + f·dt²/2 = ½·max_step (as LAMMPS's `fix dt/reset` bounds the distance
//! moved; `dynamics.max_step` is the displacement limit; no bound when the limit is off). It
//! acts in fast events — the hot transient where the initial sheet's perturbation relaxes (the
//! flat sheet has no contacts), a snap-through in the ball — which at the ceiling would run into
//! the displacement limit.
//!
//! The estimate is checked on the paper-size sheet (docs/robustness.md, "The adaptive time
//! step"; `examples/stiffness_probe.rs`): at the fixed 0.5·dt_max that run had √λ·dt = 1.72 at
//! D1 = 0.29, still stable, and went unstable from D1 ≈ 0.34 as √λ·dt approached Verlet's
//! limit, 2; at the default 0.25·dt_max it ends at D1 = 0.5 with √λ·dt = 1.30, stable. Hinges
//! are not in c_i: the triangle barrier keeps triangles from collapsing, and their stiffness did
//! not decide the failure measured. max_i is exact in any order, so dt is the same for any
//! number of threads.
//!
//! dt is re-evaluated at the start of every step that is a multiple of `adaptive_every`
//! (default 20), from the current positions and neighbour list (which holds every pair within
//! the cut-off after any force evaluation). The clock and the current dt are part of every
//! checkpoint, so a resumed run continues with the same steps.

use crate::config::Config;
use crate::energy::Model;
use crate::par::{chunk, team_map, CHUNK};
use crate::Vec3;

/// The run's time t = t0 + (step − s0)·dt; (t0, s0) move to the current step whenever dt
/// changes, so that a fixed dt gives t = step·dt exactly, as before dt could change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimClock {
    pub t0: f64,
    pub s0: u64,
    pub dt: f64,
}

impl SimClock {
    pub fn fixed(dt: f64) -> Self {
        SimClock { t0: 0.0, s0: 0, dt }
    }

    pub fn time(&self, step: u64) -> f64 {
        self.t0 + (step - self.s0) as f64 * self.dt
    }

    /// From `step` on, the time step is `dt`.
    pub fn set_dt(&mut self, step: u64, dt: f64) {
        if dt != self.dt {
            self.t0 = self.time(step);
            self.s0 = step;
            self.dt = dt;
        }
    }
}

/// The adaptive step's rule (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepSize {
    /// The largest step: the config's `dynamics.dt`.
    pub ceiling: f64,
    /// The target ω_max·dt.
    pub omega_dt: f64,
    /// Steps between two updates.
    pub every: u64,
    /// The flat sheet's stiffest mode per unit mass, max(6k, 32κ̃).
    pub lambda_sheet: f64,
    /// The displacement limit (`dynamics.max_step`; infinite when off).
    pub max_step: f64,
}

/// The fraction of the displacement limit the fastest bead may move in a step.
pub const DISPLACEMENT_FRACTION: f64 = 0.5;

impl StepSize {
    /// The rule of a resolved config; `None` when its dt is fixed.
    pub fn from_config(cfg: &Config) -> Option<Self> {
        let d = &cfg.dynamics;
        if d.adaptive_dt != Some(true) {
            return None;
        }
        let m = cfg.moduli();
        Some(StepSize {
            ceiling: d.dt.unwrap(),
            omega_dt: d.adaptive_omega_dt.unwrap(),
            every: d.adaptive_every.unwrap(),
            lambda_sheet: m.sheet_lambda(),
            max_step: match d.max_step.unwrap() {
                0.0 => f64::INFINITY,
                s => s,
            },
        })
    }

    pub fn due(&self, step: u64) -> bool {
        step.is_multiple_of(self.every)
    }

    /// The step for contacts of curvature `contacts` (max_i c_i), a largest speed `v_max` and a
    /// largest force `f_max` (unit masses).
    pub fn dt(&self, contacts: f64, v_max: f64, f_max: f64) -> f64 {
        let d = DISPLACEMENT_FRACTION * self.max_step;
        // The positive root of v·t + f·t²/2 = d, written without cancellation.
        let dt_move = if d.is_finite() {
            2.0 * d / (v_max + (v_max * v_max + 2.0 * f_max * d).sqrt())
        } else {
            f64::INFINITY
        };
        self.ceiling
            .min(self.omega_dt / (self.lambda_sheet + contacts).sqrt())
            .min(dt_move)
    }

    /// The step for the state (x, v, f) of `model` (its neighbour list current); `scratch` holds
    /// the per-chunk maxima (kept by the caller, so that the step does not allocate).
    pub fn dt_of(
        &self,
        model: &Model,
        x: &[Vec3],
        v: &[Vec3],
        f: &[Vec3],
        scratch: &mut Vec<[f64; 3]>,
    ) -> f64 {
        let [contacts, v2, f2] = stiffest_and_fastest(model, x, v, f, scratch);
        self.dt(contacts, v2.sqrt(), f2.sqrt())
    }
}

/// The largest c_i, |v_i|² and |f_i|² over the beads (module doc): the stiffest bead's contacts
/// with its WCA neighbours and the wall, the fastest bead and the largest force. The WCA
/// neighbour list must be current. On the step's thread team (`crate::par::Team`), as the force
/// sweeps: a rayon pass between them would wake a second set of threads that compete with the
/// team's spinning ones.
pub fn stiffest_and_fastest(
    model: &Model,
    x: &[Vec3],
    v: &[Vec3],
    f: &[Vec3],
    scratch: &mut Vec<[f64; 3]>,
) -> [f64; 3] {
    let n = x.len();
    scratch.resize(n.div_ceil(CHUNK), [0.0; 3]);
    // One entry per chunk of beads, the chunks spread over the team.
    team_map(scratch, |c| {
        let mut m = [0.0f64; 3];
        for i in chunk(c, n) {
            let ci = model.wca.bead_curvature(x, i) + model.wall.bead_curvature(x[i].length());
            m = [
                m[0].max(ci),
                m[1].max(v[i].length_squared()),
                m[2].max(f[i].length_squared()),
            ];
        }
        m
    });
    scratch.iter().fold([0.0; 3], |a, b| {
        [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])]
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::energy::WcaForm;

    /// The curvature bound of a pair is the larger eigenvalue magnitude of the pair's Hessian
    /// block: U'' from finite differences of the force, U'/r from the force itself.
    #[test]
    fn a_pairs_curvature_is_its_hessian_blocks_norm() {
        let f = WcaForm {
            epsilon: 148.0,
            sigma: 0.9,
        };
        let force = |r: f64| f.eval(r * r).1 * r; // −U'(r)
        for r in [0.85, 0.9, 0.95, 1.0] {
            let d = 1e-6;
            let upp = -(force(r + d) - force(r - d)) / (2.0 * d);
            let up_over_r = -force(r) / r;
            let want = upp.abs().max(up_over_r.abs());
            let got = f.curvature(r * r);
            assert!((got - want).abs() < 1e-6 * want, "r = {r}: {got} vs {want}");
        }
    }

    #[test]
    fn the_clock_adds_the_steps_up() {
        let mut c = SimClock::fixed(0.5);
        assert_eq!(c.time(10), 5.0);
        c.set_dt(10, 0.25);
        assert_eq!((c.time(10), c.time(14)), (5.0, 6.0));
        c.set_dt(12, 0.25);
        assert_eq!(c.s0, 10, "an unchanged dt leaves the clock as it is");
    }

    #[test]
    fn the_step_is_the_ceiling_without_contacts_and_falls_as_they_stiffen() {
        let s = StepSize {
            ceiling: 0.004,
            omega_dt: 1.2,
            every: 20,
            lambda_sheet: 79_000.0,
            max_step: 0.05,
        };
        assert_eq!(s.dt(0.0, 0.0, 0.0), 0.004);
        let dense = s.dt(5.0 * 79_000.0, 0.1, 1.0);
        assert_eq!(dense, 1.2 / (6.0f64 * 79_000.0).sqrt());
        assert!(s.dt(10.0 * 79_000.0, 0.1, 1.0) < dense);
        // A fast or strongly pushed bead moves ½·max_step in the step.
        for (v, f) in [(10.0, 0.0), (0.0, 5000.0), (4.0, 2000.0)] {
            let t = s.dt(0.0, v, f);
            let moved = v * t + 0.5 * f * t * t;
            assert!((moved - 0.025).abs() < 1e-15, "v {v} f {f}: {moved}");
        }
        let unlimited = StepSize {
            max_step: f64::INFINITY,
            ..s
        };
        assert_eq!(unlimited.dt(0.0, 10.0, 5000.0), 0.004, "no limit, no bound");
    }
}
