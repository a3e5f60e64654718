//! A sweep on disk: `OUT/sweep.yaml` (what was asked for) and one
//! `mini-decision train` directory per run, `OUT/<algo>/seed-<k>/`. Here a
//! run directory is read back and checked against the sweep, so a missing,
//! half-written or mismatched run is named rather than averaged.

use super::{Metric, RunData};
use crate::files::write_atomic;
use crate::learn::algo::Algo;
use crate::learn::hyper::Hyper;
use crate::learn::metrics_csv;
use crate::learn::run::{RunSpec, RunSummary};
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

pub const SWEEP_FILE: &str = "sweep.yaml";
/// `OUT/hyper/`: the hyperparameter files given with `--hyper`.
pub const HYPER_DIR: &str = "hyper";

/// What a sweep asks for, written to `OUT/sweep.yaml` when it starts; a
/// resumed sweep or `--aggregate-only` is held to it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// In `Algo::ALL` order.
    #[serde(with = "algo_names")]
    pub algos: Vec<Algo>,
    /// Seeds 0 .. runs - 1.
    pub runs: u32,
    pub episodes: u32,
    pub max_steps: u32,
    pub model_config_sha256: String,
    /// Of the simulated world's configuration, canonical form as for the model.
    pub sim_config_sha256: String,
    /// Hyperparameters given instead of an algorithm's preset (`compare
    /// --hyper ALGO=FILE`), by algorithm name, as the YAML text `train`
    /// writes. Each is also `OUT/hyper/<algo>.yaml`, the file its runs train
    /// with, so a plan's commands need nothing outside OUT.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub hyper: BTreeMap<String, String>,
}

mod algo_names {
    use crate::learn::algo::Algo;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(algos: &[Algo], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(algos.iter().map(|a| a.name()))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Algo>, D::Error> {
        Vec::<String>::deserialize(d)?
            .iter()
            .map(|n| n.parse().map_err(serde::de::Error::custom))
            .collect()
    }
}

impl Sweep {
    pub fn seeds(&self) -> impl Iterator<Item = u64> + use<> {
        0..u64::from(self.runs)
    }

    /// The run directory of one (algorithm, seed).
    pub fn run_dir(out: &Path, algo: Algo, seed: u64) -> PathBuf {
        out.join(algo.name()).join(format!("seed-{seed}"))
    }

    /// The one place a sweep's run is specified: `compare` trains it with
    /// `mini-decision train` on these fields, and a run directory is checked
    /// against them.
    pub fn run_spec(&self, out: &Path, algo: Algo, seed: u64) -> RunSpec {
        RunSpec {
            algo,
            hyper: self.hyper(algo),
            episodes: self.episodes,
            max_steps: self.max_steps,
            seed,
            out: Self::run_dir(out, algo, seed),
            checkpoint_every: None,
        }
    }

    /// What `algo`'s runs train with: its `--hyper` file, else its preset.
    pub fn hyper(&self, algo: Algo) -> Hyper {
        match self.hyper.get(algo.name()) {
            Some(text) => algo
                .hyper_from_yaml(text, SWEEP_FILE)
                .expect("checked when the sweep was made or loaded"),
            None => algo.preset(),
        }
    }

    /// `OUT/hyper/<algo>.yaml` where `algo` has hyperparameters of its own.
    pub fn hyper_file(&self, out: &Path, algo: Algo) -> Option<PathBuf> {
        self.hyper
            .contains_key(algo.name())
            .then(|| hyper_path(out, algo.name()))
    }

    /// Where `algo`'s hyperparameters come from, for messages.
    pub fn hyper_origin(&self, out: &Path, algo: Algo) -> String {
        match self.hyper_file(out, algo) {
            Some(p) => p.display().to_string(),
            None => format!("the preset config/algorithms/{}.yaml", algo.name()),
        }
    }

    /// Each `hyper` entry names an algorithm of the sweep and parses as its
    /// hyperparameters.
    pub fn check(&self) -> Result<()> {
        for (name, text) in &self.hyper {
            let algo: Algo = name.parse()?;
            if !self.algos.contains(&algo) {
                bail!("hyperparameters are given for {name}, which the sweep does not train");
            }
            algo.hyper_from_yaml(text, &format!("the hyperparameters for {name}"))?;
        }
        Ok(())
    }

