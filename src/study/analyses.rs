//! A study's analyses, through the library functions of `crumple ridges` and `crumple analyze`:
//! each finished run's ridge network (RUN/analysis/ridges/), the ridge series pooled by
//! condition (DIR/analysis/ridges/pooled.csv), and the density analysis of all finished runs
//! together (DIR/analysis/: fits.csv, whole_range.csv, work_fit.csv, the overlay figures; each
//! run's density.csv in RUN/analysis/).
//!
//! Each is redone only when its inputs changed: a stamp (SHA-256 of the inputs' names, sizes and
//! modification times, and of the config) is kept per analysis in DIR/analysis/stamps.json and
//! compared before it is done again.

use super::status::AnalysisEntry;
use crate::analysis::report::{analyze, AnalyzeOptions};
use crate::analysis::ridges::report::{pool_runs, ridges, RidgesRequest};
use crate::analysis::ridges::RidgeOptions;
use anyhow::{Context, Result};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The analyses a study file may ask for.
pub const NAMES: [&str; 2] = ["analyze", "ridges"];

/// The stamps file of a study directory.
const STAMPS: &str = "analysis/stamps.json";

/// What identifies a file's content cheaply: its name, size and modification time.
fn file_mark(h: &mut Sha256, path: &Path) {
    h.update(path.to_string_lossy().as_bytes());
    match std::fs::metadata(path) {
        Ok(m) => {
            h.update(m.len().to_le_bytes());
            let t = m
                .modified()
                .ok()
                .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                .map_or(0, |d| d.as_nanos());
            h.update(t.to_le_bytes());
        }
        Err(_) => h.update(b"absent"),
    }
}

/// The stamp of a run's analysis inputs: its config (content), thermo, holds and levels tables,
/// and snapshots.
fn run_inputs(h: &mut Sha256, run: &Path) {
    h.update(std::fs::read(run.join("config.toml")).unwrap_or_default());
    for f in ["thermo.csv", "holds.csv", "levels.csv"] {
        file_mark(h, &run.join(f));
    }
    let mut snaps: Vec<PathBuf> = std::fs::read_dir(run.join("snapshots"))
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "state"))
        .collect();
    snaps.sort();
    for s in &snaps {
        file_mark(h, s);
    }
}

