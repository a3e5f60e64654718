//! What the node reports on `/diagnostics`: the loop's counters, its tick
//! latency and the samples it never decoded.

use crate::decision::{DecisionLoop, Input, TickOutput};
use crate::msg;
use std::time::Duration;

/// Tick latencies, for p50/p99 in diagnostics.
#[derive(Default)]
pub struct Latencies {
    recent: Vec<u32>,
    next: usize,
}

impl Latencies {
    pub fn record(&mut self, d: Duration) {
        let us = d.as_micros().min(u128::from(u32::MAX)) as u32;
        if self.recent.len() < 1024 {
            self.recent.push(us);
        } else {
            self.recent[self.next] = us;
            self.next = (self.next + 1) % 1024;
        }
    }

    pub fn percentile(&self, p: f64) -> u32 {
        let mut v = self.recent.clone();
        v.sort_unstable();
        v.get(((v.len() as f64 - 1.0) * p).round() as usize)
            .copied()
            .unwrap_or(0)
    }
}

/// Samples the node never decoded, per input topic: gaps in each writer's
/// sequence numbers. A flood overwrites the reader's history (depth 5 for
/// the sensors) faster than the loop takes from it; best-effort samples
/// also go missing on the network; an undecodable sample leaves a gap too.
#[derive(Default)]
pub struct Gaps {
    last: std::collections::HashMap<(usize, ros2_client::Gid), i64>,
    missed: [u64; 4],
}

impl Gaps {
    pub fn see(&mut self, input: &Input, info: &ros2_client::MessageInfo) {
        let topic = input.stream();
        // A restarted writer has a new GID, so a new entry. Best-effort
        // samples can arrive reordered: a late one fills no gap (it was
        // counted as missed) and does not move the mark back.
        let seq = info.sequence_number();
        let last = self
            .last
            .entry((topic, info.publisher_gid()))
            .or_insert(seq - 1);
        if seq > *last {
            self.missed[topic] += (seq - *last - 1) as u64;
            *last = seq;
        }
    }
}

/// The diagnostics message after `tick`; `alarm` is a policy problem the
/// node works around (a file refused at start, a rollback): an error until
/// a valid policy is swapped in. `server`: whether the behaviour action's
/// server was found, when the node has one.
pub fn diagnostics(
    node_name: &str,
    lp: &DecisionLoop,
    lat: &Latencies,
    gaps: &Gaps,
    tick: &TickOutput,
    alarm: Option<&str>,
    server: Option<bool>,
) -> msg::DiagnosticArray {
    let s = &tick.state;
    let no_server = server == Some(false);
    // Behaviours the layer keeps failing are a fault to look at; those the
    // deployment named are known and only listed.
    let aside = lp.inputs.feedback.aside();
    let unavailable = aside.unavailable();
    let failing = unavailable
        .iter()
        .any(|(a, _)| !aside.configured().contains(a));
    let level = if alarm.is_some() {
        msg::DiagnosticStatus::ERROR
    } else if s.face_stale || s.light_stale || tick.fault.is_some() || no_server || failing {
        msg::DiagnosticStatus::WARN
    } else {
        msg::DiagnosticStatus::OK
    };
    let kv = |k: &str, v: String| msg::KeyValue {
        key: k.into(),
        value: v,
    };
    let r = &lp.inputs.rejected;
    let b = lp.behaviours.summary();
    let running_s = lp.behaviours.running().map_or(0.0, |(_, s)| s);
    let mut message = match (s.face_stale, s.light_stale, tick.fault.is_some()) {
        (false, false, false) => "deciding".to_string(),
        (face, light, fault) => format!(
            "deciding;{}{}{}",
            if face { " faces stale" } else { "" },
            if light { " light stale" } else { "" },
            if fault { " policy fault this tick" } else { "" }
        ),
    };
    if no_server {
        message = format!("{message}; no behaviour server: nothing is credited as run");
    }
    let unavailable = unavailable
        .iter()
        .map(|(a, why)| format!("{a} ({why})"))
        .collect::<Vec<_>>()
        .join("; ");
    if !unavailable.is_empty() {
        message = format!("{message}; unavailable: {unavailable}");
    }
    if let Some(a) = alarm {
        message = format!("{message}; {a}");
    }
    let f = &lp.inputs.feedback;
    let feedback = match server {
        None => vec![kv("behaviour_feedback", "off".into())],
        Some(found) => vec![
            kv(
                "behaviour_feedback",
                if found { "on" } else { "no server" }.into(),
            ),
            kv(
                "behaviour_reported_running",
                f.running().map_or(String::new(), |a| a.name().to_string()),
            ),
            kv("behaviours_finished", f.counts.finished.to_string()),
            kv("behaviours_refused", f.counts.refused.to_string()),
            kv("behaviours_aborted", f.counts.aborted.to_string()),
            kv("behaviours_canceled", f.counts.canceled.to_string()),
            kv(
                "refused_decisions_replaced",
                lp.counters.refused_substituted.to_string(),
            ),
        ],
    };
    msg::DiagnosticArray {
        header: s.header.clone(),
        status: vec![msg::DiagnosticStatus {
            level,
            name: format!("{node_name}: decision loop"),
            message,
            hardware_id: "mini".into(),
            values: vec![
                kv("tick", s.tick.to_string()),
                kv("action", s.action_name.clone()),
                // Behaviour over time since the node started (or restored).
                kv("behaviour_running_s", format!("{running_s:.1}")),
                kv("changes_per_minute", format!("{:.1}", b.changes_per_minute)),
                kv("behaviour_mean_s", format!("{:.1}", b.mean_s)),
                kv("behaviour_median_s", format!("{:.1}", b.median_s)),
                kv("one_tick_behaviours", format!("{:.3}", b.one_tick_share)),
                kv("behaviours_unavailable", unavailable),
                kv("active_policy", lp.policy_id().to_string()),
                kv("shadow_policy", lp.shadow_id().unwrap_or("").to_string()),
                kv(
                    "shadow_agreement",
                    lp.shadow_agreement()
                        .map_or(String::new(), |a| format!("{a:.3}")),
                ),
                kv("face_stale", s.face_stale.to_string()),
                kv("light_stale", s.light_stale.to_string()),
                kv("ticks_skipped", lp.counters.ticks_skipped.to_string()),
                kv("policy_faults", lp.counters.policy_faults.to_string()),
                kv("tick_latency_p50_us", lat.percentile(0.5).to_string()),
                kv("tick_latency_p99_us", lat.percentile(0.99).to_string()),
                kv("inputs_accepted", lp.inputs.accepted.to_string()),
                kv("rejected_undecodable", r.undecodable.to_string()),
                kv("rejected_bad_value", r.bad_value.to_string()),
                kv("rejected_unknown_constant", r.unknown_constant.to_string()),
                kv("rejected_future_stamp", r.future_stamp.to_string()),
                kv("rejected_out_of_order", r.out_of_order.to_string()),
                kv("rejected_queue_full", r.queue_full.to_string()),
                kv("stamp_clock_steps", lp.inputs.clock_steps.to_string()),
                kv("missed_faces", gaps.missed[0].to_string()),
                kv("missed_light", gaps.missed[1].to_string()),
                kv("missed_touch", gaps.missed[2].to_string()),
                kv("missed_agenda", gaps.missed[3].to_string()),
                kv(
                    "deficit_limit_ticks",
                    lp.counters.deficit_limit_ticks.to_string(),
                ),
            ]
            .into_iter()
            .chain(feedback)
            .collect(),
        }],
    }
}
