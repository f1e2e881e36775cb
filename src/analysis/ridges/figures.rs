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

/// States with at least this many ridges enter the run figures (a three-parameter histogram fit of fewer is not worth drawing).
pub const MIN_RIDGES: usize = 50;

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

/// A column of `series.csv`.
type Column = fn(&SeriesRow) -> f64;

/// A fit's own interval of a quantity of a row, where it has one.
type Interval<'a> = Option<&'a dyn Fn(&SeriesRow) -> (f64, f64)>;

/// One curve of the run figures: a run's rows, or the means of a condition's runs with their
/// standard errors (drawn as error bars).
#[derive(Debug, Clone)]
pub struct Curve {
    pub label: String,
    pub rows: Vec<SeriesRow>,
    pub se: Option<Vec<SeriesRow>>,
}

/// The density axis of the run figures: D2 where every curve has it for every snapshot and it
/// rises along the compression (each value at least 0.98 of the one before), else D1, which
/// always does. A D2 that falls while the wall closes in is no density axis.
pub fn density_axis(curves: &[Curve]) -> &'static str {
    let ok = curves.iter().all(|c| {
        c.rows.iter().all(|r| r.d2.is_finite())
            && c.rows.windows(2).all(|w| w[1].d2 >= 0.98 * w[0].d2)
    });
    if ok {
        "D2"
    } else {
        "D1"
    }
}

pub fn series_figures(dir: &Path, curves: &[Curve]) -> Result<(), String> {
    // Snapshots with too few ridges for the fits are left out; rows in order of the run.
    let curves: Vec<Curve> = curves
        .iter()
        .map(|c| {
            let keep: Vec<usize> = (0..c.rows.len())
                .filter(|&k| c.rows[k].n_ridges >= MIN_RIDGES)
                .collect();
            Curve {
                label: c.label.clone(),
                rows: keep.iter().map(|&k| c.rows[k].clone()).collect(),
                se: c
                    .se
                    .as_ref()
                    .map(|se| keep.iter().map(|&k| se[k].clone()).collect()),
            }
        })
        .filter(|c| c.rows.len() >= 2)
        .collect();
    if curves.is_empty() {
        return Ok(());
    }
    let dname = density_axis(&curves);
    let dens = |r: &SeriesRow| if dname == "D2" { r.d2 } else { r.d1 };
    let inv = format!("1/{dname}");
    let many = curves.len() > 1;
    let label = |c: &Curve, what: &str| {
        if many {
            format!("{what}, {}", c.label)
        } else {
            what.to_string()
        }
    };
    // A quantity of every curve against x(row), with its error bars: the pooled standard error,
    // else the fit's own interval where `interval` gives one.
    let series_of = |x: &dyn Fn(&SeriesRow) -> f64,
                     y: &dyn Fn(&SeriesRow) -> f64,
                     interval: Interval,
                     what: &str|
     -> Vec<Series> {
        curves
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let pts: Vec<(f64, f64)> = c.rows.iter().map(|r| (x(r), y(r))).collect();
                let s = Series::new(label(c, what), pts, Style::Points, k);
                match (&c.se, interval) {
                    (Some(se), _) => s.with_y_spread(&se.iter().map(y).collect::<Vec<f64>>()),
                    (None, Some(f)) => s.with_y_err(c.rows.iter().map(f).collect()),
                    (None, None) => s,
                }
            })
            .collect()
    };
    let s_g = series_of(
        &|r| 1.0 / dens(r),
        &|r| r.gamma,
        Some(&|r| (r.gamma_lo, r.gamma_hi)),
        "gamma",
    );
    let s_r = series_of(
        &|r| 1.0 / dens(r),
        &|r| r.e_bend_over_e_stretch,
        None,
        "E_B/E_S",
    );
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
            legend: Legend::LowerRight,
            ..Default::default()
        },
    ];
    let mut grid = Grid::new(2);
    grid.share_x = Share::Row;
    write_panel_grid(&dir.join("gamma_ratio"), &panels, &grid)?;

    // Power laws of every curve: its points and the fitted line, dashed, in its colour.
    let power = |y: &dyn Fn(&SeriesRow) -> f64, what: &str| -> Vec<Series> {
        let mut out = series_of(&dens, y, None, what);
        for (k, c) in curves.iter().enumerate() {
            let pts: Vec<(f64, f64)> = c.rows.iter().map(|r| (dens(r), y(r))).collect();
            let Some(f) = fit_power(&pts, 500, 1) else {
                continue;
            };
            let (lo, hi) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
                (a.min(p.0), b.max(p.0))
            });
            let cst = f.intercept.value.exp();
            let curve = (0..=20)
                .map(|j| {
                    let v = lo * (hi / lo).powf(j as f64 / 20.0);
                    (v, cst * v.powf(f.slope.value))
                })
                .collect();
            out.push(Series::new(
                format!("~ {dname}^{}", fmt_est(&f.slope, 3)),
                curve,
                Style::Dashed,
                k,
            ));
        }
        out
    };
    let nl = power(&|r| r.n_l0_squared, "N l0^2");
    let l0 = power(&|r| r.l0, "l0");
    let eps = power(&|r| r.e_per_length, "eps");
    let panel = |title, y_label, series, legend| Panel {
        title,
        x_label: dname,
        y_label,
        x_log: true,
        y_log: true,
        series,
        legend,
        ..Default::default()
    };
    let panels = [
        panel("N l0^2", "N l0^2", &nl[..], Legend::LowerLeft),
        panel(
            "mean ridge length l0",
            "l0 (lattice units)",
            &l0[..],
            Legend::LowerLeft,
        ),
        panel(
            "ridge energy per unit length",
            "eps",
            &eps[..],
            Legend::UpperLeft,
        ),
    ];
    let mut grid = Grid::new(3);
    grid.share_x = Share::Row;
    write_panel_grid(&dir.join("scaling"), &panels, &grid)?;

    let mut series = Vec::new();
    for (k, c) in curves.iter().enumerate() {
        let by_r = |f: &dyn Fn(&SeriesRow) -> f64| -> Vec<(f64, f64)> {
            c.rows
                .iter()
                .map(|r| (r.r_wall, f(r)))
                .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.1.is_finite())
                .collect()
        };
        let tag = if many {
            format!(", {}", c.label)
        } else {
            String::new()
        };
        let quantities: [(&str, Column, Style); 4] = [
            ("work of the wall W", |r| r.w_wall, Style::Thin),
            (
                "stored E_B + E_S of the sheet",
                |r| r.e_sheet,
                Style::Triangles,
            ),
            ("energy of the ridges", |r| r.e_ridges, Style::Points),
            ("N l0 eps", |r| r.n_l0_eps, Style::Dashed),
        ];
        for (what, f, style) in quantities {
            series.push(Series::new(format!("{what}{tag}"), by_r(&f), style, k));
        }
    }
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
