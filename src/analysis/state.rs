//! A state ready for analysis: the sheet and model of a run's config with a loaded state's
//! positions, plastic rest angles and wall radius, and nothing else (no neighbour list, no
//! protocol, no force evaluation). What the density and ridge analyses read a frame through.

use crate::build;
use crate::config::{d1_of, Config};
use crate::energy::Model;
use crate::io::load::{load_state, LoadError, LoadedState};
use crate::sheet::Sheet;
use std::path::{Path, PathBuf};

/// A config's sheet and model, built once and given state after state.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// The resolved config.
    pub cfg: Config,
    pub sheet: Sheet,
    pub model: Model,
}

/// One state on an [`Analysis`]'s sheet.
#[derive(Debug, Clone)]
pub struct Frame {
    pub path: PathBuf,
    pub state: LoadedState,
    /// The wall radius: the state's, else none (a state from elsewhere).
    pub r_wall: Option<f64>,
}

impl Analysis {
    /// The sheet and model of `cfg` (resolved here).
    pub fn new(cfg: &Config) -> Result<Analysis, crate::config::ConfigError> {
        let cfg = cfg.resolve()?;
        let sheet = build::sheet(&cfg);
        let model = build::model(&cfg, &sheet);
        Ok(Analysis { cfg, sheet, model })
    }

    /// Reads `path` (any format [`load_state`] knows; `step` picks a frame) and checks it fits
    /// the sheet: bead count, and the plastic rest angles' count when the file has them. A
    /// crumple state written with another physics (config hash) is refused when `same_physics`.
    pub fn load(
        &self,
        path: &Path,
        step: Option<u64>,
        same_physics: bool,
    ) -> Result<Frame, LoadError> {
        let state = load_state(path, step)?;
        state.check_beads(self.sheet.beads(), self.cfg.sheet.r0, path)?;
        state.check_topology(&self.sheet.topology, path)?;
        let mismatch = |reason: String| LoadError::Mismatch {
            path: path.to_owned(),
            reason,
        };
        if let Some(tp) = &state.theta_p {
            if tp.len() != self.model.bending.theta_p.len() {
                return Err(mismatch(format!("the state holds {} plastic rest angles; the config's model has {} (is `material.plastic` the same?)", tp.len(), self.model.bending.theta_p.len())));
            }
        }
        if same_physics {
            if let Some(h) = state.config_hash {
                if h != self.cfg.physics_hash() {
                    return Err(mismatch("the state was written with a different model, protocol or seed than this run's config.toml (config hash differs)".into()));
                }
            }
        }
        Ok(Frame {
            path: path.to_owned(),
            r_wall: state.r_wall,
            state,
        })
    }

    /// The model with `frame`'s plastic state (rest angles 0 when the file has none) and its
    /// wall at `r_wall`.
    pub fn model_at(&self, frame: &Frame, r_wall: Option<f64>) -> Model {
        let mut m = self.model.clone();
        if let Some(tp) = &frame.state.theta_p {
            m.bending.theta_p.clone_from(tp);
            if let Some(y) = &frame.state.yield_now {
                m.bending.yield_now.clone_from(y);
            }
        }
        if let Some(r) = r_wall.or(frame.r_wall) {
            m.wall.radius = r;
        }
        m
    }

    pub fn h(&self) -> f64 {
        self.cfg.h()
    }

    pub fn d1(&self, r_wall: f64) -> f64 {
        d1_of(self.sheet.beads(), self.cfg.h(), r_wall)
    }

    /// P* = (P/Y)(R0/h).
    pub fn p_star(&self, p: f64) -> f64 {
        crate::config::p_star_of(&self.cfg, p)
    }
}

/// The `config.toml` of the run a state file belongs to (the state in the run directory, or in
/// its `snapshots/` or `checkpoints/`), if there is one.
pub fn run_config_of(state: &Path) -> Option<PathBuf> {
    let parent = state.parent().unwrap_or(Path::new("."));
    let run = match parent.file_name().and_then(|n| n.to_str()) {
        Some("snapshots" | "checkpoints") => parent.parent().unwrap_or(Path::new(".")),
        _ => parent,
    };
    let cfg = run.join("config.toml");
    cfg.exists().then_some(cfg)
}
