//! Replay: the node's decision loop run on a bag, with bag time as the
//! clock — a tick every period of bag time, fed the messages received up
//! to it. No wall-clock rule applies (no inference deadline), so the same
//! bag and policy give the same decisions, byte for byte.

use super::background::BackgroundWriter;
use super::{BagError, BagInputs, BagWriter};
use crate::decision::{DecisionLoop, InputConfig, TickOutput};
use crate::env::BehaviourSummary;
use crate::model::Model;
use crate::policy::Policy;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The longest silence between input messages that a bag of inputs is
/// ticked through: one hour of bag time.
pub const MAX_SILENCE_NS: i64 = 3_600_000_000_000;

#[derive(Clone, Debug)]
pub struct ReplayOptions {
    pub tick_ns: i64,
    /// Seconds from the bag's first message; messages outside are ignored.
    pub start_s: Option<f64>,
    pub end_s: Option<f64>,
}

/// What a replay did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ReplaySummary {
    pub policy_id: String,
    pub ticks: u64,
    pub messages: u64,
    pub undecodable: u64,
    pub inputs_rejected: u64,
    pub policy_faults: u64,
    pub actions: BTreeMap<String, u64>,
    /// Behaviour over time: changes per minute, behaviour lengths, the
    /// time share of each action.
    pub behaviour: BehaviourSummary,
    pub mean_physiological_wellbeing: f64,
    pub social_wellbeing: f64,
    pub truncated: Option<String>,
    /// Silences longer than [`MAX_SILENCE_NS`] in a bag of inputs, jumped
    /// over instead of ticked through.
    #[serde(skip_serializing_if = "is_zero")]
    pub silences_skipped: u64,
    /// With a shadow policy: the fraction of ticks it chose the same action,
    /// and the ticks where it did not.
    pub shadow_agreement: Option<f64>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub disagreements: Vec<u64>,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// Runs the loop over `bag`, calling `on_tick` with each tick's time and
/// output.
pub fn replay(
    bag: &BagInputs,
    model: Model,
    policy: Box<dyn Policy>,
    inputs: InputConfig,
    opts: &ReplayOptions,
    on_tick: impl FnMut(i64, &TickOutput) -> Result<(), BagError>,
) -> Result<ReplaySummary, BagError> {
    replay_with_shadow(bag, model, policy, None, inputs, opts, on_tick)
}

/// [`replay`], with a second policy shown the same states (it never acts).
pub fn replay_with_shadow(
    bag: &BagInputs,
    model: Model,
    policy: Box<dyn Policy>,
    shadow: Option<Box<dyn Policy>>,
    inputs: InputConfig,
    opts: &ReplayOptions,
    mut on_tick: impl FnMut(i64, &TickOutput) -> Result<(), BagError>,
) -> Result<ReplaySummary, BagError> {
    let mut lp = DecisionLoop::new(model, policy, inputs, None);
    lp.set_tick_period(std::time::Duration::from_nanos(opts.tick_ns.max(1) as u64));
    // A recording continues from the state its file starts with; a replay
    // cut with --start begins mid-file, from scratch.
    if let (Some(saved), None) = (&bag.start_state, opts.start_s) {
        lp.restore_recorded(saved);
    }
    let shadowed = shadow.is_some();
    lp.set_shadow(shadow);
    // Ticks fall on the grid of the period (as the synthetic sessions' and
    // a node started on a whole second do), from the first message's slot.
    let mut first = bag
        .messages
        .first()
        .map_or(0, |m| m.log_ns.div_euclid(opts.tick_ns) * opts.tick_ns);
    let mut last = bag.messages.last().map_or(0, |m| m.log_ns);
    if let (Some(&a), Some(&b)) = (bag.tick_times.first(), bag.tick_times.last()) {
        first = first.min(a);
        last = last.max(b);
    }
    let at = |s: f64| first.saturating_add((s * 1e9).round() as i64);
    let (from, to) = (
        opts.start_s.map_or(first, at),
        opts.end_s.map_or(last, at).min(last),
    );
    let mut summary = ReplaySummary {
        truncated: bag.truncated.clone(),
        ..Default::default()
    };
    let mut msgs = bag
        .messages
        .iter()
        .filter(|m| m.log_ns >= from && m.log_ns <= to)
        .peekable();
    let mut phys = 0.0;
    // A recording carries the live node's tick times; a bag of inputs only
    // ticks on the period's grid, which jumps over a silence longer than
    // MAX_SILENCE_NS (a corrupt or far-off receive time must not make
    // replay tick through years of nothing).
    let mut recorded = bag
        .tick_times
        .iter()
        .copied()
        .zip(
            bag.tick_fallbacks
                .iter()
                .copied()
                .chain(std::iter::repeat(false)),
        )
        .filter(|(t, _)| *t >= from && *t <= to);
    let mut next_grid = Some(from);
    loop {
        let t = if bag.tick_times.is_empty() {
            match next_grid {
                Some(t) if t <= to => {
                    next_grid = t.checked_add(opts.tick_ns);
                    t
                }
                _ => break,
            }
        } else {
            match recorded.next() {
                // The live node fell back here (an overrun of its wall-clock
                // deadline, which replay has not): so does replay.
                Some((t, fell_back)) => {
                    if fell_back {
                        lp.force_fallback("the live node fell back at this tick");
                    }
                    t
                }
                None => break,
            }
        };
        while let Some(m) = msgs.next_if(|m| m.log_ns <= t) {
            summary.messages += 1;
            match &m.input {
                Some(input) => {
                    let _ = lp.inputs.receive(m.log_ns, input);
                }
                None => {
                    summary.undecodable += 1;
                    lp.inputs.undecodable();
                }
            }
        }
        let out = lp.tick(t);
        phys += out.state.physiological_wellbeing;
        *summary
            .actions
            .entry(out.state.action_name.clone())
            .or_default() += 1;
        summary.social_wellbeing = out.state.social_wellbeing;
        if shadowed && out.state.shadow_action != out.state.action {
            summary.disagreements.push(out.state.tick);
        }
        on_tick(t, &out)?;
        if let (Some(m), Some(next)) = (msgs.peek(), next_grid)
            && bag.tick_times.is_empty()
            && m.log_ns.saturating_sub(next) > MAX_SILENCE_NS
        {
            // The last slot at or before the next message, on the same grid.
            next_grid = Some(next + (m.log_ns - next) / opts.tick_ns * opts.tick_ns);
            summary.silences_skipped += 1;
        }
    }
    summary.ticks = lp.counters.ticks;
    summary.policy_faults = lp.counters.policy_faults;
    summary.inputs_rejected = lp.inputs.rejected.total();
    summary.policy_id = lp.policy_id().to_string();
    summary.shadow_agreement = lp.shadow_agreement();
    summary.behaviour = lp.behaviours.summary();
    summary.mean_physiological_wellbeing = if summary.ticks > 0 {
        phys / summary.ticks as f64
    } else {
        0.0
    };
    Ok(summary)
}

/// A writer for replay output, the node's two output topics, on its own
/// thread (compression and file writes beside the loop).
pub fn output_bag(
    path: &Path,
    action_topic: &str,
    state_topic: &str,
) -> Result<BackgroundWriter, BagError> {
    let mut w = BagWriter::create(path)?;
    w.declare_outputs(action_topic, state_topic)?;
    Ok(BackgroundWriter::spawn(w))
}
