//! The sheet: a site-centred disc cut from a triangular lattice, and its topology.

mod lattice;
mod topology;

pub use lattice::disc_sites;
pub use topology::{Hinge, Topology};

use crate::Vec3;

/// The flat disc and everything fixed about its connectivity.
#[derive(Debug, Clone)]
pub struct Sheet {
    /// Flat-sheet positions (z = 0), bond length 1.
    pub flat: Vec<Vec3>,
    pub topology: Topology,
}

impl Sheet {
    /// The disc of every lattice site with |r| ≤ `cut_radius` (R0 + h in the paper's convention).
    pub fn disc(cut_radius: f64) -> Self {
        let (flat, ij) = disc_sites(cut_radius);
        let topology = Topology::from_lattice(&ij);
        Sheet { flat, topology }
    }

    pub fn beads(&self) -> usize {
        self.flat.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_bead_count() {
        let s = Sheet::disc(130.0 + 0.9);
        assert_eq!(s.beads(), 62143);
    }

    #[test]
    fn counts_are_consistent_with_euler() {
        let s = Sheet::disc(10.5);
        let t = &s.topology;
        let (v, e, f) = (
            s.beads() as i64,
            t.bonds.len() as i64,
            t.triangles.len() as i64,
        );
        // A disc-like patch: V − E + F = 1 (+ dangling rim bonds add no faces but keep χ = 1
        // only if they also add a vertex; here every bead lies on a triangle).
        assert_eq!(v - e + f, 1, "V = {v}, E = {e}, F = {f}");
        // Each interior edge is a hinge; rim edges are not.
        let rim = 3 * f - 2 * t.hinges.len() as i64;
        assert!(rim > 0 && rim < e);
        for b in &t.bonds {
            let d = s.flat[b[0] as usize].distance(s.flat[b[1] as usize]);
            assert!((d - 1.0).abs() < 1e-12);
        }
    }
}
