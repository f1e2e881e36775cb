//! Bit-for-bit reproducibility of whole runs through the `crumple` binary: the same config on
//! 1 and 2 threads, and a run killed (SIGKILL) several times and resumed, give identical
//! thermo.csv, snapshots (state, GSD, VTK) and final checkpoint.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

const CONFIG: &str = "\
[sheet]
r0 = 8.0
[material]
k_bend = 1000.0
plastic = true
[dynamics]
temperature = 0.2
seed = 3
[stop]
d1 = 0.3
[output]
thermo_every = 250
snapshot_every = 2000
snapshot_log = 3
snapshot_d1 = [0.1, 0.2]
checkpoint_every = 1000
checkpoint_keep = 2
";

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crumple"))
}

/// The same run with the adaptive time step, updated every 7 steps (so that checkpoints, every
/// 1000, fall between updates and must carry the current dt).
fn adaptive_config() -> String {
    CONFIG.replace(
        "seed = 3\n",
        "seed = 3\nadaptive_dt = true\nadaptive_every = 7\n",
    )
}

fn write_config(dir: &Path) -> PathBuf {
    write_config_text(dir, CONFIG)
}

fn write_config_text(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("config.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn run(cfg: &Path, out: &Path, threads: usize) {
    let st = bin()
        .args(["--threads", &threads.to_string(), "run"])
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .env("CRUMPLE_LOG", "warn")
        .status()
        .unwrap();
    assert!(st.success(), "run failed");
}

/// Every output file of a run directory, by relative path (checkpoints: only the last one, since
/// how many older ones survive depends on where a run was interrupted).
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for name in ["thermo.csv", "holds.csv", "config.toml"] {
        v.push((name.to_string(), std::fs::read(dir.join(name)).unwrap()));
    }
    let mut snaps: Vec<PathBuf> = std::fs::read_dir(dir.join("snapshots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    snaps.sort();
    for p in snaps {
        v.push((
            format!("snapshots/{}", p.file_name().unwrap().to_string_lossy()),
            std::fs::read(&p).unwrap(),
        ));
    }
    // The viewer formats: every .vtp and the .pvd byte for byte; the GSD file chunk by chunk
    // (a resumed file may place its index elsewhere, but every frame must hold the same data).
    v.push((
        "sheet.pvd".into(),
        std::fs::read(dir.join("sheet.pvd")).unwrap(),
    ));
    let mut vtps: Vec<PathBuf> = std::fs::read_dir(dir.join("vtk"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    vtps.sort();
    for p in vtps {
        v.push((
            format!("vtk/{}", p.file_name().unwrap().to_string_lossy()),
            std::fs::read(&p).unwrap(),
        ));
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
    assert!(oa.len() > 5, "too few outputs to compare");
}

#[test]
fn one_and_two_threads_give_identical_files() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path());
    run(&cfg, &tmp.path().join("t1"), 1);
    run(&cfg, &tmp.path().join("t2"), 2);
    assert_same(&tmp.path().join("t1"), &tmp.path().join("t2"));
}

#[test]
fn killed_and_resumed_runs_match_the_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path());
    let whole = tmp.path().join("whole");
    let full = timed_run(&cfg, &whole, 2);
    killed_and_resumed_match(&cfg, &whole, full, &tmp.path().join("cut"));
}

/// With the adaptive dt: 1 and 2 threads, and killed and resumed runs, give the same files; the
/// step reaches its ceiling on the loose sheet and falls as the ball is pressed.
#[test]
fn adaptive_dt_runs_are_reproducible_and_follow_the_contacts() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg_file = write_config_text(tmp.path(), &adaptive_config());
    run(&cfg_file, &tmp.path().join("t1"), 1);
    let full = timed_run(&cfg_file, &tmp.path().join("t2"), 2);
    assert_same(&tmp.path().join("t1"), &tmp.path().join("t2"));
    let thermo = std::fs::read_to_string(tmp.path().join("t1/thermo.csv")).unwrap();
    let col = |name: &str| {
        let mut lines = thermo.lines();
        let k = lines
            .next()
            .unwrap()
            .split(',')
            .position(|c| c == name)
            .unwrap();
        lines
            .map(|l| l.split(',').nth(k).unwrap().parse::<f64>().unwrap())
            .collect::<Vec<_>>()
    };
    let (dt, time, step) = (col("dt"), col("time"), col("step"));
    let resolved = std::fs::read_to_string(tmp.path().join("t1/config.toml")).unwrap();
    let cfg = crumple::config::Config::from_toml(&resolved).unwrap();
    let ceiling = cfg.dynamics.dt.unwrap();
    assert!(dt.iter().all(|&d| d > 0.0 && d <= ceiling));
    assert!(
        dt.contains(&ceiling),
        "once the initial transient has relaxed, the loose sheet runs at the ceiling"
    );
    let last = *dt.last().unwrap();
    assert!(last < 0.8 * ceiling, "dt at D1 = 0.3: {last} of {ceiling}");
    // The clock adds the steps up: between rows the time grows by at most ceiling per step.
    for k in 1..dt.len() {
        let (dtime, dsteps) = (time[k] - time[k - 1], step[k] - step[k - 1]);
        assert!(dtime > 0.0 && dtime <= ceiling * dsteps * (1.0 + 1e-12));
    }
    let (t2, cut) = (tmp.path().join("t2"), tmp.path().join("cut"));
    killed_and_resumed_match(&cfg_file, &t2, full, &cut);
}

