//! Driving a simulation: set-up from a resolved config, the step loop, output, checkpoints,
//! resume, and the diagnosis of runs that diverge.

use crate::config::{d1_of, Config, ConfigError, Stop};
use crate::energy::{Clock, Energies, Fault};
use crate::integrate::protocol::WallFault;
use crate::integrate::{Langevin, Phase, Protocol, ProtocolState, SimClock, StepEvent, StepSize};
use crate::io::state::{Kind, SavedState, StateError};
use crate::io::thermo::{upgrade_header, HoldRow, LevelRow, Table, ThermoRow, THERMO_COLUMNS};
use crate::numfmt::num;
use crate::rng::Noise;
use crate::sheet::Sheet;
use crate::snapshot::{Schedule, Snapshots};
use crate::system::{initial_sheet, System};
use crate::Vec3;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tracing::{info, warn};

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("config error: {0}")]
    Config(#[from] ConfigError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    State(#[from] StateError),
    #[error("cannot resume from {path}: {reason}")]
    Mismatch { path: PathBuf, reason: String },
    #[error("{} already holds a run ({found}); {}", .dir.display(), remedies(.dir, *.checkpoint))]
    ExistingRun {
        dir: PathBuf,
        /// What was found, by name.
        found: String,
        /// Whether the run has a checkpoint to resume from.
        checkpoint: bool,
    },
    #[error(transparent)]
    Lock(#[from] crate::run_dir::LockError),
    #[error("{reason}: stopped at step {step}, checkpoint {}; continue with `crumple run --resume {}`", .checkpoint.display(), .dir.display())]
    Interrupted {
        reason: String,
        step: u64,
        checkpoint: PathBuf,
        dir: PathBuf,
    },
    #[error("the run stopped at step {step} (t = {time:.4}, R = {r_wall:.4}, D1 = {d1:.4}): {fault}.\n{advice}")]
    Diverged {
        step: u64,
        time: f64,
        r_wall: f64,
        d1: f64,
        fault: StepFault,
        advice: String,
    },
}

/// The ways on from an existing run in `dir`.
fn remedies(dir: &Path, checkpoint: bool) -> String {
    let d = dir.display();
    if checkpoint {
        format!("continue it with `crumple run --resume {d}`, or pass --force to remove crumple's files there and start afresh")
    } else {
        "it has no checkpoint (it stopped before writing one), so it cannot be resumed; pass --force to remove crumple's files there and start afresh".to_string()
    }
}

/// What stops a step: the model's forces found an unusable state, or the pressure-controlled
/// wall left its range.
#[derive(Debug, Clone, PartialEq)]
pub enum StepFault {
    Model(Fault),
    Wall(WallFault),
}

impl From<Fault> for StepFault {
    fn from(f: Fault) -> Self {
        StepFault::Model(f)
    }
}

impl From<WallFault> for StepFault {
    fn from(f: WallFault) -> Self {
        StepFault::Wall(f)
    }
}

impl std::fmt::Display for StepFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepFault::Model(m) => m.fmt(f),
            StepFault::Wall(w) => w.fmt(f),
        }
    }
}

/// The energy accounting of a run since step 0 (thermo.csv's last three columns).
///
/// * `w_wall`: the work of the wall on the sheet, Σ ½(F_n + F_{n+1})(R_n − R_{n+1}) over steps,
///   F = 4πR²P the beads' total normal force on the wall at the step's two ends (trapezoid);
///   positive when compressing. −F is ∂E_wall/∂R, so this is the energy the moving wall puts in.
/// * `q_bath`: the energy the Langevin friction and noise took out of the beads, exactly the
///   kinetic-energy change of GJF's friction step (`integrate::langevin`, module doc).
/// * `q_limit`: the kinetic energy the displacement limit removed.
///
/// Then w_wall = (e_total − e_total(0)) + q_bath + q_limit + q_plastic up to velocity Verlet's
/// O(dt²) error (`tests/energy_balance.rs`, docs/validation.md), when the displacement limit does
/// not act; q_plastic (thermo.csv, [`crate::energy::Bending::plastic_work`]) is the plastic work of
/// the hinges, a function of their state, so it is not part of this ledger or of checkpoints.
/// NaN: unknown (a run resumed from a version-2 checkpoint, `io::state`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct EnergyLedger {
    pub w_wall: f64,
    pub q_bath: f64,
    pub q_limit: f64,
}

impl EnergyLedger {
    /// The accounting of a state whose history is not known.
    pub fn unknown() -> Self {
        EnergyLedger {
            w_wall: f64::NAN,
            q_bath: f64::NAN,
            q_limit: f64::NAN,
        }
    }
}

/// Maps an I/O error to a [`RunError`] naming `path`.
pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.to_owned(),
        source,
    }
}

/// A simulation in memory: state, integrator, protocol.
#[derive(Clone)]
pub struct Simulation {
    pub cfg: Config,
    pub sys: System,
    pub integrator: Langevin,
    pub protocol: Protocol,
    pub pstate: ProtocolState,
    window_sum: f64,
    window_n: u64,
    /// Bead-steps slowed by the displacement limit since the last thermo row.
    window_limited: u64,
    /// Work and heat since step 0.
    pub ledger: EnergyLedger,
    /// The time and the current time step.
    pub clock: SimClock,
    /// The adaptive step's rule, when dt is not fixed, and its per-chunk maxima.
    pub step_size: Option<StepSize>,
    adapt_scratch: Vec<[f64; 3]>,
    hash: [u8; 32],
}

