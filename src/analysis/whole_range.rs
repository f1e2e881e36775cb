//! Whole-range forms of the pressure–density relation: P*(D) that reduce to the power law
//! D ~ P*^s at low density and diverge at a maximal density D_max.
//!
//! The paper verifies "a relation more general than the power law over the whole density range"
//! (after Bai, Lin, Hou & Hong 2010, whose form is not available here). crumple fits these
//! candidates, all written as ln P* = f(D) with m = 1/s the low-density exponent:
//!
//! | form | P*(D) | parameters |
//! |---|---|---|
//! | `power_law` | A·D^m | A, m (no D_max: the baseline) |
//! | `free_volume` | A·[D/(1 − D/D_max)]^m | A, m, D_max |
//! | `divergent` | A·D^m·(1 − D/D_max)^(−β) | A, m, D_max, β |
//! | `doolittle` | A·D^m·exp(b·D/(D_max − D)) | A, m, D_max, b |
//!
//! * `free_volume`: the ball's volume is an incompressible part V_sheet/D_max plus a part that
//!   follows the power law (1/D = 1/D_max + (P*/A)^(−s)): the low-density law applied to the free
//!   volume alone. It is `divergent` with β = m.
//! * `divergent`: an algebraic pole of free order β at D_max (as a hard-sphere or van der Waals
//!   equation of state near close packing).
//! * `doolittle`: an essential singularity, the free-volume form of Doolittle / Vogel–Fulcher
//!   (pressure growing as the exponential of the inverse free volume).
//!
//! Each is fitted by Levenberg–Marquardt (rmpfit, the pure-Rust port of MINPACK's CMPFIT, with
//! box constraints D_max > max D, m, β, b ≥ 0) to the residuals ln P* − f(D), from several
//! starts. The forms are compared by the corrected Akaike criterion AICc = n ln(RSS/n) + 2K +
//! 2K(K + 1)/(n − K − 1), K = k + 1 (the k shape parameters and the residual variance); the
//! lowest AICc wins and the Akaike weights exp(−ΔAICc/2)/Σ say by how much. The 95% intervals
//! are the 2.5–97.5 percentiles of `boots` refits to bootstrap resamples of the points (seeded
//! ChaCha8, reproducible).

use super::fit::alpha_of;
use super::fit::line::{bootstrap, interval};
use super::fit::lm::{levenberg_marquardt, Bound, LmOptions};
use serde::Serialize;

/// The candidate forms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Form {
    PowerLaw,
    FreeVolume,
    Divergent,
    Doolittle,
}

impl Form {
    pub const ALL: [Form; 4] = [
        Form::PowerLaw,
        Form::FreeVolume,
        Form::Divergent,
        Form::Doolittle,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Form::PowerLaw => "power_law",
            Form::FreeVolume => "free_volume",
            Form::Divergent => "divergent",
            Form::Doolittle => "doolittle",
        }
    }

    pub fn formula(self) -> &'static str {
        match self {
            Form::PowerLaw => "P* = A D^(1/s)",
            Form::FreeVolume => "P* = A [D/(1 - D/D_max)]^(1/s)",
            Form::Divergent => "P* = A D^(1/s) (1 - D/D_max)^(-beta)",
            Form::Doolittle => "P* = A D^(1/s) exp(b D/(D_max - D))",
        }
    }

    /// Number of fitted parameters (a = ln A, m = 1/s, D_max, shape).
    pub fn k(self) -> usize {
        match self {
            Form::PowerLaw => 2,
            Form::FreeVolume => 3,
            Form::Divergent | Form::Doolittle => 4,
        }
    }

    /// Name of the fourth parameter, if any.
    pub fn shape_name(self) -> Option<&'static str> {
        match self {
            Form::Divergent => Some("beta"),
            Form::Doolittle => Some("b"),
            _ => None,
        }
    }

    /// ln P* at density `d` for parameters `q` = [ln A, m, D_max, shape] (as many as `k`).
    /// Not finite for D ≥ D_max.
    pub fn ln_p(self, q: &[f64], d: f64) -> f64 {
        let (a, m) = (q[0], q[1]);
        let base = a + m * d.ln();
        match self {
            Form::PowerLaw => base,
            Form::FreeVolume => base - m * (1.0 - d / q[2]).ln(),
            Form::Divergent => base - q[3] * (1.0 - d / q[2]).ln(),
            Form::Doolittle => base + q[3] * d / (q[2] - d),
        }
    }

    /// ∂ ln P*/∂q_j at `d`.
    fn grad(self, q: &[f64], d: f64, g: &mut [f64]) {
        g[0] = 1.0;
        g[1] = d.ln();
        if self == Form::PowerLaw {
            return;
        }
        let dm = q[2];
        let u = 1.0 - d / dm; // > 0
        match self {
            Form::FreeVolume => {
                g[1] -= u.ln();
                // −m ln(1 − d/D): ∂/∂D = −m (d/D²)/u
                g[2] = -q[1] * d / (dm * dm * u);
            }
            Form::Divergent => {
                g[2] = -q[3] * d / (dm * dm * u);
                g[3] = -u.ln();
            }
            Form::Doolittle => {
                g[2] = -q[3] * d / ((dm - d) * (dm - d));
                g[3] = d / (dm - d);
            }
            Form::PowerLaw => unreachable!(),
        }
    }
}

