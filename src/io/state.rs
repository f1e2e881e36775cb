//! The crumple state file: one binary format for checkpoints and snapshots.
//!
//! Layout (version 4, all little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `CRUMPLE\0` |
//! | 4 | version (u32) = 4 |
//! | 4 | kind (u32): 0 checkpoint, 1 snapshot |
//! | 32 | SHA-256 of the physics part of the resolved config |
//! | 8 | step (u64) |
//! | 8 | N beads (u64) |
//! | 8 | M plastic hinges (u64; 0 for an elastic sheet) |
//! | 8 | wall radius (f64) |
//! | 4 + 4 | protocol phase (u32: 0 compress, 1 hold, 2 finished, 3 approach, 4 level), stage (u32: hold or level index) |
//! | 8 + 8 + 8 + 8 | steps held (u64), block pressure sum (f64), block count (u64), last block mean (f64, NaN if none) |
//! | 8 + 8 | thermo window: pressure sum (f64), steps (u64) |
//! | 24·N | positions x, y, z (f64) in bead order |
//! | 24·N | velocities |
//! | 8·M | plastic rest angles θ_p (f64), hinge order of the topology |
//! | 8·M | current yield angles φ_c (f64) |
//! | 8 + 8 + 8 | pressure-controlled wall: velocity dR/dt (f64), radius sum of the level's averaging window (f64), capped steps of the level (u64); 0 in speed mode |
//! | 8 | bead-steps slowed by the displacement limit in the thermo window (u64) |
//! | 8 + 8 + 8 | energy accounting since step 0: w_wall, q_bath, q_limit (f64; NaN: unknown) |
//! | 8 + 8 + 8 | the clock: time t0 (f64) at step s0 (u64) and the time step dt (f64) since, t = t0 + (step − s0)·dt |
//! | 32 | SHA-256 of everything above |
//!
//! The fields new in version 3 follow the plastic state, so the positions stay at byte 136;
//! version 4 adds the clock at the end (an adaptive dt changes during a run). **Version 3**
//! files are read too, their clock taken as t = step·dt with the config's dt.
//! **Version 2** files (the layout without those 56 bytes, speed-controlled walls only) are
//! read too: the wall velocity, the level sums and the window's limited count read as 0, and
//! the energy accounting as NaN — the work and heat before the resume are unknown, so the
//! `w_wall`, `q_bath`, `q_limit` columns of a run resumed from a version-2 checkpoint stay NaN
//! (NaN + x = NaN) rather than silently counting from the resume.
//!
//! There is no random-generator state to store: the Langevin noise is counter-based, keyed by
//! (seed, step, bead) (`crate::rng`), so the step is the generator's counter and the seed is part
//! of the config hash. A resume refuses a file whose version or config hash differs.
//!
//! From numpy: `np.frombuffer(b, '<f8', count=3*N, offset=136).reshape(N, 3)` are the positions.

use crate::integrate::{Phase, ProtocolState, SimClock};
use crate::run::EnergyLedger;
use crate::Vec3;
use sha2::{Digest, Sha256};
use std::path::Path;

pub const MAGIC: &[u8; 8] = b"CRUMPLE\0";
/// 4: the clock. 3: the pressure-controlled wall's state, the energy accounting and the
/// window's limited count after the plastic state. 2: hinges in strip-block order (version 1
/// files list θ_p in the older colour order).
pub const VERSION: u32 = 4;
/// The older versions still read.
pub const VERSION_3: u32 = 3;
pub const VERSION_2: u32 = 2;
/// Byte offset of the positions.
pub const HEADER_BYTES: usize = 136;
/// Bytes of the version-3 fields after the plastic state.
pub const TRAILER_BYTES: usize = 56;
/// Bytes of the version-4 clock after them.
pub const CLOCK_BYTES: usize = 24;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Checkpoint,
    Snapshot,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SavedState {
    pub kind: Kind,
    pub config_hash: [u8; 32],
    pub step: u64,
    pub protocol: ProtocolState,
    pub window_sum: f64,
    pub window_n: u64,
    /// Bead-steps slowed by the displacement limit since the last thermo row.
    pub window_limited: u64,
    /// Work and heat since step 0 (NaN when read from a version-2 file).
    pub ledger: EnergyLedger,
    /// The run's clock (`None` when read from a version-2 or 3 file: t = step·dt).
    pub clock: Option<SimClock>,
    pub x: Vec<Vec3>,
    pub v: Vec<Vec3>,
    pub theta_p: Vec<f64>,
    pub yield_now: Vec<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum StateError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: not a crumple state file (bad magic)")]
    Magic { path: String },
    #[error(
        "{path}: state file version {found}, this crumple reads versions {VERSION_2} to {VERSION}"
    )]
    Version { path: String, found: u32 },
    #[error("{path}: truncated or corrupt (size or checksum mismatch)")]
    Corrupt { path: String },
    /// Whole and intact, but holding a value no state can have (a NaN position, a negative
    /// radius): written by a run that had already failed, or edited.
    #[error("{path}: {msg}; the file holds no usable state (written by a run that had already failed, or edited)")]
    Value { path: String, msg: String },
}

