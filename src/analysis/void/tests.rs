//! Helpers shared by the void's tests (random points, shells, clumps), and the tests of the
//! whole computation: the restricted box against the whole cube, known volumes, convergence
//! with the voxel, invariances and errors. Each step's own tests sit in its file.

use super::*;
use std::f64::consts::PI;

/// The sheet thickness h (bead diameter) of the tests.
pub(super) const H: f64 = 0.9;

/// A small seeded generator (SplitMix64) of uniform numbers in [0, 1), so that the tests' random
/// configurations are the same on every machine.
pub(super) struct SplitMix(pub(super) u64);
impl SplitMix {
    pub(super) fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    pub(super) fn in_ball(&mut self, r: f64) -> Vec3 {
        loop {
            let p = Vec3::new(self.next(), self.next(), self.next()) * 2.0 - Vec3::ONE;
            if p.length_squared() <= 1.0 {
                return p * r;
            }
        }
    }
}

/// Fibonacci sphere of radius r with about the given nearest-neighbour spacing.
pub(super) fn fibonacci_shell(r: f64, spacing: f64) -> Vec<Vec3> {
    let count = (4.0 * PI * r * r / (3f64.sqrt() / 2.0 * spacing * spacing)).ceil() as usize;
    let golden = PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / count as f64;
            let rho = (1.0 - z * z).sqrt();
            let phi = golden * k as f64;
            Vec3::new(rho * phi.cos(), rho * phi.sin(), z) * r
        })
        .collect()
}

/// A random clump: random beads in a ball (with a dense core) — pores the probe partly enters.
pub(super) fn clump(seed: u64) -> Vec<Vec3> {
    let mut rng = SplitMix(seed);
    let mut x: Vec<Vec3> = (0..1500).map(|_| rng.in_ball(5.0)).collect();
    x.extend(fibonacci_shell(3.0, 0.8));
    x
}

/// Closed shell of radius 6 with a polar cap of angular radius `hole` removed at +z.
pub(super) fn shell_with_hole(hole_radius: f64) -> Vec<Vec3> {
    let rs = 6.0;
    fibonacci_shell(rs, 0.7)
        .into_iter()
        .filter(|p| {
            // Chord distance from the pole, for points in the upper hemisphere.
            !(p.z > 0.0 && Vec3::new(p.x, p.y, p.z - rs).length() < hole_radius)
        })
        .collect()
}

/// A flat triangular patch of beads (spacing `a`, radius `r`) centred at `c` in the plane
/// with normal (0, 0.3, 1).
fn patch(c: Vec3, r: f64, a: f64) -> Vec<Vec3> {
    let e1 = Vec3::X;
    let e2 = Vec3::new(0.0, 1.0, -0.3).normalize();
    let k = (r / a).ceil() as i64 + 1;
    let mut out = Vec::new();
    for j in -k..=k {
        for i in -k..=k {
            let u = (i as f64 + 0.5 * j as f64) * a;
            let w = j as f64 * a * 3f64.sqrt() / 2.0;
            if u * u + w * w <= r * r {
                out.push(c + e1 * u + e2 * w);
            }
        }
    }
    out
}

