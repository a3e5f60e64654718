//! The choice a run makes among its own checkpoints: each one plays the
//! recipe's validation episodes and the probe states of `policy inspect`.
//! The run's policy is the checkpoint that survives most of them, then
//! gives the expected action on most probes, then is best by `policy
//! select`'s order ([`crate::eval::best`]) (docs/decisions/0027, the order 0026).

use super::hyper::Validation;
use crate::env::{Env, EnvOptions};
use crate::eval::sense::probes_expected;
use crate::eval::{Floors, Score, best, run_episodes};
use crate::model::Model;
use crate::policy::Held;
use crate::policy::onnx::{OnnxPolicy, PolicyError};
use crate::world::SimConfig;
use std::sync::Arc;

/// A validated checkpoint.
pub struct Checked {
    pub episode: u32,
    pub score: Score,
    /// Probe states whose action a person would expect.
    pub probes: usize,
    pub bytes: Vec<u8>,
}

pub struct Validator {
    plan: Validation,
    env: Env,
    /// Steps each decision is held, as in training.
    hold: u32,
    pub checked: Vec<Checked>,
}

impl Validator {
    /// Validation episodes start as evaluation ones do (docs/spec.md), on
    /// `model` as given: what the policy will run against; each decision
    /// held `hold` steps, as the run trains.
    pub fn new(
        plan: Validation,
        model: Arc<Model>,
        sim: SimConfig,
        max_steps: u32,
        hold: u32,
    ) -> Self {
        let options = EnvOptions {
            max_steps,
            ..EnvOptions::default()
        };
        Validator {
            plan,
            env: Env::new(model, sim, options),
            hold,
            checked: Vec::new(),
        }
    }

    pub fn due(&self, episode: u32) -> bool {
        episode >= self.plan.from && episode % self.plan.every == 0
    }

    /// Plays the policy file `bytes` (written after `episode` episodes).
    pub fn check(&mut self, episode: u32, bytes: Vec<u8>) -> Result<&Checked, PolicyError> {
        let policy = OnnxPolicy::from_bytes(&bytes, &format!("checkpoint {episode}"))?;
        let mut policy = Held::new(policy, self.hold, self.env.model());
        let played = run_episodes(
            &mut self.env,
            &mut policy,
            self.plan.episodes,
            self.plan.seed,
            |_, _, _| {},
        );
        let score = Score::of(&played).expect("validation plays at least one episode");
        // The probes ask the policy itself, one state at a time.
        let probes = probes_expected(policy.inner_mut(), self.env.model());
        self.checked.push(Checked {
            episode,
            score,
            probes,
            bytes,
        });
        Ok(self.checked.last().expect("just pushed"))
    }

    /// The chosen checkpoint's index in [`Self::checked`].
    pub fn chosen(&self) -> Option<usize> {
        choose(&self.checked)
    }
}

/// Survival first (the one thing the robot cannot undo), then the probes:
/// a wrong action in a state whose answer a person can tell weighs more
/// than a tenth of a point of well-being.
fn choose(checked: &[Checked]) -> Option<usize> {
    let first = |c: &Checked| (c.score.survived, c.probes);
    let top = checked.iter().map(first).max()?;
    let (indices, scores): (Vec<usize>, Vec<Score>) = checked
        .iter()
        .enumerate()
        .filter(|(_, c)| first(c) == top)
        .map(|(i, c)| (i, c.score))
        .unzip();
    best(&scores, &Floors::default()).map(|k| indices[k])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::MeanSummary;

    fn checked(episode: u32, survived: usize, probes: usize, phys: f64) -> Checked {
        Checked {
            episode,
            score: Score {
                episodes: 30,
                survived,
                mean: MeanSummary {
                    reward: 0.0,
                    steps: 3000.0,
                    physiological_wellbeing: phys,
                    social_wellbeing: 100.0,
                    social_reward: 0.0,
                    wasted_actions: 0.0,
                    changes_per_minute: 0.0,
                    mean_behaviour_s: 0.0,
                    median_behaviour_s: 0.0,
                    one_tick_behaviours: 0.0,
                },
            },
            probes,
            bytes: Vec::new(),
        }
    }

    #[test]
    fn survival_then_probes_then_wellbeing() {
        let runs = [
            checked(60, 29, 12, 99.0),
            checked(65, 30, 11, 98.0),
            checked(70, 30, 12, 97.0),
            checked(75, 30, 12, 97.5),
            checked(80, 30, 10, 99.5),
        ];
        assert_eq!(choose(&runs).map(|i| runs[i].episode), Some(75));
        assert_eq!(choose(&runs[..3]).map(|i| runs[i].episode), Some(70));
        assert_eq!(choose(&runs[..2]).map(|i| runs[i].episode), Some(65));
        assert_eq!(choose(&[]), None);
    }
}
