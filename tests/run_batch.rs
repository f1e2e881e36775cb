//! `crumple run` in batch jobs: `--set` (its effect and its errors), status lines on a stderr
//! that is not a terminal, SIGTERM writing a checkpoint from which the resumed run equals the
//! uninterrupted one byte for byte, and `--resume-or-start` in each case.

mod common;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Output, Stdio};

/// R0 = 10 (433 beads) to D1 = 0.2: about 32 000 steps, a few seconds on one thread.
const CONFIG: &str = "\
[sheet]
r0 = 10.0
[material]
k_bend = 1000.0
plastic = true
[stop]
d1 = 0.2
[output]
thermo_every = 250
snapshot_every = 4000
snapshot_d1 = [0.05, 0.1, 0.15]
checkpoint_every = 1000
checkpoint_keep = 2
";

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_crumple"));
    c.env("CRUMPLE_LOG", "warn");
    c
}

fn crumple(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn set_changes_the_config_and_bad_sets_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let out = tmp.path().join("run");
    let o = crumple(&[
        "run",
        p(&cfg),
        "--out",
        p(&out),
        "--quiet",
        "--set",
        "material.k_bend=100",
        "--set",
        "dynamics.seed=7",
        "--set",
        "stop.max_steps=300",
        "--set",
        "material.plastic=false",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let written = crumple::config::read_resolved(&out.join("config.toml")).unwrap();
    assert_eq!(written.material.k_bend, 100.0);
    assert_eq!(written.dynamics.seed, Some(7));
    assert_eq!(written.stop.max_steps, Some(300));
    assert_eq!(written.material.plastic, Some(false));

    for (set, needles) in [
        (
            "material.k_bnd=1.0",
            &["material.k_bnd", "unknown field", "k_bend"][..],
        ),
        (
            "materal.k_bend=1.0",
            &["materal", "expected one of", "material"],
        ),
        ("dynamics.seed=1.5", &["dynamics.seed", "expected u64"]),
        (
            "material.plastic=3",
            &["material.plastic", "expected a boolean"],
        ),
        ("sheet.r0.x=1", &["sheet.r0 is a float"]),
        (
            "material.k_bend=-1",
            &["material.k_bend", "positive", "from --set"],
        ),
        ("material.k_bend", &["KEY=VALUE"]),
    ] {
        let o = crumple(&[
            "run",
            p(&cfg),
            "--out",
            p(&tmp.path().join("bad")),
            "--quiet",
            "--set",
            set,
        ]);
        assert_eq!(o.status.code(), Some(2), "{set}: {}", text(&o));
        let t = text(&o);
        for n in needles {
            assert!(t.contains(n), "--set {set}: {n:?} not in {t}");
        }
    }
    assert!(!tmp.path().join("bad").join("config.toml").exists());
}

/// Starts `crumple --threads 1 run CONFIG --out OUT` with stderr piped (not a terminal) and
/// status lines every 0.1 s; SIGTERMs it at its second status line. Returns (exit code, every
/// status line, stderr).
fn run_and_sigterm(cfg: &Path, out: &Path) -> (Option<i32>, Vec<String>, String) {
    let mut child = bin()
        .args(["--threads", "1", "run", p(cfg), "--out", p(out)])
        .args(["--status-every", "0.1"])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let pid = child.id();
    let stderr = BufReader::new(child.stderr.take().unwrap());
    let mut status = Vec::new();
    let mut all = String::new();
    for line in stderr.lines() {
        let line = line.unwrap();
        all.push_str(&line);
        all.push('\n');
        if line.starts_with("status: ") {
            status.push(line);
            if status.len() == 2 {
                common::sigterm(pid);
            }
        }
    }
    (child.wait().unwrap().code(), status, all)
}

#[test]
fn sigterm_checkpoints_and_the_resumed_run_equals_the_uninterrupted_one() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let whole = tmp.path().join("whole");
    let o = crumple(&[
        "--threads",
        "2",
        "run",
        p(&cfg),
        "--out",
        p(&whole),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));

    let cut = tmp.path().join("cut");
    let (code, status, stderr) = run_and_sigterm(&cfg, &cut);
    // Status lines off a terminal: step, D1, P*, rate, ETA.
    let first = &status[0];
    for field in ["status: step ", "D1 = ", "P* = ", "steps/s", "ETA "] {
        assert!(first.contains(field), "{field:?} not in {first}");
    }
    assert_eq!(
        code,
        Some(143),
        "SIGTERM: exit 128 + 15 after the checkpoint\n{stderr}"
    );
    assert!(
        stderr.contains("interrupted by SIGTERM")
            && stderr.contains(&format!("crumple run --resume {}", cut.display())),
        "{stderr}"
    );
    // The checkpoint is of the step where the run stopped (not one of the periodic ones).
    let last = crumple::run::list_checkpoints(&cut).pop().unwrap();
    let step = crumple::io::state::SavedState::read(&last).unwrap().step;
    let at = stderr
        .split("stopped at step ")
        .nth(1)
        .and_then(|s| s.split(',').next())
        .and_then(|s| s.parse::<u64>().ok())
        .expect("the message names the step");
    assert_eq!(step, at);
    assert!(!cut.join(".crumple.lock").exists(), "the lock is released");

    assert!(common::resume_cli(env!("CARGO_BIN_EXE_crumple"), &cut, 2));
    common::assert_same_outputs(&whole, &cut);
    assert_eq!(
        std::fs::read(whole.join("thermo.csv")).unwrap(),
        std::fs::read(cut.join("thermo.csv")).unwrap()
    );
}

#[test]
fn resume_or_start_starts_resumes_skips_and_refuses() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let ros = |out: &Path, extra: &[&str]| {
        let mut args = vec!["--threads", "2", "run", p(&cfg), "--out", p(out), "--quiet"];
        args.push("--resume-or-start");
        args.extend_from_slice(extra);
        crumple(&args)
    };
    // Empty: starts (and here, finishes).
    let whole = tmp.path().join("whole");
    let o = ros(&whole, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("finished: "), "{}", text(&o));
    // Finished, same config: says so, exit 0, nothing written.
    let thermo = std::fs::read(whole.join("thermo.csv")).unwrap();
    let o = ros(&whole, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("nothing to do"), "{}", text(&o));
    assert_eq!(std::fs::read(whole.join("thermo.csv")).unwrap(), thermo);
    // A different config: refused, naming the keys.
    let o = ros(
        &whole,
        &["--set", "dynamics.seed=2", "--set", "wall.speed=0.2"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("different config") && t.contains("dynamics.seed: 1 -> 2"),
        "{t}"
    );
    assert!(t.contains("wall.speed: 0.1 -> 0.2"), "{t}");
    // Unfinished (stopped by SIGTERM): resumed to the uninterrupted run's outputs.
    let cut = tmp.path().join("cut");
    let (code, _, stderr) = run_and_sigterm(&cfg, &cut);
    assert_eq!(code, Some(143), "{stderr}");
    let o = ros(&cut, &[]);
    assert!(o.status.success(), "{}", text(&o));
    common::assert_same_outputs(&whole, &cut);
    // Output without a checkpoint (stopped before its first): started afresh.
    let early = tmp.path().join("early");
    std::fs::create_dir_all(&early).unwrap();
    std::fs::copy(whole.join("config.toml"), early.join("config.toml")).unwrap();
    std::fs::write(early.join("thermo.csv"), "step\n").unwrap();
    let o = ros(&early, &[]);
    assert!(o.status.success(), "{}", text(&o));
    common::assert_same_outputs(&whole, &early);
    // --resume-or-start does not go with --force or --resume.
    let o = ros(&early, &["--force"]);
    assert_eq!(o.status.code(), Some(2));
}
