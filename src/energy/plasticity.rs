//! Plastic hinges: bilinear hardening of the hinge angle, as a per-hinge return map.
//!
//! State of a hinge: its plastic rest angle θ_p and its current yield angle φ_c (initially the
//! yield angle θ_y). The elastic part of the hinge angle is φ = θ − θ_p and the bending energy is
//! κ̃(1 − cos φ), so the moment is M = κ̃ sin φ ≈ κ̃ φ.
//!
//! * Elastic while |φ| ≤ φ_c: θ_p and φ_c do not change; loading and unloading follow slope κ̃.
//! * Plastic loading, |φ| > φ_c after a position update: of the excess e = |φ| − φ_c, the share
//!   (1 − s) becomes permanent and the yield angle hardens by the rest,
//!   θ_p ← θ_p + sign(φ)(1 − s)e,  φ_c ← φ_c + s·e,
//!   so that |φ| = φ_c again and dM/dθ = s·κ̃ beyond yield: with s = 1/2 the paper's "k_B halved
//!   beyond the yield angle".
//! * Unloading is elastic at the full κ̃ and leaves the rest angle θ_p; reloading in the same
//!   direction is elastic up to the previous maximum angle, where |φ| = φ_c; loading in the
//!   opposite direction yields at φ = −φ_c (isotropic hardening).
//!
//! The map is exact for any increment that is monotonic within a step, and it is applied once per
//! step, after the position update and before the forces are evaluated.

/// Parameters of the plastic law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlasticLaw {
    /// Initial yield angle θ_y (radians).
    pub yield_angle: f64,
    /// Stiffness ratio s beyond yield (1/2 in the paper).
    pub hardening: f64,
}

/// Per-hinge plastic state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlasticState {
    pub theta_p: f64,
    pub yield_now: f64,
}

/// Wraps an angle into (−π, π].
#[inline(always)]
pub fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let mut r = a % t;
    if r > std::f64::consts::PI {
        r -= t;
    } else if r <= -std::f64::consts::PI {
        r += t;
    }
    r
}

impl PlasticLaw {
    pub fn initial(&self) -> PlasticState {
        PlasticState {
            theta_p: 0.0,
            yield_now: self.yield_angle,
        }
    }

    /// Whether a hinge whose elastic angle φ = θ − θ_p has cosine `cos_phi` is surely within its
    /// yield angle φ_c = `yield_now` (< π), so that [`Self::return_map`] would leave it alone: 1 −
    /// cos is increasing on [0, π] and 1 − cos φ_c ≥ φ_c²/2 − φ_c⁴/24, so 1 − cos φ below that
    /// (less a margin far above round-off) means |φ| < φ_c. It spares the hinge loop the
    /// `atan2` of every hinge that stays elastic; the hinges near yield take the exact map.
    #[inline(always)]
    pub fn surely_elastic(cos_phi: f64, yield_now: f64) -> bool {
        let y2 = yield_now * yield_now;
        1.0 - cos_phi < 0.5 * y2 * (1.0 - y2 / 12.0) - 1e-12
    }

    /// The return map for a hinge given by sin θ, cos θ and the sine and cosine `rest` of its
    /// rest angle θ_p (what the hinge loop's lanes have): the exact map, with its `atan2`, only
    /// where [`Self::surely_elastic`] leaves a yield possible; returns whether it yielded.
    #[inline(always)]
    pub fn return_map_screened(
        &self,
        sin: f64,
        cos: f64,
        rest: (f64, f64),
        theta_p: &mut f64,
        yield_now: &mut f64,
    ) -> bool {
        let (sp, cp) = rest;
        !Self::surely_elastic(cos * cp + sin * sp, *yield_now)
            && self.return_map(sin.atan2(cos), theta_p, yield_now)
    }

    /// The return map for a hinge now at angle θ; returns whether it yielded.
    #[inline(always)]
    pub fn return_map(&self, theta: f64, theta_p: &mut f64, yield_now: &mut f64) -> bool {
        let phi = wrap(theta - *theta_p);
        let excess = phi.abs() - *yield_now;
        if excess > 0.0 {
            *theta_p += phi.signum() * (1.0 - self.hardening) * excess;
            *yield_now += self.hardening * excess;
            true
        } else {
            false
        }
    }

