//! The bad-input corpus beyond configs (those are `tests/bad_configs/`): damaged states,
//! thermo tables, LAMMPS data files and GSD files, devices given as files, and the runs whose
//! messages once misled. Each test builds its input from a small finished run and checks that
//! the error names the file and the real cause, and that its remedy works (docs/reliability.md).

use crumple::io::state::SavedState;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const BIN: &str = env!("CARGO_BIN_EXE_crumple");

/// 85 beads, 1402 steps, well under a second.
const CONFIG: &str = "\
[sheet]
r0 = 4.0
[material]
k_bend = 1000.0
[wall]
speed = 0.5
[stop]
d1 = 0.1
[output]
thermo_every = 100
snapshot_every = 1000
checkpoint_every = 500
checkpoint_keep = 10
";

fn crumple(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut c = Command::new(BIN);
    for a in args {
        c.arg(a);
    }
    c.env("CRUMPLE_LOG", "warn").output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Fails unless `o` failed with a message holding every one of `want` and none of `not`.
fn refused(o: &Output, want: &[&str], not: &[&str]) -> String {
    let e = stderr(o);
    assert!(!o.status.success(), "expected a failure, got success: {e}");
    for w in want {
        assert!(e.contains(w), "the message lacks {w:?}: {e}");
    }
    for n in not {
        assert!(!e.contains(n), "the message holds {n:?}: {e}");
    }
    e
}

/// A finished run of [`CONFIG`], made once; tests copy it.
fn finished() -> &'static Path {
    static RUN: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &RUN.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let cfg = tmp.path().join("c.toml");
        std::fs::write(&cfg, CONFIG).unwrap();
        let run = tmp.path().join("run");
        let o = crumple(&[&"run", &cfg, &"--out", &run, &"--quiet"]);
        assert!(o.status.success(), "{}", stderr(&o));
        (tmp, run)
    })
    .1
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else if e.file_name() != ".crumple.lock" {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// A copy of the finished run in a fresh directory.
fn run_copy() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    copy_dir(finished(), &run);
    (tmp, run)
}

fn snapshot(run: &Path) -> PathBuf {
    run.join("snapshots")
        .join(format!("step_{:012}.state", 1000))
}

/// `src` with the f64 at byte `at` set to `v` and the checksum made right again.
fn patched_state(src: &Path, dst: &Path, at: usize, v: f64) {
    let mut b = std::fs::read(src).unwrap();
    b[at..at + 8].copy_from_slice(&v.to_le_bytes());
    let n = b.len() - 32;
    let d = Sha256::digest(&b[..n]);
    b[n..].copy_from_slice(&d);
    std::fs::write(dst, b).unwrap();
}

const BEADS: usize = 85;
const X0: usize = crumple::io::state::HEADER_BYTES;
const V0: usize = X0 + 24 * BEADS;
const RADIUS: usize = 72;

#[test]
fn a_state_with_a_nan_position_is_refused_naming_file_and_bead() {
    let (tmp, run) = run_copy();
    let bad = tmp.path().join("nan.state");
    patched_state(&snapshot(&run), &bad, X0 + 8 * 4, f64::NAN);
    let cfg = run.join("config.toml");
    let o = crumple(&[&"energy", &bad, &"--config", &cfg]);
    refused(
        &o,
        &["nan.state", "bead 1's position is not finite"],
        &["unstable", "dt"],
    );
}

#[test]
fn a_state_with_an_infinite_radius_is_refused_naming_the_field() {
    let (tmp, run) = run_copy();
    let bad = tmp.path().join("inf.state");
    patched_state(&snapshot(&run), &bad, RADIUS, f64::INFINITY);
    let cfg = run.join("config.toml");
    let o = crumple(&[&"energy", &bad, &"--config", &cfg]);
    refused(&o, &["inf.state", "wall radius is inf"], &["unstable"]);
    let e = SavedState::read(&bad).unwrap_err().to_string();
    assert!(e.contains("wall radius"), "{e}");
}

