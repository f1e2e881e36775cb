//! `crumple bench`: timing of named standard states (or of any config), with the time per phase,
//! the cost of output at the run's intervals, and the peak memory; the crumpled states are
//! generated once and cached; the scaling figure (time per bead-step against N).
//!
//! # The standard states
//! | name | what |
//! |---|---|
//! | `flat-r30`, `flat-r60`, `flat-r130`, `flat-r260` | the initial sheet of the paper's model (examples/paper.toml: h = 0.9, k_B = 1000, elastic) at R0 = 30 … 260, run at the fixed default dt and wall speed 0.1 (what the LAMMPS comparison runs, one fixed dt in both codes; examples/paper.toml itself runs the adaptive dt at speed 0.03); `flat-r130` starts from examples/paper.toml's own sheet |
//! | `crumpled-d0.1`, `crumpled-d0.3` | bench/r60_crumple.toml (R0 = 60, k_B = 1000) crumpled to D1 = 0.1 and 0.3 |
//!
//! Groups: `size-series` (the four flat sheets), `standard` (flat-r130 and the two crumpled
//! states), `all`.
//!
//! Every state is benchmarked with crumple's default `[output]` (thermo row every 1000 steps,
//! snapshot in all three formats every 20 000, checkpoint every 50 000, into a temporary
//! directory) unless output is switched off, and with `stop.d1 = 0.5`, so that the wall keeps
//! moving from the crumpled states as in a real run.
//!
//! # The cache
//! The crumpled states come from running bench/r60_crumple.toml (~11 minutes on one core;
//! bit-identical for any thread count, so deterministic from its seed). The run directory is kept
//! under [`cache_root`] (`$CRUMPLE_BENCH_CACHE`, else `runs/bench/cache`) as
//! `r60_crumple-KEY`, KEY a hash of the crumple version and the resolved config, with a
//! `ready.json` naming the snapshot of each density once the run has finished. An interrupted
//! generation resumes from its last checkpoint; a lock file keeps two processes from generating
//! the same states at once.
//!
//! # Peak memory
//! Peak RSS (VmHWM) is per process. [`run_in_child`] measures each state in its own child process
//! of the `crumple` binary (what the CLI does for `--state`); a measurement in the calling process
//! ([`bench_here`]) first resets the peak via `/proc/self/clear_refs` where the kernel allows
//! (`rss_method` in the result says which).

use crate::config::{d1_of, Config};
use crate::energy::Clock;
use crate::evaluate::{load_state, simulation_at};
use crate::io::state::{Kind, SavedState};
use crate::io::thermo::Table;
use crate::run::{list_checkpoints, run, RunOptions, Simulation};
use crate::snapshot::{Schedule, Snapshots};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The standard states: name and description.
pub const STATES: [(&str, &str); 6] = [
    ("flat-r30", "initial sheet of the paper's model, R0 = 30"),
    ("flat-r60", "initial sheet of the paper's model, R0 = 60"),
    (
        "flat-r130",
        "initial sheet of examples/paper.toml (R0 = 130, the paper's sheet), fixed dt",
    ),
    ("flat-r260", "initial sheet of the paper's model, R0 = 260"),
    (
        "crumpled-d0.1",
        "bench/r60_crumple.toml (R0 = 60, k_B = 1000) crumpled to D1 = 0.1 (generated once, cached)",
    ),
    (
        "crumpled-d0.3",
        "bench/r60_crumple.toml (R0 = 60, k_B = 1000) crumpled to D1 = 0.3 (generated once, cached)",
    ),
];

/// Groups of states.
pub const GROUPS: [(&str, &[&str]); 3] = [
    (
        "size-series",
        &["flat-r30", "flat-r60", "flat-r130", "flat-r260"],
    ),
    ("standard", &["flat-r130", "crumpled-d0.1", "crumpled-d0.3"]),
    (
        "all",
        &[
            "flat-r30",
            "flat-r60",
            "flat-r130",
            "flat-r260",
            "crumpled-d0.1",
            "crumpled-d0.3",
        ],
    ),
];

/// The config that generates the crumpled states (compiled in).
pub const R60_CRUMPLE_TOML: &str = include_str!("../bench/r60_crumple.toml");

/// Default steps of a benchmark.
pub const DEFAULT_STEPS: u64 = 2000;

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(
        "unknown state `{name}`; the states are {}; the groups are {}",
        names_of_states(),
        names_of_groups()
    )]
    UnknownState { name: String },
    #[error(transparent)]
    Run(#[from] crate::run::RunError),
    #[error(transparent)]
    Eval(#[from] crate::evaluate::EvalError),
    #[error(transparent)]
    Load(#[from] crate::io::load::LoadError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{0}")]
    Other(String),
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> BenchError + '_ {
    move |source| BenchError::Io {
        path: path.to_owned(),
        source,
    }
}

fn names_of_states() -> String {
    STATES.map(|(n, _)| n).join(", ")
}

fn names_of_groups() -> String {
    GROUPS.map(|(n, _)| n).join(", ")
}

/// The states named by `names` (states or groups), in order, each once.
pub fn expand(names: &[String]) -> Result<Vec<&'static str>, BenchError> {
    let mut out: Vec<&'static str> = Vec::new();
    for name in names {
        let name = name.trim();
        let found: Vec<&'static str> = if let Some((n, _)) = STATES.iter().find(|(n, _)| *n == name)
        {
            vec![*n]
        } else if let Some((_, members)) = GROUPS.iter().find(|(n, _)| *n == name) {
            members.to_vec()
        } else {
            return Err(BenchError::UnknownState {
                name: name.to_string(),
            });
        };
        for s in found {
            if !out.contains(&s) {
                out.push(s);
            }
        }
    }
    Ok(out)
}

/// The paper's model (examples/paper.toml's sheet and material) at disc radius `r0`, with the
/// fixed default dt, wall speed 0.1 and crumple's default output: the benchmark states run one
/// fixed step, as LAMMPS does in the comparison, so that their figures stay comparable over
/// time and with LAMMPS.
pub fn paper_config(r0: f64) -> Config {
    let text = format!(
        "[sheet]\nr0 = {r0:?}\nh = 0.9\n[material]\nk_bend = 1000.0\nplastic = false\n[wall]\nspeed = 0.1\n[stop]\nd1 = 0.5\n"
    );
    Config::from_toml(&text)
        .expect("the paper template parses")
        .resolve()
        .expect("the paper template is valid")
}

/// The resolved config of bench/r60_crumple.toml (which generates the crumpled states).
pub fn r60_crumple_config() -> Config {
    Config::from_toml(R60_CRUMPLE_TOML)
        .expect("bench/r60_crumple.toml parses")
        .resolve()
        .expect("bench/r60_crumple.toml is valid")
}

/// What a standard state is made from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StateKind {
    /// The initial sheet of the paper's model at this R0.
    Flat { r0: f64 },
    /// The cached crumpled R0 = 60 run at this density.
    Crumpled { d1: f64 },
}

