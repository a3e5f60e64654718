//! The comparison as a sweep of `mini-decision train` runs, one directory
//! each, then aggregated: what is still to do, the plan for a job
//! scheduler, the pool of child processes, the baselines, the aggregation.
//!
//! Each run is a child process of the `mini-decision` binary running
//! `train`, so a run here is byte for byte what a scheduler running that
//! `train` line would make, runs share no state (burn's autodiff graph
//! registry is process-global), and `jobs` cannot change a run's numbers.

use super::baselines;
use super::report::Report;
use super::runs::{RunState, Sweep, check_run};
use super::shell;
use super::{AlgoStats, Metric, aggregate};
use crate::files::write_atomic;
use crate::learn::algo::Algo;
use crate::learn::run::RunSpec;
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::VecDeque;
use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How the sweep's children run.
#[derive(Clone, Debug)]
pub struct Children {
    /// The `mini-decision` binary they run.
    pub exe: PathBuf,
    /// Training runs at a time.
    pub jobs: usize,
    /// `--model-config`/`--sim-config`, passed on to every child.
    pub config_args: Vec<String>,
}

/// What a sweep directory still needs.
#[derive(Debug, Default)]
pub struct Todo {
    /// Runs finished already.
    pub done: usize,
    /// Runs to train, seed-major (an interrupted sweep has every algorithm
    /// equally far).
    pub pending: VecDeque<RunSpec>,
    /// Baselines to play.
    pub baselines_due: Vec<String>,
}

