//! Reference policies beside the learned ones: the homeostatic heuristic and
//! the planner (the upper bound), each played by `mini-decision sim --json`
//! over as many episodes as the sweep trains, into
//! `OUT/baselines/<name>.json`. They do not learn, so each is summarised over
//! its episodes and drawn as a flat line.

use super::runs::{Sweep, same};
use super::{MeanStd, Metric, mean_std};
use anyhow::{Context, Result};
use serde::Deserialize;
use std::fs;
use std::path::{Path, PathBuf};

/// The sub-directory of a sweep that holds the baseline files.
pub const DIR: &str = "baselines";
/// What `compare` plays unless told otherwise.
pub const DEFAULT: &str = "heuristic,planner";
/// The baselines' episodes are seeded SEED, SEED + 1, ... (`sim --seed`).
pub const SEED: u64 = 0;

/// One baseline's episodes, checked against the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct BaselineData {
    /// The file's stem: `heuristic`, `planner`, ...
    pub name: String,
    /// What `sim` called the policy (the planner's label holds its budget).
    pub policy: String,
    pub seed: u64,
    pub survived: usize,
    /// The metrics per episode, in [`Metric::ALL`]'s order.
    pub episodes: Vec<[f64; Metric::COUNT]>,
    pub wall_s: f64,
}

impl BaselineData {
    /// Mean and sample standard deviation over the episodes.
    pub fn stats(&self, m: Metric) -> MeanStd {
        let xs: Vec<f64> = self.episodes.iter().map(|e| e[m as usize]).collect();
        mean_std(&xs)
    }
}

/// The part of `sim --json` read here.
#[derive(Deserialize)]
struct SimFile {
    policy: String,
    seed: u64,
    init: String,
    max_steps: u32,
    model_config_sha256: String,
    sim_config_sha256: String,
    wall_s: f64,
    survived: usize,
    episodes: Vec<SimEpisode>,
}

#[derive(Deserialize)]
struct SimEpisode {
    reward: f64,
    steps: f64,
    physiological_wellbeing: f64,
    social_wellbeing: f64,
    social_reward: f64,
    /// Absent from files older than the behaviour metrics: unknown.
    #[serde(default = "unknown")]
    changes_per_minute: f64,
}

fn unknown() -> f64 {
    f64::NAN
}

/// The file name for a baseline (`always:wait` becomes `always-wait`).
pub fn file_stem(baseline: &str) -> String {
    baseline.replace(':', "-")
}

pub fn path(out: &Path, baseline: &str) -> PathBuf {
    out.join(DIR).join(format!("{}.json", file_stem(baseline)))
}

/// The `sim` arguments that write a baseline's file (to standard output).
pub fn sim_args(sweep: &Sweep, baseline: &str) -> Vec<String> {
    vec![
        "sim".into(),
        "--baseline".into(),
        baseline.into(),
        "--episodes".into(),
        sweep.episodes.to_string(),
        "--max-steps".into(),
        sweep.max_steps.to_string(),
        "--seed".into(),
        SEED.to_string(),
        "--json".into(),
    ]
}

/// Reads `file` and checks it is a baseline of `sweep`: Ok(None) if there is
/// no such file, an error saying why if it is not one (half-written, another
/// configuration, fewer episodes).
pub fn read(sweep: &Sweep, file: &Path) -> Result<Option<BaselineData>> {
    if !file.exists() {
        return Ok(None);
    }
    let text = fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let sim: SimFile = serde_json::from_str(&text).context(
        "not a whole `sim --json` output (still running, killed, or from an older version)",
    )?;
    let want = |what: &str, got: String, want: String| same(what, got, want, "the sweep's is");
    want(
        "the episode count",
        sim.episodes.len().to_string(),
        sweep.episodes.to_string(),
    )?;
    want(
        "max_steps",
        sim.max_steps.to_string(),
        sweep.max_steps.to_string(),
    )?;
    want("the initial state", sim.init, "random".into())?;
    want(
        "the model configuration",
        sim.model_config_sha256,
        sweep.model_config_sha256.clone(),
    )?;
    want(
        "the simulated world's configuration",
        sim.sim_config_sha256,
        sweep.sim_config_sha256.clone(),
    )?;
    let name = file
        .file_stem()
        .and_then(|s| s.to_str())
        .context("a baseline file's name")?
        .to_string();
    Ok(Some(BaselineData {
        name,
        policy: sim.policy,
        seed: sim.seed,
        survived: sim.survived,
        episodes: sim
            .episodes
            .iter()
            .map(|e| {
                [
                    e.reward,
                    e.steps,
                    e.physiological_wellbeing,
                    e.social_wellbeing,
                    e.social_reward,
                    e.changes_per_minute,
                ]
            })
            .collect(),
        wall_s: sim.wall_s,
    }))
}

/// What [`read_all`] found: the good files by name, and the others as
/// (file, why).
pub struct Found {
    pub good: Vec<BaselineData>,
    pub bad: Vec<(PathBuf, String)>,
}

/// The baseline files in the sweep `out`.
pub fn read_all(sweep: &Sweep, out: &Path) -> Result<Found> {
    let dir = out.join(DIR);
    let mut files: Vec<PathBuf> = match fs::read_dir(&dir) {
        Ok(entries) => entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(e).with_context(|| format!("listing {}", dir.display())),
    };
    files.sort();
    let mut good = Vec::new();
    let mut bad = Vec::new();
    for f in files {
        match read(sweep, &f) {
            Ok(Some(b)) => good.push(b),
            Ok(None) => {}
            Err(e) => bad.push((f, format!("{e:#}"))),
        }
    }
    Ok(Found { good, bad })
}
