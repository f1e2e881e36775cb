//! The densities of a run, snapshot by snapshot: D1, the corrected D2 and the volumes behind it.
//!
//! * D1 = N·(h/2)³/R³ (as in thermo.csv).
//! * D2 = πR0²h / (V − ΔV_void + ΔV_wedged), V = 4πR³/3: the sheet's volume over the volume the
//!   ball really occupies — the wall's, less the void between ball and wall
//!   ([`super::void`]), plus the bead volume wedged into the lattice's interstices, counted
//!   twice by V otherwise ([`super::wedged`]). The void is the space between the wall and the
//!   ball's outer envelope: the probe that sweeps it is sized with the ball, r_p = f·R
//!   ([`Probe::Relative`], f = [`ENVELOPE_FRACTION`] by default), large enough not to enter the
//!   ball's pores, which belong to the ball as they do for a ball measured in an experiment.
//! * With [`DensityOptions::pores`], also the open pores: the void a small probe of fixed
//!   radius reaches from the wall, pores inside the ball included (`pore_volume`, `d2_pores`).
//! * P* = (P/Y)(R0/h) with P the mean of the thermo rows within ±`window` steps of the snapshot
//!   (thermo rows average the pressure over their own interval); for the snapshot that ends a
//!   level of the pressure-controlled wall, the level's relaxed pressure from `levels.csv` (the
//!   mean over its last `level_average_steps`: the rows after the snapshot belong to the next
//!   level).
//! * `es_over_eb` = E_stretch/E_bend of the snapshot: runs held in an axisymmetric cup show
//!   E_stretch ≫ E_bend at low D1 (docs/robustness.md); their early rows describe the cup.

use super::state::{Analysis, Frame};
use super::void::{void_cross_section, void_volume, CrossSection, VoidOptions};
use super::wedged::wedged_volume;
use crate::config::Config;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Serialize)]
pub struct DensityRow {
    pub step: u64,
    pub r_wall: f64,
    pub p_star: f64,
    pub d1: f64,
    pub d2: f64,
    pub v_void_frac: f64,
    pub v_wedged_frac: f64,
    pub void_volume: f64,
    pub wedged_volume: f64,
    pub wedged_pairs: usize,
    pub es_over_eb: f64,
    /// The probe radius and voxel edge of this row's void.
    pub probe_radius: f64,
    pub voxel: f64,
    /// The open-pore void of [`DensityOptions::pores`] (empty without it), its fraction of V and
    /// the D2 it gives.
    pub pore_volume: Option<f64>,
    pub v_pore_frac: Option<f64>,
    pub d2_pores: Option<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    #[error("{path}: {msg}")]
    Input { path: PathBuf, msg: String },
    /// A table of the run that is not what crumple writes (the message names file and line).
    #[error("{msg}")]
    Table { msg: String },
    #[error(transparent)]
    State(#[from] crate::io::state::StateError),
    #[error(transparent)]
    Run(#[from] crate::run::RunError),
    #[error(transparent)]
    Load(#[from] crate::io::load::LoadError),
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
}

/// The default envelope probe as a fraction of the wall radius: the smallest of 0.1, 0.15, 0.2,
/// 0.25, 0.3 and 0.35 whose D2 never falls by more than 5% below its running maximum along the
/// paper-size compressions, elastic and plastic (docs/density.md, "The envelope probe").
pub const ENVELOPE_FRACTION: f64 = 0.35;

/// How the void's probe is sized.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Probe {
    /// r_p = fraction · R of each snapshot: the envelope at one resolution relative to the ball.
    Relative(f64),
    /// r_p fixed, in lattice units.
    Absolute(f64),
}

/// Options of the density analysis.
#[derive(Debug, Clone)]
pub struct DensityOptions {
    pub probe: Probe,
    /// Voxel edge of the void; `None`: h/4 for an absolute probe, min(h, r_p/4) for a relative
    /// one (its cost stays bounded as the probe grows; convergence in docs/density.md).
    pub voxel: Option<f64>,
    /// The void's exact three-bead corners (`VoidOptions::corners`); `None`: on for an absolute
    /// probe, off for a relative one (whose voxel error they would fix at about 5× the cost).
    pub corners: Option<bool>,
    /// Also the open pores a probe of this fixed radius reaches (voxel h/4, with corners).
    pub pores: Option<f64>,
    /// Half-width (steps) of the pressure window around a snapshot.
    pub window: u64,
}

impl DensityOptions {
    /// The envelope at the default relative probe, pressure window `window`.
    pub fn envelope(window: u64) -> Self {
        Self {
            probe: Probe::Relative(ENVELOPE_FRACTION),
            voxel: None,
            corners: None,
            pores: None,
            window,
        }
    }

    /// The void options of a snapshot with wall radius `r`, sheet thickness `h`.
    pub fn void_at(&self, h: f64, r: f64) -> VoidOptions {
        let mut v = VoidOptions::for_thickness(h);
        let (rp, voxel, corners) = match self.probe {
            Probe::Absolute(rp) => (rp, h / 4.0, true),
            Probe::Relative(f) => (f * r, h.min(f * r / 4.0), false),
        };
        v.probe_radius = rp;
        v.voxel = self.voxel.unwrap_or(voxel);
        v.corners = self.corners.unwrap_or(corners);
        v
    }

    /// The void options of the open-pore measure, if asked.
    pub fn pores_at(&self, h: f64) -> Option<VoidOptions> {
        self.pores.map(|rp| {
            let mut v = VoidOptions::for_thickness(h);
            v.probe_radius = rp;
            v
        })
    }
}

/// (step, pressure) of every thermo row of a run.
/// The (step, pressure) columns of `thermo.csv` or `levels.csv`.
pub fn step_pressures(path: &Path) -> Result<Vec<(u64, f64)>, AnalysisError> {
    let table = |msg: String| AnalysisError::Table { msg };
    let t = crate::analysis::work::Table::read(path).map_err(table)?;
    let (steps, p) = (
        t.column("step").map_err(table)?,
        t.column("pressure").map_err(table)?,
    );
    Ok(steps.into_iter().map(|s| s as u64).zip(p).collect())
}

/// The state snapshots (`snapshots/*.state`) of the run in `dir`, in step order.
pub fn snapshot_paths(dir: &Path) -> Result<Vec<PathBuf>, AnalysisError> {
    let snaps_dir = dir.join("snapshots");
    let mut snaps: Vec<PathBuf> = std::fs::read_dir(&snaps_dir)
        .map_err(|e| AnalysisError::Input {
            path: snaps_dir.clone(),
            msg: format!("{e} (the density analysis reads the run's state snapshots: output.formats must include \"state\")"),
        })?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "state"))
        .collect();
    snaps.sort();
    Ok(snaps)
}

