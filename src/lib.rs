//! crumple: molecular dynamics of crumpled thin sheets, and analysis of the crumpled state.
//!
//! # Units and conventions (stated once, here)
//! * Length: the lattice bond length of the flat sheet is 1. Mass: every bead has mass 1.
//!   Energy: the unit in which the plain model's WCA strength is ε = 1 (LAMMPS `lj` units).
//!   Time: √(m·length²/energy). Temperature: energy (k_B = 1).
//! * Moduli: the paper's `k_bend` (k_B) and `k_stretch` (k_S) are the continuum bending rigidity
//!   and 2D Young's modulus. On the lattice they are the dihedral constant κ̃ = (2/√3)·k_B and the
//!   spring constant k = (√3/2)·k_S (Seung & Nelson 1988); see [`moduli`].
//! * Hinge angle θ: the signed dihedral angle between the two triangles of a hinge, 0 for a flat
//!   sheet, in (−π, π]; θ = φ − π with φ the IUPAC dihedral of the hinge's beads (a, b, c, d),
//!   b–c the shared edge, so θ > 0 is a right-handed rotation of triangle (b, c, d) about b→c.
//! * Pressure: the wall's normal force summed over beads divided by the wall area 4πR².
//!   Dimensionless density D1 = N·(h/2)³/R³ and pressure P* = (P/Y)(R0/h) with Y = k_S/h.
//!
//! # Layout
//! [`sheet`] builds the disc and its topology; [`energy`] holds one file per energy term behind
//! the [`energy::EnergyTerm`] trait; [`neighbor`] is the cell/Verlet search; [`integrate`] holds
//! the Langevin integrator and the wall protocol; [`io`] the file formats; [`run`] drives a
//! simulation ([`batch`]: status lines, signals, resume-or-start); [`config`] parses and
//! validates input, [`overrides`] applies `KEY=VALUE` changes to it; [`study`] runs the product
//! of a study's axes, locally or on Slurm.

pub mod analysis;
pub mod batch;
pub mod bench;
pub mod build;
pub mod config;
pub mod energy;
pub mod evaluate;
pub mod fuzzing;
pub mod integrate;
pub mod io;
pub mod moduli;
pub mod neighbor;
pub mod numfmt;
pub mod overrides;
pub mod par;
pub mod rng;
pub mod run;
pub mod run_dir;
pub mod sheet;
pub mod snapshot;
pub mod study;
pub mod system;

/// 3-vectors in double precision, used everywhere for positions, velocities and forces.
pub type Vec3 = glam::DVec3;