/// What the state `name` is (`None` for an unknown name).
pub fn state_kind(name: &str) -> Option<StateKind> {
    match name {
        "flat-r30" => Some(StateKind::Flat { r0: 30.0 }),
        "flat-r60" => Some(StateKind::Flat { r0: 60.0 }),
        "flat-r130" => Some(StateKind::Flat { r0: 130.0 }),
        "flat-r260" => Some(StateKind::Flat { r0: 260.0 }),
        "crumpled-d0.1" => Some(StateKind::Crumpled { d1: 0.1 }),
        "crumpled-d0.3" => Some(StateKind::Crumpled { d1: 0.3 }),
        _ => None,
    }
}

/// The config a state is benchmarked with: the paper's model for the flat sheets; for the
/// crumpled states bench/r60_crumple.toml's model with the default `[output]` and `stop.d1 =
/// 0.5` (the physics, and so the config hash, are those of the run that made the state).
pub fn config_for(name: &str) -> Result<Config, BenchError> {
    match state_kind(name) {
        Some(StateKind::Flat { r0 }) => Ok(paper_config(r0)),
        Some(StateKind::Crumpled { .. }) => {
            let mut c = Config::from_toml(R60_CRUMPLE_TOML).expect("bench/r60_crumple.toml parses");
            c.output = Default::default();
            c.stop = Default::default();
            c.stop.d1 = Some(0.5);
            Ok(c.resolve().expect("bench/r60_crumple.toml is valid"))
        }
        None => Err(BenchError::UnknownState {
            name: name.to_string(),
        }),
    }
}

/// Where cached states live: `$CRUMPLE_BENCH_CACHE`, else `runs/bench/cache` (relative to the
/// working directory).
pub fn cache_root() -> PathBuf {
    match std::env::var_os("CRUMPLE_BENCH_CACHE") {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => PathBuf::from("runs/bench/cache"),
    }
}

/// The cache key of a generating config: the crumple version and the resolved config.
pub fn cache_key(cfg: &Config) -> String {
    let mut h = Sha256::new();
    h.update(env!("CARGO_PKG_VERSION").as_bytes());
    h.update(b"\n");
    h.update(cfg.to_toml().as_bytes());
    h.finalize()[..8]
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The directory of the cached crumpled run under `root`.
pub fn crumpled_dir(root: &Path) -> PathBuf {
    root.join(format!("r60_crumple-{}", cache_key(&r60_crumple_config())))
}

/// Densities of the crumpled states (the `snapshot_d1` of bench/r60_crumple.toml).
const CRUMPLED_D1: [f64; 2] = [0.1, 0.3];

#[derive(Debug, Clone, Serialize, Deserialize)]
struct CachedState {
    d1_target: f64,
    d1: f64,
    step: u64,
    /// Relative to the run directory.
    file: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Ready {
    crumple_version: String,
    key: String,
    seconds: f64,
    states: Vec<CachedState>,
}

/// A lock file held while this process generates a cache entry.
struct Lock(PathBuf);
impl Lock {
    fn take(path: &Path) -> Result<Lock, BenchError> {
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(path)
            {
                Ok(mut f) => {
                    use std::io::Write;
                    let _ = write!(f, "{}", std::process::id());
                    return Ok(Lock(path.to_owned()));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let pid = std::fs::read_to_string(path).unwrap_or_default();
                    let pid = pid.trim();
                    let alive = !pid.is_empty() && Path::new("/proc").join(pid).exists();
                    if alive {
                        return Err(BenchError::Other(format!(
                            "{} is being generated by process {pid}; wait for it to finish (or remove {} if that process is not crumple)",
                            path.parent().unwrap_or(Path::new(".")).display(),
                            path.display()
                        )));
                    }
                    // A stale lock of a process that died: take it over.
                    let _ = std::fs::remove_file(path);
                }
                Err(e) => return Err(io_err(path)(e)),
            }
        }
        Err(BenchError::Other(format!(
            "cannot take the lock {}",
            path.display()
        )))
    }
}
impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// The state file of the crumpled R0 = 60 sheet at density `d1` (0.1 or 0.3), generating the
/// cache entry first if it is missing (running bench/r60_crumple.toml, ~11 min on one core, or
/// resuming an interrupted generation).
pub fn crumpled_state(root: &Path, d1: f64) -> Result<PathBuf, BenchError> {
    if let Some(p) = cached_crumpled_state(root, d1)? {
        return Ok(p);
    }
    generate_crumpled(&crumpled_dir(root))?;
    cached_crumpled_state(root, d1)?.ok_or_else(|| {
        BenchError::Other(format!(
            "{}: generated, but not found",
            crumpled_dir(root).display()
        ))
    })
}

/// The cached state file of the crumpled sheet at `d1`, `None` if the cache has not been
/// generated (never generates it).
pub fn cached_crumpled_state(root: &Path, d1: f64) -> Result<Option<PathBuf>, BenchError> {
    let dir = crumpled_dir(root);
    let ready = dir.join("ready.json");
    if !ready.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&ready).map_err(io_err(&ready))?;
    let r: Ready = serde_json::from_str(&text).map_err(|e| {
        BenchError::Other(format!(
            "{}: {e} (remove {} to regenerate the states)",
            ready.display(),
            dir.display()
        ))
    })?;
    let s = r
        .states
        .iter()
        .find(|s| (s.d1_target - d1).abs() < 1e-9)
        .ok_or_else(|| {
            BenchError::Other(format!(
                "{}: no state at D1 = {d1}; the cached densities are {:?} (remove {} to regenerate)",
                ready.display(),
                r.states.iter().map(|s| s.d1_target).collect::<Vec<_>>(),
                dir.display()
            ))
        })?;
    let path = dir.join(&s.file);
    if !path.exists() {
        return Err(BenchError::Other(format!(
            "{} is missing (remove {} to regenerate the states)",
            path.display(),
            dir.display()
        )));
    }
    Ok(Some(path))
}

