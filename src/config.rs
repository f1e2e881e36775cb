//! The run configuration: TOML read through serde, every key checked, every default filled in.
//!
//! Unknown keys are refused. Every value is validated by [`Config::resolve`], whose errors name
//! the key, the value and what is allowed. A resolved config has no `None` left: it is written to
//! the run directory as `config.toml` and reads back to itself.

use crate::moduli::{k_stretch_from_k_bend, Moduli};
use crate::numfmt::{down, num, up};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::fmt;

/// A bad value: which key, what it was, what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct ConfigError {
    pub key: String,
    pub value: String,
    pub allowed: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: {}", self.key, self.value, self.allowed)
    }
}

/// How a value is shown in an error: numbers compactly (1e308, not 309 digits).
pub trait Shown {
    fn shown(&self) -> String;
}
impl Shown for f64 {
    fn shown(&self) -> String {
        let a = self.abs();
        if a != 0.0 && a.is_finite() && !(1e-4..1e6).contains(&a) {
            format!("{self:e}")
        } else {
            format!("{self}")
        }
    }
}
macro_rules! shown_display {
    ($($t:ty),*) => {$(impl Shown for $t { fn shown(&self) -> String { self.to_string() } })*};
}
shown_display!(u64, usize, i32, i64, &str, String);

