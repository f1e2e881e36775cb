//! One light way to read a state of the sheet from any file crumple knows, without building a
//! simulation: crumple's state files (checkpoints and snapshots), LAMMPS data files and
//! `dump custom` trajectories, and the GSD trajectories crumple writes. The kind is told apart
//! by the file's first bytes, not its name.
//!
//! LAMMPS atom ids map to beads as crumple's export writes them: id = bead index + 1, so a file
//! must hold ids 1…N (any order). A GSD frame's positions are float32 (the format's), so a
//! state read from GSD carries about 7 significant digits; GSD frames carry no velocities and
//! no per-hinge plastic rest angles.
//!
//! The reader checks the file against itself; whether its bead count fits a given sheet is
//! [`LoadedState::check_beads`]'s job, for the caller that knows the sheet.

use crate::io::gsd::{GsdError, GsdReader, MAGIC as GSD_MAGIC};
use crate::io::lammps_read::{read_data, read_dump_frame, LammpsError};
use crate::io::state::{SavedState, StateError, MAGIC};
use crate::sheet::Topology;
use crate::Vec3;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error(transparent)]
    State(#[from] StateError),
    #[error(transparent)]
    Lammps(#[from] LammpsError),
    #[error(transparent)]
    Gsd(#[from] GsdError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {reason}")]
    Mismatch { path: PathBuf, reason: String },
}

/// Where a state came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    CrumpleState,
    LammpsData,
    LammpsDump,
    Gsd,
}

/// A state of the sheet, in bead order.
#[derive(Debug, Clone)]
pub struct LoadedState {
    pub source: Source,
    pub step: u64,
    pub x: Vec<Vec3>,
    pub v: Option<Vec<Vec3>>,
    /// Plastic rest angles per hinge, when the file carries them (crumple states of plastic runs).
    pub theta_p: Option<Vec<f64>>,
    pub yield_now: Option<Vec<f64>>,
    /// The wall radius stored with the state (crumple states and GSD frames).
    pub r_wall: Option<f64>,
    /// The state's config hash (crumple states only).
    pub config_hash: Option<[u8; 32]>,
    /// The topology a LAMMPS data file declares (atom ids, with their line numbers).
    pub topology: Option<FileTopology>,
}

/// The Bonds, Angles and Dihedrals of a LAMMPS data file: atom ids and line numbers.
#[derive(Debug, Clone, Default)]
pub struct FileTopology {
    pub bonds: Vec<([u64; 2], usize)>,
    pub angles: Vec<([u64; 3], usize)>,
    pub dihedrals: Vec<([u64; 4], usize)>,
}

impl LoadedState {
    /// An error naming `path` and the line unless the topology the file declares (a LAMMPS
    /// data file's Bonds, Angles and Dihedrals; other files declare none) is the sheet's:
    /// every bond one of the lattice's bonds, none twice, all of them there when the file has
    /// any; every angle two lattice bonds a–b–c; every dihedral one of the sheet's hinges
    /// (either orientation; a plastic hinge may have several), each hinge in one when the file
    /// has any. Atom ids are beads + 1 ([`load_state`] has checked them).
    pub fn check_topology(&self, topo: &Topology, path: &Path) -> Result<(), LoadError> {
        use std::collections::{HashMap, HashSet};
        let Some(t) = &self.topology else {
            return Ok(());
        };
        let bad = |line: usize, what: String| LoadError::Mismatch {
            path: path.to_owned(),
            reason: format!(
                "line {line}: {what} (the file's topology is not the sheet's: is it of another \
                 sheet, or are its atom ids not crumple's bead + 1?)"
            ),
        };
        let key = |a: u64, b: u64| (a.min(b), a.max(b));
        let lattice: HashSet<(u64, u64)> = topo
            .bonds
            .iter()
            .map(|&[a, b]| key(a as u64 + 1, b as u64 + 1))
            .collect();
        let mut seen: HashMap<(u64, u64), usize> = HashMap::new();
        for &([a, b], line) in &t.bonds {
            if a == b {
                return Err(bad(line, format!("Bonds: atom {a} is bonded to itself")));
            }
            if !lattice.contains(&key(a, b)) {
                return Err(bad(
                    line,
                    format!("Bonds: atoms {a} and {b} are not neighbours on the sheet's lattice"),
                ));
            }
            if let Some(first) = seen.insert(key(a, b), line) {
                return Err(bad(
                    line,
                    format!("Bonds: a second bond between atoms {a} and {b} (the first is on line {first})"),
                ));
            }
        }
        if !t.bonds.is_empty() && t.bonds.len() != lattice.len() {
            let missing = topo
                .bonds
                .iter()
                .map(|&[a, b]| key(a as u64 + 1, b as u64 + 1))
                .find(|k| !seen.contains_key(k))
                .unwrap_or((0, 0));
            return Err(LoadError::Mismatch {
                path: path.to_owned(),
                reason: format!(
                    "{} bonds, the sheet has {} (missing, e.g., the bond between atoms {} and {})",
                    t.bonds.len(),
                    lattice.len(),
                    missing.0,
                    missing.1
                ),
            });
        }
        for &([a, b, c], line) in &t.angles {
            if a == c || !lattice.contains(&key(a, b)) || !lattice.contains(&key(b, c)) {
                return Err(bad(
                    line,
                    format!("Angles: atoms {a}-{b}-{c} are not two bonds of the lattice"),
                ));
            }
        }
        let hkey = |[a, b, c, d]: [u64; 4]| {
            let (e, f) = key(b, c);
            let (g, h) = key(a, d);
            [e, f, g, h]
        };
        let hinges: HashSet<[u64; 4]> = topo
            .hinges
            .iter()
            .map(|h| hkey(h.map(|i| i as u64 + 1)))
            .collect();
        let mut covered = HashSet::new();
        for &(q, line) in &t.dihedrals {
            let [a, b, c, d] = q;
            if !hinges.contains(&hkey(q)) {
                return Err(bad(
                    line,
                    format!("Dihedrals: atoms {a} {b} {c} {d} are not a hinge of the sheet (two triangles sharing the edge {b}-{c})"),
                ));
            }
            covered.insert(hkey(q));
        }
        if !t.dihedrals.is_empty() && covered.len() != hinges.len() {
            return Err(LoadError::Mismatch {
                path: path.to_owned(),
                reason: format!(
                    "its dihedrals cover {} of the sheet's {} hinges",
                    covered.len(),
                    hinges.len()
                ),
            });
        }
        Ok(())
    }

    /// An error naming `path` unless the state has `beads` beads (`r0`: the sheet's radius, for
    /// the message).
    pub fn check_beads(&self, beads: usize, r0: f64, path: &Path) -> Result<(), LoadError> {
        if self.x.len() == beads {
            return Ok(());
        }
        Err(LoadError::Mismatch {
            path: path.to_owned(),
            reason: format!(
                "{} beads, but the config's sheet (r0 = {r0}) has {beads}",
                self.x.len()
            ),
        })
    }
}

/// Reads a state file of any supported kind; `step` picks a frame of a dump or a GSD file
/// (default: the last).
pub fn load_state(path: &Path, step: Option<u64>) -> Result<LoadedState, LoadError> {
    let head = {
        use std::io::Read;
        let mut f = std::fs::File::open(path).map_err(|source| LoadError::Io {
            path: path.to_owned(),
            source,
        })?;
        let mut b = [0u8; 64];
        crate::io::check_regular(&f, u64::MAX, "a state").map_err(|source| LoadError::Io {
            path: path.to_owned(),
            source,
        })?;
        let n = f.read(&mut b).unwrap_or(0);
        b[..n].to_vec()
    };
    if head.starts_with(MAGIC) {
        let s = SavedState::read(path)?;
        return Ok(LoadedState {
            source: Source::CrumpleState,
            step: s.step,
            r_wall: Some(s.protocol.radius),
            config_hash: Some(s.config_hash),
            topology: None,
            theta_p: (!s.theta_p.is_empty()).then_some(s.theta_p),
            yield_now: (!s.yield_now.is_empty()).then_some(s.yield_now),
            x: s.x,
            v: Some(s.v),
        });
    }
    if head.starts_with(&GSD_MAGIC.to_le_bytes()) {
        return gsd_frame(path, step);
    }
    let by_id = |ids: &[u64]| -> Result<(), LoadError> {
        let n = ids.len();
        if ids.iter().enumerate().any(|(k, &id)| id != k as u64 + 1) {
            return Err(LoadError::Mismatch {
                path: path.to_owned(),
                reason: format!(
                    "atom ids must be 1…{n} (id = crumple bead index + 1); found {} atoms with ids {}…{}",
                    ids.len(),
                    ids.first().copied().unwrap_or(0),
                    ids.last().copied().unwrap_or(0)
                ),
            });
        }
        Ok(())
    };
    if String::from_utf8_lossy(&head)
        .trim_start()
        .starts_with("ITEM:")
    {
        let f = read_dump_frame(path, step)?;
        by_id(&f.ids)?;
        return Ok(LoadedState {
            source: Source::LammpsDump,
            step: f.step,
            x: f.positions,
            v: None,
            theta_p: None,
            yield_now: None,
            r_wall: None,
            config_hash: None,
            topology: None,
        });
    }
    let d = read_data(path)?;
    by_id(&d.ids)?;
    let topology = FileTopology {
        bonds: d.bonds.into_iter().zip(d.bond_lines).collect(),
        angles: d.angles.into_iter().zip(d.angle_lines).collect(),
        dihedrals: d.dihedrals.into_iter().zip(d.dihedral_lines).collect(),
    };
    Ok(LoadedState {
        source: Source::LammpsData,
        step: 0,
        x: d.positions,
        v: d.velocities,
        theta_p: None,
        yield_now: None,
        r_wall: None,
        config_hash: None,
        topology: Some(topology),
    })
}

/// One frame of a GSD file: the frame whose `configuration/step` is `step`, else the last.
/// Chunks a frame lacks are frame 0's (the hoomd schema's rule).
fn gsd_frame(path: &Path, step: Option<u64>) -> Result<LoadedState, LoadError> {
    let r = GsdReader::open(path)?;
    let mismatch = |reason: String| LoadError::Mismatch {
        path: path.to_owned(),
        reason,
    };
    if r.frames() == 0 {
        return Err(mismatch("the GSD file holds no frame".into()));
    }
    let frame = match step {
        None => r.frames() - 1,
        Some(s) => {
            let mut found = None;
            for f in 0..r.frames() {
                if r.step(f)? == s {
                    found = Some(f);
                }
            }
            found.ok_or_else(|| {
                mismatch(format!(
                    "no frame at step {s} (the file's {} frames run from step {} to {})",
                    r.frames(),
                    r.step(0).unwrap_or(0),
                    r.step(r.frames() - 1).unwrap_or(0)
                ))
            })?
        }
    };
    let chunk = |name: &str| -> Result<Option<crate::io::gsd::Chunk>, LoadError> {
        Ok(match r.try_chunk(frame, name)? {
            Some(c) => Some(c),
            None => r.try_chunk(0, name)?,
        })
    };
    let pos = chunk("particles/position")?
        .ok_or_else(|| mismatch(format!("frame {frame} has no particles/position")))?;
    let p = pos
        .to_f32()
        .filter(|_| pos.m == 3)
        .ok_or_else(|| mismatch("particles/position is not float32 N×3".into()))?;
    let x: Vec<Vec3> = p
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0] as f64, c[1] as f64, c[2] as f64))
        .collect();
    if let Some(k) = x.iter().position(|v| !v.is_finite()) {
        return Err(mismatch(format!(
            "frame {frame}: particles/position of bead {k} is not finite ({:?})",
            x[k]
        )));
    }
    let r_wall = chunk("log/crumple/r_wall")?
        .and_then(|c| c.to_f64())
        .and_then(|v| v.first().copied())
        .filter(|r| r.is_finite() && *r > 0.0);
    Ok(LoadedState {
        source: Source::Gsd,
        step: r.step(frame)?,
        x,
        v: None,
        theta_p: None,
        yield_now: None,
        r_wall,
        config_hash: None,
        topology: None,
    })
}
