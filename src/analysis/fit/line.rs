//! Ordinary least squares of a line, its R², and the bootstrap shared by the fits of this module.
//!
//! The bootstrap resamples the fitted points with replacement, `n` draws of
//! `next_u64() % n` per resample from a ChaCha8 generator seeded by the caller, so that every
//! interval is reproducible for a seed; an interval is the 2.5–97.5 percentile range of the
//! refits ([`percentile`]: the order statistic at the rounded rank q·(m − 1)).
//!
//! [`fit_line`] and [`fit_power`] fit scattered points (per-ridge energies against lengths,
//! exponents across snapshots) with such intervals.

use super::Estimate;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Least squares of y on x: (slope, intercept, RMS residual). The slope is NaN when every x is
/// the same.
pub(crate) fn line(pts: &[(f64, f64)]) -> (f64, f64, f64) {
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x / n, b + y / n));
    let (sxx, sxy) = pts.iter().fold((0.0, 0.0), |(a, b), &(x, y)| {
        (a + (x - mx) * (x - mx), b + (x - mx) * (y - my))
    });
    let slope = if sxx > 0.0 { sxy / sxx } else { f64::NAN };
    let icpt = my - slope * mx;
    let rms = (pts
        .iter()
        .map(|&(x, y)| (y - icpt - slope * x).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    (slope, icpt, rms)
}

/// The fraction of the variance of y that the line (slope, intercept) explains (0 when y does
/// not vary).
pub(crate) fn r_squared(pts: &[(f64, f64)], slope: f64, icpt: f64) -> f64 {
    let n = pts.len() as f64;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let tot: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    let res: f64 = pts
        .iter()
        .map(|&(x, y)| (y - icpt - slope * x).powi(2))
        .sum();
    if tot > 0.0 {
        1.0 - res / tot
    } else {
        0.0
    }
}

/// The seeded generator of the bootstrap resamples.
pub(crate) struct Resampler {
    rng: ChaCha8Rng,
}

impl Resampler {
    pub(crate) fn new(seed: u64) -> Resampler {
        Resampler {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// `items.len()` items drawn from `items` with replacement (empty for no items).
    pub(crate) fn sample<T: Copy>(&mut self, items: &[T]) -> Vec<T> {
        let n = items.len() as u64;
        (0..items.len())
            .map(|_| items[(self.rng.next_u64() % n) as usize])
            .collect()
    }
}

/// `f` of each of `boots` resamples of `items` (drawn in order from one generator seeded by
/// `seed`), keeping the results that are `Some`. A refused resample still uses its draws, so the
/// k-th resample does not depend on the fate of the earlier ones.
pub(crate) fn bootstrap<T: Copy, R>(
    items: &[T],
    boots: usize,
    seed: u64,
    mut f: impl FnMut(&[T]) -> Option<R>,
) -> Vec<R> {
    let mut rs = Resampler::new(seed);
    (0..boots)
        .filter_map(|_| {
            let sample = rs.sample(items);
            f(&sample)
        })
        .collect()
}

/// The q-quantile of sorted values: the value at rank round(q·(m − 1)); NaN when empty.
pub(crate) fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        f64::NAN
    } else {
        sorted[((q * (sorted.len() - 1) as f64).round() as usize).min(sorted.len() - 1)]
    }
}

/// The 95% percentile interval (2.5%, 97.5%) of values in any order (NaNs for none).
pub(crate) fn interval(mut values: Vec<f64>) -> (f64, f64) {
    values.sort_by(f64::total_cmp);
    (percentile(&values, 0.025), percentile(&values, 0.975))
}

/// A least-squares line y = slope·x + intercept, with bootstrap 95% intervals.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LineFit {
    pub slope: Estimate,
    pub intercept: Estimate,
    /// Points fitted.
    pub n: usize,
    /// RMS residual in y.
    pub rms: f64,
    /// Fraction of the variance of y the line explains.
    pub r2: f64,
}

impl LineFit {
    /// exp(intercept) with its interval: the prefactor c of y = c·x^γ after [`fit_power`].
    pub fn prefactor(&self) -> Estimate {
        Estimate {
            value: self.intercept.value.exp(),
            lo: self.intercept.lo.exp(),
            hi: self.intercept.hi.exp(),
        }
    }
}

/// Ordinary least squares of y on x over `points` (those with a non-finite coordinate are left
/// out). The intervals are the 2.5–97.5 percentiles of the slopes and intercepts of `boots`
/// refits to resamples of the points (seeded by `seed`, reproducible); resamples whose x are all
/// equal are skipped, and with `boots` = 0 the bounds are NaN. `None` with fewer than 3 distinct
/// x.
pub fn fit_line(points: &[(f64, f64)], boots: usize, seed: u64) -> Option<LineFit> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let mut xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    if xs.len() < 3 {
        return None;
    }
    let (slope, icpt, rms) = line(&pts);
    if !(slope.is_finite() && icpt.is_finite()) {
        return None;
    }
    let refits: Vec<(f64, f64)> = bootstrap(&pts, boots, seed, |s| {
        let (b, a, _) = line(s);
        (b.is_finite() && a.is_finite()).then_some((b, a))
    });
    let (s_lo, s_hi) = interval(refits.iter().map(|r| r.0).collect());
    let (i_lo, i_hi) = interval(refits.iter().map(|r| r.1).collect());
    Some(LineFit {
        slope: Estimate {
            value: slope,
            lo: s_lo,
            hi: s_hi,
        },
        intercept: Estimate {
            value: icpt,
            lo: i_lo,
            hi: i_hi,
        },
        n: pts.len(),
        rms,
        r2: r_squared(&pts, slope, icpt),
    })
}

