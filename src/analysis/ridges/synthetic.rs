//! Sheets whose ridges are known exactly, and the scores of a detected network against them:
//! what the ridge analysis is validated on (tests/ridges.rs, docs/ridges.md).
//!
//! A *polyhedral* sheet lifts each reference site (x, y) to z = min_k (a_k x + b_k y + c_k):
//! its facets are the planes' regions and its ridges the segments where two planes meet as the
//! minimum. One fold (two planes), two crossing folds (a four-sided pyramid) and random
//! polyhedra are of this kind. A *d-cone* is a cone z = −s·r with a plane cutting a sector:
//! z = min(−s·r, −s·x/cos φ0), two straight ridges at φ = ±φ0 from the apex to the rim, and a
//! smoothly curved (ridge-free) cone elsewhere. Noise: each bead displaced by a uniform draw in
//! (−noise, noise) per coordinate, reproducibly from a seed.

use super::mesh::{midpoint, Mesh};
use super::RidgeNetwork;
use crate::rng::{Noise, STREAM_INIT};
use crate::Vec3;
use serde::Serialize;

/// A synthetic state and its truth.
#[derive(Debug, Clone)]
pub struct Synthetic {
    pub name: String,
    pub x: Vec<Vec3>,
    /// The true ridges as straight segments on the reference plane.
    pub segments: Vec<[[f64; 2]; 2]>,
}

fn noisy(mut x: Vec<Vec3>, noise: f64, seed: u64) -> Vec<Vec3> {
    if noise > 0.0 {
        let mut g = Noise::new(seed).at(STREAM_INIT, 0);
        for p in &mut x {
            let [a, b, c] = g.next3();
            *p += Vec3::new(a, b, c) * (2.0 * noise);
        }
    }
    x
}

fn plane_min(planes: &[[f64; 3]], x: f64, y: f64) -> (usize, f64) {
    planes
        .iter()
        .enumerate()
        .map(|(k, p)| (k, p[0] * x + p[1] * y + p[2]))
        .fold(
            (usize::MAX, f64::INFINITY),
            |a, b| if b.1 < a.1 { b } else { a },
        )
}

/// The sheet lifted onto the lower envelope of `planes` ([a, b, c]: z = a x + b y + c), within
/// the disc of radius `radius`; the true ridges traced along each pair's intersection line.
pub fn polyhedral(
    name: &str,
    flat: &[Vec3],
    radius: f64,
    planes: &[[f64; 3]],
    noise: f64,
    seed: u64,
) -> Synthetic {
    let x: Vec<Vec3> = flat
        .iter()
        .map(|p| Vec3::new(p.x, p.y, plane_min(planes, p.x, p.y).1))
        .collect();
    let mut segments = Vec::new();
    let step = 0.01;
    for k in 0..planes.len() {
        for l in k + 1..planes.len() {
            let (da, db, dc) = (
                planes[k][0] - planes[l][0],
                planes[k][1] - planes[l][1],
                planes[k][2] - planes[l][2],
            );
            let nn = (da * da + db * db).sqrt();
            if nn < 1e-12 {
                continue;
            }
            // The line da x + db y + dc = 0: foot point and direction.
            let (p0, t) = (
                [-dc * da / (nn * nn), -dc * db / (nn * nn)],
                [-db / nn, da / nn],
            );
            let mut run: Option<[f64; 2]> = None;
            let mut last = [0.0; 2];
            let m = (radius / step).ceil() as i64;
            for i in -m..=m {
                let s = i as f64 * step;
                let q = [p0[0] + s * t[0], p0[1] + s * t[1]];
                let inside = q[0].hypot(q[1]) <= radius;
                let zk = planes[k][0] * q[0] + planes[k][1] * q[1] + planes[k][2];
                let on = inside && plane_min(planes, q[0], q[1]).1 >= zk - 1e-9;
                match (on, run) {
                    (true, None) => run = Some(q),
                    (false, Some(a)) => {
                        segments.push([a, last]);
                        run = None;
                    }
                    _ => {}
                }
                last = q;
            }
            if let Some(a) = run {
                segments.push([a, last]);
            }
        }
    }
    segments.retain(|s| (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]) > 0.5);
    Synthetic {
        name: name.into(),
        x: noisy(x, noise, seed),
        segments,
    }
}

