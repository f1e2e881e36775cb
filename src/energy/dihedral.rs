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

    /// The [`LANES`] vectors `v[base..base + LANES]`, lane l from `v[base + l]`. With `AVX512`
    /// (only where the caller runs with AVX-512F, see `bending.rs`), by three loads and six
    /// permutes instead of twenty-four scalar moves; the values are the same.
    #[inline(always)]
    pub fn from_run<const AVX512: bool>(v: &[Vec3], base: usize) -> Self {
        let run = &v[base..base + LANES];
        #[cfg(target_arch = "x86_64")]
        if AVX512 {
            // SAFETY: `run` is LANES vectors of three f64 (`Vec3` is `repr(C)`), and the caller
            // has checked that the CPU has AVX-512F.
            return unsafe { avx512::load(run.as_ptr() as *const f64) };
        }
        let mut o = Lanes3::default();
        for (l, &p) in run.iter().enumerate() {
            o.set(l, p);
        }
        o
    }

    /// `v[base + l] = v[base + l] − self(l)`, then with `then = Some((s, σ))` `+ σ·s(l)` (σ = ±1,
    /// two roundings, in that order) for the [`LANES`] vectors from `base`: the scatter of one
    /// role of a hinge run as one contiguous stretch of memory.
    ///
    /// # Safety
    /// `v` must point to at least `base + LANES` vectors that no other thread touches; with
    /// `AVX512` the CPU must have AVX-512F.
    #[inline(always)]
    pub unsafe fn sub_from_run<const AVX512: bool>(
        &self,
        v: *mut Vec3,
        base: usize,
        then: Option<(&Lanes3, f64)>,
    ) {
        let p = unsafe { v.add(base) as *mut f64 };
        #[cfg(target_arch = "x86_64")]
        if AVX512 {
            // SAFETY: the caller's.
            return unsafe { avx512::sub(p, self, then) };
        }
        // SAFETY: the caller's; `Vec3` is three f64 without padding.
        let p = unsafe { &mut *(p as *mut [f64; 3 * LANES]) };
        let t = [&self.x, &self.y, &self.z];
        match then {
            Some((s, sign)) => {
                let s = [&s.x, &s.y, &s.z];
                for l in 0..LANES {
                    for c in 0..3 {
                        p[3 * l + c] = p[3 * l + c] - t[c][l] + sign * s[c][l];
                    }
                }
            }
            None => {
                for l in 0..LANES {
                    for c in 0..3 {
                        p[3 * l + c] -= t[c][l];
                    }
                }
            }
        }
    }
}

