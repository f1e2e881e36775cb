//! Where the void grows when the voxel is halved: the diagnostic behind docs/density.md,
//! "Why the small sheet converges slowly".
//!
//!     cargo run --release --example void_residual -- STATE [VOXEL] [--no-corners]
//!
//! STATE is a snapshot or checkpoint (its wall radius is used), VOXEL the coarse voxel (default
//! h/4 = 0.225; r_p = 1, bead radius 0.45 as `crumple analyze`'s defaults); `--no-corners` leaves
//! out the void's exact three-bead corners (`crumple analyze --no-corners`). The z = 0 cross-sections
//! at VOXEL and VOXEL/2 are compared on the coarse cells (every coarse cell centre is a fine one).
//! Each cell void on the fine grid only is classified by the exact distance to the nearest free
//! probe centre, found among the probe positions that touch the wall, one bead, two beads (their
//! circle), three beads (a vertex) or a bead and the wall — the places where the nearest free
//! point of a union of spheres can lie. A cell within r_p of such a free centre belongs to the
//! continuous void (if that centre is reachable), so the coarse grid missed it; the kind of
//! centre says what geometry the grid under-resolves.
use crumple::analysis::void::{void_cross_section, VoidOptions, CELL_VOID};
use crumple::io::state::SavedState;
use crumple::Vec3;
use std::collections::BTreeMap;

const PROBE: f64 = 1.0;
const BEAD: f64 = 0.45;

/// Whether `c` is a free probe centre: inside the probe's sphere `r_in` and outside every bead's
/// exclusion sphere of radius `rb` (both with a relative tolerance, since the candidates lie on
/// those spheres).
fn free(c: Vec3, beads: &[Vec3], rb: f64, r_in: f64) -> bool {
    c.length() <= r_in * (1.0 + 1e-9) && beads.iter().all(|b| c.distance(*b) >= rb * (1.0 - 1e-9))
}

/// The nearest point to `x` on the circle of centre `m`, radius `rho` and normal `n`.
fn on_circle(x: Vec3, m: Vec3, n: Vec3, rho: f64) -> Option<Vec3> {
    let w = x - m;
    let u = w - n * w.dot(n);
    (u.length() > 0.0).then(|| m + u * (rho / u.length()))
}

/// The two points of the circle (m, n, rho) at distance `rb` from `p`.
fn circle_sphere(m: Vec3, n: Vec3, rho: f64, p: Vec3, rb: f64) -> Vec<Vec3> {
    let a = n.any_orthonormal_vector();
    let b = n.cross(a);
    let q = m - p;
    let (qa, qb) = (q.dot(a), q.dot(b));
    let amp = qa.hypot(qb);
    let rhs = (rb * rb - q.length_squared() - rho * rho) / (2.0 * rho);
    if amp == 0.0 || rhs.abs() > amp {
        return Vec::new();
    }
    let (phi, d) = (qb.atan2(qa), (rhs / amp).acos());
    [phi + d, phi - d]
        .iter()
        .map(|t| m + (a * t.cos() + b * t.sin()) * rho)
        .collect()
}

/// The distance from `x` to the nearest free candidate centre and the candidate's kind.
fn nearest_free(x: Vec3, beads: &[Vec3], r_wall: f64) -> (f64, &'static str) {
    let (rb, r_in) = (PROBE + BEAD, r_wall - PROBE);
    let mut best = (f64::INFINITY, "none");
    let mut consider = |c: Vec3, kind: &'static str| {
        let d = x.distance(c);
        if d < best.0 && free(c, beads, rb, r_in) {
            best = (d, kind);
        }
    };
    if x.length() > 0.0 {
        consider(x * (r_in / x.length()), "wall");
    }
    let near: Vec<Vec3> = beads
        .iter()
        .copied()
        .filter(|b| x.distance(*b) <= rb + PROBE)
        .collect();
    for (i, &p) in near.iter().enumerate() {
        if x.distance(p) > 0.0 {
            consider(p + (x - p) * (rb / x.distance(p)), "one bead");
        }
        // Bead and wall: the circle where the sphere of p meets the sphere r_in.
        let lp = p.length();
        let t = (r_in * r_in - rb * rb + lp * lp) / (2.0 * lp);
        if lp > 0.0 && t.abs() < r_in {
            if let Some(c) = on_circle(x, p * (t / lp), p / lp, (r_in * r_in - t * t).sqrt()) {
                consider(c, "bead and wall");
            }
        }
        for (j, &q) in near.iter().enumerate().skip(i + 1) {
            let d = p.distance(q);
            if d == 0.0 || d >= 2.0 * rb {
                continue;
            }
            let (m, n, rho) = ((p + q) * 0.5, (q - p) / d, (rb * rb - d * d / 4.0).sqrt());
            if let Some(c) = on_circle(x, m, n, rho) {
                consider(c, "two beads");
            }
            for &s in &near[j + 1..] {
                for c in circle_sphere(m, n, rho, s, rb) {
                    consider(c, "three beads");
                }
            }
        }
    }
    best
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        return Err("usage: void_residual STATE [VOXEL] [--no-corners]".into());
    };
    let s = SavedState::read(std::path::Path::new(path))?;
    let corners = !args.iter().any(|a| a == "--no-corners");
    let voxel: f64 = args
        .get(2)
        .filter(|a| *a != "--no-corners")
        .map_or(Ok(0.225), |v| v.parse())?;
    let r = s.protocol.radius;
    let coarse = VoidOptions {
        probe_radius: PROBE,
        voxel,
        bead_radius: BEAD,
        corners,
    };
    let fine = VoidOptions {
        voxel: voxel / 2.0,
        ..coarse
    };
    let (c1, c2) = (
        void_cross_section(&s.x, r, &coarse)?,
        void_cross_section(&s.x, r, &fine)?,
    );
    let (v1, v2) = (c1.volume.void_volume, c2.volume.void_volume);
    println!(
        "R = {r:.4}, {} beads: void {v1:.1} at voxel {voxel} -> {v2:.1} at {} ({:+.3}%)",
        s.x.len(),
        voxel / 2.0,
        100.0 * (v2 / v1 - 1.0)
    );
    let (mut both, mut lost) = (0usize, 0usize);
    let mut gained: BTreeMap<&str, [usize; 2]> = BTreeMap::new();
    for j in 0..c1.height {
        for i in 0..c1.width {
            let p = Vec3::new(
                c1.origin + i as f64 * voxel,
                c1.origin + j as f64 * voxel,
                0.0,
            );
            let i2 = ((p.x - c2.origin) / fine.voxel).round() as usize;
            let j2 = ((p.y - c2.origin) / fine.voxel).round() as usize;
            if i2 >= c2.width || j2 >= c2.height {
                continue;
            }
            let a = c1.cells[j * c1.width + i] == CELL_VOID;
            let b = c2.cells[j2 * c2.width + i2] == CELL_VOID;
            match (a, b) {
                (true, true) => both += 1,
                (true, false) => lost += 1,
                (false, true) => {
                    let (d, kind) = nearest_free(p, &s.x, r);
                    gained.entry(kind).or_default()[usize::from(d > PROBE)] += 1;
                }
                (false, false) => {}
            }
        }
    }
    let total: usize = gained.values().map(|g| g[0] + g[1]).sum();
    println!("z = 0 coarse cells: void at both {both}, gained {total}, lost {lost}");
    println!("gained cells by the nearest free centre: [within r_p, beyond r_p]");
    for (kind, g) in &gained {
        println!("  {kind:>14}: {g:?}");
    }
    Ok(())
}
