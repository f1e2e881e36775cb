//! `crumple ridges`: the ridge network of states or of every snapshot of runs, written as
//! tables, a JSON summary, labelled frames for the viewers and figures.
//!
//! For one state (in `OUT`, or `OUT/<state name>/` when several are given):
//! `ridges.csv` (a row per ridge), `vertices.csv`, `ridges.json` (the [`RidgeSummary`]),
//! `network.vtp` and `network.gsd` (the state with per-bead `facet` and `ridge` labels, −1 off
//! ridges, and per-bead `e_bend`, `e_stretch`), and the figures of [`super::figures`]. For a run
//! directory: the same for each state snapshot in `OUT/step_S/`, all their labelled frames in one
//! trajectory `OUT/network.gsd`, and `series.csv` with one row per snapshot (the paper's Figs.
//! 4b,c and 5) plus its figures.

use super::fields::{Moduli, SheetFields};
use super::figures::Curve;
use super::pool::{pool, PooledRow};
use super::summary::{summarize, Density, RidgeSummary};
use super::{find_ridges, Dual, Mesh, RidgeNetwork, RidgeOptions};
use crate::analysis::density::{
    density_row, frame_pressure, snapshot_paths, step_pressures, DensityOptions,
};
use crate::analysis::report::serialize_csv;
use crate::analysis::state::{run_config_of, Analysis, Frame};
use crate::config::read_resolved;
use crate::io::frame::{Field, Frame as ViewFrame};
use anyhow::{Context, Result};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What `crumple ridges` was asked.
#[derive(Debug, Clone)]
pub struct RidgesRequest {
    /// State files or run directories.
    pub inputs: Vec<PathBuf>,
    /// The model (default: each input's run config).
    pub config: Option<PathBuf>,
    pub out: Option<PathBuf>,
    /// The frame of a dump or GSD file (default: the last).
    pub step: Option<u64>,
    pub options: RidgeOptions,
    /// Compute D2 (the void and wedged volumes, ≈ 1 s per 62k-bead state) when the wall radius
    /// is known.
    pub d2: bool,
    /// Write figures.
    pub figures: bool,
}

/// A row of `series.csv`: one snapshot of a run.
#[derive(Debug, Clone, Default, Serialize, serde::Deserialize)]
pub struct SeriesRow {
    pub step: u64,
    pub r_wall: f64,
    pub d1: f64,
    pub d2: f64,
    pub p_star: f64,
    pub n_ridges: usize,
    pub mean_length: f64,
    pub total_length: f64,
    pub l0: f64,
    pub l0_lo: f64,
    pub l0_hi: f64,
    pub b: f64,
    pub n_l0_squared: f64,
    pub e_per_length: f64,
    pub gamma: f64,
    pub gamma_lo: f64,
    pub gamma_hi: f64,
    pub e_bend_over_e_stretch: f64,
    /// Σ over ridges of E_B + E_S.
    pub e_ridges: f64,
    /// N·ℓ0·ε: the paper's estimate of the total ridge energy.
    pub n_l0_eps: f64,
    /// The sheet's bending + stretching energy.
    pub e_sheet: f64,
    /// The wall's work up to this snapshot (thermo.csv `w_wall`, NaN when absent).
    pub w_wall: f64,
}

impl SeriesRow {
    fn of(s: &RidgeSummary, w_wall: f64) -> SeriesRow {
        let nan = f64::NAN;
        let est = |e: Option<crate::analysis::fit::Estimate>| {
            e.map_or((nan, nan, nan), |e| (e.value, e.lo, e.hi))
        };
        let (l0, l0_lo, l0_hi) = est(s.l0);
        let (g, g_lo, g_hi) = est(s.gamma);
        SeriesRow {
            step: s.step,
            r_wall: s.density.r_wall.unwrap_or(nan),
            d1: s.density.d1.unwrap_or(nan),
            d2: s.density.d2.unwrap_or(nan),
            p_star: s.density.p_star.unwrap_or(nan),
            n_ridges: s.n_ridges,
            mean_length: s.mean_length,
            total_length: s.total_length,
            l0,
            l0_lo,
            l0_hi,
            b: est(s.b).0,
            n_l0_squared: s.n_l0_squared.unwrap_or(nan),
            e_per_length: s.e_per_length,
            gamma: g,
            gamma_lo: g_lo,
            gamma_hi: g_hi,
            e_bend_over_e_stretch: s.e_bend_over_e_stretch,
            e_ridges: s.e_bend + s.e_stretch,
            n_l0_eps: s.n_ridges as f64 * l0 * s.e_per_length,
            e_sheet: s.e_bend_sheet + s.e_stretch_sheet,
            w_wall,
        }
    }
}

