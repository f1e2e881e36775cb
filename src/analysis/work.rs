//! Work of the wall and the energy it went into, along a run's compression (`thermo.csv`).
//!
//! * W(R) = ∫ F dR' from the start to R, F = 4πR'²P: the work of the wall on the sheet. Each
//!   thermo row's `pressure` is the mean over the steps since the previous row, so the interval
//!   from row k−1 to row k contributes P_k·(4π/3)(R_{k−1}³ − R_k³) = P_k·ΔV_k (exact when P is
//!   constant over the interval, second order in the interval otherwise; zero in holds, where R
//!   does not move). When `thermo.csv` has the engine's cumulative `w_wall` column, that is the
//!   W used, and the integral is kept beside it as a check.
//! * The stored energy E_stored = e_stretch + e_bend + e_wca; the rest of e_total is e_wall,
//!   e_barrier and e_kin.
//! * The balance: with the cumulative `q_bath` (removed by the thermostat) and `q_limit` (removed
//!   by the displacement limiter), W = Δe_total + q_bath + q_limit + q_plastic, Δ since the
//!   first row, q_plastic the plastic work of the hinges (0 for an elastic sheet; counted as 0
//!   when the column is missing, as in runs before it was written). Older runs lack the first two
//!   columns; the balance is then left empty.
//!
//! The paper's scaling: F ~ R^(−1/α) gives W ~ R^(1 − 1/α) for R ≪ R0. Over a finite window
//! [R_lo, R_hi] where F = C R^(−q), W(R) = W(R_hi) + C (R^(1−q) − R_hi^(1−q))/(q − 1) is a power
//! law plus a constant (the work done before the window, less the integral's upper end). A plain
//! log–log slope of W is biased towards 0 by that constant until R ≪ R_hi; [`fit_offset_power`]
//! fits W = W0 + c·R^e and recovers e = 1 − q exactly.

use super::fit::line::{bootstrap, interval};
use super::fit::lm::{levenberg_marquardt, LmOptions};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A numeric table read from a CSV file by column name (`phase` and other text columns kept as
/// text).
#[derive(Debug, Clone)]
pub struct Table {
    pub path: PathBuf,
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// Reads and checks the table at `path` ([`crate::io::thermo::read_table`]: every row
    /// whole, every number finite but for NaN, "unknown", in the accounting columns). A last
    /// line cut short (a run stopped, or still running, mid-write) is left out with a warning.
    pub fn read(path: &Path) -> Result<Table, String> {
        let t = crate::io::thermo::read_table(path).map_err(|e| e.to_string())?;
        if let Some(line) = t.torn_tail {
            tracing::warn!(
                "{}:{line}: left out a last line without its line end (a row cut short: the run                  stopped, or is still running)",
                path.display()
            );
        }
        Ok(Table {
            path: path.to_owned(),
            header: t.header,
            rows: t.rows.into_iter().map(|(_, r)| r).collect(),
        })
    }

    pub fn has(&self, name: &str) -> bool {
        self.header.iter().any(|h| h == name)
    }

    /// The column `name` as numbers; an error names the file, the row and the value.
    pub fn column(&self, name: &str) -> Result<Vec<f64>, String> {
        let c = self.header.iter().position(|h| h == name).ok_or_else(|| {
            format!(
                "{}: no column {name} (columns: {})",
                self.path.display(),
                self.header.join(",")
            )
        })?;
        self.rows
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let v = r.get(c).map(String::as_str).unwrap_or("");
                v.trim().parse::<f64>().map_err(|_| {
                    format!(
                        "{}: row {}, column {name}: not a number: {v:?}",
                        self.path.display(),
                        k + 2
                    )
                })
            })
            .collect()
    }

    /// The column if the table has it.
    pub fn optional(&self, name: &str) -> Result<Option<Vec<f64>>, String> {
        if self.has(name) {
            self.column(name).map(Some)
        } else {
            Ok(None)
        }
    }
}