fn generate_crumpled(dir: &Path) -> Result<(), BenchError> {
    let parent = dir.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(io_err(parent))?;
    let _lock = Lock::take(&parent.join(format!(
        "{}.lock",
        dir.file_name().and_then(|n| n.to_str()).unwrap_or("cache")
    )))?;
    if dir.join("ready.json").exists() {
        return Ok(()); // made by another process while we waited for the lock
    }
    let cfg = r60_crumple_config();
    let resume = !list_checkpoints(dir).is_empty() && dir.join("config.toml").exists();
    tracing::info!(
        dir = %dir.display(),
        resume,
        "generating the crumpled states of bench/r60_crumple.toml (once; ~11 min on one core, bit-identical on any number of threads)"
    );
    let t0 = Instant::now();
    let opts = RunOptions {
        progress: true,
        force: true,
    };
    match run(&cfg, dir, resume, &opts) {
        Ok(_) => {}
        Err(e) if resume => {
            tracing::warn!("resuming the generation failed ({e}); starting it anew");
            run(&cfg, dir, false, &opts)?;
        }
        Err(e) => return Err(e.into()),
    }
    let seconds = t0.elapsed().as_secs_f64();
    let n = crate::config::bead_count(cfg.sheet.r0, cfg.h());
    let mut snaps: Vec<(u64, PathBuf, f64)> = Vec::new();
    let sdir = dir.join("snapshots");
    for e in std::fs::read_dir(&sdir).map_err(io_err(&sdir))?.flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "state") {
            let s = SavedState::read(&p).map_err(crate::run::RunError::from)?;
            snaps.push((s.step, p, d1_of(n, cfg.h(), s.protocol.radius)));
        }
    }
    snaps.sort_by_key(|s| s.0);
    let mut states = Vec::new();
    for target in CRUMPLED_D1 {
        // The stop lands on D1 = 0.3 up to rounding (0.29999999999999993).
        let (step, path, d1) = snaps
            .iter()
            .find(|(step, _, d)| *step > 0 && *d >= target * (1.0 - 1e-9))
            .ok_or_else(|| {
                BenchError::Other(format!(
                    "{}: the run has no snapshot at D1 ≥ {target}",
                    dir.display()
                ))
            })?;
        states.push(CachedState {
            d1_target: target,
            d1: *d1,
            step: *step,
            file: path
                .strip_prefix(dir)
                .unwrap_or(path)
                .to_string_lossy()
                .into_owned(),
        });
    }
    let ready = Ready {
        crumple_version: env!("CARGO_PKG_VERSION").to_string(),
        key: cache_key(&cfg),
        seconds,
        states,
    };
    let path = dir.join("ready.json");
    let text = serde_json::to_string_pretty(&ready).expect("serialises");
    crate::io::write_atomic(&path, text.as_bytes()).map_err(io_err(&path))?;
    tracing::info!(seconds, "crumpled states cached in {}", dir.display());
    Ok(())
}

/// How a benchmark runs.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    pub steps: u64,
    /// Write thermo rows, snapshots and checkpoints at the config's intervals into a temporary
    /// directory, timed as the `output` phase.
    pub output: bool,
}

/// The cost of output in one benchmark.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct OutputReport {
    pub thermo_every: u64,
    pub snapshot_every: u64,
    pub checkpoint_every: u64,
    pub formats: Vec<String>,
    /// Written during the timed steps.
    pub thermo_rows: u64,
    pub snapshots: u64,
    pub checkpoints: u64,
    /// Seconds of one thermo row, one snapshot (all formats) and one checkpoint, each timed once
    /// after the timed steps.
    pub thermo_seconds: f64,
    pub snapshot_seconds: f64,
    pub checkpoint_seconds: f64,
    /// Their cost per bead-step at the intervals above (snapshots by `snapshot_every` only),
    /// whether or not the timed steps reached an interval.
    pub amortized_s_per_bead_step: f64,
}

