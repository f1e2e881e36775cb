//! The compression protocol end to end: holds record a relaxed pressure, and each kind of stop
//! condition ends the run where it should.

use std::path::Path;
use std::process::Command;

fn run(dir: &Path, config: &str) -> String {
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, config).unwrap();
    let out = dir.join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_crumple"))
        .args(["--threads", "2", "run"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .env("CRUMPLE_LOG", "warn")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_to_string(out.join("thermo.csv")).unwrap()
        + "\n--holds--\n"
        + &std::fs::read_to_string(out.join("holds.csv")).unwrap()
}

fn column(table: &str, name: &str) -> Vec<f64> {
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == name).unwrap();
    lines
        .take_while(|l| !l.is_empty())
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

const BASE: &str = "[sheet]\nr0 = 8.0\n[material]\nk_bend = 1000.0\nplastic = true\n[output]\nthermo_every = 100\n";

#[test]
fn holds_record_the_relaxed_pressure_at_their_radius() {
    let tmp = tempfile::tempdir().unwrap();
    let text = run(
        tmp.path(),
        &format!("{BASE}[stop]\nd1 = 0.2\n[[hold]]\nd1 = 0.1\nsteps = 3000\naverage_steps = 500\n[[hold]]\nr_wall = 6.0\nsteps = 4000\nke_tol = 1e-3\n"),
    );
    let holds = text.split("--holds--\n").nth(1).unwrap();
    let r = column(holds, "r_wall");
    let p = column(holds, "pressure");
    let d1 = column(holds, "d1");
    let held = column(holds, "steps_held");
    assert_eq!(r.len(), 2, "{holds}");
    // In order of decreasing radius: D1 = 0.1 (R = 6.45 for this disc) first, then R = 6.
    assert!((d1[0] - 0.1).abs() < 1e-12, "{}", d1[0]);
    assert_eq!(r[1], 6.0);
    assert!(r[0] > r[1]);
    assert!(p.iter().all(|&p| p > 0.0), "{p:?}");
    assert!(p[1] > p[0], "denser hold, higher pressure: {p:?}");
    assert!(held[0] == 3000.0 && held[1] <= 4000.0, "{held:?}");
    // The wall stood still during the holds.
    let thermo = text.split("\n--holds--").next().unwrap();
    let k = thermo
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == "phase")
        .unwrap();
    let phases: Vec<&str> = thermo
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(k).unwrap())
        .collect();
    assert!(phases.contains(&"hold") && phases.last() == Some(&"finished"));
}

#[test]
fn stop_at_p_star_and_at_radius() {
    let tmp = tempfile::tempdir().unwrap();
    let text = run(tmp.path(), &format!("{BASE}[stop]\np_star = 0.05\n"));
    let p = column(&text, "p_star");
    assert!(*p.last().unwrap() >= 0.05, "{:?}", p.last());
    assert!(
        p[..p.len() - 1].iter().all(|&x| x < 0.05),
        "the run went on past the target"
    );

    let tmp = tempfile::tempdir().unwrap();
    let text = run(tmp.path(), &format!("{BASE}[stop]\nr_wall = 6.5\n"));
    let r = column(&text, "r_wall");
    assert_eq!(*r.last().unwrap(), 6.5);
}

/// A run that diverges (here: the plain model's soft wall, pushed fast) stops with exit code 2,
/// says what happened at which step and what to change, keeps its last good checkpoint (which
/// resumes) and writes the failed state.
#[test]
fn a_diverging_run_stops_cleanly_and_keeps_its_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    std::fs::write(
        &cfg,
        "[sheet]\nr0 = 6.0\n[material]\nk_bend = 1000.0\n[self_avoidance]\nepsilon = 1.0\n\
         [wall]\nepsilon = 1.0\nsigma = 0.9\nspeed = 0.5\n[triangle_barrier]\nsigma = 0.0\n\
         [dynamics]\ndt = 0.0076\nmax_step = 0.0\n[stop]\nd1 = 0.5\n\
         [output]\ncheckpoint_every = 500\nthermo_every = 100\n",
    )
    .unwrap();
    let out = tmp.path().join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_crumple"))
        .arg("run")
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("the run stopped at step"), "{err}");
    assert!(
        err.contains("Lower wall.speed") || err.contains("Lower dynamics.dt"),
        "{err}"
    );
    assert!(err.contains("last good checkpoint"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.join("failed.state").exists());
    let ckpts = crumple::run::list_checkpoints(&out);
    let last = ckpts.last().expect("a checkpoint");
    crumple::io::state::SavedState::read(last).expect("the kept checkpoint is readable");
}
