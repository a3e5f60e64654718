//! `mini-decision frontier`: `sim --json` runs on the frontier of calm
//! against well-being, as a table and a figure.

use anyhow::{Context, Result, ensure};
use clap::Args;
use mini_decision::eval::sawtooth;
use mini_decision::figure::{
    self,
    frontier::{Curve, Point},
};
use std::path::PathBuf;

#[derive(Args)]
pub struct FrontierArgs {
    /// `sim --json` reports, each `FILE` or `LABEL=FILE`; the runs of one
    /// label (by default the policy's name) form one line.
    #[arg(required = true, value_name = "[LABEL=]FILE")]
    runs: Vec<String>,
    /// Draw the frontier to this PNG file.
    #[arg(long, value_name = "PNG")]
    out: Option<PathBuf>,
    /// Where the dashed line of the target rate stands.
    #[arg(long, default_value_t = 20.0)]
    target_changes_per_minute: f64,
    /// TrueType font for the figure (default: $MINI_DECISION_FONT, then the
    /// embedded DejaVu Sans).
    #[arg(long, value_name = "FILE", requires = "out")]
    font: Option<PathBuf>,
    /// Draw and tabulate the sawtooth estimate of what calm costs at least
    /// (docs/decisions/0033) through this run, one of the runs given by
    /// its label (or file).
    #[arg(long, value_name = "LABEL")]
    estimate_from: Option<String>,
    #[command(flatten)]
    model: super::ModelArgs,
}

pub fn run(args: &FrontierArgs) -> Result<()> {
    ensure!(
        args.target_changes_per_minute > 0.0,
        "--target-changes-per-minute must be positive"
    );
    let mut points = Vec::new();
    let mut from = None;
    for run in &args.runs {
        let (label, file) = match run.split_once('=') {
            Some((l, f)) if !l.is_empty() => (Some(l), f),
            _ => (None, run.as_str()),
        };
        let text = std::fs::read_to_string(file).with_context(|| format!("reading {file}"))?;
        let point = Point::from_sim_json(&text, label).with_context(|| file.to_string())?;
        if args
            .estimate_from
            .as_deref()
            .is_some_and(|e| e == point.label || e == file)
        {
            from.get_or_insert((point.changes_per_minute, point.physiological));
        }
        points.push(point);
    }
    print!("{}", figure::frontier::table(&points));
    let curve = match (&args.estimate_from, from) {
        (None, _) => None,
        (Some(e), None) => anyhow::bail!("--estimate-from {e}: no such run among those given"),
        (Some(e), Some(from)) => {
            let model = args.model.load()?;
            let at = |cpm: f64| sawtooth::estimate(model.config(), from, cpm);
            println!(
                "\nsawtooth estimate through {e} ({:.1} changes / min, {:.2}):",
                from.0, from.1
            );
            println!("\n| changes / min | physiological at most about |\n|---|---|");
            for cpm in [110.0, 55.0, 30.0, 20.0, 15.0, 10.0] {
                println!("| {cpm} | {:.2} |", at(cpm));
            }
            // 60 points, log-spaced from 3 to 300 changes a minute.
            let points = (0..=60)
                .map(|k| 3.0 * 100f64.powf(f64::from(k) / 60.0))
                .map(|cpm| (cpm, at(cpm)))
                .filter(|(_, y)| y.is_finite())
                .collect();
            Some(Curve {
                label: format!("sawtooth estimate through {e}"),
                points,
            })
        }
    };
    if let Some(out) = &args.out {
        figure::load_font(args.font.as_deref())?;
        figure::frontier::draw(out, &points, args.target_changes_per_minute, curve.as_ref())?;
        eprintln!("frontier: {}", out.display());
    }
    Ok(())
}
