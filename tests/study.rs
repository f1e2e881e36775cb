//! `crumple study`: a tiny study (2 × 2 runs of a 295-bead sheet) run end to end with its
//! analyses; run again, a no-op; interrupted by SIGTERM and finished by `--task` and
//! `--collect`, with outputs equal to the uninterrupted study's byte for byte; `--slurm` scripts.

mod common;

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

/// The base: R0 = 8 (295 beads) to D1 = 0.2.
const BASE: &str = r#"
[base.sheet]
r0 = 8.0
[base.material]
k_bend = 1000.0
[base.stop]
d1 = 0.2
[base.output]
thermo_every = 250
snapshot_every = 4000
snapshot_d1 = [0.05, 0.1, 0.15, 0.2]
checkpoint_every = 2000
checkpoint_keep = 2
"#;

const AXES: &str = r#"
[axes]
"material.k_bend" = [1000.0, 100.0]
"dynamics.seed" = [1, 2]
[slurm]
cpus-per-task = 2
time = "00:10:00"
mem = "500M"
partition = "short"
"#;

/// A study file: `top` (top-level keys), the base, `axes` (tables).
fn study_text(top: &str, axes: &str) -> String {
    format!("{top}\n{BASE}{axes}")
}

fn write_study(dir: &Path) -> std::path::PathBuf {
    let file = dir.join("study.toml");
    std::fs::write(
        &file,
        study_text("analyses = [\"analyze\", \"ridges\"]", AXES),
    )
    .unwrap();
    file
}

const NAMES: [&str; 4] = [
    "k_bend=1000,seed=1",
    "k_bend=1000,seed=2",
    "k_bend=100,seed=1",
    "k_bend=100,seed=2",
];

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_crumple"));
    c.env("CRUMPLE_LOG", "warn");
    c
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn study(file: &Path, out: &Path, extra: &[&str]) -> Output {
    bin()
        .args(["--threads", "2", "study"])
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

fn json(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("study.json")).unwrap()).unwrap()
}

