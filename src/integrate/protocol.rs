//! The compression protocol, in one of two modes (`wall.control`).
//!
//! **Speed** (the default): the wall shrinks at constant speed from its start radius, stops at
//! listed hold radii to relax (for a number of steps, or until the kinetic energy per bead falls
//! below a tolerance) recording the relaxed pressure, and ends at the stop condition.
//!
//! **Pressure**: the wall radius is a dynamical variable with mass M and damping rate Γ,
//!
//! M·R̈ = 4πR²(P_wall − P_target) − M·Γ·Ṙ,
//!
//! P_wall the pressure of the beads on the wall (`energy::wall`), P_target stepped through a ramp
//! of levels. R is integrated with the step's dt by the same GJF scheme as the beads (at T = 0,
//! so deterministic): R_{n+1} = R_n + b·dt·Ṙ_n + (b·dt²/2M)·F_n before the forces,
//! Ṙ_{n+1} = a·Ṙ_n + (dt/2M)(a·F_n + F_{n+1}) after them, F = 4πR²(P_wall − P_target) and
//! a, b the GJF coefficients of Γ. The wall never moves more than `wall.speed`·dt in a step (as
//! the displacement limit of the beads; counted per level as `capped`): a guard for the approach,
//! when the wall does not yet touch the sheet, and for the first steps after a level change.
//!
//! The run starts in an *approach*: the wall moves in under the first target until the wall
//! pressure first reaches [`APPROACH_FRACTION`] of it; then level 0 starts. (A soft, loose ball
//! creeps: under a constant target the wall pressure can sit a few per cent below it for
//! ~10⁵ steps, which the first level, at the same target, relaxes anyway.) Each level lasts `wall.level_steps` steps; its
//! relaxed pressure and radius are the means over its last `wall.level_average_steps` steps.
//! With `wall.level_tolerance` a level that has not relaxed by then (its window's mean wall
//! pressure further from the target than the tolerance, relative: the wall is still creeping
//! in) goes on, one averaging window at a time, until a window's mean is within it or the level
//! has run `wall.level_max_steps`. After the last level the run is finished. A wall that falls
//! to the radius where D1 = 1, or is pushed out beyond its start radius, stops the run with a
//! [`WallFault`].
//!
//! The protocol is a small state machine, advanced once per step; its state (the wall's radius
//! and velocity included) is part of every checkpoint.

use crate::config::{Config, Stop, WallControl};
use std::f64::consts::PI;

/// The approach ends when the wall pressure reaches this fraction of the first target.
pub const APPROACH_FRACTION: f64 = 0.95;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hold {
    pub r_wall: f64,
    pub steps: u64,
    pub ke_tol: Option<f64>,
    pub average_steps: u64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    Compress,
    Hold,
    Finished,
    /// Pressure mode: moving in under the first target, before the wall first presses with it.
    Approach,
    /// Pressure mode: at a pressure level.
    Level,
}

impl Phase {
    /// The name in thermo.csv's `phase` column.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Compress => "compress",
            Phase::Hold => "hold",
            Phase::Finished => "finished",
            Phase::Approach => "approach",
            Phase::Level => "level",
        }
    }
}

/// Everything about the protocol that changes during a run (saved in checkpoints).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProtocolState {
    pub radius: f64,
    pub phase: Phase,
    /// Index of the next (or current, in a hold) hold stage; in pressure mode the level.
    pub stage: usize,
    /// Steps spent in the current hold or level.
    pub held: u64,
    /// Pressure sums of the current and previous averaging block of the hold; in pressure mode
    /// the sum and count over the level's averaging window.
    pub block_sum: f64,
    pub block_n: u64,
    pub last_block_mean: Option<f64>,
    /// Pressure mode: the wall's velocity dR/dt (0 in speed mode).
    pub velocity: f64,
    /// Pressure mode: Σ R over the level's averaging window.
    pub r_sum: f64,
    /// Pressure mode: steps of the current level (or the approach) in which the wall's speed was
    /// capped at `wall.speed`.
    pub capped: u64,
}

/// The relaxed state at the end of a hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldResult {
    pub stage: usize,
    pub r_wall: f64,
    pub steps: u64,
    pub pressure: f64,
}

