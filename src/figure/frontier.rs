//! The frontier of calm against well-being: changes of behaviour per minute
//! (log scale) against physiological well-being, one point per `sim --json`
//! run, one line per policy across its holds. Where a policy sits on it says
//! what its calm costs; a point above and left of another is better on both.
//! An estimate of what calm costs at least ([`crate::eval::sawtooth`]) may
//! be drawn through one run.

use anyhow::{Context, Result, anyhow};
use plotters::prelude::*;
use serde_json::Value;
use std::path::Path;

/// One run, as `sim --json` reports it.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// The line it belongs to (the policy).
    pub label: String,
    pub hold_steps: u32,
    /// The margin that keeps the running behaviour (0: none).
    pub switch_cost: f64,
    pub episodes: usize,
    pub survived: usize,
    pub physiological: f64,
    pub social: f64,
    pub changes_per_minute: f64,
    pub mean_behaviour_s: f64,
}

impl Point {
    /// The point of one `sim --json` report, labelled `label` (else its
    /// policy's name).
    pub fn from_sim_json(text: &str, label: Option<&str>) -> Result<Point> {
        let v: Value = serde_json::from_str(text).context("not JSON")?;
        let num = |path: &[&str]| -> Result<f64> {
            path.iter()
                .try_fold(&v, |v, k| v.get(k))
                .and_then(Value::as_f64)
                .ok_or_else(|| {
                    anyhow!("no number at {} (not `sim --json` output?)", path.join("."))
                })
        };
        let policy = v.get("policy").and_then(Value::as_str).unwrap_or("policy");
        Ok(Point {
            label: label.unwrap_or(policy).to_string(),
            hold_steps: num(&["hold_steps"])? as u32,
            // Reports from before switching costs have none.
            switch_cost: num(&["switch_cost"]).unwrap_or(0.0),
            episodes: v
                .get("episodes")
                .and_then(Value::as_array)
                .map_or(0, Vec::len),
            survived: num(&["survived"])? as usize,
            physiological: num(&["mean", "physiological_wellbeing"])?,
            social: num(&["mean", "social_wellbeing"])?,
            changes_per_minute: num(&["behaviour", "changes_per_minute"])?,
            mean_behaviour_s: num(&["behaviour", "mean_s"])?,
        })
    }
}

/// The points as a Markdown table, in the order given.
pub fn table(points: &[Point]) -> String {
    let mut out = String::from(
        "| policy | hold | switch cost | survived | physiological | social | changes / min | mean behaviour (s) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for p in points {
        out += &format!(
            "| {} | {} | {} | {}/{} | {:.2} | {:.2} | {:.1} | {:.2} |\n",
            p.label,
            p.hold_steps,
            p.switch_cost,
            p.survived,
            p.episodes,
            p.physiological,
            p.social,
            p.changes_per_minute,
            p.mean_behaviour_s
        );
    }
    out
}

const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// A curve drawn beside the runs: `(changes per minute, well-being)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// Draws the points to `path` (PNG), a dashed line at `target_changes` a
/// minute, and `curve` dashed. [`super::load_font`] must have run.
pub fn draw(
    path: &Path,
    points: &[Point],
    target_changes: f64,
    curve: Option<&Curve>,
) -> Result<()> {
    if points.is_empty() {
        return Err(anyhow!("{}: no points to draw", path.display()));
    }
    let root = BitMapBackend::new(path, (1200, 800)).into_drawing_area();
    paint(&root, points, target_changes, curve)
        .map_err(|e| anyhow!("drawing {}: {e}", path.display()))
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn paint(
    root: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    points: &[Point],
    target: f64,
    curve: Option<&Curve>,
) -> DrawResult {
    root.fill(&WHITE)?;
    let fold = |f: fn(f64, f64) -> f64, init: f64, g: fn(&Point) -> f64| {
        points.iter().map(g).fold(init, f)
    };
    let x_lo = fold(f64::min, target, |p| p.changes_per_minute).max(0.1) / 1.3;
    let x_hi = fold(f64::max, target, |p| p.changes_per_minute) * 1.3;
    let y_lo = fold(f64::min, f64::INFINITY, |p| p.physiological) - 0.4;
    let y_hi = fold(f64::max, f64::NEG_INFINITY, |p| p.physiological) + 0.3;
    let mut chart = ChartBuilder::on(root)
        .caption(
            "Calm against well-being: each policy held 1, 2, ... ticks, or at a switching cost c",
            ("sans-serif", 26),
        )
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d((x_lo..x_hi).log_scale(), y_lo..y_hi)?;
    chart
        .configure_mesh()
        .x_desc("behaviour changes per minute (log scale)")
        .y_desc("physiological well-being")
        .axis_desc_style(("sans-serif", 20))
        .label_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    chart.draw_series(DashedLineSeries::new(
        [(target, y_lo), (target, y_hi)],
        8,
        6,
        BLACK.mix(0.5).stroke_width(2),
    ))?;
    if let Some(c) = curve {
        let inside: Vec<(f64, f64)> = c
            .points
            .iter()
            .copied()
            .filter(|&(x, y)| (x_lo..=x_hi).contains(&x) && (y_lo..=y_hi).contains(&y))
            .collect();
        let grey = BLACK.mix(0.45);
        chart
            .draw_series(DashedLineSeries::new(inside, 4, 4, grey.stroke_width(2)))?
            .label(c.label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], grey.stroke_width(2)));
    }
    let mut labels: Vec<&str> = Vec::new();
    for p in points {
        if !labels.contains(&p.label.as_str()) {
            labels.push(&p.label);
        }
    }
    for (k, label) in labels.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let mut line: Vec<&Point> = points.iter().filter(|p| p.label == *label).collect();
        line.sort_by(|a, b| a.changes_per_minute.total_cmp(&b.changes_per_minute));
        let xy: Vec<(f64, f64)> = line
            .iter()
            .map(|p| (p.changes_per_minute, p.physiological))
            .collect();
        chart
            .draw_series(LineSeries::new(xy.clone(), colour.stroke_width(2)))?
            .label(label.to_string())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], colour.stroke_width(3)));
        chart.draw_series(line.iter().map(|p| {
            EmptyElement::at((p.changes_per_minute, p.physiological))
                + Circle::new((0, 0), 5, colour.filled())
                + Text::new(
                    if p.switch_cost > 0.0 {
                        format!("c={}", p.switch_cost)
                    } else {
                        format!("{}", p.hold_steps)
                    },
                    (6, -18),
                    ("sans-serif", 14).into_font().color(&colour),
                )
        }))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 16))
        .draw()?;
    root.present()?;
    Ok(())
}
