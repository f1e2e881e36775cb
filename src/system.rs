//! The state of a simulation: the sheet, the model with its per-hinge state, positions,
//! velocities, forces, the wall and the step counter.

use crate::energy::{Fault, Model};
use crate::rng::{Noise, STREAM_INIT};
use crate::sheet::Sheet;
use crate::Vec3;

#[derive(Debug, Clone)]
pub struct System {
    pub sheet: Sheet,
    pub model: Model,
    pub x: Vec<Vec3>,
    pub v: Vec<Vec3>,
    pub f: Vec<Vec3>,
    pub step: u64,
}

impl System {
    pub fn beads(&self) -> usize {
        self.x.len()
    }

    /// Recomputes forces at the current state, without any plastic update.
    pub fn refresh_forces(&mut self) -> Result<(), Fault> {
        self.model
            .forces(&self.sheet.topology, &self.x, &mut self.f, false)
    }

    pub fn kinetic_energy(&self) -> f64 {
        let v = &self.v;
        0.5 * crate::par::det_sum(v.len(), |i| v[i].length_squared())
    }

    /// Per-bead energies of every term, in the order of [`Model::terms`].
    pub fn bead_energies(&self) -> [Vec<f64>; 5] {
        let topo = &self.sheet.topology;
        self.model.terms().map(|t| {
            let mut e = vec![0.0; self.beads()];
            t.add_bead_energies(topo, &self.x, &mut e);
            e
        })
    }
}

/// `x` with every coordinate displaced by a uniform draw in (−amp, amp), reproducibly from
/// `seed`. Used for test configurations.
pub fn jiggled(x: &[Vec3], amp: f64, seed: u64) -> Vec<Vec3> {
    let mut g = Noise::new(seed).at(STREAM_INIT, 0);
    x.iter()
        .map(|p| {
            let [a, b, c] = g.next3();
            *p + Vec3::new(a, b, c) * (2.0 * amp)
        })
        .collect()
}

/// The initial sheet, from `seed`: the flat disc bent isometrically onto a cylinder about a random
/// in-plane axis, so that its diameter across the axis subtends `bend` radians (no stretching),
/// plus a smooth random height field of RMS `waviness` (eight plane waves with wavelengths
/// between R/2 and 2R, R the disc radius, random directions and phases) and per-bead noise
/// uniform in (−amp, amp). Centred on the origin.
///
/// The bend and the waviness matter: a flat disc whose rim meets the shrinking sphere everywhere
/// at once buckles into an axisymmetric cup that the wall then holds in hoop compression
/// (stretching energy a hundred times the bending energy); a developable, cylindrical start
/// folds instead (docs/robustness.md).
pub fn initial_sheet(flat: &[Vec3], amp: f64, waviness: f64, bend: f64, seed: u64) -> Vec<Vec3> {
    let mut g = Noise::new(seed).at(STREAM_INIT, 0);
    let radius = flat.iter().map(|p| p.length()).fold(1.0, f64::max);
    let waves: Vec<[f64; 4]> = (0..8)
        .map(|_| {
            let [a, b, c] = g.next3();
            let [d, _, _] = g.next3();
            let wavelength = radius * 2f64.powf(2.0 * (a + 0.5) - 1.0);
            let q = std::f64::consts::TAU / wavelength;
            let dir = std::f64::consts::TAU * (b + 0.5);
            [
                q * dir.cos(),
                q * dir.sin(),
                std::f64::consts::TAU * (c + 0.5),
                1.0 + d,
            ]
        })
        .collect();
    let norm: f64 = (waves.iter().map(|w| 0.5 * w[3] * w[3]).sum::<f64>()).sqrt();
    let [axis, _, _] = g.next3();
    let (sa, ca) = (std::f64::consts::TAU * (axis + 0.5)).sin_cos();
    // Radius of the cylinder: the diameter 2R spans the angle `bend`.
    let rc = if bend > 0.0 {
        2.0 * radius / bend
    } else {
        f64::INFINITY
    };
    let mut x: Vec<Vec3> = flat
        .iter()
        .map(|p| {
            let [_, _, c] = g.next3();
            let smooth: f64 = waves
                .iter()
                .map(|w| w[3] * (w[0] * p.x + w[1] * p.y + w[2]).cos())
                .sum();
            let z = waviness * smooth / norm + 2.0 * amp * c;
            // Across-axis coordinate u and along-axis coordinate v.
            let (u, v) = (ca * p.x + sa * p.y, -sa * p.x + ca * p.y);
            let (u2, h) = if rc.is_finite() {
                let t = u / rc;
                ((rc + z) * t.sin(), rc - (rc + z) * t.cos())
            } else {
                (u, -z)
            };
            Vec3::new(ca * u2 - sa * v, sa * u2 + ca * v, -h)
        })
        .collect();
    let n = x.len() as f64;
    let centre = x.iter().fold(Vec3::ZERO, |a, p| a + *p) / n;
    for p in &mut x {
        *p -= centre;
    }
    x
}
