//! ΔV_wedged: the volume of beads pushed into the interstices of the lattice.
//!
//! # Definition
//! Every bead i is a ball B_i of radius `bead_radius` (h/2, h = 0.9 by default) centred at its
//! position x_i. Every triangle t = (p0, p1, p2) of the sheet, extruded by ±`half_thickness`
//! (h/2) along its unit normal n_t = (p1 − p0)×(p2 − p0)/|…|, is the right triangular prism
//!
//! P_t = { p + z·n_t : p ∈ triangle t, |z| ≤ half_thickness },
//!
//! the intersection of 5 half-spaces (2 caps, 3 sides through the edges, perpendicular to the
//! triangle's plane). Then
//!
//! ΔV_wedged = Σ_i Σ_{t ∌ i} vol(B_i ∩ P_t),
//!
//! summed over every bead i and every triangle t of which i is not a vertex (the sheet's own
//! triangles around a bead are excluded; triangles that merely share a neighbour are not).
//! Overlaps of a ball with several triangles are all counted (the prisms of adjacent triangles
//! tile the sheet's slab without overlap where the sheet is flat, so a bead pressed into a flat
//! patch contributes the volume of its part inside the slab, whatever the tiling). Degenerate
//! (zero-area) triangles contribute nothing. In the flat lattice with h = 0.9 the sum is exactly
//! 0: a bead is at least √3/2 ≈ 0.866 > h/2 from every non-incident triangle, and such pairs are
//! rejected by an exact distance test before any quadrature.
//!
//! # Per-pair volume ([`sphere_prism_volume`])
//! In the triangle's frame (origin at the ball's centre, z along n_t) the volume is
//! ∫ dz A(z), A(z) = area(disc of radius ρ(z) = √(r² − z²) ∩ projected triangle), over
//! z ∈ [max(−r, −h − z_c), min(r, h − z_c)] (z_c the centre's height above the plane). The
//! disc–triangle area is exact (sum over the three edges of the signed area of the disc ∩ the
//! triangle (centre, edge): straight pieces inside the circle, circular sectors outside). A(z)
//! is smooth except where ρ(z) equals the distance from the centre to an edge line or to a
//! vertex (singularities of type (ρ − d)^{3/2}). Before any quadrature: an exact distance
//! test (centre to prism ≥ r → exactly 0) and a containment test (ball inside the prism →
//! exactly 4πr³/3).
//!
//! The z-range is split at those (up to 12) breakpoints; on each piece the substitution
//! z = mid + half·(3t − t³)/2 (dz/dt = 0 at both ends) makes the half-integer-power endpoint
//! singularities analytic in t, and t is integrated by [`GAUSS_ORDER`]-point Gauss–Legendre.
//! What limits the convergence is the branch point of A at ρ = 0 (the poles z = ±r), close to a
//! piece's end when the centre projects near an edge line or vertex.
//!
//! Accuracy (measured by the ignored test `quadrature_error_study`: 20 000 random overlaps of
//! a ball r = 0.45 with a randomly distorted unit triangle, h/2 = 0.45, centre anywhere within
//! reach, against 48 points, which agree with 96 points to 4e-12·r³):
//!
//! | points per piece | max rel. error (overlap ≥ 1e-4 ball) | median rel. | max abs. / r³ |
//! |---|---|---|---|
//! | 6  | 4.4e-4 | 4.5e-6  | 1.4e-4 |
//! | 8  | 2.4e-5 | 1.7e-7  | 1.5e-5 |
//! | 10 | 2.9e-6 | 9.0e-9  | 2.9e-6 |
//! | **12 (default)** | **5.0e-7** | **6.4e-10** | **2.8e-7** |
//! | 16 | 2.3e-8 | 4.9e-12 | 3.2e-8 |
//!
//! so the default is far inside the 1% target for any overlap above ~1e-4 of the ball and the
//! absolute error never exceeds ~3e-7·r³ (~3e-8 at r = 0.45). Independently checked against
//! Monte Carlo (4·10⁶ samples, all within 2.3σ), against the exact cap volume for a ball
//! crossing one or both caps or one side of a large prism, and against the exact slab volume
//! for a ball pressed into a tiled flat sheet (Σ over the tiling's prisms; agreement < 1e-6).
//!
//! # Algorithm and determinism
//! Triangles are binned by centroid into a dense cell grid with edge
//! L ≥ r + √(e_max² + h_t²) (e_max the largest centroid–vertex distance, h_t the half
//! thickness), so every triangle whose prism can reach a ball lies in the 27 cells around the
//! ball's centre; the grid is coarsened if it would have more than ~8 cells per triangle, which
//! keeps memory O(N) for any spread. Triangles whose reach exceeds twice the median (bonds
//! stretched across layers, as in the density benchmark's folded state, where they had made every
//! ball try ~10³ triangles) are binned in a second grid of their own; a sheet's triangles all go
//! to the first. A candidate is skipped when the ball cannot reach the cylinder of radius e (the
//! triangle's own centroid–vertex distance) and half height h_t around the centroid along the
//! normal, which holds the prism (on a flat lattice, the second ring of triangles round a bead):
//! such pairs have a volume of exactly zero. Each bead's sum runs over
//! the cells in a fixed order and the triangles of a cell in index order; beads are evaluated in
//! parallel and their sums added in bead order, so the result is bit-identical for any thread
//! count. Cost O(N) for a compact state (each ball meets O(1) triangles).