/// What [`analyze_run`] finds in a run.
pub struct RunDensities {
    /// A row per state snapshot, in step order.
    pub rows: Vec<DensityRow>,
    /// The last snapshot's path and the z = 0 cross-section of its void (computed with its row,
    /// not a second time).
    pub last_section: Option<(PathBuf, CrossSection)>,
}

/// The density rows of every state snapshot of the run in `dir`, and the last one's void
/// cross-section.
pub fn analyze_run(
    dir: &Path,
    cfg: &Config,
    opts: &DensityOptions,
) -> Result<RunDensities, AnalysisError> {
    let pressures = step_pressures(&dir.join("thermo.csv"))?;
    let levels_csv = dir.join("levels.csv");
    let levels = if levels_csv.exists() {
        step_pressures(&levels_csv)?
    } else {
        Vec::new()
    };
    let snaps = snapshot_paths(dir)?;
    let mut rows = Vec::with_capacity(snaps.len());
    let mut last_section = None;
    let an = Analysis::new(cfg)?;
    for (k, p) in snaps.iter().enumerate() {
        let frame = an.load(p, None, true)?;
        let last = k + 1 == snaps.len();
        let (row, cs) =
            density_row(&an, &frame, &pressures, &levels, opts, last).map_err(|msg| {
                AnalysisError::Input {
                    path: p.clone(),
                    msg,
                }
            })?;
        rows.push(row);
        last_section = cs.map(|cs| (p.clone(), cs));
    }
    Ok(RunDensities { rows, last_section })
}

/// The pressure of `frame` (see the module doc): its level's relaxed pressure when a level of
/// `levels` ends at its step, else the mean of the thermo rows of `pressures` within ±`window`
/// steps, else the wall pressure of the state under `model`.
pub fn frame_pressure(
    model: &crate::energy::Model,
    frame: &Frame,
    pressures: &[(u64, f64)],
    levels: &[(u64, f64)],
    window: u64,
) -> f64 {
    let step = frame.state.step;
    if let Some(&(_, p)) = levels.iter().find(|&&(s, _)| s == step) {
        return p;
    }
    let near: Vec<f64> = pressures
        .iter()
        .filter(|(s, _)| s.abs_diff(step) <= window)
        .map(|&(_, p)| p)
        .collect();
    if near.is_empty() {
        model.wall.pressure(&frame.state.x)
    } else {
        near.iter().sum::<f64>() / near.len() as f64
    }
}

