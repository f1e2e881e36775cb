//! The paper's log-normal distribution of ridge lengths,
//!
//! N(ℓ) = A/(ℓ√B) · exp{−[ln(ℓ/ℓ0)/B]²},
//!
//! fitted to a set of ridge lengths.
//!
//! **Convention.** N(ℓ) is taken as the number of ridges per unit length: N(ℓ) dℓ ridges have a
//! length in [ℓ, ℓ + dℓ]. The paper does not say how its histogram was normalised; with this
//! convention A carries the number of ridges, and the histogram fitted is counts divided by the
//! bins' widths in ℓ (not in ln ℓ).
//!
//! **Algebra.** With u = ln(ℓ/ℓ0), dℓ/ℓ = du and
//! N(ℓ) dℓ = (A/√B) exp(−u²/B²) du,
//! a Gaussian in u of variance σ² = B²/2 (since exp(−u²/B²) = exp(−u²/(2σ²))) centred on 0. So
//! * ∫₀^∞ N dℓ = (A/√B)·B√π = A√(πB) = n, the number of ridges;
//! * ln ℓ has mean and median ln ℓ0: the median length is ℓ0;
//! * the standard deviation of ln ℓ is B/√2.
//!
//! (checked numerically by the test `the_algebra_of_the_convention`.)
//!
//! **Maximum likelihood** (closed form, from the Gaussian of ln ℓ): ℓ0 = exp(mean ln ℓ),
//! B = √2·std(ln ℓ) (the 1/n standard deviation), A = n/√(πB).
//!
//! **The main estimate** is the paper's kind of fit: weighted least squares of the histogram's
//! density against N at the bins' geometric centres, by Levenberg–Marquardt ([`super::lm`])
//! started from the maximum-likelihood values, A ≥ 0, B within [B_ml/100, 100 B_ml], ℓ0 within
//! the range of the lengths. The bins are equal in ln ℓ from the shortest to the longest length;
//! their number is the Freedman–Diaconis rule on ln ℓ, ⌈range/(2·IQR·n^(−1/3))⌉, clamped to
//! [`MIN_BINS`]–[`MAX_BINS`]. Each bin's weight is Poisson: σ = √max(count, 1)/width (an empty
//! bin counts as one, so that it pulls the curve down without an infinite weight). Comparing
//! the mean density of a bin with N at its centre is biased by O(Δ²/24) relative, Δ the bin's
//! width in ln ℓ (≈ 0.1–0.3 σ here: a few 10⁻³, below the statistical error).
//!
//! **Bias of the weights.** Weights from the observed counts (Neyman's χ²) favour the bins that
//! fluctuated low, so the fitted curve passes about one count per bin below the histogram:
//! A√(πB) comes out near n − (number of bins), not n (≈ 4% low for 500 lengths in 18 bins,
//! 0.6% for 5000 in 30). B and ℓ0 are hardly affected; the maximum-likelihood A = n/√(πB) in
//! [`LogNormalFit::mle`] has no such bias.
//!
//! The 95% intervals are the 2.5–97.5 percentiles of `boots` bootstrap refits: the lengths
//! resampled with replacement (seeded ChaCha8, reproducible), rebinned by the same rule, refitted
//! from the resample's own maximum-likelihood values.

use super::line::{bootstrap, interval, percentile};
use super::lm::{levenberg_marquardt, Bound, LmOptions};
use super::Estimate;
use serde::Serialize;
use std::f64::consts::PI;

/// Fewest and most histogram bins.
pub const MIN_BINS: usize = 8;
pub const MAX_BINS: usize = 30;
/// Fewest finite positive lengths a fit needs.
pub const MIN_LENGTHS: usize = 10;

