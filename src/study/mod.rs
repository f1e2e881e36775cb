//! `crumple study`: the product of a study file's axes over a base config, run locally or as a
//! Slurm array, then analysed (docs/study.md).
//!
//! * [`plan`]: the axes, their product, the runs' names.
//! * [`status`]: each run's status file and the aggregate `study.json`.
//! * [`local`]: the local executor (each run a child `crumple study … --task N`).
//! * [`slurm`]: the array, collection and submission scripts.
//! * [`analyses`]: the ridge and density analyses of the finished runs, redone only when their
//!   inputs changed.
//!
//! A study directory holds `study.json`, `runs/NAME/` (each a run directory of `crumple run`),
//! `status/NAME.json`, `logs/NAME.log`, `analysis/` and, with `--slurm`, `slurm/`.

pub mod analyses;
pub mod local;
pub mod plan;
pub mod slurm;
pub mod status;

use crate::config::Config;
use crate::overrides::Set;
use anyhow::{Context, Result};
use plan::{Axis, Point};
use serde::Deserialize;
use status::{RunEntry, RunReport, Status, StudyJson};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The study stopped on SIGTERM or SIGINT (its runs wrote their checkpoints).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Interrupted(pub String);

/// The `[slurm]` table: resources of each array task (and of the collection job).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlurmSettings {
    /// `--cpus-per-task` (default 1); the run's threads.
    #[serde(rename = "cpus-per-task", alias = "cpus_per_task")]
    pub cpus_per_task: Option<usize>,
    /// `--time`, e.g. "02:00:00".
    pub time: Option<String>,
    /// `--mem`, e.g. "4G".
    pub mem: Option<String>,
    pub partition: Option<String>,
    pub account: Option<String>,
    /// Further `#SBATCH` options, each as written after `#SBATCH ` (e.g. "--qos=long").
    #[serde(default)]
    pub extra: Vec<String>,
    /// The crumple command in the scripts (default: the absolute path of this binary).
    pub crumple: Option<String>,
}

/// A study file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    /// A config file (relative to the study file) or an inline table.
    base: toml::Value,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    axes: toml::Table,
    analyses: Option<Vec<String>>,
    #[serde(default)]
    slurm: SlurmSettings,
}

/// One planned run.
#[derive(Debug, Clone)]
pub struct Run {
    pub point: Point,
    /// Its resolved config.
    pub cfg: Config,
}

/// A study: its file, directory, base, axes and runs.
#[derive(Debug, Clone)]
pub struct Study {
    pub file: PathBuf,
    pub dir: PathBuf,
    /// The base config file, or `[base]` for an inline one.
    pub base: String,
    pub sets: Vec<Set>,
    pub axes: Vec<Axis>,
    pub runs: Vec<Run>,
    pub analyses: Vec<String>,
    pub slurm: SlurmSettings,
}