/// One straight fold along y = y0, the two sides at `angle_deg` to each other's plane.
pub fn fold(flat: &[Vec3], radius: f64, y0: f64, angle_deg: f64, noise: f64) -> Synthetic {
    let s = (0.5 * angle_deg.to_radians()).tan();
    polyhedral(
        "fold",
        flat,
        radius,
        &[[0.0, s, -s * y0], [0.0, -s, s * y0]],
        noise,
        1,
    )
}

/// Two folds crossing at the centre: the pyramid z = −s|x| − s|y|.
pub fn crossing(flat: &[Vec3], radius: f64, angle_deg: f64, noise: f64) -> Synthetic {
    let s = (0.5 * angle_deg.to_radians()).tan();
    let planes = [[s, s, 0.0], [s, -s, 0.0], [-s, s, 0.0], [-s, -s, 0.0]];
    polyhedral("crossing", flat, radius, &planes, noise, 2)
}

/// A random polyhedral sheet whose facets are the Voronoi cells of `n` random points in the
/// disc (at least `spacing` apart): the planes tangent to the paraboloid z = −c·r²/2 at those
/// points, whose lower envelope has exactly the Voronoi diagram as its ridges. Adjacent facets
/// meet at a dihedral angle of about atan(c·d), d the distance of their points; c is chosen so
/// that it is `angle_deg` at d = `spacing`.
pub fn random_polyhedron(
    flat: &[Vec3],
    radius: f64,
    n: usize,
    spacing: f64,
    angle_deg: f64,
    noise: f64,
    seed: u64,
) -> Synthetic {
    let mut g = Noise::new(seed).at(STREAM_INIT, 1);
    let mut points: Vec<[f64; 2]> = Vec::new();
    let mut tries = 0;
    while points.len() < n && tries < 100_000 {
        tries += 1;
        let [u, v, _] = g.next3();
        let p = [2.0 * u * radius, 2.0 * v * radius];
        if p[0].hypot(p[1]) < radius
            && points
                .iter()
                .all(|q| (q[0] - p[0]).hypot(q[1] - p[1]) >= spacing)
        {
            points.push(p);
        }
    }
    let c = angle_deg.to_radians().tan() / spacing;
    // Tangent plane at p: z = −c p·q + c|p|²/2.
    let planes: Vec<[f64; 3]> = points
        .iter()
        .map(|p| [-c * p[0], -c * p[1], 0.5 * c * (p[0] * p[0] + p[1] * p[1])])
        .collect();
    polyhedral("polyhedron", flat, radius, &planes, noise, seed)
}

/// A d-cone: the cone z = −s·r with the sector |φ| < φ0 cut flat by the plane through the two
/// rulings at ±φ0 (s = tan of `slope_deg`).
pub fn dcone(flat: &[Vec3], radius: f64, slope_deg: f64, phi0_deg: f64, noise: f64) -> Synthetic {
    let s = slope_deg.to_radians().tan();
    let phi0 = phi0_deg.to_radians();
    let x = flat
        .iter()
        .map(|p| {
            let cone = -s * p.x.hypot(p.y);
            let plane = -s * p.x / phi0.cos();
            Vec3::new(p.x, p.y, cone.min(plane))
        })
        .collect();
    let segments = [phi0, -phi0]
        .iter()
        .map(|&a| [[0.0, 0.0], [radius * a.cos(), radius * a.sin()]])
        .collect();
    Synthetic {
        name: "d-cone".into(),
        x: noisy(x, noise, 3),
        segments,
    }
}

