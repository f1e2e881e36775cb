//! The power law D ~ P*^s of a density curve, and the exponent α it implies.
//!
//! The paper's scaling gives D ~ P*^{3α/(1+2α)}, so a fitted slope s gives α = s/(3 − 2s).
//! The fit is ordinary least squares of log D on log P* over a region of the curve:
//!
//! * given by the user (P* from `lo` to `hi`), or
//! * found automatically: among all windows of consecutive points (sorted by P*, at least
//!   [`MIN_POINTS`]) whose RMS residual about their own line is at most `tol` in ln D (default
//!   0.03, i.e. 3% scatter), whose slope is positive and whose ln P* explains at least
//!   [`MIN_R2`] of the variance of ln D, the one spanning the widest range of ln P*; of equal
//!   spans, the one at lower pressure; and along whose line D changes by at least 10%
//!   ([`MIN_LN_D_CHANGE`]). Curves bend away from one power law at high pressure (the
//!   paper's Fig. 1), which is what bounds the window. The last conditions keep out the
//!   stretches where D does not follow P* at all: before the wall has really grabbed the sheet,
//!   D hardly changes while a small, noisy P* spans decades (a window of slope ≈ 0 and tiny
//!   residual; when the wall creeps in slowly, D1 and the touching sheet's P* rise together so
//!   cleanly that ln P* explains ln D, and only the size of the change tells it apart), and an
//!   uncrumpled sheet's D2 falls as it starts to crumple.
//!
//! The 95% interval of s (and of α) is the 2.5–97.5 percentile range of `boots` bootstrap refits
//! of the window's points (resampled with replacement by a seeded ChaCha8 generator, so the
//! interval is reproducible).

use super::line::{bootstrap, interval, line, r_squared};
use serde::Serialize;

/// Fewest points a power-law window may have.
pub const MIN_POINTS: usize = 5;
/// Least fraction of the variance of ln D an automatic window's line must explain.
pub const MIN_R2: f64 = 0.9;
/// Least change of ln D along an automatic window's line (D changes by ≥ 10% across it).
pub const MIN_LN_D_CHANGE: f64 = 0.1;

#[derive(Debug, Clone, Serialize)]
pub struct PowerLaw {
    /// Slope of ln D against ln P*, and its bootstrap 95% interval.
    pub s: f64,
    pub s_lo: f64,
    pub s_hi: f64,
    /// α = s/(3 − 2s) and its interval.
    pub alpha: f64,
    pub alpha_lo: f64,
    pub alpha_hi: f64,
    /// D = prefactor · P*^s.
    pub prefactor: f64,
    /// The window used: P* range and number of points.
    pub p_min: f64,
    pub p_max: f64,
    pub n: usize,
    /// RMS residual in ln D.
    pub rms: f64,
    /// Whether the window was found automatically.
    pub automatic: bool,
}

/// How to choose the window.
#[derive(Debug, Clone, Copy)]
pub enum Region {
    /// The widest straight stretch (see the module doc).
    Auto {
        tol: f64,
    },
    /// The low-density power law above the start transient ([`super::local_slope`]).
    Low {
        half_width: f64,
        end_fraction: f64,
    },
    Given {
        lo: f64,
        hi: f64,
    },
}

impl Region {
    /// The low-density rule with its default neighbourhood and end fraction.
    pub fn low() -> Region {
        Region::Low {
            half_width: super::local_slope::HALF_WIDTH,
            end_fraction: super::local_slope::END_FRACTION,
        }
    }
}

/// α from the exponent s of D ~ P*^s (D ~ P*^{3α/(1+2α)}); the one conversion of the crate.
pub(crate) fn alpha_of(s: f64) -> f64 {
    s / (3.0 - 2.0 * s)
}