/// One row of `work.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct WorkRow {
    pub step: u64,
    pub r_wall: f64,
    pub d1: f64,
    pub p_star: f64,
    /// The wall pressure, mean over the interval since the previous row.
    pub pressure: f64,
    /// The work used: `w_wall` when thermo.csv has it, else `w_integral`.
    pub w: f64,
    /// Σ P_k ΔV_k over the rows so far.
    pub w_integral: f64,
    pub w_wall: Option<f64>,
    /// e_stretch + e_bend + e_wca.
    pub e_stored: f64,
    /// e_stretch/e_bend: ≫ 1 in an axisymmetric cup ([`CUP_RATIO`]).
    pub es_over_eb: f64,
    /// e_wall + e_barrier + e_kin.
    pub e_rest: f64,
    pub e_total: f64,
    /// e_total − e_total of the first row.
    pub de_total: f64,
    pub q_bath: Option<f64>,
    pub q_limit: Option<f64>,
    pub q_plastic: Option<f64>,
    /// de_total + q_bath + q_limit + q_plastic (when the first two columns exist): equals W if
    /// energy is accounted for.
    pub balance: Option<f64>,
}

/// The work table of a thermo table.
pub fn work_rows(t: &Table) -> Result<Vec<WorkRow>, String> {
    let step = t.column("step")?;
    let r = t.column("r_wall")?;
    let p = t.column("pressure")?;
    let d1 = t.column("d1")?;
    let ps = t.column("p_star")?;
    let es = t.column("e_stretch")?;
    let eb = t.column("e_bend")?;
    let ew = t.column("e_wca")?;
    let ewall = t.column("e_wall")?;
    let ebar = t.optional("e_barrier")?;
    let ek = t.column("e_kin")?;
    let et = t.column("e_total")?;
    let w_wall = t.optional("w_wall")?;
    let q_bath = t.optional("q_bath")?;
    let q_limit = t.optional("q_limit")?;
    let q_plastic = t.optional("q_plastic")?;
    if r.is_empty() {
        return Err(format!("{}: no rows", t.path.display()));
    }
    if let Some(k) = r.iter().position(|v| !(*v > 0.0 && v.is_finite())) {
        return Err(format!(
            "{}: row {}: r_wall = {}: must be > 0",
            t.path.display(),
            k + 2,
            r[k]
        ));
    }
    let mut w = 0.0;
    let mut out = Vec::with_capacity(r.len());
    for k in 0..r.len() {
        if k > 0 {
            let dv = 4.0 / 3.0 * std::f64::consts::PI * (r[k - 1].powi(3) - r[k].powi(3));
            w += p[k] * dv;
        }
        let bar = ebar.as_ref().map_or(0.0, |b| b[k]);
        let qp = q_plastic.as_ref().map(|c| c[k]);
        let balance = match (&q_bath, &q_limit) {
            (Some(qb), Some(ql)) => Some(et[k] - et[0] + qb[k] + ql[k] + qp.unwrap_or(0.0)),
            _ => None,
        };
        let ww = w_wall.as_ref().map(|c| c[k]);
        out.push(WorkRow {
            step: step[k] as u64,
            r_wall: r[k],
            d1: d1[k],
            p_star: ps[k],
            pressure: p[k],
            w: ww.unwrap_or(w),
            w_integral: w,
            w_wall: ww,
            e_stored: es[k] + eb[k] + ew[k],
            es_over_eb: es[k] / eb[k],
            e_rest: ewall[k] + bar + ek[k],
            e_total: et[k],
            de_total: et[k] - et[0],
            q_bath: q_bath.as_ref().map(|c| c[k]),
            q_limit: q_limit.as_ref().map(|c| c[k]),
            q_plastic: qp,
            balance,
        });
    }
    Ok(out)
}

/// The balance's error acquired before the wall did any work: the step of the last row with
/// W = 0 and its balance − W (`None` without the engine's columns or before any work). In those
/// steps the initial sheet's perturbation relaxes (at paper size ≈ 10⁶ energy units, nearly all
/// taken by the bath within a few thousand steps, at temperatures up to ≈ 0.4), and the
/// integrator's error in that hot transient grows with the time step; the compression's own
/// error is the final one less this.
pub fn balance_before_contact(rows: &[WorkRow]) -> Option<(u64, f64)> {
    let k = rows.iter().position(|w| w.w != 0.0)?.checked_sub(1)?;
    Some((rows[k].step, rows[k].balance? - rows[k].w))
}