/// One benchmark's result (one JSON line of `crumple bench --json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BenchResult {
    /// The state's name, or the config (or state file) benchmarked.
    pub state: String,
    /// Where the state came from (a config, or a state file).
    pub source: String,
    pub beads: usize,
    pub threads: usize,
    pub steps: u64,
    pub seconds: f64,
    pub bead_steps_per_s: f64,
    pub s_per_bead_step: f64,
    pub peak_rss_bytes: Option<u64>,
    pub bytes_per_bead: Option<f64>,
    /// How the peak was measured: "child process", "VmHWM reset" (clear_refs), "process VmHWM".
    pub rss_method: String,
    /// Neighbour-list builds during the timed steps.
    pub nlist_builds: u64,
    /// Seconds per phase (the engine's phases and `output`).
    pub phase_seconds: serde_json::Map<String, serde_json::Value>,
    /// Output costs (null with output off).
    pub output: Option<OutputReport>,
    pub crumple_version: String,
}

impl BenchResult {
    /// Seconds of `phase`, if measured.
    pub fn phase(&self, phase: &str) -> Option<f64> {
        self.phase_seconds.get(phase).and_then(|v| v.as_f64())
    }
    /// Seconds per bead-step of `phase`.
    pub fn phase_per_bead_step(&self, phase: &str) -> Option<f64> {
        self.phase(phase)
            .map(|s| s / (self.beads as f64 * self.steps as f64))
    }
}

/// Peak resident memory of this process (VmHWM), if the kernel reports it.
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Resets this process's peak RSS to its current RSS (`echo 5 > /proc/self/clear_refs`);
/// whether the kernel allowed it.
pub fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// A temporary output directory, removed when dropped.
struct TempDir(PathBuf);
impl TempDir {
    fn new() -> Result<TempDir, BenchError> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        let base = std::env::temp_dir();
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let p = base.join(format!(
            "crumple-bench-{}-{}-{nanos}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        for sub in ["snapshots", "checkpoints"] {
            let d = p.join(sub);
            std::fs::create_dir_all(&d).map_err(io_err(&d))?;
        }
        Ok(TempDir(p))
    }
}
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The writers of a run, as `crumple run` uses them, into a temporary directory.
struct Sink {
    dir: TempDir,
    thermo: Table,
    snaps: Snapshots,
    schedule: Schedule,
    thermo_every: u64,
    snapshot_every: u64,
    checkpoint_every: u64,
    keep: usize,
    formats: Vec<String>,
    counts: [u64; 3],
}

impl Sink {
    fn open(sim: &Simulation) -> Result<Sink, BenchError> {
        let dir = TempDir::new()?;
        let o = &sim.cfg.output;
        let p = dir.0.join("thermo.csv");
        let thermo = Table::open(&p).map_err(io_err(&p))?;
        let formats = o.formats.clone().unwrap_or_default();
        let snaps = Snapshots::open(&dir.0, &formats, &sim.sys.sheet.topology, None)?;
        let snapshot_every = o.snapshot_every.unwrap_or(0);
        Ok(Sink {
            thermo,
            snaps,
            schedule: Schedule::new(
                snapshot_every,
                o.snapshot_log.unwrap_or(0),
                o.snapshot_d1.clone().unwrap_or_default(),
                sim.d1(),
            ),
            thermo_every: o.thermo_every.unwrap_or(1000).max(1),
            snapshot_every,
            checkpoint_every: o.checkpoint_every.unwrap_or(50000).max(1),
            keep: o.checkpoint_keep.unwrap_or(3),
            formats,
            dir,
            counts: [0; 3],
        })
    }

    fn thermo(&mut self, sim: &mut Simulation) -> Result<(), BenchError> {
        let row = sim.thermo_row();
        let p = self.dir.0.join("thermo.csv");
        self.thermo.write(&row).map_err(io_err(&p))
    }

    fn snapshot(&mut self, sim: &Simulation) -> Result<(), BenchError> {
        Ok(self.snaps.write(sim)?)
    }

    fn checkpoint(&mut self, sim: &Simulation) -> Result<(), BenchError> {
        let p = self.dir.0.join("thermo.csv");
        self.thermo.flush().map_err(io_err(&p))?;
        let path = self
            .dir
            .0
            .join("checkpoints")
            .join(format!("step_{:012}.ckpt", sim.sys.step));
        sim.saved(Kind::Checkpoint)
            .write(&path)
            .map_err(crate::run::RunError::from)?;
        let all = list_checkpoints(&self.dir.0);
        for old in all.iter().take(all.len().saturating_sub(self.keep)) {
            let _ = std::fs::remove_file(old);
        }
        Ok(())
    }

    /// The output `crumple run` writes after step `sim.sys.step`.
    fn after_step(&mut self, sim: &mut Simulation) -> Result<(), BenchError> {
        let step = sim.sys.step;
        if step.is_multiple_of(self.thermo_every) {
            self.thermo(sim)?;
            self.counts[0] += 1;
        }
        if self.schedule.due(step, sim.d1()) {
            self.snapshot(sim)?;
            self.counts[1] += 1;
        }
        if step.is_multiple_of(self.checkpoint_every) {
            self.checkpoint(sim)?;
            self.counts[2] += 1;
        }
        Ok(())
    }

