//! `mini-decision policy inspect FILE`.

use super::ModelArgs;
use anyhow::Result;
use clap::{Args, Subcommand};
use mini_decision::model::Action;
use mini_decision::policy::greedy;
use mini_decision::policy::onnx::{OnnxPolicy, probe_states};
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum PolicyCommand {
    /// Validate a policy file and show its contract, metadata and choices.
    Inspect(InspectArgs),
}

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
    let PolicyCommand::Inspect(args) = cmd;
    let policy = OnnxPolicy::load(&args.file)?;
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
        let report = serde_json::json!({
            "id": policy.id(),
            "metadata": policy.metadata(),
            "model_mismatch": policy.model_mismatch(&model),
            "probes": probes,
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
    println!("greedy action on probe states:");
    for (name, state) in probe_states() {
        let values = policy.action_values(&state)?;
        let best = greedy(&values);
        println!(
            "  {name:<32} {:<16} (value {:.3})",
            Action::ALL[best].name(),
            values[best]
        );
    }
    Ok(())
}
