//! One training run on Mini's environment, written to its own directory:
//! `metrics.csv`, `hyperparameters.yaml`, `policy.onnx`, `summary.json`.
//! A sweep is many such directories, so any job scheduler can run them.

use super::algo::Algo;
use super::hyper::Hyper;
use super::offpolicy::{Budget, EpisodeRecord, train_value};
use super::ppo::train_ppo;
use super::sac::train_sac;
use super::task::{MINI_SCALE, MiniTask, Task};
use crate::env::{Env, EnvOptions};
use crate::model::{Model, OBS_SIZE};
use crate::world::SimConfig;
use anyhow::{Context, Result};
use serde::Serialize;
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

pub const METRICS_HEADER: &str =
    "episode,reward,steps,physiological_wellbeing,social_wellbeing,social_reward,env_steps,wall_s";

/// What to train.
#[derive(Clone, Debug)]
pub struct RunSpec {
    pub algo: Algo,
    pub hyper: Hyper,
    pub episodes: u32,
    pub max_steps: u32,
    pub seed: u64,
    pub out: PathBuf,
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
}

#[derive(Clone, Copy, Debug, Serialize, serde::Deserialize, PartialEq)]
pub struct Last10 {
    pub reward: f64,
    pub steps: f64,
    pub physiological_wellbeing: f64,
    pub social_wellbeing: f64,
    pub social_reward: f64,
}

/// Writes `bytes` to `path` through a temporary file and a rename, so a
/// reader never sees half a file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    fs::rename(&tmp, path)
        .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
}

fn csv_row(r: &EpisodeRecord) -> String {
    let m = r.metrics.expect("Mini episodes carry metrics");
    format!(
        "{},{},{},{},{},{},{},{:.3}",
        r.episode,
        r.reward,
        r.steps,
        m.physiological_wellbeing,
        m.social_wellbeing,
        m.social_reward,
        r.env_steps,
        r.wall_s
    )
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
        serde_yaml::to_string(&effective)?.as_bytes(),
    )?;
    let csv_path = spec.out.join("metrics.csv");
    let mut csv = BufWriter::new(
        File::create(&csv_path).with_context(|| format!("creating {}", csv_path.display()))?,
    );
    writeln!(csv, "{METRICS_HEADER}")?;

    let env = Env::new(
        model.clone(),
        sim,
        EnvOptions {
            max_steps: spec.max_steps,
            ..EnvOptions::default()
        },
    );
    let mut task = MiniTask(env);
    let budget = Budget {
        episodes: Some(spec.episodes),
        env_steps: None,
    };
    let mut records: Vec<EpisodeRecord> = Vec::new();
    let mut io_error = None;
    let record = |r: &EpisodeRecord| {
        let res = writeln!(csv, "{}", csv_row(r)).and_then(|_| csv.flush());
        if let Err(e) = res {
            io_error.get_or_insert(e);
        }
        records.push(*r);
        on_episode(r);
    };
    let (shift, scale) = task.normalisation();
    debug_assert_eq!(scale.as_slice(), MINI_SCALE.as_slice());
    let (seed, task) = (spec.seed, &mut task);
    // Value nets export their expected action values; PPO's and SAC's
    // actors their logits, whose argmax is the policy's mode.
    let (graph, updates) = match &spec.hyper {
        Hyper::Value(hp) => {
            let l = train_value(task, hp, seed, budget, stop, record);
            let support = l.support().map(|s| s.atoms.as_slice());
            (l.network().to_graph(&shift, &scale, support), l.updates())
        }
        Hyper::Ppo(hp) => {
            let l = train_ppo(task, hp, seed, budget, stop, record);
            (l.network().to_graph(&shift, &scale, None), l.updates())
        }
        Hyper::Sac(hp) => {
            let l = train_sac(task, hp, seed, budget, stop, record);
            (l.network().to_graph(&shift, &scale, None), l.updates())
        }
    };
    if let Some(e) = io_error {
        return Err(e).with_context(|| format!("writing {}", csv_path.display()));
    }

    let episodes = records.len() as u32;
    let env_steps = records.last().map_or(0, |r| r.env_steps);
    let metadata = [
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
    let policy_path = spec.out.join("policy.onnx");
    write_atomic(&policy_path, &graph.to_onnx(&metadata))?;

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
    };
    write_atomic(
        &spec.out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(summary)
}