struct W(Vec<u8>);
impl W {
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
}

struct R<'a>(&'a [u8], usize);
impl R<'_> {
    fn take<const K: usize>(&mut self) -> Option<[u8; K]> {
        let s = self.0.get(self.1..self.1 + K)?;
        self.1 += K;
        s.try_into().ok()
    }
    fn u32(&mut self) -> Option<u32> {
        self.take().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Option<u64> {
        self.take().map(u64::from_le_bytes)
    }
    fn f64(&mut self) -> Option<f64> {
        self.take().map(f64::from_le_bytes)
    }
}

impl SavedState {
    pub fn to_bytes(&self) -> Vec<u8> {
        let n = self.x.len();
        let m = self.theta_p.len();
        let mut w = W(Vec::with_capacity(
            HEADER_BYTES + 48 * n + 16 * m + TRAILER_BYTES + CLOCK_BYTES + 32,
        ));
        w.0.extend_from_slice(MAGIC);
        w.u32(VERSION);
        w.u32(match self.kind {
            Kind::Checkpoint => 0,
            Kind::Snapshot => 1,
        });
        w.0.extend_from_slice(&self.config_hash);
        w.u64(self.step);
        w.u64(n as u64);
        w.u64(m as u64);
        let p = &self.protocol;
        w.f64(p.radius);
        w.u32(match p.phase {
            Phase::Compress => 0,
            Phase::Hold => 1,
            Phase::Finished => 2,
            Phase::Approach => 3,
            Phase::Level => 4,
        });
        w.u32(p.stage as u32);
        w.u64(p.held);
        w.f64(p.block_sum);
        w.u64(p.block_n);
        w.f64(p.last_block_mean.unwrap_or(f64::NAN));
        w.f64(self.window_sum);
        w.u64(self.window_n);
        debug_assert_eq!(w.0.len(), HEADER_BYTES);
        for a in [&self.x, &self.v] {
            for q in a.iter() {
                w.f64(q.x);
                w.f64(q.y);
                w.f64(q.z);
            }
        }
        for a in [&self.theta_p, &self.yield_now] {
            for &q in a.iter() {
                w.f64(q);
            }
        }
        w.f64(p.velocity);
        w.f64(p.r_sum);
        w.u64(p.capped);
        w.u64(self.window_limited);
        w.f64(self.ledger.w_wall);
        w.f64(self.ledger.q_bath);
        w.f64(self.ledger.q_limit);
        let c = self.clock.unwrap_or(SimClock {
            t0: f64::NAN,
            s0: 0,
            dt: f64::NAN,
        });
        w.f64(c.t0);
        w.u64(c.s0);
        w.f64(c.dt);
        let digest = Sha256::digest(&w.0);
        w.0.extend_from_slice(&digest);
        w.0
    }

    /// The version-2 layout of this state (what crumple wrote before version 3, for older
    /// readers and the compatibility tests); `None` for a pressure-mode phase, which version 2
    /// cannot hold. The version-3 fields are dropped.
    pub fn to_version_2_bytes(&self) -> Option<Vec<u8>> {
        if matches!(self.protocol.phase, Phase::Approach | Phase::Level) {
            return None;
        }
        let b = self.to_bytes();
        let mut body = b[..b.len() - 32 - CLOCK_BYTES - TRAILER_BYTES].to_vec();
        body[8..12].copy_from_slice(&VERSION_2.to_le_bytes());
        let digest = Sha256::digest(&body);
        body.extend_from_slice(&digest);
        Some(body)
    }

