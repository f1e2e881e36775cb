//! Runs in batch jobs: status lines off a terminal, SIGTERM/SIGINT turned into a checkpoint and
//! a clean exit, and `crumple run --resume-or-start` (docs/study.md, "Batch runs").
//!
//! The step loop of [`crate::run`] calls a [`Monitor`] after every step; [`BatchMonitor`] is the
//! one `crumple run` uses. A signal sets a flag (signal-hook), and the loop, at the next step
//! boundary, writes a checkpoint and returns [`crate::run::RunError::Interrupted`]; a second
//! signal of the same kind ends the process at once.

use crate::config::Config;
use crate::integrate::Phase;
use crate::io::state::SavedState;
use crate::run::{list_checkpoints, Monitor, Simulation};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The signals that stop a run cleanly.
pub const STOP_SIGNALS: [i32; 2] = [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT];

/// The name of a stop signal.
pub fn signal_name(sig: i32) -> &'static str {
    match sig {
        signal_hook::consts::SIGTERM => "SIGTERM",
        signal_hook::consts::SIGINT => "SIGINT",
        _ => "a signal",
    }
}

/// The exit status of a process stopped by `sig` after its checkpoint: 128 + the signal's
/// number, as a shell reports a process the signal ended.
pub fn exit_status(sig: i32) -> u8 {
    (128 + sig).clamp(0, 255) as u8
}

static SIGNALS: std::sync::OnceLock<Signals> = std::sync::OnceLock::new();

/// SIGTERM and SIGINT, caught: the last one received, if any.
#[derive(Clone)]
pub struct Signals {
    last: Arc<AtomicUsize>,
}

impl Signals {
    /// Installs the handlers (once per process; later calls share the first flags). After the
    /// first signal, a second one ends the process at once with status 128 + its number.
    pub fn install() -> std::io::Result<Signals> {
        if let Some(s) = SIGNALS.get() {
            return Ok(s.clone());
        }
        let last = Arc::new(AtomicUsize::new(0));
        for sig in STOP_SIGNALS {
            let seen = Arc::new(AtomicBool::new(false));
            // Order matters: the shutdown hook sees `seen` as it was before this signal.
            signal_hook::flag::register_conditional_shutdown(
                sig,
                i32::from(exit_status(sig)),
                Arc::clone(&seen),
            )?;
            signal_hook::flag::register(sig, seen)?;
            signal_hook::flag::register_usize(sig, Arc::clone(&last), sig as usize)?;
        }
        let s = Signals { last };
        Ok(SIGNALS.get_or_init(|| s).clone())
    }

    /// The signal received, if the handlers are installed and one came.
    pub fn last() -> Option<i32> {
        SIGNALS.get()?.received()
    }

    /// The signal received, if any.
    pub fn received(&self) -> Option<i32> {
        match self.last.load(Ordering::Relaxed) {
            0 => None,
            s => Some(s as i32),
        }
    }
}

/// Where a run stands, with the steps it may still take (for an ETA).
fn steps_left(sim: &Simulation) -> Option<u64> {
    let p = &sim.protocol;
    let left = match (&p.pressure, sim.pstate.phase) {
        (_, Phase::Finished) => Some(0),
        (Some(_), Phase::Level) => p
            .level_steps_from(sim.pstate.stage)
            .map(|s| s.saturating_sub(sim.pstate.held)),
        (Some(_), _) => None,
        (None, _) => p.estimated_steps(sim.pstate.radius),
    };
    match (left, p.max_steps) {
        (Some(a), Some(m)) => Some(a.min(m.saturating_sub(sim.sys.step))),
        (a, m) => a.or(m.map(|m| m.saturating_sub(sim.sys.step))),
    }
}

/// A duration as `1h02m`, `3m05s` or `42s`.
pub fn hms(s: f64) -> String {
    if !s.is_finite() || s < 0.0 {
        return "?".into();
    }
    let s = s.round() as u64;
    match (s / 3600, (s / 60) % 60, s % 60) {
        (0, 0, sec) => format!("{sec}s"),
        (0, m, sec) => format!("{m}m{sec:02}s"),
        (h, m, _) => format!("{h}h{m:02}m"),
    }
}

