//! Criterion benchmarks of the kernels, through the crate's public API only:
//! the full force evaluation (`Model::forces`), the neighbour-list build, the WCA term, the
//! integrator's two half steps, and one whole step (`Simulation::step`), on the R0 = 60 sheet of
//! the paper's model (13 459 beads):
//!
//! * `flat`: the exact flat lattice (no WCA pair within the cut-off);
//! * `jiggled`: the lattice with every coordinate displaced uniformly in ±0.1 (`system::jiggled`);
//! * `crumpled-d0.3`: the cached crumpled state of `crumple bench --state crumpled-d0.3`, only if
//!   it has been generated already (under `$CRUMPLE_BENCH_CACHE` or `runs/bench/cache`; these
//!   benchmarks never generate it).
//!
//! `cargo bench --bench kernels` (all), `cargo bench --bench kernels -- wca` (a filter);
//! `RAYON_NUM_THREADS=1 cargo bench --bench kernels` for one thread. Criterion keeps its history
//! in target/criterion and reports the change against the previous run.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use crumple::run::Simulation;
use crumple::Vec3;
use std::hint::black_box;
use std::time::Duration;

/// The benchmark states: (label, simulation with forces evaluated at its positions).
fn states() -> Vec<(String, Simulation)> {
    let cfg = crumple::bench::paper_config(60.0);
    let base = Simulation::new(&cfg).expect("the R0 = 60 sheet");
    let mut out = Vec::new();
    let flat = base.sys.sheet.flat.clone();
    for (label, x) in [
        ("flat", flat.clone()),
        ("jiggled", crumple::system::jiggled(&flat, 0.1, 7)),
    ] {
        let mut sim = base.clone();
        sim.sys.x = x;
        sim.sys.v = vec![Vec3::ZERO; sim.sys.x.len()];
        sim.sys.refresh_forces().expect("forces of the bench state");
        out.push((label.to_string(), sim));
    }
    let root = crumple::bench::cache_root();
    match crumple::bench::cached_crumpled_state(&root, 0.3) {
        Ok(Some(path)) => {
            let cfg = crumple::bench::config_for("crumpled-d0.3").expect("a standard state");
            let st = crumple::evaluate::load_state(&path, None).expect("the cached state");
            let sim = crumple::evaluate::simulation_at(&cfg, &st, None, &path)
                .expect("the cached state fits its config");
            out.push(("crumpled-d0.3".to_string(), sim));
        }
        Ok(None) => eprintln!(
            "kernels: no cached crumpled state under {} (make it once with `crumple bench --state crumpled-d0.3`); benchmarking the flat and jiggled sheets only",
            root.display()
        ),
        Err(e) => eprintln!("kernels: the cached crumpled state is unusable: {e}"),
    }
    out
}

fn kernels(c: &mut Criterion) {
    for (label, sim) in states() {
        let n = sim.sys.beads();
        let mut g = c.benchmark_group(format!("{label} ({n} beads)"));
        g.sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(3));

        // The whole force evaluation at fixed positions (the list is rebuilt only if needed,
        // so after the first call never).
        let mut s = sim.sys.clone();
        g.bench_function("forces", |b| {
            b.iter(|| {
                s.model
                    .forces(&s.sheet.topology, &s.x, &mut s.f, false)
                    .expect("forces");
                black_box(&s.f);
            })
        });

        let mut s = sim.sys.clone();
        g.bench_function("neighbor_build", |b| {
            b.iter(|| {
                s.model.wca.nlist.build(&s.sheet.topology, &s.x);
                black_box(s.model.wca.nlist.pairs());
            })
        });

        let mut s = sim.sys.clone();
        g.bench_function("wca", |b| {
            b.iter(|| {
                s.f.iter_mut().for_each(|v| *v = Vec3::ZERO);
                s.model
                    .wca
                    .add_forces_checked(&s.sheet.topology, &s.x, &mut s.f)
                    .expect("WCA");
                black_box(&s.f);
            })
        });

        // The integrator's two half steps at fixed forces (positions and velocities restored
        // from copies between iterations, outside the timing).
        let mut integ = sim.integrator.clone();
        let f = sim.sys.f.clone();
        let step = sim.sys.step;
        g.bench_function("integrate", |b| {
            b.iter_batched_ref(
                || (sim.sys.x.clone(), sim.sys.v.clone()),
                |(x, v)| {
                    integ.first_half(x, v, &f, step, None);
                    integ.second_half(v, &f);
                },
                BatchSize::LargeInput,
            )
        });

        // One whole step: integration, protocol, forces (the state evolves between iterations).
        let mut run = sim.clone();
        g.bench_function("step", |b| {
            b.iter(|| black_box(run.step().expect("a step")))
        });
        g.finish();
    }
}

criterion_group!(benches, kernels);
criterion_main!(benches);