    /// The plastic work ∫ M dθ_p done on hinges whose yield angles are now `yield_now`, with
    /// bending stiffness `kappa` (κ̃): the energy plastic flow has dissipated, the ledger's
    /// `q_plastic`.
    ///
    /// In plastic flow the moment is M = κ̃ sin φ_c and each increment de of the excess adds
    /// (1 − s)·de to |θ_p| and s·de to φ_c, so ∫ M |dθ_p| = κ̃ (1 − s)/s ∫ sin φ_c dφ_c =
    /// κ̃ (1 − s)/s (cos θ_y − cos φ_c) per hinge, whatever the path (unloading and reloading
    /// below φ_c do no plastic work). A state function: no accumulator to checkpoint. The return
    /// map's finite increments dissipate κ̃(1 − s)e²/2 more per step of excess e (the overshoot's
    /// energy), second order in the step; at R0 = 130 the ledger closes to 6.5e-6 of the wall's
    /// work with it (docs/plasticity.md).
    pub fn plastic_work(&self, kappa: f64, yield_now: &[f64]) -> f64 {
        let s = self.hardening;
        let c_y = self.yield_angle.cos();
        kappa * (1.0 - s) / s
            * yield_now
                .iter()
                .map(|&phi_c| c_y - phi_c.cos())
                .sum::<f64>()
    }