    pub fn from_bytes(b: &[u8], path: &str) -> Result<Self, StateError> {
        let corrupt = || StateError::Corrupt { path: path.into() };
        if b.len() < 16 || &b[..8] != MAGIC {
            return Err(StateError::Magic { path: path.into() });
        }
        let mut r = R(b, 8);
        let version = r.u32().ok_or_else(corrupt)?;
        if ![VERSION, VERSION_3, VERSION_2].contains(&version) {
            return Err(StateError::Version {
                path: path.into(),
                found: version,
            });
        }
        if b.len() < HEADER_BYTES + 32 {
            return Err(corrupt());
        }
        let (body, digest) = b.split_at(b.len() - 32);
        if Sha256::digest(body).as_slice() != digest {
            return Err(corrupt());
        }
        let mut read = || -> Option<SavedState> {
            let kind = match r.u32()? {
                0 => Kind::Checkpoint,
                1 => Kind::Snapshot,
                _ => return None,
            };
            let config_hash = r.take::<32>()?;
            let step = r.u64()?;
            let n = r.u64()? as usize;
            let m = r.u64()? as usize;
            let trailer = match version {
                VERSION => TRAILER_BYTES + CLOCK_BYTES,
                VERSION_3 => TRAILER_BYTES,
                _ => 0,
            };
            // Checked: the counts are the file's, and may be anything.
            let want = n
                .checked_mul(48)
                .zip(m.checked_mul(16))
                .and_then(|(a, b)| a.checked_add(b))
                .and_then(|a| a.checked_add(HEADER_BYTES + trailer));
            if want != Some(body.len()) {
                return None;
            }
            let radius = r.f64()?;
            let phase = match r.u32()? {
                0 => Phase::Compress,
                1 => Phase::Hold,
                2 => Phase::Finished,
                3 if version != VERSION_2 => Phase::Approach,
                4 if version != VERSION_2 => Phase::Level,
                _ => return None,
            };
            let stage = r.u32()? as usize;
            let held = r.u64()?;
            let block_sum = r.f64()?;
            let block_n = r.u64()?;
            let lbm = r.f64()?;
            let window_sum = r.f64()?;
            let window_n = r.u64()?;
            let mut vecs = |k: usize| -> Option<Vec<Vec3>> {
                (0..k)
                    .map(|_| Some(Vec3::new(r.f64()?, r.f64()?, r.f64()?)))
                    .collect()
            };
            let x = vecs(n)?;
            let v = vecs(n)?;
            let theta_p = (0..m).map(|_| r.f64()).collect::<Option<Vec<_>>>()?;
            let yield_now = (0..m).map(|_| r.f64()).collect::<Option<Vec<_>>>()?;
            let (velocity, r_sum, capped, window_limited, ledger) = if version != VERSION_2 {
                (
                    r.f64()?,
                    r.f64()?,
                    r.u64()?,
                    r.u64()?,
                    EnergyLedger {
                        w_wall: r.f64()?,
                        q_bath: r.f64()?,
                        q_limit: r.f64()?,
                    },
                )
            } else {
                (0.0, 0.0, 0, 0, EnergyLedger::unknown())
            };
            let clock = if version == VERSION {
                let c = SimClock {
                    t0: r.f64()?,
                    s0: r.u64()?,
                    dt: r.f64()?,
                };
                (c.dt.is_finite() && c.s0 <= step).then_some(c)
            } else {
                None
            };
            Some(SavedState {
                kind,
                config_hash,
                step,
                protocol: ProtocolState {
                    radius,
                    phase,
                    stage,
                    held,
                    block_sum,
                    block_n,
                    last_block_mean: (!lbm.is_nan()).then_some(lbm),
                    velocity,
                    r_sum,
                    capped,
                },
                window_sum,
                window_n,
                window_limited,
                ledger,
                clock,
                x,
                v,
                theta_p,
                yield_now,
            })
        };
        let s = read().ok_or_else(corrupt)?;
        s.check_values().map_err(|msg| StateError::Value {
            path: path.into(),
            msg,
        })?;
        Ok(s)
    }

