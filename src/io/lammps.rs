//! LAMMPS export: a data file and an input script that run crumple's model in LAMMPS
//! (tested against Debian's LAMMPS 29 Sep 2021 in `tests/lammps_crosscheck.rs`).
//!
//! Atom ids are bead index + 1; bonds and dihedrals are in crumple's topology order, a dihedral's
//! atoms are the hinge's (a, b, c, d) with b–c the shared edge. `units lj`, `atom_style
//! molecular`, one atom type, one bond type.
//!
//! | crumple term | LAMMPS |
//! |---|---|
//! | (k/2)(r − 1)² per bond | `bond_style harmonic`, K = k/2, r₀ = 1 |
//! | κ̃(1 − cos θ), θ = φ − π | `dihedral_style charmm`, K = κ̃, n = 1, d = 0, w = 0: K[1 + cos φ] |
//! | κ̃(1 − cos(θ − θ_p)) | two `charmm` terms per hinge (below) |
//! | WCA, σ = h, bonded pairs excluded | `pair_style lj/cut` at 2^(1/6)σ, `pair_modify shift yes`, `special_bonds lj 0 1 1` |
//! | spherical wall, WCA in the gap | `region sphere` with a variable radius, `fix wall/region … lj126` cut at 2^(1/6)σ_w |
//! | GJF Langevin, γ, T | `fix langevin T T 1/γ seed gjf vhalf` + `fix nve` (`fix nve/limit` when `max_step` > 0) |
//!
//! **Rest angles.** Stock LAMMPS has no dihedral style κ̃[1 + cos(φ − θ_p)] with a real θ_p
//! (`charmm` takes integer degrees, `fourier` is not in Debian's build). The exact
//! decomposition used: with α₁ = ⌊θ_p⌋° and α₂ = α₁ + 1°,
//! κ̃ cos(φ − θ_p) = a cos(φ − α₁) + b cos(φ − α₂),
//! a = κ̃ sin(α₂ − θ_p)/sin(α₂ − α₁), b = κ̃ sin(θ_p − α₁)/sin(α₂ − α₁),
//! so the forces are exact and the energy differs by the constant a + b − κ̃ ≥ 0 per hinge
//! (≤ 3.8e-5 κ̃), which the script subtracts in its reported bending energy (`v_e_bend`).
//! Each plastic hinge gets its own two dihedral types. The plastic *update* (yield, return map)
//! has no LAMMPS counterpart: an exported plastic sheet runs in LAMMPS as an elastic sheet with
//! its current, frozen rest angles.
//!
//! **Not exported.** The triangle (vertex–edge) barrier has no stock counterpart: LAMMPS runs
//! without it, and its energy is reported by crumple separately (`e_barrier`). Holds of the
//! wall protocol are not exported: the script shrinks the wall at constant speed to the stop
//! radius (or, for a P* stop, until `fix halt` sees P* reached). The random numbers differ.

use crate::config::{Config, Stop};
use crate::sheet::Topology;
use crate::Vec3;
use std::fmt::Write;

/// What one export writes: a resolved config, the sheet, its state.
pub struct Export<'a> {
    pub cfg: &'a Config,
    pub topo: &'a Topology,
    pub x: &'a [Vec3],
    pub v: &'a [Vec3],
    /// Per-hinge plastic rest angles (radians, topology order); empty for an elastic sheet.
    pub theta_p: &'a [f64],
    pub r_wall: f64,
    pub step: u64,
}

/// How the exported script ends.
#[derive(Debug, Clone, Copy)]
pub enum Finish<'a> {
    /// Thermostat, integrator and the wall's shrinking to the stop.
    Compress,
    /// `run 0`: per-atom forces dumped to `forces` (id order, %.17g) and one line
    /// `crumple-energy e_stretch … e_bend … e_wca … e_wall … pressure …` printed.
    Evaluate { forces: &'a str },
}

/// One dihedral type: K, d (integer degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Charmm {
    k: f64,
    d: i32,
}

