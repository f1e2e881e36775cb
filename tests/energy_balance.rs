//! The energy accounting of thermo.csv: the work of the wall on the sheet equals the change of
//! the sheet's energy plus the heat taken by the thermostat and the displacement limit,
//! w_wall = Δe_total + q_bath + q_limit + q_plastic, up to the integrator's O(dt²) error.

mod common;

use crumple::config::Config;
use crumple::run::Simulation;

/// An elastic R0 = 10 sheet (400 beads) pushed by a fast wall: it starts pressing after ~700
/// steps. No initial waviness and a smaller per-bead perturbation, so that the displacement
/// limit does not act (it would blur the dt² law, see `limited_steps_are_accounted`).
fn config(extra_dynamics: &str) -> Config {
    config_with("", extra_dynamics)
}

fn config_with(extra_material: &str, extra_dynamics: &str) -> Config {
    let text = format!(
        "[sheet]\nr0 = 10.0\n[material]\nk_bend = 1000.0\n{extra_material}\n[wall]\nspeed = 0.5\n\
         [dynamics]\nwaviness = 0.0\nperturbation = 0.02\n{extra_dynamics}\n[stop]\nd1 = 0.4\n"
    );
    Config::from_toml(&text).unwrap().resolve().unwrap()
}

struct Balance {
    w_wall: f64,
    de: f64,
    q_bath: f64,
    q_limit: f64,
    /// The hinges' plastic work (0 for an elastic sheet).
    q_plastic: f64,
    limited: u64,
    /// The friction's share alone, Σ γ·dt·|Δx/dt|² (computed here from the positions).
    friction: f64,
}

impl Balance {
    fn mismatch(&self) -> f64 {
        self.w_wall - self.de - self.q_bath - self.q_limit - self.q_plastic
    }
}

impl std::fmt::Display for Balance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "w_wall = {:.6e}, Δe_total = {:.6e}, q_bath = {:.6e} (friction alone {:.6e}), q_limit = {:.3e}, q_plastic = {:.6e}, mismatch = {:.3e} ({:.2e} of w_wall",
            self.w_wall,
            self.de,
            self.q_bath,
            self.friction,
            self.q_limit,
            self.q_plastic,
            self.mismatch(),
            self.mismatch() / self.w_wall
        )?;
        if self.q_limit > 0.0 {
            write!(f, ", {:.2e} of q_limit", self.mismatch() / self.q_limit)?;
        }
        write!(f, "), limited = {}", self.limited)
    }
}

fn total_energy(sim: &Simulation) -> f64 {
    sim.energies().potential() + sim.sys.kinetic_energy()
}

/// Runs `sim` for the physical time `t` at `dt_factor` times its time step.
fn run_for(cfg: &Config, dt_factor: f64, t: f64) -> Balance {
    let mut sim = Simulation::new(cfg).unwrap();
    sim.integrator.dt *= dt_factor;
    sim.protocol.dt *= dt_factor;
    let e0 = total_energy(&sim);
    let steps = (t / sim.integrator.dt).round() as u64;
    let (mut limited, mut friction) = (0, 0.0);
    let (gamma, dt) = (sim.integrator.gamma, sim.integrator.dt);
    for _ in 0..steps {
        let x0 = sim.sys.x.clone();
        sim.step().unwrap();
        limited += sim.integrator.limited;
        friction += gamma
            * dt
            * sim
                .sys
                .x
                .iter()
                .zip(&x0)
                .map(|(a, b)| ((*a - *b) / dt).length_squared())
                .sum::<f64>();
    }
    Balance {
        w_wall: sim.ledger.w_wall,
        de: total_energy(&sim) - e0,
        q_bath: sim.ledger.q_bath,
        q_limit: sim.ledger.q_limit,
        q_plastic: sim.sys.model.bending.plastic_work(),
        limited,
        friction,
    }
}

#[test]
fn work_balances_energy_and_heat_at_zero_temperature() {
    let cfg = config("");
    let dt = cfg.dynamics.dt.unwrap();
    let t = 5000.0 * dt;
    let b1 = run_for(&cfg, 1.0, t);
    let b2 = run_for(&cfg, 0.5, t);
    let b4 = run_for(&cfg, 0.25, t);
    for (name, b) in [("dt", &b1), ("dt/2", &b2), ("dt/4", &b4)] {
        eprintln!("T = 0, {name}: {b}");
        assert_eq!(b.limited, 0, "{name}: the displacement limit acted");
        assert!(
            b.q_bath > 0.1 * b.w_wall,
            "{name}: little was dissipated, the test would be weak"
        );
    }
    let (r1, r2) = (b1.mismatch() / b2.mismatch(), b2.mismatch() / b4.mismatch());
    eprintln!("mismatch ratios: {r1:.3} (dt → dt/2), {r2:.3} (dt/2 → dt/4)");
    assert!(b1.w_wall > 1e4, "the wall did little work: {}", b1.w_wall);
    assert!(
        b1.mismatch().abs() < 1e-3 * b1.w_wall,
        "mismatch {:e} of w_wall {:e}",
        b1.mismatch(),
        b1.w_wall
    );
    assert!(
        (3.0..5.0).contains(&r1) && (3.0..5.0).contains(&r2),
        "the mismatch does not shrink like dt²: ratios {r1}, {r2}"
    );
}

