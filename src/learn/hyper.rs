//! Hyperparameters of the value-based algorithms, one preset file each in
//! `config/algorithms/<algo>.yaml`.

use super::schedule::Linear;
use crate::config::{ConfigError, parse_validated, read_file};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The categorical return distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Distributional {
    pub atoms: usize,
    pub v_min: f32,
    pub v_max: f32,
}

/// Proportional prioritized replay.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Prioritized {
    pub alpha: f64,
    /// Importance-sampling exponent, annealed over environment steps.
    pub beta: Linear,
    pub eps: f64,
}

/// How the target network follows the online network. Table 5 gives one
/// number in the Keras-RL convention (below 1 a Polyak factor, 1 or more a
/// copy period); the presets say which they mean.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetUpdate {
    /// `{polyak: TAU}`: target = TAU x online + (1 - TAU) x target after
    /// every update.
    Polyak(f64),
    /// `{copy_every: N}`: the online weights copied every N updates.
    CopyEvery(u64),
}

/// `target_update: {polyak: 0.01}` or `{copy_every: 100}` in YAML; a bare
/// number (this file's earlier form, two meanings by value) is refused
/// with what to write instead.
mod target_update_form {
    use super::TargetUpdate;
    use serde::de::Error as _;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(t: &TargetUpdate, s: S) -> Result<S::Ok, S::Error> {
        yaml_serde::with::singleton_map::serialize(t, s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<TargetUpdate, D::Error> {
        let v = yaml_serde::Value::deserialize(d)?;
        if let Some(x) = v.as_f64() {
            let hint = if x < 1.0 {
                format!("{{polyak: {x}}}")
            } else {
                format!("{{copy_every: {x}}}")
            };
            return Err(D::Error::custom(format!(
                "a bare number is ambiguous: write {hint} (a Polyak factor after every \
                 update) or {{copy_every: N}} (a copy every N updates)"
            )));
        }
        yaml_serde::with::singleton_map::deserialize(v).map_err(D::Error::custom)
    }
}

/// The regression loss of scalar heads (distributional heads always use
/// the cross-entropy).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Loss {
    /// Squared TD error (CleanRL). Rare large errors, such as a terminal
    /// transition among many bootstrapped ones, weigh in proportion.
    Mse,
    /// Huber with delta 1 (Mnih et al. 2015). Beyond delta it regresses the
    /// median, so when returns are far above 1 a rare terminal transition
    /// is an outlier it ignores: measured on CartPole-v1 with CleanRL's
    /// settings, the values then diverge (docs/decisions/0006-td-loss.md).
    Huber,
}

/// Everything a value-based run needs, in one visible place.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValueHyper {
    /// Adam's learning rate, the one used.
    pub learning_rate: f64,
    /// Table 5's value, kept for the record when it differs (see the preset).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub article_learning_rate: Option<f64>,
    /// Optional linear decay of the learning rate, so that late updates
    /// settle the greedy policy instead of moving it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub learning_rate_decay: Option<LearningRateDecay>,
    /// Optional running average of the online weights (this Polyak factor
    /// per update) that becomes the greedy policy, exported and evaluated,
    /// instead of the online net itself: the late online nets swing from
    /// one checkpoint to the next. Training and acting are unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_average: Option<f64>,
    /// Optional exploring starts: training episodes begin with each deficit
    /// uniform in [0, this] instead of the spec's [0, 40], so that the
    /// near-death states a good policy seldom reaches are learnt too.
    /// Evaluation always starts as docs/spec.md says.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_deficit_max: Option<u8>,
    /// Optional action repeat: the learner decides every this many steps
    /// and its action is held in between (its rewards summed), so that
    /// what it learns is to commit. `gamma` and `n_step` then count
    /// decisions, not steps; validation holds the same way.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub action_repeat: Option<u32>,
    /// Optional switching cost (decision 0033): leaving a running behaviour
    /// for another costs this much reward, so the learner switches only
    /// where the switch pays for itself; the exported file carries the
    /// cost, and wherever it runs a decision keeps the running behaviour
    /// unless another action is better by that much. A behaviour that ends
    /// for a reason of its own ([`crate::model::Model::hold_ends`]) leaves
    /// for free. Well-being is still measured on the reward without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switch_cost: Option<f64>,
    /// Training episodes, when the recipe fixes them (`train --episodes`
    /// overrides).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes: Option<u32>,
    /// Optional choice among the run's own checkpoints: the one that does
    /// best on validation episodes of its own becomes `policy.onnx`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation: Option<Validation>,
    /// Optional invalid-action masking (decision 0025): exploration, the
    /// greedy action and the bootstrap target consider only the actions
    /// whose needs hold, and the exported graph carries the same mask.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub action_mask: bool,
    /// Optional reward to train on instead of `config/model.yaml`'s
    /// (`article` or `{drive: {exponent, scale}}`); the policy still runs
    /// against, and records the hash of, the model it was given.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "yaml_serde::with::singleton_map"
    )]
    pub reward: Option<crate::model::RewardKind>,
    pub adam_eps: f64,
    pub gamma: f64,
    /// Table 5's discount, kept for the record when it differs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub article_gamma: Option<f64>,
    pub hidden: Vec<usize>,
    /// Replay capacity (Table 5's memory limit).
    pub memory: usize,
    pub batch_size: usize,
    /// How the target network follows the online one.
    #[serde(with = "target_update_form")]
    pub target_update: TargetUpdate,
    pub n_step: usize,
    pub double: bool,
    pub dueling: bool,
    /// Categorical distribution over returns (C51); none for scalar Q.
    pub distributional: Option<Distributional>,
    /// Noisy-net sigma0; exploration then comes from the noise alone.
    pub noisy: Option<f32>,
    pub prioritized: Option<Prioritized>,
    /// Epsilon-greedy exploration over environment steps (on top of the
    /// noise with noisy nets).
    pub epsilon: Linear,
    /// Environment steps of experience before the first update.
    pub learning_starts: u64,
    /// One update every this many environment steps.
    pub train_every: u64,
    /// Gradient norm clip.
    pub max_grad_norm: f32,
    /// TD loss of scalar heads.
    pub loss: Loss,
}

