//! One training run on Mini's environment, written to its own directory:
//! `metrics.csv`, `hyperparameters.yaml`, `policy.onnx`, `summary.json`.
//! A sweep is many such directories, so any job scheduler can run them.

use super::algo::Algo;
use super::hyper::{Hyper, ValueHyper};
use super::metrics_csv::{MetricsRow, MetricsWriter};
use super::offpolicy::{Budget, EpisodeRecord, Snapshot, train_value};
use super::ppo::train_ppo;
use super::sac::train_sac;
use super::task::{MINI_SCALE, MiniTask, Task};
use super::validate::Validator;
use crate::env::{Env, EnvOptions};
use crate::files::write_atomic;
use crate::model::{Model, OBS_SIZE, RewardKind};
use crate::world::SimConfig;
use crate::world::sim::Init;
use anyhow::{Context, Result};
use serde::Serialize;
use std::fs::{self, File};
use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

pub const VALIDATION_HEADER: &str = "episode,survived,episodes,physiological_wellbeing,social_wellbeing,wasted_actions,reward,probes_expected";

/// What to train.
#[derive(Clone, Debug)]
pub struct RunSpec {
    pub algo: Algo,
    pub hyper: Hyper,
    pub episodes: u32,
    pub max_steps: u32,
    pub seed: u64,
    pub out: PathBuf,
    /// Also write the policy after every so many episodes, to
    /// `checkpoints/episode-NNNN.onnx` (for selecting one afterwards).
    pub checkpoint_every: Option<u32>,
}

/// The effective configuration, as written to `hyperparameters.yaml`.
#[derive(Serialize)]
struct Effective<'a> {
    algorithm: &'a str,
    seed: u64,
    episodes: u32,
    max_steps: u32,
    model_config_sha256: &'a str,
    hyperparameters: &'a Hyper,
}

/// `summary.json`.
#[derive(Clone, Debug, Serialize, serde::Deserialize, PartialEq)]
pub struct RunSummary {
    pub algorithm: String,
    pub seed: u64,
    pub episodes_requested: u32,
    pub episodes: u32,
    pub env_steps: u64,
    pub updates: u64,
    pub wall_s: f64,
    /// Stopped before the budget (Ctrl-C).
    pub interrupted: bool,
    pub model_config_sha256: String,
    /// Means over the last (up to) 10 training episodes.
    pub last10: Option<Last10>,
    pub policy: String,
    /// The checkpoint validation chose as the policy (none: the last one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selected_episode: Option<u32>,
}

#[derive(Clone, Copy, Debug, Serialize, serde::Deserialize, PartialEq)]
pub struct Last10 {
    pub reward: f64,
    pub steps: f64,
    pub physiological_wellbeing: f64,
    pub social_wellbeing: f64,
    pub social_reward: f64,
}

/// `checkpoints/`' file name of the policy after `episode` episodes.
pub fn checkpoint_name(episode: u32) -> String {
    format!("episode-{episode:04}.onnx")
}

/// The metadata of a run's policy file after `episodes` episodes.
fn policy_metadata(
    spec: &RunSpec,
    model: &Model,
    episodes: u32,
    env_steps: u64,
) -> Vec<(&'static str, String)> {
    let mut meta = vec![
        ("algorithm", spec.algo.name().to_string()),
        ("seed", spec.seed.to_string()),
        ("episodes", episodes.to_string()),
        ("env_steps", env_steps.to_string()),
        ("max_steps", spec.max_steps.to_string()),
        ("model_config_sha256", model.config_sha256().to_string()),
        (
            "observation",
            format!("{OBS_SIZE} raw units, SPEC section 3"),
        ),
    ];
    if let Hyper::Value(hp) = &spec.hyper {
        if let Some(kind) = &hp.reward {
            meta.push(("training_reward", reward_name(kind)));
        }
        if let Some(k) = hp.action_repeat.filter(|k| *k > 1) {
            meta.push(("hold_steps", k.to_string()));
        }
        if let Some(c) = hp.switch_cost.filter(|c| *c > 0.0) {
            meta.push(("switch_cost", (c as f32).to_string()));
        }
        if hp.action_mask {
            // Informative: the mask is inside the graph, so every runtime
            // that takes the argmax applies it.
            meta.push(("action_mask", MASK_IN_GRAPH.to_string()));
        }
    }
    meta
}

/// The `action_mask` metadata of a policy whose graph masks actions.
pub const MASK_IN_GRAPH: &str = "needs, pending event and user for the agenda actions, in the graph (masked values lowered by 1e6)";

