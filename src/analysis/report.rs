//! `crumple analyze`: the density analysis of one or more runs, their fits, the work of the wall,
//! the tables and the figures (docs/density.md).
//!
//! Per run (RUN_DIR/analysis/): `density.csv` (a row per state snapshot), `work.csv` (a row per
//! thermo row), `work_vs_r.png/.svg`, `void_cross_section.png`, and with `voxel_check`
//! `voxel_check.csv`. For all runs together (the first run's analysis/ or `figures`): `fits.csv`
//! (power law D ~ P*^s), `whole_range.csv` (the forms of [`super::whole_range`] ranked by AICc),
//! `work_fit.csv` (W ~ R^e against 1 − 1/α), and the overlay figures `d1_vs_pstar`,
//! `d2_vs_pstar`.
//!
//! Three density series are fitted per run: `d1` and `d2` at the snapshots, and `d1_thermo`,
//! D1 at every thermo row (D1 and P* are in thermo.csv, so that curve is as dense as the thermo
//! output; D2 needs the snapshots' geometry).

use super::density::{analyze_run, voxel_check, DensityOptions, DensityRow, RunDensities};
use super::fit::{fit_power_law, PowerLaw, Region, MIN_POINTS};
use super::plot::{write_loglog, write_panels, Legend, LogLog, Series, Style, VLine};
use super::whole_range::{fit_whole_range, Form, WholeRangeFit};
use super::work::{
    balance_before_contact, crumpled_from, cup_end, fit_offset_power, predicted_exponent,
    r_range_of_window, work_rows, Table, WorkRow, CUP_D1_MAX, CUP_RATIO,
};
use crate::config::read_resolved as read_config;
use crate::config::{Config, ModuliKind};
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What `crumple analyze` was asked.
#[derive(Debug, Clone)]
pub struct AnalyzeOptions {
    pub run_dirs: Vec<PathBuf>,
    pub figures: Option<PathBuf>,
    /// The void's probe (default: the envelope, [`super::density::ENVELOPE_FRACTION`] of R).
    pub probe: Option<super::density::Probe>,
    pub voxel: Option<f64>,
    /// Also the open pores of a probe of this radius (`pore_volume`, `d2_pores`).
    pub pores: Option<f64>,
    /// The power-law window (automatic or given).
    pub region: Region,
    /// The P* window of the whole-range fits; default: from the power-law window's lower end
    /// to the highest pressure.
    pub whole_range: Option<(f64, f64)>,
    /// Also recompute each snapshot's void with half the voxel.
    pub voxel_check: bool,
    /// Add the void's exact three-bead probe corners (`VoidOptions::corners`); `None`: the
    /// probe's default ([`DensityOptions::corners`]).
    pub corners: Option<bool>,
    /// Bootstrap resamples of every fit.
    pub boots: usize,
}

/// Parses `LO:HI` (0 < LO < HI) of the option `name`.
pub fn parse_range(name: &str, r: &str) -> Result<(f64, f64)> {
    let parsed = r
        .split_once(':')
        .and_then(|(a, b)| Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?)));
    match parsed {
        Some((lo, hi)) if lo > 0.0 && hi > lo && hi.is_finite() => Ok((lo, hi)),
        _ => anyhow::bail!("{name} = {r}: give LO:HI with 0 < LO < HI (P* values)"),
    }
}