/// Validation inside a run: after every `every` episodes from episode
/// `from`, the greedy policy plays `episodes` episodes seeded `seed + i`
/// (keep them apart from evaluation and selection seeds), and the probe
/// states; the one `learn::validate` chooses is the run's policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Validation {
    pub every: u32,
    pub from: u32,
    pub episodes: u32,
    pub seed: u64,
}

/// From `learning_rate` down to `end` over the first `updates` updates, then `end`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningRateDecay {
    pub end: f64,
    pub updates: u64,
}

impl ValueHyper {
    /// The learning rate of update number `update` (0-based).
    pub fn learning_rate_at(&self, update: u64) -> f64 {
        match self.learning_rate_decay {
            Some(d) => Linear {
                start: self.learning_rate,
                end: d.end,
                steps: d.updates,
            }
            .at(update),
            None => self.learning_rate,
        }
    }

    pub fn from_yaml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        parse_validated(text, origin, Self::validate)
    }

    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        Self::from_yaml(&read_file(path)?, &path.display().to_string())
    }

    fn validate(&self) -> Result<(), (String, String)> {
        let mut c = crate::config::Checks::default();
        c.range("learning_rate", self.learning_rate, 1e-9, 10.0);
        if let Some(d) = &self.learning_rate_decay {
            c.range("learning_rate_decay.end", d.end, 1e-9, self.learning_rate);
        }
        if let Some(tau) = self.policy_average {
            c.range("policy_average", tau, 1e-9, 1.0);
        }
        if let Some(max) = self.initial_deficit_max {
            // 100 is death itself.
            c.range("initial_deficit_max", f64::from(max), 1.0, 99.0);
        }
        if let Some(k) = self.action_repeat {
            c.range("action_repeat", f64::from(k), 1.0, 100.0);
        }
        if let Some(cost) = self.switch_cost {
            c.range("switch_cost", cost, 0.0, 1000.0);
        }
        c.range("adam_eps", self.adam_eps, 1e-12, 1.0);
        c.range("gamma", self.gamma, 0.0, 1.0);
        match self.target_update {
            TargetUpdate::Polyak(tau) => c.range("target_update.polyak", tau, 1e-6, 1.0),
            TargetUpdate::CopyEvery(n) => {
                c.range("target_update.copy_every", n as f64, 1.0, 1e9);
            }
        }
        c.range("max_grad_norm", f64::from(self.max_grad_norm), 1e-6, 1e9);
        check_hidden(&mut c, &self.hidden);
        if self.batch_size == 0 || self.memory < self.batch_size {
            c.fail(
                "memory",
                "must hold at least one batch (batch_size >= 1)".into(),
            );
        }
        if self.n_step == 0 {
            c.fail("n_step", "must be at least 1".into());
        }
        if self.train_every == 0 {
            c.fail("train_every", "must be at least 1".into());
        }
        if let Some(d) = &self.distributional
            && (d.atoms < 2 || d.v_min.partial_cmp(&d.v_max) != Some(std::cmp::Ordering::Less))
        {
            c.fail(
                "distributional",
                "needs atoms >= 2 and v_max > v_min".into(),
            );
        }
        if let Some(p) = &self.prioritized {
            c.range("prioritized.alpha", p.alpha, 0.0, 1.0);
            c.range("prioritized.eps", p.eps, 1e-12, 1.0);
        }
        if self.episodes == Some(0) {
            c.fail("episodes", "must be at least 1".into());
        }
        if let Some(v) = &self.validation
            && (v.every == 0 || v.episodes == 0)
        {
            c.fail("validation", "every and episodes must be at least 1".into());
        }
        if let Some(kind) = &self.reward {
            kind.check(&mut c, "reward");
        }
        c.first_failure.map_or(Ok(()), Err)
    }
}

