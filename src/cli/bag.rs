//! `synth-bag` and `replay`: ROS 2 MCAP sessions without the robot.

use super::SimWorldArgs;
use anyhow::{Context, Result};
use clap::Args;
use mini_decision::bag::replay::{
    ReplayOptions, ReplaySummary, output_bag, replay, replay_with_shadow,
};
use mini_decision::bag::{BagInputs, BagWriter, InputTopics, read_inputs, synth};
use mini_decision::decision::{Input, action_of_code};
use mini_decision::figure::{self, session, session::Session, session::TickPoint};
use mini_decision::model::{Action, Model, ModelConfig};
use mini_decision::msg::DecisionState;
use mini_decision::policy::Policy;
use mini_decision::policy::onnx::OnnxPolicy;
use mini_decision::ros::params::NodeConfig;
use std::path::{Path, PathBuf};

/// The node's configuration: topics, thresholds, model.
#[derive(Args, Clone)]
pub struct NodeParams {
    /// A ROS 2 parameters file for the node (default: the built-in values,
    /// as config/node.yaml).
    #[arg(long, value_name = "FILE")]
    params_file: Option<PathBuf>,
}

impl NodeParams {
    fn load(&self) -> Result<(NodeConfig, Model)> {
        let files: Vec<PathBuf> = self.params_file.iter().cloned().collect();
        let cfg = NodeConfig::load(&files, &[], "/mini_decision")?;
        let model = Model::new(if cfg.model_config.is_empty() {
            ModelConfig::default()
        } else {
            ModelConfig::from_file(Path::new(&cfg.model_config))?
        });
        Ok((cfg, model))
    }
}

#[derive(Args)]
pub struct SynthArgs {
    /// The MCAP file to write.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    #[arg(long, default_value_t = 10.0)]
    minutes: f64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    node: NodeParams,
    #[command(flatten)]
    sim: SimWorldArgs,
}

pub fn synth_bag(args: &SynthArgs) -> Result<()> {
    anyhow::ensure!(
        args.minutes.is_finite() && args.minutes > 0.0,
        "--minutes must be a positive number"
    );
    let (cfg, model) = args.node.load()?;
    let sim = args.sim.load(&model)?;
    let mut w = BagWriter::create(&args.out)?;
    let s = synth::synth(
        &mut w,
        &InputTopics::from(&cfg.topics),
        &model,
        sim,
        Box::new(OnnxPolicy::shipped()?),
        cfg.inputs(),
        args.minutes,
        args.seed,
    )?;
    w.finish()?;
    println!(
        "{}: {} ticks, {} face, {} light, {} touch, {} agenda messages",
        args.out.display(),
        s.ticks,
        s.face_messages,
        s.light_messages,
        s.touch_messages,
        s.agenda_messages
    );
    Ok(())
}

#[derive(Args)]
pub struct ReplayArgs {
    /// A ROS 2 bag: an .mcap file or a rosbag2 directory.
    bag: PathBuf,
    /// The policy (default: the node's policy_path, else the embedded one).
    #[arg(long, value_name = "FILE")]
    policy: Option<PathBuf>,
    /// Write ActionCommand and DecisionState, one per tick, to this MCAP file.
    #[arg(long, value_name = "OUT.mcap")]
    out: Option<PathBuf>,
    /// Seconds from the bag's start where replay begins.
    #[arg(long)]
    start: Option<f64>,
    /// Seconds from the bag's start where replay ends.
    #[arg(long)]
    end: Option<f64>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Also run this policy on the same session: where and how often it
    /// disagrees, and how the well-being differs.
    #[arg(long, value_name = "OTHER.onnx")]
    compare: Option<PathBuf>,
    /// Fail (exit 1, first difference printed) unless the decisions equal
    /// this CSV (`tick,action`, as `--write-decisions` writes it).
    #[arg(long, value_name = "decisions.csv")]
    expect: Option<PathBuf>,
    /// Write the decisions as CSV (`tick,action`), for a later `--expect`.
    #[arg(long, value_name = "decisions.csv")]
    write_decisions: Option<PathBuf>,
    /// Draw the session to this PNG: the needs over time on bands of the
    /// behaviours that ran, and the light, user, touches and agenda events.
    #[arg(long, value_name = "OUT.png")]
    figure: Option<PathBuf>,
    /// TrueType font for the figure (default: $MINI_DECISION_FONT, then the
    /// embedded DejaVu Sans).
    #[arg(long, value_name = "FILE", requires = "figure")]
    font: Option<PathBuf>,
    #[command(flatten)]
    node: NodeParams,
}