    /// An error naming the first field that holds a value no state can have: a position,
    /// velocity or plastic angle that is not finite, a wall radius that is not positive and
    /// finite, a protocol or window sum that is not finite, an infinite energy account (NaN
    /// there is "unknown", as a version-2 file reads).
    pub fn check_values(&self) -> Result<(), String> {
        let num = crate::numfmt::num;
        let p = &self.protocol;
        if !(p.radius.is_finite() && p.radius > 0.0) {
            return Err(format!(
                "the wall radius is {}, not a positive finite number",
                num(p.radius)
            ));
        }
        for (name, a) in [("position", &self.x), ("velocity", &self.v)] {
            if let Some(k) = a.iter().position(|q| !q.is_finite()) {
                let q = a[k];
                return Err(format!(
                    "bead {k}'s {name} is not finite ({}, {}, {})",
                    num(q.x),
                    num(q.y),
                    num(q.z)
                ));
            }
        }
        for (name, a) in [
            ("plastic rest angle", &self.theta_p),
            ("yield angle", &self.yield_now),
        ] {
            if let Some(k) = a.iter().position(|q| !q.is_finite()) {
                return Err(format!("hinge {k}'s {name} is {}, not finite", num(a[k])));
            }
        }
        for (name, v) in [
            ("the wall's velocity", p.velocity),
            ("the level's radius sum", p.r_sum),
            ("the hold's pressure sum", p.block_sum),
            ("the thermo window's pressure sum", self.window_sum),
        ] {
            if !v.is_finite() {
                return Err(format!("{name} is {}, not finite", num(v)));
            }
        }
        let l = &self.ledger;
        for (name, v) in [
            ("w_wall", l.w_wall),
            ("q_bath", l.q_bath),
            ("q_limit", l.q_limit),
            (
                "the last hold block's mean pressure",
                p.last_block_mean.unwrap_or(0.0),
            ),
        ] {
            if v.is_infinite() {
                return Err(format!("{name} is {}", num(v)));
            }
        }
        if let Some(c) = self.clock {
            if !(c.t0.is_finite() && c.dt > 0.0 && c.dt.is_finite()) {
                return Err(format!(
                    "the clock (t0 = {}, dt = {}) is not finite and positive",
                    num(c.t0),
                    num(c.dt)
                ));
            }
        }
        Ok(())
    }

    pub fn read(path: &Path) -> Result<Self, StateError> {
        let p = path.display().to_string();
        let b = super::read_capped(path, super::limits::STATE, "a state").map_err(|source| {
            StateError::Io {
                path: p.clone(),
                source,
            }
        })?;
        Self::from_bytes(&b, &p)
    }