/// A run on `threads` threads, and how long it took.
fn timed_run(cfg: &Path, out: &Path, threads: usize) -> Duration {
    let t0 = std::time::Instant::now();
    run(cfg, out, threads);
    t0.elapsed()
}

/// The run of `cfg` killed and resumed in `cut` gives the files of the uninterrupted `whole`
/// (a two-thread run that took `full`).
fn killed_and_resumed_match(cfg: &Path, whole: &Path, full: Duration, cut: &Path) {
    // Kill at several fractions of the run's length; resume each time.
    let kills = common::run_killed_and_resumed(
        env!("CARGO_BIN_EXE_crumple"),
        cfg,
        cut,
        full,
        &[0.15, 0.4, 0.7],
    );
    assert!(
        kills >= 1,
        "no run was interrupted: the test did not test resuming"
    );
    assert_same(whole, cut);
}

/// A run killed before its first periodic checkpoint resumes from the step-0 one: that resume
/// must not write the step-0 row and snapshots a second time. Made exact (no timing) by removing
/// every later checkpoint of a finished run.
#[test]
fn a_run_resumed_from_its_step_zero_checkpoint_matches() {
    let tmp = tempfile::tempdir().unwrap();
    let text = CONFIG.replace("checkpoint_keep = 2", "checkpoint_keep = 1000");
    let cfg = write_config_text(tmp.path(), &text);
    let whole = tmp.path().join("whole");
    run(&cfg, &whole, 2);
    let cut = tmp.path().join("cut");
    run(&cfg, &cut, 2);
    let first = cut.join("checkpoints").join(format!("step_{:012}.ckpt", 0));
    let saved = std::fs::read(&first).expect("a step-0 checkpoint");
    for p in crumple::run::list_checkpoints(&cut) {
        std::fs::remove_file(p).unwrap();
    }
    std::fs::write(&first, saved).unwrap();
    assert!(
        common::resume_cli(env!("CARGO_BIN_EXE_crumple"), &cut, 1),
        "the resume from step 0 failed"
    );
    assert_same(&whole, &cut);
}

#[test]
fn a_new_run_refuses_to_overwrite_an_old_one() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path());
    let out = tmp.path().join("r");
    std::fs::create_dir_all(out.join("checkpoints")).unwrap();
    let o = bin()
        .arg("run")
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    // An empty checkpoints/ holds nothing to resume: the way on is --force, not --resume.
    assert!(
        err.contains("already holds a run")
            && err.contains("cannot be resumed")
            && err.contains("--force")
            && !err.contains("crumple run --resume"),
        "{err}"
    );
}

#[test]
fn resume_refuses_a_different_model() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path());
    let out = tmp.path().join("r");
    let mut child = bin()
        .arg("run")
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .env("CRUMPLE_LOG", "warn")
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let _ = child.kill();
    child.wait().unwrap();
    let text = std::fs::read_to_string(out.join("config.toml")).unwrap();
    std::fs::write(
        out.join("config.toml"),
        text.replace("k_bend = 1000.0", "k_bend = 999.0"),
    )
    .unwrap();
    let o = bin().arg("run").arg("--resume").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("config hash differs"), "{err}");
}
