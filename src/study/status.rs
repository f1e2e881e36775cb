//! Where a study's runs stand: each run's status file (`DIR/status/NAME.json`, written only by
//! the process running it), the run directory itself, and the aggregate `DIR/study.json`
//! (written only by the study or the collection, atomically).

use crate::batch::{progress, RunProgress};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A run's status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Pending,
    Running,
    Finished,
    Failed,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Pending => "pending",
            Status::Running => "running",
            Status::Finished => "finished",
            Status::Failed => "failed",
        }
    }
}

/// What the process running a run reports (`DIR/status/NAME.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    pub status: Status,
    /// Why it failed, or why it is pending again (interrupted).
    pub reason: Option<String>,
    pub pid: u32,
    pub host: String,
    /// Seconds since the Unix epoch of this report.
    pub time: u64,
    /// The step reached, D1 and P* there, wall-clock seconds of the last stretch (when it ran).
    pub step: Option<u64>,
    pub d1: Option<f64>,
    pub p_star: Option<f64>,
    pub seconds: Option<f64>,
}

impl RunReport {
    pub fn new(status: Status, reason: Option<String>) -> Self {
        let me = crate::run_dir::Owner::me();
        RunReport {
            status,
            reason,
            pid: me.pid,
            host: me.host,
            time: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
            step: None,
            d1: None,
            p_star: None,
            seconds: None,
        }
    }

    pub fn write(&self, path: &Path) -> Result<()> {
        if let Some(p) = path.parent() {
            std::fs::create_dir_all(p).with_context(|| format!("cannot create {}", p.display()))?;
        }
        let text = serde_json::to_string_pretty(self)? + "\n";
        crate::io::write_atomic(path, text.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))
    }

    pub fn read(path: &Path) -> Option<Self> {
        serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
    }
}

/// One run in `study.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunEntry {
    pub index: usize,
    pub name: String,
    /// The axis values of this run, by key.
    pub values: serde_json::Map<String, serde_json::Value>,
    /// Paths relative to the study directory: the run directory, its resolved config, the log
    /// of the process that ran it (a local study's; a Slurm task logs to slurm/logs/), the
    /// status file.
    pub dir: String,
    pub config: String,
    pub log: String,
    pub status_file: String,
    pub status: Status,
    pub reason: Option<String>,
    pub step: Option<u64>,
    pub d1: Option<f64>,
    pub p_star: Option<f64>,
    pub seconds: Option<f64>,
}

/// One analysis in `study.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisEntry {
    /// `analyze`, `ridges NAME` (one run's ridges) or `ridges pooled`.
    pub name: String,
    /// `done` (this time), `up to date` (inputs unchanged since it was done), `failed`,
    /// `skipped`.
    pub status: String,
    pub reason: Option<String>,
    /// Where its results are, relative to the study directory.
    pub outputs: Vec<String>,
}

/// `DIR/study.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyJson {
    /// The study file (as given) and its base config.
    pub study: String,
    pub base: String,
    pub axes: Vec<String>,
    pub analyses: Vec<String>,
    pub counts: BTreeMap<String, usize>,
    pub runs: Vec<RunEntry>,
    pub analysis: Vec<AnalysisEntry>,
}

impl StudyJson {
    pub const FILE: &'static str = "study.json";

    pub fn read(dir: &Path) -> Result<Self> {
        let p = dir.join(Self::FILE);
        let text = std::fs::read_to_string(&p).with_context(|| {
            format!(
                "cannot read {} (is {} a study directory, written by `crumple study`?)",
                p.display(),
                dir.display()
            )
        })?;
        serde_json::from_str(&text).with_context(|| format!("{}", p.display()))
    }

    /// Writes it (atomically), with the counts brought up to date.
    pub fn write(&mut self, dir: &Path) -> Result<()> {
        self.counts.clear();
        for s in [
            Status::Pending,
            Status::Running,
            Status::Finished,
            Status::Failed,
        ] {
            let n = self.runs.iter().filter(|r| r.status == s).count();
            self.counts.insert(s.name().into(), n);
        }
        let p = dir.join(Self::FILE);
        let text = serde_json::to_string_pretty(self)? + "\n";
        crate::io::write_atomic(&p, text.as_bytes())
            .with_context(|| format!("cannot write {}", p.display()))
    }

    /// The counts as text: `4 runs: 3 finished, 1 failed`.
    pub fn counts_line(&self) -> String {
        let parts: Vec<String> = self
            .counts
            .iter()
            .filter(|(_, n)| **n > 0)
            .map(|(k, n)| format!("{n} {k}"))
            .collect();
        format!("{} runs: {}", self.runs.len(), parts.join(", "))
    }
}

/// The run directory, status file and log of run `name` in study `dir`, relative to it.
pub fn run_paths(name: &str) -> (String, String, String) {
    (
        format!("runs/{name}"),
        format!("status/{name}.json"),
        format!("logs/{name}.log"),
    )
}

/// Whether the lock of `dir` is held by a live process.
fn locked(dir: &Path) -> bool {
    crate::run_dir::lock_owner(dir).is_some_and(|o| o.alive())
}

/// Brings `e` up to date from its run directory and status file in the study directory
/// `study`. The run directory decides whether it finished; the status file (with the lock)
/// whether it runs, failed, or was interrupted.
pub fn observe(study: &Path, e: &mut RunEntry) {
    let dir: PathBuf = study.join(&e.dir);
    let report = RunReport::read(&study.join(&e.status_file));
    let cfg = crate::config::read_resolved(&dir.join("config.toml")).ok();
    let prog = cfg.as_ref().map(|c| progress(&dir, c));
    if let Some(r) = &report {
        e.step = r.step.or(e.step);
        e.d1 = r.d1.or(e.d1);
        e.p_star = r.p_star.or(e.p_star);
        e.seconds = r.seconds.or(e.seconds);
    }
    let (status, reason) = match (&prog, &report) {
        (Some(RunProgress::Finished { step }), _) => {
            e.step = Some(*step);
            (Status::Finished, None)
        }
        _ if locked(&dir) => (Status::Running, None),
        (_, Some(r)) if r.status == Status::Running => (
            Status::Pending,
            Some(format!(
                "its process ({} on {}) ended without a report (killed?){}",
                r.pid,
                r.host,
                match &prog {
                    Some(RunProgress::Unfinished { step }) =>
                        format!("; it resumes from its checkpoint at step {step}"),
                    _ => String::new(),
                }
            )),
        ),
        (_, Some(r)) if r.status == Status::Failed => (Status::Failed, r.reason.clone()),
        (_, Some(r)) if r.status == Status::Pending => (Status::Pending, r.reason.clone()),
        (Some(RunProgress::Unfinished { step }), _) => (
            Status::Pending,
            Some(format!("unfinished, checkpoint at step {step}")),
        ),
        _ => (Status::Pending, None),
    };
    e.status = status;
    e.reason = reason;
}
