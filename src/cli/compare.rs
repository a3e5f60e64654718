//! `mini-decision compare`: the article's comparison as a sweep of
//! `mini-decision train` runs (`mini_decision::compare::sweep`).

use super::{ModelArgs, SimWorldArgs};
use anyhow::{Context, Result, ensure};
use clap::Args;
use mini_decision::compare::baselines;
use mini_decision::compare::runs::Sweep;
use mini_decision::compare::sweep::{self, Children};
use mini_decision::env::DEFAULT_MAX_STEPS;
use mini_decision::learn::algo::Algo;
use mini_decision::policy::Baseline;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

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
    /// results.json and figures. Finished runs there are kept, and a later call may raise --runs.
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
    /// the embedded DejaVu Sans).
    #[arg(long, value_name = "FILE")]
    font: Option<PathBuf>,
    /// Hyperparameters for one algorithm instead of its preset, as
    /// `ALGO=FILE` (repeatable); kept in the sweep as OUT/hyper/ALGO.yaml.
    #[arg(long, value_name = "ALGO=FILE", conflicts_with = "aggregate_only")]
    hyper: Vec<String>,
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

/// `--hyper ALGO=FILE` options: each file read as that algorithm's
/// hyperparameters and kept as the YAML text `train` would write of them.
fn parse_hyper(given: &[String], algos: &[Algo]) -> Result<BTreeMap<String, String>> {
    let mut hyper = BTreeMap::new();
    for g in given {
        let (name, file) = g
            .split_once('=')
            .with_context(|| format!("--hyper {g}: expected ALGO=FILE"))?;
        let algo: Algo = name
            .trim()
            .parse()
            .with_context(|| format!("--hyper {g}"))?;
        ensure!(
            algos.contains(&algo),
            "--hyper {g}: {algo} is not among the sweep's --algos"
        );
        let hp = algo
            .hyper_from_file(Path::new(file))
            .with_context(|| format!("--hyper {g}"))?;
        let text = yaml_serde::to_string(&hp)?;
        ensure!(
            hyper.insert(algo.name().to_string(), text).is_none(),
            "--hyper is given twice for {algo}"
        );
    }
    Ok(hyper)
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
        return aggregate(&sweep, dir, args, None);
    }
    let out = args.out.as_ref().expect("clap requires --out");
    ensure!(args.runs >= 1, "--runs must be at least 1");
    ensure!(args.episodes >= 1, "--episodes must be at least 1");
    ensure!(args.max_steps >= 1, "--max-steps must be at least 1");
    ensure!(args.jobs >= 1, "--jobs must be at least 1");
    let wanted_baselines = parse_baselines(&args.baselines)?;
    let model = args.model.load()?;
    let sim = args.world.load(&model)?;
    let algos = parse_algos(&args.algos)?;
    let sweep = Sweep {
        hyper: parse_hyper(&args.hyper, &algos)?,
        algos,
        runs: args.runs,
        episodes: args.episodes,
        max_steps: args.max_steps,
        model_config_sha256: model.config_sha256().to_string(),
        sim_config_sha256: sim.sha256(),
    };
    match Sweep::load(out)? {
        Some(there) => {
            there.ensure_same(&sweep, out)?;
            if sweep.runs > there.runs {
                sweep.save(out)?;
            }
        }
        None => sweep.save(out)?,
    }
    sweep.write_hyper_files(out)?;
    let todo = sweep::todo(out, &sweep, &wanted_baselines, args.plan)?;
    if args.plan {
        let path = sweep::write_plan(out, &todo, &sweep, &config_args(args))?;
        println!(
            "{}: {} train and {} baseline commands ({} runs already finished); afterwards: \
             mini-decision compare --aggregate-only {}",
            path.display(),
            todo.pending.len(),
            todo.baselines_due.len(),
            todo.done,
            out.display()
        );
        return Ok(());
    }
    if todo.done > 0 {
        eprintln!(
            "{} of {} runs already finished in {}; training {} with --jobs {}",
            todo.done,
            todo.done + todo.pending.len(),
            out.display(),
            todo.pending.len(),
            args.jobs
        );
    }
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let children = Children {
        exe: std::env::current_exe().context("finding this program to run `train`")?,
        jobs: args.jobs,
        config_args: config_args(args),
    };
    let (wall, trained) = sweep::run(out, &sweep, todo, &children, &stop)?;
    aggregate(&sweep, out, args, Some((wall, trained, args.jobs)))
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

fn aggregate(
    sweep: &Sweep,
    out: &Path,
    args: &CompareArgs,
    trained: Option<(f64, usize, usize)>,
) -> Result<()> {
    let table = sweep::aggregate_dir(sweep, out, args.partial, args.font.as_deref(), trained)?;
    println!(
        "{}: table.md, results.json, fig5_reward.png, fig6_steps.png, fig7_physiological.png, fig8_social.png, behaviour_changes.png",
        out.display()
    );
    print!("{table}");
    Ok(())
}