fn statuses(j: &Value) -> Vec<String> {
    j["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["status"].as_str().unwrap().to_string())
        .collect()
}

/// Every run finished, every analysis done or up to date, the pooled and fitted tables there.
fn assert_complete(dir: &Path) {
    let j = json(dir);
    assert_eq!(statuses(&j), vec!["finished"; 4], "{j:#}");
    let runs = j["runs"].as_array().unwrap();
    let names: Vec<&str> = runs.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, NAMES);
    assert_eq!(runs[2]["values"]["material.k_bend"], 100.0);
    assert_eq!(runs[2]["values"]["dynamics.seed"], 1);
    assert_eq!(runs[2]["dir"], "runs/k_bend=100,seed=1");
    let analyses = j["analysis"].as_array().unwrap();
    assert_eq!(analyses.len(), 6, "{j:#}");
    for a in analyses {
        let s = a["status"].as_str().unwrap();
        assert!(s == "done" || s == "up to date", "{a:#}");
    }
    let pooled = std::fs::read_to_string(dir.join("analysis/ridges/pooled.csv")).unwrap();
    // Two conditions (k_B), each pooled over its two seeds.
    assert!(
        pooled.contains("k_B = 1000") && pooled.contains("k_B = 100,"),
        "{pooled}"
    );
    for f in ["analysis/fits.csv", "analysis/d1_vs_pstar.png"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    for n in NAMES {
        let run = dir.join("runs").join(n);
        for f in [
            "config.toml",
            "analysis/ridges/series.csv",
            "analysis/density.csv",
        ] {
            assert!(run.join(f).exists(), "{n}/{f}");
        }
    }
}

#[test]
fn a_tiny_study_runs_is_skipped_when_done_and_resumes_when_interrupted() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write_study(tmp.path());

    // End to end.
    let whole = tmp.path().join("whole");
    let t0 = std::time::Instant::now();
    let o = study(&file, &whole, &["--jobs", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    eprintln!("tiny study: {:.1} s", t0.elapsed().as_secs_f64());
    assert_complete(&whole);
    let cfg =
        crumple::config::read_resolved(&whole.join("runs/k_bend=100,seed=2/config.toml")).unwrap();
    assert_eq!((cfg.material.k_bend, cfg.dynamics.seed), (100.0, Some(2)));

    // Again: nothing to run, nothing to analyse.
    let stamps = std::fs::read(whole.join("analysis/stamps.json")).unwrap();
    let fits = std::fs::metadata(whole.join("analysis/fits.csv"))
        .unwrap()
        .modified()
        .unwrap();
    let o = study(&file, &whole, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("(4 finished before)"), "{t}");
    assert_eq!(t.matches(": up to date").count(), 6, "{t}");
    assert_eq!(
        std::fs::read(whole.join("analysis/stamps.json")).unwrap(),
        stamps
    );
    let fits_again = std::fs::metadata(whole.join("analysis/fits.csv"));
    assert_eq!(fits_again.unwrap().modified().unwrap(), fits);

    // Interrupted: SIGTERM to the study once its first runs are under way (their status lines
    // in their logs); it passes the signal on and each run writes its checkpoint.
    let cut = tmp.path().join("cut");
    let mut child = bin()
        .args(["--threads", "2", "study"])
        .arg(&file)
        .arg("--out")
        .arg(&cut)
        .args(["--jobs", "2", "--status-every", "0.05"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let log = cut.join(format!("logs/{}.log", NAMES[0]));
    let started = common::wait_until(Duration::from_secs(120), || {
        std::fs::read_to_string(&log).is_ok_and(|t| t.contains("status: step"))
    });
    assert!(started, "no status line in {}", log.display());
    common::sigterm(child.id());
    let code = child.wait().unwrap().code();
    assert_eq!(code, Some(143), "the study stops with 128 + SIGTERM");
    let j = json(&cut);
    let s = statuses(&j);
    assert!(s.iter().any(|s| s == "pending"), "{j:#}");
    let interrupted = &j["runs"][0];
    assert_eq!(interrupted["status"], "pending", "{j:#}");
    let reason = interrupted["reason"].as_str().unwrap();
    assert!(reason.contains("interrupted by SIGTERM"), "{reason}");
    assert!(!crumple::run::list_checkpoints(&cut.join("runs").join(NAMES[0])).is_empty());

    // Finished as an array would: one --task per run (resuming the interrupted ones), then
    // --collect. The outputs equal the uninterrupted study's.
    for k in 0..4 {
        let o = study(&file, &cut, &["--task", &k.to_string()]);
        assert!(o.status.success(), "task {k}: {}", text(&o));
    }
    let o = bin()
        .args(["study", "--collect"])
        .arg(&cut)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_complete(&cut);
    for n in NAMES {
        common::assert_same_outputs(&whole.join("runs").join(n), &cut.join("runs").join(n));
    }
    assert_eq!(
        std::fs::read(whole.join("analysis/ridges/pooled.csv")).unwrap(),
        std::fs::read(cut.join("analysis/ridges/pooled.csv")).unwrap()
    );
    let o = study(&file, &cut, &["--task", "4"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("runs 0 to 3"), "{}", text(&o));
}

#[test]
fn slurm_scripts_have_the_array_range_and_the_resources() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write_study(tmp.path());
    let out = tmp.path().join("s");
    let o = study(&file, &out, &["--slurm"]);
    assert!(o.status.success(), "{}", text(&o));
    let array = std::fs::read_to_string(out.join("slurm/array.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-3",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --time=00:10:00",
        "#SBATCH --mem=500M",
        "#SBATCH --partition=short",
        "--task \"$SLURM_ARRAY_TASK_ID\"",
        "--threads \"${SLURM_CPUS_PER_TASK:-1}\" study",
    ] {
        assert!(array.contains(line), "{line:?} not in\n{array}");
    }
    let collect = std::fs::read_to_string(out.join("slurm/collect.sbatch")).unwrap();
    assert!(collect.contains("study --collect"), "{collect}");
    assert!(!collect.contains("--array"), "{collect}");
    let submit = std::fs::read_to_string(out.join("slurm/submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterany:"), "{submit}");
    assert!(submit.contains("array.sbatch") && submit.contains("collect.sbatch"));
    // study.json lists the plan, nothing run.
    let j = json(&out);
    assert_eq!(statuses(&j), vec!["pending"; 4]);
    assert!(!out.join("runs").join(NAMES[0]).join("thermo.csv").exists());

    // Bad study files name the problem.
    for (top, axes, needle) in [
        (
            "",
            "[axes]\n\"material.k_bend\" = 100.0\n",
            "an axis is an array",
        ),
        ("analyses = [\"report\"]", AXES, "each must be one of"),
        ("", "[axes]\n\"material.k_bnd\" = [1.0]\n", "material.k_bnd"),
        ("", "[axes]\n\"dynamics.seed\" = [1, 1]\n", "there twice"),
        ("", "[axes]\n\"sheet.r0\" = [8.0, -1.0]\n", "sheet.r0 = -1"),
    ] {
        let f = tmp.path().join("bad.toml");
        std::fs::write(&f, study_text(top, axes)).unwrap();
        let o = study(&f, &tmp.path().join("b"), &["--slurm"]);
        assert_eq!(o.status.code(), Some(2), "{axes}: {}", text(&o));
        assert!(text(&o).contains(needle), "{needle}: {}", text(&o));
    }
}

/// The study files in examples/ plan: every run of their axes' product gets an array task.
#[test]
fn example_studies_plan_their_runs() {
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    for (name, runs) in [("study_quick.toml", 4), ("study_paper.toml", 12)] {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("s");
        let o = study(&examples.join(name), &out, &["--slurm"]);
        assert!(o.status.success(), "{name}: {}", text(&o));
        let array = std::fs::read_to_string(out.join("slurm/array.sbatch")).unwrap();
        assert!(
            array.contains(&format!("#SBATCH --array=0-{}", runs - 1)),
            "{name}: {array}"
        );
    }
}
