//! `mini-decision policy inspect FILE`, `policy re-export FILE --out OUT`
//! and `policy select FILES... --out OUT`.

use super::{ModelArgs, SimWorldArgs};
use anyhow::{Context, Result, ensure};
use clap::{Args, Subcommand};
use mini_decision::env::{DEFAULT_MAX_STEPS, EnvOptions};
use mini_decision::eval::Floors;
use mini_decision::eval::select::{self, Candidate, Episodes};
use mini_decision::eval::sense::judge;
use mini_decision::files::write_atomic;
use mini_decision::model::Action;
use mini_decision::policy::greedy;
use mini_decision::policy::onnx::{OnnxPolicy, probe_states};
use mini_decision::policy::re_export::re_export_checked;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum PolicyCommand {
    /// Validate a policy file and show its contract, metadata and choices.
    Inspect(InspectArgs),
    /// Write a policy that mini-decision exported again with today's
    /// exporter (the folded graph: faster, the same action values to about
    /// 1e-5), keeping its metadata; the two are compared before OUT is written.
    ReExport(ReExportArgs),
    /// Evaluate candidate policies (a run's checkpoints, several runs'
    /// policies) on the same simulated episodes and keep the one that
    /// survives most, then keeps Mini best (physiological, then social
    /// well-being), wastes least, earns most; use seeds apart from those you
    /// report.
    Select(SelectArgs),
}

#[derive(Args)]
pub struct SelectArgs {
    /// Candidate policy files (e.g. runs/rainbow-0/checkpoints/*.onnx).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    #[arg(long, default_value_t = 100)]
    episodes: u32,
    #[arg(long, default_value_t = DEFAULT_MAX_STEPS)]
    max_steps: u32,
    /// Episode i is seeded with seed + i. The default keeps selection apart
    /// from the model card's evaluation seeds 0-99.
    #[arg(long, default_value_t = 1000)]
    seed: u64,
    /// Select only among candidates that survive at least this percent of
    /// the episodes.
    #[arg(long, value_name = "PCT")]
    min_survived: Option<f64>,
    /// ...whose mean physiological well-being reaches this (0-100).
    #[arg(long, value_name = "P")]
    min_physiological: Option<f64>,
    /// ...whose mean social well-being reaches this (0-100).
    #[arg(long, value_name = "S")]
    min_social: Option<f64>,
    /// ...that waste at most this percent of their actions (needs unmet).
    #[arg(long, value_name = "PCT")]
    max_wasted: Option<f64>,
    /// ...whose mean reward reaches this.
    #[arg(long, value_name = "R")]
    min_reward: Option<f64>,
    /// ...that change behaviour at most this many times a minute.
    #[arg(long, value_name = "N")]
    max_changes_per_minute: Option<f64>,
    /// Copy the selected file here (byte for byte, through a rename).
    #[arg(long)]
    out: Option<PathBuf>,
    /// One JSON object: every candidate's score and the selected one.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    world: SimWorldArgs,
}

fn select(args: &SelectArgs) -> Result<()> {
    ensure!(args.episodes >= 1, "--episodes must be at least 1");
    ensure!(args.max_steps >= 1, "--max-steps must be at least 1");
    let model = args.model.load()?;
    let sim = args.world.load(&model)?;
    // Every file is loaded and validated before any is evaluated, so that a
    // bad one fails the command at once.
    let candidates = args
        .files
        .iter()
        .map(|f| Candidate::load(f))
        .collect::<Result<Vec<_>, _>>()?;
    for c in &candidates {
        if let Some(w) = c.policy.model_mismatch(&model) {
            eprintln!("warning: {w}");
        }
    }
    let episodes = Episodes {
        count: args.episodes,
        seed: args.seed,
        options: EnvOptions {
            max_steps: args.max_steps,
            ..EnvOptions::default()
        },
    };
    let floors = Floors {
        survived: args.min_survived,
        physiological_wellbeing: args.min_physiological,
        social_wellbeing: args.min_social,
        wasted_actions: args.max_wasted,
        reward: args.min_reward,
        changes_per_minute: args.max_changes_per_minute,
    };
    let (scored, chosen) = select::select(candidates, &model, &sim, episodes, &floors);
    if args.json {
        let rows: Vec<serde_json::Value> = scored
            .iter()
            .map(|(c, s)| serde_json::json!({"file": c.file, "survived": s.survived, "mean": s.mean}))
            .collect();
        let report = serde_json::json!({
            "episodes": args.episodes,
            "seed": args.seed,
            "max_steps": args.max_steps,
            "candidates": rows,
            "selected": chosen.map(|i| &scored[i].0.file),
        });
        println!("{report}");
    } else {
        println!(
            "{} episodes each, seeds {}-{}:",
            args.episodes,
            args.seed,
            args.seed.wrapping_add(u64::from(args.episodes) - 1)
        );
        for (i, (c, s)) in scored.iter().enumerate() {
            println!(
                "{} survived {:>3}/{}  physiological {:>6.2}  social {:>6.2}  wasted {:>5.2}%  reward {:>8.2}  changes/min {:>5.1}  behaviour {:>4.1} s  {}",
                if chosen == Some(i) { "*" } else { " " },
                s.survived,
                args.episodes,
                s.mean.physiological_wellbeing,
                s.mean.social_wellbeing,
                s.mean.wasted_actions,
                s.mean.reward,
                s.mean.changes_per_minute,
                s.mean.mean_behaviour_s,
                c.file.display()
            );
        }
    }
    let Some(chosen) = chosen else {
        anyhow::bail!(
            "no candidate reaches the --min-survived / --min-physiological / --min-social / --max-wasted / --min-reward / --max-changes-per-minute floors: nothing selected"
        );
    };
    let selected = &scored[chosen].0;
    if let Some(out) = &args.out {
        write_atomic(out, &selected.bytes)?;
    }
    if !args.json {
        match &args.out {
            Some(out) => println!("selected {} -> {}", selected.file.display(), out.display()),
            None => println!("selected {}", selected.file.display()),
        }
    }
    Ok(())
}