    pub fn write(&self, path: &Path) -> Result<(), StateError> {
        super::write_atomic(path, &self.to_bytes()).map_err(|source| StateError::Io {
            path: path.display().to_string(),
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> SavedState {
        SavedState {
            kind: Kind::Checkpoint,
            config_hash: [7; 32],
            step: 1234,
            protocol: ProtocolState {
                radius: 12.5,
                phase: Phase::Hold,
                stage: 2,
                held: 17,
                block_sum: 3.25,
                block_n: 4,
                last_block_mean: None,
                velocity: -0.0625,
                r_sum: 99.5,
                capped: 3,
            },
            window_sum: 0.5,
            window_n: 9,
            window_limited: 11,
            ledger: EnergyLedger {
                w_wall: 12.0,
                q_bath: 3.5,
                q_limit: 0.25,
            },
            clock: Some(SimClock {
                t0: 2.5,
                s0: 1200,
                dt: 0.0019,
            }),
            x: vec![
                Vec3::new(1.0, -2.0, 0.125),
                Vec3::new(f64::MIN_POSITIVE, 3.0, 4.0),
            ],
            v: vec![Vec3::new(0.1, 0.2, 0.3), Vec3::ZERO],
            theta_p: vec![0.01, -0.02, 0.03],
            yield_now: vec![0.2, 0.3, 0.4],
        }
    }

    #[test]
    fn round_trip_and_offsets() {
        let s = sample();
        let b = s.to_bytes();
        assert_eq!(SavedState::from_bytes(&b, "t").unwrap(), s);
        let x0 = f64::from_le_bytes(b[HEADER_BYTES..HEADER_BYTES + 8].try_into().unwrap());
        assert_eq!(x0, 1.0);
    }

    fn version_2_bytes(s: &SavedState) -> Vec<u8> {
        s.to_version_2_bytes()
            .unwrap_or_else(|| s.to_bytes()[..HEADER_BYTES].to_vec())
    }

    #[test]
    fn version_2_files_are_read_with_unknown_accounting() {
        let mut s = sample();
        s.protocol.phase = Phase::Compress;
        let old = SavedState::from_bytes(&version_2_bytes(&s), "t").unwrap();
        assert_eq!(old.x, s.x);
        assert_eq!(old.v, s.v);
        assert_eq!(old.theta_p, s.theta_p);
        assert_eq!(old.yield_now, s.yield_now);
        assert_eq!(old.step, s.step);
        assert_eq!(old.protocol.radius, s.protocol.radius);
        assert_eq!(old.protocol.held, s.protocol.held);
        assert_eq!(old.window_sum, s.window_sum);
        assert_eq!(
            (
                old.protocol.velocity,
                old.protocol.r_sum,
                old.protocol.capped
            ),
            (0.0, 0.0, 0)
        );
        assert_eq!(old.window_limited, 0);
        assert!(
            old.ledger.w_wall.is_nan() && old.ledger.q_bath.is_nan() && old.ledger.q_limit.is_nan()
        );
        // A version-2 file cannot hold the pressure mode's phases.
        let mut p = sample();
        p.protocol.phase = Phase::Level;
        assert!(SavedState::from_bytes(&version_2_bytes(&p), "t").is_err());
        assert_eq!(old.clock, None);
        // Written again, it is a current file with the positions at the same offset.
        let b = old.to_bytes();
        assert_eq!(u32::from_le_bytes(b[8..12].try_into().unwrap()), VERSION);
        let x0 = f64::from_le_bytes(b[HEADER_BYTES..HEADER_BYTES + 8].try_into().unwrap());
        assert_eq!(x0, 1.0);
    }

    #[test]
    fn version_3_files_are_read_without_a_clock() {
        let s = sample();
        let b = s.to_bytes();
        let mut body = b[..b.len() - 32 - CLOCK_BYTES].to_vec();
        body[8..12].copy_from_slice(&VERSION_3.to_le_bytes());
        let digest = Sha256::digest(&body);
        body.extend_from_slice(&digest);
        let old = SavedState::from_bytes(&body, "t").unwrap();
        assert_eq!(old.clock, None);
        assert_eq!(
            SavedState {
                clock: s.clock,
                ..old
            },
            s
        );
    }

    #[test]
    fn huge_counts_are_corrupt_not_an_overflow() {
        let b = sample().to_bytes();
        let mut body = b[..b.len() - 32].to_vec();
        // N = 2^60 beads: 48·N overflows.
        body[56..64].copy_from_slice(&(1u64 << 60).to_le_bytes());
        let digest = Sha256::digest(&body);
        body.extend_from_slice(&digest);
        assert!(matches!(
            SavedState::from_bytes(&body, "t"),
            Err(StateError::Corrupt { .. })
        ));
    }

    #[test]
    fn truncation_and_corruption_are_detected() {
        let b = sample().to_bytes();
        for cut in [10, 100, b.len() - 1] {
            assert!(SavedState::from_bytes(&b[..cut], "t").is_err());
        }
        let mut c = b.clone();
        c[200] ^= 1;
        assert!(matches!(
            SavedState::from_bytes(&c, "t"),
            Err(StateError::Corrupt { .. })
        ));
        let mut v = b;
        v[8] = 9;
        assert!(matches!(
            SavedState::from_bytes(&v, "t"),
            Err(StateError::Version { found: 9, .. })
        ));
    }
}