/// A fitted form, with bootstrap intervals ([lo, hi] = 95%).
#[derive(Debug, Clone, Serialize)]
pub struct WholeRangeFit {
    pub form: Form,
    /// Fitted [ln A, m = 1/s, D_max, shape] (as many as `form.k()`).
    pub params: Vec<f64>,
    pub params_lo: Vec<f64>,
    pub params_hi: Vec<f64>,
    /// Low-density exponent s = 1/m of D ~ P*^s, and α = s/(3 − 2s).
    pub s: f64,
    pub s_lo: f64,
    pub s_hi: f64,
    pub alpha: f64,
    pub alpha_lo: f64,
    pub alpha_hi: f64,
    pub n: usize,
    /// Residual sum of squares and RMS residual in ln P*.
    pub rss: f64,
    pub rms: f64,
    pub aic: f64,
    pub aicc: f64,
    /// AICc minus the lowest AICc of the compared forms, and the Akaike weight.
    pub delta_aicc: f64,
    pub weight: f64,
    /// A parameter ended on a bound (the exponent m at 1e-3 or 1e3, D_max at max D or at its upper
    /// limit, β or b at 0): the form is then degenerate on these data, and is not drawn.
    pub at_bound: bool,
    /// Successful bootstrap refits.
    pub boots: usize,
    /// The fitted points' ranges.
    pub d_min: f64,
    pub d_max_data: f64,
    pub p_min: f64,
    pub p_max: f64,
}

impl WholeRangeFit {
    pub fn prefactor(&self) -> (f64, f64, f64) {
        (
            self.params[0].exp(),
            self.params_lo[0].exp(),
            self.params_hi[0].exp(),
        )
    }

    /// P* predicted at density `d` (NaN at or beyond D_max).
    pub fn p_star(&self, d: f64) -> f64 {
        let v = self.form.ln_p(&self.params, d).exp();
        if v.is_finite() {
            v
        } else {
            f64::NAN
        }
    }
}

/// The upper bound of D_max, as a multiple of the largest density fitted.
pub const DMAX_UPPER: f64 = 100.0;
/// Fewest points a whole-range fit needs beyond its parameter count.
pub const EXTRA_POINTS: usize = 3;

fn rss_of(form: Form, q: &[f64], pts: &[(f64, f64)]) -> f64 {
    pts.iter()
        .map(|&(d, y)| (y - form.ln_p(q, d)).powi(2))
        .sum()
}

/// OLS of y − extra(D) on ln D: (a, m).
fn linear_start(pts: &[(f64, f64)], extra: impl Fn(f64) -> f64) -> (f64, f64) {
    let n = pts.len() as f64;
    let (mx, my) = pts.iter().fold((0.0, 0.0), |(a, b), &(d, y)| {
        (a + d.ln() / n, b + (y - extra(d)) / n)
    });
    let (sxx, sxy) = pts.iter().fold((0.0, 0.0), |(a, b), &(d, y)| {
        let x = d.ln() - mx;
        (a + x * x, b + x * (y - extra(d) - my))
    });
    let m = if sxx > 0.0 { sxy / sxx } else { 1.0 };
    (my - m * mx, m)
}