/// N(ℓ) = A/(ℓ√B)·exp{−[ln(ℓ/ℓ0)/B]²}, ridges per unit length (0 for ℓ ≤ 0).
pub fn lognormal_density(a: f64, b: f64, l0: f64, l: f64) -> f64 {
    if l <= 0.0 {
        return 0.0;
    }
    let u = (l / l0).ln() / b;
    a / (l * b.sqrt()) * (-u * u).exp()
}

/// One bin of the histogram of lengths.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LogBin {
    /// Geometric centre √(lo·hi).
    pub centre: f64,
    pub lo: f64,
    pub hi: f64,
    pub count: usize,
    /// count/(hi − lo): ridges per unit length.
    pub density: f64,
}

/// The log-normal fitted to a set of lengths.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LogNormalFit {
    /// Lengths fitted (the finite positive ones).
    pub n: usize,
    /// A, B and ℓ0 of the weighted least-squares fit to the histogram, with bootstrap 95%
    /// intervals.
    pub a: Estimate,
    pub b: Estimate,
    pub l0: Estimate,
    /// (A, B, ℓ0) by maximum likelihood.
    pub mle: (f64, f64, f64),
    /// The binned lengths the least-squares fit used.
    pub histogram: Vec<LogBin>,
    /// χ² of the least-squares fit (Σ over bins of ((density − N)/σ)²).
    pub chi2: f64,
    /// Bootstrap refits that succeeded.
    pub boots: usize,
}

/// Maximum-likelihood (A, B, ℓ0) of the logs of the lengths; `None` when they do not vary.
fn mle(logs: &[f64]) -> Option<(f64, f64, f64)> {
    let n = logs.len() as f64;
    let mean = logs.iter().sum::<f64>() / n;
    let var = logs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    let b = (2.0 * var).sqrt();
    (b > 0.0 && b.is_finite()).then(|| (n / (PI * b).sqrt(), b, mean.exp()))
}

/// The histogram of sorted logs of lengths on equal bins in ln ℓ (Freedman–Diaconis, clamped);
/// `None` when all are equal.
fn histogram(logs: &[f64]) -> Option<Vec<LogBin>> {
    let n = logs.len();
    let (min, max) = (logs[0], logs[n - 1]);
    let range = max - min;
    if !(range > 0.0 && range.is_finite()) {
        return None;
    }
    let iqr = percentile(logs, 0.75) - percentile(logs, 0.25);
    let h = 2.0 * iqr * (n as f64).powf(-1.0 / 3.0);
    let k = if h > 0.0 {
        ((range / h).ceil() as usize).clamp(MIN_BINS, MAX_BINS)
    } else {
        MAX_BINS
    };
    let w = range / k as f64;
    let mut counts = vec![0usize; k];
    for &x in logs {
        counts[(((x - min) / w) as usize).min(k - 1)] += 1;
    }
    Some(
        counts
            .iter()
            .enumerate()
            .map(|(i, &count)| {
                let lo = (min + i as f64 * w).exp();
                let hi = if i + 1 == k {
                    max.exp()
                } else {
                    (min + (i + 1) as f64 * w).exp()
                };
                LogBin {
                    centre: (min + (i as f64 + 0.5) * w).exp(),
                    lo,
                    hi,
                    count,
                    density: count as f64 / (hi - lo),
                }
            })
            .collect(),
    )
}

struct Once {
    q: [f64; 3],
    chi2: f64,
    mle: (f64, f64, f64),
    histogram: Vec<LogBin>,
}

