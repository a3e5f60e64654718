//! `config/model.yaml`: the model's numbers, parsed strictly and validated.

use super::types::{AgendaKind, Need, Process, Stimulus};
use crate::config::{Checks, ConfigError, parse_validated, read_file};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;

/// The configuration shipped with the project, embedded in the binary so that
/// `mini-decision sim` runs anywhere.
pub const DEFAULT_MODEL_YAML: &str = include_str!("../../config/model.yaml");

/// One value per biological process, every one required.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerProcess<T> {
    pub sleep: T,
    pub social_entertainment: T,
    pub self_entertainment: T,
    pub cognitive_interaction: T,
    pub physical_interaction: T,
    pub stress: T,
    pub energy: T,
}

impl<T> PerProcess<T> {
    pub fn get(&self, p: Process) -> &T {
        match p {
            Process::Sleep => &self.sleep,
            Process::SocialEntertainment => &self.social_entertainment,
            Process::SelfEntertainment => &self.self_entertainment,
            Process::CognitiveInteraction => &self.cognitive_interaction,
            Process::PhysicalInteraction => &self.physical_interaction,
            Process::Stress => &self.stress,
            Process::Energy => &self.energy,
        }
    }
}

/// One value per action, every one required.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerAction<T> {
    pub sleep: T,
    pub wait: T,
    pub play_with_user: T,
    pub play_alone: T,
    pub talk: T,
    pub meditate: T,
    pub request_affect: T,
    pub call_user: T,
    pub planned_activity: T,
    pub tell_reminder: T,
}