fn reward_name(kind: &RewardKind) -> String {
    match kind {
        RewardKind::Article => "article".into(),
        RewardKind::Drive {
            exponent,
            scale,
            depleting_exponent: None,
        } => format!("drive (exponent {exponent}, scale {scale})"),
        RewardKind::Drive {
            exponent,
            scale,
            depleting_exponent: Some(d),
        } => format!("drive (exponent {exponent}, depleting {d}, scale {scale})"),
    }
}

/// The model a run trains on: `model`, with the recipe's reward if it
/// names one.
fn training_model(model: &Arc<Model>, hyper: &Hyper) -> Arc<Model> {
    match hyper {
        Hyper::Value(ValueHyper {
            reward: Some(kind), ..
        }) => {
            let mut config = model.config().clone();
            config.reward.kind = *kind;
            Arc::new(Model::new(config))
        }
        _ => model.clone(),
    }
}

/// Trains, writing the directory as it goes: `metrics.csv` grows a flushed
/// row per episode; the policy and summary are written at the end, also
/// when `stop` cut the run short.
pub fn train_run(
    spec: &RunSpec,
    model: Arc<Model>,
    sim: SimConfig,
    stop: &AtomicBool,
    mut on_episode: impl FnMut(&EpisodeRecord),
) -> Result<RunSummary> {
    anyhow::ensure!(
        spec.checkpoint_every != Some(0),
        "checkpoint_every must be at least 1"
    );
    fs::create_dir_all(&spec.out).with_context(|| format!("creating {}", spec.out.display()))?;
    let effective = Effective {
        algorithm: spec.algo.name(),
        seed: spec.seed,
        episodes: spec.episodes,
        max_steps: spec.max_steps,
        model_config_sha256: model.config_sha256(),
        hyperparameters: &spec.hyper,
    };
    write_atomic(
        &spec.out.join("hyperparameters.yaml"),
        yaml_serde::to_string(&effective)?.as_bytes(),
    )?;
    let csv_path = spec.out.join("metrics.csv");
    let mut csv = MetricsWriter::new(BufWriter::new(
        File::create(&csv_path).with_context(|| format!("creating {}", csv_path.display()))?,
    ))
    .with_context(|| format!("writing {}", csv_path.display()))?;

    let init = match &spec.hyper {
        Hyper::Value(hp) => hp.initial_deficit_max,
        Hyper::Ppo(_) | Hyper::Sac(_) => None,
    }
    .map_or(Init::Random, |max_deficit| Init::Spread { max_deficit });
    let env = Env::new(
        training_model(&model, &spec.hyper),
        sim.clone(),
        EnvOptions {
            max_steps: spec.max_steps,
            init,
        },
    );
    let repeat = match &spec.hyper {
        Hyper::Value(hp) => hp.action_repeat.unwrap_or(1),
        Hyper::Ppo(_) | Hyper::Sac(_) => 1,
    };
    let mut task = MiniTask { env, repeat };
    let budget = Budget {
        episodes: Some(spec.episodes),
        env_steps: None,
    };
    let mut records: Vec<EpisodeRecord> = Vec::new();
    let mut io_error: Option<anyhow::Error> = None;
    let (shift, scale) = task.normalisation();
    debug_assert_eq!(scale.as_slice(), MINI_SCALE.as_slice());
    // An earlier run's checkpoints in the same directory would pass for
    // this run's (`policy select` takes them by name): they go first.
    let checkpoints = spec.out.join("checkpoints");
    if checkpoints.exists() {
        fs::remove_dir_all(&checkpoints)
            .with_context(|| format!("removing the old {}", checkpoints.display()))?;
    }
    if spec.checkpoint_every.is_some() {
        fs::create_dir_all(&checkpoints)
            .with_context(|| format!("creating {}", checkpoints.display()))?;
    }
    let mut validator = match &spec.hyper {
        Hyper::Value(ValueHyper {
            validation: Some(plan),
            ..
        }) => Some(Validator::new(
            *plan,
            model.clone(),
            sim.clone(),
            spec.max_steps,
            repeat,
        )),
        _ => None,
    };
    let validation_path = spec.out.join("validation.csv");
    if validator.is_some() {
        write_atomic(
            &validation_path,
            format!("{VALIDATION_HEADER}\n").as_bytes(),
        )?;
    }
    let mut validation_rows = String::from(VALIDATION_HEADER) + "\n";
    let mut record = |r: &EpisodeRecord, learner: &dyn Snapshot| {
        let row = MetricsRow::of(r).expect("Mini episodes carry metrics");
        let res = csv
            .write(&row)
            .with_context(|| format!("writing {}", csv_path.display()));
        let checkpoint = spec.checkpoint_every.is_some_and(|k| r.episode % k == 0);
        let validate = validator.as_ref().is_some_and(|v| v.due(r.episode));
        let res = res.and_then(|_| {
            if !(checkpoint || validate) {
                return Ok(());
            }
            let graph = learner.graph(&shift, &scale);
            let meta = policy_metadata(spec, &model, r.episode, r.env_steps);
            let bytes = graph.to_onnx(&meta);
            if checkpoint {
                write_atomic(&checkpoints.join(checkpoint_name(r.episode)), &bytes)?;
            }
            if let Some(v) = validator.as_mut().filter(|_| validate) {
                let c = v.check(r.episode, bytes)?;
                let s = &c.score;
                validation_rows += &format!(
                    "{},{},{},{},{},{},{},{}\n",
                    r.episode,
                    s.survived,
                    s.episodes,
                    s.mean.physiological_wellbeing,
                    s.mean.social_wellbeing,
                    s.mean.wasted_actions,
                    s.mean.reward,
                    c.probes
                );
                write_atomic(&validation_path, validation_rows.as_bytes())?;
            }
            Ok(())
        });
        if let Err(e) = res {
            // A full disk: stop now rather than train for hours to no file.
            stop.store(true, Ordering::Relaxed);
            io_error.get_or_insert(e);
        }
        records.push(*r);
        on_episode(r);
    };
    let (seed, task) = (spec.seed, &mut task);
    // Value nets export their expected action values; PPO's and SAC's
    // actors their logits, whose argmax is the policy's mode.
    let learner: Box<dyn Snapshot> = match &spec.hyper {
        Hyper::Value(hp) => Box::new(train_value(task, hp, seed, budget, stop, &mut record)),
        Hyper::Ppo(hp) => Box::new(train_ppo(task, hp, seed, budget, stop, &mut record)),
        Hyper::Sac(hp) => Box::new(train_sac(task, hp, seed, budget, stop, &mut record)),
    };
    let episodes = records.len() as u32;
    let env_steps = records.last().map_or(0, |r| r.env_steps);
    let updates = learner.updates();
    let metadata = policy_metadata(spec, &model, episodes, env_steps);
    let policy_path = spec.out.join("policy.onnx");
    let chosen = validator
        .as_mut()
        .and_then(|v| Some(v.checked.swap_remove(v.chosen()?)));
    let selected_episode = chosen.as_ref().map(|c| c.episode);
    let bytes = match chosen {
        Some(c) => c.bytes,
        None => learner.graph(&shift, &scale).to_onnx(&metadata),
    };
    // Written even after a failed write, so that what was learnt is kept
    // if there is room for it.
    let written = write_atomic(&policy_path, &bytes);
    if let Some(e) = io_error {
        return Err(e.context(match written {
            Ok(()) => format!(
                "training stopped after {episodes} episodes; {} holds the policy so far",
                policy_path.display()
            ),
            Err(_) => format!("training stopped after {episodes} episodes"),
        }));
    }
    written?;

    let tail = &records[records.len().saturating_sub(10)..];
    let last10 = (!tail.is_empty()).then(|| {
        let n = tail.len() as f64;
        let mean = |f: &dyn Fn(&EpisodeRecord) -> f64| tail.iter().map(f).sum::<f64>() / n;
        let m = |r: &EpisodeRecord| r.metrics.expect("Mini metrics");
        Last10 {
            reward: mean(&|r| r.reward),
            steps: mean(&|r| f64::from(r.steps)),
            physiological_wellbeing: mean(&|r| m(r).physiological_wellbeing),
            social_wellbeing: mean(&|r| m(r).social_wellbeing),
            social_reward: mean(&|r| m(r).social_reward),
        }
    });
    let summary = RunSummary {
        algorithm: spec.algo.name().into(),
        seed: spec.seed,
        episodes_requested: spec.episodes,
        episodes,
        env_steps,
        updates,
        wall_s: records.last().map_or(0.0, |r| r.wall_s),
        interrupted: episodes < spec.episodes,
        model_config_sha256: model.config_sha256().into(),
        last10,
        policy: "policy.onnx".into(),
        selected_episode,
    };
    write_atomic(
        &spec.out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(summary)
}