/// Counts and derived figures of a config, for `crumple info`.
#[derive(Debug, Clone, Serialize)]
pub struct Info {
    pub beads: usize,
    pub bonds: usize,
    pub triangles: usize,
    pub hinges: usize,
    /// Blocks of the parallel hinge scatter (strips of lattice rows, in two classes).
    pub hinge_blocks: usize,
    pub moduli: crate::moduli::Moduli,
    pub dt: f64,
    pub dt_max: f64,
    pub dt_max_flat_springs: f64,
    /// With an adaptive dt: (steps between updates, target ω_max·dt); `dt` is then the largest.
    pub adaptive: Option<(u64, f64)>,
    pub epsilon: f64,
    pub wall_epsilon: f64,
    pub r_start: f64,
    pub d1_start: f64,
    pub stop_radius: Option<f64>,
    pub estimated_steps: Option<u64>,
    /// Pressure mode: the approach's most steps (not in `estimated_steps`).
    pub approach_max_steps: Option<u64>,
    pub expected_memory_bytes: usize,
}

pub fn describe(cfg: &Config) -> Info {
    let sheet = Sheet::disc(cfg.sheet.r0 + cfg.h());
    let t = &sheet.topology;
    let n = sheet.beads();
    let moduli = cfg.moduli();
    let protocol = Protocol::from_config(cfg);
    let r_start = cfg.wall.r_start.unwrap();
    let plastic = if cfg.material.plastic.unwrap() {
        t.hinges.len() * 16
    } else {
        0
    };
    // State (x, v, f), neighbour list (reference positions, CSR with ~16 partners, cell sort
    // scratch), topology (adjacency, bonds, triangles, hinges) and plastic state.
    let expected = n * (72 + 24 + 4 + 64 + 20)
        + (t.adj.len() + t.adj_start.len()) * 4
        + t.bonds.len() * 8
        + t.triangles.len() * 12
        + t.hinges.len() * 16
        + plastic;
    Info {
        beads: n,
        bonds: t.bonds.len(),
        triangles: t.triangles.len(),
        hinges: t.hinges.len(),
        hinge_blocks: t.hinge_blocks.count(),
        moduli,
        dt: cfg.dynamics.dt.unwrap(),
        dt_max: crate::config::stability_dt(
            &moduli,
            cfg.self_avoidance.epsilon.unwrap(),
            cfg.self_avoidance.sigma.unwrap(),
            cfg.wall.epsilon.unwrap(),
            cfg.wall.sigma.unwrap(),
            crate::build::barrier_form(cfg).map(|f| (f.epsilon, f.sigma)),
        ),
        dt_max_flat_springs: moduli.dt_max(),
        adaptive: StepSize::from_config(cfg).map(|s| (s.every, s.omega_dt)),
        epsilon: cfg.self_avoidance.epsilon.unwrap(),
        wall_epsilon: cfg.wall.epsilon.unwrap(),
        r_start,
        d1_start: d1_of(n, cfg.h(), r_start),
        stop_radius: match cfg.stop_condition() {
            Some(Stop::Radius(r)) => Some(r),
            _ => None,
        },
        estimated_steps: protocol.estimated_steps(r_start),
        approach_max_steps: protocol.approach_max_steps(r_start),
        expected_memory_bytes: expected,
    }
}

impl Simulation {
    /// A fresh simulation: flat perturbed sheet at rest, wall at its start radius.
    pub fn new(cfg: &Config) -> Result<Self, RunError> {
        let cfg = cfg.resolve()?;
        let sheet = crate::build::sheet(&cfg);
        let model = crate::build::model(&cfg, &sheet);
        let d = &cfg.dynamics;
        let x = initial_sheet(
            &sheet.flat,
            d.perturbation.unwrap(),
            d.waviness.unwrap(),
            d.bend_deg.unwrap().to_radians(),
            d.seed.unwrap(),
        );
        let n = x.len();
        let sys = System {
            sheet,
            model,
            x,
            v: vec![Vec3::ZERO; n],
            f: vec![Vec3::ZERO; n],
            step: 0,
        };
        let integrator = Langevin::new(
            d.dt.unwrap(),
            d.gamma.unwrap(),
            d.temperature.unwrap(),
            Noise::new(d.seed.unwrap()),
            match d.max_step.unwrap() {
                0.0 => f64::INFINITY,
                m => m,
            },
        );
        let protocol = Protocol::from_config(&cfg);
        let pstate = protocol.initial(cfg.wall.r_start.unwrap());
        let hash = cfg.physics_hash();
        let clock = SimClock::fixed(d.dt.unwrap());
        let step_size = StepSize::from_config(&cfg);
        let mut sim = Simulation {
            cfg,
            sys,
            integrator,
            protocol,
            pstate,
            window_sum: 0.0,
            window_n: 0,
            window_limited: 0,
            ledger: EnergyLedger::default(),
            clock,
            step_size,
            adapt_scratch: Vec::new(),
            hash,
        };
        sim.sys.refresh_forces().map_err(|f| sim.diverged(f))?;
        sim.adapt_dt();
        Ok(sim)
    }

