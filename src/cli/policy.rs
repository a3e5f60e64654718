//! `mini-decision policy inspect FILE`, `policy re-export FILE --out OUT`
//! and `policy select FILES... --out OUT`.

use super::{ModelArgs, SimWorldArgs};
use anyhow::{Context, Result, ensure};
use clap::{Args, Subcommand};
use mini_decision::env::{DEFAULT_MAX_STEPS, Env, EnvOptions};
use mini_decision::eval::{Floors, Score, best, run_episodes};
use mini_decision::learn::run::write_atomic;
use mini_decision::model::{Action, Observation};
use mini_decision::policy::greedy;
use mini_decision::policy::onnx::{OnnxPolicy, probe_states};
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum PolicyCommand {
    /// Validate a policy file and show its contract, metadata and choices.
    Inspect(InspectArgs),
    /// Write a policy that mini-decision exported again with today's
    /// exporter (the folded graph: faster, the same action values to about
    /// 1e-5), keeping its metadata; the two are compared before OUT is written.
    ReExport(ReExportArgs),
    /// Evaluate candidate policies (a run's checkpoints, several runs'
    /// policies) on the same simulated episodes and keep the one that
    /// survives most, then earns most; use seeds apart from those you report.
    Select(SelectArgs),
}

#[derive(Args)]
pub struct SelectArgs {
    /// Candidate policy files (e.g. runs/rainbow-0/checkpoints/*.onnx).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    #[arg(long, default_value_t = 100)]
    episodes: u32,
    #[arg(long, default_value_t = DEFAULT_MAX_STEPS)]
    max_steps: u32,
    /// Episode i is seeded with seed + i. The default keeps selection apart
    /// from the model card's evaluation seeds 0-99.
    #[arg(long, default_value_t = 1000)]
    seed: u64,
    /// Select only among candidates whose mean reward reaches this.
    #[arg(long, value_name = "R")]
    min_reward: Option<f64>,
    /// ...whose mean physiological well-being reaches this (0-100).
    #[arg(long, value_name = "P")]
    min_physiological: Option<f64>,
    /// ...whose mean social well-being reaches this (0-100).
    #[arg(long, value_name = "S")]
    min_social: Option<f64>,
    /// Copy the selected file here (byte for byte, through a rename).
    #[arg(long)]
    out: Option<PathBuf>,
    /// One JSON object: every candidate's score and the selected one.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    world: SimWorldArgs,
}

fn select(args: &SelectArgs) -> Result<()> {
    ensure!(args.episodes >= 1, "--episodes must be at least 1");
    ensure!(args.max_steps >= 1, "--max-steps must be at least 1");
    let model = args.model.load()?;
    let sim = args.world.load(&model)?;
    // Every file is loaded and validated before any is evaluated, so that a
    // bad one fails the command at once.
    let candidates = args
        .files
        .iter()
        .map(|path| {
            let bytes =
                std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
            let policy = OnnxPolicy::from_bytes(&bytes, &path.display().to_string())?;
            if let Some(w) = policy.model_mismatch(&model) {
                eprintln!("warning: {w}");
            }
            Ok((bytes, policy))
        })
        .collect::<Result<Vec<_>>>()?;
    let options = EnvOptions {
        max_steps: args.max_steps,
        ..EnvOptions::default()
    };
    // Candidates are independent: one per core, each on the same episodes.
    let (bytes, policies): (Vec<Vec<u8>>, Vec<OnnxPolicy>) = candidates.into_iter().unzip();
    let scores: Vec<Score> = policies
        .into_par_iter()
        .map(|mut policy| {
            let mut env = Env::new(model.clone(), sim.clone(), options);
            let episodes = run_episodes(&mut env, &mut policy, args.episodes, args.seed, |_, _| {});
            Score::of(&episodes).expect("at least one episode")
        })
        .collect();
    let floors = Floors {
        reward: args.min_reward,
        physiological_wellbeing: args.min_physiological,
        social_wellbeing: args.min_social,
    };
    let chosen = best(&scores, &floors);
    if args.json {
        let rows: Vec<serde_json::Value> = args
            .files
            .iter()
            .zip(&scores)
            .map(|(f, s)| serde_json::json!({"file": f, "survived": s.survived, "mean": s.mean}))
            .collect();
        let report = serde_json::json!({
            "episodes": args.episodes,
            "seed": args.seed,
            "max_steps": args.max_steps,
            "candidates": rows,
            "selected": chosen.map(|i| &args.files[i]),
        });
        println!("{report}");
    } else {
        println!(
            "{} episodes each, seeds {}-{}:",
            args.episodes,
            args.seed,
            args.seed.wrapping_add(u64::from(args.episodes) - 1)
        );
        for (i, (f, s)) in args.files.iter().zip(&scores).enumerate() {
            println!(
                "{} survived {:>3}/{}  reward {:>8.2}  physiological {:>6.2}  social {:>6.2}  {}",
                if chosen == Some(i) { "*" } else { " " },
                s.survived,
                args.episodes,
                s.mean.reward,
                s.mean.physiological_wellbeing,
                s.mean.social_wellbeing,
                f.display()
            );
        }
    }
    let Some(chosen) = chosen else {
        anyhow::bail!(
            "no candidate reaches the --min-reward / --min-physiological / --min-social floors: nothing selected"
        );
    };
    let selected = &args.files[chosen];
    if let Some(out) = &args.out {
        // The bytes that were validated and scored, not a second read.
        write_atomic(out, &bytes[chosen])?;
    }
    if !args.json {
        match &args.out {
            Some(out) => println!("selected {} -> {}", selected.display(), out.display()),
            None => println!("selected {}", selected.display()),
        }
    }
    Ok(())
}

