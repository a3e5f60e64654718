//! What aggregation writes: `table.md` for people and `results.json` with
//! the same numbers for machines, beside the figures.

use super::plot::{self, FIGURES};
use super::runs::Sweep;
use super::{AlgoStats, LAST, MeanStd, Metric, STABLE_HOLD};
use crate::learn::algo::Algo;
use crate::learn::run::write_atomic;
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
    /// Wall time of the training this invocation did, and its `--jobs`.
    pub trained: Option<(f64, usize, usize)>,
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
        if let Some((wall, trained, jobs)) = self.trained {
            let _ = write!(
                line,
                "; this invocation trained {trained} of them in {wall:.1} s wall with --jobs {jobs}"
            );
        }
        line.push('.');
        line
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
        t.push_str(
            "| algorithm | runs | reward | steps | physiological well-being | social well-being \
             | social reward | episodes to stabilise | wall time per run (s) |\n\
             |---|---|---|---|---|---|---|---|---|\n",
        );
        for (algo, st) in &self.stats {
            let cell = |m: Metric, digits: usize| pm(st.last10(m), digits);
            let _ = writeln!(
                t,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                algo.name(),
                st.runs,
                cell(Metric::Reward, 1),
                cell(Metric::Steps, 1),
                cell(Metric::Physiological, 2),
                cell(Metric::Social, 2),
                cell(Metric::SocialReward, 1),
                st.episodes_to_stabilise
                    .map_or_else(|| "-".to_string(), |e| e.to_string()),
                pm(st.wall_s, 1),
            );
        }
        for (algo, why) in &self.left_out {
            let _ = writeln!(
                t,
                "| {} | left out: {} | | | | | | | |",
                algo.name(),
                why.replace('|', "/")
            );
        }
        let _ = write!(
            t,
            "\nCommand: `{}`\n\n{}\n\nFigures: fig5_reward.png, fig6_steps.png, \
             fig7_physiological.png, fig8_social.png ({SMOOTHING}; band: {BAND}).\n",
            s.command(self.out),
            self.time_line()
        );
        t
    }

    pub fn results_json(&self) -> Value {
        let ms = |m: MeanStd| json!({ "mean": m.mean, "std": m.std });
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
        json!({
            "command": self.sweep.command(self.out),
            "sweep": self.sweep,
            "definitions": {
                "last10": format!("mean over runs (sample std) of each run's mean over its last {LAST} episodes"),
                "smoothing": SMOOTHING,
                "band": BAND,
                "episodes_to_stabilise": STABILISATION,
            },
            "total_run_wall_s": self.total_run_wall_s(),
            "invocation": self.trained.map(|(wall, trained, jobs)| json!({
                "trained_runs": trained, "wall_s": wall, "jobs": jobs
            })),
            "algorithms": algorithms,
            "left_out": left_out,
        })
    }

    /// Writes `table.md`, `results.json` and the four figures into `out`.
    pub fn write(&self, font: Option<&Path>) -> Result<()> {
        plot::load_font(font)?;
        write_atomic(&self.out.join("table.md"), self.table_md().as_bytes())?;
        write_atomic(
            &self.out.join("results.json"),
            serde_json::to_string_pretty(&self.results_json())?.as_bytes(),
        )?;
        let algos: Vec<(Algo, &AlgoStats)> = self.stats.iter().map(|(a, s)| (*a, s)).collect();
        for (file, metric, caption) in FIGURES {
            plot::figure(&self.out.join(file), metric, caption, &algos)?;
        }
        Ok(())
    }
}

/// `mean +- std`, or the mean alone where a single run has no spread.
fn pm(m: MeanStd, digits: usize) -> String {
    if m.std.is_finite() {
        format!("{:.*} ± {:.*}", digits, m.mean, digits, m.std)
    } else {
        format!("{:.*}", digits, m.mean)
    }
}