/// At T > 0 the noise puts back about as much as the friction takes out (here the friction's
/// gross share is several times the net heat): the balance still closes to a small fraction of
/// the work, which a heat without the noise's input −β·v̄ would miss by the noise's whole share;
/// and the mismatch still falls with dt (measured: by 4 per halving).
#[test]
fn work_balances_energy_and_heat_at_finite_temperature() {
    let cfg = config("temperature = 0.5\ngamma = 2.0\nseed = 4\n");
    let dt = cfg.dynamics.dt.unwrap();
    let t = 5000.0 * dt;
    let mut mismatches = Vec::new();
    for (name, f) in [("dt", 1.0), ("dt/2", 0.5)] {
        let b = run_for(&cfg, f, t);
        eprintln!("T = 0.5, {name}: {b}");
        assert_eq!(b.limited, 0, "{name}: the displacement limit acted");
        assert!(
            b.friction - b.q_bath > 0.5 * b.q_bath,
            "{name}: the noise's input is small, the test would be weak"
        );
        assert!(
            b.mismatch().abs() < 1e-3 * b.w_wall
                && b.mismatch().abs() < 1e-2 * (b.friction - b.q_bath),
            "{name}: mismatch {:e}, w_wall {:e}, noise input {:e}",
            b.mismatch(),
            b.w_wall,
            b.friction - b.q_bath
        );
        mismatches.push(b.mismatch());
    }
    let r = mismatches[0] / mismatches[1];
    eprintln!("T = 0.5 mismatch ratio dt → dt/2: {r:.3}");
    assert!(
        r > 2.0,
        "the mismatch does not fall with dt: {mismatches:?}"
    );
}

/// With a tight displacement limit acting often, the limiter's share is accounted too: the
/// balance closes to a small fraction of what the limiter removed (the limited steps are not
/// velocity Verlet steps, so this is not O(dt²); see `integrate::langevin`).
#[test]
fn limited_steps_are_accounted() {
    let cfg = config("max_step = 0.004\n");
    let dt = cfg.dynamics.dt.unwrap();
    let b = run_for(&cfg, 1.0, 5000.0 * dt);
    eprintln!("max_step = 0.004: {b}");
    assert!(b.limited > 1000, "the limit hardly acted: {}", b.limited);
    assert!(b.q_limit > 0.01 * b.w_wall, "q_limit = {:e}", b.q_limit);
    assert!(
        b.mismatch().abs() < 1e-2 * b.q_limit,
        "mismatch {:e} of q_limit {:e}",
        b.mismatch(),
        b.q_limit
    );
}

fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_crumple"))
}

/// The columns of a CSV file by name (all as text).
fn table(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut rd = csv::Reader::from_path(path).unwrap();
    let head = rd.headers().unwrap().iter().map(String::from).collect();
    let rows = rd
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    (head, rows)
}

const RUN: &str = "[sheet]\nr0 = 8.0\n[material]\nk_bend = 1000.0\n[stop]\nd1 = 0.2\n\
                   [output]\nthermo_every = 250\ncheckpoint_every = 1000\ncheckpoint_keep = 1000\nsnapshot_every = 0\nformats = [\"state\"]\n";

fn run_cli(cfg: &std::path::Path, out: &std::path::Path) {
    let st = bin()
        .args(["--threads", "2", "run"])
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .env("CRUMPLE_LOG", "warn")
        .status()
        .unwrap();
    assert!(st.success());
}

/// thermo.csv carries the accounting: the new columns come last, w_wall never falls while the
/// wall compresses, and every row balances (a default run, its initial waviness relaxing).
#[test]
fn thermo_rows_balance() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    std::fs::write(&cfg, RUN).unwrap();
    let out = tmp.path().join("run");
    run_cli(&cfg, &out);
    let (head, rows) = table(&out.join("thermo.csv"));
    assert_eq!(
        head[head.len() - 6..],
        ["phase", "w_wall", "q_bath", "q_limit", "q_plastic", "dt"].map(String::from)
    );
    let col = |name: &str| -> Vec<f64> {
        let k = head.iter().position(|h| h == name).unwrap();
        rows.iter().map(|r| r[k].parse().unwrap()).collect()
    };
    let (w, e, qb, ql) = (col("w_wall"), col("e_total"), col("q_bath"), col("q_limit"));
    // An elastic sheet: no plastic work.
    assert!(col("q_plastic").iter().all(|&q| q == 0.0));
    assert!(w.windows(2).all(|p| p[1] >= p[0]), "w_wall fell");
    let last = rows.len() - 1;
    assert!(w[last] > 1e3, "{}", w[last]);
    let worst = (0..rows.len())
        .map(|i| (w[i] - (e[i] - e[0]) - qb[i] - ql[i]).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "thermo rows: w_wall = {:.6e}, q_bath = {:.6e}, q_limit = {:.3e}, worst mismatch {worst:.3e} ({:.2e} of w_wall)",
        w[last], qb[last], ql[last], worst / w[last]
    );
    assert!(worst < 1e-3 * w[last], "mismatch {worst:e}");
}