use crate::Vec3;
use glam::DVec2;
use rayon::prelude::*;
use std::sync::OnceLock;

/// Gauss–Legendre points per smooth piece of the z-integration (see the module doc).
pub const GAUSS_ORDER: usize = 12;

/// Result of [`wedged_volume`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wedged {
    /// ΔV_wedged (length³).
    pub volume: f64,
    /// Number of bead–triangle pairs (bead not a vertex of the triangle) with a positive
    /// overlap volume.
    pub pairs: usize,
}

/// Nodes and weights of n-point Gauss–Legendre on [−1, 1] (Newton on P_n, nodes ascending).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        // Initial guess (Tricomi), the i-th largest root.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let p = if n == 0 { 1.0 } else { p1 };
            let pm = if n == 0 { 0.0 } else { p0 };
            dp = n as f64 * (x * p - pm) / (x * x - 1.0);
            let dx = p / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        // Recompute the derivative at the converged root.
        let (mut p0, mut p1) = (1.0, x);
        for k in 2..=n {
            let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
            p0 = p1;
            p1 = p2;
        }
        if n >= 1 {
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out.push((x, w));
    }
    out.reverse();
    out
}

fn default_rule() -> &'static [(f64, f64)] {
    static RULE: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    RULE.get_or_init(|| gauss_legendre(GAUSS_ORDER))
}

/// Signed area of disc(0, R) ∩ triangle (0, a, b) (positive when a → b is counter-clockwise).
#[inline]
fn edge_area(a: DVec2, b: DVec2, r2: f64) -> f64 {
    let d = b - a;
    let qa = d.dot(d);
    if qa <= 0.0 {
        return 0.0;
    }
    let sector = |p: DVec2, q: DVec2| 0.5 * r2 * p.perp_dot(q).atan2(p.dot(q));
    let qb = a.dot(d);
    let qc = a.dot(a) - r2;
    let disc = qb * qb - qa * qc;
    if disc <= 0.0 {
        return sector(a, b);
    }
    let s = disc.sqrt();
    let t1 = ((-qb - s) / qa).clamp(0.0, 1.0);
    let t2 = ((-qb + s) / qa).clamp(0.0, 1.0);
    let p1 = a + d * t1;
    let p2 = a + d * t2;
    sector(a, p1) + 0.5 * p1.perp_dot(p2) + sector(p2, b)
}

/// Area of disc(0, √r2) ∩ the counter-clockwise triangle v.
#[inline]
fn disc_triangle_area(v: &[DVec2; 3], r2: f64) -> f64 {
    (edge_area(v[0], v[1], r2) + edge_area(v[1], v[2], r2) + edge_area(v[2], v[0], r2)).max(0.0)
}

/// The per-pair volume, exposed for tests: ball (centre `c`, radius `r`) ∩ the prism of the
/// triangle (p0, p1, p2) extruded by ±`half_thickness` along its unit normal.
pub fn sphere_prism_volume(c: Vec3, r: f64, tri: [Vec3; 3], half_thickness: f64) -> f64 {
    sphere_prism_volume_with(c, r, tri, half_thickness, default_rule())
}