    /// Times one output of each kind and reports the costs.
    fn report(mut self, sim: &mut Simulation) -> Result<OutputReport, BenchError> {
        let time = |f: &mut dyn FnMut() -> Result<(), BenchError>| -> Result<f64, BenchError> {
            let t = Instant::now();
            f()?;
            Ok(t.elapsed().as_secs_f64())
        };
        let th = time(&mut || self.thermo(sim))?;
        let sn = time(&mut || self.snapshot(sim))?;
        let ck = time(&mut || self.checkpoint(sim))?;
        let per_step = th / self.thermo_every as f64
            + if self.snapshot_every > 0 {
                sn / self.snapshot_every as f64
            } else {
                0.0
            }
            + ck / self.checkpoint_every as f64;
        Ok(OutputReport {
            thermo_every: self.thermo_every,
            snapshot_every: self.snapshot_every,
            checkpoint_every: self.checkpoint_every,
            formats: self.formats.clone(),
            thermo_rows: self.counts[0],
            snapshots: self.counts[1],
            checkpoints: self.counts[2],
            thermo_seconds: th,
            snapshot_seconds: sn,
            checkpoint_seconds: ck,
            amortized_s_per_bead_step: per_step / sim.sys.beads() as f64,
        })
    }
}

/// Times `opts.steps` steps of `sim` (with output at its config's intervals if `opts.output`).
/// `state` and `source` label the result; `rss_method` says how the peak RSS was reset.
pub fn measure(
    mut sim: Simulation,
    state: &str,
    source: &str,
    opts: &BenchOptions,
    rss_method: &str,
) -> Result<BenchResult, BenchError> {
    if opts.steps == 0 {
        return Err(BenchError::Other("--steps = 0: must be ≥ 1".into()));
    }
    let mut sink = if opts.output {
        Some(Sink::open(&sim)?)
    } else {
        None
    };
    sim.sys.model.times = Default::default();
    let builds0 = sim.sys.model.wca.nlist.builds;
    let mut output = 0.0;
    let t0 = Instant::now();
    for _ in 0..opts.steps {
        sim.step().map_err(|f| sim.diverged(f))?;
        if let Some(s) = &mut sink {
            let mut clock = Clock::start();
            s.after_step(&mut sim)?;
            clock.lap(&mut output);
        }
    }
    let seconds = t0.elapsed().as_secs_f64();
    let times = sim.sys.model.times;
    let builds = sim.sys.model.wca.nlist.builds - builds0;
    let report = match sink {
        Some(s) => Some(s.report(&mut sim)?),
        None => None,
    };
    let n = sim.sys.beads();
    let rate = n as f64 * opts.steps as f64 / seconds;
    let rss = peak_rss_bytes();
    let mut phases = match serde_json::to_value(times) {
        Ok(serde_json::Value::Object(m)) => m,
        _ => serde_json::Map::new(),
    };
    phases.insert("output".into(), output.into());
    Ok(BenchResult {
        state: state.to_string(),
        source: source.to_string(),
        beads: n,
        threads: rayon::current_num_threads(),
        steps: opts.steps,
        seconds,
        bead_steps_per_s: rate,
        s_per_bead_step: 1.0 / rate,
        peak_rss_bytes: rss,
        bytes_per_bead: rss.map(|b| b as f64 / n as f64),
        rss_method: rss_method.to_string(),
        nlist_builds: builds,
        phase_seconds: phases,
        output: report,
        crumple_version: env!("CARGO_PKG_VERSION").to_string(),
    })
}

fn rss_method(reset: bool) -> &'static str {
    if reset {
        "VmHWM reset"
    } else {
        "process VmHWM"
    }
}

/// The simulation of standard state `name` (generating a cached state if needed) and a
/// description of its source.
pub fn simulation_of(name: &str, cache: &Path) -> Result<(Simulation, String), BenchError> {
    let cfg = config_for(name)?;
    match state_kind(name) {
        Some(StateKind::Flat { r0 }) => Ok((
            Simulation::new(&cfg)?,
            format!("initial sheet of the paper's model at R0 = {r0}"),
        )),
        Some(StateKind::Crumpled { d1 }) => {
            let path = crumpled_state(cache, d1)?;
            let s = load_state(&path, None)?;
            Ok((
                simulation_at(&cfg, &s, None, &path)?,
                path.display().to_string(),
            ))
        }
        None => Err(BenchError::UnknownState {
            name: name.to_string(),
        }),
    }
}

/// Makes sure the cached states that `names` need exist (generating them if not).
pub fn prepare(names: &[&str], cache: &Path) -> Result<(), BenchError> {
    for name in names {
        if let Some(StateKind::Crumpled { d1 }) = state_kind(name) {
            crumpled_state(cache, d1)?;
        }
    }
    Ok(())
}

/// Benchmarks standard state `name` in this process (peak RSS reset first where possible).
pub fn bench_here(
    name: &str,
    cache: &Path,
    opts: &BenchOptions,
) -> Result<BenchResult, BenchError> {
    // The cache is made before the reset, so that its generation does not count.
    prepare(&[name], cache)?;
    let reset = reset_peak_rss();
    let (sim, source) = simulation_of(name, cache)?;
    measure(sim, name, &source, opts, rss_method(reset))
}

/// Benchmarks `cfg` from its initial sheet, or from the state `from` (a snapshot or checkpoint
/// of a run, with `cfg`'s model), in this process.
pub fn bench_config_here(
    cfg: &Config,
    label: &str,
    from: Option<&Path>,
    opts: &BenchOptions,
) -> Result<BenchResult, BenchError> {
    let reset = reset_peak_rss();
    let (sim, state, source) = match from {
        Some(path) => {
            let s = load_state(path, None)?;
            let p = path.display().to_string();
            (simulation_at(cfg, &s, None, path)?, p.clone(), p)
        }
        None => (Simulation::new(cfg)?, label.to_string(), label.to_string()),
    };
    measure(sim, &state, &source, opts, rss_method(reset))
}