/// One Levenberg–Marquardt fit from `start`; (params, rss) or None when it fails.
fn lm(form: Form, pts: &[(f64, f64)], start: &[f64]) -> Option<(Vec<f64>, f64)> {
    let dmax_data = pts.iter().map(|p| p.0).fold(f64::MIN, f64::max);
    let dlo = dmax_data * (1.0 + 1e-6);
    let dhi = dmax_data * DMAX_UPPER;
    let mut bounds = vec![Bound::FREE, Bound::between(1e-3, 1e3)];
    if form.k() >= 3 {
        bounds.push(Bound::between(dlo, dhi));
    }
    if form.k() == 4 {
        bounds.push(Bound::between(0.0, 1e3));
    }
    let mut q: Vec<f64> = start[..form.k()].to_vec();
    // Starts inside the box.
    q[1] = q[1].clamp(1e-3, 1e3);
    if form.k() >= 3 {
        q[2] = q[2].clamp(dlo * (1.0 + 1e-6), dhi);
    }
    if form.k() == 4 {
        q[3] = q[3].clamp(0.0, 1e3);
    }
    // Residuals y − ln P*(D) and their derivatives −∂ ln P*/∂q_j.
    let mut jacobian = |q: &[f64], dev: &mut [f64], derivs: &mut [Option<Vec<f64>>]| {
        let mut g = [0.0; 4];
        for (i, (r, &(d, y))) in dev.iter_mut().zip(pts).enumerate() {
            *r = y - form.ln_p(q, d);
            form.grad(q, d, &mut g);
            for (j, col) in derivs.iter_mut().enumerate() {
                if let Some(c) = col {
                    c[i] = -g[j];
                }
            }
        }
    };
    let fit = levenberg_marquardt(
        pts.len(),
        &q,
        &bounds,
        LmOptions { max_iter: 500 },
        |q, dev| {
            for (r, &(d, y)) in dev.iter_mut().zip(pts) {
                *r = y - form.ln_p(q, d);
            }
        },
        Some(&mut jacobian),
    )
    .ok()?;
    let q = fit.params;
    let rss = rss_of(form, &q, pts);
    (rss.is_finite() && q.iter().all(|v| v.is_finite())).then_some((q, rss))
}