/// The decisions as `tick,action` lines, with a header.
fn decisions_csv(actions: &[(u64, String)]) -> String {
    let mut out = String::from("tick,action\n");
    for (tick, a) in actions {
        out.push_str(&format!("{tick},{a}\n"));
    }
    out
}

/// What the session figure needs of a tick.
fn tick_point(s: &DecisionState) -> TickPoint {
    TickPoint {
        t_s: 0.0,
        deficits: s.deficits,
        action: action_of_code(s.action).unwrap_or(Action::Wait),
        light: s.light,
        user: s.user,
    }
}

/// Draws `replay --figure`: the ticks, and the touches and agenda events
/// among the bag's inputs over the same stretch.
fn draw_session(
    path: &Path,
    args: &ReplayArgs,
    bag: &BagInputs,
    timeline: Vec<(i64, TickPoint)>,
    summary: &ReplaySummary,
) -> Result<()> {
    let (Some(&(first, _)), Some(&(last, _))) = (timeline.first(), timeline.last()) else {
        anyhow::bail!("{}: no ticks to draw", path.display());
    };
    let secs = |t: i64| (t - first) as f64 / 1e9;
    let inputs = bag
        .messages
        .iter()
        .filter(|m| m.log_ns >= first && m.log_ns <= last);
    let (mut touches, mut agenda) = (Vec::new(), Vec::new());
    for m in inputs {
        match &m.input {
            Some(Input::Touch(t)) if t.pressed => touches.push(secs(m.log_ns)),
            Some(Input::Agenda(_)) => agenda.push(secs(m.log_ns)),
            _ => {}
        }
    }
    let name = args.bag.file_name().unwrap_or_default().to_string_lossy();
    let b = &summary.behaviour;
    let session = Session {
        title: format!(
            "{name}: {}, {:.0} min, {:.1} behaviour changes/min, {:.1} s mean behaviour",
            summary.policy_id,
            secs(last) / 60.0,
            b.changes_per_minute,
            b.mean_s
        ),
        ticks: timeline
            .into_iter()
            .map(|(t, p)| TickPoint { t_s: secs(t), ..p })
            .collect(),
        touches,
        agenda,
    };
    figure::load_font(args.font.as_deref())?;
    session::draw(path, &session)?;
    eprintln!("session drawn to {}", path.display());
    Ok(())
}

/// The first line where two decision lists differ.
fn first_difference(want: &str, got: &str) -> Option<String> {
    let (w, g): (Vec<&str>, Vec<&str>) = (want.lines().collect(), got.lines().collect());
    for k in 0..w.len().max(g.len()) {
        let (a, b) = (w.get(k), g.get(k));
        if a != b {
            return Some(format!(
                "line {}: expected `{}`, replay decided `{}`",
                k + 1,
                a.unwrap_or(&"(end)"),
                b.unwrap_or(&"(end)")
            ));
        }
    }
    None
}