/// Runs `exe --threads T bench --state NAME --steps N --json --in-process [--no-output]` (the
/// `crumple` binary's interface) with `CRUMPLE_BENCH_CACHE=cache`, and reads its result: each
/// state in a fresh process, so that its peak RSS is its own.
pub fn run_in_child(
    exe: &Path,
    name: &str,
    threads: usize,
    cache: &Path,
    opts: &BenchOptions,
) -> Result<BenchResult, BenchError> {
    let cache = std::path::absolute(cache).unwrap_or_else(|_| cache.to_owned());
    let mut cmd = std::process::Command::new(exe);
    cmd.arg("--threads")
        .arg(threads.to_string())
        .args(["bench", "--state", name, "--steps"])
        .arg(opts.steps.to_string())
        .args(["--json", "--in-process"])
        .env("CRUMPLE_BENCH_CACHE", &cache)
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::inherit());
    if !opts.output {
        cmd.arg("--no-output");
    }
    let out = cmd.output().map_err(io_err(exe))?;
    if !out.status.success() {
        return Err(BenchError::Other(format!(
            "the benchmark of {name} on {threads} thread(s) failed ({}; its error is above)",
            out.status
        )));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("");
    let mut r: BenchResult = serde_json::from_str(line).map_err(|e| {
        BenchError::Other(format!(
            "the benchmark of {name} printed no result ({e}): {line:?}"
        ))
    })?;
    r.rss_method = "child process".into();
    Ok(r)
}

fn sci(x: Option<f64>) -> String {
    x.filter(|v| v.is_finite())
        .map_or("-".into(), |v| format!("{v:.2e}"))
}

/// The phases of the table: (key in `phase_seconds`, column title).
pub const PHASES: [(&str, &str); 6] = [
    ("neighbor", "neighbour"),
    ("bonded", "bonded"),
    ("wca", "WCA"),
    ("wall", "wall"),
    ("integrate", "integrate"),
    ("output", "output"),
];

/// The results as a table, one row per benchmark, times per phase in seconds per bead-step.
pub fn table(results: &[BenchResult]) -> String {
    use std::fmt::Write as _;
    let w = results
        .iter()
        .map(|r| r.state.len())
        .max()
        .unwrap_or(5)
        .max(5);
    // The known phases, then any further phase the engine reports (by its key).
    let mut columns: Vec<(String, String)> = PHASES
        .iter()
        .map(|(k, title)| (k.to_string(), title.to_string()))
        .collect();
    for r in results {
        for k in r.phase_seconds.keys() {
            if !columns.iter().any(|(c, _)| c == k) {
                columns.push((k.clone(), k.clone()));
            }
        }
    }
    let mut t = String::new();
    let _ = write!(
        t,
        "{:<w$} {:>7} {:>3} {:>6} {:>12} {:>11}",
        "state", "beads", "thr", "steps", "bead-steps/s", "s/bead-step"
    );
    for (_, title) in &columns {
        let _ = write!(t, " {title:>9}");
    }
    let _ = writeln!(
        t,
        " {:>11} {:>9} {:>7}",
        "out@default", "peak RSS", "B/bead"
    );
    for r in results {
        let _ = write!(
            t,
            "{:<w$} {:>7} {:>3} {:>6} {:>12.4e} {:>11.3e}",
            r.state, r.beads, r.threads, r.steps, r.bead_steps_per_s, r.s_per_bead_step
        );
        for (key, _) in &columns {
            let v = if key == "output" && r.output.is_none() {
                "off".into()
            } else {
                sci(r.phase_per_bead_step(key))
            };
            let _ = write!(t, " {v:>9}");
        }
        let _ = writeln!(
            t,
            " {:>11} {:>9} {:>7}",
            r.output
                .as_ref()
                .map_or("off".into(), |o| sci(Some(o.amortized_s_per_bead_step))),
            r.peak_rss_bytes
                .map_or("-".into(), |b| format!("{:.1}M", b as f64 / 1048576.0)),
            r.bytes_per_bead.map_or("-".into(), |b| format!("{b:.0}"))
        );
    }
    let methods: Vec<&str> = {
        let mut m: Vec<&str> = results.iter().map(|r| r.rss_method.as_str()).collect();
        m.sort_unstable();
        m.dedup();
        m
    };
    let _ = writeln!(
        t,
        "phases in s per bead-step; output: written during the timed steps at the run's intervals; out@default: one thermo row, snapshot and checkpoint timed and amortised over their intervals; peak RSS: {}",
        methods.join(", ")
    );
    t
}

/// Writes the scaling figure `stem.png` and `stem.svg` (and the data as `stem.csv`): time per
/// bead-step against the bead count N (log axis), one line per thread count, each with the ±20%
/// band around its mean over N.
pub fn write_scaling_plot(stem: &Path, results: &[BenchResult]) -> Result<(), BenchError> {
    if results.is_empty() {
        return Err(BenchError::Other("no results to plot".into()));
    }
    if let Some(d) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).map_err(io_err(d))?;
    }
    let mut csv = String::from("state,beads,threads,steps,s_per_bead_step,peak_rss_bytes\n");
    for r in results {
        csv.push_str(&format!(
            "{},{},{},{},{:e},{}\n",
            r.state,
            r.beads,
            r.threads,
            r.steps,
            r.s_per_bead_step,
            r.peak_rss_bytes.map_or(String::new(), |b| b.to_string())
        ));
    }
    let p = stem.with_extension("csv");
    crate::io::write_atomic(&p, csv.as_bytes()).map_err(io_err(&p))?;
    plot::write(stem, results).map_err(BenchError::Other)
}

mod plot {
    use super::BenchResult;
    use plotters::coord::Shift;
    use plotters::prelude::*;
    use plotters::style::FontStyle;
    use std::path::Path;