/// PPO (Schulman et al. 2017): actor and critic MLPs, each with its own
/// Adam (Table 5 gives two learning rates).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoHyper {
    /// The actor's Adam rate.
    pub learning_rate: f64,
    pub critic_learning_rate: f64,
    pub adam_eps: f64,
    pub gamma: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub article_gamma: Option<f64>,
    /// Generalised advantage estimation's lambda.
    pub gae_lambda: f64,
    /// Hidden layers of both the actor and the critic.
    pub hidden: Vec<usize>,
    /// Environment steps collected with the current policy per update.
    pub rollout_steps: usize,
    /// Passes over each rollout.
    pub epochs: usize,
    pub minibatch_size: usize,
    /// The surrogate's clip range epsilon.
    pub clip: f64,
    /// Weight of the entropy bonus in the actor's loss.
    pub entropy_coef: f64,
    /// Normalise advantages within each minibatch (CleanRL's default).
    pub normalize_advantages: bool,
    pub max_grad_norm: f32,
}

impl PpoHyper {
    fn validate(&self) -> Result<(), (String, String)> {
        let mut c = crate::config::Checks::default();
        c.range("learning_rate", self.learning_rate, 1e-9, 10.0);
        c.range(
            "critic_learning_rate",
            self.critic_learning_rate,
            1e-9,
            10.0,
        );
        c.range("adam_eps", self.adam_eps, 1e-12, 1.0);
        c.range("gamma", self.gamma, 0.0, 1.0);
        c.range("gae_lambda", self.gae_lambda, 0.0, 1.0);
        c.range("clip", self.clip, 1e-6, 10.0);
        c.range("entropy_coef", self.entropy_coef, 0.0, 10.0);
        c.range("max_grad_norm", f64::from(self.max_grad_norm), 1e-6, 1e9);
        check_hidden(&mut c, &self.hidden);
        if self.rollout_steps == 0 || self.epochs == 0 {
            c.fail(
                "rollout_steps",
                "rollout_steps and epochs must be at least 1".into(),
            );
        }
        if self.minibatch_size == 0 || self.minibatch_size > self.rollout_steps {
            c.fail(
                "minibatch_size",
                format!("must be in [1, rollout_steps = {}]", self.rollout_steps),
            );
        }
        c.first_failure.map_or(Ok(()), Err)
    }
}

