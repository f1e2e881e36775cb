//! Crash testing (docs/reliability.md): a small run killed at many points — by SIGKILL at
//! seeded pseudo-random moments, and by an abort in the middle of its own checkpoint,
//! snapshot and collection writes (the `CRUMPLE_DEBUG_ABORT_WRITE` hook of `crumple::io`) —
//! and resumed each time ends with the files of the uninterrupted run, byte for byte; a run
//! whose disk fills (`CRUMPLE_DEBUG_FAIL_WRITE`) stops with an error naming the file and its
//! last checkpoint readable, and resumes to the same files once there is room.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_crumple");

/// 169 beads, about 2 s on one thread: checkpoints, snapshots (state, GSD, VTK) and thermo
/// rows often enough that kills fall between and inside them.
const CONFIG: &str = "\
[sheet]
r0 = 6.0
[material]
k_bend = 1000.0
plastic = true
[dynamics]
temperature = 0.1
[wall]
speed = 0.3
[stop]
d1 = 0.15
[output]
thermo_every = 50
snapshot_every = 400
checkpoint_every = 300
checkpoint_keep = 3
";

fn cmd(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Command {
    let mut c = Command::new(BIN);
    c.args(["--threads", "1"]);
    for a in args {
        c.arg(a);
    }
    c.env("CRUMPLE_LOG", "warn");
    c
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn fresh(cfg: &Path, out: &Path) -> Command {
    cmd(&[&"run", &cfg, &"--out", &out, &"--quiet", &"--force"])
}

fn resume(out: &Path) -> Command {
    cmd(&[&"run", &"--resume", &out, &"--quiet"])
}

/// Every output of a run but the checkpoints kept before the last (how many survive depends
/// on where a run was interrupted), by relative path, with its bytes.
fn outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                todo.push(p);
            } else if !rel.starts_with("checkpoints/")
                && rel != "sheet.gsd"
                && !rel.ends_with(".tmp")
                && !rel.ends_with(".crumple.lock")
            {
                m.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let last = crumple::run::list_checkpoints(dir)
        .pop()
        .expect("a checkpoint");
    m.insert("last checkpoint".into(), std::fs::read(last).unwrap());
    // The GSD file chunk by chunk (a resumed file may place its index elsewhere).
    let gsd = crumple::io::gsd::GsdReader::open(&dir.join("sheet.gsd")).unwrap();
    for f in 0..gsd.frames() {
        for name in gsd.chunk_names(f) {
            m.insert(
                format!("sheet.gsd {f} {name}"),
                gsd.chunk(f, name).unwrap().bytes,
            );
        }
    }
    m
}

fn assert_same(whole: &Path, cut: &Path, what: &str) {
    let (a, b) = (outputs(whole), outputs(cut));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "{what}: different files"
    );
    for (k, v) in &a {
        assert!(
            v == &b[k],
            "{what}: {k} differs from the uninterrupted run's"
        );
    }
    assert!(a.contains_key("thermo.csv") && a.len() > 10);
}

/// No temporary file of an atomic write is left in `dir` but after an abort.
fn temporaries(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for sub in ["", "checkpoints", "snapshots", "vtk"] {
        for e in std::fs::read_dir(dir.join(sub))
            .into_iter()
            .flatten()
            .flatten()
        {
            if e.file_name().to_string_lossy().ends_with(".tmp") {
                v.push(e.path());
            }
        }
    }
    v
}

/// The step of the last checkpoint of `dir`.
fn last_checkpoint(dir: &Path) -> Option<u64> {
    let p = crumple::run::list_checkpoints(dir).pop()?;
    p.file_stem()?.to_str()?.strip_prefix("step_")?.parse().ok()
}

/// The last step of a finished run.
fn last_step(dir: &Path) -> u64 {
    last_checkpoint(dir).unwrap()
}

