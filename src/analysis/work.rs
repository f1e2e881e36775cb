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
//!   by the displacement limiter), W = Δe_total + q_bath + q_limit, Δ since the first row. Older
//!   runs lack these columns; the balance is then left empty.
//!
//! The paper's scaling: F ~ R^(−1/α) gives W ~ R^(1 − 1/α) for R ≪ R0.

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
    pub fn read(path: &Path) -> Result<Table, String> {
        let bad = |e: String| format!("{}: {e}", path.display());
        let mut rd = csv::Reader::from_path(path).map_err(|e| bad(e.to_string()))?;
        let header: Vec<String> = rd
            .headers()
            .map_err(|e| bad(e.to_string()))?
            .iter()
            .map(str::to_string)
            .collect();
        let mut rows = Vec::new();
        for (k, rec) in rd.records().enumerate() {
            let rec = rec.map_err(|e| bad(format!("row {}: {e}", k + 2)))?;
            rows.push(rec.iter().map(str::to_string).collect());
        }
        Ok(Table {
            path: path.to_owned(),
            header,
            rows,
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
    /// The work used: `w_wall` when thermo.csv has it, else `w_integral`.
    pub w: f64,
    /// Σ P_k ΔV_k over the rows so far.
    pub w_integral: f64,
    pub w_wall: Option<f64>,
    /// e_stretch + e_bend + e_wca.
    pub e_stored: f64,
    /// e_wall + e_barrier + e_kin.
    pub e_rest: f64,
    pub e_total: f64,
    /// e_total − e_total of the first row.
    pub de_total: f64,
    pub q_bath: Option<f64>,
    pub q_limit: Option<f64>,
    /// de_total + q_bath + q_limit (when both columns exist): equals W if energy is accounted for.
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
        let balance = match (&q_bath, &q_limit) {
            (Some(qb), Some(ql)) => Some(et[k] - et[0] + qb[k] + ql[k]),
            _ => None,
        };
        let ww = w_wall.as_ref().map(|c| c[k]);
        out.push(WorkRow {
            step: step[k] as u64,
            r_wall: r[k],
            d1: d1[k],
            p_star: ps[k],
            w: ww.unwrap_or(w),
            w_integral: w,
            w_wall: ww,
            e_stored: es[k] + eb[k] + ew[k],
            e_rest: ewall[k] + bar + ek[k],
            e_total: et[k],
            de_total: et[k] - et[0],
            q_bath: q_bath.as_ref().map(|c| c[k]),
            q_limit: q_limit.as_ref().map(|c| c[k]),
            balance,
        });
    }
    Ok(out)
}

/// The R range of the rows whose P* lies in [p_lo, p_hi] (the rows of a density fit's window),
/// or None when no row does.
pub fn r_range_of_window(rows: &[WorkRow], p_lo: f64, p_hi: f64) -> Option<(f64, f64)> {
    let rs: Vec<f64> = rows
        .iter()
        .filter(|w| w.p_star >= p_lo && w.p_star <= p_hi)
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
                0.5 / r.powi(3),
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

    #[test]
    fn engine_columns_are_used_when_present() {
        let (_d, path, w_end, _) = synthetic(true);
        let rows = work_rows(&Table::read(&path).unwrap()).unwrap();
        let last = rows.last().unwrap();
        assert_eq!(last.w, last.w_wall.unwrap());
        assert!((last.w_integral - w_end).abs() < 1e-5 * w_end);
        // The balance: Δe_total + q_bath + q_limit = 0.9 W + 0.1 W.
        assert!((last.balance.unwrap() - w_end).abs() < 1e-9 * w_end);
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
        let e = work_rows(&Table::read(&p).unwrap()).unwrap_err();
        assert!(e.contains("row 3") && e.contains("\"x\""), "{e}");
        std::fs::write(
            &p,
            "step,r_wall,pressure,d1,p_star,e_stretch,e_bend,e_wca,e_wall,e_kin,e_total\n0,-1,0,0.1,0,0,0,0,0,0,0\n",
        )
        .unwrap();
        let e = work_rows(&Table::read(&p).unwrap()).unwrap_err();
        assert!(e.contains("r_wall = -1") && e.contains("> 0"), "{e}");
    }
}
