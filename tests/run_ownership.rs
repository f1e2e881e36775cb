//! A run directory is owned (docs/robustness.md): a new run refuses any crumple output already
//! there, a lock file keeps a second writer out (and a stale one is taken over), `--force`
//! removes only crumple's files, and `export lammps` does not overwrite an export silently.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const CONFIG: &str = "[sheet]\nr0 = 8.0\n[material]\nk_bend = 1000.0\n[stop]\nd1 = 0.15\n";
const BIN: &str = env!("CARGO_BIN_EXE_crumple");

fn crumple(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(BIN)
        .args(args)
        .env("CRUMPLE_LOG", "warn")
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `crumple run CONFIG --out DIR --quiet [extra]`.
fn run_into(cfg: &Path, dir: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<&std::ffi::OsStr> = vec![
        "run".as_ref(),
        cfg.as_os_str(),
        "--out".as_ref(),
        dir.as_os_str(),
        "--quiet".as_ref(),
    ];
    args.extend(extra.iter().map(|a| std::ffi::OsStr::new(*a)));
    crumple(&args)
}

fn resume(dir: &Path) -> Output {
    crumple(&[
        "run".as_ref(),
        "--resume".as_ref(),
        dir.as_os_str(),
        "--quiet".as_ref(),
    ])
}

/// Every file under `dir` with its bytes.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut m = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else {
                m.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    m
}

/// A finished run in `tmp/run`, and its config file.
fn finished_run(tmp: &Path) -> (PathBuf, PathBuf) {
    let run = common::run_cli(BIN, tmp, CONFIG);
    (tmp.join("c.toml"), run)
}

#[test]
fn a_finished_run_without_checkpoints_is_refused_and_left_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let (cfg, run) = finished_run(tmp.path());
    std::fs::remove_dir_all(run.join("checkpoints")).unwrap();
    let before = tree(&run);
    assert!(before.contains_key(Path::new("thermo.csv")));
    let o = run_into(&cfg, &run, &[]);
    assert!(!o.status.success(), "the run into an old run succeeded");
    let err = stderr(&o);
    assert!(
        err.contains(&run.display().to_string())
            && err.contains("config.toml")
            && err.contains("thermo.csv")
            && err.contains("--force"),
        "{err}"
    );
    assert_eq!(before, tree(&run), "the refused run changed the old one");
    // An empty directory is fine.
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    assert!(run_into(&cfg, &empty, &[]).status.success());
}

#[test]
fn a_live_lock_refuses_a_second_run_and_a_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let (cfg, run) = finished_run(tmp.path());
    assert!(
        !run.join(".crumple.lock").exists(),
        "the finished run left its lock"
    );
    let me = std::process::id();
    let lock = run.join(".crumple.lock");
    std::fs::write(&lock, format!("pid {me}\n")).unwrap();
    let before = tree(&run);
    for o in [resume(&run), run_into(&cfg, &run, &["--force"])] {
        assert!(!o.status.success(), "a second writer got in");
        let err = stderr(&o);
        assert!(
            err.contains(&format!("process {me}")) && err.contains(".crumple.lock"),
            "{err}"
        );
    }
    assert_eq!(before, tree(&run), "a refused writer changed the run");
    // The same for a fresh directory locked by a live process.
    let fresh = tmp.path().join("fresh");
    std::fs::create_dir(&fresh).unwrap();
    std::fs::write(fresh.join(".crumple.lock"), format!("pid {me}\n")).unwrap();
    let o = run_into(&cfg, &fresh, &[]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains(&format!("process {me}")));
    assert!(!fresh.join("config.toml").exists());
}

#[test]
fn a_stale_lock_is_taken_over_with_a_warning() {
    let tmp = tempfile::tempdir().unwrap();
    let (cfg, run) = finished_run(tmp.path());
    // Above Linux's largest pid (2^22): no process has it.
    let dead = 4_194_304 + 17;
    let lock = run.join(".crumple.lock");
    std::fs::write(&lock, format!("pid {dead}\n")).unwrap();
    let o = resume(&run);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("stale lock") && err.contains(&dead.to_string()),
        "{err}"
    );
    assert!(!lock.exists(), "the run did not remove its lock");
    // A new run too.
    let fresh = tmp.path().join("fresh");
    std::fs::create_dir(&fresh).unwrap();
    std::fs::write(fresh.join(".crumple.lock"), format!("pid {dead}\n")).unwrap();
    let o = run_into(&cfg, &fresh, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("stale lock"));
    assert!(!fresh.join(".crumple.lock").exists());
}

#[test]
fn force_removes_crumples_files_and_keeps_foreign_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let (cfg, run) = finished_run(tmp.path());
    let fake = run.join("snapshots").join("step_999999999999.state");
    std::fs::write(&fake, b"an old snapshot").unwrap();
    let notes = run.join("snapshots").join("notes.txt");
    std::fs::write(&notes, b"mine").unwrap();
    std::fs::create_dir_all(run.join("analysis")).unwrap();
    std::fs::write(run.join("analysis").join("density.csv"), b"old").unwrap();
    let thermo_rows = std::fs::read_to_string(run.join("thermo.csv"))
        .unwrap()
        .lines()
        .count();
    let o = run_into(&cfg, &run, &["--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("notes.txt"),
        "the foreign file is not named: {err}"
    );
    assert_eq!(std::fs::read(&notes).unwrap(), b"mine");
    assert!(!fake.exists(), "--force left crumple's old snapshot");
    assert!(
        !run.join("analysis").exists(),
        "--force left the stale analysis"
    );
    // One run's thermo.csv, not two.
    let rows = std::fs::read_to_string(run.join("thermo.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, thermo_rows);
    assert!(run
        .join("snapshots")
        .join("step_000000000000.state")
        .exists());
}

#[test]
fn export_refuses_to_overwrite_without_force() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let out = tmp.path().join("lmp");
    let export = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "export".as_ref(),
            "lammps".as_ref(),
            cfg.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ];
        args.extend(extra.iter().map(|a| std::ffi::OsStr::new(*a)));
        crumple(&args)
    };
    assert!(export(&[]).status.success());
    std::fs::write(out.join("in.crumple"), b"edited").unwrap();
    let o = export(&[]);
    assert!(!o.status.success(), "the second export overwrote the first");
    let err = stderr(&o);
    assert!(
        err.contains("--force") && err.contains("in.crumple"),
        "{err}"
    );
    assert_eq!(std::fs::read(out.join("in.crumple")).unwrap(), b"edited");
    let o = export(&["--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_ne!(std::fs::read(out.join("in.crumple")).unwrap(), b"edited");
}