impl Study {
    /// Reads the study file `file` for the study directory `dir`, and plans its runs (each
    /// config resolved, so that a bad value is found before anything runs).
    pub fn load(file: &Path, dir: &Path) -> Result<Study> {
        let text = std::fs::read_to_string(file)
            .with_context(|| format!("cannot read {}", file.display()))?;
        let f: StudyFile =
            toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
        let (base, base_text) = match &f.base {
            toml::Value::String(p) => {
                let path = file.parent().unwrap_or(Path::new(".")).join(p);
                let t = std::fs::read_to_string(&path).with_context(|| {
                    format!(
                        "{}: base = {p:?}: cannot read {} (the path is relative to the study file)",
                        file.display(),
                        path.display()
                    )
                })?;
                (path.display().to_string(), t)
            }
            toml::Value::Table(t) => ("[base]".to_string(), toml::to_string(t)?),
            other => anyhow::bail!(
                "{}: base = {other}: give a config file (a path relative to the study file) or a [base] table",
                file.display()
            ),
        };
        let mut leaves = Vec::new();
        crate::overrides::flatten("", &f.set, &mut leaves);
        let sets: Vec<Set> = leaves
            .into_iter()
            .map(|(key, value)| Set { key, value })
            .collect();
        let axes =
            plan::axes_of(&f.axes).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
        let analyses = f
            .analyses
            .unwrap_or_else(|| analyses::NAMES.iter().map(|s| s.to_string()).collect());
        for a in &analyses {
            anyhow::ensure!(
                analyses::NAMES.contains(&a.as_str()),
                "{}: analyses = {a:?}: each must be one of {}",
                file.display(),
                analyses::NAMES.map(|n| format!("{n:?}")).join(", ")
            );
        }
        let mut runs = Vec::new();
        for point in plan::product(&axes) {
            let all: Vec<Set> = sets.iter().chain(&point.values).cloned().collect();
            let cfg = crate::overrides::config_with(&base_text, &all)
                .map_err(|e| anyhow::anyhow!("{}: run {}: {e}", file.display(), point.name))?
                .resolve()
                .map_err(|e| {
                    anyhow::anyhow!("{}: run {}: config error: {e}", file.display(), point.name)
                })?;
            if let Some(other) = runs.iter().find(|r: &&Run| r.point.name == point.name) {
                anyhow::bail!(
                    "{}: runs {} and {} have the same directory name {:?}",
                    file.display(),
                    other.point.index,
                    point.index,
                    point.name
                );
            }
            runs.push(Run { point, cfg });
        }
        Ok(Study {
            file: file.to_owned(),
            dir: dir.to_owned(),
            base,
            sets,
            axes,
            runs,
            analyses,
            slurm: f.slurm,
        })
    }

    /// The run directory of a run.
    pub fn run_dir(&self, r: &Run) -> PathBuf {
        self.dir.join(status::run_paths(&r.point.name).0)
    }

    pub fn status_file(&self, r: &Run) -> PathBuf {
        self.dir.join(status::run_paths(&r.point.name).1)
    }

    pub fn log_file(&self, r: &Run) -> PathBuf {
        self.dir.join(status::run_paths(&r.point.name).2)
    }

    /// `study.json` of the plan, every run's status observed from its directory and status
    /// file; the analyses of an earlier study.json kept.
    pub fn json(&self) -> StudyJson {
        let earlier = StudyJson::read(&self.dir).ok();
        let runs = self
            .runs
            .iter()
            .map(|r| {
                let (dir, status_file, log) = status::run_paths(&r.point.name);
                let mut e = RunEntry {
                    index: r.point.index,
                    name: r.point.name.clone(),
                    values: r
                        .point
                        .values
                        .iter()
                        .map(|s| {
                            (
                                s.key.clone(),
                                serde_json::to_value(&s.value).unwrap_or_default(),
                            )
                        })
                        .collect(),
                    config: format!("{dir}/config.toml"),
                    dir,
                    log,
                    status_file,
                    status: Status::Pending,
                    reason: None,
                    step: None,
                    d1: None,
                    p_star: None,
                    seconds: None,
                };
                status::observe(&self.dir, &mut e);
                e
            })
            .collect();
        StudyJson {
            study: self.file.display().to_string(),
            base: self.base.clone(),
            axes: self.axes.iter().map(|a| a.key.clone()).collect(),
            analyses: self.analyses.clone(),
            counts: Default::default(),
            runs,
            analysis: earlier.map(|e| e.analysis).unwrap_or_default(),
        }
    }

    /// Creates the study directory's folders.
    pub fn create_dirs(&self) -> Result<()> {
        for sub in ["runs", "status", "logs"] {
            let p = self.dir.join(sub);
            std::fs::create_dir_all(&p)
                .with_context(|| format!("cannot create {}", p.display()))?;
        }
        Ok(())
    }
}