    /// Writes `OUT/hyper/<algo>.yaml` for each algorithm with its own
    /// hyperparameters (again on a resume: they are the sweep's own).
    pub fn write_hyper_files(&self, out: &Path) -> Result<()> {
        if self.hyper.is_empty() {
            return Ok(());
        }
        let dir = out.join(HYPER_DIR);
        fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        for (name, text) in &self.hyper {
            write_atomic(&hyper_path(out, name), text.as_bytes())?;
        }
        Ok(())
    }

    /// The same sweep command, as `compare` would be asked to run it.
    pub fn command(&self, out: &Path) -> String {
        let algos: Vec<&str> = self.algos.iter().map(|a| a.name()).collect();
        let mut line = format!(
            "mini-decision compare --algos {} --runs {} --episodes {} --max-steps {} --out {}",
            algos.join(","),
            self.runs,
            self.episodes,
            self.max_steps,
            super::shell::word(&out.display().to_string())
        );
        for algo in &self.algos {
            if let Some(p) = self.hyper_file(out, *algo) {
                let arg = format!("{}={}", algo.name(), p.display());
                let _ = write!(line, " --hyper {}", super::shell::word(&arg));
            }
        }
        line
    }

    pub fn load(out: &Path) -> Result<Option<Sweep>> {
        let path = out.join(SWEEP_FILE);
        if !path.exists() {
            return Ok(None);
        }
        let text =
            fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
        let sweep: Sweep =
            yaml_serde::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        sweep
            .check()
            .with_context(|| format!("checking {}", path.display()))?;
        Ok(Some(sweep))
    }

    pub fn save(&self, out: &Path) -> Result<()> {
        fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        write_atomic(
            &out.join(SWEEP_FILE),
            yaml_serde::to_string(self)?.as_bytes(),
        )?;
        Ok(())
    }