    const FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
    const COLORS: [RGBColor; 4] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
    ];

    pub fn write(stem: &Path, results: &[BenchResult]) -> Result<(), String> {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| "the embedded DejaVu Sans is not a valid font".to_string())?;
        let png = stem.with_extension("png");
        let svg = stem.with_extension("svg");
        draw(
            BitMapBackend::new(&png, (1200, 800)).into_drawing_area(),
            results,
        )?;
        draw(
            SVGBackend::new(&svg, (1200, 800)).into_drawing_area(),
            results,
        )
    }

    fn draw<DB: DrawingBackend>(
        root: DrawingArea<DB, Shift>,
        results: &[BenchResult],
    ) -> Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing: {e:?}");
        let mut threads: Vec<usize> = results.iter().map(|r| r.threads).collect();
        threads.sort_unstable();
        threads.dedup();
        let n_lo = results.iter().map(|r| r.beads).min().unwrap_or(1) as f64;
        let n_hi = results.iter().map(|r| r.beads).max().unwrap_or(1) as f64;
        let (x0, x1) = if n_hi > n_lo {
            let pad = (n_hi / n_lo).powf(0.06);
            (n_lo / pad, n_hi * pad)
        } else {
            (n_lo / 2.0, n_hi * 2.0)
        };
        let y_hi = results
            .iter()
            .map(|r| r.s_per_bead_step)
            .fold(0.0, f64::max)
            .max(
                // the top of the widest band
                threads
                    .iter()
                    .map(|&t| 1.2 * mean_of(results, t))
                    .fold(0.0, f64::max),
            )
            * 1.1;
        root.fill(&WHITE).map_err(err)?;
        let ticks: Vec<f64> = (0..8)
            .flat_map(|k| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(k)))
            .filter(|v| *v >= x0 && *v <= x1)
            .collect();
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Time per bead-step against the number of beads",
                ("sans-serif", 30),
            )
            .margin(20)
            .x_label_area_size(70)
            .y_label_area_size(110)
            .build_cartesian_2d((x0..x1).log_scale().with_key_points(ticks), 0.0..y_hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("beads N (log scale)")
            .y_desc("seconds per bead-step")
            .axis_desc_style(("sans-serif", 24))
            .label_style(("sans-serif", 20))
            .x_label_formatter(&|v: &f64| format!("{v:.0}"))
            .y_label_formatter(&|v: &f64| {
                if *v == 0.0 {
                    "0".into()
                } else {
                    format!("{v:.1e}")
                }
            })
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(200, 200, 200))
            .draw()
            .map_err(err)?;
        for (k, &t) in threads.iter().enumerate() {
            let c = COLORS[k % COLORS.len()];
            let m = mean_of(results, t);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x0, 0.8 * m), (x1, 1.2 * m)],
                    c.mix(0.12).filled(),
                )))
                .map_err(err)?
                .label(format!("±20% of the mean, {}", threads_label(t)))
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 30, y + 6)], c.mix(0.25).filled())
                });
            chart
                .draw_series(DashedLineSeries::new(
                    [(x0, m), (x1, m)],
                    8,
                    6,
                    c.stroke_width(1),
                ))
                .map_err(err)?;
            let mut pts: Vec<(f64, f64)> = results
                .iter()
                .filter(|r| r.threads == t)
                .map(|r| (r.beads as f64, r.s_per_bead_step))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
                .map_err(err)?
                .label(format!("{}, mean {m:.2e} s", threads_label(t)))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 30, y)], c.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 5, c.filled())))
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 20))
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
        Ok(())
    }

    fn threads_label(t: usize) -> String {
        if t == 1 {
            "1 thread".into()
        } else {
            format!("{t} threads")
        }
    }

    fn mean_of(results: &[BenchResult], threads: usize) -> f64 {
        let v: Vec<f64> = results
            .iter()
            .filter(|r| r.threads == threads)
            .map(|r| r.s_per_bead_step)
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    }
}

/// A bench request of the CLI.
#[derive(Debug, Clone)]
pub struct Request {
    pub states: Vec<&'static str>,
    /// Thread counts to run each state at (empty: the current pool's).
    pub thread_counts: Vec<usize>,
    pub opts: BenchOptions,
    /// Measure in this process instead of child processes.
    pub in_process: bool,
    /// The `crumple` binary to run children of.
    pub exe: PathBuf,
    pub cache: PathBuf,
}

/// Runs every state of `req` at every thread count: in child processes of `req.exe` (each
/// state's peak RSS its own), or in this process with `req.in_process` (then only at the
/// current pool's thread count).
pub fn execute(req: &Request) -> Result<Vec<BenchResult>, BenchError> {
    if req.opts.steps == 0 {
        return Err(BenchError::Other("--steps = 0: must be ≥ 1".into()));
    }
    if let Some(t) = req.thread_counts.iter().find(|&&t| t == 0) {
        return Err(BenchError::Other(format!(
            "--thread-counts contains {t}: every count must be ≥ 1"
        )));
    }
    prepare(&req.states, &req.cache)?;
    let mut out = Vec::new();
    if req.in_process {
        if !req.thread_counts.is_empty() {
            return Err(BenchError::Other(
                "--thread-counts runs child processes; it cannot be combined with --in-process (use --threads)".into(),
            ));
        }
        for name in &req.states {
            out.push(bench_here(name, &req.cache, &req.opts)?);
        }
        return Ok(out);
    }
    let counts = if req.thread_counts.is_empty() {
        vec![rayon::current_num_threads()]
    } else {
        req.thread_counts.clone()
    };
    for name in &req.states {
        for &t in &counts {
            out.push(run_in_child(&req.exe, name, t, &req.cache, &req.opts)?);
        }
    }
    Ok(out)
}