    /// A simulation continued from a saved state of the same physics.
    pub fn from_saved(cfg: &Config, saved: SavedState, path: &Path) -> Result<Self, RunError> {
        let mut sim = Simulation::new(cfg)?;
        let mismatch = |reason: String| RunError::Mismatch {
            path: path.to_owned(),
            reason,
        };
        if saved.config_hash != sim.hash {
            return Err(mismatch("the checkpoint was written with a different model, protocol or seed (config hash differs); only [output] and [stop] may change between a run and its resume".into()));
        }
        if saved.x.len() != sim.sys.beads()
            || saved.theta_p.len() != sim.sys.model.bending.theta_p.len()
        {
            return Err(mismatch(
                "bead or hinge count differs from the config's sheet".into(),
            ));
        }
        sim.sys.x = saved.x;
        sim.sys.v = saved.v;
        sim.sys.model.bending.theta_p = saved.theta_p;
        sim.sys.model.bending.yield_now = saved.yield_now;
        sim.sys.step = saved.step;
        sim.pstate = saved.protocol;
        let fits = match sim.pstate.phase {
            Phase::Finished => true,
            Phase::Approach | Phase::Level => sim.protocol.pressure.is_some(),
            Phase::Compress | Phase::Hold => sim.protocol.pressure.is_none(),
        };
        if !fits {
            return Err(mismatch(format!(
                "the state's protocol phase ({}) is not one of this config's wall.control",
                sim.pstate.phase.name()
            )));
        }
        // A run that ended at its stop radius continues when the stop has been moved in.
        if sim.pstate.phase == Phase::Finished {
            if let Some(Stop::Radius(r)) = sim.protocol.stop {
                if sim.pstate.radius > r {
                    match &sim.protocol.pressure {
                        None => sim.pstate.phase = Phase::Compress,
                        Some(pc) if sim.pstate.stage < pc.targets.len() => {
                            sim.pstate.phase = if sim.pstate.stage == 0 && sim.pstate.held == 0 {
                                Phase::Approach
                            } else {
                                Phase::Level
                            }
                        }
                        Some(_) => {}
                    }
                }
            }
        }
        sim.window_sum = saved.window_sum;
        sim.window_n = saved.window_n;
        sim.window_limited = saved.window_limited;
        sim.ledger = saved.ledger;
        let dt_cfg = sim.cfg.dynamics.dt.unwrap();
        sim.clock = saved.clock.unwrap_or(SimClock::fixed(dt_cfg));
        // A fixed dt is the config's, also for a state of an adaptive run (`crumple bench
        // --from`); a resume of a fixed run finds the same dt, and the clock stays as it is.
        let dt = match sim.step_size {
            None => dt_cfg,
            Some(_) => sim.clock.dt,
        };
        sim.set_dt(dt);
        sim.sys.model.wall.radius = sim.pstate.radius;
        sim.sys.refresh_forces().map_err(|f| sim.diverged(f))?;
        Ok(sim)
    }

    pub fn saved(&self, kind: Kind) -> SavedState {
        SavedState {
            kind,
            config_hash: self.hash,
            step: self.sys.step,
            protocol: self.pstate,
            window_sum: self.window_sum,
            window_n: self.window_n,
            window_limited: self.window_limited,
            ledger: self.ledger,
            clock: Some(self.clock),
            x: self.sys.x.clone(),
            v: self.sys.v.clone(),
            theta_p: self.sys.model.bending.theta_p.clone(),
            yield_now: self.sys.model.bending.yield_now.clone(),
        }
    }

    pub fn time(&self) -> f64 {
        self.clock.time(self.sys.step)
    }

    /// The time step from the current step on.
    pub fn set_dt(&mut self, dt: f64) {
        self.integrator.dt = dt;
        self.protocol.dt = dt;
        self.clock.set_dt(self.sys.step, dt);
    }

    /// With an adaptive dt, the step for the current state at the steps it is due.
    fn adapt_dt(&mut self) {
        if let Some(ss) = self.step_size {
            if ss.due(self.sys.step) {
                let s = &self.sys;
                let dt = ss.dt_of(&s.model, &s.x, &s.v, &s.f, &mut self.adapt_scratch);
                self.set_dt(dt);
            }
        }
    }

    pub fn d1(&self) -> f64 {
        d1_of(self.sys.beads(), self.cfg.h(), self.pstate.radius)
    }

    pub fn p_star(&self, p: f64) -> f64 {
        crate::config::p_star_of(&self.cfg, p)
    }

    /// One integration step.
    pub fn step(&mut self) -> Result<StepEvent, StepFault> {
        // Only a hold that may end on a kinetic-energy tolerance needs E_kin every step.
        let needs_ke = self.pstate.phase == Phase::Hold
            && self
                .protocol
                .holds
                .get(self.pstate.stage)
                .is_some_and(|h| h.ke_tol.is_some());
        let ke = if needs_ke {
            self.sys.kinetic_energy() / self.sys.beads() as f64
        } else {
            0.0
        };
        self.adapt_dt();
        let s = &mut self.sys;
        // The wall's radius and total normal force at the start of the step (for the work).
        let (r_before, force_before) = (self.pstate.radius, s.model.wall.normal_force);
        let mut clock = Clock::start();
        let x_ref = s.model.wca.nlist.reference();
        self.integrator
            .first_half(&mut s.x, &mut s.v, &s.f, s.step, x_ref);
        if x_ref.is_some() {
            s.model.wca.nlist.set_moved(self.integrator.moved2);
        }
        s.step += 1;
        // Speed mode moves the wall here; pressure mode in `drift_wall` (the other is a no-op).
        let ev = self.protocol.advance(&mut self.pstate, s.step, ke);
        self.protocol.drift_wall(&mut self.pstate, force_before)?;
        s.model.wall.radius = self.pstate.radius;
        clock.lap(&mut s.model.times.integrate);
        // The closing half kick (`Langevin::second_half`) rides on the last force sweep.
        let kick = Some((&mut s.v[..], self.integrator.kick_factor()));
        s.model
            .forces_then(&s.sheet.topology, &s.x, &mut s.f, true, kick)?;
        let mut clock = Clock::start();
        let p = s.model.wall.last_pressure();
        let force_after = s.model.wall.normal_force;
        let level_ev = self.protocol.kick_wall(&mut self.pstate, p, force_after);
        clock.lap(&mut s.model.times.integrate);
        let l = &mut self.ledger;
        l.w_wall += 0.5 * (force_before + force_after) * (r_before - self.pstate.radius);
        l.q_bath += self.integrator.heat;
        l.q_limit += self.integrator.limit_heat;
        self.window_sum += p;
        self.window_n += 1;
        self.window_limited += self.integrator.limited;
        self.protocol.record_pressure(&mut self.pstate, p);
        Ok(if level_ev == StepEvent::None {
            ev
        } else {
            level_ev
        })
    }

