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
use mini_decision::compare::baselines;
use mini_decision::compare::report::Report;
use mini_decision::compare::runs::{RunState, Sweep, check_run};
use mini_decision::compare::{AlgoStats, aggregate};
use mini_decision::env::DEFAULT_MAX_STEPS;
use mini_decision::learn::algo::Algo;
use mini_decision::learn::run::{RunSpec, write_atomic};
use mini_decision::policy::Baseline;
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
    /// Reference policies played over the sweep's episodes (seeds 0, 1, ...)
    /// and drawn beside the algorithms: a comma-separated list of `sim`
    /// baselines, or `none`. Each is OUT/baselines/<name>.json, kept once made.
    #[arg(long, default_value = baselines::DEFAULT, conflicts_with = "aggregate_only")]
    baselines: String,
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

/// `none` or a list of `sim` baselines, deduplicated, in the order given.
fn parse_baselines(s: &str) -> Result<Vec<String>> {
    if s.trim() == "none" {
        return Ok(Vec::new());
    }
    let mut chosen: Vec<String> = Vec::new();
    for name in s.split(',').map(str::trim).filter(|n| !n.is_empty()) {
        name.parse::<Baseline>()
            .with_context(|| format!("--baselines: {name}"))?;
        if !chosen.iter().any(|c| c == name) {
            chosen.push(name.to_string());
        }
    }
    Ok(chosen)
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
    let wanted_baselines = parse_baselines(&args.baselines)?;
    let model = args.model.load()?;
    let sim = args.world.load(&model)?;
    let sweep = Sweep {
        algos: parse_algos(&args.algos)?,
        runs: args.runs,
        episodes: args.episodes,
        max_steps: args.max_steps,
        model_config_sha256: model.config_sha256().to_string(),
        sim_config_sha256: sim.sha256(),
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
                        let base = format!("{}-seed-{}", algo.name(), seed);
                        let aside = move_aside(out, &spec.out, &base)?;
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
    let mut baselines_due = Vec::new();
    for name in &wanted_baselines {
        let file = baselines::path(out, name);
        match baselines::read(&sweep, &file) {
            Ok(Some(_)) => {}
            Ok(None) => baselines_due.push(name.clone()),
            Err(why) => {
                if args.plan {
                    eprintln!("{}: {why:#}", file.display());
                } else {
                    let base = format!("{}.json", baselines::file_stem(name));
                    let aside = move_aside(out, &file, &base)?;
                    eprintln!(
                        "{}: {why:#}; moved to {} and playing it again",
                        file.display(),
                        aside.display()
                    );
                }
                baselines_due.push(name.clone());
            }
        }
    }
    if args.plan {
        return write_plan(out, &pending, &baselines_due, &sweep, args, done);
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
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let trained = pending.len();
    let start = Instant::now();
    let mut outcome = run_all(pending, args, out, &sweep, done, total, &stop)?;
    let wall = start.elapsed().as_secs_f64();
    if outcome.failed.is_empty() && outcome.left == 0 {
        play_baselines(&baselines_due, args, out, &sweep, &stop, &mut outcome)?;
    } else {
        outcome.left += baselines_due.len();
    }
    if !outcome.failed.is_empty() || outcome.left > 0 {
        let mut msg = format!(
            "the sweep in {} is not finished: {} runs or baselines left",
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

/// Plays each baseline in turn (the planner uses every core itself), its
/// `sim --json` output written to a temporary name and renamed when whole.
fn play_baselines(
    names: &[String],
    args: &CompareArgs,
    out: &Path,
    sweep: &Sweep,
    stop: &AtomicBool,
    outcome: &mut Outcome,
) -> Result<()> {
    let exe = std::env::current_exe().context("finding this program to run `sim`")?;
    let dir = out.join(baselines::DIR);
    fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let logs = out.join("logs");
    fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    for (i, name) in names.iter().enumerate() {
        if stop.load(Ordering::Relaxed) {
            outcome.left += names.len() - i;
            break;
        }
        let file = baselines::path(out, name);
        let part = file.with_extension("json.part");
        let log = logs.join(format!("baseline-{}.log", baselines::file_stem(name)));
        eprintln!(
            "baseline {name}: {} episodes (log: {})",
            sweep.episodes,
            log.display()
        );
        let started = Instant::now();
        let status = Command::new(&exe)
            .args(baselines::sim_args(sweep, name))
            .args(config_args(args))
            .stdin(Stdio::null())
            .stdout(File::create(&part).with_context(|| format!("creating {}", part.display()))?)
            .stderr(File::create(&log).with_context(|| format!("creating {}", log.display()))?)
            .status()
            .with_context(|| format!("starting {}", exe.display()))?;
        if !status.success() {
            let line = format!(
                "baseline {name}: sim exited with {status} (log: {})",
                log.display()
            );
            eprintln!("{line}");
            if stop.load(Ordering::Relaxed) {
                outcome.left += 1;
            } else {
                outcome.failed.push(line);
            }
            continue;
        }
        fs::rename(&part, &file)
            .with_context(|| format!("moving {} to {}", part.display(), file.display()))?;
        match baselines::read(sweep, &file)? {
            Some(b) => eprintln!(
                "baseline {name}: {} episodes in {:.1} s, reward {:.1}, survived {}/{}",
                b.episodes.len(),
                started.elapsed().as_secs_f64(),
                b.stats(mini_decision::compare::Metric::Reward).mean,
                b.survived,
                b.episodes.len()
            ),
            None => bail!("{} vanished", file.display()),
        }
    }
    Ok(())
}

/// Renames `path` (an unfinished run directory, or a baseline file that is
/// not one of this sweep) to `OUT/aside/<base>.<n>`, keeping it.
fn move_aside(out: &Path, path: &Path, base: &str) -> Result<PathBuf> {
    let aside_root = out.join("aside");
    fs::create_dir_all(&aside_root)
        .with_context(|| format!("creating {}", aside_root.display()))?;
    let aside = (1..)
        .map(|n| aside_root.join(format!("{base}.{n}")))
        .find(|p| !p.exists())
        .expect("a free name");
    fs::rename(path, &aside)
        .with_context(|| format!("moving {} to {}", path.display(), aside.display()))?;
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
    a.extend(config_args(args));
    a
}

/// `--model-config`/`--sim-config`, passed on to every child.
fn config_args(args: &CompareArgs) -> Vec<String> {
    let mut a = Vec::new();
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
    baselines_due: &[String],
    sweep: &Sweep,
    args: &CompareArgs,
    done: usize,
) -> Result<()> {
    let mut lines: String = pending
        .iter()
        .map(|spec| format!("mini-decision {}\n", train_args(spec, args).join(" ")))
        .collect();
    if !baselines_due.is_empty() {
        let dir = out.join(baselines::DIR);
        fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    for name in baselines_due {
        // Straight to the final name: a killed job leaves a file that does
        // not parse, which aggregation reports and `compare` plays again.
        let mut a = baselines::sim_args(sweep, name);
        a.extend(config_args(args));
        lines.push_str(&format!(
            "mini-decision {} > {}\n",
            a.join(" "),
            baselines::path(out, name).display()
        ));
    }
    let path = out.join("commands.txt");
    write_atomic(&path, lines.as_bytes())?;
    println!(
        "{}: {} train and {} baseline commands ({done} runs already finished); afterwards: \
         mini-decision compare --aggregate-only {}",
        path.display(),
        pending.len(),
        baselines_due.len(),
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
    stop: &AtomicBool,
) -> Result<Outcome> {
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
    let baselines::Found {
        good: baseline_data,
        bad: bad_baselines,
    } = baselines::read_all(sweep, out)?;
    for (file, why) in &bad_baselines {
        problems.push(format!("{}: {why}", file.display()));
    }
    if !problems.is_empty() {
        let listing = problems.join("\n  ");
        if !args.partial || stats.is_empty() {
            bail!(
                "{} of the sweep's runs and baselines are not finished or not of this sweep; \
                 nothing aggregated:\n  {listing}\n\
                 (`compare` with the sweep's parameters trains or plays them; `--partial` \
                 aggregates the complete algorithms and baselines only)",
                problems.len()
            );
        }
        let names: Vec<String> = left_out
            .iter()
            .map(|(a, _)| a.name().to_string())
            .chain(
                bad_baselines
                    .iter()
                    .map(|(f, _)| format!("baseline {}", f.display())),
            )
            .collect();
        eprintln!(
            "WARNING: left out {} (not finished or not of this sweep):\n  {listing}",
            names.join(", ")
        );
    }
    let report = Report {
        sweep,
        out,
        stats,
        left_out,
        baselines: baseline_data,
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