    /// The elastic angle φ(θ) of the analytic bilinear curve for a loading history: the turning
    /// points of θ followed by the current θ (starting from a flat, virgin hinge); returns φ at
    /// the last entry. Used by tests and docs.
    pub fn analytic_elastic_angle(&self, path: &[f64]) -> f64 {
        let mut st = self.initial();
        let mut prev = 0.0;
        for &t in path {
            // Between turning points θ is monotonic: elastic until |φ| reaches φ_c, then
            // hardening at slope s.
            let phi_end = t - st.theta_p;
            if phi_end.abs() > st.yield_now && (t - prev).signum() == phi_end.signum() {
                let e = phi_end.abs() - st.yield_now;
                st.theta_p += phi_end.signum() * (1.0 - self.hardening) * e;
                st.yield_now += self.hardening * e;
            }
            prev = t;
        }
        prev - st.theta_p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wherever the screen says "surely elastic", the return map does not yield, and the
    /// screened map equals the exact one.
    #[test]
    fn surely_elastic_never_hides_a_yield() {
        let law = PlasticLaw {
            yield_angle: 10f64.to_radians(),
            hardening: 0.5,
        };
        use rand_chacha::rand_core::{RngCore, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut next = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let (mut screened, mut near) = (0, 0);
        for _ in 0..200_000 {
            let yield_now = law.yield_angle + 2.0 * next();
            let theta_p = 4.0 * (next() - 0.5);
            // Angles near the yield angle on both sides, and anywhere.
            let theta = if next() < 0.5 {
                theta_p
                    + (yield_now + 1e-6 * (next() - 0.5)) * if next() < 0.5 { 1.0 } else { -1.0 }
            } else {
                wrap(std::f64::consts::TAU * (next() - 0.5))
            };
            let (s, c) = theta.sin_cos();
            let (sp, cp) = theta_p.sin_cos();
            // The screened map does what the exact one does, state and all.
            let (mut tp0, mut yn0) = (theta_p, yield_now);
            let (mut tp1, mut yn1) = (theta_p, yield_now);
            assert_eq!(
                law.return_map(s.atan2(c), &mut tp0, &mut yn0),
                law.return_map_screened(s, c, (sp, cp), &mut tp1, &mut yn1),
                "{theta} {theta_p} {yield_now}"
            );
            assert_eq!((tp0, yn0), (tp1, yn1));
            if PlasticLaw::surely_elastic(c * cp + s * sp, yield_now) {
                screened += 1;
                let (mut tp, mut yn) = (theta_p, yield_now);
                assert!(
                    !law.return_map(s.atan2(c), &mut tp, &mut yn),
                    "{theta} {theta_p} {yield_now}"
                );
                assert_eq!((tp, yn), (theta_p, yield_now));
                near += usize::from(wrap(theta - theta_p).abs() > yield_now - 1e-4);
            }
        }
        assert!(
            screened > 20_000 && near > 0,
            "screened {screened}, near the yield {near}"
        );
    }

    /// The plastic work is what the return map takes out of the hinge's energy κ̃(1 − cos φ),
    /// step by step, along a path that loads, unloads, reverses and reloads: equal up to the
    /// overshoot term κ̃(1 − s)e²/2 per step, which halves with the step.
    #[test]
    fn plastic_work_is_the_energy_the_return_map_removes() {
        let law = PlasticLaw {
            yield_angle: 0.17,
            hardening: 0.5,
        };
        let kappa = 3.0;
        let removed = |dtheta: f64| {
            let mut st = law.initial();
            let mut theta = 0.0;
            let mut removed = 0.0;
            for (target, sign) in [(0.9, 1.0), (-0.6, -1.0), (1.1, 1.0)] {
                while (target - theta) * sign > 0.0 {
                    theta += sign * dtheta;
                    let before = (theta - st.theta_p).cos();
                    law.return_map(theta, &mut st.theta_p, &mut st.yield_now);
                    removed += kappa * ((theta - st.theta_p).cos() - before);
                }
            }
            (removed, law.plastic_work(kappa, &[st.yield_now]))
        };
        let (r1, w1) = removed(1e-3);
        let (r2, w2) = removed(5e-4);
        assert!(w1 > 0.25 * kappa, "little plastic work: {w1}");
        assert!(
            (r1 - w1).abs() < 1e-3 * w1,
            "{r1} removed, {w1} plastic work"
        );
        let ratio = (r1 - w1) / (r2 - w2);
        assert!(
            (1.8..2.2).contains(&ratio),
            "the difference does not halve: {ratio}"
        );
    }

    #[test]
    fn bilinear_loading_unloading_reloading() {
        let law = PlasticLaw {
            yield_angle: 0.2,
            hardening: 0.5,
        };
        let mut st = law.initial();
        let drive = |t: f64, st: &mut PlasticState| {
            law.return_map(t, &mut st.theta_p, &mut st.yield_now);
            t - st.theta_p
        };
        // Elastic below yield.
        assert_eq!(drive(0.15, &mut st), 0.15);
        // Load to 0.6 in small steps: φ = θ_y + s(θ − θ_y).
        let mut t = 0.15;
        while t < 0.6 {
            t += 0.001;
            drive(t, &mut st);
        }
        let phi = t - st.theta_p;
        assert!((phi - (0.2 + 0.5 * (t - 0.2))).abs() < 1e-12);
        // Unload to 0: elastic, permanent set θ_p = (1 − s)(θ_max − θ_y).
        let tmax = t;
        assert_eq!(drive(0.0, &mut st), -st.theta_p);
        assert!((st.theta_p - 0.5 * (tmax - 0.2)).abs() < 1e-12);
        // Reload: elastic up to the earlier maximum...
        assert!(!law.return_map(
            tmax - 1e-9,
            &mut st.theta_p.clone(),
            &mut st.yield_now.clone()
        ));
        // ...and yielding beyond it.
        assert!(law.return_map(
            tmax + 1e-3,
            &mut st.theta_p.clone(),
            &mut st.yield_now.clone()
        ));
    }

    #[test]
    fn one_big_step_equals_many_small_ones() {
        let law = PlasticLaw {
            yield_angle: 0.17,
            hardening: 0.5,
        };
        let mut a = law.initial();
        law.return_map(0.9, &mut a.theta_p, &mut a.yield_now);
        let mut b = law.initial();
        for k in 1..=900 {
            law.return_map(k as f64 * 0.001, &mut b.theta_p, &mut b.yield_now);
        }
        assert!((a.theta_p - b.theta_p).abs() < 1e-12);
        assert!((a.yield_now - b.yield_now).abs() < 1e-12);
    }

    #[test]
    fn wrap_range() {
        for a in [-7.0, -3.2, -1.0, 0.0, 2.0, 3.15, 9.0] {
            let w = wrap(a);
            assert!(w > -std::f64::consts::PI && w <= std::f64::consts::PI);
            assert!(((a - w) / std::f64::consts::TAU).fract().abs() < 1e-12);
        }
    }
}
