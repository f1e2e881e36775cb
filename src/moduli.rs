//! The map between the continuum moduli of the paper and the lattice constants of the model.
//!
//! The paper's k_B (bending rigidity κ) and k_S (2D Young's modulus Y₂D) are continuum moduli,
//! tied for a plate of thickness h and Poisson ratio ν = 1/3 by
//! k_B/k_S = h²/(12(1 − ν²)) = 3h²/32.
//! On a triangular lattice of harmonic springs k (bond length 1) and dihedral hinges
//! κ̃(1 − n₁·n₂), Seung & Nelson (Phys. Rev. A 38, 1005, 1988) give Y₂D = 2k/√3 and
//! κ = (√3/2)κ̃, hence k = (√3/2)k_S and κ̃ = (2/√3)k_B. The 3D Young's modulus used in
//! P* = (P/Y)(R0/h) is Y = Y₂D/h.

use serde::Serialize;

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// Both sets of moduli of one sheet.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Moduli {
    /// Continuum bending rigidity k_B (κ).
    pub k_bend: f64,
    /// Continuum 2D Young's modulus k_S (Y₂D).
    pub k_stretch: f64,
    /// Lattice dihedral constant κ̃ in κ̃(1 − cos(θ − θ_p)).
    pub kappa_lattice: f64,
    /// Lattice spring constant k in (k/2)(r − 1)².
    pub k_lattice: f64,
    /// 3D Young's modulus Y = Y₂D/h.
    pub young_3d: f64,
}

/// k_S implied by k_B through k_B/k_S = 3h²/32.
pub fn k_stretch_from_k_bend(k_bend: f64, h: f64) -> f64 {
    k_bend * 32.0 / (3.0 * h * h)
}

impl Moduli {
    /// From the continuum moduli k_B, k_S of the paper.
    pub fn from_continuum(k_bend: f64, k_stretch: f64, h: f64) -> Self {
        Moduli {
            k_bend,
            k_stretch,
            kappa_lattice: 2.0 / SQRT3 * k_bend,
            k_lattice: SQRT3 / 2.0 * k_stretch,
            young_3d: k_stretch / h,
        }
    }

    /// From the lattice constants κ̃ and k directly.
    pub fn from_lattice(kappa_lattice: f64, k_lattice: f64, h: f64) -> Self {
        Self::from_continuum(SQRT3 / 2.0 * kappa_lattice, 2.0 / SQRT3 * k_lattice, h)
    }

    /// The flat sheet's stiffest mode per unit mass: max(6k, 32κ̃), the norms of a bead's
    /// diagonal spring and hinge blocks (see `config::stability_dt`).
    pub fn sheet_lambda(&self) -> f64 {
        (6.0 * self.k_lattice).max(32.0 * self.kappa_lattice)
    }

    /// Time-step stability limit of the flat sheet's springs alone, 2/√(6k) (unit masses).
    pub fn dt_max(&self) -> f64 {
        2.0 / (6.0 * self.k_lattice).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuum_and_lattice_round_trip() {
        let m = Moduli::from_continuum(1000.0, k_stretch_from_k_bend(1000.0, 0.9), 0.9);
        let l = Moduli::from_lattice(m.kappa_lattice, m.k_lattice, 0.9);
        assert!((l.k_bend - m.k_bend).abs() < 1e-9 * m.k_bend);
        assert!((l.k_stretch - m.k_stretch).abs() < 1e-9 * m.k_stretch);
        // κ/Y₂D of a plate with ν = 1/3 is h²/(12(1 − ν²)).
        let nu: f64 = 1.0 / 3.0;
        let ratio = 0.81 / (12.0 * (1.0 - nu * nu));
        assert!((m.k_bend / m.k_stretch - ratio).abs() < 1e-12);
        // Seung–Nelson: Y₂D = 2k/√3, κ = √3 κ̃ / 2.
        assert!((2.0 * m.k_lattice / 3f64.sqrt() - m.k_stretch).abs() < 1e-9 * m.k_stretch);
        assert!((3f64.sqrt() / 2.0 * m.kappa_lattice - m.k_bend).abs() < 1e-9 * m.k_bend);
    }
}