impl<T> PerAction<T> {
    pub fn get(&self, a: super::Action) -> &T {
        use super::Action as A;
        match a {
            A::Sleep => &self.sleep,
            A::Wait => &self.wait,
            A::PlayWithUser => &self.play_with_user,
            A::PlayAlone => &self.play_alone,
            A::Talk => &self.talk,
            A::Meditate => &self.meditate,
            A::RequestAffect => &self.request_affect,
            A::CallUser => &self.call_user,
            A::PlannedActivity => &self.planned_activity,
            A::TellReminder => &self.tell_reminder,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessConfig {
    /// Natural drift per step (Table 2's variation).
    pub variation: f64,
    /// The value at which the process has no deficit.
    pub ideal: f64,
    pub stimulus: Stimulus,
    /// Gain of the stimulus on the motivation (Eq. 4).
    pub alpha: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionConfig {
    /// Change per step of each named process, applied when `needs` holds.
    #[serde(default)]
    pub effects: BTreeMap<Process, f64>,
    #[serde(default)]
    pub needs: Need,
    /// Chance in simulation that the action succeeds (1 when not given).
    #[serde(default = "one")]
    pub success_chance: f64,
    /// The agenda kind this action serves and clears.
    #[serde(default)]
    pub clears: Option<AgendaKind>,
}

fn one() -> f64 {
    1.0
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StimuliConfig {
    pub dark_below: f64,
    pub user_rate_per_second: f64,
}

/// How Eq. 6 weighs each deficit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    /// `w_i = cv_i / 100` (Eq. 7 as written).
    CurrentValue,
    /// `w_i = 1`: the plain mean deficit.
    Uniform,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SocialRewards {
    pub low: f64,
    pub moderate: f64,
    pub high: f64,
}

/// What the step reward pays for (decision 0022).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardKind {
    /// Eq. 5 as the article writes it: change of PhysWb, social reward, and
    /// `dominant_bonus` for any reduction of the dominant deficit.
    #[default]
    Article,
    /// Drive reduction (Keramati & Gutkin 2014): `D(s) - D(s')` with the
    /// drive `D = scale * sum_i (d_i / 100)^e_i`, plus the social reward and
    /// the death penalty; no bonus. Maximising its discounted sum is keeping
    /// the discounted drive low. `e_i` is `exponent`, or for a process whose
    /// ideal is 100 (it depletes: entertainment, interaction, energy)
    /// `depleting_exponent` where given: Eq. 7 weighs those deficits about
    /// linearly while small and sleep's and stress's quadratically, so
    /// exponents 1 and 2 make the drive match PhysWb near the ideal.
    Drive {
        exponent: f64,
        scale: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        depleting_exponent: Option<f64>,
    },
}

impl RewardKind {
    fn is_article(&self) -> bool {
        *self == RewardKind::Article
    }

    /// The drive's ranges, reported under `key` (the model file's
    /// `reward.kind` or a recipe's `reward`).
    pub(crate) fn check(&self, checks: &mut Checks, key: &str) {
        if let RewardKind::Drive {
            exponent,
            scale,
            depleting_exponent,
        } = *self
        {
            checks.range(&format!("{key}.drive.exponent"), exponent, 1.0, 8.0);
            checks.range(&format!("{key}.drive.scale"), scale, 1e-6, 1e6);
            if let Some(e) = depleting_exponent {
                checks.range(&format!("{key}.drive.depleting_exponent"), e, 1.0, 8.0);
            }
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardConfig {
    /// Left out of the canonical form when it is the article's, so that
    /// policies trained before the option existed keep their model hash.
    #[serde(
        default,
        skip_serializing_if = "RewardKind::is_article",
        with = "yaml_serde::with::singleton_map"
    )]
    pub kind: RewardKind,
    pub wellbeing_weighting: Weighting,
    pub dominant_bonus: f64,
    pub death_penalty: f64,
    pub death_deficit: f64,
    pub social: SocialRewards,
}

/// The whole of `config/model.yaml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    pub step_seconds: f64,
    pub processes: PerProcess<ProcessConfig>,
    pub actions: PerAction<ActionConfig>,
    pub stimuli: StimuliConfig,
    pub reward: RewardConfig,
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self::from_yaml(DEFAULT_MODEL_YAML, "embedded config/model.yaml")
            .expect("the embedded model configuration is valid")
    }
}

impl ModelConfig {
    pub fn from_yaml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        parse_validated(text, origin, Self::validate)
    }

    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        Self::from_yaml(&read_file(path)?, &path.display().to_string())
    }

    /// SHA-256 (hex) of the canonical form: the parsed values as compact JSON,
    /// keys in declaration order. Comments, layout and key order in the YAML
    /// do not change it; any number does.
    pub fn sha256(&self) -> String {
        let canonical = serde_json::to_vec(self).expect("model config serialises");
        let digest = Sha256::digest(&canonical);
        digest.iter().map(|b| format!("{b:02x}")).collect()
    }

    fn validate(&self) -> Result<(), (String, String)> {
        let mut checks = Checks::default();
        checks.range("step_seconds", self.step_seconds, 1e-3, 3600.0);
        for p in Process::ALL {
            let c = self.processes.get(p);
            let key = |f: &str| format!("processes.{}.{f}", p.name());
            checks.range(&key("variation"), c.variation, -100.0, 100.0);
            checks.range(&key("ideal"), c.ideal, 0.0, 100.0);
            checks.range(&key("alpha"), c.alpha, 0.0, 1.0);
        }
        let mut clears = Vec::new();
        for a in super::Action::ALL {
            let c = self.actions.get(a);
            let key = |f: &str| format!("actions.{}.{f}", a.name());
            for (p, v) in &c.effects {
                checks.range(&key(&format!("effects.{}", p.name())), *v, -100.0, 100.0);
            }
            checks.range(&key("success_chance"), c.success_chance, 0.0, 1.0);
            if let Some(kind) = c.clears {
                clears.push((kind, a));
            }
        }
        for kind in [AgendaKind::Activity, AgendaKind::Reminder] {
            let n = clears.iter().filter(|(k, _)| *k == kind).count();
            if n != 1 {
                checks.fail(
                    "actions",
                    format!("exactly one action must clear {kind:?} events, found {n}"),
                );
            }
        }
        checks.range("stimuli.dark_below", self.stimuli.dark_below, 0.0, 100.0);
        checks.range(
            "stimuli.user_rate_per_second",
            self.stimuli.user_rate_per_second,
            1e-6,
            1e6,
        );
        let r = &self.reward;
        checks.range("reward.dominant_bonus", r.dominant_bonus, -1e6, 1e6);
        r.kind.check(&mut checks, "reward.kind");
        checks.range("reward.death_penalty", r.death_penalty, -1e6, 1e6);
        checks.range("reward.death_deficit", r.death_deficit, 1e-6, 100.0);
        checks.range("reward.social.low", r.social.low, -1e6, 1e6);
        checks.range("reward.social.moderate", r.social.moderate, -1e6, 1e6);
        checks.range("reward.social.high", r.social.high, -1e6, 1e6);
        checks.first_failure.map_or(Ok(()), Err)
    }
}