#[test]
fn a_nan_velocity_checkpoint_is_not_resumed_from() {
    let (_tmp, run) = run_copy();
    let last = crumple::run::list_checkpoints(&run).pop().unwrap();
    patched_state(&last.clone(), &last, V0, f64::NAN);
    let o = crumple(&[&"run", &"--resume", &run, &"--quiet"]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("skipping unreadable checkpoint") && e.contains("velocity is not finite"),
        "{e}"
    );
    // The resume went back to the checkpoint before and wrote the last one again, finite.
    assert!(SavedState::read(&last).is_ok());
    assert_eq!(
        std::fs::read(&last).unwrap(),
        std::fs::read(
            finished()
                .join("checkpoints")
                .join(last.file_name().unwrap())
        )
        .unwrap()
    );
}

/// A LAMMPS data file of the run's snapshot at step 1000, its positions times `scale`, with
/// the bonds of `bonds` (atom ids) when given.
fn data_file(run: &Path, path: &Path, scale: f64, bonds: Option<Vec<[usize; 2]>>) {
    let s = SavedState::read(&snapshot(run)).unwrap();
    let mut t = format!("test\n\n{} atoms\n1 atom types\n", s.x.len());
    if let Some(b) = &bonds {
        t.push_str(&format!("{} bonds\n1 bond types\n", b.len()));
    }
    t.push_str("-100 100 xlo xhi\n-100 100 ylo yhi\n-100 100 zlo zhi\n\nAtoms # atomic\n\n");
    for (i, p) in s.x.iter().enumerate() {
        let p = *p * scale;
        t.push_str(&format!("{} 1 {} {} {}\n", i + 1, p.x, p.y, p.z));
    }
    if let Some(b) = bonds {
        t.push_str("\nBonds\n\n");
        for (k, [i, j]) in b.iter().enumerate() {
            t.push_str(&format!("{} 1 {i} {j}\n", k + 1));
        }
    }
    std::fs::write(path, t).unwrap();
}

/// The sheet's bonds as atom ids.
fn lattice_bonds(run: &Path) -> Vec<[usize; 2]> {
    let cfg = crumple::config::read_resolved(&run.join("config.toml")).unwrap();
    let sheet = crumple::build::sheet(&cfg);
    sheet
        .topology
        .bonds
        .iter()
        .map(|&[a, b]| [a as usize + 1, b as usize + 1])
        .collect()
}

