//! Harmonic stretching (k/2)(|r_ij| − 1)² of every bond, rest length 1 (the flat lattice).

use super::EnergyTerm;
use crate::par::det_sum;
use crate::sheet::Topology;
use crate::Vec3;
use rayon::prelude::*;

#[derive(Debug, Clone)]
pub struct Stretching {
    /// Lattice spring constant k.
    pub k: f64,
}

/// Force on bead i of the spring (i, j): k(r − 1)(x_j − x_i)/r; bead j feels minus it. The
/// one spring formula of the model, shared by this term's gather and the fused bonded loop.
#[inline(always)]
pub fn spring_force(k: f64, xi: Vec3, xj: Vec3) -> Vec3 {
    let d = xj - xi;
    spring_force_along(k, d, d.length())
}

/// [`spring_force`] from the bond vector d = x_j − x_i and its length r, when both are at hand.
#[inline(always)]
pub fn spring_force_along(k: f64, d: Vec3, r: f64) -> Vec3 {
    d * (k * (r - 1.0) / r)
}

impl Stretching {
    /// Half the stretching energy of bead i's bonds (each bond is shared by two beads).
    #[inline(always)]
    fn bead_energy(&self, topo: &Topology, x: &[Vec3], i: usize) -> f64 {
        let mut e = 0.0;
        for &j in topo.bonded(i) {
            let s = x[i].distance(x[j as usize]) - 1.0;
            e += s * s;
        }
        0.25 * self.k * e
    }
}

impl EnergyTerm for Stretching {
    fn name(&self) -> &'static str {
        "stretching"
    }

    fn energy(&self, topo: &Topology, x: &[Vec3]) -> f64 {
        det_sum(x.len(), |i| self.bead_energy(topo, x, i))
    }

    fn add_forces(&self, topo: &Topology, x: &[Vec3], f: &mut [Vec3]) {
        let k = self.k;
        f.par_iter_mut()
            .with_min_len(crate::par::CHUNK)
            .enumerate()
            .for_each(|(i, fi)| {
                let xi = x[i];
                let mut acc = Vec3::ZERO;
                for &j in topo.bonded(i) {
                    acc += spring_force(k, xi, x[j as usize]);
                }
                *fi += acc;
            });
    }

    fn add_bead_energies(&self, topo: &Topology, x: &[Vec3], e: &mut [f64]) {
        e.par_iter_mut()
            .enumerate()
            .for_each(|(i, ei)| *ei += self.bead_energy(topo, x, i));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::energy::testing::*;
    use crate::sheet::Sheet;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        #[test]
        fn forces_are_minus_gradient(seed in 0u64..1000, amp in 0.01f64..0.3) {
            let s = Sheet::disc(2.5);
            let x = crate::system::jiggled(&s.flat, amp, seed);
            let t = Stretching { k: 37.0 };
            prop_assert_eq!(check_term(&t, &s.topology, &x, 1e-6), Ok(()));
        }
    }

    #[test]
    fn flat_sheet_has_no_stretching() {
        let s = Sheet::disc(4.5);
        let t = Stretching { k: 1e4 };
        // Lattice positions are rounded, so bonds are 1 only to within a few ulps.
        assert!(t.energy(&s.topology, &s.flat) < 1e-20);
        let mut f = vec![Vec3::ZERO; s.beads()];
        t.add_forces(&s.topology, &s.flat, &mut f);
        assert!(f.iter().all(|v| v.length() < 1e-9));
    }
}
