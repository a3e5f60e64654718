//! What aggregation writes: `table.md` for people and `results.json` with
//! the same numbers for machines, beside the figures.

use super::baselines::BaselineData;
use super::plot::{self, FIGURES};
use super::runs::Sweep;
use super::{AlgoStats, LAST, MeanStd, Metric, STABLE_HOLD};
use crate::files::write_atomic;
use crate::learn::algo::Algo;
use anyhow::Result;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

/// Everything the outputs say.
pub struct Report<'a> {
    pub sweep: &'a Sweep,
    pub out: &'a Path,
    /// In `Algo::ALL` order.
    pub stats: Vec<(Algo, AlgoStats)>,
    /// Algorithms not aggregated (`--partial`), with why.
    pub left_out: Vec<(Algo, String)>,
    /// Reference policies (`OUT/baselines/`), by name.
    pub baselines: Vec<BaselineData>,
    /// Wall time of the training this invocation did, and its `--jobs`.
    pub trained: Option<(f64, usize, usize)>,
}

impl Report<'_> {
    /// The `compare` command that makes this sweep again, baselines included
    /// (`--model-config`/`--sim-config` are recorded by their hashes only).
    fn command(&self) -> String {
        let names: Vec<&str> = self.baselines.iter().map(|b| b.name.as_str()).collect();
        let baselines = if names.is_empty() {
            "none".to_string()
        } else {
            names.join(",")
        };
        format!("{} --baselines {baselines}", self.sweep.command(self.out))
    }
}

const SMOOTHING: &str = "scipy.signal.lfilter([1/20]*20, 1, x) per run: a causal 20-episode moving average with zero initial state";
const BAND: &str = "+-1 sample standard deviation over runs of the smoothed per-run curves";
const STABILISATION: &str = "first episode from which the trailing 20-episode mean of the mean reward curve stays within 10% of its range of its final value, for at least the last 10 episodes; null: not stabilised (docs/decisions/0010-compare-metrics.md)";