/// `crumple study … --task N`: runs run N (resuming it, or nothing when it finished), reporting
/// in its status file.
pub fn run_task(
    study: &Study,
    n: usize,
    status_every: Option<std::time::Duration>,
) -> Result<String> {
    use crate::batch::{run_batch, Mode, Outcome};
    let r = study.runs.get(n).ok_or_else(|| {
        anyhow::anyhow!(
            "--task {n}: the study has runs 0 to {} ({} runs)",
            study.runs.len().saturating_sub(1),
            study.runs.len()
        )
    })?;
    // Caught from here on: a signal before the run's loop stops it at its first step.
    crate::batch::Signals::install()?;
    study.create_dirs()?;
    let dir = study.run_dir(r);
    let status_file = study.status_file(r);
    // Each task writes only its own status file; study.json is the study's or the collection's.
    RunReport::new(Status::Running, None).write(&status_file)?;
    let t0 = std::time::Instant::now();
    let mut report = match run_batch(&r.cfg, &dir, Mode::ResumeOrStart, false, status_every) {
        Ok(Outcome::Ran(s)) => {
            let mut rep = RunReport::new(Status::Finished, None);
            rep.step = Some(s.steps);
            rep.d1 = Some(s.d1);
            rep.p_star = Some(s.p_star);
            rep.seconds = Some(s.seconds);
            rep
        }
        Ok(Outcome::AlreadyFinished { step }) => {
            let mut rep = RunReport::read(&status_file)
                .filter(|p| p.step == Some(step))
                .unwrap_or_else(|| RunReport::new(Status::Finished, None));
            rep.status = Status::Finished;
            rep.step = Some(step);
            rep.write(&status_file)?;
            return Ok(format!(
                "run {n} ({}): finished before (step {step}), nothing to do\n",
                r.point.name
            ));
        }
        Err(e) => {
            let interrupted = e.chain().any(|c| {
                matches!(
                    c.downcast_ref::<crate::run::RunError>(),
                    Some(crate::run::RunError::Interrupted { .. })
                )
            });
            let status = if interrupted {
                Status::Pending
            } else {
                Status::Failed
            };
            let mut rep = RunReport::new(status, Some(format!("{e:#}")));
            rep.seconds = Some(t0.elapsed().as_secs_f64());
            rep.write(&status_file)?;
            return Err(e.context(format!("run {n} ({})", r.point.name)));
        }
    };
    report.seconds = Some(t0.elapsed().as_secs_f64());
    report.write(&status_file)?;
    Ok(format!(
        "run {n} ({}): finished at step {}, D1 = {:.4}, P* = {:.4e}, {:.1} s -> {}\n",
        r.point.name,
        report.step.unwrap_or(0),
        report.d1.unwrap_or(f64::NAN),
        report.p_star.unwrap_or(f64::NAN),
        report.seconds.unwrap_or(0.0),
        dir.display()
    ))
}

/// `crumple study --collect DIR`: every run's status from its directory and status file, the
/// analyses of the finished runs (each only when its inputs changed), `study.json`.
pub fn collect(dir: &Path) -> Result<String> {
    let mut json = StudyJson::read(dir)?;
    for e in &mut json.runs {
        status::observe(dir, e);
    }
    finish(dir, &mut json)
}

/// The analyses of `json`'s finished runs, then study.json; returns the summary to print.
pub(crate) fn finish(dir: &Path, json: &mut StudyJson) -> Result<String> {
    let finished: Vec<(String, PathBuf)> = json
        .runs
        .iter()
        .filter(|e| e.status == Status::Finished)
        .map(|e| (e.name.clone(), dir.join(&e.dir)))
        .collect();
    json.write(dir)?;
    json.analysis = analyses::run(dir, &finished, &json.analyses)?;
    json.write(dir)?;
    let mut text = String::new();
    let _ = writeln!(text, "{}", json.counts_line());
    for e in json.runs.iter().filter(|e| e.status != Status::Finished) {
        let _ = writeln!(
            text,
            "  {} {}: {}",
            e.status.name(),
            e.name,
            e.reason.as_deref().unwrap_or("-")
        );
    }
    for a in &json.analysis {
        let _ = writeln!(
            text,
            "analysis {}: {}{}",
            a.name,
            a.status,
            a.reason
                .as_ref()
                .map_or(String::new(), |r| format!(" ({r})"))
        );
    }
    let _ = writeln!(text, "-> {}", dir.join(StudyJson::FILE).display());
    Ok(text)
}