/// A status line every `every` of wall-clock time: step, D1, P*, rate and ETA.
pub struct StatusLine {
    every: Duration,
    next: Instant,
    since: Option<(Instant, u64)>,
    write: Box<dyn FnMut(&str) + Send>,
}

impl StatusLine {
    /// Status lines on stderr.
    pub fn to_stderr(every: Duration) -> Self {
        Self::new(
            every,
            Box::new(|l| {
                use std::io::Write;
                let _ = writeln!(std::io::stderr(), "{l}");
            }),
        )
    }

    pub fn new(every: Duration, write: Box<dyn FnMut(&str) + Send>) -> Self {
        StatusLine {
            every,
            next: Instant::now() + every,
            since: None,
            write,
        }
    }

    /// The status of `sim` now, `rate` steps per second.
    pub fn line(sim: &Simulation, rate: f64) -> String {
        let step = sim.sys.step;
        let left = steps_left(sim);
        let of = left.map_or(String::new(), |l| format!("/~{}", step + l));
        let p_star = sim.p_star(sim.sys.model.wall.last_pressure());
        let eta = match left {
            Some(l) if rate > 0.0 => hms(l as f64 / rate),
            _ => "?".into(),
        };
        format!(
            "status: step {step}{of}  {}  R = {:.4}  D1 = {:.4}  P* = {p_star:.3e}  {rate:.0} steps/s ({:.3e} bead-steps/s)  ETA {eta}",
            sim.pstate.phase.name(),
            sim.pstate.radius,
            sim.d1(),
            rate * sim.sys.beads() as f64
        )
    }

    fn tick(&mut self, sim: &Simulation) {
        let step = sim.sys.step;
        let Some((t0, s0)) = self.since else {
            self.since = Some((Instant::now(), step.saturating_sub(1)));
            return;
        };
        // The clock is read every 16 steps (a few µs per step on the smallest sheets).
        if !step.is_multiple_of(16) {
            return;
        }
        let now = Instant::now();
        if now < self.next {
            return;
        }
        let rate = (step - s0) as f64 / now.duration_since(t0).as_secs_f64().max(1e-9);
        let line = Self::line(sim, rate);
        (self.write)(&line);
        while self.next <= now {
            self.next += self.every;
        }
    }
}

/// The monitor of `crumple run`: status lines (when given) and the stop signals (when
/// installed).
#[derive(Default)]
pub struct BatchMonitor {
    pub status: Option<StatusLine>,
    pub signals: Option<Signals>,
}

impl Monitor for BatchMonitor {
    fn after_step(&mut self, sim: &Simulation) -> Option<String> {
        if let Some(s) = &mut self.status {
            s.tick(sim);
        }
        let sig = self.signals.as_ref()?.received()?;
        Some(format!("interrupted by {}", signal_name(sig)))
    }
}

/// What a run directory holds, for `--resume-or-start` and a study's status.
#[derive(Debug, Clone, PartialEq)]
pub enum RunProgress {
    /// No crumple output (or no directory).
    Empty,
    /// Output but no readable checkpoint (stopped before its step-0 checkpoint).
    NoCheckpoint,
    /// A checkpoint of an unfinished run at this step.
    Unfinished { step: u64 },
    /// The run ended (its protocol, or stop.max_steps) at this step.
    Finished { step: u64 },
}

/// Where the run in `dir` stands, `cfg` being its config.
pub fn progress(dir: &Path, cfg: &Config) -> RunProgress {
    if crate::run_dir::existing_output(dir).is_empty() {
        return RunProgress::Empty;
    }
    let max_steps = cfg.stop.max_steps;
    for p in list_checkpoints(dir).iter().rev() {
        if let Ok(s) = SavedState::read(p) {
            let step = s.step;
            let finished =
                s.protocol.phase == Phase::Finished || max_steps.is_some_and(|m| step >= m);
            return if finished {
                RunProgress::Finished { step }
            } else {
                RunProgress::Unfinished { step }
            };
        }
    }
    RunProgress::NoCheckpoint
}