/// The relaxed state at the end of a pressure level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelResult {
    pub level: usize,
    /// The level's target, P* and absolute.
    pub p_star_target: f64,
    pub target: f64,
    pub steps: u64,
    /// Mean wall pressure and radius over the level's averaging window.
    pub pressure: f64,
    pub r_mean: f64,
    /// The radius at the level's last step.
    pub r_wall: f64,
    /// Steps of the level in which the wall's speed was capped.
    pub capped: u64,
    /// Whether this was the ramp's last level (the run is then finished).
    pub last: bool,
    /// With a level tolerance: the level reached its longest length without relaxing.
    pub unrelaxed: bool,
}

/// What happened in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepEvent {
    None,
    HoldStarted(usize),
    HoldEnded(HoldResult),
    Finished,
    LevelStarted(usize),
    LevelEnded(LevelResult),
}

/// A pressure-controlled wall that left its allowed range.
#[derive(Debug, Clone, PartialEq)]
pub enum WallFault {
    /// The wall fell to (or below) the radius at which D1 = 1.
    Collapsed {
        r: f64,
        r_min: f64,
        level: usize,
        p_star: f64,
    },
    /// The wall was pushed out beyond its start radius.
    Expanded {
        r: f64,
        r_max: f64,
        level: usize,
        p_star: f64,
    },
    /// The wall's radius or velocity is not finite.
    NonFinite { level: usize },
}

impl std::fmt::Display for WallFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WallFault::Collapsed { r, r_min, level, p_star } => write!(
                f,
                "the pressure-controlled wall fell to R = {r:.4}, at or below R = {r_min:.4} where D1 = 1, at level {level} (P* = {p_star}): the sheet did not hold the target pressure"
            ),
            WallFault::Expanded { r, r_max, level, p_star } => write!(
                f,
                "the pressure-controlled wall was pushed out to R = {r:.4}, beyond its start radius {r_max:.4}, at level {level} (P* = {p_star}): the sheet sprang back and threw the wall off"
            ),
            WallFault::NonFinite { level } => write!(
                f,
                "the pressure-controlled wall's radius became non-finite at level {level}"
            ),
        }
    }
}

/// A level's end on relaxation: after `level_steps`, a level whose window's mean wall pressure
/// is further than `tolerance` (relative) from the target gets another window, up to `max_steps`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relaxation {
    pub tolerance: f64,
    pub max_steps: u64,
}

/// The pressure-controlled wall of `wall.control = "pressure"` (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct PressureControl {
    /// Wall mass M and damping rate Γ.
    pub mass: f64,
    pub damping: f64,
    /// The ramp's targets as P* and as pressures, ascending.
    pub p_star: Vec<f64>,
    pub targets: Vec<f64>,
    pub level_steps: u64,
    pub average_steps: u64,
    /// With `wall.level_tolerance`: levels go on until relaxed (none: every level lasts
    /// `level_steps`).
    pub relax: Option<Relaxation>,
    /// The radius at which D1 = 1 and the start radius: the wall must stay in between.
    pub r_min: f64,
    pub r_max: f64,
}

impl PressureControl {
    /// The GJF coefficients (a, b) of the wall's damping at time step dt.
    fn coefficients(&self, dt: f64) -> (f64, f64) {
        let g = 0.5 * self.damping * dt;
        ((1.0 - g) / (1.0 + g), 1.0 / (1.0 + g))
    }