/// A run resumed from a version-2 checkpoint (what crumple wrote before these columns), with a
/// thermo.csv of the old columns: the trajectory continues bit for bit, the old rows gain NaN
/// accounting columns, and the accounting stays NaN (unknown) after the resume — but for the
/// plastic work, a function of the state, which the resumed rows carry as the whole run's.
#[test]
fn a_version_2_checkpoint_resumes_with_unknown_accounting() {
    use crumple::io::state::SavedState;
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    std::fs::write(&cfg, RUN).unwrap();
    let whole = tmp.path().join("whole");
    run_cli(&cfg, &whole);
    let ckpts = crumple::run::list_checkpoints(&whole);
    assert!(ckpts.len() > 4);
    let mid = &ckpts[ckpts.len() / 2];
    let mid_step = SavedState::read(mid).unwrap().step;

    // The old run: checkpoints up to `mid` (as version 2), thermo.csv without the new columns.
    let old = tmp.path().join("old");
    std::fs::create_dir_all(old.join("checkpoints")).unwrap();
    std::fs::create_dir_all(old.join("snapshots")).unwrap();
    std::fs::copy(whole.join("config.toml"), old.join("config.toml")).unwrap();
    let v2 = SavedState::read(mid).unwrap().to_version_2_bytes().unwrap();
    std::fs::write(old.join("checkpoints").join(mid.file_name().unwrap()), v2).unwrap();
    let (head, rows) = table(&whole.join("thermo.csv"));
    // The old columns end before the accounting (w_wall, q_bath, q_limit, q_plastic, then dt).
    let k_old = head.iter().position(|c| c == "w_wall").unwrap();
    let text: String = std::iter::once(head[..k_old].join(","))
        .chain(rows.iter().map(|r| r[..k_old].join(",")))
        .map(|l| l + "\n")
        .collect();
    std::fs::write(old.join("thermo.csv"), text).unwrap();
    assert!(common::resume_cli(env!("CARGO_BIN_EXE_crumple"), &old, 1));

    let (head2, rows2) = table(&old.join("thermo.csv"));
    assert_eq!(head2, head);
    assert_eq!(rows2.len(), rows.len());
    for (a, b) in rows.iter().zip(&rows2) {
        assert_eq!(a[..k_old], b[..k_old], "row of step {} differs", a[0]);
        assert!(b[k_old..k_old + 3].iter().all(|v| v == "NaN"), "{b:?}");
        let resumed = a[0].parse::<u64>().unwrap() > mid_step;
        assert_eq!(b[k_old + 3] == "NaN", !resumed, "{b:?}");
        if resumed {
            assert_eq!(a[k_old + 3], b[k_old + 3]);
        }
    }
    let last = |dir: &std::path::Path| {
        SavedState::read(crumple::run::list_checkpoints(dir).last().unwrap()).unwrap()
    };
    let (a, b) = (last(&whole), last(&old));
    assert!(a.step > mid_step);
    assert_eq!((a.step, &a.x, &a.v), (b.step, &b.x, &b.v));
    assert!(b.ledger.w_wall.is_nan() && !a.ledger.w_wall.is_nan());
}

/// A plastic sheet: the return map lowers the bending energy at fixed positions, and the hinges'
/// plastic work (thermo.csv's q_plastic) is that energy. With it the balance closes as for the
/// elastic sheet; without it it misses by the plastic work.
#[test]
fn plastic_work_closes_the_balance() {
    let cfg = config_with("plastic = true", "");
    let dt = cfg.dynamics.dt.unwrap();
    let b = run_for(&cfg, 1.0, 5000.0 * dt);
    eprintln!("plastic: {b}");
    assert_eq!(b.limited, 0, "the displacement limit acted");
    assert!(
        b.q_plastic > 0.02 * b.w_wall,
        "little plastic flow: {:e}",
        b.q_plastic
    );
    assert!(
        b.mismatch().abs() < 1e-3 * b.w_wall,
        "mismatch {:e} of w_wall {:e}",
        b.mismatch(),
        b.w_wall
    );
    assert!(b.mismatch().abs() < 0.1 * b.q_plastic);
}