/// Fits D ~ P*^s to `points` (P*, D); points with P* or D not positive and finite are left out.
/// `None` when no window of at least [`MIN_POINTS`] points qualifies.
pub fn fit_power_law(
    points: &[(f64, f64)],
    region: Region,
    boots: usize,
    seed: u64,
) -> Option<PowerLaw> {
    let automatic = !matches!(region, Region::Given { .. });
    let pts = super::local_slope::log_points(points);
    // The points of a given P* range, with a hair's tolerance so that a window's own ends
    // (P* = exp(ln P*)) are inside it.
    let given = |lo: f64, hi: f64| {
        let (l, h) = (lo.ln() - 1e-12, hi.ln() + 1e-12);
        let i = pts.iter().position(|p| p.0 >= l)?;
        let j = pts.iter().rposition(|p| p.0 <= h)? + 1;
        (j >= i + MIN_POINTS).then_some((i, j))
    };
    let (i, j) = match region {
        Region::Given { lo, hi } => given(lo, hi)?,
        Region::Low {
            half_width,
            end_fraction,
        } => {
            let (lo, hi) = super::local_slope::low_density_window(
                points,
                half_width,
                end_fraction,
                MIN_POINTS,
            )?;
            given(lo, hi)?
        }
        Region::Auto { tol } => {
            let mut best: Option<(f64, usize, usize)> = None;
            for i in 0..pts.len() {
                for j in (i + MIN_POINTS)..=pts.len() {
                    let w = &pts[i..j];
                    let span = w[w.len() - 1].0 - w[0].0;
                    if span <= 0.0 {
                        continue;
                    }
                    let (slope, icpt, rms) = line(w);
                    let positive = slope > 0.0; // false for NaN too
                    if rms > tol
                        || !positive
                        || slope * span < MIN_LN_D_CHANGE
                        || r_squared(w, slope, icpt) < MIN_R2
                    {
                        continue;
                    }
                    if best.is_none_or(|(b, _, _)| span > b) {
                        best = Some((span, i, j));
                    }
                }
            }
            let (_, i, j) = best?;
            (i, j)
        }
    };
    let w = &pts[i..j];
    let (s, icpt, rms) = line(w);
    let slopes = bootstrap(w, boots, seed, |sample| {
        let b = line(sample).0;
        b.is_finite().then_some(b)
    });
    let (s_lo, s_hi) = interval(slopes);
    Some(PowerLaw {
        s,
        s_lo,
        s_hi,
        alpha: alpha_of(s),
        alpha_lo: alpha_of(s_lo),
        alpha_hi: alpha_of(s_hi),
        prefactor: icpt.exp(),
        p_min: w[0].0.exp(),
        p_max: w[w.len() - 1].0.exp(),
        n: w.len(),
        rms,
        automatic,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::rand_core::{RngCore, SeedableRng};

    /// Deterministic ±`amp` relative scatter.
    fn noisy(k: usize, amp: f64) -> f64 {
        let h = (k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        1.0 + amp * ((h >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0
    }

    #[test]
    fn recovers_slope_and_alpha_with_an_interval() {
        // D = 0.2 P*^0.4 with 2% scatter: α = 0.4/2.2.
        let pts: Vec<(f64, f64)> = (0..40)
            .map(|k| {
                let p = 1e-3 * 1.2f64.powi(k);
                (p, 0.2 * p.powf(0.4) * noisy(k as usize, 0.02))
            })
            .collect();
        let f = fit_power_law(&pts, Region::Auto { tol: 0.03 }, 500, 1).unwrap();
        assert_eq!(f.n, 40, "the whole curve is one power law");
        assert!((f.s - 0.4).abs() < 0.01, "s = {}", f.s);
        assert!(f.s_lo < 0.4 && 0.4 < f.s_hi, "[{}, {}]", f.s_lo, f.s_hi);
        assert!((f.alpha - f.s / (3.0 - 2.0 * f.s)).abs() < 1e-15);
        assert!(f.alpha_lo < f.alpha && f.alpha < f.alpha_hi);
        // Reproducible.
        let g = fit_power_law(&pts, Region::Auto { tol: 0.03 }, 500, 1).unwrap();
        assert_eq!((f.s_lo, f.s_hi), (g.s_lo, g.s_hi));
    }

    #[test]
    fn automatic_window_stops_where_the_curve_bends() {
        // A power law up to P* = 0.1, then saturation towards D = 0.5.
        let pts: Vec<(f64, f64)> = (0..50)
            .map(|k| {
                let p = 1e-4 * 1.25f64.powi(k);
                let d = if p <= 0.1 {
                    0.3 * p.powf(0.25)
                } else {
                    0.3 * 0.1f64.powf(0.25) * (p / 0.1).powf(0.02)
                };
                (p, d * noisy(k as usize, 0.005))
            })
            .collect();
        let f = fit_power_law(&pts, Region::Auto { tol: 0.01 }, 200, 2).unwrap();
        assert!((f.s - 0.25).abs() < 0.01, "s = {}", f.s);
        assert!(
            f.p_max <= 0.13 && f.p_min < 2e-4,
            "window [{}, {}]",
            f.p_min,
            f.p_max
        );
        // A given region is used as given.
        let g = fit_power_law(&pts, Region::Given { lo: 1e-3, hi: 1e-2 }, 200, 2).unwrap();
        assert!(!g.automatic && g.p_min >= 1e-3 && g.p_max <= 1e-2);
        assert!((g.s - 0.25).abs() < 0.01);
    }

    /// `n` points of D = 0.3 P*^0.3 with 1% noise from P* = 0.01 up, after a start that is no
    /// power law of D.
    fn tail(n: i32) -> impl Iterator<Item = (f64, f64)> {
        (0..n).map(|k| {
            let p = 0.01 * 1.25f64.powi(k);
            (p, 0.3 * p.powf(0.3) * noisy(k as usize + 50, 0.01))
        })
    }

    /// The automatic window lies in the tail and finds its slope.
    fn window_is_the_tail(pts: &[(f64, f64)]) -> PowerLaw {
        let f = fit_power_law(pts, Region::Auto { tol: 0.03 }, 100, 1).unwrap();
        assert!(
            f.p_min >= 0.01 * (1.0 - 1e-9),
            "window [{}, {}], s = {}",
            f.p_min,
            f.p_max,
            f.s
        );
        assert!((f.s - 0.3).abs() < 0.02, "s = {}", f.s);
        f
    }

    /// Before the wall grabs the sheet, D barely moves while a small, noisy P* spans decades: a
    /// flat stretch of tiny residual, wider in ln P* than the real power law after it. The
    /// automatic window skips it (slope ≈ 0, ln P* explains nothing of ln D).
    #[test]
    fn automatic_window_skips_a_flat_noisy_start() {
        // Independent uniforms (the Weyl sequence of `noisy` would tie D to P*).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let mut pts: Vec<(f64, f64)> = (0..30)
            .map(|_| {
                let p = 1e-6 * 10f64.powf(4.0 * u());
                (p, 0.05 * (1.0 + 0.004 * (u() - 0.5)))
            })
            .collect();
        pts.extend(tail(20));
        let f = window_is_the_tail(&pts);
        // Its ends are inside a window given by them.
        let g = fit_power_law(
            &pts,
            Region::Given {
                lo: f.p_min,
                hi: f.p_max,
            },
            100,
            1,
        )
        .unwrap();
        assert_eq!(g.n, f.n);
    }

    /// The slow wall's start (R0 = 130 at speed 0.03): D1 rises by a fraction of a percent while
    /// P* rises over two decades, the two tied so closely that the window passes the residual
    /// and R² tests (it did, with s = 0.003). It changes D by too little to be a power law of D.
    #[test]
    fn automatic_window_skips_a_flat_clean_start() {
        let mut pts: Vec<(f64, f64)> = (0..40)
            .map(|k| {
                let p = 1e-6 * 10f64.powf(4.0 * k as f64 / 40.0);
                (p, 0.0025 * p.powf(0.003))
            })
            .collect();
        pts.extend(tail(12));
        window_is_the_tail(&pts);
    }

    #[test]
    fn too_few_points_give_none() {
        let pts = [(1.0, 1.0), (2.0, 1.5), (0.0, 1.0), (3.0, -1.0)];
        assert!(fit_power_law(&pts, Region::Auto { tol: 0.1 }, 10, 0).is_none());
    }
}