/// The density row of one state; `pressures` are the thermo rows' (step, pressure), `levels`
/// the pressure-controlled wall's level ends (empty otherwise). With `section`, also the void's
/// z = 0 cross-section (the same void).
pub fn density_row(
    an: &Analysis,
    frame: &Frame,
    pressures: &[(u64, f64)],
    levels: &[(u64, f64)],
    opts: &DensityOptions,
    section: bool,
) -> Result<(DensityRow, Option<CrossSection>), String> {
    let step = frame.state.step;
    let r = frame
        .r_wall
        .ok_or("the state carries no wall radius (the density needs the wall's volume)")?;
    let h = an.h();
    let r0 = an.cfg.sheet.r0;
    let model = an.model_at(frame, None);
    let x = &frame.state.x;
    let topo = &an.sheet.topology;
    let p = frame_pressure(&model, frame, pressures, levels, opts.window);
    let v = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let vopts = opts.void_at(h, r);
    let (void, cs) = if section {
        let cs = void_cross_section(x, r, &vopts).map_err(|e| e.to_string())?;
        (cs.volume, Some(cs))
    } else {
        let void = void_volume(x, r, &vopts).map_err(|e| e.to_string())?;
        (void, None)
    };
    let wedged = wedged_volume(x, &topo.triangles, h / 2.0, h / 2.0);
    let sheet_volume = std::f64::consts::PI * r0 * r0 * h;
    let pores = match opts.pores_at(h) {
        Some(po) => Some(
            void_volume(x, r, &po)
                .map_err(|e| e.to_string())?
                .void_volume,
        ),
        None => None,
    };
    let (e_stretch, e_bend) = (
        crate::energy::EnergyTerm::energy(&model.stretching, topo, x),
        crate::energy::EnergyTerm::energy(&model.bending, topo, x),
    );
    let row = DensityRow {
        step,
        r_wall: r,
        p_star: an.p_star(p),
        d1: an.d1(r),
        d2: sheet_volume / (v - void.void_volume + wedged.volume),
        v_void_frac: void.void_volume / v,
        v_wedged_frac: wedged.volume / v,
        void_volume: void.void_volume,
        wedged_volume: wedged.volume,
        wedged_pairs: wedged.pairs,
        es_over_eb: e_stretch / e_bend,
        probe_radius: vopts.probe_radius,
        voxel: vopts.voxel,
        pore_volume: pores,
        v_pore_frac: pores.map(|p| p / v),
        d2_pores: pores.map(|p| sheet_volume / (v - p + wedged.volume)),
    };
    Ok((row, cs))
}

/// The void and D2 of one snapshot at the analysis voxel and at half of it.
#[derive(Debug, Clone, Serialize)]
pub struct VoxelCheckRow {
    pub step: u64,
    pub d1: f64,
    pub voxel: f64,
    pub void_volume: f64,
    pub void_volume_half: f64,
    /// (half − full)/full.
    pub void_rel_change: f64,
    /// Relative change of the volume of the free probe centres (reached or not) and of the
    /// reached ones: when the reached set grows more than the free set, the finer grid opened
    /// passages (necks narrower than a few voxels) into pockets the coarser one kept closed.
    pub free_rel_change: f64,
    pub reached_rel_change: f64,
    pub d2: f64,
    pub d2_half: f64,
    pub d2_rel_change: f64,
}

/// Recomputes the void of every snapshot of `rows` (the run's density rows, same order as its
/// snapshots) with half the voxel edge: the convergence of ΔV_void and D2 on real states. (The
/// void at the analysis voxel is computed again too, for the free and reached probe-centre
/// volumes.)
pub fn voxel_check(
    dir: &Path,
    cfg: &Config,
    opts: &DensityOptions,
    rows: &[DensityRow],
) -> Result<Vec<VoxelCheckRow>, AnalysisError> {
    let h = cfg.h();
    let r0 = cfg.sheet.r0;
    let mut out = Vec::new();
    let an = Analysis::new(cfg)?;
    for p in snapshot_paths(dir)? {
        let frame = an.load(&p, None, true)?;
        let Some(row) = rows.iter().find(|r| r.step == frame.state.step) else {
            continue;
        };
        let Some(r) = frame.r_wall else { continue };
        let x = &frame.state.x;
        let v = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let err = |e: super::void::VoidError| AnalysisError::Input {
            path: p.clone(),
            msg: e.to_string(),
        };
        let vopts = opts.void_at(h, r);
        let half = VoidOptions {
            voxel: vopts.voxel / 2.0,
            ..vopts
        };
        let full = void_volume(x, r, &vopts).map_err(err)?;
        let fine = void_volume(x, r, &half).map_err(err)?;
        let vh = fine.void_volume;
        let d2_half = std::f64::consts::PI * r0 * r0 * h / (v - vh + row.wedged_volume);
        out.push(VoxelCheckRow {
            step: row.step,
            d1: row.d1,
            voxel: vopts.voxel,
            void_volume: row.void_volume,
            void_volume_half: vh,
            void_rel_change: (vh - row.void_volume) / row.void_volume,
            free_rel_change: fine.free_centre_volume / full.free_centre_volume - 1.0,
            reached_rel_change: fine.reached_centre_volume / full.reached_centre_volume - 1.0,
            d2: row.d2,
            d2_half,
            d2_rel_change: (d2_half - row.d2) / row.d2,
        });
    }
    Ok(out)
}