#[derive(Args)]
pub struct ReExportArgs {
    file: PathBuf,
    #[arg(long)]
    out: PathBuf,
}

fn re_export(args: &ReExportArgs) -> Result<()> {
    let bytes =
        std::fs::read(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    let old_id = OnnxPolicy::from_bytes(&bytes, &args.file.display().to_string())?
        .id()
        .to_string();
    let r = re_export_checked(
        &bytes,
        &args.file.display().to_string(),
        &args.out.display().to_string(),
    )
    .with_context(|| format!("{} not written", args.out.display()))?;
    write_atomic(&args.out, &r.bytes)?;
    println!(
        "{}: policy {old_id} re-exported as {} ({} -> {} bytes); on {} states the action values \
         differ by at most {:.2e}, the greedy action on {}",
        args.out.display(),
        r.policy.id(),
        bytes.len(),
        r.bytes.len(),
        r.states,
        r.worst,
        r.flips
    );
    Ok(())
}

/// States `policy inspect` judges a policy on.
const SENSE_STATES: usize = 10_000;

#[derive(Args)]
pub struct InspectArgs {
    file: PathBuf,
    /// One JSON object: metadata, and the action values on the probe states.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    model: ModelArgs,
}

pub fn run(cmd: &PolicyCommand) -> Result<()> {
    let args = match cmd {
        PolicyCommand::Inspect(args) => args,
        PolicyCommand::ReExport(args) => return re_export(args),
        PolicyCommand::Select(args) => return select(args),
    };
    let mut policy = OnnxPolicy::load(&args.file)?;
    let model = args.model.load()?;
    if args.json {
        let probes: Vec<serde_json::Value> = probe_states()
            .into_iter()
            .map(|(name, state)| {
                let values = policy.action_values(&state)?;
                let action = Action::ALL[greedy(&values)].name();
                Ok(serde_json::json!({"name": name, "state": state, "action_values": values, "action": action}))
            })
            .collect::<Result<_>>()?;
        let sense = judge(&mut policy, &model, SENSE_STATES);
        let expected: Vec<serde_json::Value> = sense
            .probes
            .iter()
            .map(|(p, a, ok)| serde_json::json!({"name": p.name, "state": p.state, "action": a.name(), "expected": ok}))
            .collect();
        let report = serde_json::json!({
            "id": policy.id(),
            "metadata": policy.metadata(),
            "model_mismatch": policy.model_mismatch(&model),
            "probes": probes,
            "wasted_percent": sense.wasted_percent,
            "spread_states": sense.states,
            "sense_probes": expected,
        });
        println!("{report}");
        return Ok(());
    }
    println!("policy {} ({})", policy.id(), policy.origin());
    println!("contract: state [N, 11] -> action_values [N, 10] (valid)");
    for (k, v) in policy.metadata() {
        println!("  {k} = {v}");
    }
    if let Some(w) = policy.model_mismatch(&model) {
        println!("warning: {w}");
    }
    let sense = judge(&mut policy, &model, SENSE_STATES);
    println!(
        "wasted greedy actions (needs unmet) on {} states spread over the observation space: {:.2}%",
        sense.states, sense.wasted_percent
    );
    println!(
        "greedy action on probe states ({} of {} as a person would expect):",
        sense.probes.len() - sense.unexpected(),
        sense.probes.len()
    );
    for (probe, action, ok) in &sense.probes {
        let values = policy.action_values(&probe.state)?;
        let expected = match (ok, probe.expected) {
            (true, _) => String::new(),
            (false, []) => "  <- wasted".into(),
            (false, e) => {
                let names: Vec<&str> = e.iter().map(|a| a.name()).collect();
                format!("  <- expected {}", names.join(" or "))
            }
        };
        println!(
            "  {:<32} {:<16} (value {:.3}){expected}",
            probe.name,
            action.name(),
            values[action.index()]
        );
    }
    Ok(())
}
