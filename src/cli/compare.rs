//! `mini-decision compare`: the article's comparison as a sweep of
//! `mini-decision train` runs, one directory each, then aggregated.
//!
//! Each run is a child process of this same binary running `train`, so a
//! run here is byte for byte what a scheduler running that `train` line
//! would make, runs share no state (burn's autodiff graph registry is
//! process-global), and `--jobs` cannot change a run's numbers.

use super::{ModelArgs, SimWorldArgs};
use anyhow::{Context, Result, bail, ensure};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use mini_decision::compare::report::Report;
use mini_decision::compare::runs::{RunState, Sweep, check_run};
use mini_decision::compare::{AlgoStats, aggregate};
use mini_decision::env::DEFAULT_MAX_STEPS;
use mini_decision::learn::algo::Algo;
use mini_decision::learn::run::RunSpec;
use sha2::{Digest, Sha256};
use std::collections::VecDeque;
use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[derive(Args)]
pub struct CompareArgs {
    /// `all`, or a comma-separated list (dqn,ddqn,...).
    #[arg(long, default_value = "all")]
    algos: String,
    /// Runs per algorithm, seeds 0 .. runs - 1.
    #[arg(long, default_value_t = 10)]
    runs: u32,
    #[arg(long, default_value_t = 100)]
    episodes: u32,
    #[arg(long, default_value_t = DEFAULT_MAX_STEPS)]
    max_steps: u32,
    /// The sweep's directory: OUT/<algo>/seed-<k>/ per run, then the table,
    /// results.json and figures. Finished runs there are kept.
    #[arg(long, required_unless_present = "aggregate_only")]
    out: Option<PathBuf>,
    /// Training runs at a time (each a `train` child process).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Write OUT/sweep.yaml and OUT/commands.txt (one `train` line per run
    /// still to do, for a job scheduler) and train nothing.
    #[arg(long, conflicts_with = "aggregate_only")]
    plan: bool,
    /// Only aggregate the sweep in DIR (runs made elsewhere); fails, listing
    /// them, if any run is missing or unfinished.
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with_all = ["out", "algos", "runs", "episodes", "max_steps", "jobs"]
    )]
    aggregate_only: Option<PathBuf>,
    /// With --aggregate-only: aggregate the algorithms whose runs are all
    /// finished and list the others, instead of failing.
    #[arg(long, requires = "aggregate_only")]
    partial: bool,
    /// TrueType font for the figures (default: $MINI_DECISION_FONT, then
    /// DejaVu Sans or similar from the system).
    #[arg(long, value_name = "FILE")]
    font: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    world: SimWorldArgs,
}

/// `all` or a list, deduplicated, in `Algo::ALL` order (legends and tables
/// follow it).
fn parse_algos(s: &str) -> Result<Vec<Algo>> {
    if s.trim() == "all" {
        return Ok(Algo::ALL.to_vec());
    }
    let mut chosen = Vec::new();
    for name in s.split(',').filter(|n| !n.trim().is_empty()) {
        chosen.push(name.parse::<Algo>()?);
    }
    ensure!(!chosen.is_empty(), "--algos names no algorithm");
    Ok(Algo::ALL
        .into_iter()
        .filter(|a| chosen.contains(a))
        .collect())
}