/// A small deterministic generator (the kill times are pseudo-random but the same every run).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn runs_killed_anywhere_resume_to_the_uninterrupted_files() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let whole = tmp.path().join("whole");
    let t0 = Instant::now();
    let o = fresh(&cfg, &whole).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let full = t0.elapsed();

    // Aborts inside the run's own writes, each followed by a resume that is itself aborted
    // at its next such write: the second checkpoint, the first snapshot after step 0, the
    // collection file, a VTK frame, a checkpoint again; then a resume to the end.
    let cut = tmp.path().join("cut");
    let mut aborted = 0;
    for (k, hook) in [
        ".ckpt:2", ".state:2", ".pvd:3", ".vtp:2", ".ckpt:1", ".ckpt:3",
    ]
    .iter()
    .enumerate()
    {
        let mut c = if k == 0 {
            fresh(&cfg, &cut)
        } else {
            resume(&cut)
        };
        let o = c.env("CRUMPLE_DEBUG_ABORT_WRITE", hook).output().unwrap();
        if !o.status.success() {
            aborted += 1;
        }
    }
    assert!(
        aborted >= 5,
        "only {aborted} of the runs were aborted in a write"
    );
    let o = resume(&cut).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_same(&whole, &cut, "aborted in writes");

    // SIGKILL at seeded pseudo-random points: once the run has checkpointed past a random
    // step (so that the kills follow the run's progress, whatever the machine's load), after
    // a further random delay of up to 40 ms (anywhere between or inside its writes).
    let killed = tmp.path().join("killed");
    let steps = last_step(&whole);
    let mut rng = Lcg(28);
    let mut targets: Vec<u64> = (0..8)
        .map(|_| (0.9 * steps as f64 * rng.next()) as u64)
        .collect();
    targets.sort();
    let mut kills = 0;
    let mut log = Vec::new();
    for (k, &target) in targets.iter().enumerate() {
        let delay = Duration::from_secs_f64(0.04 * rng.next());
        let mut c = if k == 0 || crumple::run::list_checkpoints(&killed).is_empty() {
            fresh(&cfg, &killed)
        } else {
            resume(&killed)
        };
        let mut child = c.spawn().unwrap();
        let start = Instant::now();
        while child.try_wait().unwrap().is_none()
            && last_checkpoint(&killed) < Some(target)
            && start.elapsed() < full * 4
        {
            std::thread::sleep(Duration::from_millis(1));
        }
        std::thread::sleep(delay);
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        log.push((target, delay, child.wait().unwrap()));
    }
    assert!(kills >= 6, "only {kills} runs were killed: {log:?}");
    let o = resume(&killed).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_same(&whole, &killed, "killed by SIGKILL");
}

#[test]
fn a_full_disk_stops_the_run_cleanly_with_its_last_checkpoint_readable() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let whole = tmp.path().join("whole");
    let o = fresh(&cfg, &whole).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));

    // The disk fills at the third checkpoint (step 600): every write of it fails from there.
    let full = tmp.path().join("full");
    let o = fresh(&cfg, &full)
        .env("CRUMPLE_DEBUG_FAIL_WRITE", ".ckpt:3")
        .output()
        .unwrap();
    let e = stderr(&o);
    assert!(!o.status.success(), "the run went on past a full disk");
    assert_eq!(o.status.code(), Some(2), "not a clean stop: {e}");
    assert!(
        e.contains("No space left on device") && e.contains("step_000000000600.ckpt"),
        "{e}"
    );
    assert_eq!(e.matches("No space left on device").count(), 1, "{e}");
    let ckpts = crumple::run::list_checkpoints(&full);
    assert_eq!(
        ckpts.last().unwrap().file_name().unwrap(),
        "step_000000000300.ckpt"
    );
    for c in &ckpts {
        crumple::io::state::SavedState::read(c).expect("every checkpoint left is readable");
    }
    assert!(temporaries(&full).is_empty(), "{:?}", temporaries(&full));
    assert!(
        !full.join(".crumple.lock").exists(),
        "the lock was left behind"
    );

    // Room again: the resume finishes with the uninterrupted run's files.
    let o = resume(&full).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_same(&whole, &full, "after a full disk");
}