/// The transposes between [`LANES`] consecutive `Vec3` (24 f64, interleaved) and [`Lanes3`] in
/// AVX-512 registers: each output register takes its elements from two inputs by a two-source
/// permute, and from the third by a second one.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::Lanes3;
    use std::arch::x86_64::*;

    /// Permute indices: 0–7 pick the first source, 8–15 the second (0 where unused).
    const X_LO: [i64; 8] = [0, 3, 6, 9, 12, 15, 0, 0];
    const X_HI: [i64; 8] = [0, 1, 2, 3, 4, 5, 10, 13];
    const Y_LO: [i64; 8] = [1, 4, 7, 10, 13, 0, 0, 0];
    const Y_HI: [i64; 8] = [0, 1, 2, 3, 4, 8, 11, 14];
    const Z_LO: [i64; 8] = [2, 5, 8, 11, 14, 0, 0, 0];
    const Z_HI: [i64; 8] = [0, 1, 2, 3, 4, 9, 12, 15];
    // Interleaving: register k of the 24 holds elements 8k..8k + 8, element g being coordinate
    // g mod 3 of lane g / 3. First x and y, then z.
    const R0_XY: [i64; 8] = [0, 8, 0, 1, 9, 0, 2, 10];
    const R0_Z: [i64; 8] = [0, 1, 8, 3, 4, 9, 6, 7];
    const R1_XY: [i64; 8] = [0, 3, 11, 0, 4, 12, 0, 5];
    const R1_Z: [i64; 8] = [10, 1, 2, 11, 4, 5, 12, 7];
    const R2_XY: [i64; 8] = [13, 0, 6, 14, 0, 7, 15, 0];
    const R2_Z: [i64; 8] = [0, 13, 2, 3, 14, 5, 6, 15];

    #[inline]
    #[target_feature(enable = "avx512f")]
    fn idx(i: [i64; 8]) -> __m512i {
        _mm512_set_epi64(i[7], i[6], i[5], i[4], i[3], i[2], i[1], i[0])
    }

    #[inline]
    #[target_feature(enable = "avx512f")]
    fn pick(a: __m512d, lo: [i64; 8], b: __m512d, c: __m512d, hi: [i64; 8]) -> __m512d {
        let t = _mm512_permutex2var_pd(a, idx(lo), b);
        _mm512_permutex2var_pd(t, idx(hi), c)
    }

    #[inline]
    #[target_feature(enable = "avx512f")]
    fn store(v: __m512d) -> [f64; 8] {
        let mut o = [0.0; 8];
        // SAFETY: o holds eight f64.
        unsafe { _mm512_storeu_pd(o.as_mut_ptr(), v) };
        o
    }

    /// # Safety
    /// `p` points to 24 readable f64; the CPU has AVX-512F.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub unsafe fn load(p: *const f64) -> Lanes3 {
        let (r0, r1, r2) = unsafe {
            (
                _mm512_loadu_pd(p),
                _mm512_loadu_pd(p.add(8)),
                _mm512_loadu_pd(p.add(16)),
            )
        };
        Lanes3 {
            x: store(pick(r0, X_LO, r1, r2, X_HI)),
            y: store(pick(r0, Y_LO, r1, r2, Y_HI)),
            z: store(pick(r0, Z_LO, r1, r2, Z_HI)),
        }
    }

    /// The three registers of the interleaved form of `v`.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn interleave(v: &Lanes3) -> [__m512d; 3] {
        // SAFETY: each array holds eight f64.
        let (x, y, z) = unsafe {
            (
                _mm512_loadu_pd(v.x.as_ptr()),
                _mm512_loadu_pd(v.y.as_ptr()),
                _mm512_loadu_pd(v.z.as_ptr()),
            )
        };
        [
            pick(x, R0_XY, y, z, R0_Z),
            pick(x, R1_XY, y, z, R1_Z),
            pick(x, R2_XY, y, z, R2_Z),
        ]
    }

    /// See [`Lanes3::sub_from_run`].
    ///
    /// # Safety
    /// `p` points to 24 f64 no other thread touches; the CPU has AVX-512F.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub unsafe fn sub(p: *mut f64, t: &Lanes3, then: Option<(&Lanes3, f64)>) {
        let t = interleave(t);
        let s = then.map(|(s, sign)| (interleave(s), _mm512_set1_pd(sign)));
        for k in 0..3 {
            // SAFETY: the caller's.
            unsafe {
                let mut v = _mm512_sub_pd(_mm512_loadu_pd(p.add(8 * k)), t[k]);
                if let Some((s, sign)) = s {
                    v = _mm512_add_pd(v, _mm512_mul_pd(sign, s[k]));
                }
                _mm512_storeu_pd(p.add(8 * k), v);
            }
        }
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
        // SAFETY: every index is clamped to 0..x.len().
        self.fill_with(|l| hinges[l].map(|i| unsafe { *x.get_unchecked((i as usize).min(last)) }));
    }

    /// Evaluates [`LANES`] hinges of a run (see `Topology::hinge_runs`): lane l has the beads
    /// `beads[r] + l`, read as four contiguous stretches of `x`.
    /// With `AVX512` the caller must run with AVX-512F (see [`Lanes3::from_run`]).
    #[inline(always)]
    pub fn fill_run<const AVX512: bool>(&mut self, x: &[Vec3], beads: [u32; 4]) {
        let rows = beads.map(|b| Lanes3::from_run::<AVX512>(x, b as usize));
        self.fill_with(|l| rows.each_ref().map(|row| row.get(l)));
    }

    #[inline(always)]
    fn fill_with(&mut self, beads: impl Fn(usize) -> [Vec3; 4]) {
        for l in 0..LANES {
            let [a, b, c, d] = beads(l);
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

    /// The run transposes: lane l is bead base + l, the scatter subtracts (and adds σ·s) in
    /// place, and the AVX-512 versions (where the CPU has them) give the same bits.
    #[test]
    fn run_transposes_are_exact() {
        let v: Vec<Vec3> = (0..13)
            .map(|i| {
                let t = i as f64;
                Vec3::new((t * 0.7).sin(), (t * 1.3).cos() * 3.0, t * 0.1 - 0.5)
            })
            .collect();
        let base = 3;
        let l = Lanes3::from_run::<false>(&v, base);
        for k in 0..LANES {
            assert_eq!(l.get(k), v[base + k]);
        }
        let s = Lanes3::from_run::<false>(&v, base + 2);
        #[cfg(target_arch = "x86_64")]
        let avx512 = std::arch::is_x86_feature_detected!("avx512f");
        #[cfg(not(target_arch = "x86_64"))]
        let avx512 = false;
        if avx512 {
            let w = Lanes3::from_run::<true>(&v, base);
            for k in 0..LANES {
                assert_eq!(w.get(k), v[base + k]);
            }
        }
        for then in [None, Some((&s, 1.0)), Some((&s, -1.0))] {
            let mut a = v.clone();
            // SAFETY: base + LANES ≤ a.len(); one thread.
            unsafe { l.sub_from_run::<false>(a.as_mut_ptr(), base, then) };
            for (k, p) in a.iter().enumerate() {
                let want = if (base..base + LANES).contains(&k) {
                    let j = k - base;
                    let t = v[k] - l.get(j);
                    then.map_or(t, |(s, sign)| t + s.get(j) * sign)
                } else {
                    v[k]
                };
                assert_eq!(
                    p.to_array().map(f64::to_bits),
                    want.to_array().map(f64::to_bits)
                );
            }
            if avx512 {
                let mut b = v.clone();
                // SAFETY: as above; the CPU has AVX-512F.
                unsafe { l.sub_from_run::<true>(b.as_mut_ptr(), base, then) };
                assert_eq!(a, b);
            }
        }
    }

    #[test]
    fn degenerate_triangle_is_reported() {
        let [a, b, c, _] = folded(0.0);
        assert!(hinge_geometry(a, b, c, b + (c - b) * 0.3).is_none());
    }
}
