//! The local exponent d ln D / d ln P* of a density curve, and the low-density window rule
//! built on it.
//!
//! The local slope at a point is the least-squares slope of ln D on ln P* over the points
//! within ±`half_width` of it in ln P* (at least [`MIN_LOCAL_POINTS`]). Along a compression it
//! starts high (the wall first pressing the sheet: D rises while P* hardly does), settles on
//! the power law and falls as the ball nears its maximal density.
//!
//! **The low-density rule** ([`low_density_window`]) finds that settled stretch:
//!
//! * it **starts** at the lowest P* from which on every local slope is below [`START_SLOPE`]
//!   (s < 1, i.e. α < 1: past the start transient, where ln D is not a power of P* yet);
//! * it **ends** at the lowest P* from which on every local slope is below `end_fraction`
//!   ([`END_FRACTION`] = 0.7 by default) of the slope fitted over the window, for good;
//! * the two are found by fixed-point iteration: fit from the start to the end of the curve,
//!   find the end for that slope, refit up to it, until the end no longer moves (at most
//!   [`MAX_ITERATIONS`] times).
//!
//! "For good" makes both ends robust to the discrete snaps of a crumpling sheet, which scatter
//! single local slopes either way. The widest-window rule of [`super::power_law`] instead
//! picks the longest straight stretch, which on crumple's curves is the dense end past the bend.

/// Fewest points behind one local slope.
pub const MIN_LOCAL_POINTS: usize = 3;
/// Default half-width of a local slope's neighbourhood in ln P* (a quarter decade each side).
pub const HALF_WIDTH: f64 = std::f64::consts::LN_10 / 4.0;
/// A local slope at or above this is the start transient (α = s/(3 − 2s) ≥ 1).
pub const START_SLOPE: f64 = 1.0;
/// Default: the power law ends where the local slope stays below this fraction of its fit.
pub const END_FRACTION: f64 = 0.7;
/// Fixed-point iterations of the low-density window at most.
pub const MAX_ITERATIONS: usize = 20;

/// The local slope of one point.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LocalSlope {
    pub p_star: f64,
    pub d: f64,
    /// d ln D / d ln P* over the neighbourhood.
    pub slope: f64,
    /// Points behind it.
    pub n: usize,
}

/// (ln P*, ln D) of the positive, finite points, sorted by P*.
pub(super) fn log_points(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(p, d)| *p > 0.0 && *d > 0.0 && p.is_finite() && d.is_finite())
        .map(|&(p, d)| (p.ln(), d.ln()))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}

/// The local slopes of `points` (P*, D) over ±`half_width` in ln P*, in P* order; points with
/// fewer than [`MIN_LOCAL_POINTS`] neighbours (or no spread in P*) are left out.
pub fn local_slopes(points: &[(f64, f64)], half_width: f64) -> Vec<LocalSlope> {
    let pts = log_points(points);
    let mut out = Vec::with_capacity(pts.len());
    let (mut lo, mut hi) = (0, 0);
    for &(x, y) in &pts {
        while pts[lo].0 < x - half_width {
            lo += 1;
        }
        while hi < pts.len() && pts[hi].0 <= x + half_width {
            hi += 1;
        }
        let w = &pts[lo..hi];
        if w.len() < MIN_LOCAL_POINTS {
            continue;
        }
        let slope = super::line::line(w).0;
        if slope.is_finite() {
            out.push(LocalSlope {
                p_star: x.exp(),
                d: y.exp(),
                slope,
                n: w.len(),
            });
        }
    }
    out
}