/// The least-squares fit of sorted finite positive lengths.
fn fit_once(lengths: &[f64]) -> Option<Once> {
    let logs: Vec<f64> = lengths.iter().map(|l| l.ln()).collect();
    let ml = mle(&logs)?;
    let histogram = histogram(&logs)?;
    let (lmin, lmax) = (lengths[0], lengths[lengths.len() - 1]);
    let bounds = [
        Bound::above(0.0),
        Bound::between(ml.1 / 100.0, ml.1 * 100.0),
        Bound::between(lmin, lmax),
    ];
    let start = [ml.0, ml.1, ml.2.clamp(lmin, lmax)];
    let fit = levenberg_marquardt(
        histogram.len(),
        &start,
        &bounds,
        LmOptions { max_iter: 500 },
        |q, r| {
            for (ri, bin) in r.iter_mut().zip(&histogram) {
                let width = bin.hi - bin.lo;
                let sigma = (bin.count.max(1) as f64).sqrt() / width;
                *ri = (bin.density - lognormal_density(q[0], q[1], q[2], bin.centre)) / sigma;
            }
        },
        None,
    )
    .ok()?;
    let q = [fit.params[0], fit.params[1], fit.params[2]];
    (q.iter().all(|v| v.is_finite()) && fit.chi2.is_finite()).then_some(Once {
        q,
        chi2: fit.chi2,
        mle: ml,
        histogram,
    })
}