/// Discrete Soft Actor-Critic (Christodoulou 2019): a softmax actor, twin
/// critics with Polyak-averaged targets, a learned temperature.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SacHyper {
    /// The actor's Adam rate.
    pub learning_rate: f64,
    pub critic_learning_rate: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub article_critic_learning_rate: Option<f64>,
    /// The temperature's Adam rate (on log alpha).
    pub alpha_learning_rate: f64,
    /// Temperature at the start.
    pub initial_alpha: f64,
    /// The entropy the temperature steers to, as a fraction of the largest,
    /// log |A|. Positive: a discrete policy's entropy is never negative.
    pub target_entropy_fraction: f64,
    pub adam_eps: f64,
    pub gamma: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub article_gamma: Option<f64>,
    /// Hidden layers of the actor and of each critic.
    pub hidden: Vec<usize>,
    pub memory: usize,
    pub batch_size: usize,
    /// Polyak factor of the target critics, after every update.
    pub tau: f64,
    /// Table 5's target update, kept for the record (see the preset).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub article_target_update: Option<f64>,
    /// Uniformly random actions before the first update.
    pub learning_starts: u64,
    pub train_every: u64,
    pub max_grad_norm: f32,
}

impl SacHyper {
    fn validate(&self) -> Result<(), (String, String)> {
        let mut c = crate::config::Checks::default();
        c.range("learning_rate", self.learning_rate, 1e-9, 10.0);
        c.range(
            "critic_learning_rate",
            self.critic_learning_rate,
            1e-9,
            10.0,
        );
        c.range("alpha_learning_rate", self.alpha_learning_rate, 1e-9, 10.0);
        c.range("initial_alpha", self.initial_alpha, 1e-9, 1e3);
        c.range(
            "target_entropy_fraction",
            self.target_entropy_fraction,
            1e-6,
            1.0,
        );
        c.range("adam_eps", self.adam_eps, 1e-12, 1.0);
        c.range("gamma", self.gamma, 0.0, 1.0);
        c.range("tau", self.tau, 1e-6, 1.0);
        c.range("max_grad_norm", f64::from(self.max_grad_norm), 1e-6, 1e9);
        check_hidden(&mut c, &self.hidden);
        if self.batch_size == 0 || self.memory < self.batch_size {
            c.fail(
                "memory",
                "must hold at least one batch (batch_size >= 1)".into(),
            );
        }
        if self.train_every == 0 {
            c.fail("train_every", "must be at least 1".into());
        }
        c.first_failure.map_or(Ok(()), Err)
    }
}

fn check_hidden(c: &mut crate::config::Checks, hidden: &[usize]) {
    if hidden.is_empty() || hidden.contains(&0) {
        c.fail(
            "hidden",
            "needs at least one layer, each with at least one unit".into(),
        );
    }
}

/// The hyperparameters of any of the eight algorithms.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
#[expect(
    clippy::large_enum_variant,
    reason = "one per run, read everywhere: a box would buy nothing"
)]
pub enum Hyper {
    Value(ValueHyper),
    Ppo(PpoHyper),
    Sac(SacHyper),
}

impl PpoHyper {
    pub fn from_yaml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        parse_validated(text, origin, Self::validate)
    }
}

impl SacHyper {
    pub fn from_yaml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        parse_validated(text, origin, Self::validate)
    }
}