/// The P* range (lo, hi) of the low-density power law of `points` (see the module doc), or
/// `None` when the local slopes never settle below [`START_SLOPE`] or the window would hold
/// fewer than `min_points` points.
pub fn low_density_window(
    points: &[(f64, f64)],
    half_width: f64,
    end_fraction: f64,
    min_points: usize,
) -> Option<(f64, f64)> {
    let local = local_slopes(points, half_width);
    // The start: after the last local slope at or above START_SLOPE.
    let first = local
        .iter()
        .rposition(|l| l.slope >= START_SLOPE)
        .map_or(0, |k| k + 1);
    let lo = local.get(first)?.p_star;
    let pts = log_points(points);
    let fit_up_to = |hi: f64| {
        let w: Vec<(f64, f64)> = pts
            .iter()
            .copied()
            .filter(|&(x, _)| x >= lo.ln() - 1e-12 && x <= hi.ln() + 1e-12)
            .collect();
        (w.len() >= min_points).then(|| super::line::line(&w).0)
    };
    let mut hi = pts.last()?.0.exp();
    for _ in 0..MAX_ITERATIONS {
        let s = fit_up_to(hi)?;
        // The end: the last local slope (from the start on) at or above end_fraction·s; past
        // it they all stay below.
        let keep = local[first..]
            .iter()
            .rposition(|l| l.slope >= end_fraction * s)?;
        let next = local[first + keep].p_star;
        if next == hi {
            break;
        }
        hi = next;
    }
    fit_up_to(hi)?;
    Some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A curve with a steep start (slope 2 up to P* = 1e-3), a power law of slope 0.5 up to
    /// P* = 1 and a flat dense end (slope 0.1), sampled 20 points a decade.
    fn bent_curve() -> Vec<(f64, f64)> {
        let mut pts = Vec::new();
        for k in 0..=100 {
            let lp = (-4.0 + 0.05 * k as f64) * std::f64::consts::LN_10;
            let ld = if lp < (1e-3f64).ln() {
                (1e-3f64).ln() * 0.5 + 2.0 * (lp - (1e-3f64).ln())
            } else if lp < 0.0 {
                0.5 * lp
            } else {
                0.1 * lp
            };
            pts.push((lp.exp(), ld.exp()));
        }
        pts
    }

    #[test]
    fn local_slope_of_a_power_law_is_its_exponent() {
        let pts: Vec<(f64, f64)> = (1..50)
            .map(|k| {
                let p = 1e-3 * 1.2f64.powi(k);
                (p, 0.3 * p.powf(0.42))
            })
            .collect();
        let local = local_slopes(&pts, HALF_WIDTH);
        assert_eq!(local.len(), pts.len());
        for l in &local {
            assert!((l.slope - 0.42).abs() < 1e-12, "{l:?}");
        }
    }

    #[test]
    fn window_spans_the_middle_power_law() {
        let (lo, hi) = low_density_window(&bent_curve(), HALF_WIDTH, END_FRACTION, 5).unwrap();
        // The start lies within a neighbourhood's half-width of P* = 1e-3 and the end within
        // one of P* = 1, where the local slopes mix the two regimes.
        let q = HALF_WIDTH.exp();
        assert!(lo > 1e-3 / q && lo < 1e-3 * q, "lo {lo}");
        assert!(hi > 1.0 / q && hi < q, "hi {hi}");
        let f = super::super::fit_power_law(
            &bent_curve(),
            super::super::Region::Given { lo, hi },
            10,
            1,
        )
        .unwrap();
        assert!((f.s - 0.5).abs() < 0.05, "s {}", f.s);
    }

    #[test]
    fn window_ignores_scattered_snaps() {
        // The power law of slope 0.5 with every fifth point pushed up and down by 8%.
        let pts: Vec<(f64, f64)> = bent_curve()
            .into_iter()
            .enumerate()
            .map(|(k, (p, d))| match k % 5 {
                1 => (p, d * 1.08),
                3 => (p, d / 1.08),
                _ => (p, d),
            })
            .collect();
        let (lo, hi) = low_density_window(&pts, HALF_WIDTH, END_FRACTION, 5).unwrap();
        assert!(lo < 3e-3 && hi > 0.3 && hi < 3.0, "{lo} {hi}");
    }

    #[test]
    fn a_curve_that_never_settles_has_no_window() {
        let pts: Vec<(f64, f64)> = (1..30)
            .map(|k| {
                let p = 1e-3 * 1.3f64.powi(k);
                (p, p.powf(1.5))
            })
            .collect();
        assert!(low_density_window(&pts, HALF_WIDTH, END_FRACTION, 5).is_none());
    }
}