/// The sheet of an [`Analysis`] as the ridge analysis sees it.
pub struct Sheet<'a> {
    pub mesh: Mesh<'a>,
    pub dual: Dual,
    pub moduli: Moduli,
}

impl<'a> Sheet<'a> {
    pub fn of(an: &'a Analysis) -> Result<Sheet<'a>> {
        let mesh = Mesh::of(&an.sheet);
        let dual = Dual::new(&mesh).map_err(|e| anyhow::anyhow!(e))?;
        Ok(Sheet {
            mesh,
            dual,
            moduli: Moduli {
                kappa: an.model.bending.kappa,
                k: an.model.stretching.k,
            },
        })
    }
}

/// The network and summary of one frame.
pub struct StateRidges {
    pub fields: SheetFields,
    pub network: RidgeNetwork,
    pub summary: RidgeSummary,
}

/// The ridge analysis of `frame`; `density` its D1, D2, P* as far as known.
pub fn analyze_frame(
    sheet: &Sheet,
    frame: &Frame,
    density: Density,
    opts: &RidgeOptions,
) -> StateRidges {
    let x = &frame.state.x;
    let fields = SheetFields::new(&sheet.mesh, x, sheet.moduli, frame.state.theta_p.as_deref());
    let network = find_ridges(&sheet.mesh, &sheet.dual, &fields, x, opts);
    let summary = summarize(
        &frame.path.display().to_string(),
        frame.state.step,
        &network,
        density,
        opts,
    );
    StateRidges {
        fields,
        network,
        summary,
    }
}

/// D1, D2 and P* of `frame`: P* as `crumple analyze` has it ([`frame_pressure`]: a level's end
/// from `levels`, else the thermo rows near the step, else the wall pressure of the state); D2
/// only with `d2` and a known wall radius.
pub fn density_of(
    an: &Analysis,
    frame: &Frame,
    pressures: &[(u64, f64)],
    levels: &[(u64, f64)],
    window: u64,
    d2: bool,
) -> Result<Density> {
    let Some(r) = frame.r_wall else {
        return Ok(Density::default());
    };
    if d2 {
        let opts = DensityOptions::envelope(window);
        let (row, _) = density_row(an, frame, pressures, levels, &opts, false)
            .map_err(|e| anyhow::anyhow!("{}: {e}", frame.path.display()))?;
        return Ok(Density {
            r_wall: Some(r),
            d1: Some(row.d1),
            d2: Some(row.d2),
            p_star: Some(row.p_star),
        });
    }
    let p = frame_pressure(&an.model_at(frame, None), frame, pressures, levels, window);
    Ok(Density {
        r_wall: Some(r),
        d1: Some(an.d1(r)),
        d2: None,
        p_star: Some(an.p_star(p)),
    })
}

#[derive(Serialize)]
struct RidgeRow {
    id: usize,
    length: f64,
    length_3d: f64,
    e_bend: f64,
    e_stretch: f64,
    mean_angle_deg: f64,
    max_angle_deg: f64,
    n_hinges: usize,
    vertex_a: usize,
    vertex_b: usize,
}

/// The per-bead fields `facet`, `ridge`, `e_bend`, `e_stretch` and the per-triangle `facet` of
/// a state's network, for the viewers.
fn labels(sheet: &Sheet, r: &StateRidges) -> (Vec<Field>, Vec<Field>) {
    let (facet, ridge) = r.network.bead_labels(&sheet.mesh, &sheet.dual);
    let (eb, es) = r.fields.bead_energies(&sheet.mesh);
    (
        vec![
            Field::new("facet", facet),
            Field::new("ridge", ridge),
            Field::new("e_bend", eb),
            Field::new("e_stretch", es),
        ],
        vec![Field::new(
            "facet",
            r.network.facet.iter().map(|&f| f as f64).collect(),
        )],
    )
}

/// The viewer frame of `frame` with those fields (a state without a wall gets a box that holds
/// it).
fn view_frame<'a>(
    an: &'a Analysis,
    frame: &'a Frame,
    bead_fields: &'a [Field],
    tri_fields: &'a [Field],
) -> ViewFrame<'a> {
    let t = &an.sheet.topology;
    ViewFrame {
        step: frame.state.step,
        time: 0.0,
        r_wall: frame
            .r_wall
            .unwrap_or_else(|| frame.state.x.iter().map(|p| p.length()).fold(1.0, f64::max)),
        positions: &frame.state.x,
        bonds: &t.bonds,
        triangles: &t.triangles,
        bead_fields,
        triangle_fields: tri_fields,
        bead_diameter: Some(an.h()),
    }
}