    pub fn energies(&self) -> Energies {
        self.sys
            .model
            .energies(&self.sys.sheet.topology, &self.sys.x)
    }

    /// The thermo row of the current state; closes the pressure averaging window.
    pub fn thermo_row(&mut self) -> ThermoRow {
        let e = self.energies();
        let ke = self.sys.kinetic_energy();
        let p = if self.window_n > 0 {
            self.window_sum / self.window_n as f64
        } else {
            self.sys.model.wall.last_pressure()
        };
        self.window_sum = 0.0;
        self.window_n = 0;
        let limited = std::mem::take(&mut self.window_limited);
        ThermoRow {
            step: self.sys.step,
            time: self.time(),
            r_wall: self.pstate.radius,
            pressure: p,
            p_star: self.p_star(p),
            d1: self.d1(),
            e_stretch: e.e_stretch,
            e_bend: e.e_bend,
            e_wca: e.e_wca,
            e_wall: e.e_wall,
            e_barrier: e.e_barrier,
            e_kin: ke,
            e_total: e.potential() + ke,
            temperature: self.kinetic_temperature(),
            limited,
            phase: self.pstate.phase.name(),
            w_wall: self.ledger.w_wall,
            q_bath: self.ledger.q_bath,
            q_limit: self.ledger.q_limit,
            q_plastic: self.sys.model.bending.plastic_work(),
            dt: self.clock.dt,
        }
    }

    /// Kinetic temperature 2K/(3N) from the half-step velocities of the last step (exact for
    /// harmonic modes at any dt; see `integrate::langevin`).
    pub fn kinetic_temperature(&self) -> f64 {
        2.0 * self.integrator.half_step_kinetic / (3.0 * self.sys.beads() as f64)
    }

    /// The error for a fault at the current step, with advice.
    pub fn diverged(&self, fault: impl Into<StepFault>) -> RunError {
        let fault = fault.into();
        let c = &self.cfg;
        let dt = num(c.dynamics.dt.unwrap());
        let advice = match &fault {
            StepFault::Model(f) if c.pressure_control() => self.pressure_advice(f),
            StepFault::Model(f) => self.speed_advice(f),
            StepFault::Wall(WallFault::Collapsed { .. }) => format!(
                "Lower the ramp's top level (wall.p_star_levels or wall.p_star_end) below what the sheet bears, or raise wall.damping (now {}) so that the wall does not overshoot.",
                num(c.wall.damping.unwrap())
            ),
            StepFault::Wall(_) => format!(
                "Raise wall.mass (now {}) or wall.damping (now {}), lower wall.speed (now {}, the wall's speed limit), or lower dynamics.dt (now {dt}).",
                num(c.wall.mass.unwrap()), num(c.wall.damping.unwrap()), num(c.wall.speed.unwrap())
            ),
        };
        RunError::Diverged {
            step: self.sys.step,
            time: self.time(),
            r_wall: self.pstate.radius,
            d1: self.d1(),
            fault,
            advice,
        }
    }

    /// What to change when the model fails under a pressure-controlled wall.
    fn pressure_advice(&self, fault: &Fault) -> String {
        let c = &self.cfg;
        let dt = num(c.dynamics.dt.unwrap());
        let what = match fault {
            Fault::Overlap { .. } => format!(
                "Self-avoidance gave way: raise self_avoidance.epsilon (now {}) or lower the ramp's top level",
                num(c.self_avoidance.epsilon.unwrap())
            ),
            Fault::Escaped { .. } => format!(
                "A bead was pushed through the wall: raise wall.epsilon (now {}) or lower the ramp's top level",
                num(c.wall.epsilon.unwrap())
            ),
            _ => format!("The integration became unstable: lower dynamics.dt (now {dt})"),
        };
        format!(
            "{what}; a stiffer-damped wall (wall.damping, now {}) or a lower wall.speed (now {}, the wall's speed limit) makes level changes gentler.",
            num(c.wall.damping.unwrap()),
            num(c.wall.speed.unwrap())
        )
    }

    /// What to change when the model fails under a speed-controlled wall.
    fn speed_advice(&self, fault: &Fault) -> String {
        let c = &self.cfg;
        let dt = num(c.dynamics.dt.unwrap());
        let eps = num(c.self_avoidance.epsilon.unwrap());
        match fault {
            Fault::Escaped { r, .. } if *r > self.pstate.radius + 1.0 => format!(
                "The bead was thrown far out: the integration became unstable. Lower dynamics.dt (now {dt}) or wall.speed (now {}).",
                num(c.wall.speed.unwrap())
            ),
            Fault::Escaped { .. } => format!(
                "A bead was pushed through the wall. Lower wall.speed (now {}) or dynamics.dt (now {dt}), or raise wall.epsilon (now {}).",
                num(c.wall.speed.unwrap()), num(c.wall.epsilon.unwrap())
            ),
            Fault::Overlap { .. } => format!(
                "Self-avoidance gave way. Raise self_avoidance.epsilon (now {eps}; the default scales it to the bond stiffness), lower wall.speed (now {}) or dynamics.dt (now {dt}).",
                num(c.wall.speed.unwrap())
            ),
            Fault::DegenerateTriangle { .. } | Fault::NonFinite { .. } => format!(
                "The integration became unstable. Lower dynamics.dt (now {dt}, stability estimate {}) or wall.speed (now {}), or raise self_avoidance.epsilon (now {eps}).",
                num(c.moduli().dt_max()), num(c.wall.speed.unwrap())
            ),
        }
    }
}