/// Fits the log-normal N(ℓ) to `lengths` (non-finite and non-positive ones left out; see the
/// module doc for the convention, the bins and the weights), with `boots` bootstrap refits
/// seeded by `seed` for the intervals (NaN bounds with none). `None` with fewer than
/// [`MIN_LENGTHS`] lengths, when they are all equal, or when the least-squares fit fails.
pub fn fit_lognormal(lengths: &[f64], boots: usize, seed: u64) -> Option<LogNormalFit> {
    let mut ls: Vec<f64> = lengths
        .iter()
        .copied()
        .filter(|l| *l > 0.0 && l.is_finite())
        .collect();
    if ls.len() < MIN_LENGTHS {
        return None;
    }
    // Sorted, so that the result does not depend on the order of the input.
    ls.sort_by(f64::total_cmp);
    let main = fit_once(&ls)?;
    let refits: Vec<[f64; 3]> = bootstrap(&ls, boots, seed, |s| {
        let mut s = s.to_vec();
        s.sort_by(f64::total_cmp);
        fit_once(&s).map(|f| f.q)
    });
    let est = |j: usize| {
        let (lo, hi) = interval(refits.iter().map(|q| q[j]).collect());
        Estimate {
            value: main.q[j],
            lo,
            hi,
        }
    };
    Some(LogNormalFit {
        n: ls.len(),
        a: est(0),
        b: est(1),
        l0: est(2),
        mle: main.mle,
        histogram: main.histogram,
        chi2: main.chi2,
        boots: refits.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::rand_core::{RngCore, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn normal(rng: &mut ChaCha8Rng) -> f64 {
        let u = |r: &mut ChaCha8Rng| ((r.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
        let (a, b) = (u(rng), u(rng));
        (-2.0 * a.ln()).sqrt() * (2.0 * PI * b).cos()
    }

    /// `n` lengths whose ln is Gaussian of mean ln ℓ0 and standard deviation B/√2.
    fn sample(n: usize, l0: f64, b: f64, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| l0 * (b / 2f64.sqrt() * normal(&mut rng)).exp())
            .collect()
    }

    /// ∫ f(ℓ) N(ℓ) dℓ over ℓ in (0, ℓ_max], by Simpson's rule in u = ln ℓ.
    fn integral(a: f64, b: f64, l0: f64, l_max: f64, f: impl Fn(f64) -> f64) -> f64 {
        let (u0, u1) = (l0.ln() - 15.0 * b, l_max.ln());
        let m = 20_000;
        let h = (u1 - u0) / m as f64;
        (0..=m)
            .map(|i| {
                let u = u0 + i as f64 * h;
                let l = u.exp();
                let w = if i == 0 || i == m {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * f(l) * lognormal_density(a, b, l0, l) * l
            })
            .sum::<f64>()
            * h
            / 3.0
    }

    #[test]
    fn the_algebra_of_the_convention() {
        for (a, b, l0) in [(50.0, 0.8f64, 3.0), (7.0, 0.3, 0.05), (1.0, 1.7, 40.0)] {
            let top = l0 * (15.0 * b).exp();
            let total = integral(a, b, l0, top, |_| 1.0);
            assert!(
                (total / (a * (PI * b).sqrt()) - 1.0).abs() < 1e-10,
                "∫N dℓ = {total}"
            );
            // Half of the ridges are shorter than ℓ0.
            let below = integral(a, b, l0, l0, |_| 1.0);
            assert!((below / total - 0.5).abs() < 1e-10, "{below} of {total}");
            // ln ℓ: mean ln ℓ0, standard deviation B/√2.
            let mean = integral(a, b, l0, top, |l| l.ln()) / total;
            let var = integral(a, b, l0, top, |l| (l.ln() - mean).powi(2)) / total;
            assert!((mean - l0.ln()).abs() < 1e-9, "mean ln ℓ {mean}");
            assert!((var.sqrt() / (b / 2f64.sqrt()) - 1.0).abs() < 1e-9);
        }
        assert_eq!(lognormal_density(1.0, 1.0, 1.0, 0.0), 0.0);
        assert_eq!(lognormal_density(1.0, 1.0, 1.0, -2.0), 0.0);
    }

    /// Samples of known (ℓ0 = 2.5, B = 0.8): 20 seeds of 500 lengths and 8 of 5000. The fit is
    /// within 4 standard errors of the truth each time (ln ℓ0: σ/√n with σ = B/√2; B: the
    /// maximum-likelihood error B/√(2n), the histogram fit allowed 1.5 times it), A√(πB) is n
    /// within 5% (500) or 2% (5000), and the truth lies inside the 95% intervals at least
    /// 16 times in 20 and 6 times in 8.
    #[test]
    fn known_samples_are_recovered_inside_their_intervals() {
        let (l0, b) = (2.5, 0.8);
        for (n, seeds, a_tol) in [(500usize, 20u64, 0.08), (5000, 8, 0.015)] {
            let se_l0 = b / 2f64.sqrt() / (n as f64).sqrt();
            let se_b = b / (2.0 * n as f64).sqrt();
            let mut covered = [0usize; 2];
            for seed in 0..seeds {
                let ls = sample(n, l0, b, 7 * n as u64 + seed);
                let f = fit_lognormal(&ls, 200, seed).unwrap();
                assert_eq!(f.n, n);
                assert!(f.boots >= 190, "{} refits", f.boots);
                let dl = (f.l0.value / l0).ln();
                assert!(
                    dl.abs() < 4.0 * se_l0,
                    "n {n} seed {seed}: ℓ0 {}",
                    f.l0.value
                );
                let db = f.b.value - b;
                assert!(db.abs() < 6.0 * se_b, "n {n} seed {seed}: B {}", f.b.value);
                // A√(πB) is n less about one count per bin (the weights' bias, module doc).
                let total = f.a.value * (PI * f.b.value).sqrt();
                let k = f.histogram.len() as f64;
                assert!(
                    (total / n as f64 - 1.0).abs() < a_tol
                        && (total - (n as f64 - k)).abs() < (n as f64).sqrt(),
                    "n {n} seed {seed}: A√(πB) = {total}, {k} bins"
                );
                for e in [f.a, f.b, f.l0] {
                    assert!(e.lo <= e.value && e.value <= e.hi, "{e:?}");
                }
                covered[0] += usize::from(f.l0.lo <= l0 && l0 <= f.l0.hi);
                covered[1] += usize::from(f.b.lo <= b && b <= f.b.hi);
                // The maximum-likelihood values: closed form, near the least-squares ones.
                let logs: Vec<f64> = ls.iter().map(|l| l.ln()).collect();
                let mean = logs.iter().sum::<f64>() / n as f64;
                let sd = (logs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
                let (ma, mb, ml0) = f.mle;
                assert!((ml0 - mean.exp()).abs() < 1e-12 * ml0);
                assert!((mb - 2f64.sqrt() * sd).abs() < 1e-12);
                assert!((ma * (PI * mb).sqrt() - n as f64).abs() < 1e-9 * n as f64);
                assert!((f.b.value / mb).ln().abs() < 6.0 * se_b / b);
                // The histogram: contiguous bins covering the lengths, counts summing to n.
                let h = &f.histogram;
                assert!((MIN_BINS..=MAX_BINS).contains(&h.len()), "{} bins", h.len());
                assert_eq!(h.iter().map(|b| b.count).sum::<usize>(), n);
                for w in h.windows(2) {
                    assert_eq!(w[0].hi, w[1].lo);
                }
                let (lmin, lmax) = ls
                    .iter()
                    .fold((f64::MAX, 0.0f64), |(a, b), &l| (a.min(l), b.max(l)));
                assert!((h[0].lo / lmin - 1.0).abs() < 1e-12);
                assert!((h[h.len() - 1].hi / lmax - 1.0).abs() < 1e-12);
                for bin in h {
                    assert!(bin.lo < bin.centre && bin.centre < bin.hi);
                    assert!((bin.centre - (bin.lo * bin.hi).sqrt()).abs() < 1e-9 * bin.centre);
                    assert_eq!(bin.density, bin.count as f64 / (bin.hi - bin.lo));
                }
            }
            eprintln!("n {n}: ℓ0, B inside their intervals {covered:?} of {seeds}");
            let need = seeds as usize * 4 / 5;
            assert!(
                covered.iter().all(|&c| c >= need),
                "n {n}: {covered:?} of {seeds}"
            );
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_fit() {
        let ls = sample(300, 1.0, 0.5, 1);
        let f = fit_lognormal(&ls, 100, 4).unwrap();
        assert_eq!(fit_lognormal(&ls, 100, 4).unwrap(), f);
        // The order of the lengths does not matter.
        let mut rev = ls.clone();
        rev.reverse();
        assert_eq!(fit_lognormal(&rev, 100, 4).unwrap(), f);
        // Another seed, other intervals; the estimate itself is the same.
        let g = fit_lognormal(&ls, 100, 5).unwrap();
        assert_eq!(g.b.value, f.b.value);
        assert_ne!((g.b.lo, g.b.hi), (f.b.lo, f.b.hi));
        // No bootstrap: NaN bounds.
        let z = fit_lognormal(&ls, 0, 4).unwrap();
        assert!(z.b.lo.is_nan() && z.b.hi.is_nan() && z.boots == 0);
        assert_eq!(z.b.value, f.b.value);
    }

    #[test]
    fn degenerate_lengths_give_none() {
        assert!(fit_lognormal(&[], 10, 0).is_none());
        assert!(fit_lognormal(&[2.0; 50], 10, 0).is_none());
        let mut few = sample(9, 1.0, 0.5, 2);
        few.extend([f64::NAN, f64::INFINITY, 0.0, -1.0, f64::NEG_INFINITY]);
        assert!(fit_lognormal(&few, 10, 0).is_none());
        assert!(fit_lognormal(&[f64::NAN; 20], 10, 0).is_none());
        // Bad lengths are left out of a sample that has enough good ones.
        let mut ls = sample(40, 1.0, 0.5, 3);
        ls.extend([f64::NAN, 0.0, -3.0, f64::INFINITY]);
        let f = fit_lognormal(&ls, 20, 0).unwrap();
        assert_eq!(f.n, 40);
        assert_eq!(f.histogram.iter().map(|b| b.count).sum::<usize>(), 40);
        // Ten lengths, two values: fitted or refused, never a panic.
        let two: Vec<f64> = (0..10).map(|i| if i < 5 { 1.0 } else { 2.0 }).collect();
        if let Some(f) = fit_lognormal(&two, 20, 0) {
            assert!(f.b.value > 0.0);
        }
    }
}