/// The restricted grid (box around the beads) against the whole wall cube: identical counts
/// and identical z = 0 cross-sections.
#[test]
fn box_grid_equals_full_grid() {
    let opts = VoidOptions::for_thickness(H);
    let mut rng = SplitMix(21);
    // Beads pressed against the wall: a cap of beads at |p| = R − h/2 plus a loose clump.
    let rw = 9.0;
    let mut touching: Vec<Vec3> = fibonacci_shell(rw - H / 2.0, 0.8)
        .into_iter()
        .filter(|p| p.x > 5.0)
        .collect();
    touching.extend((0..400).map(|_| rng.in_ball(2.5) + Vec3::new(4.0, 0.0, 0.0)));
    let cases: Vec<(&str, Vec<Vec3>, f64)> = vec![
        ("empty wall", Vec::new(), 6.0),
        (
            "small sheet, big wall",
            patch(Vec3::new(0.3, -0.2, 0.1), 2.5, 0.8),
            11.0,
        ),
        (
            "off-centre patch",
            patch(Vec3::new(-4.0, 3.0, 2.5), 3.0, 0.7),
            10.0,
        ),
        (
            "off-centre clump",
            clump(8)
                .into_iter()
                .map(|p| p * 0.6 + Vec3::new(3.0, -2.5, 1.5))
                .collect(),
            9.0,
        ),
        ("beads touching the wall", touching, rw),
        ("clump filling the wall", clump(3), 8.0),
    ];
    for (name, x, rw) in cases {
        let full = compute(&x, rw, &opts, true, true).unwrap();
        let boxed = compute(&x, rw, &opts, true, false).unwrap();
        println!(
            "{name}: box {:?} of {:?}, void {:.3}",
            boxed.0.box_grid, boxed.0.grid, boxed.0.void_volume
        );
        let mut fv = full.0;
        fv.box_grid = boxed.0.box_grid;
        assert_eq!(fv, boxed.0, "{name}");
        assert_eq!(full.1, boxed.1, "{name}: z = 0 section");
        assert_eq!(full.0.box_grid, full.0.grid);
        if !x.is_empty() && name != "clump filling the wall" {
            assert!(
                boxed.0.box_grid[0] < boxed.0.grid[0],
                "{name}: box not smaller"
            );
        }
    }
    // The wide (u16) distance type on a box too.
    let big = VoidOptions {
        probe_radius: 16.0 * 0.25,
        voxel: 0.25,
        bead_radius: 0.45,
        corners: false,
    };
    let x = patch(Vec3::new(1.0, 0.5, -0.5), 3.0, 0.8);
    let full = compute(&x, 12.0, &big, false, true).unwrap().0;
    let boxed = compute(&x, 12.0, &big, false, false).unwrap().0;
    assert_eq!(full.void_volume, boxed.void_volume);
    assert_eq!(full.reached_centre_volume, boxed.reached_centre_volume);
}

#[test]
fn concentric_sphere_of_beads() {
    // Dense Fibonacci shell of radius r_s = 8 (spacing 0.6 < h: neighbouring beads overlap,
    // the probe cannot pass) plus a random interior, wall R = 12. Expected void: the shell
    // between r_s + h/2 and R, plus what the probe reaches of the dimples between beads. At
    // spacing a the envelope dips between beads by up to 0.45 + 1 − √(1.45² − a²/3)
    // (0.04 at a = 0.6, 0.07 at a = 0.8); measured at voxels h/8–h/16 (where discretisation
    // is ≲ 0.3 %) the dimples add ≈ +1.5 % at a = 0.8, less at 0.6. Voxel h/4 adds ±0.4 %
    // (see `one_big_bead_is_exact`). Hence |rel| < 2 % and rel > −0.5 %.
    let (rs, rw) = (8.0, 12.0);
    let mut x = fibonacci_shell(rs, 0.6);
    let mut rng = SplitMix(3);
    x.extend((0..2000).map(|_| rng.in_ball(rs - 1.0)));
    let opts = VoidOptions::for_thickness(H);
    let r = void_volume(&x, rw, &opts).unwrap();
    let expected = 4.0 * PI / 3.0 * (rw.powi(3) - (rs + H / 2.0).powi(3));
    let rel = r.void_volume / expected - 1.0;
    println!(
        "concentric: void {:.2}, expected {:.2}, rel {:+.4}, wall voxelized/exact {:.5}",
        r.void_volume,
        expected,
        rel,
        r.wall_voxel_volume / r.wall_volume
    );
    assert!(rel.abs() < 0.02);
    assert!(rel > -0.005);
}

#[test]
fn one_big_bead_is_exact() {
    // A single bead of radius 8.45 off-centre by 0.37: no dimples, the void is exactly the
    // wall ball minus the ball of radius 8.45 (it lies inside the wall), up to discretisation.
    let opts = VoidOptions {
        bead_radius: 8.45,
        ..VoidOptions::for_thickness(H)
    };
    let rw: f64 = 12.0;
    let r = void_volume(&[Vec3::new(0.1, 0.2, 0.3)], rw, &opts).unwrap();
    let expected = 4.0 * PI / 3.0 * (rw.powi(3) - 8.45f64.powi(3));
    let rel = r.void_volume / expected - 1.0;
    println!(
        "one big bead: void {:.2}, expected {:.2}, rel {:+.5}",
        r.void_volume, expected, rel
    );
    assert!(rel.abs() < 0.005);
}