    /// Fails, naming each difference, unless `other` asks for the same
    /// sweep, or for it with more runs per algorithm: run k is seed k either
    /// way, so the finished runs stay valid (the caller then saves `other`).
    pub fn ensure_same(&self, other: &Sweep, out: &Path) -> Result<()> {
        let mut diffs = String::new();
        let mut field = |name: &str, was: String, now: String| {
            if was != now {
                let _ = write!(diffs, "\n  {name}: {was} there, {now} now");
            }
        };
        let names = |s: &Sweep| {
            s.algos
                .iter()
                .map(|a| a.name())
                .collect::<Vec<_>>()
                .join(",")
        };
        field("algos", names(self), names(other));
        if other.runs < self.runs {
            field(
                "runs",
                self.runs.to_string(),
                format!("{} (a sweep may grow, not shrink)", other.runs),
            );
        }
        field(
            "episodes",
            self.episodes.to_string(),
            other.episodes.to_string(),
        );
        field(
            "max_steps",
            self.max_steps.to_string(),
            other.max_steps.to_string(),
        );
        field(
            "model_config_sha256",
            self.model_config_sha256.clone(),
            other.model_config_sha256.clone(),
        );
        field(
            "sim_config_sha256",
            self.sim_config_sha256.clone(),
            other.sim_config_sha256.clone(),
        );
        for algo in Algo::ALL {
            let origin = |s: &Sweep| {
                s.hyper
                    .get(algo.name())
                    .map_or("the preset".to_string(), |t| {
                        format!("{} (given)", digest(t))
                    })
            };
            field(
                &format!("hyper {}", algo.name()),
                origin(self),
                origin(other),
            );
        }
        if !diffs.is_empty() {
            bail!(
                "{} belongs to a different sweep:{diffs}\n\
                 resume with the parameters in its {SWEEP_FILE}, or use another --out",
                out.display()
            );
        }
        Ok(())
    }
}

/// `OUT/hyper/<name>.yaml`.
fn hyper_path(out: &Path, name: &str) -> PathBuf {
    out.join(HYPER_DIR).join(format!("{name}.yaml"))
}

/// A short fingerprint of a hyperparameter text, for messages.
fn digest(text: &str) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(text.as_bytes())
        .iter()
        .take(6)
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// What a run directory holds.
#[derive(Debug, PartialEq)]
pub enum RunState {
    Finished(RunData),
    /// No directory at all.
    Missing,
    /// There, but not a finished run of this sweep: why.
    Incomplete(String),
}

/// Reads `dir` and checks it is the finished run `spec` of `sweep`.
pub fn check_run(sweep: &Sweep, spec: &RunSpec) -> RunState {
    let dir = &spec.out;
    if !dir.exists() {
        return RunState::Missing;
    }
    match read_run(sweep, spec) {
        Ok(data) => RunState::Finished(data),
        Err(e) => RunState::Incomplete(format!("{e:#}")),
    }
}

/// `what` of a file against the sweep's: an error saying both if they differ.
pub(super) fn same(what: &str, got: String, want: String, theirs: &str) -> Result<()> {
    if got != want {
        bail!("{what} is {got}, {theirs} {want}");
    }
    Ok(())
}

fn read_run(sweep: &Sweep, spec: &RunSpec) -> Result<RunData> {
    let dir = &spec.out;
    let summary_path = dir.join("summary.json");
    if !summary_path.exists() {
        bail!("no summary.json (still running, killed, or failed)");
    }
    let summary: RunSummary =
        serde_json::from_str(&fs::read_to_string(&summary_path).context("reading summary.json")?)
            .context("parsing summary.json")?;
    let want = |what: &str, got: String, want: String| same(what, got, want, "the sweep asks for");
    want(
        "the algorithm",
        summary.algorithm.clone(),
        spec.algo.name().into(),
    )?;
    want("the seed", summary.seed.to_string(), spec.seed.to_string())?;
    if summary.interrupted {
        bail!(
            "interrupted after {} of {} episodes",
            summary.episodes,
            summary.episodes_requested
        );
    }
    want(
        "the episode count",
        summary.episodes.to_string(),
        spec.episodes.to_string(),
    )?;
    want(
        "the model configuration",
        summary.model_config_sha256.clone(),
        sweep.model_config_sha256.clone(),
    )?;

    let hyper_text = fs::read_to_string(dir.join("hyperparameters.yaml"))
        .context("reading hyperparameters.yaml")?;
    let effective: yaml_serde::Value =
        yaml_serde::from_str(&hyper_text).context("parsing hyperparameters.yaml")?;
    let max_steps = effective
        .get("max_steps")
        .and_then(yaml_serde::Value::as_u64)
        .context("hyperparameters.yaml has no max_steps")?;
    want(
        "max_steps",
        max_steps.to_string(),
        spec.max_steps.to_string(),
    )?;
    // Both sides through YAML text, as `train` writes it, so that number
    // formatting cannot make equal values differ.
    let preset: yaml_serde::Value = yaml_serde::from_str(&yaml_serde::to_string(&spec.hyper)?)?;
    if effective.get("hyperparameters") != Some(&preset) {
        bail!(
            "its hyperparameters differ from the sweep's, {}",
            sweep.hyper_origin(
                dir.parent().and_then(Path::parent).unwrap_or(dir),
                spec.algo
            )
        );
    }

    let csv = fs::read_to_string(dir.join("metrics.csv")).context("reading metrics.csv")?;
    let episodes = parse_metrics(&csv).context("metrics.csv")?;
    if episodes.len() != summary.episodes as usize {
        bail!(
            "metrics.csv has {} episodes, summary.json says {}",
            episodes.len(),
            summary.episodes
        );
    }
    Ok(RunData {
        seed: spec.seed,
        episodes,
        wall_s: summary.wall_s,
    })
}

/// The four metrics and the social reward of each row of `metrics.csv`.
pub fn parse_metrics(csv: &str) -> Result<Vec<[f64; Metric::COUNT]>> {
    Ok(metrics_csv::read(csv)?
        .iter()
        .map(metrics_csv::MetricsRow::comparison_metrics)
        .collect())
}
