//! Figures of the ridge analysis, for a reader of the paper.
//!
//! Of one state: `network_flat` (the ridges on the reference disc coloured by their energy, the
//! paper's Fig. 3a,b), `network_ball` (the same ridges on the crumpled ball seen along z),
//! `lengths` (N(ℓ) on log bins with the fitted log-normal, Fig. 3c) and `energy_length` (the
//! mean ridge energy per length bin with the fit E ~ ℓ^γ, Fig. 4a). Of a run: `gamma_ratio`
//! (γ and E_B/E_S against 1/D2, Figs. 4b,c), `scaling` (N·ℓ0², ℓ0 and ε against D2 with their
//! power laws, Fig. 5) and `energy_vs_r` (the wall's work, the ridges' energy and the sheet's
//! stored energy against R). Each as PNG and SVG.

use super::network::polyline;
use super::report::{SeriesRow, Sheet, StateRidges};
use crate::analysis::fit::line::fit_power;
use crate::analysis::fit::lognormal::lognormal_density;
use crate::analysis::plot::{
    write_loglog, write_network, write_panel_grid, Grid, Legend, LogLog, Network, Panel, Polyline,
    Series, Share, Style,
};
use crate::analysis::state::Frame;
use std::path::Path;

/// Ridges with at least this many in a state enter the run figures' fits.
pub const MIN_RIDGES: usize = 20;

fn fmt_est(e: &crate::analysis::fit::Estimate, d: usize) -> String {
    format!("{:.d$} [{:.d$}, {:.d$}]", e.value, e.lo, e.hi)
}

pub fn state_figures(
    dir: &Path,
    sheet: &Sheet,
    frame: &Frame,
    r: &StateRidges,
) -> Result<(), String> {
    let flat = sheet.mesh.flat;
    let x = &frame.state.x;
    let net = &r.network;
    let s = &r.summary;
    let step = frame.state.step;
    let energy = |g: &super::Ridge| g.e_bend + g.e_stretch;
    let lines = |pos: &dyn Fn(u32) -> crate::Vec3| -> Vec<Polyline> {
        net.ridges
            .iter()
            .map(|g| Polyline {
                points: polyline(&g.beads, pos).iter().map(|p| (p.x, p.y)).collect(),
                value: energy(g),
            })
            .collect()
    };
    let every = (flat.len() / 4000).max(1);
    let bg_flat: Vec<(f64, f64)> = flat.iter().step_by(every).map(|p| (p.x, p.y)).collect();
    let title = format!(
        "{} ridges on the reference sheet (step {step})",
        net.ridges.len()
    );
    write_network(
        &dir.join("network_flat"),
        &Network {
            title: &title,
            x_label: "x (lattice units)",
            y_label: "y (lattice units)",
            polylines: &lines(&|b| flat[b as usize]),
            background: &bg_flat,
            color_label: "ridge energy E_B + E_S",
            log_color: true,
        },
    )?;
    let bg_ball: Vec<(f64, f64)> = x.iter().step_by(every).map(|p| (p.x, p.y)).collect();
    let title = format!("The ridges on the crumpled sheet, seen along z (step {step})");
    write_network(
        &dir.join("network_ball"),
        &Network {
            title: &title,
            x_label: "x",
            y_label: "y",
            polylines: &lines(&|b| x[b as usize]),
            background: &bg_ball,
            color_label: "ridge energy E_B + E_S",
            log_color: true,
        },
    )?;
    if let Some(ln) = &s.lognormal {
        let pts: Vec<(f64, f64)> = ln
            .histogram
            .iter()
            .filter(|b| b.count > 0)
            .map(|b| (b.centre, b.density))
            .collect();
        let (lo, hi) = (
            ln.histogram.first().map_or(1.0, |b| b.lo),
            ln.histogram.last().map_or(10.0, |b| b.hi),
        );
        let curve: Vec<(f64, f64)> = (0..=200)
            .map(|k| {
                let l = lo * (hi / lo).powf(k as f64 / 200.0);
                (l, lognormal_density(ln.a.value, ln.b.value, ln.l0.value, l))
            })
            .filter(|p| p.1 > 0.0)
            .collect();
        let fit = format!(
            "A/(l sqrt B) exp(-[ln(l/l0)/B]^2): A = {}, B = {}, l0 = {}",
            fmt_est(&ln.a, 1),
            fmt_est(&ln.b, 2),
            fmt_est(&ln.l0, 1)
        );
        let series = [
            Series::new(format!("{} ridges", ln.n), pts, Style::Points, 0),
            Series::new(fit, curve, Style::Line, 1),
        ];
        write_loglog(
            &dir.join("lengths"),
            &LogLog {
                title: "Ridge lengths N(l): ridges per unit length",
                x_label: "ridge length l (lattice units)",
                y_label: "N(l)",
                series: &series,
                vlines: &[],
                legend: Legend::LowerLeft,
            },
        )?;
    }
    if let Some(ef) = &s.energy_fit {
        let pts: Vec<(f64, f64)> = ef.bins.iter().map(|&(l, e, _)| (l, e)).collect();
        let (l_lo, l_hi) = (
            pts.first().map_or(1.0, |p| p.0),
            pts.last().map_or(10.0, |p| p.0),
        );
        let curve: Vec<(f64, f64)> = (0..=50)
            .map(|k| {
                let l = l_lo * (l_hi / l_lo).powf(k as f64 / 50.0);
                (l, ef.prefactor * l.powf(ef.gamma.value))
            })
            .collect();
        let series = [
            Series::new("mean energy per length bin", pts, Style::Points, 0),
            Series::new(
                format!("E ~ l^gamma, gamma = {}", fmt_est(&ef.gamma, 3)),
                curve,
                Style::Line,
                1,
            ),
        ];
        write_loglog(
            &dir.join("energy_length"),
            &LogLog {
                title: "Mean ridge energy E(l)",
                x_label: "ridge length l (lattice units)",
                y_label: "E_B + E_S",
                series: &series,
                vlines: &[],
                legend: Legend::UpperLeft,
            },
        )?;
    }
    Ok(())
}

