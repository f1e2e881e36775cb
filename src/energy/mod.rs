//! Energy terms of the model, one file each, behind the [`EnergyTerm`] trait.
//!
//! | term | file | energy |
//! |---|---|---|
//! | stretching | `stretching.rs` | (k/2)(|r_ij| − 1)² per bond |
//! | bending | `bending.rs` | κ̃(1 − cos(θ − θ_p)) per hinge (θ_p = 0 when elastic) |
//! | self-avoidance | `wca.rs` | WCA between non-bonded beads |
//! | wall | `wall.rs` | WCA in the gap R − |r| to the spherical wall |
//! | triangle barrier | `triangle_barrier.rs` | WCA in each vertex's height over its opposite edge (zero unless a triangle is squashed) |
//!
//! Every term's loop is monomorphic over flat arrays; forces are accumulated per bead (gather) or
//! per hinge colour (scatter without conflicts), in a fixed order, so results do not depend on
//! the number of threads.

pub mod bending;
pub mod dihedral;
pub mod plasticity;
pub mod stretching;
pub mod triangle_barrier;
pub mod wall;
pub mod wca;

pub use bending::Bending;
pub use stretching::Stretching;
pub use triangle_barrier::TriangleBarrier;
pub use wall::Wall;
pub use wca::{Wca, WcaForm};

use crate::sheet::Topology;
use crate::Vec3;
use serde::Serialize;

/// One additive term of the potential energy.
pub trait EnergyTerm: Sync {
    fn name(&self) -> &'static str;
    /// Total energy of the term (deterministic sum).
    fn energy(&self, topo: &Topology, x: &[Vec3]) -> f64;
    /// Adds −∂E/∂x to `f`.
    fn add_forces(&self, topo: &Topology, x: &[Vec3], f: &mut [Vec3]);
    /// Adds each bead's share of the energy to `e` (their sum is [`EnergyTerm::energy`]).
    fn add_bead_energies(&self, topo: &Topology, x: &[Vec3], e: &mut [f64]);
}

/// The energies of one state, term by term.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Energies {
    pub e_stretch: f64,
    pub e_bend: f64,
    pub e_wca: f64,
    pub e_wall: f64,
    pub e_barrier: f64,
}

impl Energies {
    pub fn potential(&self) -> f64 {
        self.e_stretch + self.e_bend + self.e_wca + self.e_wall + self.e_barrier
    }
}

/// Problems found while evaluating forces that make the state unusable.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// A triangle of hinge `hinge` has lost its area.
    DegenerateTriangle { hinge: usize },
    /// Beads i and j came closer than the overlap limit.
    Overlap { i: usize, j: usize, r: f64 },
    /// Bead i is on or beyond the wall.
    Escaped { bead: usize, r: f64 },
    /// Bead i has a non-finite position (the integration blew up).
    NonFinite { bead: usize },
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fault::DegenerateTriangle { hinge } => {
                write!(f, "a triangle of hinge {hinge} collapsed to zero area")
            }
            Fault::Overlap { i, j, r } => {
                write!(
                    f,
                    "beads {i} and {j} overlap (distance {r:.4}, below the overlap limit)"
                )
            }
            Fault::Escaped { bead, r } => {
                write!(f, "bead {bead} is outside the wall (|r| = {r:.4})")
            }
            Fault::NonFinite { bead } => {
                write!(f, "bead {bead} has a non-finite position (NaN or infinity)")
            }
        }
    }
}

/// The whole model: the terms with their parameters and state.
#[derive(Debug, Clone)]
pub struct Model {
    pub stretching: Stretching,
    pub bending: Bending,
    pub wca: Wca,
    pub wall: Wall,
    pub barrier: TriangleBarrier,
    /// Wall-clock time spent in each phase of the force evaluations so far (for `crumple bench`).
    pub times: PhaseTimes,
}

impl Model {
    /// The terms, in the order of [`Energies`] and of the per-bead fields.
    pub fn terms(&self) -> [&dyn EnergyTerm; 5] {
        [
            &self.stretching,
            &self.bending,
            &self.wca,
            &self.wall,
            &self.barrier,
        ]
    }

    pub fn energies(&self, topo: &Topology, x: &[Vec3]) -> Energies {
        Energies {
            e_stretch: self.stretching.energy(topo, x),
            e_bend: self.bending.energy(topo, x),
            e_wca: self.wca.energy(topo, x),
            e_wall: self.wall.energy(topo, x),
            e_barrier: self.barrier.energy(topo, x),
        }
    }