impl Hyper {
    /// The value-based hyperparameters, for the DQN family.
    pub fn into_value(self) -> Option<ValueHyper> {
        match self {
            Hyper::Value(h) => Some(h),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::algo::Algo;

    /// The Rainbow preset with `line` added (before `adam_eps`).
    fn rainbow_with(line: &str) -> String {
        Algo::Rainbow
            .preset_yaml()
            .replace("\nadam_eps:", &format!("\n{line}\nadam_eps:"))
    }

    #[test]
    fn the_learning_rate_decays_linearly_then_holds_and_is_checked() {
        let yaml = Algo::Rainbow.preset_yaml();
        let plain = ValueHyper::from_yaml(yaml, "rainbow.yaml").unwrap();
        assert_eq!(plain.learning_rate_at(0), plain.learning_rate);
        assert_eq!(plain.learning_rate_at(1_000_000), plain.learning_rate);
        let decaying = yaml.replace(
            "\nlearning_rate: 5.0e-4\n",
            "\nlearning_rate: 5.0e-4\nlearning_rate_decay: { end: 1.0e-4, updates: 100 }\n",
        );
        let h = ValueHyper::from_yaml(&decaying, "rainbow.yaml").unwrap();
        assert_eq!(h.learning_rate_at(0), 5.0e-4);
        assert!((h.learning_rate_at(50) - 3.0e-4).abs() < 1e-15);
        assert_eq!(h.learning_rate_at(100), 1.0e-4);
        assert_eq!(h.learning_rate_at(10_000), 1.0e-4);
        for end in ["-1.0", "1.0e-3"] {
            let bad = decaying.replace("end: 1.0e-4", &format!("end: {end}"));
            let err = ValueHyper::from_yaml(&bad, "rainbow.yaml").unwrap_err();
            assert!(
                err.to_string().contains("learning_rate_decay.end"),
                "{end}: {err}"
            );
        }
    }

    #[test]
    fn the_policy_average_factor_is_checked() {
        let yaml = Algo::Rainbow.preset_yaml();
        assert_eq!(
            ValueHyper::from_yaml(yaml, "rainbow.yaml")
                .unwrap()
                .policy_average,
            None
        );
        let with = |tau: &str| rainbow_with(&format!("policy_average: {tau}"));
        let h = ValueHyper::from_yaml(&with("2.0e-4"), "rainbow.yaml").unwrap();
        assert_eq!(h.policy_average, Some(2.0e-4));
        for bad in ["0.0", "1.5", "-0.1"] {
            let err = ValueHyper::from_yaml(&with(bad), "rainbow.yaml").unwrap_err();
            assert!(err.to_string().contains("policy_average"), "{bad}: {err}");
        }
    }

    #[test]
    fn the_exploring_starts_range_is_checked() {
        let with = |max: &str| rainbow_with(&format!("initial_deficit_max: {max}"));
        let h = ValueHyper::from_yaml(&with("70"), "rainbow.yaml").unwrap();
        assert_eq!(h.initial_deficit_max, Some(70));
        for bad in ["0", "100", "300", "-5", "40.5"] {
            let err = ValueHyper::from_yaml(&with(bad), "rainbow.yaml").unwrap_err();
            assert!(
                err.to_string().contains("initial_deficit_max"),
                "{bad}: {err}"
            );
        }
    }

    #[test]
    fn the_target_update_says_which_kind_it_is() {
        let dqn = ValueHyper::from_yaml(Algo::Dqn.preset_yaml(), "dqn.yaml").unwrap();
        assert_eq!(dqn.target_update, TargetUpdate::Polyak(0.01));
        let rainbow = ValueHyper::from_yaml(Algo::Rainbow.preset_yaml(), "rainbow.yaml").unwrap();
        assert_eq!(rainbow.target_update, TargetUpdate::CopyEvery(100));
        // Written back as it is read (hyperparameters.yaml of a run).
        let again = yaml_serde::to_string(&rainbow).unwrap();
        assert!(
            again.contains("target_update:\n  copy_every: 100\n"),
            "{again}"
        );
        assert_eq!(
            ValueHyper::from_yaml(&again, "again.yaml").unwrap(),
            rainbow
        );
        let with = |v: &str| {
            Algo::Rainbow.preset_yaml().replace(
                "target_update: {copy_every: 100}",
                &format!("target_update: {v}"),
            )
        };
        let err = ValueHyper::from_yaml(&with("100"), "old.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("{copy_every: 100}") && err.contains("ambiguous"),
            "{err}"
        );
        let err = ValueHyper::from_yaml(&with("0.01"), "old.yaml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("{polyak: 0.01}"), "{err}");
        for (bad, key) in [
            ("{polyak: 1.5}", "target_update.polyak"),
            ("{copy_every: 0}", "target_update.copy_every"),
        ] {
            let err = ValueHyper::from_yaml(&with(bad), "bad.yaml")
                .unwrap_err()
                .to_string();
            assert!(err.contains(key), "{bad}: {err}");
        }
        assert!(ValueHyper::from_yaml(&with("{every: 3}"), "bad.yaml").is_err());
    }
}
