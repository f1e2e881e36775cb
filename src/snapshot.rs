//! Snapshots of a run: when they are taken, what they hold, and the formats they go to.
//!
//! **When.** Every `output.snapshot_every` steps, at `output.snapshot_log` log-spaced steps per
//! decade (steps round(10^(j/n)), j = 0, 1, …), the first step at which D1 reaches each of
//! `output.snapshot_d1`, and at the last step of the run.
//!
//! **What.** Per bead: the energies `e_stretch`, `e_bend`, `e_wca`, `e_wall`, `e_barrier` (each
//! hinge's, bond's or pair's energy shared equally among its beads, so they sum to the terms'
//! totals); `hinge_angle`, the mean |θ| (radians) of the hinges whose shared edge holds the bead;
//! and for plastic sheets `rest_angle`, the mean |θ_p| of the same hinges. Per triangle (VTK
//! only): `area_strain` = A/A₀ − 1 and `hinge_angle`, the mean |θ| of its hinges.
//!
//! **Where.** `snapshots/step_S.state` (crumple's state format, readable by `crumple energy` and
//! the analysis), `sheet.gsd` (one frame per snapshot; OVITO, freud, MDAnalysis, HOOMD) and
//! `sheet.pvd` with `vtk/step_S.vtp` (ParaView, PyVista), as chosen by `output.formats`.

use crate::io::frame::{Field, Frame};
use crate::io::gsd::{GsdError, GsdWriter};
use crate::io::state::Kind;
use crate::io::vtk::{write_vtp, Pvd};
use crate::run::{io_err, RunError, Simulation};
use crate::sheet::Topology;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The snapshot formats.
pub const FORMATS: [&str; 3] = ["state", "gsd", "vtk"];

/// When to take snapshots (from a resolved `[output]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    pub every: u64,
    pub log_per_decade: u64,
    /// Ascending.
    pub d1: Vec<f64>,
    /// Index of the next `d1` target not yet reached.
    next_d1: usize,
    /// Exponent index j of the next log-spaced step round(10^(j/n)) not yet passed: the step loop
    /// asks every step, so the power is taken only when j advances.
    next_log: u64,
}

impl Schedule {
    pub fn new(every: u64, log_per_decade: u64, mut d1: Vec<f64>, d1_now: f64) -> Self {
        d1.sort_by(f64::total_cmp);
        let next_d1 = d1.iter().take_while(|&&t| t <= d1_now).count();
        Schedule {
            every,
            log_per_decade,
            d1,
            next_d1,
            next_log: 0,
        }
    }

    /// Whether step `step`, at density `d1`, takes a snapshot (advances the D1 targets).
    pub fn due(&mut self, step: u64, d1: f64) -> bool {
        let mut due = self.every > 0 && step.is_multiple_of(self.every);
        if self.log_per_decade > 0 && step > 0 {
            let n = self.log_per_decade as f64;
            let log_step = |j: u64| 10f64.powf(j as f64 / n).round() as u64;
            while log_step(self.next_log) < step {
                self.next_log += 1;
            }
            due |= log_step(self.next_log) == step;
        }
        while self.next_d1 < self.d1.len() && d1 >= self.d1[self.next_d1] {
            self.next_d1 += 1;
            due = true;
        }
        due
    }
}

/// Per-bead and per-triangle fields of the current state (see the module doc).
pub fn fields(sim: &Simulation, tri_hinges: &[[u32; 3]]) -> (Vec<Field>, Vec<Field>) {
    let sys = &sim.sys;
    let topo = &sys.sheet.topology;
    let n = sys.beads();
    let names = ["e_stretch", "e_bend", "e_wca", "e_wall", "e_barrier"];
    let mut beads: Vec<Field> = names
        .iter()
        .zip(sys.bead_energies())
        .map(|(name, e)| Field::new(*name, e))
        .collect();
    let theta = sys.model.bending.hinge_angles(topo, &sys.x);
    let edge_mean = |vals: &dyn Fn(usize) -> f64| {
        let mut sum = vec![0.0; n];
        let mut count = vec![0u32; n];
        for (k, h) in topo.hinges.iter().enumerate() {
            for &b in &h[1..3] {
                sum[b as usize] += vals(k);
                count[b as usize] += 1;
            }
        }
        sum.iter()
            .zip(&count)
            .map(|(s, &c)| if c > 0 { s / c as f64 } else { 0.0 })
            .collect::<Vec<f64>>()
    };
    beads.push(Field::new("hinge_angle", edge_mean(&|k| theta[k].abs())));
    let tp = &sys.model.bending.theta_p;
    if !tp.is_empty() {
        beads.push(Field::new("rest_angle", edge_mean(&|k| tp[k].abs())));
    }
    let a0 = 3f64.sqrt() / 4.0;
    let area_strain = topo
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| sys.x[i as usize]);
            0.5 * (b - a).cross(c - a).length() / a0 - 1.0
        })
        .collect();
    let tri_angle = tri_hinges
        .iter()
        .map(|hs| {
            let (s, c) = hs
                .iter()
                .filter(|&&h| h != u32::MAX)
                .fold((0.0, 0), |(s, c), &h| (s + theta[h as usize].abs(), c + 1));
            if c > 0 {
                s / c as f64
            } else {
                0.0
            }
        })
        .collect();
    let tris = vec![
        Field::new("area_strain", area_strain),
        Field::new("hinge_angle", tri_angle),
    ];
    (beads, tris)
}