fn sphere_prism_volume_with(
    c: Vec3,
    r: f64,
    tri: [Vec3; 3],
    half_thickness: f64,
    rule: &[(f64, f64)],
) -> f64 {
    let h = half_thickness;
    if r.is_nan() || r <= 0.0 || h.is_nan() || h <= 0.0 {
        return 0.0;
    }
    let e = tri[1] - tri[0];
    let nn = e.cross(tri[2] - tri[0]);
    let nlen = nn.length();
    let elen = e.length();
    if nlen.is_nan() || nlen <= 0.0 || elen.is_nan() || elen <= 0.0 {
        return 0.0;
    }
    let n = nn / nlen;
    let e1 = e / elen;
    let e2 = n.cross(e1);
    let q = [tri[0] - c, tri[1] - c, tri[2] - c];
    // Height of the centre above the triangle's plane.
    let zc = -(q[0].dot(n) + q[1].dot(n) + q[2].dot(n)) / 3.0;
    if zc.abs() >= h + r {
        return 0.0;
    }
    // Counter-clockwise 2D triangle, relative to the projected centre.
    let v = [
        DVec2::new(q[0].dot(e1), q[0].dot(e2)),
        DVec2::new(q[1].dot(e1), q[1].dot(e2)),
        DVec2::new(q[2].dot(e1), q[2].dot(e2)),
    ];
    // Signed distances of the projected centre to the edge lines (positive inside) and the
    // in-plane distance to the triangle.
    let mut s = [0.0; 3];
    let mut inside = true;
    let mut d_in2 = f64::INFINITY;
    for k in 0..3 {
        let a = v[k];
        let b = v[(k + 1) % 3];
        let d = b - a;
        let len2 = d.length_squared();
        s[k] = a.perp_dot(b) / len2.sqrt();
        if s[k] < 0.0 {
            inside = false;
        }
        let t = (-a.dot(d) / len2).clamp(0.0, 1.0);
        d_in2 = d_in2.min((a + d * t).length_squared());
    }
    if inside {
        d_in2 = 0.0;
    }
    let dz = (zc.abs() - h).max(0.0);
    let r2 = r * r;
    if d_in2 + dz * dz >= r2 {
        return 0.0;
    }
    if inside && zc.abs() + r <= h && s.iter().all(|&sk| sk >= r) {
        return 4.0 / 3.0 * std::f64::consts::PI * r * r2;
    }
    // z relative to the centre.
    let zlo = (-r).max(-h - zc);
    let zhi = r.min(h - zc);
    if zhi <= zlo {
        return 0.0;
    }
    // Cuts of the z-range: its ends and where ρ(z) = an edge-line or a vertex distance.
    let mut cuts = [0.0f64; 14];
    let mut m = 0;
    cuts[m] = zlo;
    m += 1;
    let dists = [
        s[0].abs(),
        s[1].abs(),
        s[2].abs(),
        v[0].length(),
        v[1].length(),
        v[2].length(),
    ];
    for &b in &dists {
        if b < r {
            let zb = (r2 - b * b).sqrt();
            for z in [-zb, zb] {
                if z > zlo && z < zhi {
                    cuts[m] = z;
                    m += 1;
                }
            }
        }
    }
    cuts[m] = zhi;
    m += 1;
    let cuts = &mut cuts[..m];
    // Insertion sort (≤ 14 values).
    for i in 1..cuts.len() {
        let mut j = i;
        while j > 0 && cuts[j - 1] > cuts[j] {
            cuts.swap(j - 1, j);
            j -= 1;
        }
    }
    let mut vol = 0.0;
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b <= a {
            continue;
        }
        let mid = 0.5 * (a + b);
        let half = 0.5 * (b - a);
        let mut piece = 0.0;
        // z = mid + half·(3t − t³)/2: dz/dt vanishes at both ends, which turns the
        // (z − a)^{k/2} endpoint singularities into analytic functions of t.
        for &(t, wt) in rule {
            let z = mid + half * 0.5 * t * (3.0 - t * t);
            let rho2 = (r2 - z * z).max(0.0);
            piece += wt * 1.5 * (1.0 - t * t) * disc_triangle_area(&v, rho2);
        }
        vol += half * piece;
    }
    vol.clamp(0.0, 4.0 / 3.0 * std::f64::consts::PI * r * r2)
}

/// A triangle as the search for its beads sees it.
#[derive(Clone, Copy)]
struct Near {
    /// Centroid.
    g: Vec3,
    /// Unit normal (zero for a degenerate triangle).
    n: Vec3,
    /// Largest distance of a vertex from the centroid.
    ext: f64,
    /// Squared centroid distance beyond which no ball meets the prism.
    reach2: f64,
    /// Index in the triangle list.
    t: u32,
}

/// Triangles binned by centroid in a dense grid of cells of edge ≥ their largest reach, so that
/// every triangle whose prism can meet a ball lies in the 27 cells around the ball's centre; the
/// grid is coarsened if it would have more than ~8 cells per triangle (memory O(N) for any
/// spread). A cell's triangles are contiguous, in index order.
struct TriangleGrid {
    lo: Vec3,
    cell: f64,
    dims: [i64; 3],
    start: Vec<u32>,
    sorted: Vec<Near>,
}