    /// Forces of all terms, overwriting `f`. With `plastic_update`, the plastic return map is
    /// applied to every hinge at these positions first (once per step, after the position update).
    /// Returns the first fault found, if any.
    pub fn forces(
        &mut self,
        topo: &Topology,
        x: &[Vec3],
        f: &mut [Vec3],
        plastic_update: bool,
    ) -> Result<(), Fault> {
        self.forces_then(topo, x, f, plastic_update, None)
    }

    /// [`Self::forces`], then v += h·f with the final forces (`kick = (v, h)`, the integrator's
    /// closing half kick), in the last sweep (the wall's; see [`Wall::add_forces_then`]).
    pub fn forces_then(
        &mut self,
        topo: &Topology,
        x: &[Vec3],
        f: &mut [Vec3],
        plastic_update: bool,
        kick: Option<(&mut [Vec3], f64)>,
    ) -> Result<(), Fault> {
        let mut clock = Clock::start();
        self.wca.nlist.update(topo, x);
        clock.lap(&mut self.times.neighbor);
        // WCA first: its per-bead loop writes every force, so no pass zeroes them.
        self.wca.set_forces_checked(x, f)?;
        clock.lap(&mut self.times.wca);
        // Stretching, bending and the triangle barrier in one sweep (bending.rs, module doc).
        self.bending.add_bonded_forces(
            topo,
            x,
            f,
            plastic_update,
            self.stretching.k,
            &self.barrier,
        )?;
        clock.lap(&mut self.times.bonded);
        self.wall.add_forces_then(x, f, kick)?;
        clock.lap(&mut self.times.wall);
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod testing {
    //! Finite-difference checks shared by the terms' tests.
    use super::*;

    /// Largest |F + ∇E| over all coordinates, relative to the largest force, by central
    /// differences of step `eps`.
    pub fn fd_error(term: &dyn EnergyTerm, topo: &Topology, x: &[Vec3], eps: f64) -> f64 {
        let mut f = vec![Vec3::ZERO; x.len()];
        term.add_forces(topo, x, &mut f);
        let fmax = f.iter().map(|v| v.abs().max_element()).fold(0.0, f64::max);
        let mut worst: f64 = 0.0;
        let mut y = x.to_vec();
        for i in 0..x.len() {
            for d in 0..3 {
                let x0 = y[i][d];
                y[i][d] = x0 + eps;
                let ep = term.energy(topo, &y);
                y[i][d] = x0 - eps;
                let em = term.energy(topo, &y);
                y[i][d] = x0;
                let fd = -(ep - em) / (2.0 * eps);
                worst = worst.max((fd - f[i][d]).abs());
            }
        }
        worst / fmax.max(1e-300)
    }

    /// The checks every term passes at x: forces are −∇E to 1e-6 of the largest force (central
    /// differences of step `eps`), and the per-bead energies sum to the total.
    pub fn check_term(
        term: &dyn EnergyTerm,
        topo: &Topology,
        x: &[Vec3],
        eps: f64,
    ) -> Result<(), String> {
        let err = fd_error(term, topo, x, eps);
        if err >= 1e-6 {
            return Err(format!(
                "{}: force − (−∇E) = {err:e} of the largest force",
                term.name()
            ));
        }
        let mut e = vec![0.0; x.len()];
        term.add_bead_energies(topo, x, &mut e);
        let (sum, tot) = (e.iter().sum::<f64>(), term.energy(topo, x));
        if (sum - tot).abs() > 1e-12 * tot.abs().max(1.0) {
            return Err(format!(
                "{}: per-bead energies sum to {sum}, total {tot}",
                term.name()
            ));
        }
        Ok(())
    }
}

/// Seconds spent per phase of the step, accumulated (reading the clock costs ~30 ns a phase,
/// nothing against a step).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct PhaseTimes {
    pub neighbor: f64,
    /// Stretching, bending and the triangle barrier (one fused loop).
    pub bonded: f64,
    pub wca: f64,
    pub wall: f64,
    /// The integrator's two half steps and the protocol.
    pub integrate: f64,
}

/// A lap timer over [`PhaseTimes`] fields.
pub struct Clock(std::time::Instant);
impl Clock {
    pub fn start() -> Self {
        Clock(std::time::Instant::now())
    }
    /// Adds the time since the last lap to `into`.
    pub fn lap(&mut self, into: &mut f64) {
        let now = std::time::Instant::now();
        *into += (now - self.0).as_secs_f64();
        self.0 = now;
    }
}
