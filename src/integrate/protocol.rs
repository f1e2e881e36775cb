//! The compression protocol: the wall shrinks at constant speed from its start radius, stops at
//! listed hold radii to relax (for a number of steps, or until the kinetic energy per bead falls
//! below a tolerance) recording the relaxed pressure, and ends at the stop condition.
//!
//! The protocol is a small state machine, advanced once per step after the position update; its
//! state is part of every checkpoint.

use crate::config::{Config, Stop};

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
}

/// Everything about the protocol that changes during a run (saved in checkpoints).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProtocolState {
    pub radius: f64,
    pub phase: Phase,
    /// Index of the next (or current, in a hold) hold stage.
    pub stage: usize,
    /// Steps spent in the current hold.
    pub held: u64,
    /// Pressure sums of the current and previous averaging block of the hold.
    pub block_sum: f64,
    pub block_n: u64,
    pub last_block_mean: Option<f64>,
}

/// The relaxed state at the end of a hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldResult {
    pub stage: usize,
    pub r_wall: f64,
    pub steps: u64,
    pub pressure: f64,
}

/// What happened in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepEvent {
    None,
    HoldStarted(usize),
    HoldEnded(HoldResult),
    Finished,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Protocol {
    pub speed: f64,
    pub dt: f64,
    pub holds: Vec<Hold>,
    pub stop: Stop,
    pub max_steps: Option<u64>,
}

impl Protocol {
    pub fn from_config(c: &Config) -> Self {
        Protocol {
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
            stop: c.stop(),
            max_steps: c.stop.max_steps,
        }
    }

    pub fn initial(&self, r_start: f64) -> ProtocolState {
        ProtocolState {
            radius: r_start,
            phase: Phase::Compress,
            stage: 0,
            held: 0,
            block_sum: 0.0,
            block_n: 0,
            last_block_mean: None,
        }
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
                if let Stop::Radius(rs) = self.stop {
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

    /// An estimate of the total number of steps, when the stop is a radius.
    pub fn estimated_steps(&self, r_start: f64) -> Option<u64> {
        let hold_steps: u64 = self.holds.iter().map(|h| h.steps).sum();
        let by_radius = match self.stop {
            Stop::Radius(r) => {
                Some(((r_start - r) / (self.speed * self.dt)).ceil() as u64 + hold_steps)
            }
            Stop::PStar(_) => None,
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
            stop: Stop::Radius(8.0),
            max_steps: None,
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