impl TriangleGrid {
    fn new(geometry: Vec<Near>) -> Self {
        let nt = geometry.len();
        let reach_max = geometry.iter().map(|q| q.reach2).fold(0.0, f64::max).sqrt();
        let (lo, hi) = geometry.iter().fold(
            (Vec3::splat(f64::INFINITY), Vec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), q| (lo.min(q.g), hi.max(q.g)),
        );
        if nt == 0 {
            return TriangleGrid {
                lo: Vec3::ZERO,
                cell: 1.0,
                dims: [1; 3],
                start: vec![0, 0],
                sorted: Vec::new(),
            };
        }
        let span = (hi - lo).max(Vec3::ZERO);
        let cap = (8 * nt + 4096) as f64;
        let mut cell = reach_max * (1.0 + 1e-9);
        let dims = |cell: f64| {
            [
                (span.x / cell).floor() + 1.0,
                (span.y / cell).floor() + 1.0,
                (span.z / cell).floor() + 1.0,
            ]
        };
        loop {
            let d = dims(cell);
            if d[0] * d[1] * d[2] <= cap {
                break;
            }
            cell *= 1.5;
        }
        let d = dims(cell);
        let mut grid = TriangleGrid {
            lo,
            cell,
            dims: [d[0] as i64, d[1] as i64, d[2] as i64],
            start: Vec::new(),
            sorted: Vec::new(),
        };
        let ncell = grid.dims.iter().product::<i64>() as usize;
        let mut start = vec![0u32; ncell + 1];
        let tcell: Vec<usize> = geometry
            .par_iter()
            .with_min_len(crate::par::CHUNK)
            .map(|q| {
                let c = grid.coord(q.g);
                grid.flat_id(std::array::from_fn(|a| c[a].clamp(0, grid.dims[a] - 1)))
            })
            .collect();
        for &c in &tcell {
            start[c + 1] += 1;
        }
        for i in 0..ncell {
            start[i + 1] += start[i];
        }
        // The triangles' data in cell order (a cell's candidates are contiguous in memory).
        let mut fill = start.clone();
        let mut items = vec![0u32; nt];
        for (t, &c) in tcell.iter().enumerate() {
            items[fill[c] as usize] = t as u32;
            fill[c] += 1;
        }
        grid.sorted = items
            .par_iter()
            .with_min_len(crate::par::CHUNK)
            .map(|&t| geometry[t as usize])
            .collect();
        grid.start = start;
        grid
    }

    fn coord(&self, p: Vec3) -> [i64; 3] {
        let u = (p - self.lo) / self.cell;
        [u.x.floor() as i64, u.y.floor() as i64, u.z.floor() as i64]
    }

    fn flat_id(&self, c: [i64; 3]) -> usize {
        ((c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]) as usize
    }

    /// Calls `f` on the triangles of the 27 cells around `c`, in a fixed order.
    fn near(&self, c: Vec3, mut f: impl FnMut(&Near)) {
        if self.sorted.is_empty() {
            return;
        }
        let ci = self.coord(c);
        let [nx, ny, nz] = self.dims;
        for kz in (ci[2] - 1).max(0)..=(ci[2] + 1).min(nz - 1) {
            for ky in (ci[1] - 1).max(0)..=(ci[1] + 1).min(ny - 1) {
                for kx in (ci[0] - 1).max(0)..=(ci[0] + 1).min(nx - 1) {
                    let id = self.flat_id([kx, ky, kz]);
                    for q in &self.sorted[self.start[id] as usize..self.start[id + 1] as usize] {
                        f(q);
                    }
                }
            }
        }
    }
}

