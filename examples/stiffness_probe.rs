//! The stiffest bead of saved states: λ = λ_sheet + max_i c_i (`integrate::step_size`) and
//! √λ·dt at the config's dt, the quantity Verlet needs below 2.
//!
//!     cargo run --release --example stiffness_probe -- CONFIG STATE [STATE …]
//!
//! (STATE: a snapshot or checkpoint of a run of CONFIG; docs/robustness.md uses it on the
//! paper-size runs.)
use crumple::integrate::step_size::stiffest_and_fastest;
use crumple::io::state::SavedState;
use crumple::run::Simulation;
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(
        args.len() >= 2,
        "usage: stiffness_probe CONFIG STATE [STATE …]"
    );
    let cfg = crumple::config::read_resolved(Path::new(&args[0]))?;
    let lambda_sheet = cfg.moduli().sheet_lambda();
    let dt = cfg.dynamics.dt.unwrap();
    println!("step,d1,contacts_over_lambda_sheet,sqrt_lambda_dt,v_max,f_max");
    for p in &args[1..] {
        let path = Path::new(p);
        let sim = Simulation::from_saved(&cfg, SavedState::read(path)?, path)?;
        let s = &sim.sys;
        let [c, v2, f2] = stiffest_and_fastest(&s.model, &s.x, &s.v, &s.f, &mut Vec::new());
        println!(
            "{},{:.4},{:.3},{:.3},{:.3},{:.1}",
            s.step,
            sim.d1(),
            c / lambda_sheet,
            (lambda_sheet + c).sqrt() * dt,
            v2.sqrt(),
            f2.sqrt()
        );
    }
    Ok(())
}
