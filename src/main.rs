//! The `crumple` command: a thin layer over the library.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use crumple::analysis::ridges::RidgeOptions;
use crumple::config::read_resolved as read_config;
use crumple::evaluate::{evaluate, load_state};
use crumple::io::lammps::{Export, Finish};
use crumple::run::{describe, find_state, Simulation};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "crumple",
    version,
    about = "Molecular dynamics of crumpled thin sheets"
)]
struct Cli {
    /// Worker threads (default: all cores). Results are identical for any number.
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

/// The power-law window rules of `crumple analyze`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum WindowRule {
    Low,
    Widest,
}

#[derive(Subcommand)]
enum Command {
    /// Run a simulation (or continue one with --resume DIR).
    Run {
        /// The config file (not needed with --resume: the run's config.toml is used).
        config: Option<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue the run in this directory from its last checkpoint.
        #[arg(long, value_name = "DIR")]
        resume: Option<PathBuf>,
        /// Overwrite an existing run in --out.
        #[arg(long, conflicts_with = "resume_or_start")]
        force: bool,
        /// No progress bar (and no status lines).
        #[arg(long)]
        quiet: bool,
        /// Change a key of CONFIG before it is resolved (repeatable): KEY=VALUE with KEY a dotted
        /// config key (material.k_bend, dynamics.seed, wall.speed) and VALUE a TOML value.
        #[arg(long = "set", value_name = "KEY=VALUE", conflicts_with = "resume")]
        sets: Vec<String>,
        /// With --out: resume the unfinished run of the same config there, do nothing if it
        /// finished, start if the directory is empty; refuse a run of another config.
        #[arg(long, requires = "out", conflicts_with = "resume")]
        resume_or_start: bool,
        /// Off a terminal, a status line every SECONDS (default 30; 0: none).
        #[arg(long, value_name = "SECONDS")]
        status_every: Option<f64>,
    },
    /// Run a study: the product of a study file's axes over a base config, locally (as many
    /// runs at once as the cores allow) or as a Slurm array (--slurm), then its analyses
    /// (docs/study.md).
    Study {
        /// The study file (not needed with --collect).
        #[arg(required_unless_present = "collect")]
        study: Option<PathBuf>,
        /// The study directory.
        #[arg(long, required_unless_present = "collect")]
        out: Option<PathBuf>,
        /// Runs at once (default: as many as the cores, at most the runs); each gets
        /// --threads / jobs threads.
        #[arg(long)]
        jobs: Option<usize>,
        /// Write DIR/slurm/array.sbatch, collect.sbatch and submit.sh instead of running.
        #[arg(long, conflicts_with_all = ["task", "collect"])]
        slurm: bool,
        /// Run only run number N of the study (0-based; an array task), resumably.
        #[arg(long, value_name = "N", conflicts_with = "collect")]
        task: Option<usize>,
        /// Gather the runs' statuses and do the analyses of the study in DIR.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["study", "out"])]
        collect: Option<PathBuf>,
        /// Status lines of the runs in their logs every SECONDS (default 30; 0: none).
        #[arg(long, value_name = "SECONDS")]
        status_every: Option<f64>,
    },
    /// Print counts, moduli, time-step estimate and expected memory, without running.
    Info {
        config: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Evaluate one state (checkpoint, snapshot, LAMMPS data file or dump) with a config's model:
    /// each energy term, the wall pressure, the largest force.
    Energy {
        state: PathBuf,
        /// The model (default: the config.toml of the run the state belongs to).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Wall radius (default: the state's, else the config's wall.r_start).
        #[arg(long)]
        r_wall: Option<f64>,
        /// The frame of a LAMMPS dump to read (default: the last).
        #[arg(long)]
        step: Option<u64>,
        #[arg(long)]
        json: bool,
        /// Write the per-bead forces to this CSV file: id,fx,fy,fz (id = bead index + 1).
        #[arg(long, value_name = "FILE")]
        forces: Option<PathBuf>,
    },
    /// The ridge network of states (snapshot, checkpoint, LAMMPS data or dump, GSD) or of every
    /// snapshot of run directories: ridges.csv, vertices.csv, ridges.json, network.vtp/.gsd with
    /// facet and ridge labels, figures; for a run also series.csv (docs/ridges.md).
    Ridges {
        /// State files or run directories.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// The model (default: the config.toml of each input's run).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output directory (default: RUN/analysis/ridges for a run, STATE.ridges/ for a state).
        #[arg(long)]
        out: Option<PathBuf>,
        /// The frame of a dump or GSD file (default: the last).
        #[arg(long)]
        step: Option<u64>,
        /// Print the summaries as JSON.
        #[arg(long)]
        json: bool,
        /// Skip D2 (the void and wedged volumes, about 1 s per 62k-bead state).
        #[arg(long)]
        no_d2: bool,
        /// Skip the figures.
        #[arg(long)]
        no_figures: bool,
        /// Rounds of neighbour averaging of the curvature field.
        #[arg(long, default_value_t = RidgeOptions::default().smooth)]
        smooth: usize,
        /// Least depth (degrees) of a basin of the smoothed field that seeds a facet.
        #[arg(long, default_value_t = RidgeOptions::default().depth.to_degrees())]
        depth_deg: f64,
        /// Basins whose common boundary has a mean |angle| (degrees) below this merge.
        #[arg(long, default_value_t = RidgeOptions::default().merge_angle.to_degrees())]
        merge_deg: f64,
        /// Facets of fewer triangles join a neighbour.
        #[arg(long, default_value_t = RidgeOptions::default().min_facet)]
        min_facet: u32,
        /// A facet boundary is a ridge where its |angle| (degrees, mean over ±2 edges) reaches this.
        #[arg(long, default_value_t = RidgeOptions::default().ridge_angle.to_degrees())]
        ridge_deg: f64,
        /// Longest gap (lattice units) bridged inside a ridge or between two ridge ends.
        #[arg(long, default_value_t = RidgeOptions::default().max_gap)]
        max_gap: f64,
        /// Largest turn (degrees) between a ridge and its bridge or continuation.
        #[arg(long, default_value_t = RidgeOptions::default().max_turn.to_degrees())]
        max_turn_deg: f64,
        /// A ridge line turning by more than this (degrees) is split there.
        #[arg(long, default_value_t = RidgeOptions::default().kink_angle.to_degrees())]
        kink_deg: f64,
        /// Least mean |angle| (degrees) along a bridge between two ridge ends.
        #[arg(long, default_value_t = RidgeOptions::default().bridge_angle.to_degrees())]
        bridge_deg: f64,
        /// Shortest ridge kept (lattice units).
        #[arg(long, default_value_t = RidgeOptions::default().min_length)]
        min_length: f64,
        /// Half-width (lattice units) of the band whose energy is a ridge's.
        #[arg(long, default_value_t = RidgeOptions::default().band)]
        band: f64,
    },
    /// Analyse runs: D1, the corrected D2 with the void and wedged volumes, P* per snapshot
    /// (RUN_DIR/analysis/density.csv); the power law D ~ P*^s and α (fits.csv), the whole-range
    /// forms ranked by AICc (whole_range.csv), the work of the wall against the stored energy
    /// (work.csv, work_fit.csv, work_vs_r), the overlay figures d1_vs_pstar and d2_vs_pstar.
    Analyze {
        /// One or more run directories; their curves are overlaid in the figures.
        #[arg(required = true)]
        run_dirs: Vec<PathBuf>,
        /// Where the overlaid figures and the fit tables go (default: the first run's analysis/).
        #[arg(long, value_name = "DIR")]
        figures: Option<PathBuf>,
        /// The void's probe as a fraction of each snapshot's wall radius: the ball's outer
        /// envelope (default 0.35; docs/density.md).
        #[arg(long, value_name = "F", conflicts_with = "probe")]
        probe_fraction: Option<f64>,
        /// A fixed probe radius instead (lattice units): a probe of radius 1 also enters the
        /// ball's open pores.
        #[arg(long, value_name = "R")]
        probe: Option<f64>,
        /// Voxel edge of the void computation (default: min(h, r_p/4) for the envelope, h/4
        /// for a fixed probe).
        #[arg(long)]
        voxel: Option<f64>,
        /// Also the open pores a probe of this radius reaches from the wall (columns
        /// pore_volume, v_pore_frac, d2_pores; voxel h/4, with the corners).
        #[arg(long, value_name = "R")]
        pores: Option<f64>,
        /// Fit the power law over this P* range (LO:HI) instead of finding it.
        #[arg(long, value_name = "LO:HI")]
        fit_range: Option<String>,
        /// How the power-law window is found: `low`, the low-density power law above the start
        /// transient, where the local exponent has settled (default), or `widest`, the widest
        /// straight stretch (docs/density.md).
        #[arg(long, value_enum, default_value_t = WindowRule::Low)]
        window: WindowRule,
        /// Fit the whole-range forms over this P* range (default: from the power-law window's
        /// lower end to the highest P*).
        #[arg(long, value_name = "LO:HI")]
        whole_range: Option<String>,
        /// Also recompute every snapshot's void with half the voxel (analysis/voxel_check.csv).
        #[arg(long)]
        voxel_check: bool,
        /// Add the void's exact probe positions touching three beads (default with a fixed
        /// --probe; docs/density.md).
        #[arg(long, conflicts_with = "no_corners")]
        corners: bool,
        /// Leave them out (default for the envelope; faster by ≈ 0.2–0.35 s per 62k-bead
        /// snapshot below D1 = 0.3 with --probe 1, but the void converges more slowly with the
        /// voxel).
        #[arg(long)]
        no_corners: bool,
    },
    /// Export a config, or a state of a run, for another code.
    Export {
        #[command(subcommand)]
        target: ExportTarget,
    },
    /// Time steps of named standard states (--state) or of a config: bead-steps per second,
    /// time per phase (with output at the run's intervals unless --no-output), peak memory.
    Bench {
        /// A config to time (its initial sheet, or a state of --from); or use --state.
        #[arg(required_unless_present_any = ["state", "list"], conflicts_with_all = ["state", "list"])]
        config: Option<PathBuf>,
        /// Standard states or groups, comma-separated or repeated (see --list): flat-r30,
        /// flat-r60, flat-r130, flat-r260, crumpled-d0.1, crumpled-d0.3; size-series, standard,
        /// all. Each runs in its own child process (its peak RSS its own).
        #[arg(long, value_name = "NAME", value_delimiter = ',', num_args = 1..)]
        state: Vec<String>,
        /// List the standard states, groups and the cache directory.
        #[arg(long)]
        list: bool,
        #[arg(long, default_value_t = crumple::bench::DEFAULT_STEPS)]
        steps: u64,
        /// One JSON object per benchmark, one per line.
        #[arg(long)]
        json: bool,
        /// No thermo rows, snapshots or checkpoints (by default they are written at the run's
        /// intervals into a temporary directory and timed as the `output` phase).
        #[arg(long)]
        no_output: bool,
        /// Start from a state of this run directory (with the config's model) instead of the
        /// config's initial sheet.
        #[arg(long, value_name = "RUN_DIR", conflicts_with = "state")]
        from: Option<PathBuf>,
        /// The step of the snapshot or checkpoint in --from (default: the latest).
        #[arg(long, requires = "from")]
        step: Option<u64>,
        /// Run each state at each of these thread counts (default: --threads; 1,2 with --plot).
        #[arg(long, value_name = "T,...", value_delimiter = ',', requires = "state")]
        thread_counts: Vec<usize>,
        /// Write the scaling figure (time per bead-step against N, ±20% bands) to this PNG, with
        /// an SVG and a CSV of the data beside it.
        #[arg(long, value_name = "PNG", requires = "state")]
        plot: Option<PathBuf>,
        /// Measure in this process instead of a child process per state (peak RSS reset through
        /// /proc/self/clear_refs where the kernel allows).
        #[arg(long)]
        in_process: bool,
    },
}

#[derive(Subcommand)]
enum ExportTarget {
    /// A LAMMPS data file (data.lmp) and input script (in.crumple) running the same model.
    Lammps {
        config: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Overwrite an earlier export (data.lmp, in.crumple) in --out.
        #[arg(long)]
        force: bool,
        /// Export a state of this run directory instead of the initial sheet.
        #[arg(long, value_name = "RUN_DIR")]
        from: Option<PathBuf>,
        /// The step of the snapshot or checkpoint in --from (default: the latest).
        #[arg(long, requires = "from")]
        step: Option<u64>,
        /// End the script with `run 0`, dumping forces and printing the energy terms, instead of
        /// running the compression.
        #[arg(long)]
        evaluate: bool,
    },
}

/// The config of the run a state file belongs to (RUN/snapshots/X or RUN/checkpoints/X).
fn run_config_of(state: &Path) -> Result<PathBuf> {
    crumple::analysis::state::run_config_of(state).ok_or_else(|| {
        anyhow::anyhow!(
            "{}: no --config given and no config.toml of its run beside it (or one level up from snapshots/ or checkpoints/)",
            state.display()
        )
    })
}

fn write_forces(path: &Path, f: &[crumple::Vec3]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["id", "fx", "fy", "fz"])?;
    for (i, v) in f.iter().enumerate() {
        w.serialize((i + 1, v.x, v.y, v.z))?;
    }
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
    crumple::io::write_atomic(path, &bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// An option in seconds as a duration.
fn seconds(name: &str, s: Option<f64>) -> Result<Option<std::time::Duration>> {
    s.map(|s| {
        anyhow::ensure!(
            s >= 0.0 && s.is_finite(),
            "{name} = {s}: must be a number of seconds ≥ 0"
        );
        Ok(std::time::Duration::from_secs_f64(s))
    })
    .transpose()
}

/// The --threads given, if any (the study shares them out among its runs).
fn threads_given() -> Option<usize> {
    THREADS.get().copied().flatten()
}

static THREADS: std::sync::OnceLock<Option<usize>> = std::sync::OnceLock::new();

fn main() -> ExitCode {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("CRUMPLE_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .init();
    match real_main(cli) {
        Ok(text) => {
            use std::io::Write;
            let _ = std::io::stdout().write_all(text.as_bytes());
            ExitCode::SUCCESS
        }
        Err(e) => {
            // A run stopped by SIGTERM or SIGINT wrote its checkpoint: 128 + the signal.
            let interrupted = e.chain().any(|c| {
                matches!(
                    c.downcast_ref::<crumple::run::RunError>(),
                    Some(crumple::run::RunError::Interrupted { .. })
                ) || c.downcast_ref::<crumple::study::Interrupted>().is_some()
            });
            match crumple::batch::Signals::last().filter(|_| interrupted) {
                Some(sig) => {
                    eprintln!("{}", error_text(&e));
                    ExitCode::from(crumple::batch::exit_status(sig))
                }
                None => {
                    eprintln!("error: {}", error_text(&e));
                    ExitCode::from(2)
                }
            }
        }
    }
}

/// The error and its causes joined by ": ", each cause left out when the text before it
/// already holds it (a message that embeds its source would otherwise print an OS error twice).
fn error_text(e: &anyhow::Error) -> String {
    let mut s = e.to_string();
    for c in e.chain().skip(1) {
        let c = c.to_string();
        if !s.contains(&c) {
            s.push_str(": ");
            s.push_str(&c);
        }
    }
    s
}

/// Runs the command; returns what it prints on stdout (written by `main`, so that a closed pipe,
/// as in `crumple info X | head -1`, is not an error).
fn real_main(cli: Cli) -> Result<String> {
    let mut pool = rayon::ThreadPoolBuilder::new();
    let _ = THREADS.set(cli.threads);
    if let Some(n) = cli.threads {
        anyhow::ensure!(n >= 1, "--threads = 0: must be ≥ 1");
        pool = pool.num_threads(n);
    }
    // Run the whole command on a pool thread, so that the many short parallel loops of a step
    // start from a worker (no cross-thread injection and wake-up per loop).
    pool.build()?.install(|| command(cli.command))
}

fn command(command: Command) -> Result<String> {
    let mut text = String::new();
    match command {
        Command::Run {
            config,
            out,
            resume,
            force,
            quiet,
            sets,
            resume_or_start,
            status_every,
        } => {
            use crumple::batch::{run_batch, Mode, Outcome};
            let sets = sets
                .iter()
                .map(|s| crumple::overrides::Set::parse(s))
                .collect::<Result<Vec<_>, _>>()?;
            let (cfg, dir, mode) = match (config, out, resume) {
                (_, _, Some(dir)) => (read_config(&dir.join("config.toml"))?, dir, Mode::Resume),
                (Some(c), Some(o), None) => (
                    crumple::overrides::read_resolved_with(&c, &sets)?,
                    o,
                    if resume_or_start {
                        Mode::ResumeOrStart
                    } else {
                        Mode::New { force }
                    },
                ),
                (Some(_), None, None) => anyhow::bail!("--out DIR is required for a new run"),
                (None, _, None) => anyhow::bail!("give a CONFIG file (or --resume DIR)"),
            };
            let every = seconds("--status-every", status_every)?;
            match run_batch(&cfg, &dir, mode, quiet, every)? {
                Outcome::Ran(s) => {
                    let _ = writeln!(text,
                        "finished: {} steps, {} beads, R = {:.4}, D1 = {:.4}, P* = {:.4e}, {:.1} s ({:.3e} bead-steps/s) -> {}",
                        s.steps, s.beads, s.r_wall, s.d1, s.p_star, s.seconds, s.bead_steps_per_s, dir.display()
                    );
                }
                Outcome::AlreadyFinished { step } => {
                    let _ = writeln!(
                        text,
                        "{} holds this config's run, finished at step {step}: nothing to do",
                        dir.display()
                    );
                }
            }
        }
        Command::Study {
            study,
            out,
            jobs,
            slurm,
            task,
            collect,
            status_every,
        } => {
            use crumple::study;
            let every = seconds("--status-every", status_every)?;
            let exe = std::env::current_exe().context("cannot find the crumple binary")?;
            text = match (collect, study, out) {
                (Some(dir), _, _) => study::collect(&dir)?,
                (None, Some(file), Some(dir)) => {
                    let plan = study::Study::load(&file, &dir)?;
                    match (slurm, task) {
                        (true, _) => study::slurm::write(&plan, &exe)?,
                        (false, Some(n)) => study::run_task(&plan, n, every)?,
                        (false, None) => study::local::run_all(
                            &plan,
                            &study::local::Options {
                                exe,
                                jobs,
                                threads: threads_given(),
                                status_every: every,
                            },
                        )?,
                    }
                }
                _ => anyhow::bail!("give STUDY.toml --out DIR, or --collect DIR"),
            };
        }
        Command::Info { config, json } => {
            let cfg = read_config(&config)?;
            let i = describe(&cfg);
            if json {
                let _ = writeln!(text, "{}", serde_json::to_string_pretty(&i)?);
            } else {
                let m = i.moduli;
                let _ = writeln!(
                    text,
                    "beads {}  bonds {}  triangles {}  hinges {} ({} blocks)",
                    i.beads, i.bonds, i.triangles, i.hinges, i.hinge_blocks
                );
                let _ = writeln!(
                    text,
                    "continuum moduli: k_B = {:.6}  k_S = {:.6}  Y = k_S/h = {:.6}",
                    m.k_bend, m.k_stretch, m.young_3d
                );
                let _ = writeln!(
                    text,
                    "lattice constants: kappa~ = {:.6} (bending)  k = {:.6} (springs)",
                    m.kappa_lattice, m.k_lattice
                );
                let _ = writeln!(
                    text,
                    "WCA epsilon = {:.6}  wall epsilon = {:.6}",
                    i.epsilon, i.wall_epsilon
                );
                let _ = writeln!(text, "dt = {:.6}  stability estimate dt_max = {:.6} (flat-sheet springs alone: 2/sqrt(6k) = {:.6})", i.dt, i.dt_max, i.dt_max_flat_springs);
                if let Some((every, omega_dt)) = i.adaptive {
                    let _ = writeln!(text, "adaptive dt: at most {:.6}, every {every} steps min(dt, {omega_dt}/sqrt(lambda)) with lambda the sheet's 6k plus the stiffest bead's contacts", i.dt);
                }
                let _ = writeln!(
                    text,
                    "wall: R_start = {:.4} (D1 = {:.3e})  stop radius = {}",
                    i.r_start,
                    i.d1_start,
                    i.stop_radius.map_or("by P*".into(), |r| format!("{r:.4}"))
                );
                let _ = writeln!(
                    text,
                    "estimated steps: {}{}{}",
                    i.estimated_steps
                        .map_or("unknown (P* stop)".into(), |s| s.to_string()),
                    i.approach_max_steps.map_or(String::new(), |a| format!(
                        " for the levels, plus the approach to the first target (at most {a} at the wall's speed limit)"
                    )),
                    if i.adaptive.is_some() {
                        " at the largest dt (more as the adaptive dt falls)"
                    } else {
                        ""
                    }
                );
                let _ = writeln!(
                    text,
                    "expected memory: {:.1} MiB ({:.0} bytes/bead)",
                    i.expected_memory_bytes as f64 / 1048576.0,
                    i.expected_memory_bytes as f64 / i.beads as f64
                );
            }
        }
        Command::Energy {
            state,
            config,
            r_wall,
            step,
            json,
            forces,
        } => {
            let cfg_path = match config {
                Some(c) => c,
                None => run_config_of(&state)?,
            };
            let cfg = read_config(&cfg_path)?;
            let loaded = load_state(&state, step)?;
            let ev = evaluate(&cfg, &loaded, r_wall, &state)?;
            if let Some(path) = &forces {
                write_forces(path, &ev.forces)?;
            }
            if json {
                let _ = writeln!(text, "{}", serde_json::to_string_pretty(&ev)?);
            } else {
                let _ = writeln!(
                    text,
                    "{} ({:?}), step {}, {} beads, model of {}{}",
                    state.display(),
                    ev.source,
                    ev.step,
                    ev.beads,
                    cfg_path.display(),
                    match ev.same_model {
                        Some(false) => " (the state was written with a different model)",
                        _ => "",
                    }
                );
                for (k, v) in [
                    ("e_stretch", ev.e_stretch),
                    ("e_bend", ev.e_bend),
                    ("e_wca", ev.e_wca),
                    ("e_wall", ev.e_wall),
                    ("e_barrier", ev.e_barrier),
                    ("e_potential", ev.e_potential),
                ] {
                    let _ = writeln!(text, "{k:<12} {v:.12e}");
                }
                let _ = writeln!(
                    text,
                    "r_wall {:.6}  D1 {:.6}  pressure {:.6e}  P* {:.6e}",
                    ev.r_wall, ev.d1, ev.pressure, ev.p_star
                );
                let _ = writeln!(
                    text,
                    "largest force {:.6e} on bead {} (id {})",
                    ev.max_force,
                    ev.max_force_bead,
                    ev.max_force_bead + 1
                );
                if let Some(p) = &forces {
                    let _ = writeln!(text, "forces -> {}", p.display());
                }
            }
        }
        Command::Ridges {
            inputs,
            config,
            out,
            step,
            json,
            no_d2,
            no_figures,
            smooth,
            depth_deg,
            merge_deg,
            min_facet,
            ridge_deg,
            max_gap,
            max_turn_deg,
            kink_deg,
            bridge_deg,
            min_length,
            band,
        } => {
            use crumple::analysis::ridges::report::{ridges, RidgesRequest};
            let options = RidgeOptions {
                smooth,
                depth: depth_deg.to_radians(),
                merge_angle: merge_deg.to_radians(),
                min_facet,
                ridge_angle: ridge_deg.to_radians(),
                max_gap,
                max_turn: max_turn_deg.to_radians(),
                kink_angle: kink_deg.to_radians(),
                bridge_angle: bridge_deg.to_radians(),
                min_length,
                band,
            };
            let (t, summaries) = ridges(&RidgesRequest {
                inputs,
                config,
                out,
                step,
                options,
                d2: !no_d2,
                figures: !no_figures,
            })?;
            text = if json {
                format!("{}\n", serde_json::to_string_pretty(&summaries)?)
            } else {
                t
            };
        }
        Command::Analyze {
            run_dirs,
            figures,
            probe_fraction,
            probe,
            voxel,
            pores,
            fit_range,
            window,
            whole_range,
            voxel_check,
            corners,
            no_corners,
        } => {
            use crumple::analysis::density::Probe;
            use crumple::analysis::report::{analyze, parse_range, AnalyzeOptions};
            let region = match &fit_range {
                None => match window {
                    WindowRule::Low => crumple::analysis::fit::Region::low(),
                    WindowRule::Widest => crumple::analysis::fit::Region::Auto { tol: 0.03 },
                },
                Some(r) => {
                    let (lo, hi) = parse_range("--fit-range", r)?;
                    crumple::analysis::fit::Region::Given { lo, hi }
                }
            };
            let whole_range = whole_range
                .as_deref()
                .map(|r| parse_range("--whole-range", r))
                .transpose()?;
            text = analyze(&AnalyzeOptions {
                run_dirs,
                figures,
                probe: match (probe, probe_fraction) {
                    (Some(r), _) => {
                        anyhow::ensure!(r > 0.0 && r.is_finite(), "--probe = {r}: must be > 0");
                        Some(Probe::Absolute(r))
                    }
                    (None, Some(f)) => {
                        anyhow::ensure!(
                            f > 0.0 && f < 1.0,
                            "--probe-fraction = {f}: must lie in (0, 1) (a fraction of the wall radius)"
                        );
                        Some(Probe::Relative(f))
                    }
                    (None, None) => None,
                },
                voxel,
                pores,
                region,
                whole_range,
                voxel_check,
                corners: (corners || no_corners).then_some(corners),
                boots: 1000,
            })?;
        }
        Command::Export {
            target:
                ExportTarget::Lammps {
                    config,
                    out,
                    force,
                    from,
                    step,
                    evaluate,
                },
        } => {
            const FILES: [&str; 2] = ["data.lmp", "in.crumple"];
            let found: Vec<&str> = FILES.into_iter().filter(|f| out.join(f).exists()).collect();
            anyhow::ensure!(
                force || found.is_empty(),
                "{} already holds an export ({}); pass --force to overwrite it, or choose another --out",
                out.display(),
                found.join(", ")
            );
            let cfg = read_config(&config)?;
            let sim = Simulation::new(&cfg)?;
            let (x, v, theta_p, r_wall, at_step, what) = match &from {
                Some(dir) => {
                    let path = find_state(dir, step)?;
                    let s = load_state(&path, None)?;
                    anyhow::ensure!(
                        s.x.len() == sim.sys.beads(),
                        "{}: {} beads, the config's sheet has {}",
                        path.display(),
                        s.x.len(),
                        sim.sys.beads()
                    );
                    if s.config_hash.is_some_and(|h| h != sim.cfg.physics_hash()) {
                        tracing::warn!("{} was written with a different model than {}; exporting it with the latter", path.display(), config.display());
                    }
                    let tp = s.theta_p.clone().unwrap_or_default();
                    anyhow::ensure!(
                        tp.is_empty() || tp.len() == sim.sys.sheet.topology.hinges.len(),
                        "{}: plastic state does not match the sheet",
                        path.display()
                    );
                    let v =
                        s.v.clone()
                            .unwrap_or_else(|| vec![crumple::Vec3::ZERO; s.x.len()]);
                    (
                        s.x,
                        v,
                        tp,
                        s.r_wall.unwrap_or(sim.pstate.radius),
                        s.step,
                        path.display().to_string(),
                    )
                }
                None => (
                    sim.sys.x.clone(),
                    sim.sys.v.clone(),
                    sim.sys.model.bending.theta_p.clone(),
                    sim.pstate.radius,
                    0,
                    "the initial sheet".to_string(),
                ),
            };
            let e = Export {
                cfg: &sim.cfg,
                topo: &sim.sys.sheet.topology,
                x: &x,
                v: &v,
                theta_p: &theta_p,
                r_wall,
                step: at_step,
            };
            std::fs::create_dir_all(&out)
                .with_context(|| format!("cannot create {}", out.display()))?;
            let finish = if evaluate {
                Finish::Evaluate {
                    forces: "forces.dump",
                }
            } else {
                Finish::Compress
            };
            for (name, body) in [
                (FILES[0], e.data_file()),
                (FILES[1], e.input_script(FILES[0], finish)),
            ] {
                let p = out.join(name);
                crumple::io::write_atomic(&p, body.as_bytes())
                    .with_context(|| format!("cannot write {}", p.display()))?;
            }
            let _ = writeln!(
                text,
                "exported {what} (step {at_step}, {} beads, r_wall {r_wall:.4}) -> {}/data.lmp, {}/in.crumple; run: cd {} && lmp -in in.crumple",
                x.len(),
                out.display(),
                out.display(),
                out.display()
            );
        }
        Command::Bench {
            config,
            state,
            list,
            steps,
            json,
            no_output,
            from,
            step,
            mut thread_counts,
            plot,
            in_process,
        } => {
            use crumple::bench;
            if list {
                return Ok(bench::list());
            }
            let opts = bench::BenchOptions {
                steps,
                output: !no_output,
            };
            let results = match config {
                Some(config) => {
                    if !thread_counts.is_empty() {
                        anyhow::bail!(
                            "--thread-counts runs the named states (--state) in child processes; with a CONFIG, run once per count with --threads T"
                        );
                    }
                    let cfg = read_config(&config)?;
                    let from = match &from {
                        Some(dir) => Some(find_state(dir, step)?),
                        None => None,
                    };
                    let label = config.display().to_string();
                    vec![bench::bench_config_here(
                        &cfg,
                        &label,
                        from.as_deref(),
                        &opts,
                    )?]
                }
                None => {
                    if plot.is_some() && thread_counts.is_empty() && !in_process {
                        thread_counts = vec![1, 2];
                    }
                    let req = bench::Request {
                        states: bench::expand(&state)?,
                        thread_counts,
                        opts,
                        in_process,
                        exe: std::env::current_exe().context("cannot find the crumple binary")?,
                        cache: bench::cache_root(),
                    };
                    bench::execute(&req)?
                }
            };
            for r in &results {
                if json {
                    let _ = writeln!(text, "{}", serde_json::to_string(r)?);
                }
            }
            if !json {
                text.push_str(&bench::table(&results));
            }
            if let Some(png) = &plot {
                let stem = png.with_extension("");
                bench::write_scaling_plot(&stem, &results)?;
                let msg = format!("scaling figure -> {}.png, .svg, .csv", stem.display());
                if json {
                    eprintln!("{msg}");
                } else {
                    let _ = writeln!(text, "{msg}");
                }
            }
        }
    }
    Ok(text)
}