/// ΔV_wedged of the state `x` (see the module doc for the definition), with balls of radius
/// `bead_radius` and prisms of half-thickness `half_thickness` (both h/2 in the paper).
pub fn wedged_volume(
    x: &[Vec3],
    triangles: &[[u32; 3]],
    bead_radius: f64,
    half_thickness: f64,
) -> Wedged {
    let none = Wedged {
        volume: 0.0,
        pairs: 0,
    };
    if x.is_empty()
        || triangles.is_empty()
        || bead_radius.is_nan()
        || bead_radius <= 0.0
        || half_thickness.is_nan()
        || half_thickness <= 0.0
    {
        return none;
    }
    let r = bead_radius;
    let h = half_thickness;
    // Per triangle: centroid, unit normal (zero if degenerate), the largest vertex distance
    // from the centroid, and the squared reach (centroid distance beyond which no ball can meet
    // the prism).
    let geometry: Vec<Near> = triangles
        .par_iter()
        .with_min_len(crate::par::CHUNK)
        .enumerate()
        .map(|(t, tri)| {
            let p = [x[tri[0] as usize], x[tri[1] as usize], x[tri[2] as usize]];
            let g = (p[0] + p[1] + p[2]) / 3.0;
            let ext2 = p
                .iter()
                .map(|&pk| pk.distance_squared(g))
                .fold(0.0, f64::max);
            let reach = r + (ext2 + h * h).sqrt();
            Near {
                g,
                n: (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero(),
                ext: ext2.sqrt(),
                reach2: reach * reach,
                t: t as u32,
            }
        })
        .collect();
    // Triangles far larger than the typical one (bonds stretched across layers, as in a folded
    // test state) would set the cell edge of one grid for all: they get a second grid of their
    // own. A sheet's triangles are all alike and all go to the first, whose cells are then
    // exactly those of a single grid.
    let typical = {
        let mut reach: Vec<f64> = geometry.iter().map(|q| q.reach2).collect();
        let mid = reach.len() / 2;
        *reach.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    let (small, large): (Vec<Near>, Vec<Near>) = geometry
        .into_iter()
        .partition(|q| q.reach2 <= 4.0 * typical);
    let grids = [TriangleGrid::new(small), TriangleGrid::new(large)];
    // A ball that cannot reach the cylinder of radius `ext` around the centroid, ±h along the
    // normal, which holds the prism, meets none of it: (radial excess)² + (axial excess)² ≥ r²,
    // with a margin far above rounding so that every pair skipped has a volume of exactly 0.
    let far2 = r * r * (1.0 + 1e-9);

    let per_bead = |i: usize| -> (f64, u32) {
        let c = x[i];
        let mut vol = 0.0;
        let mut pairs = 0u32;
        for grid in &grids {
            grid.near(c, |q| {
                let dc = c - q.g;
                let d2 = dc.length_squared();
                if d2 >= q.reach2 {
                    return;
                }
                if q.n != Vec3::ZERO {
                    let zc = dc.dot(q.n);
                    let radial = ((d2 - zc * zc).max(0.0).sqrt() - q.ext).max(0.0);
                    let axial = (zc.abs() - h).max(0.0);
                    if radial * radial + axial * axial >= far2 {
                        return;
                    }
                }
                let tri = triangles[q.t as usize];
                if tri.contains(&(i as u32)) {
                    return;
                }
                let p = [x[tri[0] as usize], x[tri[1] as usize], x[tri[2] as usize]];
                let v = sphere_prism_volume(c, r, p, h);
                if v > 0.0 {
                    vol += v;
                    pairs += 1;
                }
            });
        }
        (vol, pairs)
    };
    let results: Vec<(f64, u32)> = (0..x.len())
        .into_par_iter()
        .with_min_len(crate::par::CHUNK)
        .map(per_bead)
        .collect();
    let mut out = none;
    for (v, p) in results {
        out.volume += v;
        out.pairs += p as usize;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sheet::Sheet;
    use std::f64::consts::PI;

    const R: f64 = 0.45;
    const H: f64 = 0.45;

    /// splitmix64.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform on [0, 1).
        fn uni(&mut self) -> f64 {
            (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
        }
        fn sym(&mut self) -> f64 {
            2.0 * self.uni() - 1.0
        }
        fn vec(&mut self) -> Vec3 {
            Vec3::new(self.sym(), self.sym(), self.sym())
        }
        fn rotation(&mut self) -> glam::DQuat {
            loop {
                let q = glam::DVec4::new(self.sym(), self.sym(), self.sym(), self.sym());
                let l = q.length();
                if l > 0.1 && l < 1.0 {
                    let q = q / l;
                    return glam::DQuat::from_xyzw(q.x, q.y, q.z, q.w);
                }
            }
        }
    }

    fn ball(r: f64) -> f64 {
        4.0 / 3.0 * PI * r * r * r
    }

    /// Volume of the ball r whose centre is at signed distance `d` inside a half-space.
    fn half_space_ball(r: f64, d: f64) -> f64 {
        if d >= r {
            return ball(r);
        }
        if d <= -r {
            return 0.0;
        }
        let cap = r - d; // height of the part outside
        ball(r) - PI * cap * cap * (3.0 * r - cap) / 3.0
    }

    fn in_prism(p: Vec3, tri: [Vec3; 3], h: f64) -> bool {
        let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
        if (p - tri[0]).dot(n).abs() > h {
            return false;
        }
        (0..3).all(|k| {
            let a = tri[k];
            let b = tri[(k + 1) % 3];
            (b - a).cross(p - a).dot(n) >= 0.0
        })
    }

    /// Monte Carlo estimate (value, σ) with `n` samples uniform in the ball.
    fn monte_carlo(c: Vec3, r: f64, tri: [Vec3; 3], h: f64, n: usize, seed: u64) -> (f64, f64) {
        let mut rng = Rng(seed);
        let mut hits = 0usize;
        let mut k = 0;
        while k < n {
            let u = rng.vec();
            if u.length_squared() > 1.0 {
                continue;
            }
            k += 1;
            if in_prism(c + u * r, tri, h) {
                hits += 1;
            }
        }
        let p = hits as f64 / n as f64;
        (p * ball(r), ball(r) * (p * (1.0 - p) / n as f64).sqrt())
    }

    /// A generic (rotated, translated, slightly distorted) unit triangle.
    fn generic_triangle() -> ([Vec3; 3], glam::DQuat, Vec3) {
        let q = glam::DQuat::from_axis_angle(Vec3::new(0.3, -0.5, 0.8).normalize(), 0.77);
        let off = Vec3::new(1.3, -2.1, 0.4);
        let flat = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.05, 0.02, 0.0),
            Vec3::new(0.47, 0.88, 0.0),
        ];
        (flat.map(|p| q * p + off), q, off)
    }

    #[test]
    fn gauss_legendre_is_exact_for_polynomials() {
        for n in [1, 2, 5, 8, 48] {
            let rule = gauss_legendre(n);
            let w: f64 = rule.iter().map(|&(_, w)| w).sum();
            assert!((w - 2.0).abs() < 1e-13, "n = {n}");
            let deg = 2 * n - 1;
            let m: f64 = rule.iter().map(|&(x, w)| w * x.powi(deg as i32 - 1)).sum();
            let exact = if (deg - 1) % 2 == 0 {
                2.0 / deg as f64
            } else {
                0.0
            };
            assert!((m - exact).abs() < 1e-13, "n = {n}: {m} vs {exact}");
        }
    }

    #[test]
    fn flat_sheet_is_exactly_zero() {
        let s = Sheet::disc(8.5);
        let w = wedged_volume(&s.flat, &s.topology.triangles, R, H);
        assert_eq!(w.volume, 0.0);
        assert_eq!(w.pairs, 0);
    }

    #[test]
    fn limits() {
        let big = [
            Vec3::new(-50.0, -50.0, 0.0),
            Vec3::new(60.0, -40.0, 0.0),
            Vec3::new(0.0, 70.0, 0.0),
        ];
        // Entirely inside.
        let c = Vec3::new(1.0, 2.0, 0.3);
        assert_eq!(sphere_prism_volume(c, R, big, 5.0), ball(R));
        // Far away: above, beside, and beyond a vertex.
        assert_eq!(sphere_prism_volume(c + Vec3::Z * 10.0, R, big, 5.0), 0.0);
        assert_eq!(
            sphere_prism_volume(Vec3::new(200.0, 0.0, 0.0), R, big, 5.0),
            0.0
        );
        // Just touching the cap from outside: zero.
        assert_eq!(
            sphere_prism_volume(Vec3::new(0.0, 0.0, 5.45), R, big, 5.0),
            0.0
        );
        // Crossing only the cap (the quadrature path): exact cap volume.
        for d in [-0.4, -0.2, 0.0, 0.1, 0.3, 0.44] {
            let c = Vec3::new(0.5, -0.3, H - d);
            let v = sphere_prism_volume(c, R, big, H);
            let e = half_space_ball(R, d);
            assert!((v - e).abs() < 1e-6 * ball(R), "cap d = {d}: {v} vs {e}");
        }
        // Crossing both caps of a thin slab: ball minus two caps.
        let c = Vec3::new(0.5, -0.3, 0.1);
        let v = sphere_prism_volume(c, R, big, 0.2);
        let e = ball(R) - (ball(R) - half_space_ball(R, 0.1)) - (ball(R) - half_space_ball(R, 0.3));
        assert!((v - e).abs() < 1e-6 * ball(R), "slab: {v} vs {e}");
        // Crossing one side of a thick prism: cap volume.
        let side = [big[0], big[1]];
        let u = (side[1] - side[0]).normalize();
        let inward = Vec3::Z.cross(u);
        let foot = side[0] + u * 30.0;
        for d in [-0.3, 0.0, 0.2] {
            let v = sphere_prism_volume(foot + inward * d, R, big, 5.0);
            let e = half_space_ball(R, d);
            assert!((v - e).abs() < 1e-6 * ball(R), "side d = {d}: {v} vs {e}");
        }
        // Degenerate triangle and zero thickness.
        let degen = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        assert_eq!(sphere_prism_volume(Vec3::ZERO, R, degen, H), 0.0);
        assert_eq!(sphere_prism_volume(c, R, big, 0.0), 0.0);
    }

    #[test]
    fn against_monte_carlo() {
        let (tri, q, _) = generic_triangle();
        let n = q * Vec3::Z;
        let g = (tri[0] + tri[1] + tri[2]) / 3.0;
        let e_mid = 0.5 * (tri[0] + tri[1]);
        let out_of_v0 = (tri[0] - g).normalize();
        let out_of_e01 = (e_mid - tri[2]).reject_from(tri[1] - tri[0]).normalize();
        let cases = [
            ("centre inside", g + n * 0.1),
            ("on an edge", e_mid),
            ("near a vertex", tri[0] + out_of_v0 * 0.1 - n * 0.05),
            ("outside a vertex", tri[0] + out_of_v0 * 0.3),
            ("partly above the cap", g + n * 0.7),
            (
                "above the cap near an edge",
                e_mid + n * 0.6 + out_of_e01 * 0.1,
            ),
            ("outside a side", e_mid + out_of_e01 * 0.3 + n * 0.2),
        ];
        let samples = 4_000_000;
        for (k, (name, c)) in cases.iter().enumerate() {
            let v = sphere_prism_volume(*c, R, tri, H);
            let (mc, sigma) = monte_carlo(*c, R, tri, H, samples, 17 + k as u64);
            let quad_err = 1e-6 * v;
            eprintln!(
                "{name:28}: quadrature {v:.6e}, MC {mc:.6e} ± {sigma:.1e}, diff/σ = {:.2}",
                (v - mc) / sigma
            );
            assert!(v > 0.0, "{name}");
            assert!(
                (v - mc).abs() <= 3.0 * sigma + quad_err,
                "{name}: {v} vs MC {mc} ± {sigma}"
            );
        }
    }

    /// Two flat discs, the second shifted by (0.3, 0.2, 0.6), its triangles offset by N.
    fn stacked(radius: f64, jiggle: f64, seed: u64) -> (Vec<Vec3>, Vec<[u32; 3]>, usize) {
        let s = Sheet::disc(radius);
        let n = s.beads();
        let mut x = s.flat.clone();
        x.extend(s.flat.iter().map(|&p| p + Vec3::new(0.3, 0.2, 0.6)));
        let mut rng = Rng(seed);
        for p in &mut x {
            *p += rng.vec() * jiggle;
        }
        let mut tris = s.topology.triangles.clone();
        tris.extend(s.topology.triangles.iter().map(|t| t.map(|i| i + n as u32)));
        (x, tris, n)
    }

    #[test]
    fn ball_pressed_into_a_tiled_flat_sheet_gives_the_slab_volume() {
        // Interior beads of the upper sheet: the prisms of the lower sheet tile the slab, so the
        // sum over them is the ball's part inside |z| ≤ h/2: a cap of height r + h/2 − 0.6.
        let (x, tris, n) = stacked(8.5, 0.0, 0);
        let lower = &tris[..tris.len() / 2];
        let expected = ball(R) - half_space_ball(R, 0.6 - H);
        let mut checked = 0;
        for i in n..2 * n {
            if x[i].truncate().length() > 5.0 {
                continue;
            }
            let v: f64 = lower
                .iter()
                .map(|t| sphere_prism_volume(x[i], R, t.map(|k| x[k as usize]), H))
                .sum();
            assert!(
                (v - expected).abs() < 1e-6 * expected,
                "bead {i}: {v} vs {expected}"
            );
            checked += 1;
        }
        assert!(checked > 50);
    }

    /// The grid search finds every overlapping pair a loop over all pairs finds, also with a
    /// few triangles stretched across the stack (which go to the second grid).
    #[test]
    fn grid_matches_brute_force() {
        let (x, tris, _) = stacked(5.5, 0.08, 3);
        // Every 23rd triangle again, its third vertex moved to the bead farthest from its first.
        let farthest = |a: u32| {
            (0..x.len() as u32)
                .max_by(|&i, &j| {
                    let d = |k: u32| x[k as usize].distance_squared(x[a as usize]);
                    d(i).total_cmp(&d(j))
                })
                .unwrap()
        };
        let mut stretched = tris.clone();
        stretched.extend(
            tris.iter()
                .step_by(23)
                .map(|t| [t[0], t[1], farthest(t[0])]),
        );
        // The stretched set has triangles past the second grid's threshold (reach > 2× median).
        let reach = |t: &[u32; 3]| {
            let p = t.map(|k| x[k as usize]);
            let g = (p[0] + p[1] + p[2]) / 3.0;
            let ext = p.iter().map(|q| q.distance(g)).fold(0.0, f64::max);
            R + (ext * ext + H * H).sqrt()
        };
        let mut reaches: Vec<f64> = stretched.iter().map(reach).collect();
        reaches.sort_by(f64::total_cmp);
        assert!(reaches[reaches.len() - 1] > 2.0 * reaches[reaches.len() / 2]);
        for tris in [tris, stretched] {
            let w = wedged_volume(&x, &tris, R, H);
            let mut vol = 0.0;
            let mut pairs = 0;
            for (i, &c) in x.iter().enumerate() {
                for t in &tris {
                    if t.contains(&(i as u32)) {
                        continue;
                    }
                    let v = sphere_prism_volume(c, R, t.map(|k| x[k as usize]), H);
                    if v > 0.0 {
                        vol += v;
                        pairs += 1;
                    }
                }
            }
            assert!(pairs > 0);
            assert_eq!(w.pairs, pairs);
            assert!(
                (w.volume - vol).abs() < 1e-12 * vol,
                "{} vs {vol}",
                w.volume
            );
        }
    }

    #[test]
    fn invariant_under_rotation_and_translation() {
        let (x, tris, n) = stacked(8.5, 0.05, 11);
        let w0 = wedged_volume(&x, &tris, R, H);
        assert!(w0.pairs > 0);
        // Roughly one slab cap per interior bead, on both sheets.
        let cap = ball(R) - half_space_ball(R, 0.6 - H);
        eprintln!(
            "stacked discs: N = {}, ΔV = {:.6}, pairs = {}, ΔV/(2N·cap) = {:.4}",
            x.len(),
            w0.volume,
            w0.pairs,
            w0.volume / (2.0 * n as f64 * cap)
        );
        let mut rng = Rng(99);
        for k in 0..3 {
            let q = rng.rotation();
            let shift = rng.vec() * 100.0;
            let y: Vec<Vec3> = x
                .iter()
                .map(|&p| if k == 0 { p + shift } else { q * p + shift })
                .collect();
            let w = wedged_volume(&y, &tris, R, H);
            let rel = (w.volume - w0.volume).abs() / w0.volume;
            eprintln!("transform {k}: relative change {rel:.2e}");
            assert!(rel < 1e-9, "relative change {rel}");
            assert_eq!(w.pairs, w0.pairs);
        }
    }

    #[test]
    fn thread_count_independent() {
        let (x, tris, _) = stacked(20.5, 0.05, 5);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let three = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let a = one.install(|| wedged_volume(&x, &tris, R, H));
        let b = three.install(|| wedged_volume(&x, &tris, R, H));
        assert_eq!(a.volume.to_bits(), b.volume.to_bits());
        assert_eq!(a.pairs, b.pairs);
    }

    /// The accuracy study quoted in the module doc (`--ignored --nocapture`).
    #[test]
    #[ignore]
    fn quadrature_error_study() {
        let reference = gauss_legendre(48);
        let fine = gauss_legendre(96);
        let mut rng = Rng(2024);
        for order in [6, 8, 10, 12, 16] {
            let rule = gauss_legendre(order);
            let (mut max_rel, mut max_abs, mut max_ref) = (0.0f64, 0.0f64, 0.0f64);
            let mut rels = Vec::new();
            let mut count = 0;
            while count < 20_000 {
                let tri = [
                    Vec3::ZERO + rng.vec() * 0.15,
                    Vec3::X + rng.vec() * 0.15,
                    Vec3::new(0.5, 0.866, 0.0) + rng.vec() * 0.15,
                ];
                let c = Vec3::new(
                    -0.5 + 2.0 * rng.uni(),
                    -0.5 + 2.0 * rng.uni(),
                    1.0 * rng.sym(),
                );
                let v_ref = sphere_prism_volume_with(c, R, tri, H, &reference);
                if v_ref <= 0.0 {
                    continue;
                }
                count += 1;
                let v = sphere_prism_volume_with(c, R, tri, H, &rule);
                let v_fine = sphere_prism_volume_with(c, R, tri, H, &fine);
                max_ref = max_ref.max((v_fine - v_ref).abs() / (R * R * R));
                let abs = (v - v_ref).abs() / (R * R * R);
                max_abs = max_abs.max(abs);
                if v_ref > 1e-4 * ball(R) {
                    let rel = (v - v_ref).abs() / v_ref;
                    max_rel = max_rel.max(rel);
                    rels.push(rel);
                }
            }
            rels.sort_by(|a, b| a.partial_cmp(b).unwrap());
            eprintln!(
                "order {order:2}: max rel (V ≥ 1e-4 ball) {max_rel:.2e}, median {:.2e}, \
                 max abs/r³ {max_abs:.2e}; 48 vs 96 max abs/r³ {max_ref:.2e}",
                rels[rels.len() / 2]
            );
        }
    }

    /// Timing on the paper-size sheet (`--ignored --nocapture`).
    #[test]
    #[ignore]
    fn timing_62k() {
        let s = Sheet::disc(130.9);
        let mut rng = Rng(7);
        let x: Vec<Vec3> = s.flat.iter().map(|&p| p + rng.vec() * 0.3).collect();
        let t = std::time::Instant::now();
        let w = wedged_volume(&x, &s.topology.triangles, R, H);
        let first = t.elapsed();
        let t = std::time::Instant::now();
        let reps = 5;
        for _ in 0..reps {
            std::hint::black_box(wedged_volume(&x, &s.topology.triangles, R, H));
        }
        let per = t.elapsed() / reps;
        eprintln!(
            "N = {}, triangles = {}, threads = {}: ΔV = {:.4}, pairs = {}, first {:?}, mean {:?}",
            x.len(),
            s.topology.triangles.len(),
            rayon::current_num_threads(),
            w.volume,
            w.pairs,
            first,
            per
        );
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let t = std::time::Instant::now();
        one.install(|| std::hint::black_box(wedged_volume(&x, &s.topology.triangles, R, H)));
        eprintln!("1 thread: {:?}", t.elapsed());
    }
}
