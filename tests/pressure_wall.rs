//! The pressure-controlled wall (`wall.control = "pressure"`) end to end: each level's relaxed
//! pressure is its target, the wall moves in as the levels rise, a snapshot and a levels.csv row
//! close every level, the energy accounting holds with the moving wall, a run killed mid-level
//! resumes bit for bit, and a target the sheet cannot bear stops the run with a clear error.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

/// R0 = 10 (433 beads) at T = 0.2, four levels of 8000 steps, a fast approach.
const CONFIG: &str = "\
[sheet]
r0 = 10.0
[material]
k_bend = 1000.0
[wall]
control = \"pressure\"
p_star_levels = [0.02, 0.05, 0.1, 0.2]
level_steps = 8000
speed = 0.5
[dynamics]
temperature = 0.2
seed = 3
[stop]
[output]
thermo_every = 100
snapshot_every = 5000
checkpoint_every = 2000
checkpoint_keep = 2
";

/// The tolerance on each level's relaxed mean P* (measured: within 5e-4 of the target).
const P_TOLERANCE: f64 = 5e-3;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crumple"))
}

fn write_config(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(cfg: &Path, out: &Path, threads: usize) {
    let o = bin()
        .args(["--threads", &threads.to_string(), "run"])
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .env("CRUMPLE_LOG", "warn")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A CSV file as (header, rows of numbers; text columns read as NaN).
fn table(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut rd = csv::Reader::from_path(path).unwrap();
    let head = rd.headers().unwrap().iter().map(String::from).collect();
    let rows = rd
        .records()
        .map(|r| {
            r.unwrap()
                .iter()
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (head, rows)
}

fn column(t: &(Vec<String>, Vec<Vec<f64>>), name: &str) -> Vec<f64> {
    let k =
        t.0.iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"));
    t.1.iter().map(|r| r[k]).collect()
}

#[test]
fn levels_hold_their_targets_and_the_wall_moves_in() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "c.toml", CONFIG);
    let out = tmp.path().join("run");
    run(&cfg, &out, 2);
    let levels = table(&out.join("levels.csv"));
    let target = column(&levels, "p_star_target");
    let p_star = column(&levels, "p_star");
    let r_mean = column(&levels, "r_mean");
    let steps = column(&levels, "step");
    assert_eq!(target, vec![0.02, 0.05, 0.1, 0.2]);
    for (k, (p, t)) in p_star.iter().zip(&target).enumerate() {
        eprintln!(
            "level {k}: P* = {p:.6} (target {t}), relative {:.2e}, R = {:.4}",
            p / t - 1.0,
            r_mean[k]
        );
        assert!(
            (p / t - 1.0).abs() < P_TOLERANCE,
            "level {k}: P* = {p}, target {t}"
        );
    }
    assert!(
        r_mean.windows(2).all(|w| w[1] < w[0]),
        "the mean radius does not fall as the levels rise: {r_mean:?}"
    );
    assert!(column(&levels, "steps_held").iter().all(|&s| s == 8000.0));
    // A snapshot at the end of every level.
    for s in &steps {
        let p = out
            .join("snapshots")
            .join(format!("step_{:012}.state", *s as u64));
        assert!(
            p.exists(),
            "no snapshot at the end of the level at step {s}"
        );
    }
    // thermo.csv: the protocol's phases, and the accounting with the moving wall.
    let thermo = table(&out.join("thermo.csv"));
    let text = std::fs::read_to_string(out.join("thermo.csv")).unwrap();
    for phase in [",approach,", ",level,", ",finished,"] {
        assert!(text.contains(phase), "no {phase} row");
    }
    let (w, e, qb, ql) = (
        column(&thermo, "w_wall"),
        column(&thermo, "e_total"),
        column(&thermo, "q_bath"),
        column(&thermo, "q_limit"),
    );
    let n = w.len() - 1;
    let mismatch = w[n] - (e[n] - e[0]) - qb[n] - ql[n];
    eprintln!(
        "pressure mode balance: w_wall = {:.6e}, mismatch {mismatch:.3e} ({:.2e})",
        w[n],
        mismatch / w[n]
    );
    assert!(
        w[n] > 1e4 && mismatch.abs() < 1e-3 * w[n],
        "w_wall {}, mismatch {mismatch}",
        w[n]
    );
    // The run ends after the last level, at its step.
    let last_step = *column(&thermo, "step").last().unwrap();
    assert_eq!(last_step, *steps.last().unwrap());

    // `crumple analyze`: a level's snapshot has the level's relaxed P* (levels.csv), not the mean
    // of the thermo rows around it, which reach into the next level; d1_thermo is not fitted.
    let an = bin().arg("analyze").arg(&out).output().unwrap();
    let said = String::from_utf8_lossy(&an.stdout);
    assert!(
        an.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&an.stderr)
    );
    assert!(said.contains("d1_thermo: not fitted"), "{said}");
    let density = table(&out.join("analysis").join("density.csv"));
    let (d_step, d_p) = (column(&density, "step"), column(&density, "p_star"));
    for (s, p) in steps.iter().zip(&p_star) {
        let k = d_step
            .iter()
            .position(|d| d == s)
            .expect("a density row per level");
        assert!(
            (d_p[k] / p - 1.0).abs() < 1e-9,
            "step {s}: density.csv P* {} against the level's {p}",
            d_p[k]
        );
    }
}

/// Every output file of a run directory that must match (checkpoints: only the last one).
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for name in ["thermo.csv", "levels.csv", "config.toml", "sheet.pvd"] {
        v.push((name.to_string(), std::fs::read(dir.join(name)).unwrap()));
    }
    for sub in ["snapshots", "vtk"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join(sub))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for p in files {
            v.push((
                format!("{sub}/{}", p.file_name().unwrap().to_string_lossy()),
                std::fs::read(&p).unwrap(),
            ));
        }
    }
    let last = crumple::run::list_checkpoints(dir)
        .pop()
        .expect("a checkpoint");
    v.push(("last checkpoint".into(), std::fs::read(last).unwrap()));
    v
}