pub fn replay_bag(args: &ReplayArgs) -> Result<()> {
    let (mut cfg, model) = args.node.load()?;
    // Bags hold names in the root namespace.
    cfg.topics = cfg.topics.absolute();
    let policy: Box<dyn Policy> = match &args.policy {
        Some(p) => Box::new(OnnxPolicy::load(p)?),
        None if cfg.policy_path.is_empty() => Box::new(OnnxPolicy::shipped()?),
        None => Box::new(OnnxPolicy::load(
            &Path::new(&cfg.models_dir).join(&cfg.policy_path),
        )?),
    };
    let bag = read_inputs(&args.bag, &InputTopics::from(&cfg.topics))?;
    if let Some(why) = &bag.truncated {
        eprintln!(
            "warning: {} ends early ({why}); replaying what it holds",
            args.bag.display()
        );
    }
    let mut out = match &args.out {
        Some(p) => Some(output_bag(p, &cfg.topics.action, &cfg.topics.state)?),
        None => None,
    };
    let opts = ReplayOptions {
        tick_ns: (cfg.tick_period_s * 1e9).round() as i64,
        start_s: args.start,
        end_s: args.end,
    };
    // The other policy twice: as a shadow on the same states, and on its own.
    let load_other = || args.compare.as_deref().map(OnnxPolicy::load).transpose();
    let shadow = load_other()?.map(|p| Box::new(p) as Box<dyn Policy>);
    let compare = load_other()?;
    let mut decided: Vec<(u64, String)> = Vec::new();
    let mut timeline: Vec<(i64, TickPoint)> = Vec::new();
    let summary = replay_with_shadow(
        &bag,
        model.clone(),
        policy,
        shadow,
        cfg.inputs(),
        &opts,
        |t, tick| {
            decided.push((tick.state.tick, tick.state.action_name.clone()));
            if args.figure.is_some() {
                timeline.push((t, tick_point(&tick.state)));
            }
            if let Some(w) = out.as_mut() {
                if let Some(c) = &tick.command {
                    w.write(&cfg.topics.action, t, t, c)?;
                }
                w.write(&cfg.topics.state, t, t, &tick.state)?;
            }
            Ok(())
        },
    )?;
    if let Some(w) = out {
        w.finish()?;
    }
    if let Some(path) = &args.figure {
        draw_session(path, args, &bag, timeline, &summary)?;
    }
    let csv = decisions_csv(&decided);
    if let Some(path) = &args.write_decisions {
        std::fs::write(path, &csv).with_context(|| format!("writing {}", path.display()))?;
    }
    // The other policy on its own, for the well-being it would have given.
    let other = match compare {
        Some(p) => Some(replay(
            &bag,
            model,
            Box::new(p),
            cfg.inputs(),
            &opts,
            |_, _| Ok(()),
        )?),
        None => None,
    };
    if args.json {
        let mut v = serde_json::to_value(&summary)?;
        if let (Some(o), Some(map)) = (&other, v.as_object_mut()) {
            map.insert("compare".into(), serde_json::to_value(o)?);
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{}: {} ticks, {} messages ({} undecodable, {} rejected), policy {}, {} faults",
            args.bag.display(),
            summary.ticks,
            summary.messages,
            summary.undecodable,
            summary.inputs_rejected,
            summary.policy_id,
            summary.policy_faults
        );
        println!(
            "mean physiological well-being {:.2}, social well-being {:.2}",
            summary.mean_physiological_wellbeing, summary.social_wellbeing
        );
        if summary.silences_skipped > 0 {
            println!(
                "{} silences of over an hour between input messages jumped over (not ticked through)",
                summary.silences_skipped
            );
        }
        println!("behaviour: {}", summary.behaviour.line());
        for (a, n) in &summary.actions {
            println!("  {a:<16} {n:>7}");
        }
    }
    if let Some(o) = other.as_ref().filter(|_| !args.json) {
        let agree = summary.shadow_agreement.unwrap_or(0.0);
        let first: Vec<String> = summary
            .disagreements
            .iter()
            .take(10)
            .map(u64::to_string)
            .collect();
        println!(
            "compare {}: agrees on {:.1}% of the same states ({} ticks differ; first: {})",
            o.policy_id,
            100.0 * agree,
            summary.disagreements.len(),
            if first.is_empty() {
                "none".to_string()
            } else {
                first.join(", ")
            }
        );
        println!(
            "  on its own: physiological well-being {:.2} ({:+.2}), social well-being {:.2} ({:+.2})",
            o.mean_physiological_wellbeing,
            o.mean_physiological_wellbeing - summary.mean_physiological_wellbeing,
            o.social_wellbeing,
            o.social_wellbeing - summary.social_wellbeing
        );
        println!(
            "  behaviour: {:.1} changes/min ({:+.1}), mean behaviour {:.1} s ({:+.1})",
            o.behaviour.changes_per_minute,
            o.behaviour.changes_per_minute - summary.behaviour.changes_per_minute,
            o.behaviour.mean_s,
            o.behaviour.mean_s - summary.behaviour.mean_s
        );
    }
    if let Some(path) = &args.expect {
        let want =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        if let Some(diff) = first_difference(&want, &csv) {
            anyhow::bail!("decisions differ from {}: {diff}", path.display());
        }
        eprintln!("decisions match {}", path.display());
    }
    Ok(())
}