/// What `--resume-or-start` does with a directory.
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    /// Nothing there: a new run.
    Fresh,
    /// crumple's files of a run of the same config that never wrote a checkpoint: removed, and
    /// a new run.
    Restart,
    /// An unfinished run of the same config: resumed.
    Resume { step: u64 },
    /// A finished run of the same config: nothing to do.
    Finished { step: u64 },
}

/// The decision of `--resume-or-start` for `cfg` (resolved) in `dir`; an error when `dir`
/// holds a run of another config, naming the keys that differ.
pub fn resume_or_start(cfg: &Config, dir: &Path) -> anyhow::Result<Start> {
    let cfg_path = dir.join("config.toml");
    if crate::run_dir::existing_output(dir).is_empty() {
        return Ok(Start::Fresh);
    }
    anyhow::ensure!(
        cfg_path.exists(),
        "{} holds crumple output but no config.toml: it is not a run --resume-or-start can continue; pass --force to remove crumple's files there and start afresh",
        dir.display()
    );
    let theirs = crate::config::read_resolved(&cfg_path)?;
    let diff = crate::overrides::differences(&theirs, cfg);
    if !diff.is_empty() {
        anyhow::bail!(
            "{} holds a run of a different config ({}: {}); choose another --out, continue that run with `crumple run --resume {}`, or pass --force to start afresh there",
            dir.display(),
            if diff.len() == 1 { "this key differs" } else { "these keys differ" },
            diff.join(", "),
            dir.display()
        );
    }
    Ok(match progress(dir, cfg) {
        RunProgress::Empty => Start::Fresh,
        RunProgress::NoCheckpoint => Start::Restart,
        RunProgress::Unfinished { step } => Start::Resume { step },
        RunProgress::Finished { step } => Start::Finished { step },
    })
}

/// How a run starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mode {
    /// A new run (refused in a directory holding one, unless `force`).
    New { force: bool },
    /// Continues the run in the directory.
    Resume,
    /// [`resume_or_start`].
    ResumeOrStart,
}

/// What a run did.
#[derive(Debug, Clone)]
pub enum Outcome {
    Ran(crate::run::Summary),
    /// `--resume-or-start` found the run finished.
    AlreadyFinished {
        step: u64,
    },
}

/// The default interval of status lines off a terminal.
pub const STATUS_EVERY: Duration = Duration::from_secs(30);

/// Runs `cfg` (resolved) in `dir` as `mode` asks, with the batch monitor: the stop signals
/// caught, and off a terminal (unless `quiet`) a status line every `status_every` (default
/// [`STATUS_EVERY`]; zero: none).
pub fn run_batch(
    cfg: &Config,
    dir: &Path,
    mode: Mode,
    quiet: bool,
    status_every: Option<Duration>,
) -> anyhow::Result<Outcome> {
    use std::io::IsTerminal;
    let (resume, force) = match mode {
        Mode::New { force } => (false, force),
        Mode::Resume => (true, false),
        Mode::ResumeOrStart => match resume_or_start(cfg, dir)? {
            Start::Fresh => (false, false),
            Start::Restart => (false, true),
            Start::Resume { step } => {
                tracing::info!(
                    "{} holds an unfinished run of this config (checkpoint at step {step}): resuming it",
                    dir.display()
                );
                (true, false)
            }
            Start::Finished { step } => return Ok(Outcome::AlreadyFinished { step }),
        },
    };
    let every = status_every.unwrap_or(STATUS_EVERY);
    let status = (!quiet && !every.is_zero() && !std::io::stderr().is_terminal())
        .then(|| StatusLine::to_stderr(every));
    let mut monitor = BatchMonitor {
        status,
        signals: Some(Signals::install()?),
    };
    let opts = crate::run::RunOptions {
        progress: !quiet,
        force,
    };
    Ok(Outcome::Ran(crate::run::run_watched(
        cfg,
        dir,
        resume,
        &opts,
        &mut monitor,
    )?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_as_hours_minutes_seconds() {
        assert_eq!(hms(42.0), "42s");
        assert_eq!(hms(185.0), "3m05s");
        assert_eq!(hms(3720.0), "1h02m");
        assert_eq!(hms(f64::NAN), "?");
        assert_eq!(exit_status(15), 143);
    }
}