/// The charmm terms of a hinge with rest angle `theta_p` (radians) and the energy offset
/// a + b − κ̃ they add (see the module doc).
fn rest_angle_terms(kappa: f64, theta_p: f64) -> (Vec<Charmm>, f64) {
    if theta_p == 0.0 {
        return (vec![Charmm { k: kappa, d: 0 }], 0.0);
    }
    let deg = theta_p.to_degrees();
    let d1 = deg.floor();
    let (a1, a2) = (d1.to_radians(), (d1 + 1.0).to_radians());
    let s = (a2 - a1).sin();
    let a = kappa * (a2 - theta_p).sin() / s;
    let b = kappa * (theta_p - a1).sin() / s;
    let mut terms = Vec::with_capacity(2);
    // A rest angle on a whole degree needs one term; a zero-K type would only cost time.
    if a != 0.0 {
        terms.push(Charmm { k: a, d: d1 as i32 });
    }
    if b != 0.0 {
        terms.push(Charmm {
            k: b,
            d: d1 as i32 + 1,
        });
    }
    (terms, a + b - kappa)
}

/// Half the side of the (fixed-boundary) box: the wall and a margin.
fn box_half(r_wall: f64) -> f64 {
    r_wall * 1.02 + 2.0
}

impl Export<'_> {
    fn elastic(&self) -> bool {
        self.theta_p.iter().all(|&t| t == 0.0)
    }

    /// Dihedral types and, per hinge, its entries (type index from 1), plus the total offset.
    fn dihedrals(&self) -> (Vec<Charmm>, Vec<Vec<usize>>, f64) {
        let kappa = self.cfg.moduli().kappa_lattice;
        let mut types = vec![Charmm { k: kappa, d: 0 }];
        let mut per_hinge = Vec::with_capacity(self.topo.hinges.len());
        let mut offset = 0.0;
        for h in 0..self.topo.hinges.len() {
            let tp = self.theta_p.get(h).copied().unwrap_or(0.0);
            if tp == 0.0 {
                per_hinge.push(vec![1]);
                continue;
            }
            let (terms, off) = rest_angle_terms(kappa, tp);
            offset += off;
            let mut ids = Vec::with_capacity(terms.len());
            for t in terms {
                types.push(t);
                ids.push(types.len());
            }
            per_hinge.push(ids);
        }
        (types, per_hinge, offset)
    }

    /// The LAMMPS data file (`read_data`), with its coefficient sections.
    pub fn data_file(&self) -> String {
        let (types, per_hinge, _) = self.dihedrals();
        let n_dihedrals: usize = per_hinge.iter().map(Vec::len).sum();
        let m = self.cfg.moduli();
        let l = box_half(self.r_wall);
        let mut s = String::with_capacity(self.x.len() * 120 + n_dihedrals * 40);
        let _ = writeln!(
            s,
            "crumple {} export: R0 = {}, {} beads, step {}, r_wall = {}\n",
            env!("CARGO_PKG_VERSION"),
            self.cfg.sheet.r0,
            self.x.len(),
            self.step,
            self.r_wall
        );
        let _ = writeln!(s, "{} atoms", self.x.len());
        let _ = writeln!(s, "{} bonds", self.topo.bonds.len());
        let _ = writeln!(s, "{n_dihedrals} dihedrals");
        let _ = writeln!(
            s,
            "1 atom types\n1 bond types\n{} dihedral types\n",
            types.len()
        );
        for ax in ["x", "y", "z"] {
            let _ = writeln!(s, "{} {} {ax}lo {ax}hi", -l, l);
        }
        let _ = writeln!(s, "\nMasses\n\n1 1\n");
        let _ = writeln!(s, "Bond Coeffs # harmonic\n\n1 {} 1\n", 0.5 * m.k_lattice);
        let _ = writeln!(s, "Dihedral Coeffs # charmm\n");
        for (i, t) in types.iter().enumerate() {
            let _ = writeln!(s, "{} {} 1 {} 0", i + 1, t.k, t.d);
        }
        // Rust's `{}` for f64 is the shortest representation that reads back to the same
        // double, so positions survive the round trip through LAMMPS bit for bit.
        let _ = writeln!(s, "\nAtoms # molecular\n");
        for (i, p) in self.x.iter().enumerate() {
            let _ = writeln!(s, "{} 1 1 {} {} {}", i + 1, p.x, p.y, p.z);
        }
        let _ = writeln!(s, "\nVelocities\n");
        for (i, v) in self.v.iter().enumerate() {
            let _ = writeln!(s, "{} {} {} {}", i + 1, v.x, v.y, v.z);
        }
        let _ = writeln!(s, "\nBonds\n");
        for (i, [a, b]) in self.topo.bonds.iter().enumerate() {
            let _ = writeln!(s, "{} 1 {} {}", i + 1, a + 1, b + 1);
        }
        let _ = writeln!(s, "\nDihedrals\n");
        let mut id = 0;
        for (h, ids) in self.topo.hinges.iter().zip(&per_hinge) {
            for t in ids {
                id += 1;
                let _ = writeln!(
                    s,
                    "{id} {t} {} {} {} {}",
                    h[0] + 1,
                    h[1] + 1,
                    h[2] + 1,
                    h[3] + 1
                );
            }
        }
        s
    }

    /// The input script that reads `data_name` and runs the compression, or evaluates the state.
    pub fn input_script(&self, data_name: &str, finish: Finish) -> String {
        let c = self.cfg;
        let m = c.moduli();
        let (_, _, offset) = self.dihedrals();
        let sa = &c.self_avoidance;
        let (eps, sigma) = (sa.epsilon.unwrap(), sa.sigma.unwrap());
        let (ew, sw) = (c.wall.epsilon.unwrap(), c.wall.sigma.unwrap());
        let rc = 2f64.powf(1.0 / 6.0);
        let d = &c.dynamics;
        let dt = d.dt.unwrap();
        let speed = c.wall.speed.unwrap();
        let gamma = d.gamma.unwrap();
        let temp = d.temperature.unwrap();
        let (steps, halt) = match c.stop() {
            Stop::Radius(r) => (
                ((self.r_wall - r).max(0.0) / (speed * dt)).ceil() as u64,
                None,
            ),
            Stop::PStar(p) => ((self.r_wall / (speed * dt)) as u64, Some(p)),
        };
        let n = self.x.len();
        let h = c.h();
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# crumple {} export of R0 = {}, {n} beads, from step {} (r_wall = {}).",
            env!("CARGO_PKG_VERSION"),
            c.sheet.r0,
            self.step,
            self.r_wall
        );
        let _ = writeln!(
            s,
            "# Run: lmp -in in.crumple. What is not mapped: see crumple's docs/lammps.md."
        );
        if !self.elastic() {
            let _ = writeln!(
                s,
                "# Plastic sheet: the rest angles are frozen (no yield update in LAMMPS); each"
            );
            let _ = writeln!(s, "# plastic hinge is two charmm terms, whose constant offset {offset} is subtracted in v_e_bend.");
        }
        if c.triangle_barrier.sigma.unwrap() > 0.0 {
            let _ = writeln!(
                s,
                "# The triangle barrier (sigma_t = {}) has no LAMMPS counterpart and is left out.",
                c.triangle_barrier.sigma.unwrap()
            );
        }
        if !c.hold.is_empty() {
            let _ = writeln!(s, "# The {} hold(s) of the protocol are left out: the wall shrinks at constant speed.", c.hold.len());
        }
        let _ = writeln!(s, "\nunits lj\natom_style molecular\nboundary f f f\n");
        let _ = writeln!(
            s,
            "bond_style harmonic\ndihedral_style charmm\npair_style lj/cut {}",
            rc * sigma
        );
        let _ = writeln!(s, "special_bonds lj 0.0 1.0 1.0\n");
        let _ = writeln!(s, "read_data {data_name}\n");
        let _ = writeln!(
            s,
            "pair_coeff 1 1 {eps} {sigma} {}\npair_modify shift yes",
            rc * sigma
        );
        let _ = writeln!(
            s,
            "neighbor {} bin\nneigh_modify every 1 delay 0 check yes\n",
            sa.skin.unwrap()
        );
        if d.adaptive_dt == Some(true) {
            // LAMMPS's fix dt/reset bounds the distance moved, not the contacts' stiffness.
            let _ = writeln!(s, "# crumple runs this config with an adaptive dt (dynamics.adaptive_dt); LAMMPS runs at its largest step");
        }
        let _ = writeln!(s, "timestep {dt}");
        let _ = writeln!(s, "variable r_start equal {}", self.r_wall);
        let _ = writeln!(s, "variable rwall equal v_r_start-{speed}*dt*step");
        let _ = writeln!(s, "region ball sphere 0 0 0 v_rwall side in");
        let _ = writeln!(
            s,
            "fix wall all wall/region ball lj126 {ew} {sw} {}",
            rc * sw
        );
        let _ = writeln!(s, "fix_modify wall energy yes\n");
        let _ = writeln!(
            s,
            "# The wall pressure: the beads' normal wall forces over the wall area."
        );
        let _ = writeln!(
            s,
            "variable rad atom sqrt(x*x+y*y+z*z)\nvariable gap atom v_rwall-v_rad"
        );
        let _ = writeln!(
            s,
            "variable fn atom (v_gap<{rcw})*(48*{ew}*{sw}^12/v_gap^13-24*{ew}*{sw}^6/v_gap^7)",
            rcw = rc * sw
        );
        let _ = writeln!(s, "compute fn all reduce sum v_fn");
        let _ = writeln!(s, "variable pressure equal c_fn/(4*PI*v_rwall^2)");
        let _ = writeln!(
            s,
            "variable p_star equal v_pressure/{}*{}",
            m.young_3d,
            c.sheet.r0 / h
        );
        let _ = writeln!(
            s,
            "variable d1 equal {}/v_rwall^3",
            n as f64 * (h / 2.0).powi(3)
        );
        let _ = writeln!(s, "variable e_bend equal edihed-{offset}");
        let _ = writeln!(s, "variable e_stretch equal ebond\nvariable e_wca equal evdwl\nvariable e_wall equal f_wall\n");
        let _ = writeln!(s, "thermo_style custom step time v_rwall v_pressure v_p_star v_d1 v_e_stretch v_e_bend v_e_wca v_e_wall ke etotal temp");
        let _ = writeln!(
            s,
            "thermo_modify norm no format float %.15g\nthermo {}\n",
            c.output.thermo_every.unwrap_or(1000)
        );
        if let Finish::Evaluate { forces } = finish {
            let _ = writeln!(s, "run 0");
            let _ = writeln!(
                s,
                "write_dump all custom {forces} id fx fy fz modify sort id format float %.17g"
            );
            let _ = writeln!(s, "print \"crumple-energy e_stretch $(v_e_stretch:%.17g) e_bend $(v_e_bend:%.17g) e_wca $(v_e_wca:%.17g) e_wall $(v_e_wall:%.17g) pressure $(v_pressure:%.17g)\"");
            return s;
        }
        let seed = (d.seed.unwrap() % 900_000_000) + 1;
        let _ = writeln!(
            s,
            "fix thermostat all langevin {temp} {temp} {} {seed} gjf vhalf",
            1.0 / gamma.max(1e-300)
        );
        match d.max_step.unwrap() {
            0.0 => {
                let _ = writeln!(s, "fix integrate all nve");
            }
            ms => {
                let _ = writeln!(s, "fix integrate all nve/limit {ms}");
            }
        }
        if let Some(p) = halt {
            let _ = writeln!(
                s,
                "fix stop all halt {} v_p_star >= {p} error continue",
                c.output.thermo_every.unwrap_or(1000)
            );
        }
        // Positions at full precision, so that crumple can analyse the LAMMPS run
        // (`crumple energy traj.lammpstrj --step S`).
        let _ = writeln!(
            s,
            "dump traj all custom {} traj.lammpstrj id x y z\ndump_modify traj sort id format float %.17g",
            c.output.snapshot_every.unwrap_or(20000).max(1)
        );
        let _ = writeln!(s, "run {steps}");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_angle_decomposition_is_exact() {
        let kappa = 7.3;
        for &tp in &[0.3f64, -0.7, 0.017_453_292_519_943_295, 1.2345, -2.9] {
            let (terms, offset) = rest_angle_terms(kappa, tp);
            assert!(
                offset >= -1e-14 * kappa && offset <= 3.9e-5 * kappa,
                "offset {offset}"
            );
            for k in 0..50 {
                let phi = -3.0 + 0.12 * k as f64;
                let lammps: f64 = terms
                    .iter()
                    .map(|t| t.k * (1.0 + (phi - (t.d as f64).to_radians()).cos()))
                    .sum();
                let ours = kappa * (1.0 + (phi - tp).cos());
                assert!(
                    (lammps - offset - ours).abs() < 1e-12 * kappa,
                    "θp {tp}, φ {phi}: {lammps} − {offset} vs {ours}"
                );
            }
        }
    }
}