fn hex(h: Sha256) -> String {
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// The study directory's analysis stamps.
struct Stamps {
    path: PathBuf,
    map: BTreeMap<String, String>,
}

impl Stamps {
    fn open(study: &Path) -> Self {
        let path = study.join(STAMPS);
        let map = std::fs::read_to_string(&path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default();
        Stamps { path, map }
    }

    fn fresh(&self, name: &str, stamp: &str, outputs: &[PathBuf]) -> bool {
        self.map.get(name).is_some_and(|s| s == stamp) && outputs.iter().all(|p| p.exists())
    }

    fn set(&mut self, name: &str, stamp: String) -> Result<()> {
        self.map.insert(name.to_string(), stamp);
        self.save()
    }

    fn forget(&mut self, name: &str) -> Result<()> {
        self.map.remove(name);
        self.save()
    }

    fn save(&self) -> Result<()> {
        if let Some(p) = self.path.parent() {
            std::fs::create_dir_all(p).with_context(|| format!("cannot create {}", p.display()))?;
        }
        let text = serde_json::to_string_pretty(&self.map)? + "\n";
        crate::io::write_atomic(&self.path, text.as_bytes())
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}

/// A path relative to the study directory, for study.json.
fn rel(study: &Path, p: &Path) -> String {
    p.strip_prefix(study).unwrap_or(p).display().to_string()
}

/// Does `job` (an analysis called `name` with inputs `stamp`, writing `outputs`) unless it is
/// up to date; its entry, and what it printed appended to `log`.
fn step(
    study: &Path,
    stamps: &mut Stamps,
    name: &str,
    stamp: String,
    outputs: &[PathBuf],
    log: &mut String,
    job: impl FnOnce() -> Result<String>,
) -> Result<AnalysisEntry> {
    let outs = outputs.iter().map(|p| rel(study, p)).collect();
    if stamps.fresh(name, &stamp, outputs) {
        return Ok(AnalysisEntry {
            name: name.into(),
            status: "up to date".into(),
            reason: None,
            outputs: outs,
        });
    }
    tracing::info!("{name}");
    // A failure leaves no stamp, so that the next collection tries again.
    stamps.forget(name)?;
    Ok(match job() {
        Ok(text) => {
            log.push_str(&text);
            stamps.set(name, stamp)?;
            AnalysisEntry {
                name: name.into(),
                status: "done".into(),
                reason: None,
                outputs: outs,
            }
        }
        Err(e) => AnalysisEntry {
            name: name.into(),
            status: "failed".into(),
            reason: Some(format!("{e:#}")),
            outputs: outs,
        },
    })
}

/// The analyses `wanted` of the finished runs `runs` (name, directory) of the study in `study`.
pub fn run(
    study: &Path,
    runs: &[(String, PathBuf)],
    wanted: &[String],
) -> Result<Vec<AnalysisEntry>> {
    let mut out = Vec::new();
    if runs.is_empty() {
        for w in wanted {
            out.push(AnalysisEntry {
                name: w.clone(),
                status: "skipped".into(),
                reason: Some("no finished run yet".into()),
                outputs: Vec::new(),
            });
        }
        return Ok(out);
    }
    let mut stamps = Stamps::open(study);
    let mut log = String::new();
    let analysis = study.join("analysis");
    std::fs::create_dir_all(&analysis)
        .with_context(|| format!("cannot create {}", analysis.display()))?;
    if wanted.iter().any(|w| w == "ridges") {
        let mut done = Vec::new();
        for (name, dir) in runs {
            let mut h = Sha256::new();
            h.update(b"ridges v1");
            run_inputs(&mut h, dir);
            let series = dir.join("analysis").join("ridges").join("series.csv");
            let e = step(
                study,
                &mut stamps,
                &format!("ridges {name}"),
                hex(h),
                std::slice::from_ref(&series),
                &mut log,
                || {
                    ridges(&RidgesRequest {
                        inputs: vec![dir.clone()],
                        config: None,
                        out: None,
                        step: None,
                        options: RidgeOptions::default(),
                        d2: true,
                        figures: true,
                    })
                    .map(|(t, _)| t)
                },
            )?;
            if e.status != "failed" {
                done.push(dir.clone());
            }
            out.push(e);
        }
        let pooled_dir = analysis.join("ridges");
        let mut h = Sha256::new();
        h.update(b"pooled v1");
        for d in &done {
            let series = d.join("analysis").join("ridges").join("series.csv");
            h.update(d.to_string_lossy().as_bytes());
            h.update(std::fs::read(&series).unwrap_or_default());
            h.update(std::fs::read(d.join("config.toml")).unwrap_or_default());
        }
        out.push(step(
            study,
            &mut stamps,
            "ridges pooled",
            hex(h),
            &[pooled_dir.join("pooled.csv")],
            &mut log,
            || pool_runs(&done, &pooled_dir, true),
        )?);
    }
    if wanted.iter().any(|w| w == "analyze") {
        let mut h = Sha256::new();
        h.update(b"analyze v1");
        for (_, d) in runs {
            run_inputs(&mut h, d);
        }
        let dirs: Vec<PathBuf> = runs.iter().map(|(_, d)| d.clone()).collect();
        out.push(step(
            study,
            &mut stamps,
            "analyze",
            hex(h),
            &[analysis.join("fits.csv"), analysis.join("whole_range.csv")],
            &mut log,
            || {
                analyze(&AnalyzeOptions {
                    run_dirs: dirs,
                    figures: Some(analysis.clone()),
                    probe: None,
                    voxel: None,
                    pores: None,
                    region: crate::analysis::fit::Region::low(),
                    whole_range: None,
                    voxel_check: false,
                    corners: None,
                    boots: 1000,
                })
            },
        )?);
    }
    if !log.is_empty() {
        let p = analysis.join("analysis.log");
        crate::io::write_atomic(&p, log.as_bytes())
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(out)
}