fn sha256_json(value: &impl serde::Serialize) -> String {
    let bytes = serde_json::to_vec(value).expect("configuration serialises");
    Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

pub fn run(args: &CompareArgs) -> Result<()> {
    if let Some(dir) = &args.aggregate_only {
        let sweep = Sweep::load(dir)?.with_context(|| {
            format!(
                "{} has no sweep.yaml: start the sweep with `compare --out` (or `--plan`)",
                dir.display()
            )
        })?;
        return aggregate_dir(&sweep, dir, args, None);
    }
    let out = args.out.as_ref().expect("clap requires --out");
    ensure!(args.runs >= 1, "--runs must be at least 1");
    ensure!(args.episodes >= 1, "--episodes must be at least 1");
    ensure!(args.max_steps >= 1, "--max-steps must be at least 1");
    ensure!(args.jobs >= 1, "--jobs must be at least 1");
    let model = args.model.load()?;
    let sim = args.world.load(&model)?;
    let sweep = Sweep {
        algos: parse_algos(&args.algos)?,
        runs: args.runs,
        episodes: args.episodes,
        max_steps: args.max_steps,
        model_config_sha256: model.config_sha256().to_string(),
        sim_config_sha256: sha256_json(&sim),
    };
    match Sweep::load(out)? {
        Some(there) => there.ensure_same(&sweep, out)?,
        None => sweep.save(out)?,
    }

    // Seed-major order: an interrupted sweep has every algorithm equally far.
    let mut pending = VecDeque::new();
    let mut done = 0;
    for seed in sweep.seeds() {
        for &algo in &sweep.algos {
            let spec = sweep.run_spec(out, algo, seed);
            match check_run(&sweep, &spec) {
                RunState::Finished(_) => done += 1,
                RunState::Missing => pending.push_back(spec),
                RunState::Incomplete(why) => {
                    if !args.plan {
                        let aside = move_aside(out, &spec)?;
                        eprintln!(
                            "{} seed {seed}: {why}; moved to {} and training it again",
                            algo.name(),
                            aside.display()
                        );
                    } else {
                        eprintln!("{} seed {seed}: {why}", algo.name());
                    }
                    pending.push_back(spec);
                }
            }
        }
    }
    if args.plan {
        return write_plan(out, &pending, args, done);
    }
    let total = done + pending.len();
    if done > 0 {
        eprintln!(
            "{done} of {total} runs already finished in {}; training {} with --jobs {}",
            out.display(),
            pending.len(),
            args.jobs
        );
    }
    let trained = pending.len();
    let start = Instant::now();
    let outcome = run_all(pending, args, out, &sweep, done, total)?;
    let wall = start.elapsed().as_secs_f64();
    if !outcome.failed.is_empty() || outcome.left > 0 {
        let mut msg = format!(
            "the sweep in {} is not finished: {} runs left",
            out.display(),
            outcome.left + outcome.failed.len()
        );
        for f in &outcome.failed {
            msg.push_str(&format!("\n  {f}"));
        }
        msg.push_str("\nrun the same command again to resume");
        bail!(msg);
    }
    aggregate_dir(&sweep, out, args, Some((wall, trained, args.jobs)))
}

/// Renames an unfinished run directory out of the sweep's way, keeping it.
fn move_aside(out: &Path, spec: &RunSpec) -> Result<PathBuf> {
    let aside_root = out.join("aside");
    fs::create_dir_all(&aside_root)
        .with_context(|| format!("creating {}", aside_root.display()))?;
    let base = format!("{}-seed-{}", spec.algo.name(), spec.seed);
    let aside = (1..)
        .map(|n| aside_root.join(format!("{base}.{n}")))
        .find(|p| !p.exists())
        .expect("a free name");
    fs::rename(&spec.out, &aside)
        .with_context(|| format!("moving {} to {}", spec.out.display(), aside.display()))?;
    Ok(aside)
}

/// The `train` arguments of one run; `--model-config`/`--sim-config` pass on.
fn train_args(spec: &RunSpec, args: &CompareArgs) -> Vec<String> {
    let mut a: Vec<String> = vec![
        "train".into(),
        "--algo".into(),
        spec.algo.name().into(),
        "--seed".into(),
        spec.seed.to_string(),
        "--episodes".into(),
        spec.episodes.to_string(),
        "--max-steps".into(),
        spec.max_steps.to_string(),
        "--out".into(),
        spec.out.display().to_string(),
    ];
    if let Some(p) = &args.model.model_config {
        a.extend(["--model-config".into(), p.display().to_string()]);
    }
    if let Some(p) = &args.world.sim_config {
        a.extend(["--sim-config".into(), p.display().to_string()]);
    }
    a
}

fn write_plan(
    out: &Path,
    pending: &VecDeque<RunSpec>,
    args: &CompareArgs,
    done: usize,
) -> Result<()> {
    let lines: String = pending
        .iter()
        .map(|spec| format!("mini-decision {}\n", train_args(spec, args).join(" ")))
        .collect();
    let path = out.join("commands.txt");
    mini_decision::learn::run::write_atomic(&path, lines.as_bytes())?;
    println!(
        "{}: {} train commands ({done} runs already finished); afterwards: \
         mini-decision compare --aggregate-only {}",
        path.display(),
        pending.len(),
        out.display()
    );
    Ok(())
}

struct Outcome {
    /// Runs not started or stopped by Ctrl-C.
    left: usize,
    /// Runs that failed, with where to look.
    failed: Vec<String>,
}

struct Running {
    spec: RunSpec,
    child: Child,
    log: PathBuf,
    started: Instant,
}

fn run_all(
    mut pending: VecDeque<RunSpec>,
    args: &CompareArgs,
    out: &Path,
    sweep: &Sweep,
    mut done: usize,
    total: usize,
) -> Result<Outcome> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let exe = std::env::current_exe().context("finding this program to run `train`")?;
    let logs = out.join("logs");
    fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;

    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("compare [{elapsed_precise}] {bar:30} {pos}/{len} runs")
            .expect("valid template"),
    );
    bar.set_position(done as u64);
    let mut running: Vec<Running> = Vec::new();
    let mut failed = Vec::new();
    let mut left = 0;
    let mut forwarded = false;
    loop {
        let stopping = stop.load(Ordering::Relaxed);
        if stopping && !forwarded {
            // A terminal's Ctrl-C reaches the children too; a signal sent to
            // this process alone is passed on, so each run ends cleanly.
            for r in &running {
                interrupt(&r.child);
            }
            forwarded = true;
        }
        while !stopping && running.len() < args.jobs {
            let Some(spec) = pending.pop_front() else {
                break;
            };
            let log = logs.join(format!("{}-seed-{}.log", spec.algo.name(), spec.seed));
            let file = File::create(&log).with_context(|| format!("creating {}", log.display()))?;
            let child = Command::new(&exe)
                .args(train_args(&spec, args))
                .stdin(Stdio::null())
                .stdout(file.try_clone()?)
                .stderr(file)
                .spawn()
                .with_context(|| format!("starting {}", exe.display()))?;
            running.push(Running {
                spec,
                child,
                log,
                started: Instant::now(),
            });
        }
        if running.is_empty() {
            break;
        }
        let mut i = 0;
        while i < running.len() {
            let Some(status) = running[i].child.try_wait()? else {
                i += 1;
                continue;
            };
            let r = running.swap_remove(i);
            let name = format!("{} seed {}", r.spec.algo.name(), r.spec.seed);
            let secs = r.started.elapsed().as_secs_f64();
            match (status.success(), check_run(sweep, &r.spec)) {
                (true, RunState::Finished(data)) => {
                    done += 1;
                    bar.set_position(done as u64);
                    let tail = &data.episodes[data.episodes.len().saturating_sub(10)..];
                    let reward = tail.iter().map(|e| e[0]).sum::<f64>() / tail.len() as f64;
                    bar.suspend(|| {
                        eprintln!(
                            "[{done}/{total}] {name}: {} episodes in {:.1} s (train's own clock {:.1} s), last-10 reward {reward:.1}",
                            data.episodes.len(),
                            secs,
                            data.wall_s
                        )
                    });
                }
                (true, state) if stopping => {
                    left += 1;
                    let why = match state {
                        RunState::Incomplete(w) => w,
                        _ => "no output".into(),
                    };
                    bar.suspend(|| eprintln!("{name}: stopped ({why})"));
                }
                (ok, state) => {
                    let why = match (ok, state) {
                        (false, _) => format!("train exited with {status}"),
                        (true, RunState::Incomplete(w)) => w,
                        (true, _) => "no output".into(),
                    };
                    let line = format!("{name}: {why} (log: {})", r.log.display());
                    bar.suspend(|| eprintln!("{line}"));
                    if stopping {
                        left += 1;
                    } else {
                        failed.push(line);
                    }
                }
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    bar.finish_and_clear();
    left += pending.len();
    Ok(Outcome { left, failed })
}

#[cfg(unix)]
fn interrupt(child: &Child) {
    // SAFETY: kill(2) on our own child's pid with a valid signal number.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGINT);
    }
}

#[cfg(not(unix))]
fn interrupt(_child: &Child) {
    // Windows delivers Ctrl-C to the whole console group already.
}

fn aggregate_dir(
    sweep: &Sweep,
    out: &Path,
    args: &CompareArgs,
    trained: Option<(f64, usize, usize)>,
) -> Result<()> {
    let mut stats: Vec<(Algo, AlgoStats)> = Vec::new();
    let mut left_out: Vec<(Algo, String)> = Vec::new();
    let mut problems = Vec::new();
    for &algo in &sweep.algos {
        let mut runs = Vec::new();
        let mut bad = Vec::new();
        for seed in sweep.seeds() {
            let spec = sweep.run_spec(out, algo, seed);
            match check_run(sweep, &spec) {
                RunState::Finished(data) => runs.push(data),
                RunState::Missing => bad.push(format!("{}: missing", spec.out.display())),
                RunState::Incomplete(why) => bad.push(format!("{}: {why}", spec.out.display())),
            }
        }
        if bad.is_empty() {
            stats.push((algo, aggregate(&runs)?));
        } else {
            left_out.push((
                algo,
                format!("{} of {} runs missing or unfinished", bad.len(), sweep.runs),
            ));
            problems.extend(bad);
        }
    }
    if !problems.is_empty() {
        let listing = problems.join("\n  ");
        if !args.partial || stats.is_empty() {
            bail!(
                "{} of the sweep's runs are not finished; nothing aggregated:\n  {listing}\n\
                 (`compare` with the sweep's parameters trains them; `--partial` aggregates \
                 the complete algorithms only)",
                problems.len()
            );
        }
        eprintln!(
            "WARNING: left out {} (not every run finished or of this sweep):\n  {listing}",
            left_out
                .iter()
                .map(|(a, _)| a.name())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let report = Report {
        sweep,
        out,
        stats,
        left_out,
        trained,
    };
    report.write(args.font.as_deref())?;
    println!(
        "{}: table.md, results.json, fig5_reward.png, fig6_steps.png, fig7_physiological.png, fig8_social.png",
        out.display()
    );
    print!("{}", report.table_md());
    Ok(())
}