/// E_stretch/E_bend above which a row is taken for the axisymmetric cup of docs/robustness.md
/// (a crumpled sheet stores comparable stretching and bending energy, a single ridge
/// E_stretch/E_bend = 1/5; the cup 20–160).
pub const CUP_RATIO: f64 = 5.0;

/// The cup is looked for below this D1 only: the cups of docs/robustness.md snap between
/// D1 ≈ 0.08 and 0.22, while at high density a plastic sheet, whose hinges have yielded, stores
/// more stretching than bending energy as well (E_stretch/E_bend > 5 beyond D1 ≈ 0.6 at R0 = 20).
pub const CUP_D1_MAX: f64 = 0.25;

/// The end of the cup stage: (step, D1) of the last row below D1 = [`CUP_D1_MAX`] with
/// E_stretch/E_bend > [`CUP_RATIO`], or None when the run never was in a cup. The row after it
/// still holds the snap-through.
pub fn cup_end(rows: &[WorkRow]) -> Option<(u64, f64)> {
    rows.iter()
        .rev()
        .find(|w| w.d1 < CUP_D1_MAX && w.es_over_eb > CUP_RATIO)
        .map(|w| (w.step, w.d1))
}

/// The first step of the crumpled data: after the cup's last row and the row after it (the
/// snap-through), or 0 without a cup.
pub fn crumpled_from(rows: &[WorkRow]) -> u64 {
    match cup_end(rows) {
        None => 0,
        Some((s, _)) => rows
            .iter()
            .map(|w| w.step)
            .filter(|&t| t > s)
            .nth(1)
            .unwrap_or(u64::MAX),
    }
}

/// The R range of the rows whose P* lies in [p_lo, p_hi] (the rows of a density fit's window),
/// or None when no row does.
pub fn r_range_of_window(rows: &[WorkRow], p_lo: f64, p_hi: f64) -> Option<(f64, f64)> {
    let rs: Vec<f64> = rows
        .iter()
        .filter(|w| w.p_star >= p_lo * (1.0 - 1e-12) && w.p_star <= p_hi * (1.0 + 1e-12))
        .map(|w| w.r_wall)
        .collect();
    if rs.is_empty() {
        return None;
    }
    Some((
        rs.iter().copied().fold(f64::MAX, f64::min),
        rs.iter().copied().fold(f64::MIN, f64::max),
    ))
}

/// W = W0 + c·R^e fitted over a window, with bootstrap 95% intervals.
#[derive(Debug, Clone, Serialize)]
pub struct OffsetPower {
    pub e: f64,
    pub e_lo: f64,
    pub e_hi: f64,
    pub w0: f64,
    pub c: f64,
    pub n: usize,
    /// RMS relative residual.
    pub rms: f64,
    pub r_min: f64,
    pub r_max: f64,
    pub boots: usize,
}

fn offset_lm(pts: &[(f64, f64)]) -> Option<(f64, f64, f64, f64)> {
    let wmax = pts.iter().map(|p| p.1).fold(0.0, f64::max);
    // Start: the plain log-log line.
    let n = pts.len() as f64;
    let (mx, my) = pts.iter().fold((0.0, 0.0), |(a, b), &(x, w)| {
        (a + x.ln() / n, b + w.ln() / n)
    });
    let (sxx, sxy) = pts.iter().fold((0.0, 0.0), |(a, b), &(x, w)| {
        (a + (x.ln() - mx).powi(2), b + (x.ln() - mx) * (w.ln() - my))
    });
    let e0 = if sxx > 0.0 { sxy / sxx } else { -1.0 };
    let mut best: Option<(f64, f64, f64, f64)> = None;
    for f0 in [0.0, -0.5, 0.3] {
        // Shift the start: W0 = f0·W_max, c from the mean of (W − W0)/R^e.
        for e_start in [e0, 1.5 * e0, 0.7 * e0] {
            let ln_c = {
                let v: Vec<f64> = pts
                    .iter()
                    .filter_map(|&(x, w)| {
                        let d = w - f0 * wmax;
                        (d > 0.0).then(|| d.ln() - e_start * x.ln())
                    })
                    .collect();
                if v.is_empty() {
                    continue;
                }
                v.iter().sum::<f64>() / v.len() as f64
            };
            // q = [W0/W_max, ln c, e]; residuals relative to W.
            let Ok(fit) = levenberg_marquardt(
                pts.len(),
                &[f0, ln_c, e_start],
                &[],
                LmOptions { max_iter: 500 },
                |q, dev| {
                    for (r, &(x, w)) in dev.iter_mut().zip(pts) {
                        *r = (w - (q[0] * wmax + (q[1] + q[2] * x.ln()).exp())) / w;
                    }
                },
                None,
            ) else {
                continue;
            };
            let (q, rss) = (fit.params, fit.chi2);
            if q.iter().all(|v| v.is_finite()) && best.is_none_or(|b| rss < b.3) {
                best = Some((q[0] * wmax, q[1].exp(), q[2], rss));
            }
        }
    }
    best
}

