//! Several runs of one condition (the same config but for the seed) pooled snapshot by
//! snapshot: at each density the runs share (their D1 within 2%, each run's nearest snapshot),
//! the mean of every column of `series.csv` over the runs, and its standard error s/√n.

use super::report::SeriesRow;
use serde::Serialize;

/// Means over runs at one density, and their standard errors (as a row of the same columns;
/// NaN with a single run).
#[derive(Debug, Clone)]
pub struct Pooled {
    pub runs: usize,
    pub mean: SeriesRow,
    pub se: SeriesRow,
    /// The standard error of the ridge count (the row's count is an integer).
    pub n_ridges_se: f64,
    pub n_ridges_mean: f64,
}

/// The numeric columns of a row, in `SeriesRow`'s order.
fn columns(r: &SeriesRow) -> [f64; 22] {
    [
        r.step as f64,
        r.r_wall,
        r.d1,
        r.d2,
        r.p_star,
        r.n_ridges as f64,
        r.mean_length,
        r.total_length,
        r.l0,
        r.l0_lo,
        r.l0_hi,
        r.b,
        r.n_l0_squared,
        r.e_per_length,
        r.gamma,
        r.gamma_lo,
        r.gamma_hi,
        r.e_bend_over_e_stretch,
        r.e_ridges,
        r.e_sheet,
        r.w_wall,
        r.n_l0_eps,
    ]
}

fn row(c: [f64; 22]) -> SeriesRow {
    SeriesRow {
        step: c[0].max(0.0).round() as u64,
        r_wall: c[1],
        d1: c[2],
        d2: c[3],
        p_star: c[4],
        n_ridges: c[5].max(0.0).round() as usize,
        mean_length: c[6],
        total_length: c[7],
        l0: c[8],
        l0_lo: c[9],
        l0_hi: c[10],
        b: c[11],
        n_l0_squared: c[12],
        e_per_length: c[13],
        gamma: c[14],
        gamma_lo: c[15],
        gamma_hi: c[16],
        e_bend_over_e_stretch: c[17],
        e_ridges: c[18],
        e_sheet: c[19],
        w_wall: c[20],
        n_l0_eps: c[21],
    }
}

/// The pooled rows of `runs` (each run's rows in any order), in order of density.
pub fn pool(runs: &[Vec<SeriesRow>]) -> Vec<Pooled> {
    let mut d1s: Vec<f64> = runs
        .iter()
        .flatten()
        .map(|r| r.d1)
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    d1s.sort_by(f64::total_cmp);
    let mut centres: Vec<f64> = Vec::new();
    for d in d1s {
        if centres.last().is_none_or(|&c| d > 1.02 * c) {
            centres.push(d);
        }
    }
    centres
        .into_iter()
        .filter_map(|c| {
            let members: Vec<[f64; 22]> = runs
                .iter()
                .filter_map(|rows| {
                    rows.iter()
                        .filter(|r| r.d1 >= c && r.d1 <= 1.02 * c)
                        .min_by(|a, b| (a.d1 - c).abs().total_cmp(&(b.d1 - c).abs()))
                        .map(columns)
                })
                .collect();
            let n = members.len();
            if n == 0 {
                return None;
            }
            let mut mean = [0.0; 22];
            let mut se = [f64::NAN; 22];
            for k in 0..22 {
                mean[k] = members.iter().map(|m| m[k]).sum::<f64>() / n as f64;
                if n > 1 {
                    let var = members
                        .iter()
                        .map(|m| (m[k] - mean[k]).powi(2))
                        .sum::<f64>()
                        / (n - 1) as f64;
                    se[k] = (var / n as f64).sqrt();
                }
            }
            Some(Pooled {
                runs: n,
                mean: row(mean),
                se: row(se),
                n_ridges_se: se[5],
                n_ridges_mean: mean[5],
            })
        })
        .collect()
}

/// A row of `pooled.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct PooledRow {
    pub condition: String,
    pub runs: usize,
    pub d1: f64,
    pub d2: f64,
    pub d2_se: f64,
    pub p_star: f64,
    pub n_ridges: f64,
    pub n_ridges_se: f64,
    pub l0: f64,
    pub l0_se: f64,
    pub n_l0_squared: f64,
    pub n_l0_squared_se: f64,
    pub e_per_length: f64,
    pub e_per_length_se: f64,
    pub gamma: f64,
    pub gamma_se: f64,
    pub e_bend_over_e_stretch: f64,
    pub e_bend_over_e_stretch_se: f64,
}

impl PooledRow {
    pub fn of(condition: &str, p: &Pooled) -> PooledRow {
        let (m, s) = (&p.mean, &p.se);
        PooledRow {
            condition: condition.to_string(),
            runs: p.runs,
            d1: m.d1,
            d2: m.d2,
            d2_se: s.d2,
            p_star: m.p_star,
            n_ridges: p.n_ridges_mean,
            n_ridges_se: p.n_ridges_se,
            l0: m.l0,
            l0_se: s.l0,
            n_l0_squared: m.n_l0_squared,
            n_l0_squared_se: s.n_l0_squared,
            e_per_length: m.e_per_length,
            e_per_length_se: s.e_per_length,
            gamma: m.gamma,
            gamma_se: s.gamma,
            e_bend_over_e_stretch: m.e_bend_over_e_stretch,
            e_bend_over_e_stretch_se: s.e_bend_over_e_stretch,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(d1: f64, l0: f64) -> SeriesRow {
        let mut c = [1.0; 22];
        c[2] = d1;
        c[8] = l0;
        row(c)
    }

    #[test]
    fn runs_pool_at_shared_densities() {
        let a = vec![r(0.1, 10.0), r(0.2, 8.0)];
        let b = vec![r(0.1005, 12.0), r(0.2, 6.0), r(0.3, 5.0)];
        let p = pool(&[a, b]);
        assert_eq!(p.len(), 3);
        assert_eq!(p[0].runs, 2);
        assert!((p[0].mean.l0 - 11.0).abs() < 1e-12);
        // s = √2, s/√2 = 1.
        assert!((p[0].se.l0 - 1.0).abs() < 1e-12);
        assert_eq!(p[2].runs, 1);
        assert!(p[2].se.l0.is_nan());
    }
}
