//! The `crumple` command: a thin layer over the library.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use crumple::config::Config;
use crumple::run::{describe, run, RunOptions, Simulation};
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
        #[arg(long)]
        force: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Print counts, moduli, time-step estimate and expected memory, without running.
    Info {
        config: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Time the first steps of a config (no output): bead-steps per second and peak memory.
    Bench {
        config: PathBuf,
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        #[arg(long)]
        json: bool,
    },
}

fn read_config(path: &Path) -> Result<Config> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let cfg = Config::from_toml(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    cfg.resolve()
        .map_err(|e| anyhow::anyhow!("{}: config error: {e}", path.display()))
}

fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("CRUMPLE_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .with_target(false)
        .init();
    match real_main(cli) {
        Ok(text) => {
            use std::io::Write;
            let _ = std::io::stdout().write_all(text.as_bytes());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// Runs the command; returns what it prints on stdout (written by `main`, so that a closed pipe,
/// as in `crumple info X | head -1`, is not an error).
fn real_main(cli: Cli) -> Result<String> {
    let mut pool = rayon::ThreadPoolBuilder::new();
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
        } => {
            let opts = RunOptions {
                progress: !quiet,
                force,
            };
            let (cfg, dir, resuming) = match (config, out, resume) {
                (_, _, Some(dir)) => (read_config(&dir.join("config.toml"))?, dir, true),
                (Some(c), Some(o), None) => (read_config(&c)?, o, false),
                (Some(_), None, None) => anyhow::bail!("--out DIR is required for a new run"),
                (None, _, None) => anyhow::bail!("give a CONFIG file (or --resume DIR)"),
            };
            let s = run(&cfg, &dir, resuming, &opts)?;
            let _ = writeln!(text,
                "finished: {} steps, {} beads, R = {:.4}, D1 = {:.4}, P* = {:.4e}, {:.1} s ({:.3e} bead-steps/s) -> {}",
                s.steps, s.beads, s.r_wall, s.d1, s.p_star, s.seconds, s.bead_steps_per_s, dir.display()
            );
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
                    "beads {}  bonds {}  triangles {}  hinges {} ({} colours)",
                    i.beads, i.bonds, i.triangles, i.hinges, i.hinge_colors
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
                let _ = writeln!(
                    text,
                    "wall: R_start = {:.4} (D1 = {:.3e})  stop radius = {}",
                    i.r_start,
                    i.d1_start,
                    i.stop_radius.map_or("by P*".into(), |r| format!("{r:.4}"))
                );
                let _ = writeln!(
                    text,
                    "estimated steps: {}",
                    i.estimated_steps
                        .map_or("unknown (P* stop)".into(), |s| s.to_string())
                );
                let _ = writeln!(
                    text,
                    "expected memory: {:.1} MiB ({:.0} bytes/bead)",
                    i.expected_memory_bytes as f64 / 1048576.0,
                    i.expected_memory_bytes as f64 / i.beads as f64
                );
            }
        }
        Command::Bench {
            config,
            steps,
            json,
        } => {
            let cfg = read_config(&config)?;
            let mut sim = Simulation::new(&cfg)?;
            let t0 = std::time::Instant::now();
            for _ in 0..steps {
                sim.step().map_err(|f| sim.diverged(f))?;
            }
            let secs = t0.elapsed().as_secs_f64();
            let n = sim.sys.beads();
            let rate = n as f64 * steps as f64 / secs;
            let threads = rayon::current_num_threads();
            let rss = peak_rss_bytes();
            if json {
                let _ = writeln!(
                    text,
                    "{}",
                    serde_json::json!({
                        "state": config.display().to_string(), "beads": n, "threads": threads,
                        "steps": steps, "seconds": secs, "bead_steps_per_s": rate,
                        "s_per_bead_step": 1.0 / rate, "peak_rss_bytes": rss,
                        "nlist_builds": sim.sys.model.wca.nlist.builds,
                    })
                );
            } else {
                let _ = writeln!(
                    text,
                    "state {}  beads {n}  threads {threads}  steps {steps}",
                    config.display()
                );
                let _ = writeln!(text, "{rate:.4e} bead-steps/s ({:.3e} s per bead-step), {secs:.2} s, {} neighbour builds", 1.0 / rate, sim.sys.model.wca.nlist.builds);
                let _ = writeln!(
                    text,
                    "peak RSS {}",
                    rss.map_or("unknown".into(), |b| format!(
                        "{:.1} MiB ({:.0} bytes/bead)",
                        b as f64 / 1048576.0,
                        b as f64 / n as f64
                    ))
                );
            }
        }
    }
    Ok(text)
}
