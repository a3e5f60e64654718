//! Policies in the running node: loading them at start and at configure
//! (a refused file leaves the embedded policy), what the node knows of them,
//! and the probation of a policy swapped in live.

use crate::decision::DecisionLoop;
use crate::policy::Policy;
use crate::policy::onnx::OnnxPolicy;
use crate::ros::param_services::load_policy;
use crate::ros::params::NodeConfig;
use anyhow::Result;
use ros2_client::log::LogLevel;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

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

/// The policies' standing: loaded at start, swapped, on probation, refused.
pub(super) struct PolicyWatch {
    /// The policy was loaded (and validated) at start: the first configure
    /// uses it rather than loading it again.
    pub(super) loaded_at_start: bool,
    /// Set while the loop puts `policy_path` back after a rollback.
    pub(super) restoring: Arc<AtomicBool>,
    /// A policy problem that /diagnostics reports as an error until a valid
    /// policy is swapped in.
    pub(super) alarm: Option<String>,
    /// The policy swapped in last, while on probation.
    pub(super) probation: Option<Probation>,
    /// The parameters as the parameter services hold them.
    pub(super) shared: Arc<Mutex<NodeConfig>>,
}

impl PolicyWatch {
    /// Just after the start's policies were loaded; `alarm`: why the
    /// configured one was refused, if it was.
    pub(super) fn started(
        restoring: Arc<AtomicBool>,
        alarm: Option<String>,
        shared: Arc<Mutex<NodeConfig>>,
    ) -> Self {
        PolicyWatch {
            loaded_at_start: true,
            restoring,
            alarm,
            probation: None,
            shared,
        }
    }

    /// A policy swapped in live: `old` is kept, and put back if the new
    /// one falls back too often in its first `policy_probation_s`.
    pub(super) fn swapped(&mut self, old: Box<dyn Policy>, previous_path: String) {
        self.alarm = None;
        let cfg = self.shared.lock().expect("config lock").clone();
        let ticks = (cfg.policy_probation_s / cfg.tick_period_s).ceil() as u64;
        self.probation = (ticks > 0).then(|| Probation {
            previous: old,
            previous_path,
            ticks_left: ticks,
            ticks: 0,
            fallbacks: 0,
            max_rate: cfg.policy_max_fallback_rate,
        });
    }

    /// Counts a tick of the policy on probation; puts the previous policy
    /// back in `lp` (and in the `policy_path` parameter of `node`) when too
    /// many of its ticks fell back.
    pub(super) fn judge(
        &mut self,
        fallback: bool,
        lp: &mut DecisionLoop,
        node: &ros2_client::Node,
        say: &dyn Fn(LogLevel, &str),
    ) {
        let Some(p) = self.probation.as_mut() else {
            return;
        };
        p.ticks += 1;
        p.fallbacks += u64::from(fallback);
        p.ticks_left = p.ticks_left.saturating_sub(1);
        let faulting =
            p.ticks >= Probation::MIN_TICKS && p.fallbacks as f64 > p.max_rate * p.ticks as f64;
        if !faulting {
            if p.ticks_left == 0 {
                self.probation = None; // passed: the previous policy goes
                crate::ros::memory::release_freed();
            }
            return;
        }
        let p = self.probation.take().expect("on probation");
        let faulty = lp.set_policy(p.previous);
        let why = format!(
            "policy {} rolled back to {} ({}): {} of its first {} ticks fell back to the \
             heuristic, more than policy_max_fallback_rate {}",
            faulty.name(),
            lp.policy_id(),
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
        self.restoring.store(true, Ordering::SeqCst);
        let put_back = node.set_parameter(
            "policy_path",
            ros2_client::ParameterValue::String(p.previous_path.clone()),
        );
        self.restoring.store(false, Ordering::SeqCst);
        if let Err(e) = put_back {
            tracing::warn!("policy_path not put back to {}: {e}", p.previous_path);
        }
        say(LogLevel::Error, &why);
        self.alarm = Some(why);
        drop(faulty);
        crate::ros::memory::release_freed();
    }
}