#[derive(Args)]
pub struct ReExportArgs {
    file: PathBuf,
    #[arg(long)]
    out: PathBuf,
}

/// A state anywhere in the observation's ranges (SPEC section 3): seven
/// motivations in [0, 100], user and dark flags, agenda kind and priority.
fn random_state(rng: &mut impl RngExt) -> Observation {
    let mut s: Observation = [0.0; 11];
    for m in &mut s[..7] {
        *m = rng.random_range(0.0..=100.0);
    }
    s[7] = f32::from(rng.random_range(0..2u8));
    s[8] = f32::from(rng.random_range(0..2u8));
    let kind = rng.random_range(0..3u8);
    s[9] = f32::from(kind);
    s[10] = if kind == 0 {
        0.0
    } else {
        f32::from(rng.random_range(1..4u8))
    };
    s
}

/// How far the re-exported action values may be from the original's.
const RE_EXPORT_TOLERANCE: f32 = 1e-3;

fn re_export(args: &ReExportArgs) -> Result<()> {
    let bytes =
        std::fs::read(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    let old = OnnxPolicy::from_bytes(&bytes, &args.file.display().to_string())?;
    let new_bytes = mini_decision::policy::export::re_export(&bytes).with_context(|| {
        format!(
            "{} was not written by mini-decision's exporter (no trunk/head initialisers): \
             nothing to re-export",
            args.file.display()
        )
    })?;
    let new = OnnxPolicy::from_bytes(&new_bytes, &args.out.display().to_string())?;
    // The probe states, then states spread over the observation's range.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut states: Vec<Observation> = probe_states().into_iter().map(|(_, s)| s).collect();
    states.extend((0..1000).map(|_| random_state(&mut rng)));
    let mut worst = 0.0f32;
    let mut flips = 0;
    for s in &states {
        let (a, b) = (old.action_values(s)?, new.action_values(s)?);
        worst = a
            .iter()
            .zip(&b)
            .fold(worst, |w, (x, y)| w.max((x - y).abs()));
        flips += usize::from(greedy(&a) != greedy(&b));
    }
    ensure!(
        worst <= RE_EXPORT_TOLERANCE,
        "the re-exported policy's action values differ by up to {worst} from {}'s \
         (tolerance {RE_EXPORT_TOLERANCE}); {} not written",
        args.file.display(),
        args.out.display()
    );
    mini_decision::learn::run::write_atomic(&args.out, &new_bytes)?;
    println!(
        "{}: policy {} re-exported as {} ({} -> {} bytes); on {} states the action values \
         differ by at most {worst:.2e}, the greedy action on {flips}",
        args.out.display(),
        old.id(),
        new.id(),
        bytes.len(),
        new_bytes.len(),
        states.len()
    );
    Ok(())
}

#[derive(Args)]
pub struct InspectArgs {
    file: PathBuf,
    /// One JSON object: metadata, and the action values on the probe states.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    model: ModelArgs,
}

pub fn run(cmd: &PolicyCommand) -> Result<()> {
    let args = match cmd {
        PolicyCommand::Inspect(args) => args,
        PolicyCommand::ReExport(args) => return re_export(args),
        PolicyCommand::Select(args) => return select(args),
    };
    let policy = OnnxPolicy::load(&args.file)?;
    let model = args.model.load()?;
    if args.json {
        let probes: Vec<serde_json::Value> = probe_states()
            .into_iter()
            .map(|(name, state)| {
                let values = policy.action_values(&state)?;
                let action = Action::ALL[greedy(&values)].name();
                Ok(serde_json::json!({"name": name, "state": state, "action_values": values, "action": action}))
            })
            .collect::<Result<_>>()?;
        let report = serde_json::json!({
            "id": policy.id(),
            "metadata": policy.metadata(),
            "model_mismatch": policy.model_mismatch(&model),
            "probes": probes,
        });
        println!("{report}");
        return Ok(());
    }
    println!("policy {} ({})", policy.id(), policy.origin());
    println!("contract: state [N, 11] -> action_values [N, 10] (valid)");
    for (k, v) in policy.metadata() {
        println!("  {k} = {v}");
    }
    if let Some(w) = policy.model_mismatch(&model) {
        println!("warning: {w}");
    }
    println!("greedy action on probe states:");
    for (name, state) in probe_states() {
        let values = policy.action_values(&state)?;
        let best = greedy(&values);
        println!(
            "  {name:<32} {:<16} (value {:.3})",
            Action::ALL[best].name(),
            values[best]
        );
    }
    Ok(())
}
