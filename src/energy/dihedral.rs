//! Geometry of a hinge: its signed dihedral angle θ and the gradient of θ with respect to the
//! four beads, kept apart from any functional form of the bending energy.
//!
//! With b₁ = x_b − x_a, b₂ = x_c − x_b, b₃ = x_d − x_c, m = b₁×b₂ and n = b₂×b₃, the IUPAC
//! dihedral is φ = atan2(|b₂| b₁·n, m·n), π for a flat hinge whose wings a and d lie on opposite
//! sides of b–c; crumple's hinge angle is θ = φ − π, zero when flat. The gradients are those of
//! Blondel & Karplus (J. Comput. Chem. 17, 1132, 1996), which stay finite at θ = 0 and θ = π
//! (unlike a derivative taken through arccos) and diverge only as a triangle loses its area.

use crate::Vec3;

/// θ (through cos θ and sin θ) and ∂θ/∂x for the beads a, b, c, d.
#[derive(Debug, Clone, Copy)]
pub struct HingeGeometry {
    pub cos: f64,
    pub sin: f64,
    pub grad: [Vec3; 4],
    /// (2A)² of triangles (a, b, c) and (b, c, d), and their longest squared edges: what the
    /// triangle barrier's screen needs, already at hand here.
    pub area2: [f64; 2],
    pub longest2: [f64; 2],
    /// The shared edge b₂ = x_c − x_b and its length, which the fused loop's spring reuses.
    pub edge: Vec3,
    pub edge_len: f64,
}

impl HingeGeometry {
    #[inline(always)]
    pub fn theta(&self) -> f64 {
        self.sin.atan2(self.cos)
    }
}

/// The hinge's angle and gradient; `None` when a triangle has (numerically) no area.
#[inline(always)]
pub fn hinge_geometry(xa: Vec3, xb: Vec3, xc: Vec3, xd: Vec3) -> Option<HingeGeometry> {
    let (g, ok) = hinge_geometry_unchecked(xa, xb, xc, xd);
    ok.then_some(g)
}

/// The hinge's geometry computed without a branch, and whether it is valid (both triangles and
/// the shared edge of nonzero size; otherwise the values are meaningless). Branch-free so that
/// [`HingeLanes`] can evaluate [`LANES`] hinges at once in vector registers: the one formula
/// serves the scalar and the vector paths, and both give the same bits (IEEE operations are
/// exact lane by lane, and Rust never fuses a multiply and an add on its own).
#[inline(always)]
pub fn hinge_geometry_unchecked(xa: Vec3, xb: Vec3, xc: Vec3, xd: Vec3) -> (HingeGeometry, bool) {
    let b1 = xb - xa;
    let b2 = xc - xb;
    let b3 = xd - xc;
    let m = b1.cross(b2);
    let n = b2.cross(b3);
    let m2 = m.length_squared();
    let n2 = n.length_squared();
    let b22 = b2.length_squared();
    let ok = (m2 > 1e-300) & (n2 > 1e-300) & (b22 > 1e-300);
    let b2l = b22.sqrt();
    // Three divisions instead of six (division is the slowest arithmetic of the hinge loop):
    // 1/m² = n²/(|m||n|)², 1/n² = m²/(|m||n|)². cos θ keeps its own division so that a flat
    // hinge has cos θ = 1 and zero energy exactly.
    let mn = (m2 * n2).sqrt();
    let inv_mn = 1.0 / mn;
    let inv_mn2 = inv_mn * inv_mn;
    let inv_b22 = 1.0 / b22;
    // θ = φ − π: both components of (cos φ, sin φ) change sign.
    let cos = -m.dot(n) / mn;
    let sin = -b2l * b1.dot(n) * inv_mn;
    let ga = m * (-b2l * n2 * inv_mn2);
    let gd = n * (b2l * m2 * inv_mn2);
    let s1 = b1.dot(b2) * inv_b22;
    let s3 = b3.dot(b2) * inv_b22;
    let gb = -ga - ga * s1 + gd * s3;
    let gc = -gd + ga * s1 - gd * s3;
    let (b12, b32) = (b1.length_squared(), b3.length_squared());
    (
        HingeGeometry {
            cos,
            sin,
            grad: [ga, gb, gc, gd],
            area2: [m2, n2],
            longest2: [
                b12.max(b22).max((b1 + b2).length_squared()),
                b22.max(b32).max((b2 + b3).length_squared()),
            ],
            edge: b2,
            edge_len: b2l,
        },
        ok,
    )
}

/// Hinges evaluated together: the vector width of the bonded loop (eight f64 lanes fill an
/// AVX-512 register, two AVX2 registers or four SSE2 ones).
pub const LANES: usize = 8;