/// Fits W = W0 + c·R^e to the points (R, W > 0) with R in [lo, hi] by Levenberg–Marquardt on
/// the relative residuals; None with fewer than 5 points or no convergence.
pub fn fit_offset_power(
    points: &[(f64, f64)],
    lo: f64,
    hi: f64,
    boots: usize,
    seed: u64,
) -> Option<OffsetPower> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|&(r, w)| {
            r >= lo * (1.0 - 1e-12) && r <= hi * (1.0 + 1e-12) && w > 0.0 && w.is_finite()
        })
        .collect();
    let n = pts.len();
    if n < 5 {
        return None;
    }
    let (w0, c, e, rss) = offset_lm(&pts)?;
    let es: Vec<f64> = bootstrap(&pts, boots, seed, |sample| {
        let mut xs: Vec<f64> = sample.iter().map(|p| p.0).collect();
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        if xs.len() < 4 {
            return None;
        }
        offset_lm(sample).map(|b| b.2)
    });
    let n_boots = es.len();
    let (e_lo, e_hi) = interval(es);
    Some(OffsetPower {
        e,
        e_lo,
        e_hi,
        w0,
        c,
        n,
        rms: (rss / n as f64).sqrt(),
        r_min: pts.iter().map(|p| p.0).fold(f64::MAX, f64::min),
        r_max: pts.iter().map(|p| p.0).fold(f64::MIN, f64::max),
        boots: n_boots,
    })
}

