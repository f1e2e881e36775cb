//! `crumple bench`: the named states' JSON lines (keys and sane values, no timing asserted),
//! a clear error for an unknown state, the CONFIG form, and the scaling figure. None of these
//! generates the (11-minute) crumpled states: the cache is an empty temporary directory.

use std::process::{Command, Output};

fn crumple(cache: &std::path::Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_crumple"));
    c.env("CRUMPLE_BENCH_CACHE", cache)
        .env("CRUMPLE_LOG", "warn");
    c
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "crumple failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn json_lines(text: &str) -> Vec<serde_json::Value> {
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

#[test]
fn named_state_json_has_the_keys_and_sane_values() {
    let dir = tempfile::tempdir().unwrap();
    let out = crumple(dir.path())
        .args(["bench", "--state", "flat-r30", "--steps", "20", "--json"])
        .output()
        .unwrap();
    let rows = json_lines(&ok(&out));
    assert_eq!(rows.len(), 1, "one JSON object per state");
    let j = &rows[0];

    // The bead count is the sheet's, as `crumple info` gives it for the same config.
    let cfg = dir.path().join("r30.toml");
    std::fs::write(
        &cfg,
        crumple::bench::config_for("flat-r30").unwrap().to_toml(),
    )
    .unwrap();
    let info: serde_json::Value = serde_json::from_str(&ok(&crumple(dir.path())
        .args(["info", cfg.to_str().unwrap(), "--json"])
        .output()
        .unwrap()))
    .unwrap();
    assert_eq!(j["beads"], info["beads"]);
    assert_eq!(j["beads"].as_u64(), Some(3463));

    assert_eq!(j["state"], "flat-r30");
    assert_eq!(j["steps"].as_u64(), Some(20));
    assert!(j["threads"].as_u64().unwrap() >= 1);
    let rate = j["bead_steps_per_s"].as_f64().unwrap();
    assert!(rate.is_finite() && rate > 0.0, "rate {rate}");
    let per = j["s_per_bead_step"].as_f64().unwrap();
    assert!((per * rate - 1.0).abs() < 1e-9);
    let rss = j["peak_rss_bytes"].as_u64().expect("peak RSS on Linux");
    assert!(rss > 1 << 20, "peak RSS {rss}");
    assert_eq!(j["rss_method"], "child process");
    let phases = j["phase_seconds"].as_object().unwrap();
    for k in ["neighbor", "bonded", "wca", "wall", "integrate", "output"] {
        let v = phases[k].as_f64().unwrap_or_else(|| panic!("phase {k}"));
        assert!(v >= 0.0 && v.is_finite(), "{k} = {v}");
    }
    // Output is on by default: its cost at the default intervals is measured.
    let o = &j["output"];
    assert_eq!(o["thermo_every"].as_u64(), Some(1000));
    assert_eq!(o["checkpoint_every"].as_u64(), Some(50000));
    assert!(o["checkpoint_seconds"].as_f64().unwrap() > 0.0);
    assert!(o["amortized_s_per_bead_step"].as_f64().unwrap() > 0.0);

    // The table form names the state and the phases.
    let text = ok(&crumple(dir.path())
        .args([
            "bench",
            "--state",
            "flat-r30",
            "--steps",
            "5",
            "--no-output",
        ])
        .output()
        .unwrap());
    for k in [
        "flat-r30",
        "bead-steps/s",
        "neighbour",
        "output",
        "peak RSS",
        "B/bead",
    ] {
        assert!(text.contains(k), "{k} missing from\n{text}");
    }
    // Nothing was cached for a flat state.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1); // r30.toml
}

#[test]
fn unknown_state_is_refused_with_the_allowed_names() {
    let dir = tempfile::tempdir().unwrap();
    let out = crumple(dir.path())
        .args(["bench", "--state", "flat-r31", "--steps", "5"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    for k in [
        "flat-r31",
        "flat-r30",
        "flat-r130",
        "flat-r260",
        "crumpled-d0.1",
        "crumpled-d0.3",
        "size-series",
        "standard",
    ] {
        assert!(err.contains(k), "{k} missing from: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    let out = crumple(dir.path())
        .args(["bench", "--state", "flat-r30", "--steps", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--steps = 0"));
    // --thread-counts is for the named states; with a config it is refused, not ignored.
    let out = crumple(dir.path())
        .args([
            "bench",
            "examples/quick.toml",
            "--thread-counts",
            "1,2",
            "--steps",
            "5",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--thread-counts") && err.contains("--threads"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn config_form_and_scaling_figure() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("small.toml");
    std::fs::write(
        &cfg,
        "[sheet]\nr0 = 8.0\n[material]\nk_bend = 1000.0\n[stop]\nd1 = 0.2\n",
    )
    .unwrap();
    let rows = json_lines(&ok(&crumple(dir.path())
        .args(["--threads", "1", "bench", cfg.to_str().unwrap()])
        .args(["--steps", "10", "--json", "--no-output"])
        .output()
        .unwrap()));
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0]["beads"].as_u64(), Some(295));
    assert_eq!(rows[0]["threads"].as_u64(), Some(1));
    assert!(rows[0]["output"].is_null());

    let png = dir.path().join("fig").join("scaling.png");
    let rows = json_lines(&ok(&crumple(dir.path())
        .args(["bench", "--state", "flat-r30", "--steps", "5", "--json"])
        .args(["--thread-counts", "1,2", "--plot", png.to_str().unwrap()])
        .output()
        .unwrap()));
    assert_eq!(
        rows.iter()
            .map(|r| r["threads"].as_u64().unwrap())
            .collect::<Vec<_>>(),
        [1, 2]
    );
    for ext in ["png", "svg", "csv"] {
        let p = png.with_extension(ext);
        assert!(
            std::fs::metadata(&p).is_ok_and(|m| m.len() > 100),
            "{}",
            p.display()
        );
    }
}