/// Distance from q to the segment s on the reference plane.
fn to_segment(q: [f64; 2], s: &[[f64; 2]; 2]) -> f64 {
    let (d0, d1) = (s[1][0] - s[0][0], s[1][1] - s[0][1]);
    let l2 = d0 * d0 + d1 * d1;
    let t = if l2 > 0.0 {
        (((q[0] - s[0][0]) * d0 + (q[1] - s[0][1]) * d1) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (q[0] - s[0][0] - t * d0).hypot(q[1] - s[0][1] - t * d1)
}

/// How a detected network compares with the truth.
#[derive(Debug, Clone, Serialize)]
pub struct Score {
    pub case: String,
    pub true_ridges: usize,
    pub found_ridges: usize,
    pub true_length: f64,
    pub found_length: f64,
    /// Fraction of detected ridge hinges within `tol` of a true ridge.
    pub precision: f64,
    /// Fraction of points along the true ridges (every 0.5) within `tol` of a detected ridge
    /// hinge.
    pub recall: f64,
    /// Per true segment, the length of detected ridge hinges' edges near it over its length
    /// (1 = fully covered); the worst of them.
    pub worst_coverage: f64,
    /// Per true segment, the detected ridge with most of its hinges near it (its match), and
    /// |length of the match / length of the segment − 1|: the median and the largest over the
    /// segments (NaN when nothing matched).
    pub median_length_error: f64,
    pub worst_length_error: f64,
}

/// Scores `net` against the truth of `syn`, a hinge counting as on a ridge within `tol` lattice
/// units of its shared edge's midpoint.
pub fn score(mesh: &Mesh, net: &RidgeNetwork, syn: &Synthetic, tol: f64) -> Score {
    let found: Vec<[f64; 2]> = net
        .ridges
        .iter()
        .flat_map(|r| r.hinges.iter())
        .map(|&h| {
            let [_, b, c, _] = mesh.hinges[h as usize];
            midpoint(mesh.flat, b, c)
        })
        .collect();
    let near_truth = found
        .iter()
        .filter(|&&q| syn.segments.iter().any(|s| to_segment(q, s) <= tol))
        .count();
    let precision = if found.is_empty() {
        0.0
    } else {
        near_truth as f64 / found.len() as f64
    };
    let (mut covered, mut total) = (0usize, 0usize);
    let mut worst: f64 = 1.0;
    for s in &syn.segments {
        let len = (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]);
        let k = (len / 0.5).ceil().max(1.0) as usize;
        let mut c = 0;
        for j in 0..=k {
            let t = j as f64 / k as f64;
            let q = [
                s[0][0] + t * (s[1][0] - s[0][0]),
                s[0][1] + t * (s[1][1] - s[0][1]),
            ];
            if found
                .iter()
                .any(|f| (f[0] - q[0]).hypot(f[1] - q[1]) <= tol)
            {
                c += 1;
            }
        }
        covered += c;
        total += k + 1;
        worst = worst.min(c as f64 / (k + 1) as f64);
    }
    let mut errors: Vec<f64> = syn
        .segments
        .iter()
        .filter_map(|seg| {
            let len = (seg[1][0] - seg[0][0]).hypot(seg[1][1] - seg[0][1]);
            net.ridges
                .iter()
                .map(|r| {
                    let near = r
                        .hinges
                        .iter()
                        .filter(|&&h| {
                            let [_, b, c, _] = mesh.hinges[h as usize];
                            to_segment(midpoint(mesh.flat, b, c), seg) <= tol
                        })
                        .count();
                    (near, r)
                })
                .filter(|(near, r)| 2 * near > r.hinges.len())
                .max_by_key(|(near, r)| (*near, std::cmp::Reverse(r.id)))
                .map(|(_, r)| (r.length / len - 1.0).abs())
        })
        .collect();
    errors.sort_by(f64::total_cmp);
    Score {
        median_length_error: errors.get(errors.len() / 2).copied().unwrap_or(f64::NAN),
        worst_length_error: errors.last().copied().unwrap_or(f64::NAN),
        case: syn.name.clone(),
        true_ridges: syn.segments.len(),
        found_ridges: net.ridges.len(),
        true_length: syn
            .segments
            .iter()
            .map(|s| (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]))
            .sum(),
        found_length: net.ridges.iter().map(|r| r.length).sum(),
        precision,
        recall: if total == 0 {
            1.0
        } else {
            covered as f64 / total as f64
        },
        worst_coverage: if syn.segments.is_empty() { 1.0 } else { worst },
    }
}
