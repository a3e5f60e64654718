//! `mini-decision sim`: baselines in the simulated world.

use super::{ModelArgs, SimWorldArgs};
use anyhow::{Result, ensure};
use clap::{Args, ValueEnum};
use mini_decision::env::{DEFAULT_MAX_STEPS, End, Env, EnvOptions, EpisodeSummary, MeanSummary};
use mini_decision::eval::run_episodes;
use mini_decision::policy::onnx::OnnxPolicy;
use mini_decision::policy::{Baseline, Policy};

use mini_decision::world::sim::Init;
use serde::Serialize;
use std::path::PathBuf;

#[derive(Args)]
pub struct SimArgs {
    /// A baseline policy: random, heuristic or always:<action> (e.g. always:wait).
    #[arg(long, value_parser = parse_baseline, conflicts_with = "policy")]
    baseline: Option<Baseline>,
    /// An ONNX policy file (contract state11-action10/v1); without this or
    /// --baseline, the shipped Rainbow policy runs.
    #[arg(long, value_name = "FILE")]
    policy: Option<PathBuf>,
    #[arg(long, default_value_t = 10)]
    episodes: u32,
    #[arg(long, default_value_t = DEFAULT_MAX_STEPS)]
    max_steps: u32,
    /// Episode i is seeded with seed + i.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, value_enum, default_value_t = InitArg::Random)]
    init: InitArg,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    world: SimWorldArgs,
}

#[derive(Clone, Copy, ValueEnum)]
enum InitArg {
    /// Each deficit uniform in [0, 40].
    Random,
    /// Every process at its ideal value, stimuli and agenda empty.
    Ideal,
}

fn parse_baseline(s: &str) -> Result<Baseline, String> {
    s.parse()
        .map_err(|e: mini_decision::policy::BaselineError| e.to_string())
}

#[derive(Serialize)]
struct Report<'a> {
    episodes: &'a [EpisodeSummary],
    mean: MeanSummary,
}

pub fn run(args: &SimArgs) -> Result<()> {
    ensure!(args.episodes >= 1, "--episodes must be at least 1");
    ensure!(args.max_steps >= 1, "--max-steps must be at least 1");
    let model = args.model.load()?;
    let sim = args.world.load(&model)?;
    let init = match args.init {
        InitArg::Random => Init::Random,
        InitArg::Ideal => Init::Ideal,
    };
    let onnx = |p: OnnxPolicy| -> Box<dyn Policy + Send> {
        if let Some(w) = p.model_mismatch(&model) {
            eprintln!("warning: {w}");
        }
        Box::new(p)
    };
    let mut policy = match (&args.policy, args.baseline) {
        (Some(path), _) => onnx(OnnxPolicy::load(path)?),
        (None, Some(b)) => b.build(&model, args.seed),
        (None, None) => onnx(OnnxPolicy::shipped()?),
    };
    let options = EnvOptions {
        max_steps: args.max_steps,
        init,
    };
    let mut env = Env::new(model, sim, options);
    let json = args.json;
    let episodes = run_episodes(
        &mut env,
        policy.as_mut(),
        args.episodes,
        args.seed,
        |i, e| {
            if !json {
                println!(
                    "episode {:>3}  seed {:<6} reward {:>9.2}  steps {:>5}  physiological {:>6.2}  social {:>6.2} (reward {:>6.1})  {}",
                    i + 1,
                    args.seed.wrapping_add(u64::from(i)),
                    e.reward,
                    e.steps,
                    e.physiological_wellbeing,
                    e.social_wellbeing,
                    e.social_reward,
                    e.end
                );
            }
        },
    );
    let mean = MeanSummary::of(&episodes).expect("at least one episode");
    if json {
        println!(
            "{}",
            serde_json::to_string(&Report {
                episodes: &episodes,
                mean
            })?
        );
    } else {
        let survived = episodes.iter().filter(|e| e.end == End::Survived).count();
        println!(
            "{} over {} episodes: reward {:.2}  steps {:.1}  physiological {:.2}  social {:.2} (reward {:.1})  survived {}/{}",
            policy.describe(),
            episodes.len(),
            mean.reward,
            mean.steps,
            mean.physiological_wellbeing,
            mean.social_wellbeing,
            mean.social_reward,
            survived,
            episodes.len()
        );
    }
    Ok(())
}
