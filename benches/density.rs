//! Criterion benchmark of the corrected density D2 of one paper-size state: what
//! `analysis::density::density_row` computes for D2 — the void between ball and wall
//! (`analysis::void::void_volume`) and the wedged bead volume (`analysis::wedged::wedged_volume`)
//! — at the analysis defaults (probe 1, voxel h/4), on the R0 = 130 sheet of the paper's model
//! (62 143 beads):
//!
//! * `flat-r130`: the initial sheet of `crumple::bench::paper_config(130.0)` (the crate's
//!   lattice builder: cylindrical bend, waviness, per-bead noise) in its starting wall,
//!   R ≈ 132.5 — the lowest density, the largest wall;
//! * `folded-40`: the flat disc folded like a map (accordion folds 40 wide across x, then across
//!   y, layers 1.0 apart), a compact deterministic state (R ≈ 39, D1 ≈ 0.1) in the smallest wall
//!   that holds it plus 1;
//! * with `CRUMPLE_D2_RUN=RUN_DIR`, every state snapshot of that R0 = 130 run (e.g. a copy of some
//!   of `runs/paper/snapshots`; the run's own config.toml is not read, the sheet must be the
//!   paper's R0 = 130 one), named by step.
//!
//! `cargo bench --bench density` (all), `cargo bench --bench density -- flat` (a filter);
//! `RAYON_NUM_THREADS=1 cargo bench --bench density` for one thread; `CRUMPLE_D2_CORNERS=1` or
//! `=0` turns the void's exact corners (`VoidOptions::corners`) on or off instead of the default.

use criterion::{criterion_group, criterion_main, Criterion};
use crumple::analysis::void::{void_volume, VoidOptions};
use crumple::analysis::wedged::wedged_volume;
use crumple::run::Simulation;
use crumple::Vec3;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

/// D2 = πR0²h / (V − ΔV_void + ΔV_wedged) of beads `x` in the wall of radius `r`.
fn d2(x: &[Vec3], triangles: &[[u32; 3]], r: f64, r0: f64, h: f64, opts: &VoidOptions) -> f64 {
    let void = void_volume(x, r, opts).expect("void volume");
    let wedged = wedged_volume(x, triangles, h / 2.0, h / 2.0);
    let v = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    std::f64::consts::PI * r0 * r0 * h / (v - void.void_volume + wedged.volume)
}

/// The flat disc folded like a map: accordion folds of width `w` across x, then across y, the
/// layers stacked 1.0 apart in z (more than a bead diameter, 0.9), centred at the origin. Bonded
/// neighbours stay within a few layers of each other, so the wedged volume sees a sheet, not
/// random triangles.
fn folded(flat: &[Vec3], r0: f64, w: f64) -> Vec<Vec3> {
    let folds = (2.0 * r0 / w).ceil() as i64;
    let fold = |c: f64| {
        let s = c + r0;
        let k = ((s / w).floor() as i64).clamp(0, folds - 1);
        let u = s - k as f64 * w;
        (k, if k % 2 == 1 { w - u } else { u })
    };
    let mut out: Vec<Vec3> = flat
        .iter()
        .map(|p| {
            let (kx, u) = fold(p.x);
            let (ky, t) = fold(p.y);
            let kx = if ky % 2 == 1 { folds - 1 - kx } else { kx };
            Vec3::new(u, t, (ky * folds + kx) as f64 + p.z)
        })
        .collect();
    let n = out.len() as f64;
    let c = out.iter().fold(Vec3::ZERO, |a, &p| a + p) / n;
    out.iter_mut().for_each(|p| *p -= c);
    out
}

/// (label, positions, wall radius).
fn states(beads: usize, flat: &Simulation) -> Vec<(String, Vec<Vec3>, f64)> {
    let mut out = vec![
        (
            "flat-r130".to_string(),
            flat.sys.x.clone(),
            flat.pstate.radius,
        ),
        // Wall radius set below: the smallest wall holding the beads, plus 1.
        (
            "folded-40".to_string(),
            folded(&flat.sys.sheet.flat, flat.cfg.sheet.r0, 40.0),
            0.0,
        ),
    ];
    out[1].2 = out[1].1.iter().map(|p| p.length()).fold(0.0, f64::max) + 1.0;
    if let Some(dir) = std::env::var_os("CRUMPLE_D2_RUN") {
        let dir = PathBuf::from(dir);
        match crumple::analysis::density::snapshot_paths(&dir) {
            Ok(paths) => {
                for p in paths {
                    match crumple::evaluate::load_state(&p, None) {
                        Ok(st) if st.x.len() == beads && st.r_wall.is_some() => out.push((
                            format!("step-{}", st.step),
                            st.x,
                            st.r_wall.unwrap(),
                        )),
                        Ok(st) => eprintln!(
                            "density bench: {} has {} beads (want {beads}) or no wall radius; skipped",
                            p.display(),
                            st.x.len()
                        ),
                        Err(e) => eprintln!("density bench: {}: {e}; skipped", p.display()),
                    }
                }
            }
            Err(e) => eprintln!("density bench: CRUMPLE_D2_RUN: {e}"),
        }
    }
    out
}

fn density(c: &mut Criterion) {
    let cfg = crumple::bench::paper_config(130.0);
    let flat = Simulation::new(&cfg).expect("the R0 = 130 sheet");
    let h = cfg.h();
    let r0 = cfg.sheet.r0;
    let mut opts = VoidOptions::for_thickness(h);
    match std::env::var("CRUMPLE_D2_CORNERS").as_deref() {
        Ok("1") => opts.corners = true,
        Ok("0") => opts.corners = false,
        Ok(other) => panic!("CRUMPLE_D2_CORNERS={other}: use 1 or 0"),
        Err(_) => {}
    }
    let triangles = flat.sys.sheet.topology.triangles.clone();
    let beads = flat.sys.x.len();
    let corners = if opts.corners { ", corners" } else { "" };
    let mut g = c.benchmark_group(format!("d2 ({beads} beads, voxel h/4{corners})"));
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    for (label, x, r) in states(beads, &flat) {
        let v = void_volume(&x, r, &opts).expect("void volume");
        eprintln!(
            "{label}: R = {r:.3}, box {:?} of {:?}, D2 = {:.4}",
            v.box_grid,
            v.grid,
            d2(&x, &triangles, r, r0, h, &opts)
        );
        g.bench_function(&label, |b| {
            b.iter(|| black_box(d2(black_box(&x), &triangles, r, r0, h, &opts)))
        });
    }
    g.finish();
}

criterion_group!(benches, density);
criterion_main!(benches);