/// Watches the displacement limit (`integrate::langevin`, module doc) across thermo rows. It is
/// meant for rare violent events; when it acts on many beads in several intervals in a row, the
/// time step is too large for the state (the run goes on, but its forces are no longer
/// integrated): that is worth a warning, once per run.
#[derive(Debug, Clone, Copy, Default)]
pub struct LimiterWatch {
    streak: u32,
    warned: bool,
}

impl LimiterWatch {
    /// Intervals in a row that must exceed [`Self::FRACTION`] for the warning.
    pub const INTERVALS: u32 = 3;
    /// Limited bead-steps per bead-step of an interval above which it counts (at least 10).
    pub const FRACTION: f64 = 1e-5;

    /// The warning's text: `limited` bead-steps in the last interval, at time step `dt`. A
    /// resume keeps the run's dt (it is part of the model its checkpoints hash), so the remedy
    /// is a new run.
    pub fn advice(limited: u64, dt: f64) -> String {
        format!(
            "the displacement limit has slowed many beads in each of the last {} thermo \
             intervals ({limited} bead-steps in the last): the time step is too large for this \
             state, and from here on the run's pressures and energies are not those of the \
             model; run it again with a smaller dynamics.dt (now {}; `crumple info` shows the \
             default, 0.25·dt_max; a resume cannot change dt, which is part of the model its \
             checkpoints are of)",
            Self::INTERVALS,
            crate::numfmt::num(dt)
        )
    }

    /// Takes a thermo interval of `steps` steps of `beads` beads in which `limited` bead-steps
    /// were slowed; true when this is the moment to warn.
    pub fn observe(&mut self, limited: u64, steps: u64, beads: usize) -> bool {
        let bound = (Self::FRACTION * steps as f64 * beads as f64).max(10.0);
        if limited as f64 > bound {
            self.streak += 1;
        } else {
            self.streak = 0;
        }
        if self.streak >= Self::INTERVALS && !self.warned {
            self.warned = true;
            return true;
        }
        false
    }
}

/// What a finished run reports.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub steps: u64,
    pub beads: usize,
    pub seconds: f64,
    pub bead_steps_per_s: f64,
    pub r_wall: f64,
    pub d1: f64,
    pub p_star: f64,
}

pub struct RunOptions {
    pub progress: bool,
    pub force: bool,
}

/// A watcher of the step loop (status lines and signals, [`crate::batch`]): told of every step;
/// a reason it returns stops the run, which then writes a checkpoint and returns
/// [`RunError::Interrupted`].
pub trait Monitor {
    fn after_step(&mut self, sim: &Simulation) -> Option<String>;
}

/// The monitor that watches nothing.
pub struct Unwatched;

impl Monitor for Unwatched {
    fn after_step(&mut self, _: &Simulation) -> Option<String> {
        None
    }
}

struct Outputs {
    dir: PathBuf,
    thermo: Table,
    holds: Table,
    /// `levels.csv`, in pressure mode.
    levels: Option<Table>,
}

impl Outputs {
    fn checkpoint_dir(&self) -> PathBuf {
        self.dir.join("checkpoints")
    }
}

/// The checkpoints of a run directory, oldest first.
pub fn list_checkpoints(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("checkpoints"))
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "ckpt"))
        .collect();
    v.sort();
    v
}