fn assert_same(a: &Path, b: &Path) {
    let (oa, ob) = (outputs(a), outputs(b));
    let names = |o: &[(String, Vec<u8>)]| o.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(&oa), names(&ob));
    for ((name, x), (_, y)) in oa.iter().zip(&ob) {
        assert!(
            x == y,
            "{name} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn killed_mid_level_and_resumed_matches_the_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "c.toml", CONFIG);
    let whole = tmp.path().join("whole");
    let t0 = std::time::Instant::now();
    run(&cfg, &whole, 2);
    let full = t0.elapsed();

    // Deterministic: stop mid-level (max_steps, in the second level, at a thermo row so that
    // the stopped run writes no extra row), then resume without it.
    let split = tmp.path().join("split");
    let cut = write_config(
        tmp.path(),
        "cut.toml",
        &CONFIG.replace("[stop]\n", "[stop]\nmax_steps = 17000\n"),
    );
    run(&cut, &split, 1);
    let ck = crumple::io::state::SavedState::read(
        crumple::run::list_checkpoints(&split).last().unwrap(),
    )
    .unwrap();
    assert_eq!(ck.step, 17000);
    assert_eq!(ck.protocol.phase, crumple::integrate::Phase::Level);
    assert!(
        ck.protocol.held > 0 && ck.protocol.velocity != 0.0,
        "{:?}",
        ck.protocol
    );
    let text = std::fs::read_to_string(split.join("config.toml")).unwrap();
    std::fs::write(
        split.join("config.toml"),
        text.replace("max_steps = 17000\n", ""),
    )
    .unwrap();
    assert!(common::resume_cli(env!("CARGO_BIN_EXE_crumple"), &split, 2));
    for name in ["thermo.csv", "levels.csv"] {
        let same =
            std::fs::read(whole.join(name)).unwrap() == std::fs::read(split.join(name)).unwrap();
        assert!(same, "{name} differs after a mid-level stop and resume");
    }
    let last = |d: &Path| std::fs::read(crumple::run::list_checkpoints(d).pop().unwrap()).unwrap();
    assert!(last(&whole) == last(&split), "the final checkpoints differ");

    // SIGKILL at several fractions of the run, resumed each time.
    let killed = tmp.path().join("killed");
    let kills = common::run_killed_and_resumed(
        env!("CARGO_BIN_EXE_crumple"),
        &cfg,
        &killed,
        full,
        &[0.2, 0.45, 0.7],
    );
    assert!(
        kills >= 1,
        "no run was interrupted: the test did not test resuming"
    );
    assert_same(&whole, &killed);
}

/// A target far beyond what the sheet bears: the run stops with exit code 2, says what happened
/// and what to change (the ramp's top level), and keeps a readable checkpoint.
#[test]
fn an_unbearable_target_stops_the_run_cleanly() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(
        tmp.path(),
        "c.toml",
        "[sheet]\nr0 = 6.0\n[material]\nk_bend = 1000.0\n[wall]\ncontrol = \"pressure\"\n\
         p_star_levels = [1e6]\nspeed = 2.0\n[stop]\n[output]\ncheckpoint_every = 500\n",
    );
    let out = tmp.path().join("run");
    let o = bin()
        .arg("run")
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    eprintln!("{err}");
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("the run stopped at step"), "{err}");
    assert!(err.contains("ramp's top level"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.join("failed.state").exists());
    let last = crumple::run::list_checkpoints(&out)
        .pop()
        .expect("a checkpoint");
    crumple::io::state::SavedState::read(&last).expect("the kept checkpoint is readable");
}