/// Best of several starts (D_max a few multiples of the largest density; shape small and
/// large; ln A and m by linear least squares given the rest).
fn best_fit(form: Form, pts: &[(f64, f64)], hint: Option<&[f64]>) -> Option<(Vec<f64>, f64)> {
    let dmax_data = pts.iter().map(|p| p.0).fold(f64::MIN, f64::max);
    let mut starts: Vec<Vec<f64>> = Vec::new();
    if let Some(h) = hint {
        let mut h = h.to_vec();
        if form.k() >= 3 {
            h[2] = h[2].max(dmax_data * 1.001);
        }
        starts.push(h);
    }
    if form == Form::PowerLaw {
        let (a, m) = linear_start(pts, |_| 0.0);
        starts.push(vec![a, m]);
    } else {
        for f in [1.02, 1.1, 1.3, 2.0, 5.0] {
            let dm = dmax_data * f;
            let shapes: &[f64] = match form {
                Form::FreeVolume => &[0.0],
                _ => &[0.3, 1.0, 3.0],
            };
            for &sh in shapes {
                let q = match form {
                    Form::FreeVolume => {
                        // y = a + m [ln D − ln(1 − D/D_max)]: linear in the transformed density.
                        let t: Vec<(f64, f64)> =
                            pts.iter().map(|&(d, y)| (d / (1.0 - d / dm), y)).collect();
                        let (a, m) = linear_start(&t, |_| 0.0);
                        vec![a, m, dm]
                    }
                    Form::Divergent => {
                        let (a, m) = linear_start(pts, |d| -sh * (1.0 - d / dm).ln());
                        vec![a, m, dm, sh]
                    }
                    Form::Doolittle => {
                        let (a, m) = linear_start(pts, |d| sh * d / (dm - d));
                        vec![a, m, dm, sh]
                    }
                    Form::PowerLaw => unreachable!(),
                };
                starts.push(q);
            }
        }
    }
    // A hint alone is enough for a bootstrap refit when it converges.
    if hint.is_some() {
        if let Some(r) = lm(form, pts, &starts[0]) {
            return Some(r);
        }
    }
    starts
        .iter()
        .filter_map(|s| lm(form, pts, s))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// Fits every form of `forms` to `points` (P*, D) (points with P* or D not positive and finite
/// are left out) and ranks them by AICc. Forms that cannot be fitted (too few points, no
/// convergence) are left out of the result; an empty result means none could.
pub fn fit_whole_range(
    points: &[(f64, f64)],
    forms: &[Form],
    boots: usize,
    seed: u64,
) -> Vec<WholeRangeFit> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(p, d)| *p > 0.0 && *d > 0.0 && p.is_finite() && d.is_finite())
        .map(|&(p, d)| (d, p.ln()))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = pts.len();
    let mut fits: Vec<WholeRangeFit> = Vec::new();
    for &form in forms {
        let k = form.k();
        if n < k + EXTRA_POINTS {
            continue;
        }
        let Some((q, rss)) = best_fit(form, &pts, None) else {
            continue;
        };
        // Bootstrap.
        let samples: Vec<Vec<f64>> = bootstrap(&pts, boots, seed ^ (k as u64) << 32, |s| {
            let mut sample = s.to_vec();
            sample.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut distinct = sample.clone();
            distinct.dedup_by(|a, b| a.0 == b.0);
            if distinct.len() < k + 1 {
                return None;
            }
            best_fit(form, &sample, Some(&q)).map(|(qb, _)| qb)
        });
        let (params_lo, params_hi): (Vec<f64>, Vec<f64>) = (0..k)
            .map(|j| interval(samples.iter().map(|s| s[j]).collect()))
            .unzip();
        // s = 1/m: the interval of m, inverted.
        let (s, s_lo, s_hi) = (1.0 / q[1], 1.0 / params_hi[1], 1.0 / params_lo[1]);
        let kk = (k + 1) as f64;
        let nf = n as f64;
        let aic = nf * (rss / nf).max(1e-300).ln() + 2.0 * kk;
        let aicc = if nf - kk - 1.0 > 0.0 {
            aic + 2.0 * kk * (kk + 1.0) / (nf - kk - 1.0)
        } else {
            f64::INFINITY
        };
        let dmax_data = pts[n - 1].0;
        let near = |v: f64, b: f64| (v - b).abs() <= 1e-4 * b.abs().max(1e-12);
        // The exponent m = 1/s pinned at 1e-3 or 1e3 is no fit either (D flat or vertical).
        let at_bound = near(q[1], 1e-3)
            || near(q[1], 1e3)
            || (k >= 3
                && (near(q[2], dmax_data * (1.0 + 1e-6)) || near(q[2], dmax_data * DMAX_UPPER)))
            || (k == 4 && q[3] <= 1e-8);
        let (pmin, pmax) = pts.iter().fold((f64::MAX, f64::MIN), |(a, b), &(_, y)| {
            (a.min(y.exp()), b.max(y.exp()))
        });
        fits.push(WholeRangeFit {
            form,
            params: q,
            params_lo,
            params_hi,
            s,
            s_lo,
            s_hi,
            alpha: alpha_of(s),
            alpha_lo: alpha_of(s_lo),
            alpha_hi: alpha_of(s_hi),
            n,
            rss,
            rms: (rss / nf).sqrt(),
            aic,
            aicc,
            delta_aicc: 0.0,
            weight: 0.0,
            at_bound,
            boots: samples.len(),
            d_min: pts[0].0,
            d_max_data: dmax_data,
            p_min: pmin,
            p_max: pmax,
        });
    }
    let best = fits.iter().map(|f| f.aicc).fold(f64::INFINITY, f64::min);
    let total: f64 = fits
        .iter()
        .map(|f| (-(f.aicc - best) / 2.0).exp())
        .filter(|w| w.is_finite())
        .sum();
    for f in &mut fits {
        f.delta_aicc = f.aicc - best;
        f.weight = (-(f.delta_aicc) / 2.0).exp() / total;
    }
    fits.sort_by(|a, b| a.aicc.total_cmp(&b.aicc));
    fits
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::rand_core::{RngCore, SeedableRng};

    /// Standard normal from a seeded ChaCha8 (Box–Muller).
    fn normal(rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
        let u = |r: &mut rand_chacha::ChaCha8Rng| {
            ((r.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (u(rng), u(rng));
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }

    /// (P*, D) from `form` with parameters `q` at `n` densities log-spaced over [d0, d1], with
    /// Gaussian scatter of `sigma` in ln P*.
    pub fn synthetic(
        form: Form,
        q: &[f64],
        d0: f64,
        d1: f64,
        n: usize,
        sigma: f64,
        seed: u64,
    ) -> Vec<(f64, f64)> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|i| {
                let d = d0 * (d1 / d0).powf(i as f64 / (n - 1) as f64);
                let lp = form.ln_p(q, d) + sigma * normal(&mut rng);
                (lp.exp(), d)
            })
            .collect()
    }

    #[test]
    fn gradient_matches_finite_differences() {
        for (form, q) in [
            (Form::PowerLaw, vec![1.0, 4.0]),
            (Form::FreeVolume, vec![1.0, 4.0, 0.6]),
            (Form::Divergent, vec![1.0, 4.0, 0.6, 1.5]),
            (Form::Doolittle, vec![1.0, 4.0, 0.6, 0.5]),
        ] {
            let d = 0.37;
            let mut g = [0.0; 4];
            form.grad(&q, d, &mut g);
            for j in 0..form.k() {
                let h = 1e-6 * q[j].abs().max(1.0);
                let (mut a, mut b) = (q.clone(), q.clone());
                a[j] += h;
                b[j] -= h;
                let fd = (form.ln_p(&a, d) - form.ln_p(&b, d)) / (2.0 * h);
                assert!(
                    (fd - g[j]).abs() < 1e-6 * fd.abs().max(1.0),
                    "{form:?} q{j}: {fd} vs {}",
                    g[j]
                );
            }
        }
    }

    /// Each form's synthetic data (40 densities from 0.05 to 0.5, D_max = 0.55, 2% Gaussian
    /// scatter in P*), twenty noise seeds each: the fit recovers the generating parameters
    /// (within 15% every time, inside the bootstrap 95% interval at least 16 times in 20), and
    /// AICc ranks the generating form first at least 15 times in 20 and never more than 6 behind
    /// (a nested form's extra parameter lowers the RSS by chance, so not always first); the
    /// divergence of the other kind (algebraic against essential) is behind by more than 2 at
    /// least 15 times in 20.
    #[test]
    fn recovers_each_form_and_aicc_picks_it() {
        let cases = [
            (Form::PowerLaw, vec![2.0f64, 4.0]),
            (Form::FreeVolume, vec![2.0, 4.0, 0.55]),
            (Form::Divergent, vec![2.0, 4.0, 0.55, 1.2]),
            (Form::Doolittle, vec![2.0, 4.0, 0.55, 0.6]),
        ];
        for (c, (form, q)) in cases.iter().enumerate() {
            let (mut picked, mut covered, mut beaten) = (0, vec![0; q.len()], 0);
            for seed in 0..20u64 {
                let pts = synthetic(*form, q, 0.05, 0.5, 40, 0.02, 1000 * c as u64 + seed);
                let fits = fit_whole_range(&pts, &Form::ALL, 200, seed);
                assert_eq!(fits.len(), 4, "{form:?}: every form is fitted");
                assert_eq!(fits[0].delta_aicc, 0.0);
                let w: f64 = fits.iter().map(|f| f.weight).sum();
                assert!((w - 1.0).abs() < 1e-12, "weights sum to {w}");
                picked += usize::from(fits[0].form == *form);
                let rank: Vec<_> = fits.iter().map(|f| (f.form, f.delta_aicc)).collect();
                let f = fits.iter().find(|f| f.form == *form).unwrap();
                assert!(f.delta_aicc < 6.0, "{form:?} seed {seed}: {rank:?}");
                let wrong = match form {
                    Form::Divergent | Form::FreeVolume => Some(Form::Doolittle),
                    Form::Doolittle => Some(Form::Divergent),
                    Form::PowerLaw => None,
                };
                if let Some(o) = wrong {
                    let o = fits.iter().find(|f| f.form == o).unwrap();
                    beaten += usize::from(o.delta_aicc > 2.0);
                }
                for j in 0..form.k() {
                    let (v, lo, hi) = (f.params[j], f.params_lo[j], f.params_hi[j]);
                    assert!(
                        (v - q[j]).abs() < 0.15 * q[j].abs(),
                        "{form:?} seed {seed} q{j}: {v} vs {}",
                        q[j]
                    );
                    assert!(
                        lo <= v && v <= hi,
                        "{form:?} q{j}: {v} outside [{lo}, {hi}]"
                    );
                    covered[j] += usize::from(lo <= q[j] && q[j] <= hi);
                }
                assert!((f.s - 1.0 / q[1]).abs() < 0.05 / q[1]);
                assert!(f.s_lo <= f.s && f.s <= f.s_hi);
                assert!((f.alpha - f.s / (3.0 - 2.0 * f.s)).abs() < 1e-12);
                assert!(f.rms > 0.01 && f.rms < 0.03, "{form:?}: rms {}", f.rms);
                assert!(!f.at_bound, "{form:?}");
                assert!(f.boots >= 190, "{form:?}: {} refits", f.boots);
                // The fitted curve passes through the data.
                let (p, d) = pts[20];
                assert!((f.p_star(d) / p).ln().abs() < 0.1);
            }
            eprintln!(
                "{form:?}: first {picked}/20, truth inside the interval {covered:?}/20, \
                 wrong kind of divergence behind by > 2: {beaten}/20"
            );
            if *form != Form::PowerLaw {
                assert!(
                    beaten >= 15,
                    "{form:?}: the wrong kind lost by > 2 only {beaten} times"
                );
            }
            assert!(
                picked >= 15,
                "{form:?}: AICc ranked it first {picked} times in 20"
            );
            for (j, k) in covered.iter().enumerate() {
                assert!(
                    *k >= 16,
                    "{form:?} q{j}: inside the interval {k} times in 20"
                );
            }
        }
    }

    /// On a pure power law no form with a D_max is decisively better: the power law is first or
    /// less than 2 behind in at least 4 of 5 noise seeds (a divergence placed just beyond the
    /// last point, or far away as a small curvature, can fit the noise), and the free-volume
    /// form, whose divergence is tied to m, puts D_max far beyond the data (> 5 max D).
    #[test]
    fn a_pure_power_law_needs_no_divergence() {
        let mut close = 0;
        for seed in 0..5 {
            let pts = synthetic(Form::PowerLaw, &[2.0, 4.0], 0.05, 0.5, 40, 0.02, 9 + seed);
            let fits = fit_whole_range(&pts, &Form::ALL, 50, 1);
            let rank: Vec<_> = fits
                .iter()
                .map(|f| (f.form, f.delta_aicc, f.params.clone(), f.at_bound))
                .collect();
            let pl = fits.iter().find(|f| f.form == Form::PowerLaw).unwrap();
            close += usize::from(pl.delta_aicc < 2.0);
            let fv = fits.iter().find(|f| f.form == Form::FreeVolume).unwrap();
            assert!(fv.at_bound || fv.params[2] > 2.5, "{rank:?}");
        }
        assert!(
            close >= 4,
            "the power law was within 2 of the best in {close} of 5"
        );
    }

    #[test]
    fn reproducible_and_robust_to_bad_points() {
        let q = [2.0, 4.0, 0.55, 1.2];
        let mut pts = synthetic(Form::Divergent, &q, 0.05, 0.5, 30, 0.02, 5);
        let a = fit_whole_range(&pts, &Form::ALL, 100, 3);
        let b = fit_whole_range(&pts, &Form::ALL, 100, 3);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.params, y.params);
            assert_eq!(x.params_lo, y.params_lo);
        }
        // Zero, negative and non-finite points are left out.
        pts.extend([(0.0, 0.3), (-1.0, 0.2), (f64::NAN, 0.1), (1.0, 0.0)]);
        let c = fit_whole_range(&pts, &Form::ALL, 100, 3);
        assert_eq!(c[0].n, 30);
        // Too few points: nothing is fitted, nothing panics.
        assert!(fit_whole_range(&pts[..4], &[Form::Divergent], 10, 0).is_empty());
        assert!(fit_whole_range(&[], &Form::ALL, 10, 0).is_empty());
    }
}