/// The power law y = c·x^γ: [`fit_line`] of ln y on ln x, points with x or y not positive and
/// finite left out. The slope is γ, the intercept ln c ([`LineFit::prefactor`] gives c), `rms`
/// and `r2` are in ln y.
pub fn fit_power(points: &[(f64, f64)], boots: usize, seed: u64) -> Option<LineFit> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|&(x, y)| (x.ln(), y.ln()))
        .collect();
    fit_line(&logs, boots, seed)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Standard normal from a seeded ChaCha8 (Box–Muller).
    pub(crate) fn normal(rng: &mut ChaCha8Rng) -> f64 {
        let u = |r: &mut ChaCha8Rng| ((r.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
        let (a, b) = (u(rng), u(rng));
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }

    #[test]
    fn an_exact_line_is_recovered_exactly() {
        let pts: Vec<(f64, f64)> = (0..10).map(|k| (k as f64, 2.5 * k as f64 - 1.0)).collect();
        let f = fit_line(&pts, 100, 3).unwrap();
        assert!((f.slope.value - 2.5).abs() < 1e-12);
        assert!((f.intercept.value + 1.0).abs() < 1e-12);
        assert!(f.rms < 1e-12 && (f.r2 - 1.0).abs() < 1e-12);
        assert_eq!(f.n, 10);
        // Every resample lies on the same line.
        assert!((f.slope.lo - 2.5).abs() < 1e-9 && (f.slope.hi - 2.5).abs() < 1e-9);
    }

    /// y = 3 x^γ with 10% log-normal scatter, twenty noise seeds: γ within 0.05, the truth inside
    /// the 95% interval at least 16 times in 20, and the same seed gives the same fit.
    #[test]
    fn a_noisy_power_law_recovers_its_exponent() {
        let gamma = 1.7;
        let mut covered = 0;
        for seed in 0..20u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
            let pts: Vec<(f64, f64)> = (0..60)
                .map(|k| {
                    let x = 0.5 * 1.08f64.powi(k);
                    (x, 3.0 * x.powf(gamma) * (0.1 * normal(&mut rng)).exp())
                })
                .collect();
            let f = fit_power(&pts, 300, seed).unwrap();
            assert!(
                (f.slope.value - gamma).abs() < 0.05,
                "seed {seed}: γ = {}",
                f.slope.value
            );
            assert!(f.slope.lo <= f.slope.value && f.slope.value <= f.slope.hi);
            assert!(f.rms > 0.05 && f.rms < 0.15, "rms {}", f.rms);
            let c = f.prefactor();
            assert!(c.lo <= c.value && c.value <= c.hi && (c.value / 3.0).ln().abs() < 0.15);
            covered += usize::from(f.slope.lo <= gamma && gamma <= f.slope.hi);
            assert_eq!(fit_power(&pts, 300, seed).unwrap(), f, "reproducible");
        }
        assert!(covered >= 16, "γ inside the interval {covered} times in 20");
    }

    #[test]
    fn degenerate_points_give_none() {
        assert!(fit_line(&[], 10, 0).is_none());
        // Constant x, or only two distinct x.
        assert!(fit_line(&[(1.0, 1.0), (1.0, 2.0), (1.0, 3.0)], 10, 0).is_none());
        assert!(fit_line(&[(1.0, 1.0), (2.0, 2.0), (1.0, 3.0), (2.0, 0.0)], 10, 0).is_none());
        // NaN and infinite points are left out.
        let nan = [(f64::NAN, 1.0), (1.0, f64::NAN), (f64::INFINITY, 2.0)];
        assert!(fit_line(&nan, 10, 0).is_none());
        let mut pts = vec![(1.0, 2.0), (2.0, 4.0), (3.0, 6.0)];
        pts.extend(nan);
        let f = fit_line(&pts, 10, 0).unwrap();
        assert_eq!(f.n, 3);
        assert!((f.slope.value - 2.0).abs() < 1e-12);
        // fit_power leaves out non-positive points.
        assert!(fit_power(&[(0.0, 1.0), (-1.0, 1.0), (2.0, -1.0), (3.0, 0.0)], 10, 0).is_none());
        // Constant y: a flat line explaining nothing.
        let flat = fit_line(&[(1.0, 5.0), (2.0, 5.0), (3.0, 5.0)], 10, 0).unwrap();
        assert_eq!((flat.slope.value, flat.r2), (0.0, 0.0));
    }

    #[test]
    fn the_bootstrap_is_reproducible_and_seeded() {
        let items: Vec<u32> = (0..50).collect();
        let a = bootstrap(&items, 5, 9, |s| Some(s.to_vec()));
        let b = bootstrap(&items, 5, 9, |s| Some(s.to_vec()));
        let c = bootstrap(&items, 5, 10, |s| Some(s.to_vec()));
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.iter().all(|s| s.len() == 50 && s.iter().all(|v| *v < 50)));
        // A refused resample does not shift the next one.
        let mut k = 0;
        let d = bootstrap(&items, 5, 9, |s| {
            k += 1;
            (k % 2 == 0).then(|| s.to_vec())
        });
        assert_eq!(d, vec![a[1].clone(), a[3].clone()]);
        assert!(percentile(&[], 0.5).is_nan());
        assert_eq!(percentile(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.5), 3.0);
    }
}
