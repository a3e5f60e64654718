//! `mini-decision sim`: baselines in the simulated world.

use super::{ModelArgs, SimWorldArgs};
use anyhow::{Result, anyhow, ensure};
use clap::{Args, ValueEnum};
use mini_decision::env::{
    BehaviourSummary, Behaviours, DEFAULT_MAX_STEPS, End, Env, EnvOptions, EpisodeSummary,
    MeanSummary,
};
use mini_decision::eval::{LayerConfig, SimLayer, run_episodes_with};
use mini_decision::model::Action;
use mini_decision::policy::onnx::OnnxPolicy;
use mini_decision::policy::{Baseline, Held, Planner, PlannerConfig, Policy};

use mini_decision::world::sim::Init;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args)]
pub struct SimArgs {
    /// A baseline policy: random, heuristic, planner or always:<action>
    /// (e.g. always:wait). The planner plans on the simulator itself, an
    /// upper bound for the learned policies (config/planner.yaml).
    #[arg(long, value_parser = parse_baseline, conflicts_with = "policy")]
    baseline: Option<Baseline>,
    /// The planner's configuration (default: the embedded config/planner.yaml).
    #[arg(long, value_name = "FILE")]
    planner_config: Option<PathBuf>,
    /// The planner's budget, overriding its configuration: sampled futures
    /// per candidate action and steps per future (e.g. 8:100).
    #[arg(long, value_name = "ROLLOUTS:HORIZON")]
    planner_budget: Option<String>,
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
    /// Hold each decision this many steps (action repeat): the policy
    /// decides every N steps and its action runs until the next decision
    /// (default: as the policy file says, else 1).
    #[arg(long, value_name = "N")]
    hold_steps: Option<u32>,
    /// Keep the running behaviour unless another action's value is higher
    /// by this much (a margin on a policy file's values; default: the
    /// switching cost the file was trained with, else none).
    #[arg(long, value_name = "COST")]
    switch_cost: Option<f32>,
    /// The behaviour layer refuses this behaviour: always (`play_alone`), or
    /// with a chance (`talk=0.3`). Repeatable. Decisions are made among the
    /// others, as on the robot: a refused behaviour is put aside for 10 s,
    /// twice as long each time it fails again.
    #[arg(long, value_name = "ACTION[=CHANCE]")]
    refuses: Vec<String>,
    /// The behaviour layer aborts this behaviour so many seconds after it
    /// starts (`play_with_user=1`). Repeatable.
    #[arg(long, value_name = "ACTION=SECONDS")]
    aborts: Vec<String>,
    /// Behaviours unavailable by the deployment's word (the node's
    /// `unavailable_behaviours`): never asked for. Repeatable.
    #[arg(long, value_name = "ACTION")]
    unavailable: Vec<String>,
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

/// The simulated behaviour layer of `--refuses`, `--aborts` and
/// `--unavailable`.
fn layer_config(args: &SimArgs) -> Result<LayerConfig> {
    let action = |name: &str, flag: &str| -> Result<Action> {
        let a: Action = name
            .trim()
            .parse()
            .map_err(|e: mini_decision::model::UnknownAction| anyhow!("{flag}: {e}"))?;
        ensure!(
            a != Action::Wait,
            "{flag}: wait asks nothing of the behaviour layer, it cannot be refused"
        );
        Ok(a)
    };
    let mut cfg = LayerConfig::default();
    for r in &args.refuses {
        let (name, chance) = match r.split_once('=') {
            Some((n, c)) => (n, c.trim().parse::<f64>().ok()),
            None => (r.as_str(), Some(1.0)),
        };
        let a = action(name, "--refuses")?;
        let chance = chance
            .filter(|c| (0.0..=1.0).contains(c))
            .ok_or_else(|| anyhow!("--refuses {r}: the chance must be a number in 0..1"))?;
        cfg.refuse[a.index()] = chance;
    }
    for r in &args.aborts {
        let (name, secs) = r
            .split_once('=')
            .ok_or_else(|| anyhow!("--aborts {r}: expected ACTION=SECONDS"))?;
        let a = action(name, "--aborts")?;
        let secs = secs
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|s| s.is_finite() && *s > 0.0)
            .ok_or_else(|| anyhow!("--aborts {r}: the seconds must be a positive number"))?;
        cfg.abort_after_s[a.index()] = Some(secs);
    }
    for r in &args.unavailable {
        for name in r.split(',').filter(|n| !n.trim().is_empty()) {
            cfg.unavailable.push(action(name, "--unavailable")?);
        }
    }
    Ok(cfg)
}

