//! The local executor: every run that is not finished as a child process `crumple --threads T
//! study STUDY --out DIR --task N` (its output in DIR/logs/NAME.log), as many at once as the
//! cores allow, each with its share of the threads; then the analyses.
//!
//! Children run in their own process groups, so that a Ctrl-C at the terminal reaches only the
//! study, which passes it on once to each child: each writes its checkpoint and stops, and the
//! study stops after them. Rerunning the study then resumes them.

use super::status::Status;
use super::{Interrupted, Study};
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// How the study runs.
#[derive(Debug, Clone)]
pub struct Options {
    /// The crumple binary.
    pub exe: PathBuf,
    /// Runs at once (default: the cores, at most the runs to do).
    pub jobs: Option<usize>,
    /// All threads to share out (default: the cores).
    pub threads: Option<usize>,
    pub status_every: Option<Duration>,
}

/// Runs the study; returns what it prints.
pub fn run_all(study: &Study, opts: &Options) -> Result<String> {
    study.create_dirs()?;
    let t0 = Instant::now();
    let mut json = study.json();
    let todo: Vec<usize> = json
        .runs
        .iter()
        .filter(|e| matches!(e.status, Status::Pending | Status::Failed))
        .map(|e| e.index)
        .collect();
    let done_before = json
        .runs
        .iter()
        .filter(|e| e.status == Status::Finished)
        .count();
    let cores = opts
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    anyhow::ensure!(opts.jobs != Some(0), "--jobs = 0: must be ≥ 1");
    let jobs = opts.jobs.unwrap_or(cores).clamp(1, todo.len().max(1));
    let threads = (cores / jobs).max(1);
    if !todo.is_empty() {
        tracing::info!(
            "{} runs to do ({} finished before), {jobs} at a time with {threads} thread(s) each",
            todo.len(),
            done_before
        );
    }
    json.write(&study.dir)?;
    let signals = crate::batch::Signals::install()?;
    let mut queue = todo.into_iter();
    let mut children: Vec<(usize, Child)> = Vec::new();
    let mut forwarded = false;
    loop {
        let sig = signals.received();
        if let (Some(s), false) = (sig, forwarded) {
            for (_, c) in &children {
                // SAFETY: kill(2) on the pid of a child not yet reaped.
                unsafe {
                    libc::kill(c.id() as libc::pid_t, s);
                }
            }
            forwarded = true;
        }
        while sig.is_none() && children.len() < jobs {
            let Some(i) = queue.next() else { break };
            let r = &study.runs[i];
            match spawn(study, i, threads, opts) {
                Ok(c) => {
                    tracing::info!("run {i} ({}) started", r.point.name);
                    json.runs[i].status = Status::Running;
                    json.runs[i].reason = None;
                    children.push((i, c));
                }
                Err(e) => {
                    json.runs[i].status = Status::Failed;
                    json.runs[i].reason = Some(format!("{e:#}"));
                }
            }
            json.write(&study.dir)?;
        }
        if children.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
        let mut k = 0;
        while k < children.len() {
            let (i, c) = &mut children[k];
            let Some(exit) = c.try_wait().context("cannot wait for a run")? else {
                k += 1;
                continue;
            };
            let i = *i;
            children.remove(k);
            let e = &mut json.runs[i];
            super::status::observe(&study.dir, e);
            if !exit.success() && e.status != Status::Failed && e.status != Status::Finished {
                // Interrupted runs report themselves pending; a child that died without a
                // report (a crash) is failed here.
                if sig.is_none() {
                    e.status = Status::Failed;
                    e.reason = Some(format!(
                        "{exit} ({}); see {}",
                        e.reason.as_deref().unwrap_or("no report"),
                        e.log
                    ));
                }
            }
            tracing::info!(
                "run {i} ({}) {}{}",
                e.name,
                e.status.name(),
                e.reason
                    .as_ref()
                    .map_or(String::new(), |r| format!(": {r}"))
            );
            json.write(&study.dir)?;
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    if let Some(s) = signals.received() {
        json.write(&study.dir)?;
        return Err(Interrupted(format!(
            "the study was interrupted by {} after {secs:.1} s: {}; run the same command again to resume",
            crate::batch::signal_name(s),
            json.counts_line()
        ))
        .into());
    }
    let mut text = format!("runs done in {secs:.1} s ({done_before} finished before)\n");
    text.push_str(&super::finish(&study.dir, &mut json)?);
    let failed = json
        .runs
        .iter()
        .filter(|e| e.status == Status::Failed)
        .count();
    anyhow::ensure!(
        failed == 0,
        "{text}{failed} run(s) failed (the reasons are in {}; run the study again to retry them)",
        study.dir.join(super::status::StudyJson::FILE).display()
    );
    Ok(text)
}

/// Starts run `i` as a child `crumple study … --task i`, its output appended to its log.
fn spawn(study: &Study, i: usize, threads: usize, opts: &Options) -> Result<Child> {
    use std::os::unix::process::CommandExt;
    let r = &study.runs[i];
    let log_path = study.log_file(r);
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .with_context(|| format!("cannot open {}", log_path.display()))?;
    let mut cmd = Command::new(&opts.exe);
    cmd.arg("--threads")
        .arg(threads.to_string())
        .arg("study")
        .arg(&study.file)
        .arg("--out")
        .arg(&study.dir)
        .arg("--task")
        .arg(i.to_string());
    if let Some(e) = opts.status_every {
        cmd.arg("--status-every").arg(e.as_secs_f64().to_string());
    }
    cmd.stdin(Stdio::null())
        .stdout(log.try_clone()?)
        .stderr(log)
        .process_group(0);
    cmd.spawn()
        .with_context(|| format!("cannot start {}", opts.exe.display()))
}