#[test]
fn a_finite_state_outside_the_wall_is_said_so_with_r_wall_as_the_remedy() {
    let (tmp, run) = run_copy();
    let data = tmp.path().join("big.lmp");
    data_file(&run, &data, 3.0, None);
    let cfg = run.join("config.toml");
    let o = crumple(&[&"energy", &data, &"--config", &cfg]);
    let e = refused(
        &o,
        &["big.lmp", "outside the wall", "wall.r_start", "--r-wall"],
        &["unstable", "dt"],
    );
    // The remedy works: the radius it names holds every bead.
    let r = e
        .split("R ≥ ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .expect("a radius to give");
    let o = crumple(&[&"energy", &data, &"--config", &cfg, &"--r-wall", &r]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn lammps_bonds_that_are_not_the_sheets_are_refused_naming_the_line() {
    let (tmp, run) = run_copy();
    let cfg = run.join("config.toml");
    let good = lattice_bonds(&run);
    let data = tmp.path().join("ok.lmp");
    data_file(&run, &data, 1.0, Some(good.clone()));
    let o = crumple(&[&"energy", &data, &"--config", &cfg]);
    assert!(o.status.success(), "{}", stderr(&o));
    let line_of = |data: &Path, k: usize| {
        let text = std::fs::read_to_string(data).unwrap();
        let b = text.lines().position(|l| l == "Bonds").unwrap();
        b + 3 + k // 1-based: the keyword, a blank line, then bond k (from 0)
    };
    let mut selfb = good.clone();
    selfb[3] = [5, 5];
    let data = tmp.path().join("self.lmp");
    data_file(&run, &data, 1.0, Some(selfb));
    let o = crumple(&[&"energy", &data, &"--config", &cfg]);
    let want = format!("line {}", line_of(&data, 3));
    refused(&o, &["self.lmp", &want, "atom 5 is bonded to itself"], &[]);
    let mut far = good.clone();
    far[7] = [1, BEADS];
    let data = tmp.path().join("far.lmp");
    data_file(&run, &data, 1.0, Some(far));
    let o = crumple(&[&"energy", &data, &"--config", &cfg]);
    let want = format!("line {}", line_of(&data, 7));
    refused(&o, &["far.lmp", &want, "not neighbours"], &[]);
    let mut fewer = good;
    fewer.pop();
    let data = tmp.path().join("fewer.lmp");
    data_file(&run, &data, 1.0, Some(fewer));
    let o = crumple(&[&"energy", &data, &"--config", &cfg]);
    refused(&o, &["fewer.lmp", "bonds, the sheet has"], &[]);
}

#[test]
fn k_bend_1e_300_is_blamed_on_k_bend_without_long_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("soft.toml");
    std::fs::write(&cfg, CONFIG.replace("k_bend = 1000.0", "k_bend = 1e-300")).unwrap();
    let o = crumple(&[&"info", &cfg]);
    let e = refused(
        &o,
        &["soft.toml", "material.k_bend = 1e-300"],
        &["wall.speed"],
    );
    assert!(!has_long_number(&e), "{e}");
}

/// Whether `s` holds a run of more than 12 digits.
fn has_long_number(s: &str) -> bool {
    let mut run = 0;
    for c in s.chars() {
        run = if c.is_ascii_digit() { run + 1 } else { 0 };
        if run > 12 {
            return true;
        }
    }
    false
}

#[test]
fn no_config_error_prints_a_long_number() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_configs");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let text = std::fs::read_to_string(e.path()).unwrap_or_default();
        let err = match crumple::config::Config::from_toml(&text) {
            Err(e) => e,
            Ok(c) => match c.resolve() {
                Err(e) => e.to_string(),
                Ok(_) => continue,
            },
        };
        n += 1;
        assert!(!has_long_number(&err), "{}: {err}", e.path().display());
    }
    assert!(n > 20);
}

/// The value the message gives for the bound after `before` (up to `,` or `]`).
fn bound_after(e: &str, before: &str) -> f64 {
    let s = e.split(before).nth(1).unwrap();
    let end = s.find([',', ']']).unwrap();
    s[..end].trim().parse().unwrap()
}

#[test]
fn the_printed_dt_bounds_are_accepted() {
    let with_dt = |dt: &str| {
        let text = format!(
            "{}[dynamics]\ndt = {dt}\n",
            CONFIG.replace("speed = 0.5", "speed = 0.1")
        );
        crumple::config::Config::from_toml(&text).unwrap().resolve()
    };
    let e = with_dt("0.1").unwrap_err().to_string();
    let hi = bound_after(&e, ", ");
    let lo = bound_after(&e, "must lie in [");
    assert!(
        with_dt(&hi.to_string()).is_ok(),
        "the printed maximum {hi} is refused: {e}"
    );
    assert!(
        with_dt(&lo.to_string()).is_ok(),
        "the printed minimum {lo} is refused: {e}"
    );
}