/// The state file of `dir` at `step` (a snapshot, else a checkpoint), or the latest of both.
pub fn find_state(dir: &Path, step: Option<u64>) -> Result<PathBuf, RunError> {
    let mut all: Vec<(u64, PathBuf)> = ["snapshots", "checkpoints"]
        .iter()
        .flat_map(|sub| {
            std::fs::read_dir(dir.join(sub))
                .into_iter()
                .flatten()
                .flatten()
        })
        .map(|e| e.path())
        .filter_map(|p| {
            let stem = p.file_stem()?.to_str()?;
            let ext = p.extension()?.to_str()?;
            let s = stem.strip_prefix("step_")?.parse().ok()?;
            matches!(ext, "state" | "ckpt").then_some((s, p))
        })
        .collect();
    all.sort();
    let found = match step {
        Some(s) => all.iter().find(|(k, _)| *k == s),
        None => all.last(),
    };
    found
        .map(|(_, p)| p.clone())
        .ok_or_else(|| RunError::Mismatch {
            path: dir.to_owned(),
            reason: match step {
                Some(s) => format!(
                    "no snapshot or checkpoint of step {s} (there are {})",
                    if all.is_empty() {
                        "none".to_string()
                    } else {
                        all.iter()
                            .map(|(k, _)| k.to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    }
                ),
                None => "no snapshots or checkpoints".into(),
            },
        })
}

fn checkpoint(sim: &Simulation, out: &mut Outputs, keep: usize) -> Result<PathBuf, RunError> {
    out.thermo.flush().map_err(io_err(out.thermo.path()))?;
    out.holds.flush().map_err(io_err(out.holds.path()))?;
    if let Some(t) = &mut out.levels {
        t.flush().map_err(io_err(t.path()))?;
    }
    let path = out
        .checkpoint_dir()
        .join(format!("step_{:012}.ckpt", sim.sys.step));
    sim.saved(Kind::Checkpoint).write(&path)?;
    let all = list_checkpoints(&out.dir);
    for old in all.iter().take(all.len().saturating_sub(keep)) {
        let _ = std::fs::remove_file(old);
    }
    Ok(path)
}

/// Runs `cfg` into `dir` (or continues the run in `dir` with `resume`).
pub fn run(cfg: &Config, dir: &Path, resume: bool, opts: &RunOptions) -> Result<Summary, RunError> {
    run_watched(cfg, dir, resume, opts, &mut Unwatched)
}

/// [`run`] with a [`Monitor`] told of every step.
pub fn run_watched(
    cfg: &Config,
    dir: &Path,
    resume: bool,
    opts: &RunOptions,
    monitor: &mut dyn Monitor,
) -> Result<Summary, RunError> {
    let cfg = cfg.resolve()?;
    // The lock comes before anything is written or truncated (only the directory itself is
    // created for it), and stays until this function returns.
    if resume && !dir.is_dir() {
        return Err(RunError::Mismatch {
            path: dir.to_owned(),
            reason: "no such run directory".into(),
        });
    }
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let _lock = crate::run_dir::RunLock::acquire(dir, |stale| {
        warn!(
            "{} holds a stale lock of {stale}, which is no longer running; taking it over",
            dir.display()
        )
    })?;
    let mut resume_step = None;
    let mut sim = if resume {
        let ckpts = list_checkpoints(dir);
        let mut found = None;
        for p in ckpts.iter().rev() {
            match SavedState::read(p) {
                Ok(s) => {
                    found = Some((p.clone(), s));
                    break;
                }
                Err(e) => warn!("skipping unreadable checkpoint: {e}"),
            }
        }
        let Some((path, saved)) = found else {
            let again = format!(
                "start it again with `crumple run {} --out {} --force`",
                dir.join("config.toml").display(),
                dir.display()
            );
            return Err(RunError::Mismatch {
                path: dir.join("checkpoints"),
                reason: if ckpts.is_empty() {
                    format!("no checkpoint: the run stopped before writing its first one, so there is nothing to resume; {again}")
                } else {
                    format!(
                        "none of its {} checkpoints is readable (see the warnings above); {again}",
                        ckpts.len()
                    )
                },
            });
        };
        info!(checkpoint = %path.display(), step = saved.step, "resuming");
        let step = saved.step;
        resume_step = Some(step);
        let sim = Simulation::from_saved(&cfg, saved, &path)?;
        // A thermo.csv of an older crumple gains the accounting columns (NaN in its rows).
        let thermo = dir.join("thermo.csv");
        upgrade_header(&thermo, &THERMO_COLUMNS).map_err(io_err(&thermo))?;
        let every = sim.cfg.output.thermo_every.unwrap();
        crate::run_dir::resume_tables(dir, step, every)?;
        sim
    } else {
        if opts.force {
            let left = crate::run_dir::clear(dir);
            if !left.is_empty() {
                let names: Vec<String> = left.iter().map(|p| p.display().to_string()).collect();
                warn!(
                    "--force removed crumple's files from {} but left {} other file(s), not \
                     written by crumple: {}",
                    dir.display(),
                    names.len(),
                    names.join(", ")
                );
            }
        } else {
            let found = crate::run_dir::existing_output(dir);
            if !found.is_empty() {
                return Err(RunError::ExistingRun {
                    dir: dir.to_owned(),
                    found: found.join(", "),
                    checkpoint: !list_checkpoints(dir).is_empty(),
                });
            }
        }
        Simulation::new(&cfg)?
    };
    for sub in ["", "checkpoints", "snapshots"] {
        let p = dir.join(sub);
        std::fs::create_dir_all(&p).map_err(io_err(&p))?;
    }
    let cfg_path = dir.join("config.toml");
    crate::io::write_atomic(&cfg_path, sim.cfg.to_toml().as_bytes()).map_err(io_err(&cfg_path))?;
    let mut out = Outputs {
        thermo: Table::open(&dir.join("thermo.csv")).map_err(io_err(&dir.join("thermo.csv")))?,
        holds: Table::open(&dir.join("holds.csv")).map_err(io_err(&dir.join("holds.csv")))?,
        levels: match sim.protocol.pressure {
            Some(_) => {
                let p = dir.join("levels.csv");
                Some(Table::open(&p).map_err(io_err(&p))?)
            }
            None => None,
        },
        dir: dir.to_owned(),
    };
    let o = &sim.cfg.output;
    let (thermo_every, checkpoint_every, keep) = (
        o.thermo_every.unwrap(),
        o.checkpoint_every.unwrap(),
        o.checkpoint_keep.unwrap(),
    );
    let mut schedule = Schedule::new(
        o.snapshot_every.unwrap(),
        o.snapshot_log.unwrap(),
        o.snapshot_d1.clone().unwrap(),
        sim.d1(),
    );
    let mut snaps = Snapshots::open(
        dir,
        o.formats.as_deref().unwrap(),
        &sim.sys.sheet.topology,
        resume_step,
    )?;
    let max_steps = sim.protocol.max_steps;
    let p_target = match sim.protocol.stop {
        Some(Stop::PStar(p)) => Some(p),
        _ => None,
    };

    // A fresh run writes its step-0 row, snapshot and checkpoint; a run resumed from that
    // checkpoint has them already (the checkpoint is written last).
    if resume_step.is_none() {
        let row = sim.thermo_row();
        out.thermo.write(&row).map_err(io_err(out.thermo.path()))?;
        snaps.write(&sim)?;
        checkpoint(&sim, &mut out, keep)?;
    }
    let r_start = sim.cfg.wall.r_start.unwrap();
    info!(beads = sim.sys.beads(), step = sim.sys.step, "running");
    // Pressure mode counts the levels, plus, while the wall approaches, the most steps the rest
    // of the approach can take; the length is set right once level 0 starts.
    let approach = (sim.pstate.phase == Phase::Approach)
        .then(|| sim.protocol.approach_max_steps(sim.pstate.radius))
        .flatten()
        .unwrap_or(0);
    let bar = progress_bar(
        opts.progress,
        sim.protocol.estimated_steps(r_start).map(|s| s + approach),
        sim.sys.step,
    );
    // The bar's length once pressure levels start or end: the steps to go, within max_steps.
    let bar_to = |len: u64| bar.set_length(max_steps.map_or(len, |m| len.min(m)));
    let t0 = Instant::now();
    let first_step = sim.sys.step;
    let mut last_ckpt = list_checkpoints(dir).last().cloned();
    let mut done =
        sim.pstate.phase == Phase::Finished || max_steps.is_some_and(|m| sim.sys.step >= m);
    let mut limiter = LimiterWatch::default();
    let mut last_row_step = sim.sys.step;
    while !done {
        let ev = match sim.step() {
            Ok(ev) => ev,
            Err(fault) => {
                bar.abandon();
                let _ = out.thermo.flush();
                let fail = dir.join("failed.state");
                let _ = sim.saved(Kind::Snapshot).write(&fail);
                let err = sim.diverged(fault);
                // The latest checkpoint that reads back whole and finite (not merely the latest
                // file: a damaged one is no good place to go back to).
                let all = list_checkpoints(dir);
                let good = last_ckpt
                    .iter()
                    .chain(all.iter().rev())
                    .find(|p| SavedState::read(p).is_ok());
                let kept = match good {
                    Some(p) => format!(
                        "The last good checkpoint is {}; the failed state is in {}.",
                        p.display(),
                        fail.display()
                    ),
                    None => format!("No readable checkpoint was written yet: start the run again (`crumple run {} --out {} --force`) with the change above.", dir.join("config.toml").display(), dir.display()),
                };
                return Err(match err {
                    RunError::Diverged {
                        step,
                        time,
                        r_wall,
                        d1,
                        fault,
                        advice,
                    } => RunError::Diverged {
                        step,
                        time,
                        r_wall,
                        d1,
                        fault,
                        advice: format!("{advice}\n{kept}"),
                    },
                    e => e,
                });
            }
        };
        let step = sim.sys.step;
        let level_ended = matches!(ev, StepEvent::LevelEnded(_));
        match ev {
            StepEvent::HoldStarted(k) => {
                bar.suspend(|| info!(stage = k, r_wall = sim.pstate.radius, step, "hold started"))
            }
            StepEvent::HoldEnded(h) => {
                bar.suspend(|| {
                    info!(
                        stage = h.stage,
                        pressure = h.pressure,
                        steps = h.steps,
                        "hold ended"
                    )
                });
                let e = sim.energies();
                let row = HoldRow {
                    stage: h.stage,
                    step,
                    r_wall: h.r_wall,
                    d1: sim.d1(),
                    steps_held: h.steps,
                    ke_per_bead: sim.sys.kinetic_energy() / sim.sys.beads() as f64,
                    pressure: h.pressure,
                    p_star: sim.p_star(h.pressure),
                    e_stretch: e.e_stretch,
                    e_bend: e.e_bend,
                    e_wca: e.e_wca,
                    e_wall: e.e_wall,
                    e_barrier: e.e_barrier,
                };
                out.holds.write(&row).map_err(io_err(out.holds.path()))?;
            }
            StepEvent::LevelStarted(k) => {
                if let Some(levels) = sim.protocol.estimated_steps(r_start) {
                    bar_to(step + levels);
                }
                bar.suspend(|| {
                    info!(
                        level = k,
                        r_wall = sim.pstate.radius,
                        step,
                        "the wall presses with the first target: level 0 started"
                    )
                })
            }
            StepEvent::LevelEnded(l) => {
                let p_star = sim.p_star(l.pressure);
                bar.suspend(|| {
                    info!(
                        level = l.level,
                        p_star_target = l.p_star_target,
                        p_star,
                        r_mean = l.r_mean,
                        capped = l.capped,
                        "level ended"
                    )
                });
                let e = sim.energies();
                let (n, h) = (sim.sys.beads(), sim.cfg.h());
                let pc = sim
                    .protocol
                    .pressure
                    .as_ref()
                    .expect("levels in pressure mode");
                // More capped steps than the level has before its averaging window: the wall
                // still ran at its speed limit while the pressure was averaged.
                if l.capped > l.steps - pc.average_steps {
                    bar.suspend(|| {
                        warn!(
                            level = l.level,
                            capped = l.capped,
                            steps = l.steps,
                            "the wall was still moving at its speed limit in the level's averaging \
                             window, so this level is not relaxed (P* {p_star:.4} for a target of \
                             {:.4}); give the levels more steps (wall.level_steps) or the wall a \
                             higher speed limit (wall.speed)",
                            l.p_star_target
                        )
                    });
                }
                if let (true, Some(relax)) = (l.unrelaxed, pc.relax) {
                    bar.suspend(|| {
                        warn!(
                            level = l.level,
                            steps = l.steps,
                            "the level's mean wall pressure (P* {p_star:.4}) is still further than \
                             wall.level_tolerance = {} from its target {:.4} after \
                             wall.level_max_steps = {} steps: the sheet still creeps in; raise \
                             wall.level_max_steps, or the tolerance",
                            relax.tolerance,
                            l.p_star_target,
                            relax.max_steps
                        )
                    });
                }
                if let Some(rest) = sim.protocol.level_steps_from(l.level + 1) {
                    bar_to(step + rest);
                }
                let row = LevelRow {
                    level: l.level,
                    step,
                    p_star_target: l.p_star_target,
                    pressure: l.pressure,
                    p_star,
                    r_mean: l.r_mean,
                    d1_mean: d1_of(n, h, l.r_mean),
                    r_wall: l.r_wall,
                    d1: d1_of(n, h, l.r_wall),
                    steps_held: l.steps,
                    average_steps: pc.average_steps,
                    capped: l.capped,
                    ke_per_bead: sim.sys.kinetic_energy() / n as f64,
                    e_stretch: e.e_stretch,
                    e_bend: e.e_bend,
                    e_wca: e.e_wca,
                    e_wall: e.e_wall,
                    e_barrier: e.e_barrier,
                };
                if let Some(t) = &mut out.levels {
                    t.write(&row).map_err(io_err(t.path()))?;
                }
            }
            StepEvent::Finished | StepEvent::None => {}
        }
        if sim.pstate.phase == Phase::Finished {
            done = true;
        }
        if max_steps.is_some_and(|m| step >= m) {
            done = true;
        }
        if step % thermo_every == 0 || done {
            let row = sim.thermo_row();
            if p_target.is_some_and(|p| row.p_star >= p) {
                done = true;
                sim.pstate.phase = Phase::Finished;
            }
            bar.set_message(format!(
                "R = {:.3}  D1 = {:.4}  P* = {:.3e}",
                row.r_wall, row.d1, row.p_star
            ));
            out.thermo.write(&row).map_err(io_err(out.thermo.path()))?;
            if limiter.observe(row.limited, step - last_row_step, sim.sys.beads()) {
                let l = sim.ledger;
                bar.suspend(|| {
                    warn!(
                        step,
                        d1 = row.d1,
                        limited = row.limited,
                        q_limit = l.q_limit,
                        w_wall = l.w_wall,
                        "{}",
                        LimiterWatch::advice(row.limited, sim.integrator.dt)
                    )
                });
            }
            last_row_step = step;
        }
        // A snapshot at the end of every pressure level: the density analysis works from them.
        if schedule.due(step, sim.d1()) || done || level_ended {
            snaps.write(&sim)?;
        }
        if step % checkpoint_every == 0 || done {
            last_ckpt = Some(checkpoint(&sim, &mut out, keep)?);
        }
        if let Some(reason) = (!done).then(|| monitor.after_step(&sim)).flatten() {
            bar.abandon();
            let checkpoint = match &last_ckpt {
                Some(p) if step % checkpoint_every == 0 => p.clone(),
                _ => checkpoint(&sim, &mut out, keep)?,
            };
            return Err(RunError::Interrupted {
                reason,
                step,
                checkpoint,
                dir: dir.to_owned(),
            });
        }
        if step % 64 == 0 {
            // An adaptive dt changes the steps left: the bar follows (speed mode; pressure
            // levels count steps).
            if sim.step_size.is_some() && sim.protocol.pressure.is_none() {
                if let Some(rest) = sim.protocol.estimated_steps(sim.pstate.radius) {
                    bar.set_length(step + rest);
                }
            }
            bar.set_position(step);
        }
    }
    bar.finish_and_clear();
    let seconds = t0.elapsed().as_secs_f64();
    let steps = sim.sys.step - first_step;
    let p = sim.sys.model.wall.last_pressure();
    let summary = Summary {
        steps: sim.sys.step,
        beads: sim.sys.beads(),
        seconds,
        bead_steps_per_s: (steps as f64 * sim.sys.beads() as f64) / seconds.max(1e-9),
        r_wall: sim.pstate.radius,
        d1: sim.d1(),
        p_star: sim.p_star(p),
    };
    info!(?summary, "finished");
    let l = sim.ledger;
    if l.q_limit > 0.01 * l.w_wall.abs() && l.w_wall.is_finite() && l.w_wall != 0.0 {
        warn!(
            q_limit = l.q_limit,
            w_wall = l.w_wall,
            "the displacement limit removed {:.1}% of the wall's work (thermo.csv q_limit): \
             the energy balance does not close and the time step was too large for part of \
             the run (thermo.csv column `limited` shows where)",
            100.0 * l.q_limit / l.w_wall.abs()
        );
    }
    Ok(summary)
}

fn progress_bar(enabled: bool, total: Option<u64>, pos: u64) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !enabled || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = match total {
        Some(t) => indicatif::ProgressBar::new(t),
        None => indicatif::ProgressBar::no_length(),
    };
    let style = indicatif::ProgressStyle::with_template(
        "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} steps, ETA {eta}  {msg}",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar.set_position(pos);
    bar
}

#[cfg(test)]
mod tests {
    use super::LimiterWatch;

    /// One violent event (a snap-through) is no warning; the limit acting interval after
    /// interval is, once.
    #[test]
    fn the_limiter_warning_needs_a_streak_and_comes_once() {
        let (steps, beads) = (1000, 62_143);
        let many = 2_000; // > 1e-5 · 1000 · 62 143 = 621
        let mut w = LimiterWatch::default();
        assert!(!w.observe(many, steps, beads));
        assert!(!w.observe(many, steps, beads));
        assert!(!w.observe(0, steps, beads));
        assert!(!w.observe(many, steps, beads));
        assert!(!w.observe(many, steps, beads));
        assert!(w.observe(many, steps, beads));
        assert!(!w.observe(many, steps, beads));
        // A few limited beads in a small sheet do not count (at least 10 per interval).
        let mut w = LimiterWatch::default();
        for _ in 0..10 {
            assert!(!w.observe(9, 500, 300));
        }
    }
}