/// Writes the tables, summary, labelled frames and figures of one state into `dir`.
pub fn write_state(
    dir: &Path,
    an: &Analysis,
    sheet: &Sheet,
    frame: &Frame,
    r: &StateRidges,
    figures: bool,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let rows: Vec<RidgeRow> = r
        .network
        .ridges
        .iter()
        .map(|g| RidgeRow {
            id: g.id,
            length: g.length,
            length_3d: g.length_3d,
            e_bend: g.e_bend,
            e_stretch: g.e_stretch,
            mean_angle_deg: g.mean_angle_deg,
            max_angle_deg: g.max_angle_deg,
            n_hinges: g.hinges.len(),
            vertex_a: g.vertex_a,
            vertex_b: g.vertex_b,
        })
        .collect();
    serialize_csv(&dir.join("ridges.csv"), &rows)?;
    serialize_csv(&dir.join("vertices.csv"), &r.network.vertices)?;
    let json = serde_json::to_string_pretty(&r.summary)?;
    let path = dir.join("ridges.json");
    crate::io::write_atomic(&path, json.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;

    let (bead_fields, tri_fields) = labels(sheet, r);
    let view = view_frame(an, frame, &bead_fields, &tri_fields);
    let vtp = dir.join("network.vtp");
    crate::io::vtk::write_vtp(&vtp, &view)
        .with_context(|| format!("cannot write {}", vtp.display()))?;
    let gsd = dir.join("network.gsd");
    let tmp = dir.join(".network.gsd.tmp");
    let _ = std::fs::remove_file(&tmp);
    let mut w = crate::io::gsd::GsdWriter::create(&tmp)?;
    w.write_frame(&view)?;
    drop(w);
    std::fs::rename(&tmp, &gsd).with_context(|| format!("cannot write {}", gsd.display()))?;
    if figures {
        super::figures::state_figures(dir, sheet, frame, r)
            .map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
    }
    Ok(())
}

fn summary_line(s: &RidgeSummary) -> String {
    let est = |e: Option<crate::analysis::fit::Estimate>, d: usize| {
        e.map_or("-".to_string(), |e| {
            format!("{:.d$} [{:.d$}, {:.d$}]", e.value, e.lo, e.hi)
        })
    };
    format!(
        "step {}: {} ridges, mean length {:.2}, l0 {}, B {}, gamma {}, E_B/E_S {:.3}, eps {:.4}, D1 {}, D2 {}, P* {}",
        s.step,
        s.n_ridges,
        s.mean_length,
        est(s.l0, 2),
        est(s.b, 3),
        est(s.gamma, 3),
        s.e_bend_over_e_stretch,
        s.e_per_length,
        s.density.d1.map_or("-".into(), |v| format!("{v:.4}")),
        s.density.d2.map_or("-".into(), |v| format!("{v:.4}")),
        s.density.p_star.map_or("-".into(), |v| format!("{v:.4e}")),
    )
}

/// The wall's work at each thermo row (step, w_wall), empty when the column is missing.
fn wall_work(thermo: &Path) -> Vec<(u64, f64)> {
    let Ok(t) = crate::analysis::work::Table::read(thermo) else {
        return Vec::new();
    };
    match (t.column("step"), t.column("w_wall")) {
        (Ok(s), Ok(w)) => s.into_iter().map(|s| s as u64).zip(w).collect(),
        _ => Vec::new(),
    }
}

/// Runs `crumple ridges`; returns the text to print and every state's summary.
pub fn ridges(req: &RidgesRequest) -> Result<(String, Vec<RidgeSummary>)> {
    req.options
        .check()
        .map_err(|e| anyhow::anyhow!("ridge options: {e}"))?;
    anyhow::ensure!(!req.inputs.is_empty(), "no state or run directory given");
    let mut text = String::new();
    let mut all = Vec::new();
    let several = req.inputs.len() > 1;
    // Per condition (the config but for the seed): its label and its runs' series.
    let mut conditions: Vec<(String, String, Vec<Vec<SeriesRow>>)> = Vec::new();
    for input in &req.inputs {
        if input.is_dir() {
            let cfg_path = match &req.config {
                Some(c) => c.clone(),
                None => input.join("config.toml"),
            };
            let cfg = read_resolved(&cfg_path)?;
            let an = Analysis::new(&cfg)?;
            let sheet = Sheet::of(&an)?;
            let out = match &req.out {
                Some(o) if several => o.join(input.file_name().unwrap_or_default()),
                Some(o) => o.clone(),
                None => input.join("analysis").join("ridges"),
            };
            let thermo = input.join("thermo.csv");
            let pressures = if thermo.exists() {
                step_pressures(&thermo)?
            } else {
                Vec::new()
            };
            let levels_csv = input.join("levels.csv");
            let levels = if levels_csv.exists() {
                step_pressures(&levels_csv)?
            } else {
                Vec::new()
            };
            let work = wall_work(&thermo);
            let window = cfg.output.thermo_every.unwrap_or(1000);
            let mut series = Vec::new();
            let mut summaries = Vec::new();
            // Every snapshot's labelled network in one GSD trajectory (watch it form in OVITO).
            std::fs::create_dir_all(&out)
                .with_context(|| format!("cannot create {}", out.display()))?;
            let traj = out.join("network.gsd");
            let traj_tmp = out.join(".network.gsd.tmp");
            let _ = std::fs::remove_file(&traj_tmp);
            let mut trajectory = crate::io::gsd::GsdWriter::create(&traj_tmp)?;
            for p in snapshot_paths(input)? {
                let frame = an.load(&p, None, req.config.is_none())?;
                let density = density_of(&an, &frame, &pressures, &levels, window, req.d2)?;
                let r = analyze_frame(&sheet, &frame, density, &req.options);
                let dir = out.join(format!("step_{:012}", frame.state.step));
                write_state(&dir, &an, &sheet, &frame, &r, req.figures)?;
                let (bf, tf) = labels(&sheet, &r);
                trajectory.write_frame(&view_frame(&an, &frame, &bf, &tf))?;
                let w = work
                    .iter()
                    .min_by_key(|(s, _)| s.abs_diff(frame.state.step))
                    .filter(|(s, _)| s.abs_diff(frame.state.step) <= window)
                    .map_or(f64::NAN, |&(_, w)| w);
                let _ = writeln!(text, "{}", summary_line(&r.summary));
                series.push(SeriesRow::of(&r.summary, w));
                summaries.push(r.summary);
            }
            drop(trajectory);
            std::fs::rename(&traj_tmp, &traj)
                .with_context(|| format!("cannot write {}", traj.display()))?;
            serialize_csv(&out.join("series.csv"), &series)?;
            if req.figures {
                let curve = Curve {
                    label: condition_label(&an),
                    rows: series.clone(),
                    se: None,
                };
                super::figures::series_figures(&out, &[curve])
                    .map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?;
            }
            let key = condition_key(&an);
            match conditions.iter_mut().find(|c| c.0 == key) {
                Some(c) => c.2.push(series.clone()),
                None => conditions.push((key, condition_label(&an), vec![series.clone()])),
            }
            let _ = writeln!(
                text,
                "{}: {} snapshots -> {}",
                input.display(),
                series.len(),
                out.join("series.csv").display()
            );
            all.extend(summaries);
        } else {
            let cfg_path = match &req.config {
                Some(c) => c.clone(),
                None => run_config_of(input).ok_or_else(|| anyhow::anyhow!("{}: no --config given and no config.toml of its run beside it (or one level up from snapshots/ or checkpoints/)", input.display()))?,
            };
            let cfg = read_resolved(&cfg_path)?;
            let an = Analysis::new(&cfg)?;
            let sheet = Sheet::of(&an)?;
            let frame = an.load(input, req.step, false)?;
            let run_dir = cfg_path.parent().unwrap_or(Path::new("."));
            let thermo = run_dir.join("thermo.csv");
            let pressures = if req.config.is_none() && thermo.exists() {
                step_pressures(&thermo)?
            } else {
                Vec::new()
            };
            let density = density_of(
                &an,
                &frame,
                &pressures,
                &[],
                cfg.output.thermo_every.unwrap_or(1000),
                req.d2,
            )?;
            let r = analyze_frame(&sheet, &frame, density, &req.options);
            let stem = input
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("state")
                .to_string();
            let out = match &req.out {
                Some(o) if several => o.join(&stem),
                Some(o) => o.clone(),
                None => input.with_file_name(format!("{stem}.ridges")),
            };
            write_state(&out, &an, &sheet, &frame, &r, req.figures)?;
            let _ = writeln!(
                text,
                "{}: {} -> {}",
                input.display(),
                summary_line(&r.summary),
                out.display()
            );
            all.push(r.summary);
        }
    }
    if conditions.iter().map(|c| c.2.len()).sum::<usize>() > 1 {
        let dir = match &req.out {
            Some(o) => o.clone(),
            None => PathBuf::from("ridges_pooled"),
        };
        text.push_str(&write_pooled(&dir, &conditions, req.figures)?);
    }
    Ok((text, all))
}

/// Runs of one condition: its key, its label and each run's series.
pub type Condition = (String, String, Vec<Vec<SeriesRow>>);

/// `pooled.csv` (and with `figures` the pooled figures) of `conditions` in `dir`; returns what
/// to print.
pub fn write_pooled(dir: &Path, conditions: &[Condition], figures: bool) -> Result<String> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut rows = Vec::new();
    let mut curves = Vec::new();
    for (_, label, runs) in conditions {
        let pooled = pool(runs);
        rows.extend(pooled.iter().map(|p| PooledRow::of(label, p)));
        curves.push(Curve {
            label: match runs.len() {
                1 => format!("{label} (1 run)"),
                n => format!("{label} ({n} runs)"),
            },
            rows: pooled.iter().map(|p| p.mean.clone()).collect(),
            se: (runs.len() > 1).then(|| pooled.iter().map(|p| p.se.clone()).collect()),
        });
    }
    serialize_csv(&dir.join("pooled.csv"), &rows)?;
    if figures {
        super::figures::series_figures(dir, &curves)
            .map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
    }
    Ok(format!(
        "{} conditions pooled -> {}\n",
        conditions.len(),
        dir.join("pooled.csv").display()
    ))
}