/// The list of states and groups, for `crumple bench --list`.
pub fn list() -> String {
    use std::fmt::Write as _;
    let mut t = String::from("states:\n");
    for (name, what) in STATES {
        let beads = config_for(name)
            .map(|c| crate::config::bead_count(c.sheet.r0, c.h()))
            .unwrap_or(0);
        let _ = writeln!(t, "  {name:<14} {beads:>7} beads  {what}");
    }
    t.push_str("groups:\n");
    for (name, members) in GROUPS {
        let _ = writeln!(t, "  {name:<14} {}", members.join(", "));
    }
    let _ = writeln!(
        t,
        "cache: {} (set CRUMPLE_BENCH_CACHE to move it); crumpled states: {}",
        cache_root().display(),
        crumpled_dir(&cache_root()).display()
    );
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_r130_is_the_paper_sheet() {
        let paper = Config::from_toml(include_str!("../examples/paper.toml"))
            .unwrap()
            .resolve()
            .unwrap();
        let bench = config_for("flat-r130").unwrap();
        // The same sheet, material and everything else; only the time step and the wall speed
        // are the benchmark's own.
        let mut same = paper.clone();
        same.dynamics.adaptive_dt = bench.dynamics.adaptive_dt;
        same.dynamics.adaptive_omega_dt = bench.dynamics.adaptive_omega_dt;
        same.dynamics.adaptive_every = bench.dynamics.adaptive_every;
        same.dynamics.dt = bench.dynamics.dt;
        same.wall.speed = bench.wall.speed;
        assert_eq!(same.physics_hash(), bench.physics_hash());
        assert_ne!(paper.physics_hash(), bench.physics_hash());
        let a = Simulation::new(&paper).unwrap();
        let b = Simulation::new(&bench).unwrap();
        assert_eq!(a.sys.x, b.sys.x, "the same initial sheet");
        assert_eq!(crate::config::bead_count(130.0, 0.9), 62143);
    }

    #[test]
    fn size_series_differs_only_in_r0() {
        let a = paper_config(30.0);
        let mut b = paper_config(260.0);
        b.sheet.r0 = 30.0;
        // Resolved defaults that scale with R0 (start radius, waviness) differ; the rest is equal.
        b.wall.r_start = a.wall.r_start;
        b.dynamics.waviness = a.dynamics.waviness;
        assert_eq!(a, b);
    }

    #[test]
    fn crumpled_states_have_the_generating_physics() {
        let gen = r60_crumple_config();
        for name in ["crumpled-d0.1", "crumpled-d0.3"] {
            let c = config_for(name).unwrap();
            assert_eq!(c.physics_hash(), gen.physics_hash(), "{name}");
            assert_eq!(c.output.snapshot_every, Some(20000));
        }
    }

    #[test]
    fn names_expand_and_bad_names_list_the_allowed() {
        let s = expand(&["size-series".into(), "flat-r130".into(), "standard".into()]).unwrap();
        assert_eq!(
            s,
            [
                "flat-r30",
                "flat-r60",
                "flat-r130",
                "flat-r260",
                "crumpled-d0.1",
                "crumpled-d0.3"
            ]
        );
        let e = expand(&["flat-r31".into()]).unwrap_err().to_string();
        assert!(e.contains("flat-r31") && e.contains("crumpled-d0.3") && e.contains("size-series"));
        for (n, _) in STATES {
            assert!(state_kind(n).is_some(), "{n}");
        }
    }

    /// The figure is written from results (those of one loaded run, docs/performance.md) as
    /// PNG, SVG and CSV.
    #[test]
    fn scaling_plot_is_written() {
        let dir = std::env::temp_dir().join(format!("crumple-scaling-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mk = |beads: usize, threads: usize, s: f64| BenchResult {
            state: format!("flat-{beads}"),
            source: String::new(),
            beads,
            threads,
            steps: 2000,
            seconds: s * beads as f64 * 2000.0,
            bead_steps_per_s: 1.0 / s,
            s_per_bead_step: s,
            peak_rss_bytes: Some(800 * beads as u64),
            bytes_per_bead: Some(800.0),
            rss_method: "child process".into(),
            nlist_builds: 0,
            phase_seconds: Default::default(),
            output: None,
            crumple_version: String::new(),
        };
        let results = [
            mk(3463, 1, 2.63e-7),
            mk(13459, 1, 2.86e-7),
            mk(62143, 1, 3.17e-7),
            mk(246949, 1, 3.58e-7),
            mk(3463, 2, 2.62e-7),
            mk(13459, 2, 2.99e-7),
            mk(62143, 2, 3.79e-7),
            mk(246949, 2, 3.35e-7),
        ];
        let stem = dir.join("scaling");
        write_scaling_plot(&stem, &results).unwrap();
        for ext in ["png", "svg", "csv"] {
            let m = std::fs::metadata(stem.with_extension(ext)).unwrap();
            assert!(m.len() > 100, "{ext}");
        }
        let csv = std::fs::read_to_string(stem.with_extension("csv")).unwrap();
        assert_eq!(csv.lines().count(), 9);
        if std::env::var_os("CRUMPLE_KEEP_PLOT").is_none() {
            let _ = std::fs::remove_dir_all(&dir);
        }
        assert!(write_scaling_plot(&stem, &[]).is_err());
    }

    #[test]
    fn cache_key_depends_on_the_config() {
        let a = cache_key(&r60_crumple_config());
        let mut c = r60_crumple_config();
        c.dynamics.seed = Some(2);
        assert_ne!(a, cache_key(&c));
        assert_eq!(a.len(), 16);
    }
}
