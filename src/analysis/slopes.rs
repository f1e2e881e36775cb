//! The local exponents of `crumple analyze`: d ln D / d ln P* of D1 (every thermo row) and of D2
//! (the snapshots) for each run, as `local_slope.csv` and the figure `local_slope` (two panels,
//! runs overlaid, so that the seeds' spread shows), with the paper's exponents drawn for
//! comparison: α = 0.25 from D1 and 0.22 from D2, i.e. s = 3α/(1 + 2α).

use super::fit::{local_slopes, LocalSlope};
use super::plot::{write_panel_grid, Grid, Legend, Panel, Series, Share, Style, VLine};
use anyhow::{Context, Result};
use std::path::Path;

/// The paper's α from D1 and from D2 (Liou et al., Figs. 1 and 2c).
const PAPER_ALPHA_D1: f64 = 0.25;
const PAPER_ALPHA_D2: f64 = 0.22;

/// One run's curves: its label, D1 at every thermo row and D2 at every snapshot, (P*, D).
pub struct RunCurves<'a> {
    pub label: &'a str,
    pub d1: Vec<(f64, f64)>,
    pub d2: Vec<(f64, f64)>,
    /// The P* range of each series' power-law window, if one was found.
    pub d1_window: Option<(f64, f64)>,
    pub d2_window: Option<(f64, f64)>,
}

/// s of D ~ P*^s for an α (the inverse of α = s/(3 − 2s)).
fn s_of_alpha(alpha: f64) -> f64 {
    3.0 * alpha / (1.0 + 2.0 * alpha)
}

/// Writes `dir/local_slope.csv` and `dir/local_slope.png/.svg`; returns the lines to print.
pub fn write_local_slopes(dir: &Path, runs: &[RunCurves], half_width: f64) -> Result<String> {
    let mut csv = String::from("run,density,p_star,d,slope,n\n");
    let mut panels_series: [Vec<Series>; 2] = [Vec::new(), Vec::new()];
    let mut vlines: [Vec<VLine>; 2] = [Vec::new(), Vec::new()];
    let mut p_range = (f64::INFINITY, f64::NEG_INFINITY);
    for (k, run) in runs.iter().enumerate() {
        for (panel, (name, pts, window)) in [
            ("d1", &run.d1, run.d1_window),
            ("d2", &run.d2, run.d2_window),
        ]
        .into_iter()
        .enumerate()
        {
            let local: Vec<LocalSlope> = local_slopes(pts, half_width);
            for l in &local {
                csv.push_str(&format!(
                    "{},{name},{:e},{:e},{:e},{}\n",
                    run.label, l.p_star, l.d, l.slope, l.n
                ));
                p_range = (p_range.0.min(l.p_star), p_range.1.max(l.p_star));
            }
            let style = if name == "d1" {
                Style::Thin
            } else {
                Style::Points
            };
            panels_series[panel].push(Series::new(
                run.label,
                local.iter().map(|l| (l.p_star, l.slope)).collect(),
                style,
                k,
            ));
            if let Some((lo, hi)) = window {
                vlines[panel].push(VLine { x: lo, color: k });
                vlines[panel].push(VLine { x: hi, color: k });
            }
        }
    }
    let path = dir.join("local_slope.csv");
    crate::io::write_atomic(&path, csv.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    let mut text = format!("local slopes -> {}\n", path.display());
    if !p_range.0.is_finite() {
        return Ok(text);
    }
    for (panel, alpha) in [PAPER_ALPHA_D1, PAPER_ALPHA_D2].into_iter().enumerate() {
        let s = s_of_alpha(alpha);
        panels_series[panel].push(Series::new(
            format!("paper: α = {alpha} (s = {s:.3})"),
            vec![(p_range.0, s), (p_range.1, s)],
            Style::Dashed,
            5,
        ));
    }
    let panels = [
        Panel {
            title: "local exponent of D1 (thermo rows)",
            x_label: "P* = (P/Y)(R0/h)",
            y_label: "d ln D1 / d ln P*",
            x_log: true,
            y_log: false,
            series: &panels_series[0],
            vlines: &vlines[0],
            legend: Legend::UpperRight,
            x_range: None,
            y_range: Some((0.0, 1.2)),
        },
        Panel {
            title: "local exponent of D2 (snapshots)",
            x_label: "P* = (P/Y)(R0/h)",
            y_label: "d ln D2 / d ln P*",
            x_log: true,
            y_log: false,
            series: &panels_series[1],
            vlines: &vlines[1],
            legend: Legend::UpperRight,
            x_range: None,
            y_range: Some((0.0, 1.2)),
        },
    ];
    let grid = Grid {
        columns: 2,
        share_x: Share::All,
        share_y: Share::All,
    };
    let stem = dir.join("local_slope");
    match write_panel_grid(&stem, &panels, &grid) {
        Ok(()) => text.push_str(&format!("figure -> {}.png, .svg\n", stem.display())),
        Err(e) => text.push_str(&format!("figure {}: not drawn ({e})\n", stem.display())),
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_exponents_convert_back() {
        for a in [PAPER_ALPHA_D1, PAPER_ALPHA_D2] {
            assert!((super::super::fit::alpha_of(s_of_alpha(a)) - a).abs() < 1e-15);
        }
    }

    #[test]
    fn writes_table_and_figure() {
        let dir = tempfile::tempdir().unwrap();
        let curve: Vec<(f64, f64)> = (1..40)
            .map(|k| {
                let p = 1e-3 * 1.25f64.powi(k);
                (p, 0.1 * p.powf(0.45))
            })
            .collect();
        let runs = [RunCurves {
            label: "a",
            d1: curve.clone(),
            d2: curve.iter().step_by(2).copied().collect(),
            d1_window: Some((1e-2, 0.5)),
            d2_window: None,
        }];
        let text = write_local_slopes(dir.path(), &runs, 0.5).unwrap();
        assert!(text.contains("local_slope.png"), "{text}");
        let csv = std::fs::read_to_string(dir.path().join("local_slope.csv")).unwrap();
        let rows: Vec<&str> = csv.lines().skip(1).collect();
        assert!(rows.iter().any(|r| r.contains(",d1,")) && rows.iter().any(|r| r.contains(",d2,")));
        for r in rows {
            let slope: f64 = r.split(',').nth(4).unwrap().parse().unwrap();
            assert!((slope - 0.45).abs() < 1e-9, "{r}");
        }
        assert!(dir.path().join("local_slope.svg").exists());
    }
}
