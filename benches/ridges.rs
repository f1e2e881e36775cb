//! Criterion benchmark of the whole ridge analysis of one paper-size state (62 143 beads, the
//! R0 = 130 disc): fields, watershed, merging, bridging, the network, band energies and the
//! summary's fits (log-normal N(ℓ) and E(ℓ) with their bootstrap intervals) — everything
//! `crumple ridges` computes for a state except D2 (benchmarked in `benches/density.rs`) and the
//! writing of files.
//!
//! * `polyhedron-r130`: a synthetic sheet whose facets are the Voronoi cells of 250 random
//!   points (`analysis::ridges::synthetic::random_polyhedron`), noise 0.03: a network of about
//!   700 ridges;
//! * with `CRUMPLE_RIDGES_STATES=FILE[,FILE…]`, those states (crumple state files of an
//!   R0 = 130 run, or GSD frames), named by file.
//!
//! `cargo bench --bench ridges`; `RAYON_NUM_THREADS=1 cargo bench --bench ridges` for one thread.

use criterion::{criterion_group, criterion_main, Criterion};
use crumple::analysis::ridges::summary::{summarize, Density};
use crumple::analysis::ridges::synthetic::random_polyhedron;
use crumple::analysis::ridges::{find_ridges, Dual, Mesh, Moduli, RidgeOptions, SheetFields};
use crumple::sheet::Sheet;
use crumple::Vec3;
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let sheet = Sheet::disc(130.0 + 0.9);
    let mesh = Mesh::of(&sheet);
    let moduli = Moduli::paper(1000.0, 0.9);
    let mut states: Vec<(String, Vec<Vec3>, Option<Vec<f64>>)> = vec![(
        "polyhedron-r130".into(),
        random_polyhedron(&sheet.flat, 130.0, 250, 14.0, 25.0, 0.03, 7).x,
        None,
    )];
    if let Ok(list) = std::env::var("CRUMPLE_RIDGES_STATES") {
        for f in list.split(',').filter(|f| !f.is_empty()) {
            let s = crumple::io::load::load_state(std::path::Path::new(f), None).expect("a state");
            assert_eq!(s.x.len(), sheet.beads(), "{f}: not an R0 = 130 sheet");
            let name = std::path::Path::new(f)
                .file_stem()
                .unwrap()
                .to_string_lossy()
                .into_owned();
            states.push((name, s.x, s.theta_p));
        }
    }
    let opts = RidgeOptions::default();
    let mut g = c.benchmark_group("ridges");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    for (name, x, tp) in &states {
        g.bench_function(name.as_str(), |b| {
            b.iter(|| {
                let dual = Dual::new(&mesh).unwrap();
                let fields = SheetFields::new(&mesh, x, moduli, tp.as_deref());
                let net = find_ridges(&mesh, &dual, &fields, x, &opts);
                black_box(summarize(name, 0, &net, Density::default(), &opts))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
