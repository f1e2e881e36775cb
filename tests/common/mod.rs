//! Shared set-up of the integration tests.
#![allow(dead_code)]

use crumple::config::Config;
use crumple::run::Simulation;

/// A small config (R0 = 8, 295 beads, k_B = 1000) compressed to `d1`; `extra` is appended
/// (further tables).
pub fn small_config(d1: f64, extra: &str) -> Config {
    small_config_with_material(d1, extra)
}

/// As [`small_config`], with `material` lines added to the `[material]` table.
pub fn small_config_with_material(d1: f64, material: &str) -> Config {
    let text =
        format!("[sheet]\nr0 = 8.0\n[stop]\nd1 = {d1}\n[material]\nk_bend = 1000.0\n{material}");
    Config::from_toml(&text).unwrap().resolve().unwrap()
}

/// Runs a simulation of `cfg` until its protocol finishes.
pub fn crumpled(cfg: &Config) -> Simulation {
    let mut sim = Simulation::new(cfg).unwrap();
    while sim.pstate.phase != crumple::integrate::Phase::Finished {
        sim.step().unwrap();
    }
    sim
}

/// Whether `program args…` runs successfully: the check that a real peer (LAMMPS, a Python
/// reader) is installed. A missing peer is a skip, announced on stderr (libtest captures
/// `eprintln!`, and a skip must be visible), unless CRUMPLE_REQUIRE_PEERS=1 (CI): then it fails.
pub fn peer_available(program: &str, args: &[&str], what: &str) -> bool {
    let ok = std::process::Command::new(program)
        .args(args)
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var("CRUMPLE_REQUIRE_PEERS").as_deref() != Ok("1"),
            "CRUMPLE_REQUIRE_PEERS=1 but {what} is missing"
        );
        use std::io::Write;
        let _ = writeln!(std::io::stderr(), "skipped: {what} is not installed");
    }
    ok
}

/// Runs `crumple run` (the binary) on `config` text in `dir`; returns the run directory.
pub fn run_cli(bin: &str, dir: &std::path::Path, config: &str) -> std::path::PathBuf {
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, config).unwrap();
    let run = dir.join("run");
    let st = std::process::Command::new(bin)
        .arg("run")
        .arg(&cfg)
        .arg("--out")
        .arg(&run)
        .arg("--quiet")
        .env("CRUMPLE_LOG", "warn")
        .status()
        .unwrap();
    assert!(st.success(), "crumple run failed");
    run
}

/// Runs `crumple --threads THREADS run --resume dir --quiet` (the binary `bin`); whether it
/// succeeded.
pub fn resume_cli(bin: &str, dir: &std::path::Path, threads: usize) -> bool {
    std::process::Command::new(bin)
        .args(["--threads", &threads.to_string(), "run", "--resume"])
        .arg(dir)
        .arg("--quiet")
        .env("CRUMPLE_LOG", "warn")
        .status()
        .unwrap()
        .success()
}

/// Runs `crumple run cfg --out out` (the binary `bin`, two threads), SIGKILLing it at each of
/// `fracs` of `full` (the uninterrupted run's wall time) and resuming each time, then lets a last
/// resume (one thread) finish it. Returns how many runs were really killed, so that a caller can
/// assert the test did test resuming.
pub fn run_killed_and_resumed(
    bin: &str,
    cfg: &std::path::Path,
    out: &std::path::Path,
    full: std::time::Duration,
    fracs: &[f64],
) -> usize {
    let mut kills = 0;
    for (k, &frac) in fracs.iter().enumerate() {
        let mut cmd = std::process::Command::new(bin);
        cmd.args(["--threads", "2", "run"])
            .env("CRUMPLE_LOG", "warn");
        // A kill before the step-0 checkpoint was complete leaves nothing to resume (the run
        // says so): start afresh then.
        if k == 0 || crumple::run::list_checkpoints(out).is_empty() {
            cmd.arg(cfg)
                .arg("--out")
                .arg(out)
                .arg("--force")
                .arg("--quiet");
        } else {
            cmd.arg("--resume").arg(out).arg("--quiet");
        }
        let mut child = cmd.spawn().unwrap();
        std::thread::sleep(full.mul_f64(frac));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
    }
    assert!(
        !crumple::run::list_checkpoints(out).is_empty(),
        "every run was killed before its step-0 checkpoint"
    );
    assert!(resume_cli(bin, out, 1), "the last resume failed");
    kills
}

/// Every output file of a run directory, by relative path: thermo.csv, holds.csv, config.toml,
/// the state snapshots, the VTK frames and .pvd, the GSD frames chunk by chunk (a resumed file may
/// place its index elsewhere) and the last checkpoint (how many older ones survive depends on
/// where a run was interrupted).
pub fn run_outputs(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for name in ["thermo.csv", "holds.csv", "config.toml", "sheet.pvd"] {
        v.push((name.to_string(), std::fs::read(dir.join(name)).unwrap()));
    }
    for sub in ["snapshots", "vtk"] {
        let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(dir.join(sub))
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
    let gsd = crumple::io::gsd::GsdReader::open(&dir.join("sheet.gsd")).unwrap();
    for frame in 0..gsd.frames() {
        for name in gsd.chunk_names(frame) {
            let c = gsd.chunk(frame, name).unwrap();
            v.push((format!("sheet.gsd frame {frame} {name}"), c.bytes.clone()));
        }
    }
    let last = crumple::run::list_checkpoints(dir)
        .pop()
        .expect("a checkpoint");
    v.push(("last checkpoint".into(), std::fs::read(last).unwrap()));
    v
}

/// The run directories `a` and `b` hold the same outputs, byte for byte ([`run_outputs`]).
pub fn assert_same_outputs(a: &std::path::Path, b: &std::path::Path) {
    let (oa, ob) = (run_outputs(a), run_outputs(b));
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
    assert!(oa.len() > 5, "too few outputs to compare");
}

/// Sends SIGTERM to the process `pid`.
pub fn sigterm(pid: u32) {
    // SAFETY: kill(2) has no memory effects; the pid is a child not yet reaped.
    let r = unsafe { libc::kill(pid as libc::pid_t, libc::SIGTERM) };
    assert_eq!(r, 0, "kill({pid}, SIGTERM) failed");
}

/// Waits until `done()` holds, polling every 20 ms, for at most `timeout`; whether it held.
pub fn wait_until(timeout: std::time::Duration, mut done: impl FnMut() -> bool) -> bool {
    let t0 = std::time::Instant::now();
    while t0.elapsed() < timeout {
        if done() {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    done()
}
