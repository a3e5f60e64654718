//! Policies in the running node: loading them at start and at configure
//! (a refused file leaves the embedded policy), a live swap or config
//! change applied between ticks, and the probation of a swapped policy.

use super::running::Running;
use crate::policy::Policy;
use crate::policy::onnx::OnnxPolicy;
use crate::ros::param_services::{Change, load_policy};
use crate::ros::params::NodeConfig;
use crate::ros::ticker::Ticker;
use anyhow::Result;
use ros2_client::log::LogLevel;
use std::sync::atomic::Ordering;
use std::time::Duration;

/// The policies a configuration names, loaded and validated.
pub(super) struct Loaded {
    pub policy: OnnxPolicy,
    pub shadow: Option<OnnxPolicy>,
    pub policy_refused: Option<String>,
    pub shadow_refused: Option<String>,
}

/// Loads the policies `cfg` names, at `when` (start, configure). A refused
/// file leaves the embedded policy (or no shadow), its path is cleared in
/// `cfg`, and the reason is returned; only the embedded policy failing is
/// an error.
pub(super) fn load_policies(cfg: &mut NodeConfig, when: &str) -> Result<Loaded> {
    let mut policy_refused = None;
    let policy = match load_policy(cfg, &cfg.policy_path) {
        Ok(p) => p,
        Err(e) if !cfg.policy_path.is_empty() => {
            policy_refused = Some(format!(
                "policy_path {} refused at {when}: {e:#}; deciding with the embedded policy \
                 until a valid policy_path is set",
                cfg.policy_path
            ));
            cfg.policy_path.clear();
            load_policy(cfg, "")?
        }
        Err(e) => return Err(e),
    };
    let mut shadow_refused = None;
    let shadow = if cfg.shadow_policy_path.is_empty() {
        None
    } else {
        match load_policy(cfg, &cfg.shadow_policy_path) {
            Ok(p) => Some(p),
            Err(e) => {
                shadow_refused = Some(format!(
                    "shadow_policy_path {} refused at {when}: {e:#}; running without a shadow",
                    cfg.shadow_policy_path
                ));
                cfg.shadow_policy_path.clear();
                None
            }
        }
    };
    Ok(Loaded {
        policy,
        shadow,
        policy_refused,
        shadow_refused,
    })
}

/// A policy swapped in live, watched for its first ticks.
pub(super) struct Probation {
    previous: Box<dyn Policy>,
    previous_path: String,
    ticks_left: u64,
    ticks: u64,
    fallbacks: u64,
    max_rate: f64,
}

impl Probation {
    /// Fewer ticks say too little about a rate.
    const MIN_TICKS: u64 = 20;
}

impl Running<'_> {
    /// A change from the parameter services, between ticks.
    pub(super) fn apply(&mut self, change: Change) {
        let (lp, schedule, say) = (&mut self.lp, &mut self.schedule, self.ros.say);
        match change {
            Change::Policy {
                policy,
                previous_path,
            } => {
                let (new_id, old) = (policy.id().to_string(), lp.set_policy(policy));
                say(
                    LogLevel::Info,
                    &format!("policy swapped: {} -> {new_id}", old.name()),
                );
                self.policy.alarm = None;
                let cfg = self.policy.shared.lock().expect("config lock").clone();
                let ticks = (cfg.policy_probation_s / cfg.tick_period_s).ceil() as u64;
                self.policy.probation = (ticks > 0).then(|| Probation {
                    previous: old,
                    previous_path,
                    ticks_left: ticks,
                    ticks: 0,
                    fallbacks: 0,
                    max_rate: cfg.policy_max_fallback_rate,
                });
                crate::ros::memory::release_freed();
            }
            Change::Shadow(p) => {
                let id = p
                    .as_ref()
                    .map_or("none".to_string(), |p| p.id().to_string());
                lp.set_shadow(p.map(|p| p as Box<dyn Policy>));
                say(LogLevel::Info, &format!("shadow policy: {id}"));
                crate::ros::memory::release_freed();
            }
            Change::Config => {
                let cfg = self.policy.shared.lock().expect("config lock").clone();
                lp.inputs.set_config(cfg.inputs());
                lp.set_deadline(Some(cfg.deadline()));
                schedule.diag_every = Duration::from_secs_f64(cfg.diagnostics_period_s);
                schedule.save_every = cfg.save_every_ticks as u64;
                if let Some(sim) = schedule.sim_time.as_mut() {
                    if cfg.tick_period() != sim.period() {
                        sim.set_period(cfg.tick_period());
                    }
                } else if cfg.tick_period() != schedule.ticker.period() {
                    // The next tick one new period from now: not at once,
                    // which would run two ticks back to back when the change
                    // is applied at the start of a tick.
                    let next = tokio::time::Instant::now() + cfg.tick_period();
                    schedule.ticker = Ticker::starting(next, cfg.tick_period());
                }
            }
        }
    }

    /// Counts a tick of the policy on probation; puts the previous policy
    /// back when too many of its ticks fell back.
    pub(super) fn judge_probation(&mut self, fallback: bool) {
        let Some(p) = self.policy.probation.as_mut() else {
            return;
        };
        p.ticks += 1;
        p.fallbacks += u64::from(fallback);
        p.ticks_left = p.ticks_left.saturating_sub(1);
        let faulting =
            p.ticks >= Probation::MIN_TICKS && p.fallbacks as f64 > p.max_rate * p.ticks as f64;
        if !faulting {
            if p.ticks_left == 0 {
                self.policy.probation = None; // passed: the previous policy goes
                crate::ros::memory::release_freed();
            }
            return;
        }
        let p = self.policy.probation.take().expect("on probation");
        let faulty = self.lp.set_policy(p.previous);
        let why = format!(
            "policy {} rolled back to {} ({}): {} of its first {} ticks fell back to the \
             heuristic, more than policy_max_fallback_rate {}",
            faulty.name(),
            self.lp.policy_id(),
            if p.previous_path.is_empty() {
                "the embedded policy"
            } else {
                &p.previous_path
            },
            p.fallbacks,
            p.ticks,
            p.max_rate
        );
        // The parameter names the policy that decides again.
        self.policy.restoring.store(true, Ordering::SeqCst);
        let put_back = self.ros.node.set_parameter(
            "policy_path",
            ros2_client::ParameterValue::String(p.previous_path.clone()),
        );
        self.policy.restoring.store(false, Ordering::SeqCst);
        if let Err(e) = put_back {
            tracing::warn!("policy_path not put back to {}: {e}", p.previous_path);
        }
        (self.ros.say)(LogLevel::Error, &why);
        self.policy.alarm = Some(why);
        drop(faulty);
        crate::ros::memory::release_freed();
    }
}
