//! `crumple study … --slurm`: the scripts of a Slurm run of the study, written, not submitted.
//!
//! * `slurm/array.sbatch`: an array of one task per run (`--array=0-(n-1)`), each running
//!   `crumple study STUDY --out DIR --task $SLURM_ARRAY_TASK_ID` (one run, resumed when it has a
//!   checkpoint, nothing when it finished: a task can simply be resubmitted);
//! * `slurm/collect.sbatch`: `crumple study --collect DIR` (statuses, analyses, study.json);
//! * `slurm/submit.sh`: submits the array, then the collection with
//!   `--dependency=afterany:ARRAY` (it runs however the tasks ended).
//!
//! Paths in the scripts are absolute (the jobs may start in another directory or on another
//! node of a shared file system). Task logs go to `slurm/logs/`.

use super::Study;
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// `path` made absolute (against the current directory), without resolving links.
fn absolute(path: &Path) -> Result<PathBuf> {
    std::path::absolute(path).with_context(|| format!("cannot make {} absolute", path.display()))
}

/// A word quoted for the shell.
fn sh(s: &str) -> String {
    if !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"/._-+=:,@%".contains(&b))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// The `#SBATCH` lines shared by both jobs.
fn resources(study: &Study, out: &mut String) {
    let s = &study.slurm;
    let _ = writeln!(
        out,
        "#SBATCH --cpus-per-task={}",
        s.cpus_per_task.unwrap_or(1)
    );
    for (k, v) in [
        ("time", &s.time),
        ("mem", &s.mem),
        ("partition", &s.partition),
        ("account", &s.account),
    ] {
        if let Some(v) = v {
            let _ = writeln!(out, "#SBATCH --{k}={v}");
        }
    }
    for e in &s.extra {
        let _ = writeln!(out, "#SBATCH {e}");
    }
}

/// Writes the scripts and study.json; returns what to print.
pub fn write(study: &Study, exe: &Path) -> Result<String> {
    anyhow::ensure!(!study.runs.is_empty(), "the study has no runs");
    study.create_dirs()?;
    let dir = absolute(&study.dir)?;
    let file = absolute(&study.file)?;
    let slurm = dir.join("slurm");
    let logs = slurm.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let crumple = match &study.slurm.crumple {
        Some(c) => c.clone(),
        None => sh(&absolute(exe)?.display().to_string()),
    };
    let n = study.runs.len();
    let (d, f, l) = (
        sh(&dir.display().to_string()),
        sh(&file.display().to_string()),
        logs.display().to_string(),
    );

    let mut array = String::from("#!/bin/bash\n");
    let _ = writeln!(array, "# One task per run of the study {f} ({n} runs).");
    let _ = writeln!(array, "#SBATCH --job-name=crumple-study");
    let _ = writeln!(array, "#SBATCH --array=0-{}", n - 1);
    resources(study, &mut array);
    let _ = writeln!(
        array,
        "#SBATCH --output={}",
        sh(&format!("{l}/task_%a.log"))
    );
    let _ = writeln!(array, "#SBATCH --open-mode=append");
    array.push_str(
        "# At its time limit Slurm sends SIGTERM: the run writes a checkpoint and stops, and the\n\
         # same task resubmitted resumes from it.\n\
         set -euo pipefail\n",
    );
    let _ = writeln!(
        array,
        "exec {crumple} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" study {f} --out {d} --task \"$SLURM_ARRAY_TASK_ID\""
    );

    let mut collect = String::from("#!/bin/bash\n");
    let _ = writeln!(
        collect,
        "# The statuses and analyses of the study in {d}, after its array."
    );
    let _ = writeln!(collect, "#SBATCH --job-name=crumple-collect");
    resources(study, &mut collect);
    let _ = writeln!(
        collect,
        "#SBATCH --output={}",
        sh(&format!("{l}/collect.log"))
    );
    collect.push_str("set -euo pipefail\n");
    let _ = writeln!(
        collect,
        "exec {crumple} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" study --collect {d}"
    );

    let mut submit = String::from("#!/bin/bash\n");
    let _ = writeln!(
        submit,
        "# Submits the array of {n} runs, then the collection once every task has ended."
    );
    submit.push_str("set -euo pipefail\n");
    let _ = writeln!(submit, "here={}", sh(&slurm.display().to_string()));
    submit.push_str(
        "array=$(sbatch --parsable \"$here/array.sbatch\")\n\
         array=${array%%;*}\n\
         collect=$(sbatch --parsable --dependency=afterany:\"$array\" \"$here/collect.sbatch\")\n\
         collect=${collect%%;*}\n",
    );
    let _ = writeln!(
        submit,
        "echo \"array job $array ({n} tasks), collection job $collect; then see {}/study.json\"",
        dir.display()
    );
    submit.push_str("echo \"$array $collect\" > \"$here/jobs\"\n");

    for (name, body) in [
        ("array.sbatch", &array),
        ("collect.sbatch", &collect),
        ("submit.sh", &submit),
    ] {
        let p = slurm.join(name);
        crate::io::write_atomic(&p, body.as_bytes())
            .with_context(|| format!("cannot write {}", p.display()))?;
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755))
            .with_context(|| format!("cannot make {} executable", p.display()))?;
    }
    study.json().write(&study.dir)?;
    Ok(format!(
        "{n} runs; Slurm scripts -> {}/array.sbatch, collect.sbatch, submit.sh (submit with {}/submit.sh)\n",
        slurm.display(),
        slurm.display()
    ))
}
