//! `mini-decision frontier`: `sim --json` runs on the frontier of calm
//! against well-being, as a table and a figure.

use anyhow::{Context, Result, ensure};
use clap::Args;
use mini_decision::figure::{self, frontier::Point};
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
}

pub fn run(args: &FrontierArgs) -> Result<()> {
    ensure!(
        args.target_changes_per_minute > 0.0,
        "--target-changes-per-minute must be positive"
    );
    let mut points = Vec::new();
    for run in &args.runs {
        let (label, file) = match run.split_once('=') {
            Some((l, f)) if !l.is_empty() => (Some(l), f),
            _ => (None, run.as_str()),
        };
        let text = std::fs::read_to_string(file).with_context(|| format!("reading {file}"))?;
        points.push(Point::from_sim_json(&text, label).with_context(|| file.to_string())?);
    }
    print!("{}", figure::frontier::table(&points));
    if let Some(out) = &args.out {
        figure::load_font(args.font.as_deref())?;
        figure::frontier::draw(out, &points, args.target_changes_per_minute)?;
        eprintln!("frontier: {}", out.display());
    }
    Ok(())
}