#[test]
fn a_run_killed_in_its_first_checkpoint_is_told_to_start_again() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let run = tmp.path().join("run");
    let o = Command::new(BIN)
        .args(["run"])
        .arg(&cfg)
        .arg("--out")
        .arg(&run)
        .arg("--quiet")
        .env("CRUMPLE_LOG", "warn")
        .env("CRUMPLE_DEBUG_ABORT_WRITE", ".ckpt:1")
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(crumple::run::list_checkpoints(&run).is_empty());
    let o = crumple(&[&"run", &"--resume", &run, &"--quiet"]);
    refused(
        &o,
        &[
            "no checkpoint: the run stopped before writing its first one",
            "--force",
        ],
        &["continue it", "--resume"],
    );
    let o = crumple(&[&"run", &cfg, &"--out", &run, &"--quiet"]);
    refused(&o, &["cannot be resumed", "--force"], &["continue it with"]);
    // The remedy works.
    let o = crumple(&[&"run", &cfg, &"--out", &run, &"--quiet", &"--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn the_limiter_advice_is_a_new_run_and_resume_refuses_another_dt() {
    let a = crumple::run::LimiterWatch::advice(1234, 0.0019114247754);
    assert!(
        a.contains("run it again with a smaller dynamics.dt (now 0.00191142"),
        "{a}"
    );
    assert!(a.contains("a resume cannot change dt"), "{a}");
    // As it says: a resume with another dt is refused.
    let (_tmp, run) = run_copy();
    let cfg = run.join("config.toml");
    let text = std::fs::read_to_string(&cfg).unwrap();
    let dt_line = text.lines().find(|l| l.starts_with("dt = ")).unwrap();
    let dt: f64 = dt_line[5..].parse().unwrap();
    std::fs::write(&cfg, text.replace(dt_line, &format!("dt = {}", dt / 2.0))).unwrap();
    let o = crumple(&[&"run", &"--resume", &run, &"--quiet"]);
    refused(&o, &["config hash differs"], &[]);
}

#[test]
fn os_errors_are_printed_once() {
    let o = crumple(&[
        &"energy",
        &"/nonexistent/x.state",
        &"--config",
        &"/nonexistent/c.toml",
    ]);
    let e = refused(&o, &["/nonexistent/c.toml"], &[]);
    assert_eq!(e.matches("No such file or directory").count(), 1, "{e}");
    let (_tmp, run) = run_copy();
    let cfg = run.join("config.toml");
    let o = crumple(&[&"energy", &"/nonexistent/x.state", &"--config", &cfg]);
    let e = refused(&o, &["/nonexistent/x.state"], &[]);
    assert_eq!(e.matches("No such file or directory").count(), 1, "{e}");
}

#[test]
fn devices_as_config_or_state_fail_at_once() {
    let (_tmp, run) = run_copy();
    let cfg = run.join("config.toml");
    for dev in ["/dev/zero", "/dev/urandom"] {
        let t0 = std::time::Instant::now();
        let o = crumple(&[&"info", &dev]);
        refused(&o, &[dev, "not a regular file", "a config"], &[]);
        let o = crumple(&[&"energy", &dev, &"--config", &cfg]);
        refused(&o, &[dev, "not a regular file", "a state"], &[]);
        assert!(t0.elapsed().as_secs() < 10);
    }
    let e = crumple::io::read_capped(Path::new("/dev/zero"), 100, "a test").unwrap_err();
    assert!(e.to_string().contains("not a regular file"), "{e}");
    let tmp = tempfile::tempdir().unwrap();
    let big = tmp.path().join("big.toml");
    std::fs::write(&big, vec![b'#'; 2 << 20]).unwrap();
    let o = crumple(&[&"info", &big]);
    refused(&o, &["big.toml", "larger than 1 MiB"], &[]);
}

/// `thermo.csv` of `run` with line `line` (1-based) replaced by `f(old)`.
fn edit_line(path: &Path, line: usize, f: impl Fn(&str) -> String) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines[line - 1] = f(&lines[line - 1]);
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

/// Field `col` of a CSV line set to `v`.
fn with_field(l: &str, col: usize, v: &str) -> String {
    let mut f: Vec<&str> = l.split(',').collect();
    f[col] = v;
    f.join(",")
}

#[test]
fn analyze_refuses_non_finite_thermo_values_naming_file_line_and_column() {
    for v in ["nan", "1e999", "-inf"] {
        let (_tmp, run) = run_copy();
        let thermo = run.join("thermo.csv");
        edit_line(&thermo, 5, |l| with_field(l, 3, v)); // pressure
        let o = crumple(&[&"analyze", &run]);
        refused(
            &o,
            &["thermo.csv:5:", "column pressure", "not a finite number"],
            &[],
        );
    }
}

#[test]
fn resume_drops_torn_lines_after_the_checkpoint_and_refuses_damage_before_it() {
    // A torn row after the last checkpoint (step 1402, the run's end: resume from 1000 by
    // removing the later one): dropped, with a warning, and the resumed run matches.
    let (_tmp, run) = run_copy();
    let last = crumple::run::list_checkpoints(&run).pop().unwrap();
    std::fs::remove_file(&last).unwrap();
    let thermo = run.join("thermo.csv");
    let mut t = std::fs::read_to_string(&thermo).unwrap();
    t.push_str("1500,3.14,4.2");
    std::fs::write(&thermo, &t).unwrap();
    let o = crumple(&[&"run", &"--resume", &run, &"--quiet"]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("not whole") && e.contains("thermo.csv"), "{e}");
    assert_eq!(
        std::fs::read(&thermo).unwrap(),
        std::fs::read(finished().join("thermo.csv")).unwrap()
    );

    // Garbage among the rows before the checkpoint: refused, naming the line.
    let (_tmp, run) = run_copy();
    let thermo = run.join("thermo.csv");
    edit_line(&thermo, 4, |l| l[..l.len() / 2].to_string());
    let o = crumple(&[&"run", &"--resume", &run, &"--quiet"]);
    refused(&o, &["thermo.csv:4:", "the table is damaged"], &[]);

    // A missing row: refused, naming it.
    let (_tmp, run) = run_copy();
    let thermo = run.join("thermo.csv");
    edit_line(&thermo, 4, |_| String::new());
    let t = std::fs::read_to_string(&thermo)
        .unwrap()
        .replace("\n\n", "\n");
    std::fs::write(&thermo, t).unwrap();
    let o = crumple(&[&"run", &"--resume", &run, &"--quiet"]);
    refused(
        &o,
        &[
            "thermo.csv",
            "missing the rows of steps 200",
            "Restore the file",
            "--force",
        ],
        &[],
    );

    // A deleted thermo.csv: refused, with the remedies.
    let (_tmp, run) = run_copy();
    std::fs::remove_file(run.join("thermo.csv")).unwrap();
    let o = crumple(&[&"run", &"--resume", &run, &"--quiet"]);
    refused(
        &o,
        &[
            "thermo.csv: missing",
            "rows of steps 0 to 1402 are lost",
            "--force",
        ],
        &[],
    );
}

#[test]
fn a_gsd_file_with_a_damaged_name_list_is_refused() {
    let (_tmp, run) = run_copy();
    let gsd = run.join("sheet.gsd");
    let mut b = std::fs::read(&gsd).unwrap();
    // The name list holds "configuration/step"; break it three ways.
    let at = b
        .windows(18)
        .position(|w| w == b"configuration/step")
        .unwrap();
    for (k, (patch, what)) in [(0xffu8, "not UTF-8"), (0x07, "control characters")]
        .into_iter()
        .enumerate()
    {
        let mut c = b.clone();
        c[at + 3 + k] = patch;
        std::fs::write(&gsd, &c).unwrap();
        let e = crumple::io::gsd::GsdReader::open(&gsd)
            .unwrap_err()
            .to_string();
        assert!(e.contains("name list") && e.contains(what), "{e}");
        let o = crumple(&[&"run", &"--resume", &run, &"--quiet"]);
        refused(&o, &["sheet.gsd", "name list"], &[]);
    }
    // A repeated name: the next name overwritten with this one.
    let next = at + 19;
    let len = b[next..].iter().position(|&c| c == 0).unwrap();
    if len >= 18 {
        b[next..next + 18].copy_from_slice(b"configuration/step");
        b[next + 18] = 0;
        std::fs::write(&gsd, &b).unwrap();
        let e = crumple::io::gsd::GsdReader::open(&gsd)
            .unwrap_err()
            .to_string();
        assert!(e.contains("repeats"), "{e}");
    }
}