fn bad(key: &str, value: impl Shown, allowed: impl Into<String>) -> ConfigError {
    ConfigError {
        key: key.into(),
        value: value.shown(),
        allowed: allowed.into(),
    }
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub sheet: SheetConfig,
    pub material: MaterialConfig,
    #[serde(default)]
    pub self_avoidance: SelfAvoidanceConfig,
    #[serde(default)]
    pub wall: WallConfig,
    #[serde(default)]
    pub triangle_barrier: TriangleBarrierConfig,
    #[serde(default)]
    pub dynamics: DynamicsConfig,
    pub stop: StopConfig,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hold: Vec<HoldConfig>,
    #[serde(default)]
    pub output: OutputConfig,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SheetConfig {
    /// Disc radius in lattice units; sites with |r| ≤ r0 + h are kept.
    pub r0: f64,
    /// Sheet thickness = bead diameter h (default 0.9).
    pub h: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModuliKind {
    /// k_bend and k_stretch are the continuum k_B and k_S of the paper.
    #[default]
    Continuum,
    /// k_bend and k_stretch are the lattice κ̃ and k.
    Lattice,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialConfig {
    pub k_bend: f64,
    /// Default: from k_B/k_S = 3h²/32 (continuum), converted when `moduli = "lattice"`.
    pub k_stretch: Option<f64>,
    pub moduli: Option<ModuliKind>,
    pub plastic: Option<bool>,
    /// Yield angle in degrees (default 10).
    pub yield_angle_deg: Option<f64>,
    /// Stiffness ratio beyond yield (default 0.5: "k_B halved").
    pub hardening: Option<f64>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelfAvoidanceConfig {
    /// WCA strength ε. Default: scaled to the stretching stiffness (see `default_epsilon`).
    pub epsilon: Option<f64>,
    /// WCA diameter σ (default h).
    pub sigma: Option<f64>,
    /// Verlet skin (default 0.3).
    pub skin: Option<f64>,
    /// Pairs closer than this fraction of σ stop the run (default 0.5).
    pub overlap_limit: Option<f64>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallConfig {
    /// Wall WCA σ_w (default h/2).
    pub sigma: Option<f64>,
    /// Wall WCA ε_w (default: the self-avoidance ε·(σ_w/σ)², the same stiffness).
    pub epsilon: Option<f64>,
    /// Initial radius (default: rim radius + wall cut-off + 0.5, no bead feels the wall).
    pub r_start: Option<f64>,
    /// Shrinking speed dR/dt (default 0.1; slower, or holds, for quasi-static P–D data). In
    /// pressure mode, the largest |dR/dt| the wall may reach.
    pub speed: Option<f64>,
    /// How the wall moves: "speed" (absent in a resolved config) or "pressure".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control: Option<WallControl>,
    /// Pressure mode: the wall's mass M (default: the sheet's mass, N beads of mass 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Pressure mode: the wall's damping rate Γ (default [`default_wall_damping`]: 2√k/R0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
    /// Pressure mode: the target P* of each level, ascending (resolved from the ramp below when
    /// not given).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p_star_levels: Option<Vec<f64>>,
    /// Pressure mode: a geometric ramp from `p_star_start` to `p_star_end` with
    /// `levels_per_decade` levels per decade (default 4), instead of `p_star_levels`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p_star_start: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p_star_end: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub levels_per_decade: Option<u64>,
    /// Pressure mode: steps at each level (default [`DEFAULT_LEVEL_STEPS`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub level_steps: Option<u64>,
    /// Pressure mode: the last steps of each level over which its relaxed pressure and radius
    /// are averaged (default level_steps/2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub level_average_steps: Option<u64>,
    /// Pressure mode: a level goes on past `level_steps`, one averaging window at a time, until
    /// the window's mean wall pressure is within this relative tolerance of the target (absent:
    /// every level lasts `level_steps`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub level_tolerance: Option<f64>,
    /// Pressure mode, with `level_tolerance`: the longest a level may last (default
    /// [`DEFAULT_LEVEL_MAX_FACTOR`]·`level_steps`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub level_max_steps: Option<u64>,
}

/// How the wall moves.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WallControl {
    /// At constant speed `wall.speed`, with optional `[[hold]]`s.
    #[default]
    Speed,
    /// The radius obeys M·R̈ = 4πR²(P_wall − P_target) − M·Γ·Ṙ, P_target stepped through levels.
    Pressure,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TriangleBarrierConfig {
    /// σ_t of the vertex–edge barrier (default 0.4; 0 switches it off, as in the plain model).
    pub sigma: Option<f64>,
    /// ε_t (default: a tenth of the self-avoidance ε).
    pub epsilon: Option<f64>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicsConfig {
    /// Time step (default: a quarter of the stability estimate, see `DEFAULT_DT_FRACTION`).
    pub dt: Option<f64>,
    pub temperature: Option<f64>,
    /// Langevin damping rate γ (default 1).
    pub gamma: Option<f64>,
    pub seed: Option<u64>,
    /// Amplitude of the initial per-bead out-of-plane noise (default 0.05).
    pub perturbation: Option<f64>,
    /// RMS height of the initial smooth random waviness (default 0.05·r0).
    pub waviness: Option<f64>,
    /// Initial cylindrical bend: the angle the diameter subtends, in degrees (default 0).
    pub bend_deg: Option<f64>,
    /// Largest displacement of a bead in one step (default 0.05; 0 switches the limit off).
    pub max_step: Option<f64>,
    /// Let dt follow the stiffest bead (`integrate::step_size`): dt = min(`dt`, θ/√λ(t),
    /// dt_move), λ(t) the sheet's stiffest mode plus the stiffest bead's contacts, θ =
    /// `adaptive_omega_dt`, dt_move the step in which the fastest bead moves ½·`max_step`. With
    /// it, `dt` is the largest step (default 0.5·dt_max). Default false.
    pub adaptive_dt: Option<bool>,
    /// Steps between two updates of the adaptive dt (default 20).
    pub adaptive_every: Option<u64>,
    /// The adaptive dt's target ω_max·dt (default 1.2; Verlet is unstable from 2).
    pub adaptive_omega_dt: Option<f64>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopConfig {
    pub r_wall: Option<f64>,
    pub d1: Option<f64>,
    pub p_star: Option<f64>,
    /// Hard limit on the number of steps (default: none).
    pub max_steps: Option<u64>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoldConfig {
    pub r_wall: Option<f64>,
    pub d1: Option<f64>,
    /// Relaxation steps (the most, when `ke_tol` is given).
    pub steps: u64,
    /// End the hold early once the kinetic energy per bead is below this.
    pub ke_tol: Option<f64>,
    /// Steps at the end of the hold over which the relaxed pressure is averaged (default
    /// min(1000, steps/2)).
    pub average_steps: Option<u64>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    pub thermo_every: Option<u64>,
    pub snapshot_every: Option<u64>,
    pub checkpoint_every: Option<u64>,
    /// How many checkpoints to keep (default 3).
    pub checkpoint_keep: Option<usize>,
    /// Log-spaced snapshots: this many per decade of steps (default 0: none).
    pub snapshot_log: Option<u64>,
    /// Snapshots at the first step D1 reaches each of these densities (default: none).
    pub snapshot_d1: Option<Vec<f64>>,
    /// Snapshot formats, any of "state", "gsd", "vtk" (default: all three).
    pub formats: Option<Vec<String>>,
}

/// How the run ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop {
    Radius(f64),
    PStar(f64),
}

/// Default WCA strength: ε = σ²·λ_el/432 with λ_el = max(6k, 32κ̃) the stiffest elastic mode
/// (see [`stability_dt`]), so that a bead pressed by six WCA neighbours, 6·57ε/σ², is as stiff
/// as the sheet itself (0.79 of it). For the paper's sheets the springs dominate and ε = kσ²/72.
/// The plain model's ε = 1 is far softer than a sheet with k ~ 10⁴: beads are pressed into
/// triangles and fold layers through each other (docs/robustness.md).
pub fn default_epsilon(m: &Moduli, sigma: f64) -> f64 {
    sigma * sigma * m.sheet_lambda() / 432.0
}

/// Default time step as a fraction of the flat sheet's stability limit 2/√(6k). Crumpled states
/// are stiffer than the flat sheet (compressed WCA contacts, thin triangles in sharp folds): at
/// 0.5 runs crash near D1 ≈ 0.35, at 0.25 they reach D1 = 0.5 (docs/robustness.md).
pub const DEFAULT_DT_FRACTION: f64 = 0.25;

/// Default largest step of an adaptive dt, as a fraction of dt_max: the flat sheet runs at it,
/// denser states below it (docs/robustness.md, "The adaptive time step").
pub const ADAPTIVE_DT_CEILING_FRACTION: f64 = 0.5;

/// Default steps between two updates of the adaptive dt.
pub const DEFAULT_ADAPTIVE_EVERY: u64 = 20;

/// Default target ω_max·dt of the adaptive dt: at 0.25·dt_max the paper-size run reaches
/// ω_max·dt ≈ 1.30 at D1 = 0.5 and stays stable; at 0.5·dt_max it went unstable from D1 ≈ 0.34,
/// past ω_max·dt = 1.72 at D1 = 0.29 (docs/robustness.md).
pub const DEFAULT_ADAPTIVE_OMEGA_DT: f64 = 1.2;

/// Default damping rate Γ of the pressure-controlled wall, in units of the inverse sound-crossing
/// time √k/R0 of the disc: Γ = 2√k/R0 (see [`default_wall_damping`]).
pub const DEFAULT_WALL_DAMPING_FACTOR: f64 = 2.0;

/// Default damping rate Γ of the pressure-controlled wall of mass M = N (the sheet's mass).
///
/// The wall and the ball form an oscillator of stiffness K = −d(4πR²P)/dR. With P ∝ R^(−n),
/// n ≈ 7–9 for a crumpled ball (measured), K ≈ 4πR·P·n, and with M = N ≈ 3.9·R0², R ≈ 0.4·R0,
/// P = P*·k_S/R0, the wall's frequency is ω_w ≈ √(10·P*)·√k/R0: the ball's breathing mode,
/// √k/R0 the inverse time sound (speed √(Y₂D/ρ) = √k on the lattice) takes to cross the disc.
/// (Measured: ω_w = 13.4 at P* = 0.3 for R0 = 15, k_B = 1000, against 12.3 from the formula;
/// docs/validation.md.) Γ = 2√k/R0 damps it critically at P* ≈ 0.1, the middle of the usual
/// ramps on a log scale; above, the ringing after a level change dies in 2/Γ = R0/√k (0.14 time
/// units for R0 = 15, 1.2 for R0 = 130, against ~40 time units of a level), below, the wall
/// relaxes in Γ/ω_w² = R0/(5P*√k) (24 time units at P* = 0.01 for R0 = 130). The speed cap
/// (`wall.speed`) bounds the overshoot of the underdamped levels: δP/P ≈ n·v/(ω_w·R) < 1%.
pub fn default_wall_damping(m: &Moduli, r0: f64) -> f64 {
    DEFAULT_WALL_DAMPING_FACTOR * m.k_lattice.sqrt() / r0
}

/// Default number of steps at each pressure level.
pub const DEFAULT_LEVEL_STEPS: u64 = 20_000;

/// Default number of pressure levels per decade of P* of a ramp given by its ends.
pub const DEFAULT_LEVELS_PER_DECADE: u64 = 4;

/// Largest σ for which the flat sheet's second neighbours (at √3) lie beyond 2^(1/6)σ.
pub const SIGMA_MAX: f64 = 1.543_125_9;

/// Time-step stability limit 2/√λ_max, λ_max the largest curvature per unit mass among the flat
/// sheet's springs (6k, the triangular lattice's Gershgorin bound), its hinges (32κ̃: twelve
/// hinges per bead, each with |∂θ/∂z|² ≈ 4/3, doubled for the bound), a bead pressed by six WCA
/// neighbours (6·57ε/σ², 57ε/σ² being the WCA curvature at its minimum), the wall (57ε_w/σ_w²) and
/// the triangle barrier (57ε_t/σ_t², when on). For the paper's model and default ε the springs
/// dominate and this is 2/√(6k).
pub fn stability_dt(
    m: &Moduli,
    eps: f64,
    sigma: f64,
    eps_w: f64,
    sigma_w: f64,
    barrier: Option<(f64, f64)>,
) -> f64 {
    let lambda = m
        .sheet_lambda()
        .max(6.0 * 57.0 * eps / (sigma * sigma))
        .max(57.0 * eps_w / (sigma_w * sigma_w))
        .max(barrier.map_or(0.0, |(e, s)| 57.0 * e / (s * s)));
    2.0 / lambda.sqrt()
}

/// Number of beads of a disc, without building it.
pub fn bead_count(r0: f64, h: f64) -> usize {
    crate::sheet::disc_sites(r0 + h).0.len()
}

/// Reads, parses and resolves the config file at `path`; errors name the file.
pub fn read_resolved(path: &std::path::Path) -> anyhow::Result<Config> {
    use anyhow::Context as _;
    let text = crate::io::read_capped_text(path, crate::io::limits::CONFIG, "a config")
        .with_context(|| format!("cannot read {}", path.display()))?;
    let cfg = Config::from_toml(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    cfg.resolve()
        .map_err(|e| anyhow::anyhow!("{}: config error: {e}", path.display()))
}

impl Config {
    pub fn from_toml(text: &str) -> Result<Config, String> {
        toml::from_str(text).map_err(|e| e.to_string())
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("config serialises")
    }

    pub fn h(&self) -> f64 {
        self.sheet.h.unwrap_or(0.9)
    }

    /// The moduli of a resolved config.
    pub fn moduli(&self) -> Moduli {
        let h = self.h();
        let ks = self.material.k_stretch.expect("resolved");
        match self.material.moduli.unwrap_or_default() {
            ModuliKind::Continuum => Moduli::from_continuum(self.material.k_bend, ks, h),
            ModuliKind::Lattice => Moduli::from_lattice(self.material.k_bend, ks, h),
        }
    }

    /// The stop condition of a resolved config. A pressure ramp without one ends at its last
    /// level; this then gives that level's P* (what the LAMMPS export, which runs the speed
    /// protocol, stops at).
    pub fn stop(&self) -> Stop {
        match self.stop_condition() {
            Some(s) => s,
            None => Stop::PStar(
                self.wall
                    .p_star_levels
                    .as_ref()
                    .and_then(|l| l.last().copied())
                    .expect("resolved config has a stop condition or a pressure ramp"),
            ),
        }
    }

    /// The stop condition given in `[stop]`, if any (a pressure ramp may have none).
    pub fn stop_condition(&self) -> Option<Stop> {
        let n = bead_count(self.sheet.r0, self.h());
        match (self.stop.r_wall, self.stop.d1, self.stop.p_star) {
            (Some(r), _, _) => Some(Stop::Radius(r)),
            (_, Some(d), _) => Some(Stop::Radius(radius_for_d1(n, self.h(), d))),
            (_, _, Some(p)) => Some(Stop::PStar(p)),
            _ => None,
        }
    }

    /// Whether the wall is pressure-controlled.
    pub fn pressure_control(&self) -> bool {
        self.wall.control == Some(WallControl::Pressure)
    }

    /// The pressure P = P*·Y·h/R0 of a dimensionless P* = (P/Y)(R0/h) (resolved config).
    pub fn pressure_of_p_star(&self, p_star: f64) -> f64 {
        p_star * self.moduli().young_3d * self.h() / self.sheet.r0
    }

    /// Hash of everything that determines the trajectory (not output intervals or the stop).
    pub fn physics_hash(&self) -> [u8; 32] {
        let mut c = self.clone();
        c.output = OutputConfig::default();
        c.stop = StopConfig::default();
        Sha256::digest(c.to_toml().as_bytes()).into()
    }

    /// Validates every value and fills in every default.
    pub fn resolve(&self) -> Result<Config, ConfigError> {
        let mut c = self.clone();
        let pos = |key: &str, v: f64| -> Result<f64, ConfigError> {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(bad(key, v, "must be a positive finite number"))
            }
        };
        let nonneg = |key: &str, v: f64| -> Result<f64, ConfigError> {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(bad(key, v, "must be a finite number ≥ 0"))
            }
        };

        // Sheet.
        let h = c.sheet.h.unwrap_or(0.9);
        if !(h > 0.0 && h < 3f64.sqrt()) {
            return Err(bad("sheet.h", h, "must lie in (0, √3): the bead diameter, in bond lengths, below the second-neighbour distance"));
        }
        c.sheet.h = Some(h);
        let r0 = c.sheet.r0;
        if !(r0.is_finite() && r0 >= 1.0) {
            return Err(bad(
                "sheet.r0",
                r0,
                "must be ≥ 1 (a smaller disc has no hinge)",
            ));
        }
        if r0 > 1500.0 {
            return Err(bad(
                "sheet.r0",
                r0,
                "must be ≤ 1500 (8 million beads, about 3 GiB)",
            ));
        }
        let n = bead_count(r0, h);

        // Material.
        let m = &mut c.material;
        pos("material.k_bend", m.k_bend)?;
        if !(1e-6..=1e12).contains(&m.k_bend) {
            return Err(bad(
                "material.k_bend",
                m.k_bend,
                "must lie in [1e-6, 1e12] (energy units: the plain model's WCA ε = 1)",
            ));
        }
        let kind = m.moduli.unwrap_or_default();
        m.moduli = Some(kind);
        let ks = match m.k_stretch {
            Some(v) => pos("material.k_stretch", v)?,
            None => {
                let ks = k_stretch_from_k_bend(
                    match kind {
                        ModuliKind::Continuum => m.k_bend,
                        ModuliKind::Lattice => 3f64.sqrt() / 2.0 * m.k_bend,
                    },
                    h,
                );
                match kind {
                    ModuliKind::Continuum => ks,
                    ModuliKind::Lattice => 3f64.sqrt() / 2.0 * ks,
                }
            }
        };
        if !(ks.is_finite() && (1e-6..=1e12).contains(&ks)) {
            return Err(bad(
                "material.k_stretch",
                ks,
                "must lie in [1e-6, 1e12] (when not given it follows from k_bend by k_B/k_S = 3h²/32)",
            ));
        }
        m.k_stretch = Some(ks);
        let plastic = m.plastic.unwrap_or(false);
        m.plastic = Some(plastic);
        let ya = m.yield_angle_deg.unwrap_or(10.0);
        if !(ya > 0.0 && ya < 180.0) {
            return Err(bad(
                "material.yield_angle_deg",
                ya,
                "must lie in (0, 180) degrees",
            ));
        }
        m.yield_angle_deg = Some(ya);
        let hard = m.hardening.unwrap_or(0.5);
        if !(hard > 0.0 && hard <= 1.0) {
            return Err(bad(
                "material.hardening",
                hard,
                "must lie in (0, 1]: the stiffness ratio beyond yield",
            ));
        }
        m.hardening = Some(hard);
        let moduli = c.moduli();

        // Self-avoidance.
        let sa = &mut c.self_avoidance;
        let sigma = match sa.sigma {
            Some(s) => pos("self_avoidance.sigma", s)?,
            None => h,
        };
        if sa.sigma.is_some() && sigma >= SIGMA_MAX {
            return Err(bad("self_avoidance.sigma", sigma, format!("must be < {SIGMA_MAX:.4} so that second neighbours of the flat sheet (at √3) do not interact")));
        }
        if sa.sigma.is_none() && sigma >= SIGMA_MAX {
            return Err(bad("sheet.h", h, format!("must be < {SIGMA_MAX:.4} when self_avoidance.sigma is not given (σ = h must keep the flat sheet's second neighbours, at √3, out of the WCA range 2^(1/6)σ)")));
        }
        sa.sigma = Some(sigma);
        let eps = match sa.epsilon {
            Some(e) => pos("self_avoidance.epsilon", e)?,
            None => default_epsilon(&moduli, sigma),
        };
        if eps > 1e12 {
            return Err(bad("self_avoidance.epsilon", eps, "must be ≤ 1e12"));
        }
        sa.epsilon = Some(eps);
        let skin = sa.skin.unwrap_or(0.3);
        if !(skin > 0.0 && skin <= 2.0) {
            return Err(bad("self_avoidance.skin", skin, "must lie in (0, 2]"));
        }
        sa.skin = Some(skin);
        let ol = sa.overlap_limit.unwrap_or(0.5);
        if !(0.0..1.0).contains(&ol) {
            return Err(bad(
                "self_avoidance.overlap_limit",
                ol,
                "must lie in [0, 1): a fraction of σ",
            ));
        }
        sa.overlap_limit = Some(ol);

        // Wall.
        let w = &mut c.wall;
        let sw = match w.sigma {
            Some(s) => pos("wall.sigma", s)?,
            None => h / 2.0,
        };
        if sw > 2.0 {
            return Err(bad("wall.sigma", sw, "must be ≤ 2 (bond lengths)"));
        }
        w.sigma = Some(sw);
        // The same curvature 57ε/σ² as the pair term: the wall's smaller σ would otherwise make
        // it the stiffest spring of the model (see docs/robustness.md).
        let ew = match w.epsilon {
            Some(e) => pos("wall.epsilon", e)?,
            None => eps * (sw / sigma).powi(2),
        };
        if !(ew.is_finite() && ew <= 1e12) {
            return Err(bad(
                "wall.epsilon",
                ew,
                "must be ≤ 1e12 (default: self_avoidance.epsilon·(wall.sigma/σ)²)",
            ));
        }
        w.epsilon = Some(ew);
        let tb = &mut c.triangle_barrier;
        let st = tb.sigma.unwrap_or(0.4);
        if !(st.is_finite() && (0.0..=0.7).contains(&st)) {
            return Err(bad("triangle_barrier.sigma", st, "must lie in [0, 0.7] (0 switches the barrier off; its cut-off 2^(1/6)σ_t must stay below the flat triangle's height 0.866)"));
        }
        tb.sigma = Some(st);
        let et = match tb.epsilon {
            Some(e) => pos("triangle_barrier.epsilon", e)?,
            None => 0.1 * eps,
        };
        if et > 1e12 {
            return Err(bad("triangle_barrier.epsilon", et, "must be ≤ 1e12"));
        }
        tb.epsilon = Some(et);
        let perturbation = c.dynamics.perturbation.unwrap_or(0.05);
        if !(perturbation.is_finite() && (0.0..=0.5).contains(&perturbation)) {
            return Err(bad(
                "dynamics.perturbation",
                perturbation,
                "must lie in [0, 0.5] (bond lengths)",
            ));
        }
        let waviness = c.dynamics.waviness.unwrap_or(0.05 * r0);
        if !(waviness.is_finite() && waviness >= 0.0 && waviness <= 0.2 * r0) {
            return Err(bad(
                "dynamics.waviness",
                waviness,
                format!("must lie in [0, {}] (0.2·r0)", 0.2 * r0),
            ));
        }
        c.dynamics.waviness = Some(waviness);
        c.dynamics.perturbation = Some(perturbation);
        let seed = c.dynamics.seed.unwrap_or(1);
        c.dynamics.seed = Some(seed);
        let flat = crate::sheet::disc_sites(r0 + h).0;
        let bend = c.dynamics.bend_deg.unwrap_or(0.0);
        if !(bend.is_finite() && (0.0..=180.0).contains(&bend)) {
            return Err(bad(
                "dynamics.bend_deg",
                bend,
                "must lie in [0, 180] degrees",
            ));
        }
        c.dynamics.bend_deg = Some(bend);
        let rim =
            crate::system::initial_sheet(&flat, perturbation, waviness, bend.to_radians(), seed)
                .iter()
                .map(|p| p.length())
                .fold(0.0, f64::max);
        let w = &mut c.wall;
        let wall_rc = 2f64.powf(1.0 / 6.0) * sw;
        let r_min_start = rim + wall_rc;
        let r_start = match w.r_start {
            Some(r) => {
                if !(r.is_finite() && r > r_min_start) {
                    return Err(bad(
                        "wall.r_start",
                        r,
                        format!(
                            "must be > {}: the rim (at {}) must start outside the wall's reach",
                            up(r_min_start),
                            num(rim)
                        ),
                    ));
                }
                r
            }
            None => r_min_start + 0.5,
        };
        w.r_start = Some(r_start);
        w.speed = Some(pos("wall.speed", w.speed.unwrap_or(0.1))?);

        // Dynamics.
        let d = &mut c.dynamics;
        let barrier = (st > 0.0).then_some((et, st));
        let dt_max = stability_dt(&moduli, eps, sigma, ew, sw, barrier);
        let dt = match d.dt {
            Some(dt) => {
                if !(dt >= 1e-4 * dt_max && dt <= dt_max) {
                    return Err(bad("dynamics.dt", dt, format!("must lie in [{}, {}]: dt_max = 2/√λ_max is the stability limit of the stiffest mode (springs 6k = {}, bending 32κ̃ = {}, WCA 6·57ε/σ² = {}, wall 57ε_w/σ_w² = {}, triangle barrier 57ε_t/σ_t² = {})", up(1e-4 * dt_max), down(dt_max), num(6.0 * moduli.k_lattice), num(32.0 * moduli.kappa_lattice), num(6.0 * 57.0 * eps / (sigma * sigma)), num(57.0 * ew / (sw * sw)), num(barrier.map_or(0.0, |(e, s)| 57.0 * e / (s * s))))));
                }
                dt
            }
            None if d.adaptive_dt == Some(true) => ADAPTIVE_DT_CEILING_FRACTION * dt_max,
            None => DEFAULT_DT_FRACTION * dt_max,
        };
        d.dt = Some(dt);
        if d.adaptive_dt == Some(true) {
            let every = d.adaptive_every.unwrap_or(DEFAULT_ADAPTIVE_EVERY);
            if !(1..=1_000_000).contains(&every) {
                return Err(bad(
                    "dynamics.adaptive_every",
                    every,
                    "must lie in [1, 1000000] (steps between two updates of the adaptive dt)",
                ));
            }
            d.adaptive_every = Some(every);
            let w = d.adaptive_omega_dt.unwrap_or(DEFAULT_ADAPTIVE_OMEGA_DT);
            if !(w > 0.0 && w < 2.0) {
                return Err(bad(
                    "dynamics.adaptive_omega_dt",
                    w,
                    "must lie in (0, 2): the target ω_max·dt of the stiffest bead (Verlet is unstable from 2; default 1.2)",
                ));
            }
            d.adaptive_omega_dt = Some(w);
        } else {
            // Off is the absence of the keys, so that the physics hash of a config that never
            // mentions them is what it was before they existed (checkpoints stay resumable).
            for (key, given) in [
                ("dynamics.adaptive_every", d.adaptive_every.is_some()),
                ("dynamics.adaptive_omega_dt", d.adaptive_omega_dt.is_some()),
            ] {
                if given {
                    return Err(bad(
                        key,
                        "given",
                        "only applies with dynamics.adaptive_dt = true",
                    ));
                }
            }
            d.adaptive_dt = None;
        }
        let speed = c.wall.speed.unwrap();
        if speed * dt > 0.01 * sw {
            return Err(bad("wall.speed", speed, format!("must be ≤ {}: the wall may move at most 1% of its σ_w = {} per step (dt = {}; a smaller dynamics.dt allows a faster wall)", down(0.01 * sw / dt), num(sw), num(dt))));
        }
        resolve_pressure_control(&mut c.wall, n, dt, default_wall_damping(&moduli, r0))?;
        let pressure_mode = c.pressure_control();
        let d = &mut c.dynamics;
        d.temperature = Some(nonneg(
            "dynamics.temperature",
            d.temperature.unwrap_or(0.0),
        )?);
        d.gamma = Some(nonneg("dynamics.gamma", d.gamma.unwrap_or(1.0))?);
        let ms = d.max_step.unwrap_or(0.05);
        if !(ms.is_finite() && (0.0..=0.5).contains(&ms)) {
            return Err(bad(
                "dynamics.max_step",
                ms,
                "must lie in [0, 0.5] (bond lengths per step; 0 switches the limit off)",
            ));
        }
        d.max_step = Some(ms);

        // Stop.
        let s = &c.stop;
        let given = [s.r_wall.is_some(), s.d1.is_some(), s.p_star.is_some()];
        let count = given.iter().filter(|&&g| g).count();
        if pressure_mode && count > 1 {
            let shown: Vec<String> = [("r_wall", s.r_wall), ("d1", s.d1), ("p_star", s.p_star)]
                .iter()
                .filter_map(|(k, v)| v.map(|v| format!("{k} = {v}")))
                .collect();
            return Err(bad(
                "stop",
                format!("{{ {} }}", shown.join(", ")),
                "give at most one of r_wall, d1, p_star (with wall.control = \"pressure\" the run also ends after the ramp's last level)",
            ));
        }
        if !pressure_mode && count != 1 {
            let shown: Vec<String> = [("r_wall", s.r_wall), ("d1", s.d1), ("p_star", s.p_star)]
                .iter()
                .filter_map(|(k, v)| v.map(|v| format!("{k} = {v}")))
                .collect();
            return Err(bad(
                "stop",
                format!("{{ {} }}", shown.join(", ")),
                "give exactly one of r_wall, d1, p_star",
            ));
        }
        let d1_start = d1_of(n, h, r_start);
        let r_dense = radius_for_d1(n, h, 1.0);
        if let Some(r) = s.r_wall {
            pos("stop.r_wall", r)?;
            if r <= r_dense {
                return Err(bad(
                    "stop.r_wall",
                    r,
                    format!(
                        "must be > {}, where D1 = 1 (the sphere full of bead volume)",
                        up(r_dense)
                    ),
                ));
            }
            if r >= r_start {
                return Err(bad(
                    "stop.r_wall",
                    r,
                    format!(
                        "must be < wall.r_start = {}: the stop condition is already met",
                        num(r_start)
                    ),
                ));
            }
        }
        if let Some(d1) = s.d1 {
            pos("stop.d1", d1)?;
            if d1 <= d1_start {
                return Err(bad("stop.d1", d1, format!("must be > {d1_start:.3e}, the density at wall.r_start: the stop condition is already met")));
            }
            if d1 >= 1.0 {
                return Err(bad(
                    "stop.d1",
                    d1,
                    "must be < 1 (D1 = 1 fills the sphere with bead volume)",
                ));
            }
        }
        if let Some(p) = s.p_star {
            pos("stop.p_star", p)?;
        }
        if s.max_steps == Some(0) {
            return Err(bad("stop.max_steps", 0, "must be ≥ 1"));
        }

        let stop_radius = match (c.stop.r_wall, c.stop.d1) {
            (Some(r), _) => Some(Stop::Radius(r)),
            (_, Some(d1)) => Some(Stop::Radius(radius_for_d1(n, h, d1))),
            _ => None,
        };
        if pressure_mode && !c.hold.is_empty() {
            return Err(bad(
                "hold",
                format!("[{} hold(s)]", c.hold.len()),
                "holds are for wall.control = \"speed\"; with \"pressure\" every level is a hold at its pressure (wall.level_steps)",
            ));
        }
        // Holds, ordered by decreasing radius.
        for (k, hold) in c.hold.iter_mut().enumerate() {
            let key = |f: &str| format!("hold[{k}].{f}");
            let r = match (hold.r_wall, hold.d1) {
                (Some(r), None) => {
                    pos(&key("r_wall"), r)?;
                    r
                }
                (None, Some(d1)) => {
                    if !(d1 > d1_start && d1 < 1.0) {
                        return Err(bad(
                            &key("d1"),
                            d1,
                            format!("must lie in ({d1_start:.3e}, 1)"),
                        ));
                    }
                    radius_for_d1(n, h, d1)
                }
                (Some(r), Some(d1)) => {
                    return Err(bad(
                        &format!("hold[{k}]"),
                        format!("{{ r_wall = {r}, d1 = {d1} }}"),
                        "give exactly one of r_wall, d1",
                    ))
                }
                (None, None) => {
                    return Err(bad(
                        &format!("hold[{k}]"),
                        "{}",
                        "give exactly one of r_wall, d1",
                    ))
                }
            };
            if r >= r_start {
                return Err(bad(
                    &key("r_wall"),
                    r,
                    format!("must be < wall.r_start = {}", num(r_start)),
                ));
            }
            if r <= r_dense {
                return Err(bad(
                    &key("r_wall"),
                    r,
                    format!("must be > {}, where D1 = 1", up(r_dense)),
                ));
            }
            if let Some(Stop::Radius(rs)) = stop_radius {
                if r <= rs {
                    return Err(bad(
                        &key("r_wall"),
                        r,
                        format!(
                            "must be > the stop radius {}: the run ends before this hold",
                            up(rs)
                        ),
                    ));
                }
            }
            hold.r_wall = Some(r);
            hold.d1 = None;
            if hold.steps == 0 {
                return Err(bad(&key("steps"), 0, "must be ≥ 1"));
            }
            if let Some(t) = hold.ke_tol {
                pos(&key("ke_tol"), t)?;
            }
            let avg = hold
                .average_steps
                .unwrap_or((hold.steps / 2).clamp(1, 1000));
            if avg == 0 || avg > hold.steps {
                return Err(bad(
                    &key("average_steps"),
                    avg,
                    format!("must lie in [1, steps = {}]", hold.steps),
                ));
            }
            hold.average_steps = Some(avg);
        }
        c.hold
            .sort_by(|a, b| b.r_wall.partial_cmp(&a.r_wall).unwrap());

        // Output.
        let o = &mut c.output;
        for (key, v, def) in [
            ("output.thermo_every", &mut o.thermo_every, 1000),
            ("output.checkpoint_every", &mut o.checkpoint_every, 50000),
        ] {
            let val = v.unwrap_or(def);
            if val == 0 {
                return Err(bad(key, 0, "must be ≥ 1 (steps)"));
            }
            *v = Some(val);
        }
        o.snapshot_every = Some(o.snapshot_every.unwrap_or(20000));
        let log = o.snapshot_log.unwrap_or(0);
        if log > 100 {
            return Err(bad(
                "output.snapshot_log",
                log,
                "must lie in [0, 100] (snapshots per decade of steps; 0: none)",
            ));
        }
        o.snapshot_log = Some(log);
        let mut targets = o.snapshot_d1.clone().unwrap_or_default();
        for &t in &targets {
            if !(t > d1_start && t < 1.0) {
                return Err(bad(
                    "output.snapshot_d1",
                    t,
                    format!("each density must lie in ({d1_start:.3e}, 1): D1 at the start is {d1_start:.3e}"),
                ));
            }
        }
        targets.sort_by(f64::total_cmp);
        o.snapshot_d1 = Some(targets);
        let formats = o
            .formats
            .clone()
            .unwrap_or_else(|| crate::snapshot::FORMATS.map(String::from).to_vec());
        for (k, f) in formats.iter().enumerate() {
            if !crate::snapshot::FORMATS.contains(&f.as_str()) {
                return Err(bad(
                    "output.formats",
                    format!("\"{f}\""),
                    format!(
                        "allowed: {}",
                        crate::snapshot::FORMATS
                            .map(|f| format!("\"{f}\""))
                            .join(", ")
                    ),
                ));
            }
            if formats[..k].contains(f) {
                return Err(bad("output.formats", format!("\"{f}\""), "is listed twice"));
            }
        }
        o.formats = Some(formats);
        let keep = o.checkpoint_keep.unwrap_or(3);
        if keep == 0 {
            return Err(bad("output.checkpoint_keep", 0, "must be ≥ 1"));
        }
        o.checkpoint_keep = Some(keep);
        Ok(c)
    }
}

/// Checks and fills in the keys of the pressure-controlled wall (`wall.control = "pressure"`), or
/// refuses them in speed mode. `n` beads, time step `dt`, `default_damping` the default Γ.
fn resolve_pressure_control(
    w: &mut WallConfig,
    n: usize,
    dt: f64,
    default_damping: f64,
) -> Result<(), ConfigError> {
    const ONLY: &str = "only with wall.control = \"pressure\"";
    if w.control != Some(WallControl::Pressure) {
        // Speed mode: `control` stays absent, so that a speed-mode config (and its hash) is that
        // of crumple before the pressure mode existed.
        w.control = None;
        let f = |k: &str, v: Option<f64>| v.map_or(Ok(()), |v| Err(bad(k, v, ONLY)));
        let u = |k: &str, v: Option<u64>| v.map_or(Ok(()), |v| Err(bad(k, v, ONLY)));
        f("wall.mass", w.mass)?;
        f("wall.damping", w.damping)?;
        if let Some(l) = &w.p_star_levels {
            return Err(bad("wall.p_star_levels", show_list(l), ONLY));
        }
        f("wall.p_star_start", w.p_star_start)?;
        f("wall.p_star_end", w.p_star_end)?;
        u("wall.levels_per_decade", w.levels_per_decade)?;
        u("wall.level_steps", w.level_steps)?;
        u("wall.level_average_steps", w.level_average_steps)?;
        f("wall.level_tolerance", w.level_tolerance)?;
        u("wall.level_max_steps", w.level_max_steps)?;
        return Ok(());
    }
    let mass = w.mass.unwrap_or(n as f64);
    if !(mass.is_finite() && mass > 0.0 && mass <= 1e12) {
        return Err(bad(
            "wall.mass",
            mass,
            "must be a positive finite number ≤ 1e12 (mass units; default: the sheet's mass, one per bead)",
        ));
    }
    w.mass = Some(mass);
    let damping = w.damping.unwrap_or(default_damping);
    let max_damping = 2.0 / dt;
    if !(damping.is_finite() && damping > 0.0 && damping <= max_damping) {
        return Err(bad(
            "wall.damping",
            damping,
            format!("must lie in (0, {}]: a rate (1/time), at most 2/dt (dt = {}), beyond which the wall's velocity would reverse every step", down(max_damping), num(dt)),
        ));
    }
    w.damping = Some(damping);
    let ramp_given =
        w.p_star_start.is_some() || w.p_star_end.is_some() || w.levels_per_decade.is_some();
    let levels = match (&w.p_star_levels, ramp_given) {
        (Some(l), true) => {
            return Err(bad(
                "wall.p_star_levels",
                show_list(l),
                "give either p_star_levels or p_star_start/p_star_end/levels_per_decade, not both",
            ))
        }
        (Some(l), false) => {
            if l.is_empty() || l.len() > MAX_LEVELS {
                return Err(bad(
                    "wall.p_star_levels",
                    show_list(l),
                    format!("must list 1 to {MAX_LEVELS} levels"),
                ));
            }
            for (k, &p) in l.iter().enumerate() {
                if !(p.is_finite() && p > 0.0) {
                    return Err(bad(
                        "wall.p_star_levels",
                        show_list(l),
                        format!(
                            "each level must be a positive finite P* (level {k} is {})",
                            p.shown()
                        ),
                    ));
                }
                if k > 0 && p <= l[k - 1] {
                    return Err(bad(
                        "wall.p_star_levels",
                        show_list(l),
                        format!("the levels must rise strictly (level {k}, {}, is not above level {}, {})", p.shown(), k - 1, l[k - 1].shown()),
                    ));
                }
            }
            l.clone()
        }
        (None, _) => {
            let (start, end) = match (w.p_star_start, w.p_star_end) {
                (Some(a), Some(b)) => (a, b),
                (Some(a), None) => {
                    return Err(bad(
                        "wall.p_star_start",
                        a,
                        "needs wall.p_star_end too (the ramp's last level)",
                    ))
                }
                (None, Some(b)) => {
                    return Err(bad(
                        "wall.p_star_end",
                        b,
                        "needs wall.p_star_start too (the ramp's first level)",
                    ))
                }
                (None, None) => {
                    return Err(bad(
                        "wall.control",
                        "\"pressure\"",
                        "needs a ramp: wall.p_star_levels = [..], or wall.p_star_start and wall.p_star_end (with wall.levels_per_decade, default 4)",
                    ))
                }
            };
            for (k, v) in [("wall.p_star_start", start), ("wall.p_star_end", end)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(bad(k, v, "must be a positive finite P*"));
                }
            }
            if end < start {
                return Err(bad(
                    "wall.p_star_end",
                    end,
                    format!("must be ≥ wall.p_star_start = {}", start.shown()),
                ));
            }
            let per = w.levels_per_decade.unwrap_or(DEFAULT_LEVELS_PER_DECADE);
            if !(1..=100).contains(&per) {
                return Err(bad("wall.levels_per_decade", per, "must lie in [1, 100]"));
            }
            // Intervals: the decades times `per`, rounded, at least one unless start = end.
            let intervals = (per as f64 * (end / start).log10())
                .round()
                .max(if end > start { 1.0 } else { 0.0 });
            if intervals + 1.0 > MAX_LEVELS as f64 {
                return Err(bad(
                    "wall.levels_per_decade",
                    per,
                    format!(
                        "gives {} levels from {} to {}; at most {MAX_LEVELS}",
                        intervals + 1.0,
                        start.shown(),
                        end.shown()
                    ),
                ));
            }
            let j_max = intervals as usize;
            (0..=j_max)
                .map(|j| match j {
                    0 => start,
                    j if j == j_max => end,
                    j => start * (end / start).powf(j as f64 / j_max as f64),
                })
                .collect()
        }
    };
    w.p_star_levels = Some(levels);
    w.p_star_start = None;
    w.p_star_end = None;
    w.levels_per_decade = None;
    let steps = w.level_steps.unwrap_or(DEFAULT_LEVEL_STEPS);
    if steps < 2 {
        return Err(bad("wall.level_steps", steps, "must be ≥ 2"));
    }
    w.level_steps = Some(steps);
    let avg = w.level_average_steps.unwrap_or(steps / 2);
    if avg == 0 || avg > steps {
        return Err(bad(
            "wall.level_average_steps",
            avg,
            format!("must lie in [1, wall.level_steps = {steps}]"),
        ));
    }
    w.level_average_steps = Some(avg);
    match w.level_tolerance {
        None => {
            if let Some(m) = w.level_max_steps {
                return Err(bad(
                    "wall.level_max_steps",
                    m,
                    "only with wall.level_tolerance (without it every level lasts wall.level_steps)",
                ));
            }
        }
        Some(tol) => {
            if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
                return Err(bad(
                    "wall.level_tolerance",
                    tol,
                    "must lie in (0, 1): the relative deviation of a level's mean wall pressure from its target that ends the level",
                ));
            }
            let max = w
                .level_max_steps
                .unwrap_or(DEFAULT_LEVEL_MAX_FACTOR * steps);
            if max < steps {
                return Err(bad(
                    "wall.level_max_steps",
                    max,
                    format!("must be ≥ wall.level_steps = {steps}"),
                ));
            }
            w.level_max_steps = Some(max);
        }
    }
    Ok(())
}

/// The default longest level with a level tolerance, in units of `wall.level_steps`.
pub const DEFAULT_LEVEL_MAX_FACTOR: u64 = 5;

/// Most levels of a pressure ramp.
pub const MAX_LEVELS: usize = 1000;

fn show_list(l: &[f64]) -> String {
    format!(
        "[{}]",
        l.iter().map(|v| v.shown()).collect::<Vec<_>>().join(", ")
    )
}

/// D1 = N (h/2)³ / R³.
pub fn d1_of(n: usize, h: f64, r: f64) -> f64 {
    n as f64 * (h / 2.0).powi(3) / r.powi(3)
}

/// P* = (P/Y)(R0/h) of a resolved config, Y = k_S/h the 3D Young's modulus.
pub fn p_star_of(cfg: &Config, p: f64) -> f64 {
    p / cfg.moduli().young_3d * (cfg.sheet.r0 / cfg.h())
}

/// The wall radius at which D1 reaches `d1`.
pub fn radius_for_d1(n: usize, h: f64, d1: f64) -> f64 {
    (n as f64 / d1).cbrt() * h / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = "[sheet]\nr0 = 10\n[material]\nk_bend = 100\n[stop]\nd1 = 0.3\n";

    #[test]
    fn resolved_config_reads_back_to_itself() {
        let c = Config::from_toml(MIN).unwrap().resolve().unwrap();
        let again = Config::from_toml(&c.to_toml()).unwrap();
        assert_eq!(c, again);
        assert_eq!(again.resolve().unwrap(), c);
    }

    /// Every config in examples/ parses and resolves (what a user copies must run); the study
    /// files (`study_*.toml`) are tested by tests/study.rs.
    #[test]
    fn every_example_config_resolves() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let study = path
                .file_name()
                .is_some_and(|f| f.to_string_lossy().starts_with("study_"));
            if path.extension().is_some_and(|e| e == "toml") && !study {
                let text = std::fs::read_to_string(&path).unwrap();
                let c = Config::from_toml(&text).unwrap_or_else(|e| panic!("{path:?}: {e}"));
                c.resolve().unwrap_or_else(|e| panic!("{path:?}: {e}"));
                n += 1;
            }
        }
        assert!(n >= 6, "{n} example configs");
    }

    #[test]
    fn unknown_key_is_refused() {
        let e = Config::from_toml(&format!("{MIN}[dynamics]\ntemprature = 1\n")).unwrap_err();
        assert!(e.contains("temprature"), "{e}");
    }

    /// The resolved config that crumple wrote for `examples/quick.toml` before the pressure mode
    /// existed: a speed-mode config resolves to the same text (so the same config hash, and old
    /// runs resume).
    const QUICK_RESOLVED_BEFORE_PRESSURE_MODE: &str = r#"[sheet]
r0 = 20.0
h = 0.9

[material]
k_bend = 1000.0
k_stretch = 13168.724279835391
moduli = "continuum"
plastic = false
yield_angle_deg = 10.0
hardening = 0.5

[self_avoidance]
epsilon = 128.30005981991684
sigma = 0.9
skin = 0.3
overlap_limit = 0.5

[wall]
sigma = 0.45
epsilon = 32.07501495497921
r_start = 21.9587588167219
speed = 0.1

[triangle_barrier]
sigma = 0.4
epsilon = 12.830005981991684

[dynamics]
dt = 0.001911424775453013
temperature = 0.0
gamma = 1.0
seed = 1
perturbation = 0.05
waviness = 1.0
bend_deg = 0.0
max_step = 0.05

[stop]
d1 = 0.25

[output]
thermo_every = 500
snapshot_every = 5000
checkpoint_every = 10000
checkpoint_keep = 3
snapshot_log = 0
snapshot_d1 = [
    0.05,
    0.1,
    0.15,
    0.2,
]
formats = [
    "state",
    "gsd",
    "vtk",
]
"#;

    #[test]
    fn speed_mode_configs_resolve_as_before() {
        let c = Config::from_toml(QUICK_RESOLVED_BEFORE_PRESSURE_MODE).unwrap();
        assert_eq!(
            c.resolve().unwrap().to_toml(),
            QUICK_RESOLVED_BEFORE_PRESSURE_MODE
        );
        let explicit = QUICK_RESOLVED_BEFORE_PRESSURE_MODE
            .replace("speed = 0.1\n", "speed = 0.1\ncontrol = \"speed\"\n");
        let c = Config::from_toml(&explicit).unwrap().resolve().unwrap();
        assert_eq!(c.to_toml(), QUICK_RESOLVED_BEFORE_PRESSURE_MODE);
    }

    #[test]
    fn pressure_ramp_is_resolved_into_levels() {
        let c = Config::from_toml(
            "[sheet]\nr0 = 10\n[material]\nk_bend = 100\n[stop]\n[wall]\ncontrol = \"pressure\"\np_star_start = 0.1\np_star_end = 10.0\nlevels_per_decade = 2\n",
        )
        .unwrap()
        .resolve()
        .unwrap();
        let l = c.wall.p_star_levels.clone().unwrap();
        assert_eq!(l.len(), 5);
        assert_eq!((l[0], l[4]), (0.1, 10.0));
        assert!(
            (l[2] - 1.0).abs() < 1e-12 && (l[1] - 0.1 * 10f64.sqrt()).abs() < 1e-12,
            "{l:?}"
        );
        assert_eq!(c.wall.mass, Some(bead_count(10.0, 0.9) as f64));
        assert!(c.wall.p_star_start.is_none() && c.wall.levels_per_decade.is_none());
        let again = Config::from_toml(&c.to_toml()).unwrap();
        assert_eq!(again, c);
        assert_eq!(again.resolve().unwrap(), c);
        // No stop condition: the ramp's end (as a P* stop for the LAMMPS export).
        assert_eq!(c.stop_condition(), None);
        assert_eq!(c.stop(), Stop::PStar(10.0));
        let p = c.pressure_of_p_star(2.0);
        assert!((p / c.moduli().young_3d * (10.0 / 0.9) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn hash_ignores_output_but_not_physics() {
        let a = Config::from_toml(MIN).unwrap().resolve().unwrap();
        let mut b = a.clone();
        b.output.thermo_every = Some(7);
        assert_eq!(a.physics_hash(), b.physics_hash());
        b.dynamics.seed = Some(99);
        assert_ne!(a.physics_hash(), b.physics_hash());
    }
}
