//! Evaluating one state with a config's model: each energy term, the wall pressure, the forces.
//!
//! A state is anything [`crate::io::load`] reads (crumple state files, LAMMPS data files and
//! `dump custom` frames, GSD frames). This is `crumple energy`, and the crumple half of the
//! LAMMPS cross-check.

use crate::config::Config;
pub use crate::io::load::{load_state, LoadError, LoadedState, Source};
use crate::run::{RunError, Simulation};
use crate::Vec3;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(transparent)]
    Load(#[from] LoadError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error("{path}: {reason}")]
    Mismatch { path: PathBuf, reason: String },
}

/// The energy terms, pressure and forces of one state.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    pub source: Source,
    pub step: u64,
    pub beads: usize,
    pub r_wall: f64,
    pub e_stretch: f64,
    pub e_bend: f64,
    pub e_wca: f64,
    pub e_wall: f64,
    pub e_barrier: f64,
    pub e_potential: f64,
    pub pressure: f64,
    pub p_star: f64,
    pub d1: f64,
    /// Largest |F| over beads, and its bead index.
    pub max_force: f64,
    pub max_force_bead: usize,
    /// Whether the state's config hash equals the config's (None: the file carries none).
    pub same_model: Option<bool>,
    #[serde(skip)]
    pub forces: Vec<Vec3>,
    /// Forces without the triangle barrier (the terms a LAMMPS export reproduces).
    #[serde(skip)]
    pub forces_without_barrier: Vec<Vec3>,
}

/// A simulation of `cfg`'s model at `state` (positions, velocities and plastic state when the
/// file has them), its wall at `r_wall` if given, else the state's radius, else the config's
/// start radius; forces evaluated. The protocol continues from that radius.
pub fn simulation_at(
    cfg: &Config,
    state: &LoadedState,
    r_wall: Option<f64>,
    path: &Path,
) -> Result<Simulation, EvalError> {
    let mut sim = Simulation::new(cfg)?;
    state.check_beads(sim.sys.beads(), sim.cfg.sheet.r0, path)?;
    state.check_topology(&sim.sys.sheet.topology, path)?;
    sim.sys.x.clone_from(&state.x);
    if let Some(v) = &state.v {
        sim.sys.v.clone_from(v);
    }
    let bending = &mut sim.sys.model.bending;
    if let Some(tp) = &state.theta_p {
        if bending.theta_p.len() == tp.len() {
            bending.theta_p.clone_from(tp);
            if let Some(y) = &state.yield_now {
                bending.yield_now.clone_from(y);
            }
        } else {
            return Err(EvalError::Mismatch {
                path: path.to_owned(),
                reason: format!("the state holds {} plastic rest angles; the config's model has {} (is `material.plastic` the same?)", tp.len(), bending.theta_p.len()),
            });
        }
    }
    let radius = r_wall
        .or(state.r_wall)
        .unwrap_or(sim.cfg.wall.r_start.unwrap());
    // A bead on or beyond the wall is a state that does not fit this wall, not a failed step.
    if let Some((k, far)) = state
        .x
        .iter()
        .map(|p| p.length())
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|&(_, r)| r >= radius)
    {
        let whose = match (r_wall, state.r_wall) {
            (Some(_), _) => "the given --r-wall",
            (None, Some(_)) => "the state's own radius",
            (None, None) => "the config's wall.r_start: the file carries no radius",
        };
        let reach = 2f64.powf(1.0 / 6.0) * sim.cfg.wall.sigma.unwrap();
        return Err(EvalError::Mismatch {
            path: path.to_owned(),
            reason: format!(
                "bead {k} lies at |r| = {}, outside the wall at R = {} ({whose}); nothing was \
                 integrated. Give a wall radius that holds every bead: --r-wall R with R > {} \
                 (R ≥ {} leaves every bead out of the wall's reach)",
                crate::numfmt::num(far),
                crate::numfmt::num(radius),
                crate::numfmt::up(far),
                crate::numfmt::up(far + reach)
            ),
        });
    }
    sim.pstate.radius = radius;
    sim.sys.model.wall.radius = radius;
    sim.sys.refresh_forces().map_err(|f| sim.diverged(f))?;
    Ok(sim)
}

/// Evaluates `state` with the model of the resolved `cfg`. The wall radius is `r_wall` if
/// given, else the state's, else the config's start radius.
pub fn evaluate(
    cfg: &Config,
    state: &LoadedState,
    r_wall: Option<f64>,
    path: &Path,
) -> Result<Evaluation, EvalError> {
    let sim = simulation_at(cfg, state, r_wall, path)?;
    let n = sim.sys.beads();
    let radius = sim.pstate.radius;
    let e = sim.energies();
    let sys = &sim.sys;
    let topo = &sys.sheet.topology;
    let mut without = vec![Vec3::ZERO; n];
    for t in sys.model.terms() {
        if t.name() != "triangle_barrier" {
            t.add_forces(topo, &sys.x, &mut without);
        }
    }
    let (max_force_bead, max_force) = sys
        .f
        .iter()
        .map(|f| f.length())
        .enumerate()
        .fold((0, 0.0), |a, (i, m)| if m > a.1 { (i, m) } else { a });
    let pressure = sys.model.wall.last_pressure();
    Ok(Evaluation {
        source: state.source,
        step: state.step,
        beads: n,
        r_wall: radius,
        e_stretch: e.e_stretch,
        e_bend: e.e_bend,
        e_wca: e.e_wca,
        e_wall: e.e_wall,
        e_barrier: e.e_barrier,
        e_potential: e.potential(),
        pressure,
        p_star: sim.p_star(pressure),
        d1: sim.d1(),
        max_force,
        max_force_bead,
        same_model: state.config_hash.map(|h| h == sim.cfg.physics_hash()),
        forces: sys.f.clone(),
        forces_without_barrier: without,
    })
}