/// The pooled ridge series of run directories whose ridges were found before (their
/// `analysis/ridges/series.csv`), by condition (the config but for the seed), into `dir`.
pub fn pool_runs(run_dirs: &[PathBuf], dir: &Path, figures: bool) -> Result<String> {
    let mut conditions: Vec<Condition> = Vec::new();
    for run in run_dirs {
        let cfg = read_resolved(&run.join("config.toml"))?;
        let an = Analysis::new(&cfg)?;
        let path = run.join("analysis").join("ridges").join("series.csv");
        let mut r = csv::Reader::from_path(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let series = r
            .deserialize()
            .collect::<Result<Vec<SeriesRow>, _>>()
            .with_context(|| format!("{}", path.display()))?;
        let key = condition_key(&an);
        match conditions.iter_mut().find(|c| c.0 == key) {
            Some(c) => c.2.push(series),
            None => conditions.push((key, condition_label(&an), vec![series])),
        }
    }
    write_pooled(dir, &conditions, figures)
}

/// What tells conditions apart: the resolved config with the seed set to 0.
fn condition_key(an: &Analysis) -> String {
    let mut c = an.cfg.clone();
    c.dynamics.seed = Some(0);
    c.output = Default::default();
    c.to_toml()
}

/// A condition's name in legends: k_B, elastic or plastic, R0.
fn condition_label(an: &Analysis) -> String {
    let c = &an.cfg;
    format!(
        "k_B = {}, {}, R0 = {}",
        c.material.k_bend,
        if c.material.plastic.unwrap_or(false) {
            "plastic"
        } else {
            "elastic"
        },
        c.sheet.r0
    )
}