fn parse_baseline(s: &str) -> Result<Baseline, String> {
    s.parse()
        .map_err(|e: mini_decision::policy::BaselineError| e.to_string())
}

/// `--json`: the episodes and what produced them, so that a file of it can
/// be checked against a sweep (`compare` reads these as its baselines).
#[derive(Serialize)]
struct Report<'a> {
    policy: String,
    seed: u64,
    init: &'static str,
    max_steps: u32,
    hold_steps: u32,
    switch_cost: f32,
    /// What the simulated behaviour layer refuses or aborts (empty: it
    /// does everything it is asked), and how often it did.
    behaviour_layer: String,
    layer_refused: u64,
    layer_aborted: u64,
    model_config_sha256: &'a str,
    sim_config_sha256: String,
    wall_s: f64,
    survived: usize,
    episodes: &'a [EpisodeSummary],
    mean: MeanSummary,
    /// All episodes' behaviours pooled: lengths, time share per action.
    behaviour: BehaviourSummary,
}

pub fn run(args: &SimArgs) -> Result<()> {
    ensure!(args.episodes >= 1, "--episodes must be at least 1");
    ensure!(args.max_steps >= 1, "--max-steps must be at least 1");
    ensure!(
        args.hold_steps != Some(0),
        "--hold-steps must be at least 1"
    );
    ensure!(
        args.switch_cost.is_none_or(|c| c.is_finite() && c >= 0.0),
        "--switch-cost must be a number of at least 0"
    );
    let layer_cfg = layer_config(args)?;
    let model = args.model.load()?;
    let sim = args.world.load(&model)?;
    let init = match args.init {
        InitArg::Random => Init::Random,
        InitArg::Ideal => Init::Ideal,
    };
    let planner = args.baseline == Some(Baseline::Planner);
    ensure!(
        planner || (args.planner_config.is_none() && args.planner_budget.is_none()),
        "--planner-config and --planner-budget apply only to --baseline planner"
    );
    // The summary line names the policy and says what it is.
    let onnx = |p: OnnxPolicy| -> (Box<dyn Policy>, String) {
        if let Some(w) = p.model_mismatch(&model) {
            eprintln!("warning: {w}");
        }
        let what = format!("{} from {}", p.algorithm().unwrap_or("onnx"), p.origin());
        (Box::new(p), what)
    };
    let (mut policy, what): (Box<dyn Policy>, String) = match (&args.policy, args.baseline) {
        (Some(path), _) => onnx(OnnxPolicy::load(path)?),
        (None, Some(Baseline::Planner)) => {
            let mut cfg = match &args.planner_config {
                Some(path) => PlannerConfig::from_file(path)?,
                None => PlannerConfig::default(),
            };
            if let Some(budget) = &args.planner_budget {
                cfg = cfg.with_budget(budget)?;
            }
            // Held, it plans knowing that its moves are held.
            cfg.commit = args.hold_steps.unwrap_or(cfg.commit);
            let what = cfg.to_string();
            (Box::new(Planner::new(cfg, args.seed)), what)
        }
        (None, Some(b)) => (b.build(&model, args.seed), "baseline".into()),
        (None, None) => onnx(OnnxPolicy::shipped()?),
    };
    let hold_steps = args.hold_steps.unwrap_or_else(|| policy.hold_steps());
    let switch_cost = args.switch_cost.unwrap_or_else(|| policy.switch_cost());
    let mut what = what;
    if hold_steps > 1 {
        what = format!("{what}; each decision held {hold_steps} steps");
    }
    if switch_cost > 0.0 {
        what = format!("{what}; switching costs {switch_cost}");
    }
    if hold_steps > 1 || switch_cost > 0.0 {
        policy = Box::new(Held::new(policy, hold_steps, &model).switching(switch_cost));
    }
    let layer_what = layer_cfg.describe();
    if !layer_cfg.is_perfect() {
        what = format!("{what}; behaviour layer: {layer_what}");
    }
    let mut layer =
        (!layer_cfg.is_perfect()).then(|| SimLayer::new(layer_cfg, model.config().step_seconds));
    let options = EnvOptions {
        max_steps: args.max_steps,
        init,
    };
    let model_sha = model.config_sha256().to_string();
    let sim_sha = sim.sha256();
    let start = Instant::now();
    let mut env = Env::new(model, sim, options);
    let json = args.json;
    let mut pooled = Behaviours::new(env.model().config().step_seconds);
    let episodes = run_episodes_with(
        &mut env,
        policy.as_mut(),
        layer.as_mut(),
        args.episodes,
        args.seed,
        |i, e, env| {
            pooled.merge(env.behaviours());
            if !json {
                println!(
                    "episode {:>3}  seed {:<6} {:<14} steps {:>5}  physiological {:>6.2}  social {:>6.2} (reward {:>6.1})  wasted {:>5.2}%  reward {:>9.2}  changes/min {:>5.1}",
                    i + 1,
                    args.seed.wrapping_add(u64::from(i)),
                    e.end.to_string(),
                    e.steps,
                    e.physiological_wellbeing,
                    e.social_wellbeing,
                    e.social_reward,
                    e.wasted_actions,
                    e.reward,
                    e.changes_per_minute,
                );
            }
        },
    );
    let wall_s = start.elapsed().as_secs_f64();
    let mean = MeanSummary::of(&episodes).expect("at least one episode");
    let survived = episodes.iter().filter(|e| e.end == End::Survived).count();
    if json {
        let report = Report {
            policy: policy.name().to_string(),
            seed: args.seed,
            init: match args.init {
                InitArg::Random => "random",
                InitArg::Ideal => "ideal",
            },
            max_steps: args.max_steps,
            hold_steps,
            switch_cost,
            behaviour_layer: layer_what,
            layer_refused: layer.as_ref().map_or(0, |l| l.counts.refused),
            layer_aborted: layer.as_ref().map_or(0, |l| l.counts.aborted),
            model_config_sha256: &model_sha,
            sim_config_sha256: sim_sha,
            wall_s,
            survived,
            episodes: &episodes,
            mean,
            behaviour: pooled.summary(),
        };
        println!("{}", serde_json::to_string(&report)?);
    } else {
        let b = pooled.summary();
        println!(
            "{} ({what}) over {} episodes: survived {}/{}  physiological {:.2}  social {:.2} (reward {:.1})  wasted {:.2}%  reward {:.2}  steps {:.1}\n  behaviour: {}",
            policy.name(),
            episodes.len(),
            survived,
            episodes.len(),
            mean.physiological_wellbeing,
            mean.social_wellbeing,
            mean.social_reward,
            mean.wasted_actions,
            mean.reward,
            mean.steps,
            b.line(),
        );
        if let Some(l) = &layer {
            let gone: Vec<String> = l
                .unavailable()
                .iter()
                .map(|(a, why)| format!("{a} ({why})"))
                .collect();
            println!(
                "  behaviour layer: {} refusals, {} aborts; unavailable at the end of the last episode: {}",
                l.counts.refused,
                l.counts.aborted,
                if gone.is_empty() {
                    "none".to_string()
                } else {
                    gone.join(", ")
                }
            );
        }
    }
    Ok(())
}