#[test]
fn voxel_convergence() {
    let x = clump(11);
    let rw = 8.0;
    let coarse = VoidOptions::for_thickness(H);
    let fine = VoidOptions {
        voxel: H / 8.0,
        ..coarse
    };
    let a = void_volume(&x, rw, &coarse).unwrap();
    let b = void_volume(&x, rw, &fine).unwrap();
    let rel = a.void_volume / b.void_volume - 1.0;
    println!(
        "convergence: voxel {} -> {:.3}, voxel {} -> {:.3}, rel {:+.5}; wall {:.3} / {:.3} / exact {:.3}",
        a.voxel, a.void_volume, b.voxel, b.void_volume, rel,
        a.wall_voxel_volume, b.wall_voxel_volume, a.wall_volume
    );
    assert!(rel.abs() < 0.01);
    assert!(a.void_volume > 0.0 && a.void_volume < a.wall_voxel_volume);
}

#[test]
fn rotation_invariance() {
    let x = clump(5);
    let rw = 8.0;
    let opts = VoidOptions::for_thickness(H);
    let mut rng = SplitMix(99);
    let axis = (rng.in_ball(1.0) + Vec3::new(0.1, 0.2, 0.3)).normalize();
    let rot = glam::DQuat::from_axis_angle(axis, 1.0 + rng.next() * 4.0);
    let y: Vec<Vec3> = x.iter().map(|&p| rot * p).collect();
    let a = void_volume(&x, rw, &opts).unwrap();
    let b = void_volume(&y, rw, &opts).unwrap();
    let rel = b.void_volume / a.void_volume - 1.0;
    println!(
        "rotation: {:.3} vs {:.3}, rel {:+.5}",
        a.void_volume, b.void_volume, rel
    );
    assert!(rel.abs() < 0.01);
}

#[test]
fn independent_of_thread_count() {
    let x = clump(2);
    let opts = VoidOptions::for_thickness(H);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| void_volume(&x, 8.0, &opts).unwrap())
    };
    let a = run(1);
    assert_eq!(a, run(2));
    assert_eq!(a, run(3));
}

#[test]
fn invalid_inputs_are_errors() {
    let opts = VoidOptions::for_thickness(H);
    assert!(void_volume(&[], -1.0, &opts).is_err());
    assert!(void_volume(&[], 0.5, &opts).is_err());
    let bad = VoidOptions { voxel: 0.0, ..opts };
    assert!(void_volume(&[], 5.0, &bad).is_err());
    let bad = VoidOptions { voxel: 2.0, ..opts };
    assert!(void_volume(&[], 5.0, &bad).is_err());
    let bad = VoidOptions {
        bead_radius: f64::NAN,
        ..opts
    };
    assert!(void_volume(&[], 5.0, &bad).is_err());
    assert_eq!(
        void_volume(&[Vec3::new(f64::NAN, 0.0, 0.0)], 5.0, &opts),
        Err(VoidError::NonFiniteBead { index: 0 })
    );
    let tiny = VoidOptions {
        voxel: 0.001,
        ..opts
    };
    assert!(matches!(
        void_volume(&[], 10.0, &tiny),
        Err(VoidError::GridTooLarge { .. })
    ));
}

/// Paper size: 62k beads packed randomly in a ball of radius 40, wall at 44.
/// `cargo test --release --lib analysis::void::tests::timing_paper_size -- --ignored --nocapture`
#[test]
#[ignore]
fn timing_paper_size() {
    let mut rng = SplitMix(1);
    let x: Vec<Vec3> = (0..62_000).map(|_| rng.in_ball(40.0)).collect();
    let opts = VoidOptions::for_thickness(H);
    let t = std::time::Instant::now();
    let r = void_volume(&x, 44.0, &opts).unwrap();
    let dt = t.elapsed();
    println!(
        "paper size: {:?} in {:.3} s on {} threads; shell estimate {:.0}",
        r,
        dt.as_secs_f64(),
        rayon::current_num_threads(),
        4.0 * PI / 3.0 * (44f64.powi(3) - 40.45f64.powi(3))
    );
}