/// The density a run's figures use: D2 where it was computed for every snapshot and rises
/// along the compression (each value at least 0.98 of the one before), else D1, which always
/// does (and its name). A D2 that falls while the wall closes in is no density axis.
pub fn density_axis(rows: &[SeriesRow]) -> (&'static str, Vec<f64>) {
    let rising = rows.windows(2).all(|w| w[1].d2 >= 0.98 * w[0].d2);
    if rows.iter().all(|r| r.d2.is_finite()) && rising {
        ("D2", rows.iter().map(|r| r.d2).collect())
    } else {
        ("D1", rows.iter().map(|r| r.d1).collect())
    }
}

pub fn series_figures(dir: &Path, rows: &[SeriesRow]) -> Result<(), String> {
    let mut rows: Vec<SeriesRow> = rows
        .iter()
        .filter(|r| r.n_ridges >= MIN_RIDGES)
        .cloned()
        .collect();
    rows.sort_by_key(|r| r.step);
    if rows.len() < 2 {
        return Ok(());
    }
    let (dname, d) = density_axis(&rows);
    let inv = format!("1/{dname}");
    let g: Vec<(f64, f64)> = rows
        .iter()
        .zip(&d)
        .map(|(r, d)| (1.0 / d, r.gamma))
        .collect();
    let g_err: Vec<(f64, f64)> = rows.iter().map(|r| (r.gamma_lo, r.gamma_hi)).collect();
    let ratio: Vec<(f64, f64)> = rows
        .iter()
        .zip(&d)
        .map(|(r, d)| (1.0 / d, r.e_bend_over_e_stretch))
        .collect();
    let s_g = [Series::new("gamma (95% interval)", g, Style::Points, 0).with_y_err(g_err)];
    let s_r = [Series::new("E_B/E_S", ratio, Style::Points, 1)];
    let panels = [
        Panel {
            title: "gamma of E ~ l^gamma",
            x_label: &inv,
            y_label: "gamma",
            series: &s_g,
            legend: Legend::UpperRight,
            ..Default::default()
        },
        Panel {
            title: "E_B/E_S of the ridges",
            x_label: &inv,
            y_label: "E_B/E_S",
            series: &s_r,
            legend: Legend::UpperRight,
            ..Default::default()
        },
    ];
    let mut grid = Grid::new(2);
    grid.share_x = Share::Row;
    write_panel_grid(&dir.join("gamma_ratio"), &panels, &grid)?;

    let power = |ys: &[f64], color: usize, label: &str| -> Vec<Series> {
        let pts: Vec<(f64, f64)> = d.iter().copied().zip(ys.iter().copied()).collect();
        let mut out = vec![Series::new(label, pts.clone(), Style::Points, color)];
        if let Some(f) = fit_power(&pts, 500, 1) {
            let (lo, hi) = d
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
            let c = f.intercept.value.exp();
            let curve = (0..=20)
                .map(|k| {
                    let v = lo * (hi / lo).powf(k as f64 / 20.0);
                    (v, c * v.powf(f.slope.value))
                })
                .collect();
            out.push(Series::new(
                format!("~ {dname}^{}", fmt_est(&f.slope, 3)),
                curve,
                Style::Dashed,
                color,
            ));
        }
        out
    };
    let nl = power(
        &rows.iter().map(|r| r.n_l0_squared).collect::<Vec<_>>(),
        0,
        "N l0^2",
    );
    let l0 = power(&rows.iter().map(|r| r.l0).collect::<Vec<_>>(), 1, "l0");
    let eps = power(
        &rows.iter().map(|r| r.e_per_length).collect::<Vec<_>>(),
        2,
        "eps",
    );
    let panels = [
        Panel {
            title: "N l0^2",
            x_label: dname,
            y_label: "N l0^2",
            x_log: true,
            y_log: true,
            series: &nl,
            legend: Legend::LowerLeft,
            ..Default::default()
        },
        Panel {
            title: "mean ridge length l0",
            x_label: dname,
            y_label: "l0 (lattice units)",
            x_log: true,
            y_log: true,
            series: &l0,
            legend: Legend::LowerLeft,
            ..Default::default()
        },
        Panel {
            title: "ridge energy per unit length",
            x_label: dname,
            y_label: "eps",
            x_log: true,
            y_log: true,
            series: &eps,
            legend: Legend::UpperLeft,
            ..Default::default()
        },
    ];
    let mut grid = Grid::new(3);
    grid.share_x = Share::Row;
    write_panel_grid(&dir.join("scaling"), &panels, &grid)?;

    let by_r = |f: &dyn Fn(&SeriesRow) -> f64| -> Vec<(f64, f64)> {
        rows.iter()
            .map(|r| (r.r_wall, f(r)))
            .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.1.is_finite())
            .collect()
    };
    let series = [
        Series::new("work of the wall W", by_r(&|r| r.w_wall), Style::Points, 0),
        Series::new(
            "stored energy E_B + E_S of the sheet",
            by_r(&|r| r.e_sheet),
            Style::Triangles,
            1,
        ),
        Series::new(
            "energy of the ridges",
            by_r(&|r| r.e_ridges),
            Style::Points,
            2,
        ),
    ];
    write_loglog(
        &dir.join("energy_vs_r"),
        &LogLog {
            title: "Work of the wall and the energy stored in ridges",
            x_label: "wall radius R",
            y_label: "energy",
            series: &series,
            vlines: &[],
            legend: Legend::UpperRight,
        },
    )
}