/// What is left to do in `out` for `sweep` and `wanted` baselines. Unless
/// `plan_only`, an unfinished run directory or a baseline file that is not
/// of this sweep is moved to `OUT/aside/` (kept, and said on stderr) so that
/// it is made again.
pub fn todo(out: &Path, sweep: &Sweep, wanted: &[String], plan_only: bool) -> Result<Todo> {
    let mut t = Todo::default();
    for seed in sweep.seeds() {
        for &algo in &sweep.algos {
            let spec = sweep.run_spec(out, algo, seed);
            match check_run(sweep, &spec) {
                RunState::Finished(_) => t.done += 1,
                RunState::Missing => t.pending.push_back(spec),
                RunState::Incomplete(why) => {
                    if plan_only {
                        eprintln!("{} seed {seed}: {why}", algo.name());
                    } else {
                        let base = format!("{}-seed-{}", algo.name(), seed);
                        let aside = move_aside(out, &spec.out, &base)?;
                        eprintln!(
                            "{} seed {seed}: {why}; moved to {} and training it again",
                            algo.name(),
                            aside.display()
                        );
                    }
                    t.pending.push_back(spec);
                }
            }
        }
    }
    for name in wanted {
        let file = baselines::path(out, name);
        match baselines::read(sweep, &file) {
            Ok(Some(_)) => {}
            Ok(None) => t.baselines_due.push(name.clone()),
            Err(why) => {
                if plan_only {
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
                t.baselines_due.push(name.clone());
            }
        }
    }
    Ok(t)
}

/// Trains the pending runs, then (if all finished) plays the baselines due;
/// fails, listing what is left, unless the whole sweep is finished. Returns
/// the wall time of the training and how many runs it trained.
pub fn run(
    out: &Path,
    sweep: &Sweep,
    todo: Todo,
    children: &Children,
    stop: &AtomicBool,
) -> Result<(f64, usize)> {
    let Todo {
        done,
        pending,
        baselines_due,
    } = todo;
    let total = done + pending.len();
    let trained = pending.len();
    let start = Instant::now();
    let mut outcome = run_all(pending, children, out, sweep, done, total, stop)?;
    let wall = start.elapsed().as_secs_f64();
    if outcome.failed.is_empty() && outcome.left == 0 {
        play_baselines(&baselines_due, children, out, sweep, stop, &mut outcome)?;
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
    Ok((wall, trained))
}

/// Plays each baseline in turn (the planner uses every core itself), its
/// `sim --json` output written to a temporary name and renamed when whole.
fn play_baselines(
    names: &[String],
    children: &Children,
    out: &Path,
    sweep: &Sweep,
    stop: &AtomicBool,
    outcome: &mut Outcome,
) -> Result<()> {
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
        let status = Command::new(&children.exe)
            .args(baselines::sim_args(sweep, name))
            .args(&children.config_args)
            .stdin(Stdio::null())
            .stdout(File::create(&part).with_context(|| format!("creating {}", part.display()))?)
            .stderr(File::create(&log).with_context(|| format!("creating {}", log.display()))?)
            .status()
            .with_context(|| format!("starting {}", children.exe.display()))?;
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
                b.stats(Metric::Reward).mean,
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

/// The `train` arguments of one run: `--hyper` where the sweep gives the
/// algorithm its own hyperparameters; `--model-config`/`--sim-config` pass on.
fn train_args(spec: &RunSpec, hyper_file: Option<PathBuf>, config_args: &[String]) -> Vec<String> {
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
    if let Some(p) = hyper_file {
        a.extend(["--hyper".into(), p.display().to_string()]);
    }
    a.extend(config_args.iter().cloned());
    a
}

/// Writes `OUT/commands.txt` for a job scheduler: one `train` line per
/// pending run, then one `sim ... --json > FILE` line per baseline due,
/// each a shell command line (arguments quoted where they need it). Returns
/// its path.
pub fn write_plan(
    out: &Path,
    todo: &Todo,
    sweep: &Sweep,
    config_args: &[String],
) -> Result<PathBuf> {
    let mut lines: String = todo
        .pending
        .iter()
        .map(|spec| {
            format!(
                "mini-decision {}\n",
                shell::line(&train_args(
                    spec,
                    sweep.hyper_file(out, spec.algo),
                    config_args
                ))
            )
        })
        .collect();
    if !todo.baselines_due.is_empty() {
        let dir = out.join(baselines::DIR);
        fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    for name in &todo.baselines_due {
        // Straight to the final name: a killed job leaves a file that does
        // not parse, which aggregation reports and `compare` plays again.
        let mut a = baselines::sim_args(sweep, name);
        a.extend(config_args.iter().cloned());
        lines.push_str(&format!(
            "mini-decision {} > {}\n",
            shell::line(&a),
            shell::word(&baselines::path(out, name).display().to_string())
        ));
    }
    let path = out.join("commands.txt");
    write_atomic(&path, lines.as_bytes())?;
    Ok(path)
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
    children: &Children,
    out: &Path,
    sweep: &Sweep,
    mut done: usize,
    total: usize,
    stop: &AtomicBool,
) -> Result<Outcome> {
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
        while !stopping && running.len() < children.jobs {
            let Some(spec) = pending.pop_front() else {
                break;
            };
            let log = logs.join(format!("{}-seed-{}.log", spec.algo.name(), spec.seed));
            let file = File::create(&log).with_context(|| format!("creating {}", log.display()))?;
            let child = Command::new(&children.exe)
                .args(train_args(
                    &spec,
                    sweep.hyper_file(out, spec.algo),
                    &children.config_args,
                ))
                .stdin(Stdio::null())
                .stdout(file.try_clone()?)
                .stderr(file)
                .spawn()
                .with_context(|| format!("starting {}", children.exe.display()))?;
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

/// Aggregates the sweep in `out`: `table.md`, `results.json` and the
/// figures. Fails, listing them, when a run or baseline is missing or not of
/// this sweep, unless `partial` (then the complete algorithms and good
/// baselines only, the others listed on stderr). `trained` is (wall s, runs
/// trained, jobs) of this invocation. Returns the table.
pub fn aggregate_dir(
    sweep: &Sweep,
    out: &Path,
    partial: bool,
    font: Option<&Path>,
    trained: Option<(f64, usize, usize)>,
) -> Result<String> {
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
        if !partial || stats.is_empty() {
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
    report.write(font)?;
    Ok(report.table_md())
}
