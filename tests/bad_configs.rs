//! The bad-config corpus: each `tests/bad_configs/*.toml` is a config with one mistake. Its first
//! line, `# expect: <substring>`, gives text that the error must contain. Every file is checked
//! through the library (`Config::from_toml` + `Config::resolve`) and through `crumple info FILE`.
//!
//! A mistake that validation misses, or reports unclearly, is a defect: fix the validation and add
//! the file here with the message it must now give.

use crumple::config::Config;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The corpus may grow but must not silently shrink to nothing.
const MIN_CORPUS: usize = 20;

fn manifest_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// One corpus file and the substring its error must contain.
struct Case {
    path: PathBuf,
    text: String,
    expect: String,
}

impl Case {
    fn name(&self) -> String {
        self.path
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned()
    }
}

/// The substring given by the first line of `text`, `# expect: <substring>`.
fn expectation(path: &Path, text: &str) -> String {
    let first = text.lines().next().unwrap_or("");
    let expect = first
        .strip_prefix("# expect:")
        .map(str::trim)
        .unwrap_or_else(|| {
            panic!(
                "{}: the first line must be `# expect: <substring>`, not {first:?}",
                path.display()
            )
        });
    assert!(
        !expect.is_empty(),
        "{}: empty `# expect:` line",
        path.display()
    );
    expect.to_string()
}

/// Every `*.toml` directly in `tests/bad_configs/` (not in its subfolders), sorted by name.
fn corpus() -> Vec<Case> {
    let dir = manifest_path("tests/bad_configs");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|path| {
            let text = std::fs::read_to_string(&path).unwrap();
            let expect = expectation(&path, &text);
            Case { path, text, expect }
        })
        .collect()
}

/// Runs `check` on every case and fails once, listing every case that failed.
fn check_all(check: impl Fn(&Case) -> Result<(), String>) {
    let cases = corpus();
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|c| check(c).err().map(|e| format!("{}: {e}", c.name())))
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} bad configs failed:\n\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n\n")
    );
}

fn crumple(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_crumple"))
        .args(args)
        .env_remove("CRUMPLE_LOG")
        .output()
        .expect("the crumple binary runs")
}

#[test]
fn corpus_is_not_empty() {
    let n = corpus().len();
    assert!(
        n >= MIN_CORPUS,
        "only {n} bad configs in tests/bad_configs (at least {MIN_CORPUS} expected)"
    );
}

#[test]
fn library_rejects_every_bad_config() {
    check_all(|c| {
        let err = match Config::from_toml(&c.text) {
            Err(e) => e,
            Ok(cfg) => match cfg.resolve() {
                Err(e) => e.to_string(),
                Ok(_) => return Err("accepted".into()),
            },
        };
        if err.contains(&c.expect) {
            Ok(())
        } else {
            Err(format!("error does not contain {:?}:\n{err}", c.expect))
        }
    });
}

#[test]
fn cli_info_rejects_every_bad_config() {
    check_all(|c| {
        let out = crumple(&["info".as_ref(), c.path.as_os_str()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        let lower = stderr.to_lowercase();
        let problems: Vec<String> = [
            (
                out.status.code() != Some(2),
                format!("{} (expected exit code 2)", out.status),
            ),
            (
                !stderr.starts_with("error:"),
                "stderr does not start with `error:`".into(),
            ),
            (
                !stderr.contains(&c.expect),
                format!("stderr does not contain {:?}", c.expect),
            ),
            (lower.contains("panicked"), "stderr reports a panic".into()),
            (
                lower.contains("backtrace"),
                "stderr mentions a backtrace".into(),
            ),
        ]
        .into_iter()
        .filter_map(|(bad, why)| bad.then_some(why))
        .collect();
        if problems.is_empty() {
            Ok(())
        } else {
            Err(format!("{}\nstderr:\n{stderr}", problems.join("; ")))
        }
    });
}

#[test]
fn valid_config_passes_info_json() {
    let path = manifest_path("examples/quick.toml");
    let out = crumple(&["info".as_ref(), path.as_os_str(), "--json".as_ref()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "crumple info --json {}: {}\n{stderr}",
        path.display(),
        out.status
    );
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    for key in ["beads", "bonds", "triangles", "hinges", "dt_max"] {
        let v = info.get(key).and_then(|v| v.as_f64());
        assert!(
            v.is_some_and(|v| v > 0.0),
            "`{key}` missing or not a positive number in:\n{info:#}"
        );
    }
}