/// The prediction of the W exponent from α: 1 − 1/α.
pub fn predicted_exponent(alpha: f64) -> f64 {
    1.0 - 1.0 / alpha
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A thermo table compressing at constant speed from R = 20 to 5 under P(R) = c R^(−q),
    /// each row's pressure the mean of P over its interval (as the engine writes it).
    fn synthetic(extra: bool) -> (tempfile::TempDir, PathBuf, f64, f64) {
        let (c, q) = (3.0e4, 6.0);
        let (r_start, r_end, n) = (20.0f64, 5.0f64, 1500);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("thermo.csv");
        let mut s = String::from(
            "step,time,r_wall,pressure,p_star,d1,e_stretch,e_bend,e_wca,e_wall,e_barrier,e_kin,e_total,temperature,limited,phase",
        );
        if extra {
            s.push_str(",w_wall,q_bath,q_limit");
        }
        s.push('\n');
        let w_exact = |r: f64| 4.0 * PI * c * (r_start.powf(3.0 - q) - r.powf(3.0 - q)) / (3.0 - q);
        for k in 0..=n {
            let r = r_start - (r_start - r_end) * k as f64 / n as f64;
            let p = if k == 0 {
                0.0
            } else {
                let ra = r_start - (r_start - r_end) * (k - 1) as f64 / n as f64;
                // (1/ΔR) ∫ c R^−q dR over [r, ra]
                c * (r.powf(1.0 - q) - ra.powf(1.0 - q)) / ((q - 1.0) * (ra - r))
            };
            // Stored energy: 90% of the work, the bath took the rest.
            let w = w_exact(r);
            let (es, eb) = (0.3 * w, 0.6 * w);
            let et = es + eb;
            s.push_str(&format!(
                "{},{},{r},{p},{},{},{es},{eb},0,0,0,0,{et},0,0,compress",
                k * 100,
                k as f64 * 0.1,
                p * 1e-3,
                40.0 / r.powi(3),
            ));
            if extra {
                s.push_str(&format!(",{w},{},0", 0.1 * w));
            }
            s.push('\n');
        }
        std::fs::write(&path, s).unwrap();
        (dir, path, w_exact(r_end), w_exact(10.0))
    }

    #[test]
    fn integral_of_an_analytic_pressure_is_the_analytic_work() {
        let (_d, path, w_end, w_10) = synthetic(false);
        let rows = work_rows(&Table::read(&path).unwrap()).unwrap();
        assert_eq!(rows.len(), 1501);
        assert_eq!(rows[0].w, 0.0);
        let last = rows.last().unwrap();
        assert!(
            (last.w - w_end).abs() < 1e-5 * w_end,
            "{} vs {w_end}",
            last.w
        );
        let at10 = rows
            .iter()
            .find(|r| (r.r_wall - 10.0).abs() < 1e-9)
            .unwrap();
        assert!((at10.w - w_10).abs() < 1e-5 * w_10, "{} vs {w_10}", at10.w);
        assert!(last.w_wall.is_none() && last.balance.is_none());
        assert!((last.e_stored - 0.9 * w_end).abs() < 1e-9 * w_end);
        // W ~ R^(3−q) + const: the local slope tends to 3 − q = 1 − 1/α with α = 1/(q − 2).
        assert!((predicted_exponent(1.0 / (6.0 - 2.0)) - (3.0 - 6.0)).abs() < 1e-12);
        let (lo, hi) = r_range_of_window(&rows, 1e-3 * 3.0e4 * 10f64.powf(-6.0), 1e9).unwrap();
        assert!(lo == 5.0 && hi > 9.9 && hi < 10.1, "[{lo}, {hi}]");
    }

    /// W of the synthetic table over the window R in [5, 8], with the work done before it: the
    /// offset fit recovers e = 3 − q = −3 (and W0), a plain log–log slope does not.
    #[test]
    fn offset_power_recovers_the_exponent_of_a_window() {
        let (_d, path, _, _) = synthetic(false);
        let rows = work_rows(&Table::read(&path).unwrap()).unwrap();
        let pts: Vec<(f64, f64)> = rows.iter().map(|w| (w.r_wall, w.w)).collect();
        let f = fit_offset_power(&pts, 5.0, 8.0, 200, 1).unwrap();
        assert!((f.e + 3.0).abs() < 1e-3, "e = {}", f.e);
        assert!(f.e_lo <= f.e && f.e <= f.e_hi && f.e_hi - f.e_lo < 0.01);
        // W = (4πc/3)(R^−3 − 20^−3): W0 = −(4πc/3)·20^−3, c_fit = 4πc/3.
        let w0 = -(4.0 * PI * 3.0e4 / 3.0) * 20f64.powi(-3);
        assert!((f.w0 - w0).abs() < 0.01 * w0.abs(), "W0 = {} vs {w0}", f.w0);
        assert!(
            (f.c / (4.0 * PI * 3.0e4 / 3.0) - 1.0).abs() < 1e-3,
            "c = {}",
            f.c
        );
        assert!(f.rms < 1e-4, "rms {}", f.rms);
        assert_eq!((f.n, f.r_min, f.r_max), (301, 5.0, 8.0));
        // Over R in [10, 20] the constant matters: a plain log–log slope is far from −3.
        let far = crate::analysis::fit::fit_power_law(
            &pts,
            crate::analysis::fit::Region::Given { lo: 10.0, hi: 19.0 },
            10,
            1,
        )
        .unwrap();
        assert!((far.s + 3.0).abs() > 0.3, "log-log slope {}", far.s);
        let g = fit_offset_power(&pts, 10.0, 19.0, 10, 1).unwrap();
        assert!((g.e + 3.0).abs() < 1e-3, "e = {}", g.e);
        assert!(fit_offset_power(&pts, 5.0, 5.001, 10, 1).is_none());
    }

    #[test]
    fn the_cup_stage_is_found_from_the_energy_ratio() {
        let (_d, path, _, _) = synthetic(false);
        let mut rows = work_rows(&Table::read(&path).unwrap()).unwrap();
        // E_stretch/E_bend = 0.5 throughout (0/0 at the first row, no work yet): no cup.
        assert!(rows[1..].iter().all(|w| (w.es_over_eb - 0.5).abs() < 1e-12));
        assert_eq!(cup_end(&rows), None);
        assert_eq!(crumpled_from(&rows), 0);
        for w in &mut rows[10..40] {
            w.es_over_eb = 40.0;
        }
        assert_eq!(cup_end(&rows), Some((3900, rows[39].d1)));
        assert_eq!(crumpled_from(&rows), 4100);
        // Stretching-dominated rows at high density are no cup.
        let dense = rows.iter().position(|w| w.d1 > CUP_D1_MAX).unwrap();
        for w in &mut rows[dense..] {
            w.es_over_eb = 8.0;
        }
        assert_eq!(crumpled_from(&rows), 4100);
    }

    #[test]
    fn engine_columns_are_used_when_present() {
        let (_d, path, w_end, _) = synthetic(true);
        let rows = work_rows(&Table::read(&path).unwrap()).unwrap();
        let last = rows.last().unwrap();
        assert_eq!(last.w, last.w_wall.unwrap());
        assert!((last.w_integral - w_end).abs() < 1e-5 * w_end);
        // The balance: Δe_total + q_bath + q_limit = 0.9 W + 0.1 W.
        assert!((last.balance.unwrap() - w_end).abs() < 1e-9 * w_end);
        assert_eq!(balance_before_contact(&rows), Some((rows[0].step, 0.0)));
    }

    #[test]
    fn the_error_before_the_first_contact_is_told_apart() {
        let (_d, path, _, _) = synthetic(true);
        let mut rows = work_rows(&Table::read(&path).unwrap()).unwrap();
        // A relaxation of 100 rows before the wall touches, in which 7 units go missing at row
        // 51; the error is carried to the end, and the compression adds none.
        let first = rows.iter().position(|w| w.w != 0.0).unwrap();
        for (k, w) in rows.iter_mut().enumerate() {
            let lost = if k > 50 { 7.0 } else { 0.0 };
            if k < first + 100 {
                w.w = 0.0;
                w.balance = Some(lost);
            } else {
                w.balance = w.balance.map(|b| b + lost);
            }
        }
        assert_eq!(
            balance_before_contact(&rows),
            Some((rows[first + 99].step, 7.0))
        );
        let last = rows.last().unwrap();
        assert!((last.balance.unwrap() - last.w - 7.0).abs() < 1e-9 * last.w);
        // No work at all, or no engine columns: nothing to tell.
        assert_eq!(balance_before_contact(&rows[..first + 50]), None);
        let (_d2, plain, _, _) = synthetic(false);
        let rows = work_rows(&Table::read(&plain).unwrap()).unwrap();
        assert_eq!(balance_before_contact(&rows), None);
    }

    #[test]
    fn bad_tables_are_refused_with_the_row_and_value() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("thermo.csv");
        std::fs::write(&p, "step,r_wall\n0,10\n").unwrap();
        let e = work_rows(&Table::read(&p).unwrap()).unwrap_err();
        assert!(e.contains("no column pressure"), "{e}");
        std::fs::write(
            &p,
            "step,r_wall,pressure,d1,p_star,e_stretch,e_bend,e_wca,e_wall,e_kin,e_total\n0,10,0,0.1,0,0,0,0,0,0,0\n1,x,0,0.1,0,0,0,0,0,0,0\n",
        )
        .unwrap();
        let e = Table::read(&p).unwrap_err();
        assert!(e.contains("thermo.csv:3:") && e.contains("\"x\""), "{e}");
        std::fs::write(
            &p,
            "step,r_wall,pressure,d1,p_star,e_stretch,e_bend,e_wca,e_wall,e_kin,e_total\n0,-1,0,0.1,0,0,0,0,0,0,0\n",
        )
        .unwrap();
        let e = work_rows(&Table::read(&p).unwrap()).unwrap_err();
        assert!(e.contains("r_wall = -1") && e.contains("> 0"), "{e}");
    }
}