/// For each triangle, the (up to three) hinges it belongs to; `u32::MAX` pads rim triangles.
pub fn triangle_hinges(topo: &Topology) -> Vec<[u32; 3]> {
    let key = |mut t: [u32; 3]| {
        t.sort_unstable();
        t
    };
    let index: HashMap<[u32; 3], usize> = topo
        .triangles
        .iter()
        .enumerate()
        .map(|(i, &t)| (key(t), i))
        .collect();
    let mut out = vec![[u32::MAX; 3]; topo.triangles.len()];
    for (k, &[a, b, c, d]) in topo.hinges.iter().enumerate() {
        for t in [[a, b, c], [d, c, b]] {
            if let Some(&i) = index.get(&key(t)) {
                if let Some(slot) = out[i].iter_mut().find(|s| **s == u32::MAX) {
                    *slot = k as u32;
                }
            }
        }
    }
    out
}

/// The snapshot writers of one run directory.
pub struct Snapshots {
    dir: PathBuf,
    state: bool,
    gsd: Option<GsdWriter>,
    pvd: Option<Pvd>,
    tri_hinges: Vec<[u32; 3]>,
}

fn gsd_err(e: GsdError, path: &Path) -> RunError {
    RunError::Io {
        path: path.to_owned(),
        source: std::io::Error::other(e.to_string()),
    }
}

impl Snapshots {
    /// Opens the writers of `formats` in `dir`; `resume_step` keeps the snapshots up to that
    /// step of an earlier run and drops the later ones (those the resumed run writes anew).
    pub fn open(
        dir: &Path,
        formats: &[String],
        topo: &Topology,
        resume_step: Option<u64>,
    ) -> Result<Self, RunError> {
        let has = |f: &str| formats.iter().any(|g| g == f);
        let gsd_path = dir.join("sheet.gsd");
        let gsd = if has("gsd") {
            Some(
                match resume_step {
                    Some(s) => GsdWriter::resume(&gsd_path, s),
                    None => GsdWriter::create(&gsd_path),
                }
                .map_err(|e| gsd_err(e, &gsd_path))?,
            )
        } else {
            None
        };
        let pvd_path = dir.join("sheet.pvd");
        let pvd = if has("vtk") {
            let vtk = dir.join("vtk");
            std::fs::create_dir_all(&vtk).map_err(io_err(&vtk))?;
            Some(match resume_step {
                Some(s) => Pvd::resume(&pvd_path, s).map_err(io_err(&pvd_path))?,
                None => Pvd::new(&pvd_path),
            })
        } else {
            None
        };
        Ok(Snapshots {
            dir: dir.to_owned(),
            state: has("state"),
            gsd,
            pvd,
            tri_hinges: triangle_hinges(topo),
        })
    }

    /// Writes a snapshot of `sim` in every chosen format.
    pub fn write(&mut self, sim: &Simulation) -> Result<(), RunError> {
        let step = sim.sys.step;
        if self.state {
            let path = self
                .dir
                .join("snapshots")
                .join(format!("step_{step:012}.state"));
            sim.saved(Kind::Snapshot).write(&path)?;
        }
        if self.gsd.is_none() && self.pvd.is_none() {
            return Ok(());
        }
        let (bead_fields, triangle_fields) = fields(sim, &self.tri_hinges);
        let topo = &sim.sys.sheet.topology;
        let frame = Frame {
            step,
            time: sim.time(),
            r_wall: sim.pstate.radius,
            positions: &sim.sys.x,
            bonds: &topo.bonds,
            triangles: &topo.triangles,
            bead_fields: &bead_fields,
            triangle_fields: &triangle_fields,
            bead_diameter: Some(sim.cfg.h()),
        };
        if let Some(g) = &mut self.gsd {
            g.write_frame(&frame)
                .map_err(|e| gsd_err(e, &self.dir.join("sheet.gsd")))?;
        }
        if let Some(pvd) = &mut self.pvd {
            let rel = format!("vtk/step_{step:012}.vtp");
            let path = self.dir.join(&rel);
            write_vtp(&path, &frame).map_err(io_err(&path))?;
            let pvd_path = pvd.path().to_owned();
            pvd.push(frame.time, step, &rel)
                .map_err(io_err(&pvd_path))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_spaced_steps() {
        let mut s = Schedule::new(0, 4, vec![], 0.0);
        let due: Vec<u64> = (0..=1000).filter(|&k| s.due(k, 0.0)).collect();
        // round(10^(j/4)): 1, 2 (1.78), 3 (3.16), 6 (5.62), 10, 18, 32, 56, 100, …
        assert_eq!(
            due,
            vec![1, 2, 3, 6, 10, 18, 32, 56, 100, 178, 316, 562, 1000]
        );
    }

    #[test]
    fn density_targets_fire_once_each_in_order() {
        let mut s = Schedule::new(0, 0, vec![0.3, 0.1, 0.2], 0.0);
        let d1s = [0.05, 0.12, 0.15, 0.31, 0.32];
        let due: Vec<bool> = d1s
            .iter()
            .enumerate()
            .map(|(k, &d)| s.due(k as u64 + 1, d))
            .collect();
        assert_eq!(due, vec![false, true, false, true, false]);
        // A resumed run past 0.2 only waits for 0.3.
        let mut r = Schedule::new(0, 0, vec![0.1, 0.2, 0.3], 0.25);
        assert!(!r.due(7, 0.29) && r.due(8, 0.3));
    }

    #[test]
    fn every_rim_triangle_has_fewer_hinges() {
        let sheet = crate::sheet::Sheet::disc(5.9);
        let th = triangle_hinges(&sheet.topology);
        let slots: usize = th.iter().flatten().filter(|&&h| h != u32::MAX).count();
        assert_eq!(slots, 2 * sheet.topology.hinges.len());
        assert!(th.iter().any(|t| t.contains(&u32::MAX)));
    }
}