    /// The net force 4πR²(P_wall − P_target) on the wall at level `level`, from the beads'
    /// total normal force 4πR²·P_wall.
    fn force(&self, level: usize, r: f64, normal_force: f64) -> f64 {
        normal_force - 4.0 * PI * r * r * self.targets[level]
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Protocol {
    /// Speed mode: dR/dt of the compression. Pressure mode: the cap on |dR/dt|.
    pub speed: f64,
    pub dt: f64,
    pub holds: Vec<Hold>,
    /// The stop condition (none: a pressure ramp ends with its last level).
    pub stop: Option<Stop>,
    pub max_steps: Option<u64>,
    /// The pressure-controlled wall (`None`: speed mode).
    pub pressure: Option<PressureControl>,
}

impl Protocol {
    pub fn from_config(c: &Config) -> Self {
        let w = &c.wall;
        let pressure = (w.control == Some(WallControl::Pressure)).then(|| {
            let n = crate::config::bead_count(c.sheet.r0, c.h());
            let p_star = w.p_star_levels.clone().unwrap();
            PressureControl {
                mass: w.mass.unwrap(),
                damping: w.damping.unwrap(),
                targets: p_star.iter().map(|&p| c.pressure_of_p_star(p)).collect(),
                p_star,
                level_steps: w.level_steps.unwrap(),
                average_steps: w.level_average_steps.unwrap(),
                relax: w.level_tolerance.map(|tolerance| Relaxation {
                    tolerance,
                    max_steps: w.level_max_steps.unwrap(),
                }),
                r_min: crate::config::radius_for_d1(n, c.h(), 1.0),
                r_max: w.r_start.unwrap(),
            }
        });
        Protocol {
            pressure,
            speed: c.wall.speed.unwrap(),
            dt: c.dynamics.dt.unwrap(),
            holds: c
                .hold
                .iter()
                .map(|h| Hold {
                    r_wall: h.r_wall.unwrap(),
                    steps: h.steps,
                    ke_tol: h.ke_tol,
                    average_steps: h.average_steps.unwrap(),
                })
                .collect(),
            stop: c.stop_condition(),
            max_steps: c.stop.max_steps,
        }
    }

    pub fn initial(&self, r_start: f64) -> ProtocolState {
        ProtocolState {
            radius: r_start,
            phase: if self.pressure.is_some() {
                Phase::Approach
            } else {
                Phase::Compress
            },
            stage: 0,
            held: 0,
            block_sum: 0.0,
            block_n: 0,
            last_block_mean: None,
            velocity: 0.0,
            r_sum: 0.0,
            capped: 0,
        }
    }

    /// Pressure mode, before the force evaluation of the step: moves the wall from R_n to
    /// R_{n+1} and takes the first half of its velocity update, with `normal_force` the beads'
    /// total normal force on the wall at step n. Does nothing in speed mode or when finished.
    pub fn drift_wall(&self, s: &mut ProtocolState, normal_force: f64) -> Result<(), WallFault> {
        let Some(pc) = &self.pressure else {
            return Ok(());
        };
        if !matches!(s.phase, Phase::Approach | Phase::Level) {
            return Ok(());
        }
        let dt = self.dt;
        let (a, b) = pc.coefficients(dt);
        let level = s.stage;
        let acc = pc.force(level, s.radius, normal_force) / pc.mass;
        let mut dr = b * dt * (s.velocity + 0.5 * dt * acc);
        s.velocity = a * s.velocity + 0.5 * dt * a * acc;
        let lim = self.speed * dt;
        if dr.abs() > lim {
            let scale = lim / dr.abs();
            dr *= scale;
            s.velocity *= scale;
            s.capped += 1;
        }
        let r = s.radius + dr;
        let p_star = pc.p_star[level];
        if !(r.is_finite() && s.velocity.is_finite()) {
            return Err(WallFault::NonFinite { level });
        }
        if r <= pc.r_min {
            return Err(WallFault::Collapsed {
                r,
                r_min: pc.r_min,
                level,
                p_star,
            });
        }
        if r > pc.r_max {
            return Err(WallFault::Expanded {
                r,
                r_max: pc.r_max,
                level,
                p_star,
            });
        }
        s.radius = r;
        Ok(())
    }

    /// Pressure mode, after the force evaluation: the second half of the wall's velocity update
    /// with the new wall pressure `p` (normal force `normal_force`), then the level bookkeeping
    /// (start of level 0, averaging, end of a level, stop radius).
    pub fn kick_wall(&self, s: &mut ProtocolState, p: f64, normal_force: f64) -> StepEvent {
        let Some(pc) = &self.pressure else {
            return StepEvent::None;
        };
        if !matches!(s.phase, Phase::Approach | Phase::Level) {
            return StepEvent::None;
        }
        let acc = pc.force(s.stage, s.radius, normal_force) / pc.mass;
        s.velocity += 0.5 * self.dt * acc;
        let mut event = StepEvent::None;
        match s.phase {
            Phase::Approach => {
                if p >= APPROACH_FRACTION * pc.targets[0] {
                    s.phase = Phase::Level;
                    Self::reset_level(s);
                    event = StepEvent::LevelStarted(0);
                }
            }
            _ => {
                s.held += 1;
                if s.held > pc.level_steps - pc.average_steps {
                    s.block_sum += p;
                    s.r_sum += s.radius;
                    s.block_n += 1;
                }
                // The level's averaging windows end at level_steps and, while the level goes
                // on, every average_steps after.
                if s.held >= pc.level_steps
                    && (s.held - pc.level_steps).is_multiple_of(pc.average_steps)
                {
                    let level = s.stage;
                    let n = s.block_n as f64;
                    let pressure = s.block_sum / n;
                    let creeping = pc
                        .relax
                        .filter(|r| (pressure / pc.targets[level] - 1.0).abs() > r.tolerance);
                    if creeping.is_some_and(|r| s.held + pc.average_steps <= r.max_steps) {
                        // Still creeping in: one more window.
                        Self::reset_window(s);
                    } else {
                        let last = level + 1 == pc.targets.len();
                        event = StepEvent::LevelEnded(LevelResult {
                            level,
                            p_star_target: pc.p_star[level],
                            target: pc.targets[level],
                            steps: s.held,
                            pressure,
                            r_mean: s.r_sum / n,
                            r_wall: s.radius,
                            capped: s.capped,
                            last,
                            unrelaxed: creeping.is_some(),
                        });
                        // After the last level `stage` is one past the end: the ramp is done.
                        s.stage += 1;
                        Self::reset_level(s);
                        if last {
                            s.phase = Phase::Finished;
                        }
                    }
                }
            }
        }
        if let Some(Stop::Radius(rs)) = self.stop {
            if s.radius <= rs && s.phase != Phase::Finished {
                s.phase = Phase::Finished;
                if event == StepEvent::None {
                    event = StepEvent::Finished;
                }
            }
        }
        event
    }

    fn reset_level(s: &mut ProtocolState) {
        s.held = 0;
        s.capped = 0;
        Self::reset_window(s);
    }

    /// Empties the averaging window's sums.
    fn reset_window(s: &mut ProtocolState) {
        s.block_sum = 0.0;
        s.block_n = 0;
        s.r_sum = 0.0;
    }

    /// Pressure mode: the steps of the levels from `level` on at their least (`level_steps`
    /// each; a level that goes on past it moves the rest along).
    pub fn level_steps_from(&self, level: usize) -> Option<u64> {
        self.pressure
            .as_ref()
            .map(|pc| pc.targets.len().saturating_sub(level) as u64 * pc.level_steps)
    }

    /// Moves the wall for the step that ends at `step` (after the position update).
    /// `ke_per_bead` is the kinetic energy per bead of the previous step.
    pub fn advance(&self, s: &mut ProtocolState, step: u64, ke_per_bead: f64) -> StepEvent {
        let _ = step;
        match s.phase {
            Phase::Finished => StepEvent::Finished,
            Phase::Compress => {
                let mut r = s.radius - self.speed * self.dt;
                if let Some(h) = self.holds.get(s.stage) {
                    if r <= h.r_wall {
                        s.radius = h.r_wall;
                        s.phase = Phase::Hold;
                        s.held = 0;
                        s.block_sum = 0.0;
                        s.block_n = 0;
                        s.last_block_mean = None;
                        return StepEvent::HoldStarted(s.stage);
                    }
                }
                if let Some(Stop::Radius(rs)) = self.stop {
                    if r <= rs {
                        r = rs;
                        s.phase = Phase::Finished;
                        s.radius = r;
                        return StepEvent::Finished;
                    }
                }
                s.radius = r;
                StepEvent::None
            }
            Phase::Hold => {
                let h = self.holds[s.stage];
                s.held += 1;
                let relaxed = h.ke_tol.is_some_and(|t| ke_per_bead < t);
                if s.held >= h.steps || relaxed {
                    let res = HoldResult {
                        stage: s.stage,
                        r_wall: s.radius,
                        steps: s.held,
                        pressure: self.hold_pressure(s),
                    };
                    s.phase = Phase::Compress;
                    s.stage += 1;
                    return StepEvent::HoldEnded(res);
                }
                StepEvent::None
            }
            // Pressure mode moves the wall in `drift_wall` and `kick_wall`.
            Phase::Approach | Phase::Level => StepEvent::None,
        }
    }

    /// Records the pressure of a step spent in a hold (call after the forces are computed).
    pub fn record_pressure(&self, s: &mut ProtocolState, p: f64) {
        if s.phase != Phase::Hold {
            return;
        }
        let avg = self.holds[s.stage].average_steps;
        s.block_sum += p;
        s.block_n += 1;
        if s.block_n == avg {
            s.last_block_mean = Some(s.block_sum / avg as f64);
            s.block_sum = 0.0;
            s.block_n = 0;
        }
    }

    /// The relaxed pressure: the mean over the last complete block of `average_steps` steps,
    /// or over the steps so far when no block is complete.
    fn hold_pressure(&self, s: &ProtocolState) -> f64 {
        match s.last_block_mean {
            Some(p) => p,
            None if s.block_n > 0 => s.block_sum / s.block_n as f64,
            None => f64::NAN,
        }
    }

    /// Pressure mode: the most steps the approach can take, the wall moving at its speed limit
    /// from `r_start` to the radius where D1 = 1 (where it would stop the run). The approach
    /// ends where the ball holds the first target, which is not known before the run.
    pub fn approach_max_steps(&self, r_start: f64) -> Option<u64> {
        let pc = self.pressure.as_ref()?;
        Some(((r_start - pc.r_min).max(0.0) / (self.speed * self.dt)).ceil() as u64)
    }

    /// An estimate of the total number of steps: when the stop is a radius (speed mode), or the
    /// ramp's levels (pressure mode, without the approach: see [`Self::approach_max_steps`]).
    pub fn estimated_steps(&self, r_start: f64) -> Option<u64> {
        let hold_steps: u64 = self.holds.iter().map(|h| h.steps).sum();
        let by_radius = match (&self.pressure, self.stop) {
            (Some(_), _) => self.level_steps_from(0),
            (None, Some(Stop::Radius(r))) => {
                Some(((r_start - r) / (self.speed * self.dt)).ceil() as u64 + hold_steps)
            }
            (None, _) => None,
        };
        match (by_radius, self.max_steps) {
            (Some(a), Some(m)) => Some(a.min(m)),
            (a, m) => a.or(m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compress_hold_stop() {
        let p = Protocol {
            // 1/8 per step: exact in binary, so the radii below are exact.
            speed: 1.0,
            dt: 0.125,
            holds: vec![Hold {
                r_wall: 9.0,
                steps: 5,
                ke_tol: None,
                average_steps: 2,
            }],
            stop: Some(Stop::Radius(8.0)),
            max_steps: None,
            pressure: None,
        };
        let mut s = p.initial(10.0);
        let mut events = Vec::new();
        for step in 1..100 {
            let e = p.advance(&mut s, step, 1.0);
            p.record_pressure(&mut s, step as f64);
            if e != StepEvent::None {
                events.push((step, e));
            }
            if e == StepEvent::Finished {
                break;
            }
        }
        assert_eq!(events[0], (8, StepEvent::HoldStarted(0)));
        // Hold steps 9..=13; pressures recorded at steps 8..=12 in blocks of 2: the last
        // complete block is (10 + 11)/2.
        match events[1] {
            (13, StepEvent::HoldEnded(r)) => {
                assert_eq!(r.r_wall, 9.0);
                assert_eq!(r.pressure, 10.5);
            }
            e => panic!("{e:?}"),
        }
        assert_eq!(events[2], (21, StepEvent::Finished));
        assert!((s.radius - 8.0).abs() < 1e-12);
    }
}

#[cfg(test)]
mod pressure_tests {
    use super::*;

    /// A pressure protocol of two levels on a model "ball": the beads' normal force on the wall
    /// is K·(R_c − R) inside the contact radius R_c, zero outside.
    fn protocol(targets: Vec<f64>, stop: Option<Stop>) -> Protocol {
        Protocol {
            speed: 0.5,
            dt: 0.01,
            holds: vec![],
            stop,
            max_steps: None,
            pressure: Some(PressureControl {
                mass: 10.0,
                damping: 20.0,
                p_star: targets.iter().map(|t| t / 100.0).collect(),
                targets,
                level_steps: 4000,
                average_steps: 1000,
                relax: None,
                r_min: 1.0,
                r_max: 12.0,
            }),
        }
    }

    fn ball(r: f64) -> f64 {
        let (k, rc) = (1.0e4, 8.0);
        if r < rc {
            k * (rc - r)
        } else {
            0.0
        }
    }

    /// A ball that creeps: its contact radius shrinks as 7 + exp(−step/3000), so the wall, held
    /// back by its damping, lags behind it and presses less than the target while it follows.
    fn creeping_ball(r: f64, step: u64) -> f64 {
        let rc = 7.0 + (-(step as f64) / 3000.0).exp();
        if r < rc {
            1.0e4 * (rc - r)
        } else {
            0.0
        }
    }

    /// Runs until finished; returns the events with their steps, and the trajectory of R.
    fn run(p: &Protocol) -> (Vec<(u64, StepEvent)>, Vec<f64>) {
        run_with(p, |r, _| ball(r))
    }

    /// As [`run`], with the beads' normal force `force(R, step)`.
    fn run_with(
        p: &Protocol,
        force: impl Fn(f64, u64) -> f64,
    ) -> (Vec<(u64, StepEvent)>, Vec<f64>) {
        let mut s = p.initial(10.0);
        let mut events = Vec::new();
        let mut rs = vec![s.radius];
        for step in 1..100_000 {
            let f0 = force(s.radius, step - 1);
            p.drift_wall(&mut s, f0).unwrap();
            let (f, r) = (force(s.radius, step), s.radius);
            let e = p.kick_wall(&mut s, f / (4.0 * PI * r * r), f);
            rs.push(s.radius);
            if e != StepEvent::None {
                events.push((step, e));
            }
            if s.phase == Phase::Finished {
                break;
            }
        }
        (events, rs)
    }

    /// The wall approaches at its speed limit, stops where the ball's pressure is the target,
    /// holds it at each level, and moves in between levels.
    #[test]
    fn levels_reach_their_equilibrium_radius() {
        let p = protocol(vec![100.0, 300.0], None);
        let (events, rs) = run(&p);
        // The approach is capped: the first steps move by exactly speed·dt.
        assert!((rs[0] - rs[1] - 0.5 * 0.01).abs() < 1e-12);
        assert!(matches!(events[0], (_, StepEvent::LevelStarted(0))));
        let ends: Vec<LevelResult> = events
            .iter()
            .filter_map(|(_, e)| match e {
                StepEvent::LevelEnded(l) => Some(*l),
                _ => None,
            })
            .collect();
        assert_eq!(ends.len(), 2);
        assert!(ends[1].last && !ends[0].last);
        // The start of level 0 plus 4000 steps, then 4000 more.
        let start = events[0].0;
        assert_eq!(events[1].0, start + 4000);
        assert_eq!(events[2].0, start + 8000);
        for l in &ends {
            // Equilibrium: K(R_c − R) = 4πR²·P_t.
            let mut r = 8.0;
            for _ in 0..100 {
                let g = 1.0e4 * (8.0 - r) - 4.0 * PI * r * r * l.target;
                let dg = -1.0e4 - 8.0 * PI * r * l.target;
                r -= g / dg;
            }
            assert!((l.r_mean - r).abs() < 1e-6, "{} vs {r}", l.r_mean);
            assert!((l.pressure / l.target - 1.0).abs() < 1e-6, "{l:?}");
            assert_eq!(l.steps, 4000);
        }
        assert!(ends[1].r_mean < ends[0].r_mean);
    }

    fn level_ends(events: &[(u64, StepEvent)]) -> Vec<LevelResult> {
        events
            .iter()
            .filter_map(|(_, e)| match e {
                StepEvent::LevelEnded(l) => Some(*l),
                _ => None,
            })
            .collect()
    }

    /// With a level tolerance a level goes on, one averaging window at a time, while the creep
    /// keeps its mean wall pressure off the target, and ends with the first window within it;
    /// without one every level ends after level_steps; at level_max_steps it ends unrelaxed.
    #[test]
    fn a_level_tolerance_waits_for_the_creep() {
        let with = |tolerance: Option<f64>, max_level_steps: u64| {
            let mut p = protocol(vec![1.0, 3.0], None);
            let pc = p.pressure.as_mut().unwrap();
            pc.relax = tolerance.map(|tolerance| Relaxation {
                tolerance,
                max_steps: max_level_steps,
            });
            p
        };
        let fixed = level_ends(&run_with(&with(None, 4000), creeping_ball).0);
        assert!(fixed.iter().all(|l| l.steps == 4000 && !l.unrelaxed));
        let off = |l: &LevelResult| (l.pressure / l.target - 1.0).abs();
        let tol = off(&fixed[0]) / 2.0;
        assert!(
            tol > 1e-5,
            "the creep shows in the first level: {}",
            off(&fixed[0])
        );
        let waited = level_ends(&run_with(&with(Some(tol), 40_000), creeping_ball).0);
        assert_eq!(waited.len(), 2);
        assert!(waited[0].steps > 4000, "{:?}", waited[0]);
        for l in &waited {
            assert_eq!((l.steps - 4000) % 1000, 0);
            assert!(!l.unrelaxed && off(l) <= tol, "{l:?}");
        }
        let longest = level_ends(&run_with(&with(Some(1e-12), 6000), creeping_ball).0);
        assert!(longest.iter().all(|l| l.steps == 6000 && l.unrelaxed));
        // No tolerance, or one met at once, is the fixed level.
        let loose = level_ends(&run_with(&with(Some(0.5), 40_000), creeping_ball).0);
        assert_eq!(loose, fixed);
    }

    /// The approach's bound: the wall at its speed limit from the start to the D1 = 1 radius; the
    /// levels are counted apart; speed mode has no approach.
    #[test]
    fn approach_bound_and_level_count() {
        let p = protocol(vec![100.0, 300.0], None);
        // (11 − 1) / (0.5 · 0.01) = 2000 steps.
        assert_eq!(p.approach_max_steps(11.0), Some(2000));
        assert_eq!(p.estimated_steps(11.0), Some(8000));
        let speed = Protocol {
            pressure: None,
            ..protocol(vec![100.0], Some(Stop::Radius(10.0)))
        };
        assert_eq!(speed.approach_max_steps(11.0), None);
        assert_eq!(speed.estimated_steps(11.0), Some(200));
    }

    /// A stop radius ends the ramp early.
    #[test]
    fn a_stop_radius_ends_the_ramp() {
        let p = protocol(vec![100.0, 300.0, 1000.0], Some(Stop::Radius(7.9)));
        let (events, rs) = run(&p);
        assert_eq!(events.last().unwrap().1, StepEvent::Finished);
        assert!(*rs.last().unwrap() <= 7.9 && rs[rs.len() - 2] > 7.9);
    }

    #[test]
    fn a_wall_out_of_range_is_a_fault() {
        let p = protocol(vec![100.0], None);
        // Pushed far in, beyond D1 = 1: at r_min = 1 with the target pulling and no ball.
        let mut s = p.initial(1.001);
        s.phase = Phase::Level;
        s.velocity = -0.4;
        assert!(matches!(
            p.drift_wall(&mut s, 0.0),
            Err(WallFault::Collapsed { level: 0, .. })
        ));
        // Thrown out beyond the start radius by a huge force.
        let mut s = p.initial(11.999);
        s.velocity = 0.4;
        assert!(matches!(
            p.drift_wall(&mut s, 1e9),
            Err(WallFault::Expanded { .. })
        ));
        let mut s = p.initial(5.0);
        assert!(matches!(
            p.drift_wall(&mut s, f64::NAN),
            Err(WallFault::NonFinite { .. })
        ));
    }
}