fn write_csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header)?;
    for r in rows {
        w.write_record(r)?;
    }
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
    crate::io::write_atomic(path, &bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Writes `rows` as CSV with a header from their field names, atomically.
pub(crate) fn serialize_csv<T: serde::Serialize>(path: &Path, rows: &[T]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)?;
    }
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
    crate::io::write_atomic(path, &bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// A number for a CSV cell: shortest round trip, empty when not finite.
fn num(v: f64) -> String {
    if v.is_finite() {
        v.to_string()
    } else {
        String::new()
    }
}

/// The label of a run in the figures: its directory name, k_B (or κ̃), elastic or plastic.
pub fn run_label(dir: &Path, cfg: &Config) -> String {
    let name = dir
        .file_name()
        .map_or("run".into(), |n| n.to_string_lossy().to_string());
    let modulus = match cfg.material.moduli.unwrap_or_default() {
        ModuliKind::Continuum => "k_B",
        ModuliKind::Lattice => "κ̃",
    };
    let kind = if cfg.material.plastic.unwrap_or(false) {
        "plastic"
    } else {
        "elastic"
    };
    format!("{name}: {modulus} = {}, {kind}", cfg.material.k_bend)
}

/// The fits of one density series of one run.
struct SeriesFits {
    name: &'static str,
    points: Vec<(f64, f64)>,
    power: Option<PowerLaw>,
    whole: Vec<WholeRangeFit>,
}

/// Everything computed for one run.
struct RunResult {
    dir: PathBuf,
    label: String,
    /// The wall was pressure-controlled (the relaxed states are the snapshots at the levels' ends).
    pressure: bool,
    rows: Vec<DensityRow>,
    work: Vec<WorkRow>,
    fits: Vec<SeriesFits>,
}

/// The P* window of the whole-range fits of a series `pts` (P*, D): given, or from the lower
/// end of the power-law window, or (without one) everything — but for a series that falls
/// first (D2) from the pressure where it is lowest. Every whole-range form increases with P*,
/// and D2 falls before it rises (the void of a loose ball is a larger share of V than the bead
/// volume gained), so its falling branch has no place in them. (D1 has no such branch; its P*
/// may fall for a while when a cup gives way, which is no reason to drop points.)
fn whole_window(
    opts: &AnalyzeOptions,
    power: Option<&PowerLaw>,
    pts: &[(f64, f64)],
    falls_first: bool,
) -> (f64, f64) {
    match (opts.whole_range, power) {
        (Some(w), _) => w,
        (None, Some(f)) => (f.p_min, f64::INFINITY),
        (None, None) if !falls_first => (0.0, f64::INFINITY),
        (None, None) => {
            let lowest = pts
                .iter()
                .filter(|&&(p, d)| p > 0.0 && d.is_finite())
                .min_by(|a, b| a.1.total_cmp(&b.1));
            (lowest.map_or(0.0, |&(p, _)| p), f64::INFINITY)
        }
    }
}

/// Whether `p_min` lies above the middle of the ln P* range of `points` (the positive ones): an
/// automatic window there is the upper end of the curve, not the low-pressure law the window is
/// meant to find.
fn upper_half(points: &[(f64, f64)], p_min: f64) -> bool {
    let (lo, hi) = points
        .iter()
        .filter(|&&(p, _)| p > 0.0 && p.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(p, _)| {
            (a.min(p.ln()), b.max(p.ln()))
        });
    lo < hi && p_min.ln() > 0.5 * (lo + hi)
}

/// Fits a series: `points` all of it (for the figure), `fit_points` the part after the cup.
fn fit_series(
    name: &'static str,
    falls_first: bool,
    points: Vec<(f64, f64)>,
    fit_points: &[(f64, f64)],
    opts: &AnalyzeOptions,
    text: &mut String,
) -> SeriesFits {
    let power = fit_power_law(fit_points, opts.region, opts.boots, 1);
    match &power {
        Some(f) => {
            let _ = writeln!(
                text,
                "{name}: D ~ P*^s, s = {:.4} [{:.4}, {:.4}], alpha = s/(3-2s) = {:.4} [{:.4}, {:.4}] (95% bootstrap), {} points, P* {:.3e}..{:.3e} ({}), rms {:.3}",
                f.s, f.s_lo, f.s_hi, f.alpha, f.alpha_lo, f.alpha_hi, f.n, f.p_min, f.p_max,
                if f.automatic { "found automatically" } else { "given" }, f.rms
            );
            // (D2 falls before it rises: its power law can only be the upper part.)
            if matches!(opts.region, Region::Auto { .. })
                && !falls_first
                && upper_half(fit_points, f.p_min)
            {
                let _ = writeln!(
                    text,
                    "{name}: note: that window lies in the upper half of the series' ln P* range, where a curve bends towards its maximal density: it is the widest one power law within the tolerance, not a low-pressure one; --fit-range LO:HI fits a given window"
                );
            }
        }
        None => {
            let _ = writeln!(
                text,
                "{name}: no power-law window of at least {MIN_POINTS} points"
            );
        }
    }
    let (lo, hi) = whole_window(opts, power.as_ref(), fit_points, falls_first);
    let window: Vec<(f64, f64)> = fit_points
        .iter()
        .copied()
        // A hair's tolerance: the power-law window's ends are exp(ln P*).
        .filter(|&(p, _)| p >= lo * (1.0 - 1e-12) && p <= hi * (1.0 + 1e-12))
        .collect();
    let whole = fit_whole_range(&window, &Form::ALL, opts.boots, 2);
    if whole.is_empty() {
        let _ = writeln!(
            text,
            "{name}: whole range: too few points ({} with P* in [{lo:.3e}, {hi:.3e}]) for any form",
            window.len()
        );
    } else {
        let b = &whole[0];
        let _ = writeln!(
            text,
            "{name}: whole range, {} points, P* {:.3e}..{:.3e}: AICc ranks {}",
            b.n,
            b.p_min,
            b.p_max,
            whole
                .iter()
                .map(|f| format!(
                    "{} (dAICc {:.1}, weight {:.2}{})",
                    f.form.name(),
                    f.delta_aicc,
                    f.weight,
                    if f.at_bound { ", at a bound" } else { "" }
                ))
                .collect::<Vec<_>>()
                .join(" > ")
        );
        let mut line = format!(
            "{name}: best {} = {}: s = {:.4} [{:.4}, {:.4}], alpha = {:.4} [{:.4}, {:.4}]",
            b.form.name(),
            b.form.formula(),
            b.s,
            b.s_lo,
            b.s_hi,
            b.alpha,
            b.alpha_lo,
            b.alpha_hi
        );
        if b.form.k() >= 3 {
            let _ = write!(
                line,
                ", D_max = {:.4} [{:.4}, {:.4}]",
                b.params[2], b.params_lo[2], b.params_hi[2]
            );
        }
        if let Some(sn) = b.form.shape_name() {
            let _ = write!(
                line,
                ", {sn} = {:.4} [{:.4}, {:.4}]",
                b.params[3], b.params_lo[3], b.params_hi[3]
            );
        }
        let _ = writeln!(text, "{line}, rms {:.3} in ln P*", b.rms);
    }
    SeriesFits {
        name,
        points,
        power,
        whole,
    }
}

fn analyze_one(dir: &Path, opts: &AnalyzeOptions, text: &mut String) -> Result<RunResult> {
    let cfg = read_config(&dir.join("config.toml"))?;
    let h = cfg.h();
    let mut dopts = DensityOptions::envelope(cfg.output.thermo_every.unwrap_or(1000));
    if let Some(p) = opts.probe {
        dopts.probe = p;
    }
    if let Some(v) = opts.voxel {
        anyhow::ensure!(v > 0.0 && v.is_finite(), "--voxel = {v}: must be > 0");
        dopts.voxel = Some(v);
    }
    if let Some(p) = opts.pores {
        anyhow::ensure!(p > 0.0 && p.is_finite(), "--pores = {p}: must be > 0");
        dopts.pores = Some(p);
    }
    dopts.corners = opts.corners;
    let RunDensities { rows, last_section } = analyze_run(dir, &cfg, &dopts)?;
    let out = dir.join("analysis");
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;

    // A picture of the void in the z = 0 plane of the last state (docs/density.md): the last
    // snapshot's, computed with its row, unless a checkpoint is later.
    let last = crate::run::find_state(dir, None)?;
    let (step, cs) = match last_section {
        Some((path, cs)) if path == last => (rows.last().map_or(0, |r| r.step), cs),
        _ => {
            let st = crate::evaluate::load_state(&last, None)?;
            let r = st.r_wall.unwrap_or(cfg.wall.r_start.unwrap_or(1.0));
            let cs = super::void::void_cross_section(&st.x, r, &dopts.void_at(h, r))
                .map_err(|e| anyhow::anyhow!("{}: {e}", last.display()))?;
            (st.step, cs)
        }
    };
    let pic = out.join("void_cross_section.png");
    super::plot::write_cross_section(&pic, &cs, 3)
        .map_err(|e| anyhow::anyhow!("{}: {e}", pic.display()))?;
    let _ = writeln!(
        text,
        "void cross-section (z = 0, step {step}) -> {}",
        pic.display()
    );

    let path = out.join("density.csv");
    serialize_csv(&path, &rows)?;
    let _ = writeln!(
        text,
        "{}: {} snapshots -> {}",
        dir.display(),
        rows.len(),
        path.display()
    );
    let _ = writeln!(
        text,
        "step,d1,d2,p_star,v_void_frac,v_wedged_frac,es_over_eb"
    );
    for r in &rows {
        let _ = writeln!(
            text,
            "{},{:.5},{:.5},{:.4e},{:.4},{:.4},{:.3}",
            r.step, r.d1, r.d2, r.p_star, r.v_void_frac, r.v_wedged_frac, r.es_over_eb
        );
    }

    if opts.voxel_check {
        let check = voxel_check(dir, &cfg, &dopts, &rows)?;
        let path = out.join("voxel_check.csv");
        serialize_csv(&path, &check)?;
        let _ = writeln!(
            text,
            "voxel check (each row's voxel -> half of it) -> {}",
            path.display()
        );
        let _ = writeln!(
            text,
            "step,d1,void_rel_change,d2_rel_change,free_rel_change,reached_rel_change"
        );
        for c in &check {
            let _ = writeln!(
                text,
                "{},{:.4},{:+.3e},{:+.3e},{:+.3e},{:+.3e}",
                c.step,
                c.d1,
                c.void_rel_change,
                c.d2_rel_change,
                c.free_rel_change,
                c.reached_rel_change
            );
        }
    }

    let thermo = Table::read(&dir.join("thermo.csv")).map_err(|e| anyhow::anyhow!(e))?;
    let work = work_rows(&thermo).map_err(|e| anyhow::anyhow!(e))?;

    // Rows of an axisymmetric cup (docs/robustness.md) describe the cup, not a crumpled ball:
    // the fits use the rows after it.
    let from = crumpled_from(&work);
    if let Some((step, d1)) = cup_end(&work) {
        let _ = writeln!(
            text,
            "cup: E_stretch/E_bend > {CUP_RATIO} (at D1 < {CUP_D1_MAX}) until step {step} (D1 = {d1:.4}); the fits use the steps from {from} on"
        );
    }
    let mut fits = Vec::new();
    // (name, whether the series falls before it rises (see `whole_window`), points).
    for (name, falls_first, pts) in [
        (
            "d1",
            false,
            rows.iter()
                .map(|r| (r.step, r.p_star, r.d1))
                .collect::<Vec<_>>(),
        ),
        (
            "d2",
            true,
            rows.iter().map(|r| (r.step, r.p_star, r.d2)).collect(),
        ),
        (
            "d1_thermo",
            false,
            work.iter().map(|w| (w.step, w.p_star, w.d1)).collect(),
        ),
    ] {
        let all: Vec<(f64, f64)> = pts.iter().map(|&(_, p, d)| (p, d)).collect();
        let after: Vec<(f64, f64)> = pts
            .iter()
            .filter(|&&(s, _, _)| s >= from)
            .map(|&(_, p, d)| (p, d))
            .collect();
        if name == "d1_thermo" && cfg.pressure_control() {
            // Under the pressure-controlled wall the thermo rows are the levels' plateaus (many
            // rows of one state: a bootstrap over them would count one level many times) and the
            // transients between them; the relaxed levels are the snapshots, series d1.
            let _ = writeln!(
                text,
                "d1_thermo: not fitted (pressure-controlled wall: the relaxed levels are the snapshots, series d1)"
            );
            fits.push(SeriesFits {
                name,
                points: all,
                power: None,
                whole: Vec::new(),
            });
            continue;
        }
        fits.push(fit_series(name, falls_first, all, &after, opts, text));
    }

    Ok(RunResult {
        dir: dir.to_owned(),
        label: run_label(dir, &cfg),
        pressure: cfg.pressure_control(),
        rows,
        work,
        fits,
    })
}

/// The W ~ R^e fit of a run and its comparison with 1 − 1/α: rows of work_fit.csv, work.csv and
/// the figure work_vs_r.
///
/// W = ∫ F dR from the start (the paper's definition). The window: the rows of the D1
/// power-law window (after a cup), where F ~ R^(−1/α) holds; automatic when there is none.
/// There W = W0 + c·R^e ([`super::work::fit_offset_power`]: the constant is the work done
/// before the window less the integral's upper end, which would bias a plain log–log slope,
/// also reported, towards 0 until R ≪ the window's start).
fn work_analysis(
    res: &RunResult,
    opts: &AnalyzeOptions,
    text: &mut String,
    table: &mut Vec<Vec<String>>,
) -> Result<()> {
    let from = crumpled_from(&res.work);
    // Under the pressure-controlled wall a level's thermo rows are one state many times over and
    // the rows between levels transients: the fit uses the relaxed states, the levels' ends.
    let level_ends: std::collections::HashSet<u64> = res.rows.iter().map(|r| r.step).collect();
    let relaxed = |step: u64| !res.pressure || level_ends.contains(&step);
    let after: Vec<WorkRow> = res
        .work
        .iter()
        .filter(|w| w.step >= from && relaxed(w.step))
        .cloned()
        .collect();
    let pts: Vec<(f64, f64)> = after.iter().map(|w| (w.r_wall, w.w)).collect();
    let src = ["d1_thermo", "d1"].iter().find_map(|n| {
        res.fits
            .iter()
            .find(|f| f.name == *n)
            .and_then(|f| f.power.as_ref().map(|p| (f.name, p)))
    });
    let (region, window) = match src
        .and_then(|(n, p)| r_range_of_window(&after, p.p_min, p.p_max).map(|(lo, hi)| (n, lo, hi)))
    {
        Some((n, lo, hi)) => (Region::Given { lo, hi }, format!("{n} power-law window")),
        None => (Region::Auto { tol: 0.03 }, "automatic".to_string()),
    };
    let loglog = fit_power_law(&pts, region, opts.boots, 3);
    let fit = loglog
        .as_ref()
        .and_then(|f| fit_offset_power(&pts, f.p_min, f.p_max, opts.boots, 5));
    // The stored energy over the same rows (the paper compares its scaling with W's).
    let stored_pts: Vec<(f64, f64)> = after.iter().map(|w| (w.r_wall, w.e_stored)).collect();
    let stored = loglog.as_ref().and_then(|f| {
        fit_power_law(
            &stored_pts,
            Region::Given {
                lo: f.p_min,
                hi: f.p_max,
            },
            opts.boots,
            4,
        )
    });
    let source = if res.work.iter().any(|w| w.w_wall.is_some()) {
        "w_wall column"
    } else {
        "sum of P dV over the thermo rows"
    };
    let end = res.work.last();
    let _ = writeln!(
        text,
        "work: W = {:.4e} at R = {:.4} ({source})",
        end.map_or(f64::NAN, |w| w.w),
        end.map_or(f64::NAN, |w| w.r_wall),
    );
    if let Some(w) = end {
        if let Some(b) = w.balance {
            let _ = writeln!(
                text,
                "work: balance dE_total + Q_bath + Q_limit + Q_plastic = {b:.4e} against W = {:.4e} ({:+.2e} relative)",
                w.w,
                (b - w.w) / w.w
            );
            if let Some((step, e)) = balance_before_contact(&res.work) {
                if e != 0.0 {
                    let _ = writeln!(
                        text,
                        "work: of that, {e:.4e} ({:+.2e}) before the wall's first work (to step {step}: the initial sheet's perturbation relaxing); the compression's own {:+.2e} relative",
                        e / w.w,
                        (b - w.w - e) / w.w
                    );
                }
            }
        }
    }
    match (&fit, &loglog) {
        (Some(f), Some(l)) => {
            let _ = writeln!(
                text,
                "work: W = W0 + c R^e, e = {:.3} [{:.3}, {:.3}], W0 = {:.4e}, over R {:.3}..{:.3} ({} rows, {window}, rms {:.3}); plain log-log slope {:.3} [{:.3}, {:.3}]",
                f.e, f.e_lo, f.e_hi, f.w0, f.r_min, f.r_max, f.n, f.rms, l.s, l.s_lo, l.s_hi
            );
        }
        _ => {
            let _ = writeln!(text, "work: no W ~ R^e fit ({window})");
        }
    }
    if let Some(f) = &stored {
        let _ = writeln!(
            text,
            "work: E_stored ~ R^e over the same rows, e = {:.3} [{:.3}, {:.3}]",
            f.s, f.s_lo, f.s_hi
        );
    }
    let fitted: Vec<(&str, Option<&PowerLaw>)> = {
        let v: Vec<_> = res
            .fits
            .iter()
            .filter_map(|sf| sf.power.as_ref().map(|p| (sf.name, Some(p))))
            .collect();
        if v.is_empty() {
            vec![("", None)]
        } else {
            v
        }
    };
    for (name, p) in fitted {
        if let Some(p) = p {
            let _ = writeln!(
                text,
                "work: prediction 1 - 1/alpha from {name} (alpha = {:.4}) = {:.3} [{:.3}, {:.3}]",
                p.alpha,
                predicted_exponent(p.alpha),
                predicted_exponent(p.alpha_lo),
                predicted_exponent(p.alpha_hi)
            );
        }
        let e = fit.as_ref();
        let l = loglog.as_ref();
        let st = stored.as_ref();
        let o = |v: Option<f64>| v.map_or(String::new(), num);
        table.push(vec![
            res.dir.display().to_string(),
            o(e.map(|f| f.e)),
            o(e.map(|f| f.e_lo)),
            o(e.map(|f| f.e_hi)),
            o(e.map(|f| f.w0)),
            o(l.map(|f| f.s)),
            o(l.map(|f| f.s_lo)),
            o(l.map(|f| f.s_hi)),
            o(e.map(|f| f.r_min)),
            o(e.map(|f| f.r_max)),
            e.map_or(String::new(), |f| f.n.to_string()),
            o(e.map(|f| f.rms)),
            o(st.map(|f| f.s)),
            o(st.map(|f| f.s_lo)),
            o(st.map(|f| f.s_hi)),
            window.clone(),
            source.to_string(),
            name.to_string(),
            o(p.map(|p| p.alpha)),
            o(p.map(|p| p.alpha_lo)),
            o(p.map(|p| p.alpha_hi)),
            o(p.map(|p| predicted_exponent(p.alpha))),
            o(p.map(|p| predicted_exponent(p.alpha_lo))),
            o(p.map(|p| predicted_exponent(p.alpha_hi))),
        ]);
    }

    // work.csv and the figure.
    let out = res.dir.join("analysis");
    let path = out.join("work.csv");
    serialize_csv(&path, &res.work)?;
    let _ = writeln!(text, "work table -> {}", path.display());
    let mut series = vec![Series::new(
        format!("W = ∫F dR ({source})"),
        res.work.iter().map(|w| (w.r_wall, w.w)).collect(),
        Style::Thin,
        0,
    )];
    if res.work.iter().any(|w| w.w_wall.is_some()) {
        series.push(Series::new(
            "Σ P ΔV over the thermo rows",
            res.work.iter().map(|w| (w.r_wall, w.w_integral)).collect(),
            Style::Dashed,
            5,
        ));
    }
    series.push(Series::new(
        "E_stored = E_stretch + E_bend + E_WCA",
        res.work.iter().map(|w| (w.r_wall, w.e_stored)).collect(),
        Style::Thin,
        1,
    ));
    if res.work.iter().all(|w| w.balance.is_some()) {
        series.push(Series::new(
            "ΔE_total + Q_bath + Q_limit + Q_plastic",
            res.work
                .iter()
                .map(|w| (w.r_wall, w.balance.unwrap_or(f64::NAN)))
                .collect(),
            Style::Dashed,
            2,
        ));
    }
    let mut vlines = Vec::new();
    if let Some(f) = &fit {
        let (lo, hi) = (f.r_min, f.r_max);
        let curve = |r: f64| f.w0 + f.c * r.powf(f.e);
        series.push(Series::new(
            format!("fit W0 + c R^e: e = {:.2}", f.e),
            (0..=50)
                .map(|i| {
                    let r = lo * (hi / lo).powf(i as f64 / 50.0);
                    (r, curve(r))
                })
                .collect(),
            Style::Line,
            3,
        ));
        vlines.push(VLine { x: lo, color: 3 });
        vlines.push(VLine { x: hi, color: 3 });
        if let Some((n, p)) = src {
            // W0 + c' R^(1 − 1/α) through the fit's ends, for comparison.
            let e = predicted_exponent(p.alpha);
            let c2 = (curve(lo) - curve(hi)) / (lo.powf(e) - hi.powf(e));
            let w02 = curve(lo) - c2 * lo.powf(e);
            series.push(Series::new(
                format!("W0' + c' R^(1 − 1/α), 1 − 1/α = {e:.2} (α of {n})"),
                (0..=50)
                    .map(|i| {
                        let r = lo * (hi / lo).powf(i as f64 / 50.0);
                        (r, w02 + c2 * r.powf(e))
                    })
                    .collect(),
                Style::Dashed,
                4,
            ));
        }
    }
    let stem = out.join("work_vs_r");
    let title = format!("Work and energy against R: {}", res.label);
    match write_loglog(
        &stem,
        &LogLog {
            title: &title,
            x_label: "R (wall radius)",
            y_label: "energy",
            series: &series,
            vlines: &vlines,
            legend: Legend::LowerLeft,
        },
    ) {
        Ok(()) => {
            let _ = writeln!(text, "figure -> {}.png, .svg", stem.display());
        }
        Err(e) => {
            let _ = writeln!(text, "no figure work_vs_r: {e}");
        }
    }
    Ok(())
}

const WHOLE_HEADER: [&str; 34] = [
    "run",
    "density",
    "form",
    "formula",
    "best",
    "n",
    "k",
    "p_min",
    "p_max",
    "d_min",
    "d_max_data",
    "A",
    "A_lo",
    "A_hi",
    "s",
    "s_lo",
    "s_hi",
    "alpha",
    "alpha_lo",
    "alpha_hi",
    "d_max",
    "d_max_lo",
    "d_max_hi",
    "shape_name",
    "shape",
    "shape_lo",
    "shape_hi",
    "rms",
    "aic",
    "aicc",
    "delta_aicc",
    "weight",
    "at_bound",
    "boots",
];

fn whole_row(run: &Path, density: &str, f: &WholeRangeFit) -> Vec<String> {
    let (a, a_lo, a_hi) = f.prefactor();
    let opt = |j: usize, v: &[f64]| v.get(j).map_or(String::new(), |x| num(*x));
    vec![
        run.display().to_string(),
        density.to_string(),
        f.form.name().to_string(),
        f.form.formula().to_string(),
        (f.delta_aicc == 0.0).to_string(),
        f.n.to_string(),
        f.form.k().to_string(),
        num(f.p_min),
        num(f.p_max),
        num(f.d_min),
        num(f.d_max_data),
        num(a),
        num(a_lo),
        num(a_hi),
        num(f.s),
        num(f.s_lo),
        num(f.s_hi),
        num(f.alpha),
        num(f.alpha_lo),
        num(f.alpha_hi),
        opt(2, &f.params),
        opt(2, &f.params_lo),
        opt(2, &f.params_hi),
        f.form.shape_name().unwrap_or("").to_string(),
        opt(3, &f.params),
        opt(3, &f.params_lo),
        opt(3, &f.params_hi),
        num(f.rms),
        num(f.aic),
        num(f.aicc),
        num(f.delta_aicc),
        num(f.weight),
        f.at_bound.to_string(),
        f.boots.to_string(),
    ]
}

/// The curve (P*(D), D) of a whole-range fit over its densities.
fn whole_curve(f: &WholeRangeFit) -> Vec<(f64, f64)> {
    (0..=100)
        .map(|i| {
            let d = f.d_min * (f.d_max_data / f.d_min).powf(i as f64 / 100.0);
            (f.p_star(d), d)
        })
        .collect()
}

/// Runs the analysis; returns what it prints.
pub fn analyze(opts: &AnalyzeOptions) -> Result<String> {
    anyhow::ensure!(!opts.run_dirs.is_empty(), "give at least one RUN_DIR");
    let mut text = String::new();
    let mut results = Vec::new();
    for dir in &opts.run_dirs {
        results.push(analyze_one(dir, opts, &mut text)?);
    }
    let fig_dir = opts
        .figures
        .clone()
        .unwrap_or_else(|| opts.run_dirs[0].join("analysis"));
    std::fs::create_dir_all(&fig_dir)
        .with_context(|| format!("cannot create {}", fig_dir.display()))?;

    // fits.csv and whole_range.csv.
    let mut fits_rows = Vec::new();
    let mut whole_rows = Vec::new();
    for r in &results {
        for sf in &r.fits {
            if let Some(f) = &sf.power {
                fits_rows.push(vec![
                    r.dir.display().to_string(),
                    sf.name.to_string(),
                    num(f.s),
                    num(f.s_lo),
                    num(f.s_hi),
                    num(f.alpha),
                    num(f.alpha_lo),
                    num(f.alpha_hi),
                    num(f.p_min),
                    num(f.p_max),
                    f.n.to_string(),
                    num(f.rms),
                    f.automatic.to_string(),
                ]);
            }
            for w in &sf.whole {
                whole_rows.push(whole_row(&r.dir, sf.name, w));
            }
        }
    }
    let path = fig_dir.join("fits.csv");
    write_csv(
        &path,
        &[
            "run",
            "density",
            "s",
            "s_lo",
            "s_hi",
            "alpha",
            "alpha_lo",
            "alpha_hi",
            "p_min",
            "p_max",
            "n",
            "rms",
            "automatic",
        ],
        &fits_rows,
    )?;
    let _ = writeln!(text, "fits -> {}", path.display());
    let path = fig_dir.join("whole_range.csv");
    write_csv(&path, &WHOLE_HEADER, &whole_rows)?;
    let _ = writeln!(text, "whole-range fits -> {}", path.display());

    // Work and energy.
    let mut work_table = Vec::new();
    for r in &results {
        work_analysis(r, opts, &mut text, &mut work_table)?;
    }
    let path = fig_dir.join("work_fit.csv");
    write_csv(
        &path,
        &[
            "run",
            "e",
            "e_lo",
            "e_hi",
            "w0",
            "e_loglog",
            "e_loglog_lo",
            "e_loglog_hi",
            "r_min",
            "r_max",
            "n",
            "rms",
            "e_stored",
            "e_stored_lo",
            "e_stored_hi",
            "window",
            "work_from",
            "alpha_from",
            "alpha",
            "alpha_lo",
            "alpha_hi",
            "predicted_e",
            "predicted_e_lo",
            "predicted_e_hi",
        ],
        &work_table,
    )?;
    let _ = writeln!(text, "work fits -> {}", path.display());

    // The overlay figures: D against P* (top) and the volume fractions (bottom).
    for (name, title, y_label, density, fitted) in [
        (
            "d1_vs_pstar",
            "D1 against P*",
            "D1 = N (h/2)³ / R³",
            "d1",
            ["d1_thermo", "d1"],
        ),
        (
            "d2_vs_pstar",
            "D2 against P*",
            "D2 = πR0²h / (V − ΔV_void + ΔV_wedged)",
            "d2",
            ["d2", "d2"],
        ),
    ] {
        let mut top = Vec::new();
        let mut bottom = Vec::new();
        let mut vlines = Vec::new();
        for (k, r) in results.iter().enumerate() {
            let pts: Vec<(f64, f64)> = r
                .fits
                .iter()
                .find(|f| f.name == density)
                .map_or(Vec::new(), |f| f.points.clone());
            top.push(Series::new(r.label.clone(), pts, Style::Points, k));
            if density == "d1" {
                // D1 at every thermo row, as a thin curve behind the snapshots.
                let th: Vec<(f64, f64)> = r.work.iter().map(|w| (w.p_star, w.d1)).collect();
                top.push(Series::new("", th, Style::Thin, k));
            }
            let sf = fitted
                .iter()
                .find_map(|n| r.fits.iter().find(|f| f.name == *n && f.power.is_some()))
                .or_else(|| r.fits.iter().find(|f| f.name == fitted[0]));
            if let Some(sf) = sf {
                if let Some(f) = &sf.power {
                    top.push(Series::new(
                        format!(
                            "power law ({}): s = {:.3}, α = {:.3}",
                            sf.name, f.s, f.alpha
                        ),
                        [f.p_min, f.p_max]
                            .iter()
                            .map(|&p| (p, f.prefactor * p.powf(f.s)))
                            .collect(),
                        Style::Line,
                        k,
                    ));
                    vlines.push(VLine {
                        x: f.p_min,
                        color: k,
                    });
                    vlines.push(VLine {
                        x: f.p_max,
                        color: k,
                    });
                }
                // A best form with a parameter at its bound is not a fit: listed, not drawn.
                if let Some(w) = sf.whole.first().filter(|w| !w.at_bound) {
                    top.push(Series::new(
                        format!(
                            "whole range ({}): {}, AICc weight {:.2}",
                            sf.name,
                            w.form.name(),
                            w.weight
                        ),
                        whole_curve(w),
                        Style::Dashed,
                        k,
                    ));
                }
            }
            // Wedged fractions below 1e-7 (a pair barely touching) are left out of the log axis.
            let (void_label, wedged_label) = if k == 0 {
                ("ΔV_void/V (●, solid)", "ΔV_wedged/V (▲, dashed)")
            } else {
                ("", "")
            };
            bottom.push(Series::new(
                void_label,
                r.rows.iter().map(|x| (x.p_star, x.v_void_frac)).collect(),
                Style::Points,
                k,
            ));
            bottom.push(Series::new(
                wedged_label,
                r.rows
                    .iter()
                    .filter(|x| x.v_wedged_frac >= 1e-7)
                    .map(|x| (x.p_star, x.v_wedged_frac))
                    .collect(),
                Style::Triangles,
                k,
            ));
        }
        let stem = fig_dir.join(name);
        let panels = [
            LogLog {
                title,
                x_label: "P* = (P/Y)(R0/h)",
                y_label,
                series: &top,
                vlines: &vlines,
                legend: Legend::UpperLeft,
            },
            LogLog {
                title: "volume fractions (colours as above; wedged < 1e-7 not drawn)",
                x_label: "P* = (P/Y)(R0/h)",
                y_label: "fraction of V = 4πR³/3",
                series: &bottom,
                vlines: &vlines,
                legend: Legend::LowerLeft,
            },
        ];
        let drawn = write_panels(&stem, &panels, &[2.0, 1.0])
            .or_else(|e| write_loglog(&stem, &panels[0]).map_err(|e2| format!("{e}; {e2}")));
        match drawn {
            Ok(()) => {
                let _ = writeln!(text, "figure -> {}.png, .svg", stem.display());
            }
            Err(e) => {
                let _ = writeln!(text, "no figure {name}: {e}");
            }
        }
    }

    // The local exponents of D1 and D2 with the power-law windows.
    let window = |r: &RunResult, names: &[&str]| {
        names.iter().find_map(|n| {
            r.fits
                .iter()
                .find(|f| f.name == *n)
                .and_then(|f| f.power.as_ref().map(|p| (p.p_min, p.p_max)))
        })
    };
    let curves: Vec<super::slopes::RunCurves> = results
        .iter()
        .map(|r| super::slopes::RunCurves {
            label: &r.label,
            d1: r.work.iter().map(|w| (w.p_star, w.d1)).collect(),
            d2: r.rows.iter().map(|x| (x.p_star, x.d2)).collect(),
            d1_window: window(r, &["d1_thermo", "d1"]),
            d2_window: window(r, &["d2"]),
        })
        .collect();
    let half_width = match opts.region {
        Region::Low { half_width, .. } => half_width,
        _ => super::fit::local_slope::HALF_WIDTH,
    };
    text.push_str(&super::slopes::write_local_slopes(
        &fig_dir, &curves, half_width,
    )?);
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(whole_range: Option<(f64, f64)>) -> AnalyzeOptions {
        AnalyzeOptions {
            run_dirs: Vec::new(),
            figures: None,
            probe: None,
            voxel: None,
            pores: None,
            corners: Some(false),
            region: Region::Auto { tol: 0.03 },
            whole_range,
            voxel_check: false,
            boots: 10,
        }
    }

    /// The note on an automatic window: above the middle of ln P* (zero pressures left out).
    #[test]
    fn upper_half_is_the_middle_of_ln_p() {
        let pts = [
            (0.0, 0.1),
            (1e-3, 0.1),
            (1e-2, 0.2),
            (1e-1, 0.3),
            (1.0, 0.4),
            (10.0, 0.5),
        ];
        // ln P* from ln 1e-3 to ln 10: the middle is ln 0.1.
        assert!(!upper_half(&pts, 1e-3));
        assert!(!upper_half(&pts, 0.099));
        assert!(upper_half(&pts, 0.101));
        assert!(upper_half(&pts, 1.0));
        assert!(
            !upper_half(&pts[..2], 1e-3),
            "one positive pressure has no range"
        );
    }

    /// Without a power-law window the whole-range fits of D2 start where it is lowest (it falls,
    /// then rises), those of D1 take every point; a given window wins.
    #[test]
    fn whole_window_skips_the_falling_branch() {
        let pts = [
            (0.0, 1.05),
            (0.01, 0.90),
            (0.03, 0.72),
            (0.1, 0.59),
            (0.3, 0.54),
            (1.0, 0.68),
            (3.0, 0.86),
        ];
        assert_eq!(
            whole_window(&opts(None), None, &pts, true),
            (0.3, f64::INFINITY)
        );
        assert_eq!(
            whole_window(&opts(Some((0.01, 3.0))), None, &pts, true),
            (0.01, 3.0)
        );
        let rising: Vec<(f64, f64)> = pts.iter().map(|&(p, _)| (p, 0.1 + p)).collect();
        assert_eq!(
            whole_window(&opts(None), None, &rising, true),
            (0.01, f64::INFINITY)
        );
        assert_eq!(
            whole_window(&opts(None), None, &pts, false),
            (0.0, f64::INFINITY)
        );
    }
}