impl Report<'_> {
    pub fn total_run_wall_s(&self) -> f64 {
        self.stats.iter().map(|(_, s)| s.wall_s_total).sum()
    }

    fn time_line(&self) -> String {
        let runs: usize = self.stats.iter().map(|(_, s)| s.runs).sum();
        let mut line = format!(
            "Training time: {:.1} s summed over the {runs} runs aggregated",
            self.total_run_wall_s()
        );
        if let Some((wall, trained, jobs)) = self.trained.filter(|t| t.1 > 0) {
            let _ = write!(
                line,
                "; this invocation trained {trained} of them in {wall:.1} s wall with --jobs {jobs}"
            );
        }
        line.push('.');
        line
    }

    /// The planner's mean reward per episode, if it was played.
    fn planner_reward(&self) -> Option<f64> {
        self.baselines
            .iter()
            .find(|b| b.name == "planner")
            .map(|b| b.stats(Metric::Reward).mean)
    }

    pub fn table_md(&self) -> String {
        let s = self.sweep;
        let mut t = format!(
            "# Comparison: {} runs x {} episodes (at most {} steps each)\n\n\
             Per algorithm: mean ± sample standard deviation over runs of each run's mean \
             over its last {LAST} training episodes; episodes until the mean reward curve \
             stabilises (its trailing 20-episode mean stays within 10% of its range of its \
             final value, for at least the last {STABLE_HOLD} episodes; `-`: not stabilised; \
             docs/decisions/0010-compare-metrics.md); training wall time per run.\n\n",
            s.runs, s.episodes, s.max_steps
        );
        let planner = self.planner_reward();
        t.push_str(
            "| algorithm | runs | reward | steps | physiological well-being | social well-being \
             | social reward | changes / min | episodes to stabilise | wall time per run (s) |",
        );
        t.push_str(if planner.is_some() {
            " reward / planner's |\n|---|---|---|---|---|---|---|---|---|---|---|\n"
        } else {
            "\n|---|---|---|---|---|---|---|---|---|---|\n"
        });
        for (algo, st) in &self.stats {
            let cell = |m: Metric, digits: usize| pm(st.last10(m), digits);
            let _ = write!(
                t,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                algo.name(),
                st.runs,
                cell(Metric::Reward, 1),
                cell(Metric::Steps, 1),
                cell(Metric::Physiological, 2),
                cell(Metric::Social, 2),
                cell(Metric::SocialReward, 1),
                cell(Metric::Changes, 1),
                st.episodes_to_stabilise
                    .map_or_else(|| "-".to_string(), |e| e.to_string()),
                pm(st.wall_s, 1),
            );
            match planner {
                Some(p) => {
                    let _ = writeln!(t, " {:.1}% |", 100.0 * st.last10(Metric::Reward).mean / p);
                }
                None => t.push('\n'),
            }
        }
        for (algo, why) in &self.left_out {
            let _ = writeln!(
                t,
                "| {} | left out: {} | | | | | | | | |",
                algo.name(),
                why.replace('|', "/")
            );
        }
        if !self.baselines.is_empty() {
            t.push_str(&self.baselines_md());
        }
        let _ = write!(
            t,
            "\nCommand: `{}`\n\n{}\n\nFigures: fig5_reward.png, fig6_steps.png, \
             fig7_physiological.png, fig8_social.png, behaviour_changes.png ({SMOOTHING}; \
             band: {BAND}).\n",
            self.command(),
            self.time_line()
        );
        t
    }

    /// The reference policies: they do not learn, so mean ± standard
    /// deviation over their episodes (not over runs).
    fn baselines_md(&self) -> String {
        let mut t = String::from(
            "\nBaselines (no learning; `sim --baseline NAME --seed 0` over as many episodes, \
             seeds 0, 1, ...): mean ± sample standard deviation over episodes.\n\n\
             | baseline | episodes | reward | steps | physiological well-being | social well-being \
             | social reward | changes / min | survived | wall time (s) |\n|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for b in &self.baselines {
            let cell = |m: Metric, digits: usize| pm(b.stats(m), digits);
            let _ = writeln!(
                t,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {}/{} | {:.1} |",
                b.name,
                b.episodes.len(),
                cell(Metric::Reward, 1),
                cell(Metric::Steps, 1),
                cell(Metric::Physiological, 2),
                cell(Metric::Social, 2),
                cell(Metric::SocialReward, 1),
                cell(Metric::Changes, 1),
                b.survived,
                b.episodes.len(),
                b.wall_s,
            );
        }
        t
    }

    pub fn results_json(&self) -> Value {
        let ms = |m: MeanStd| json!({ "mean": m.mean, "std": m.std });
        let planner = self.planner_reward();
        let algorithms: Vec<Value> = self
            .stats
            .iter()
            .map(|(algo, st)| {
                let last10: serde_json::Map<String, Value> = Metric::ALL
                    .iter()
                    .map(|m| (m.key().to_string(), ms(st.last10(*m))))
                    .collect();
                let curves: serde_json::Map<String, Value> = Metric::ALL
                    .iter()
                    .map(|m| {
                        let c = st.curve(*m);
                        (m.key().to_string(), json!({ "mean": c.mean, "std": c.std }))
                    })
                    .collect();
                json!({
                    "algorithm": algo.name(),
                    "reward_fraction_of_planner": planner.map(|p| st.last10(Metric::Reward).mean / p),
                    "runs": st.runs,
                    "seeds": st.seeds,
                    "episodes": st.episodes,
                    "last10": last10,
                    "episodes_to_stabilise": st.episodes_to_stabilise,
                    "wall_s": ms(st.wall_s),
                    "wall_s_total": st.wall_s_total,
                    "curves": curves,
                })
            })
            .collect();
        let left_out: Vec<Value> = self
            .left_out
            .iter()
            .map(|(a, why)| json!({ "algorithm": a.name(), "why": why }))
            .collect();
        let baselines: Vec<Value> = self
            .baselines
            .iter()
            .map(|b| {
                let over: serde_json::Map<String, Value> = Metric::ALL
                    .iter()
                    .map(|m| (m.key().to_string(), ms(b.stats(*m))))
                    .collect();
                json!({
                    "baseline": b.name,
                    "policy": b.policy,
                    "first_seed": b.seed,
                    "episodes": b.episodes.len(),
                    "survived": b.survived,
                    "over_episodes": over,
                    "wall_s": b.wall_s,
                })
            })
            .collect();
        json!({
            "command": self.command(),
            "sweep": self.sweep,
            "definitions": {
                "last10": format!("mean over runs (sample std) of each run's mean over its last {LAST} episodes"),
                "smoothing": SMOOTHING,
                "band": BAND,
                "episodes_to_stabilise": STABILISATION,
                "over_episodes": "baselines: mean and sample std over their episodes, seeded first_seed, first_seed + 1, ...",
                "reward_fraction_of_planner": "the algorithm's last10 mean reward over the planner baseline's mean reward per episode",
            },
            "total_run_wall_s": self.total_run_wall_s(),
            "invocation": self.trained.map(|(wall, trained, jobs)| json!({
                "trained_runs": trained, "wall_s": wall, "jobs": jobs
            })),
            "algorithms": algorithms,
            "baselines": baselines,
            "left_out": left_out,
        })
    }

    /// Writes `table.md`, `results.json` and the four figures into `out`.
    pub fn write(&self, font: Option<&Path>) -> Result<()> {
        crate::figure::load_font(font)?;
        write_atomic(&self.out.join("table.md"), self.table_md().as_bytes())?;
        write_atomic(
            &self.out.join("results.json"),
            serde_json::to_string_pretty(&self.results_json())?.as_bytes(),
        )?;
        let algos: Vec<(Algo, &AlgoStats)> = self.stats.iter().map(|(a, s)| (*a, s)).collect();
        for (file, metric, caption) in FIGURES {
            // Runs recorded before a metric existed leave it out.
            let unknown = algos
                .iter()
                .any(|(_, s)| s.curve(metric).mean.iter().any(|v| !v.is_finite()))
                || self
                    .baselines
                    .iter()
                    .any(|b| !b.stats(metric).mean.is_finite());
            if unknown {
                continue;
            }
            plot::figure(
                &self.out.join(file),
                metric,
                caption,
                &algos,
                &self.baselines,
            )?;
        }
        Ok(())
    }
}

/// `mean +- std`, or the mean alone where a single run has no spread.
/// Mean ± sd; `-` for a metric the files did not record.
fn pm(m: MeanStd, digits: usize) -> String {
    if !m.mean.is_finite() {
        "-".to_string()
    } else if m.std.is_finite() {
        format!("{:.*} ± {:.*}", digits, m.mean, digits, m.std)
    } else {
        format!("{:.*}", digits, m.mean)
    }
}
