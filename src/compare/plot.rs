//! The article's Figures 5-8, redrawn as PNG: per episode, the mean over
//! runs of the smoothed curves, one line per algorithm, with a band of +-1
//! sample standard deviation of the smoothed per-run curves; each baseline
//! a dashed flat line at its mean over episodes.
//!
//! Text is drawn in the figures' font ([`crate::figure::load_font`]).

use super::baselines::BaselineData;
use super::{AlgoStats, Metric};
use crate::learn::algo::Algo;
use anyhow::{Result, anyhow};
use plotters::prelude::*;
use std::path::Path;

/// The article's four figures (file name, metric, its caption), and ours
/// of behaviour over time.
pub const FIGURES: [(&str, Metric, &str); 5] = [
    (
        "fig5_reward.png",
        Metric::Reward,
        "Average reward per episode",
    ),
    ("fig6_steps.png", Metric::Steps, "Average steps per episode"),
    (
        "fig7_physiological.png",
        Metric::Physiological,
        "Average physiological well-being per episode",
    ),
    (
        "fig8_social.png",
        Metric::Social,
        "Average social well-being per episode",
    ),
    (
        "behaviour_changes.png",
        Metric::Changes,
        "Behaviour changes per minute per episode",
    ),
];

/// Draws one figure for `metric` to `path`. [`crate::figure::load_font`]
/// must have run.
pub fn figure(
    path: &Path,
    metric: Metric,
    caption: &str,
    algos: &[(Algo, &AlgoStats)],
    baselines: &[BaselineData],
) -> Result<()> {
    draw(path, metric, caption, algos, baselines)
        .map_err(|e| anyhow!("drawing {}: {e}", path.display()))
}

fn draw(
    path: &Path,
    metric: Metric,
    caption: &str,
    algos: &[(Algo, &AlgoStats)],
    baselines: &[BaselineData],
) -> Result<(), Box<dyn std::error::Error>> {
    let episodes = algos.iter().map(|(_, s)| s.episodes).max().unwrap_or(1);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, s) in algos {
        let c = s.curve(metric);
        for (m, sd) in c.mean.iter().zip(&c.std) {
            let sd = if sd.is_finite() { *sd } else { 0.0 };
            lo = lo.min(m - sd);
            hi = hi.max(m + sd);
        }
    }
    let levels: Vec<f64> = baselines.iter().map(|b| b.stats(metric).mean).collect();
    for v in &levels {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    // Whole numbers unless the axis spans only a few units.
    let digits = if hi - lo >= 20.0 { 0 } else { 2 };
    let runs: Vec<usize> = algos.iter().map(|(_, s)| s.runs).collect();
    let runs = if runs.iter().all(|r| *r == runs[0]) {
        format!("{} runs", runs[0])
    } else {
        "runs per algorithm in table.md".into()
    };

    let root = BitMapBackend::new(path, (1100, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 28))
        .margin(16)
        .margin_right(36)
        .x_label_area_size(56)
        .y_label_area_size(80)
        .build_cartesian_2d(1.0..episodes.max(2) as f64, (lo - pad)..(hi + pad))?;
    chart
        .configure_mesh()
        .x_desc(format!(
            "episode ({runs}; 20-episode causal moving average, zero initial state)"
        ))
        .y_desc(format!("{} (band: +-1 s.d. over runs)", metric.label()))
        .light_line_style(RGBColor(238, 238, 238))
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.digits$}"))
        .axis_desc_style(("sans-serif", 18))
        .label_style(("sans-serif", 16))
        .draw()?;
    for (i, (algo, s)) in algos.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let c = s.curve(metric);
        let x = |e: usize| (e + 1) as f64;
        if c.std.iter().all(|v| v.is_finite()) {
            let upper = c
                .mean
                .iter()
                .zip(&c.std)
                .enumerate()
                .map(|(e, (m, sd))| (x(e), m + sd));
            let lower: Vec<(f64, f64)> = c
                .mean
                .iter()
                .zip(&c.std)
                .enumerate()
                .map(|(e, (m, sd))| (x(e), m - sd))
                .collect();
            let outline: Vec<(f64, f64)> = upper.chain(lower.into_iter().rev()).collect();
            chart.draw_series(std::iter::once(Polygon::new(
                outline,
                color.mix(0.15).filled(),
            )))?;
        }
        chart
            .draw_series(LineSeries::new(
                c.mean.iter().enumerate().map(|(e, m)| (x(e), *m)),
                color.stroke_width(2),
            ))?
            .label(algo.name())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
            });
    }
    let ends = [1.0, episodes.max(2) as f64];
    for (i, (b, level)) in baselines.iter().zip(levels).enumerate() {
        // Greys and black, apart from the algorithms' palette.
        let color = [BLACK, RGBColor(110, 110, 110), RGBColor(170, 170, 170)][i % 3];
        chart
            .draw_series(DashedLineSeries::new(
                ends.map(|x| (x, level)),
                10,
                6,
                color.stroke_width(2),
            ))?
            .label(format!(
                "{} (mean of {} episodes)",
                b.name,
                b.episodes.len()
            ))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 10, y)], color.stroke_width(3))
            });
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 18))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()?;
    root.present()?;
    Ok(())
}