/// Three coordinates of [`LANES`] vectors, one array per coordinate.
#[derive(Debug, Clone, Copy, Default)]
pub struct Lanes3 {
    pub x: [f64; LANES],
    pub y: [f64; LANES],
    pub z: [f64; LANES],
}

impl Lanes3 {
    #[inline(always)]
    pub fn set(&mut self, l: usize, v: Vec3) {
        self.x[l] = v.x;
        self.y[l] = v.y;
        self.z[l] = v.z;
    }

    #[inline(always)]
    pub fn get(&self, l: usize) -> Vec3 {
        Vec3::new(self.x[l], self.y[l], self.z[l])
    }
}

/// The geometry of [`LANES`] hinges, lane l holding what [`hinge_geometry_unchecked`] gives for
/// hinge l, structure of arrays.
#[derive(Debug, Clone, Copy, Default)]
pub struct HingeLanes {
    pub cos: [f64; LANES],
    pub sin: [f64; LANES],
    pub grad: [Lanes3; 4],
    pub area2: [[f64; LANES]; 2],
    pub longest2: [[f64; LANES]; 2],
    pub edge: Lanes3,
    pub edge_len: [f64; LANES],
    pub ok: [bool; LANES],
}

impl HingeLanes {
    /// Evaluates the hinges with bead indices `hinges` at positions `x`. Indices beyond `x` are
    /// clamped to its last bead (a valid topology has none), which keeps the loop free of
    /// bounds checks and so vectorisable.
    #[inline(always)]
    pub fn fill(&mut self, x: &[Vec3], hinges: &[[u32; 4]; LANES]) {
        assert!(!x.is_empty());
        let last = x.len() - 1;
        for l in 0..LANES {
            // SAFETY: every index is clamped to 0..x.len().
            let [a, b, c, d] =
                hinges[l].map(|i| unsafe { *x.get_unchecked((i as usize).min(last)) });
            let (g, ok) = hinge_geometry_unchecked(a, b, c, d);
            self.cos[l] = g.cos;
            self.sin[l] = g.sin;
            for k in 0..4 {
                self.grad[k].set(l, g.grad[k]);
            }
            self.area2[0][l] = g.area2[0];
            self.area2[1][l] = g.area2[1];
            self.longest2[0][l] = g.longest2[0];
            self.longest2[1][l] = g.longest2[1];
            self.edge.set(l, g.edge);
            self.edge_len[l] = g.edge_len;
            self.ok[l] = ok;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hinge folded by angle t about the x axis: wings at ∓y, d rotated by t.
    fn folded(t: f64) -> [Vec3; 4] {
        let b = Vec3::new(-0.5, 0.0, 0.0);
        let c = Vec3::new(0.5, 0.0, 0.0);
        let h = 3f64.sqrt() / 2.0;
        let a = Vec3::new(0.0, -h, 0.0);
        let d = Vec3::new(0.0, h * t.cos(), h * t.sin());
        [a, b, c, d]
    }

    #[test]
    fn flat_is_zero_and_folding_is_signed() {
        let [a, b, c, d] = folded(0.0);
        let g = hinge_geometry(a, b, c, d).unwrap();
        assert!(g.theta().abs() < 1e-15);
        for t in [0.3, 1.0, 2.5, -0.7, -2.9] {
            let [a, b, c, d] = folded(t);
            let th = hinge_geometry(a, b, c, d).unwrap().theta();
            assert!((th.abs() - t.abs()).abs() < 1e-12, "{t} -> {th}");
            assert_eq!(th.signum(), t.signum());
        }
    }

    #[test]
    fn gradient_matches_finite_difference() {
        let mut x = folded(0.8);
        x[0].z += 0.13;
        x[3].x -= 0.21;
        x[1].y += 0.05;
        let g = hinge_geometry(x[0], x[1], x[2], x[3]).unwrap();
        let th = |x: &[Vec3; 4]| hinge_geometry(x[0], x[1], x[2], x[3]).unwrap().theta();
        let e = 1e-6;
        for k in 0..4 {
            for d in 0..3 {
                let mut p = x;
                let mut m = x;
                p[k][d] += e;
                m[k][d] -= e;
                let fd = (th(&p) - th(&m)) / (2.0 * e);
                assert!(
                    (fd - g.grad[k][d]).abs() < 1e-7,
                    "bead {k} dim {d}: {fd} vs {}",
                    g.grad[k][d]
                );
            }
        }
    }

    #[test]
    fn degenerate_triangle_is_reported() {
        let [a, b, c, _] = folded(0.0);
        assert!(hinge_geometry(a, b, c, b + (c - b) * 0.3).is_none());
    }
}
