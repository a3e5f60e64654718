//! The planner baseline: rollout policy improvement on the true simulator
//! (docs/decisions/0012-planner.md).
//!
//! It reads the whole simulated environment, not the observation, so it is
//! an upper bound for the learned policies and cannot run on the robot.

use super::{Baseline, Decision, Policy, PolicyError, Situation};
use crate::config::{Checks, ConfigError, parse_validated, read_file};
use crate::env::Env;
use crate::model::{Action, Model, Need, Process, State};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub const DEFAULT_PLANNER_YAML: &str = include_str!("../../config/planner.yaml");

/// The whole of `config/planner.yaml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerConfig {
    /// Sampled futures per candidate action.
    pub rollouts: u32,
    /// Steps per sampled future of a single-step candidate, its own step
    /// included.
    pub horizon: u32,
    /// Discount of the rollout return.
    pub discount: f64,
    /// Value of being alive at a future's end, per step the episode has left.
    pub tail_reward_per_step: f64,
    /// Steps a held candidate repeats its action (below 2: no held candidates).
    pub hold: u32,
    /// Steps per sampled future of a held candidate.
    pub hold_horizon: u32,
    /// How much better than the rollout policy's own action, on average over
    /// the same futures, another move must score to be chosen.
    pub min_advantage: f64,
    /// Steps each decision is held (the planner under commitment, as `sim
    /// --hold-steps` runs it): every move is scored held this long, and the
    /// rollout policy's decisions after it too.
    #[serde(default = "one")]
    pub commit: u32,
    /// The baseline that acts after the candidate (not the planner).
    pub rollout_policy: String,
}

fn one() -> u32 {
    1
}

/// Bounds that keep a mistyped budget from running for days.
const MAX_ROLLOUTS: u32 = 10_000;
const MAX_HORIZON: u32 = 100_000;

impl Default for PlannerConfig {
    fn default() -> Self {
        Self::from_yaml(DEFAULT_PLANNER_YAML, "embedded config/planner.yaml")
            .expect("the embedded planner configuration is valid")
    }
}

impl PlannerConfig {
    pub fn from_yaml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        parse_validated(text, origin, PlannerConfig::validate)
    }

    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        Self::from_yaml(&read_file(path)?, &path.display().to_string())
    }

    /// Replaces the budget with `ROLLOUTS:HORIZON` or
    /// `ROLLOUTS:HORIZON:HOLD_HORIZON` (e.g. `4:30:400`).
    pub fn with_budget(mut self, budget: &str) -> Result<Self, ConfigError> {
        let invalid = |message: String| ConfigError::Invalid {
            origin: "--planner-budget".into(),
            key: budget.into(),
            message,
        };
        let parts: Vec<&str> = budget.split(':').collect();
        if !(2..=3).contains(&parts.len()) {
            return Err(invalid(
                "expected ROLLOUTS:HORIZON[:HOLD_HORIZON], whole numbers (e.g. 4:30:400)".into(),
            ));
        }
        let number = |s: &str, what: &str| {
            s.trim()
                .parse::<u32>()
                .map_err(|_| invalid(format!("{what} `{s}` is not a whole number")))
        };
        self.rollouts = number(parts[0], "ROLLOUTS")?;
        self.horizon = number(parts[1], "HORIZON")?;
        if let Some(h) = parts.get(2) {
            self.hold_horizon = number(h, "HOLD_HORIZON")?;
        }
        self.validate()
            .map_err(|(key, message)| invalid(format!("{key} {message}")))?;
        Ok(self)
    }

    fn validate(&self) -> Result<(), (String, String)> {
        let mut c = Checks::default();
        for (key, v, max) in [
            ("rollouts", self.rollouts, MAX_ROLLOUTS),
            ("horizon", self.horizon, MAX_HORIZON),
            ("hold_horizon", self.hold_horizon, MAX_HORIZON),
            ("commit", self.commit, 100),
        ] {
            if !(1..=max).contains(&v) {
                c.fail(
                    key,
                    format!("must be a whole number in [1, {max}], got {v}"),
                );
            }
        }
        if !(self.discount > 0.0 && self.discount <= 1.0) {
            c.fail(
                "discount",
                format!("must be a number in (0, 1], got {}", self.discount),
            );
        }
        c.range("tail_reward_per_step", self.tail_reward_per_step, 0.0, 1e3);
        c.range("min_advantage", self.min_advantage, 0.0, 1e6);
        if let Err(message) = self.rollout_baseline() {
            c.fail("rollout_policy", message);
        }
        c.first_failure.map_or(Ok(()), Err)
    }

    fn rollout_baseline(&self) -> Result<Baseline, String> {
        match self.rollout_policy.parse() {
            Ok(Baseline::Planner) => {
                Err("cannot be the planner itself (heuristic, random or always:<action>)".into())
            }
            Ok(b) => Ok(b),
            Err(e) => Err(e.to_string()),
        }
    }
}

/// At each step: every distinct action once (on `rollouts` sampled futures
/// of `horizon` steps) and the dark-needing ones held (futures of
/// `hold_horizon` steps), each followed by the rollout policy and compared
/// with the rollout policy's own choice on the same futures.
#[derive(Clone, Debug)]
pub struct Planner {
    config: PlannerConfig,
    rollout: Baseline,
    /// Seeds the sampled futures, so a seeded run is deterministic.
    rng: ChaCha8Rng,
}

impl Planner {
    pub fn new(config: PlannerConfig, seed: u64) -> Self {
        let rollout = config
            .rollout_baseline()
            .expect("a validated planner configuration");
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Not the world's stream nor the random policy's, which may share the seed.
        rng.set_stream(2);
        Planner {
            config,
            rollout,
            rng,
        }
    }

    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    fn rollout_policy(&self, model: &Model, seed: u64) -> Box<dyn Policy> {
        self.rollout
            .policy(model, seed)
            .expect("validated: the rollout policy is not the planner")
    }

    /// The discounted return of the candidate then the rollout policy, on a
    /// copy of `root` whose world draws come from `seed`, and whether the
    /// robot died in that future.
    fn rollout_return(&self, root: &Env, first: Candidate, seed: u64) -> (f64, bool) {
        let mut env = root.clone();
        let mut policy = self.rollout_policy(env.model(), seed);
        let (mut ret, mut weight, mut action) = (0.0, 1.0, first.action);
        let commit = self.config.commit;
        for t in 0..first.horizon {
            // A fresh stream per step: the world's draws at step t are the
            // same for every candidate even where their actions drew a
            // different number of times before (common random numbers that
            // stay common).
            env.reseed_world(seed ^ u64::from(t).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let step = env.step(action).expect("planning happens mid-episode");
            ret += weight * step.reward;
            if step.terminated || step.truncated {
                // A death forfeits the tail below; the episode's end has none.
                return (ret, step.terminated);
            }
            weight *= self.config.discount;
            // The rollout policy sees every step (some keep state); a held
            // action gives way to it once it stops acting on anything.
            let next = policy.act(&step.observation);
            let decides = t + 1 >= first.steps && (t + 1 - first.steps) % commit == 0;
            if decides || is_noop(env.model(), env.state(), action) {
                action = next;
            }
        }
        // Alive at the horizon: the rest of the episode is still to earn. The
        // changes of PhysWb in the reward add up to its value at the
        // episode's end minus its value now, so a value reached mid-episode
        // is not earned: take it back out (what stays is the bonus and the
        // social reward), or the planner chases the PhysWb of the horizon.
        let left = env.options().max_steps - env.steps();
        let wb_change = env.derived().phys_wb - root.derived().phys_wb;
        let tail = self.config.tail_reward_per_step * f64::from(left);
        (ret + weight * (tail - wb_change), false)
    }
}

/// Whether `a` leaves the world exactly as doing nothing would: no effect,
/// no random draw, nothing served. Such actions have identical futures under
/// the same seed, so the planner scores one of them for all.
fn is_noop(model: &Model, state: &State, a: Action) -> bool {
    let serves = model
        .clears(a)
        .is_some_and(|k| state.agenda.is_some_and(|ev| ev.kind == k));
    let inert = !model.needs_hold(a, state)
        || (Process::ALL.iter().all(|&p| model.effect(a, p) == 0.0)
            && model.success_chance(a) >= 1.0);
    a != Action::CallUser && !serves && inert
}

/// A first move to score: `action` for `steps` steps, then the rollout
/// policy, `horizon` steps in all. Only its first step is taken; the planner
/// plans again after it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Candidate {
    action: Action,
    steps: u32,
    horizon: u32,
}

/// The moves worth scoring from `state`, as (the rollout policy's own move,
/// the others) pairs that share a horizon: every other action once, with one
/// representative for all the no-ops, against the own action over `horizon`
/// steps; then, with `hold` above 1, each action that needs the dark and acts
/// now, held `hold` steps, against the own action over `hold_horizon` steps.
/// The dark is the one need that lapses for hundreds of steps whatever the
/// robot does (the user comes when called): against a lighted period a
/// single step of sleep barely shows, a dark stretch slept through does, and
/// only a future as long as a lighted period shows a death it causes.
fn candidates(
    model: &Model,
    state: &State,
    own: Action,
    c: &PlannerConfig,
) -> Vec<(Candidate, Vec<Candidate>)> {
    // "Once" is one decision: `commit` steps under commitment.
    let once = |action| Candidate {
        action,
        steps: c.commit.max(1),
        horizon: c.horizon,
    };
    let mut singles = Vec::new();
    let mut noop_seen = is_noop(model, state, own);
    for a in Action::ALL {
        if a == own {
            continue;
        }
        if is_noop(model, state, a) {
            if noop_seen {
                continue;
            }
            noop_seen = true;
        }
        singles.push(once(a));
    }
    let mut groups = vec![(once(own), singles)];
    if c.hold > 1 {
        let held: Vec<Candidate> = Action::ALL
            .into_iter()
            .filter(|&a| model.needs(a) == Need::Dark && !is_noop(model, state, a))
            .map(|action| Candidate {
                action,
                steps: c.hold,
                horizon: c.hold_horizon,
            })
            .collect();
        if !held.is_empty() {
            let reference = Candidate {
                horizon: c.hold_horizon,
                ..once(own)
            };
            groups.push((reference, held));
        }
    }
    groups
}

impl Policy for Planner {
    fn name(&self) -> &str {
        "planner"
    }

    /// Needs the simulator: on the robot there is no world to plan in.
    fn decide(&mut self, situation: Situation<'_>) -> Result<Decision, PolicyError> {
        let env = situation.env.ok_or_else(|| PolicyError {
            origin: "planner".into(),
            problem: "plans on the simulator's state, and there is none here".into(),
        })?;
        Ok(Decision::action(self.choose(env)))
    }
}

impl Planner {
    fn choose(&mut self, env: &Env) -> Action {
        let k = self.config.rollouts as usize;
        // Drawn before the parallel part and shared by every candidate
        // (common random numbers: the candidates are compared on the same
        // futures), so the choice does not depend on the thread count.
        let seeds: Vec<u64> = (0..k).map(|_| self.rng.random()).collect();
        let own = self
            .rollout_policy(env.model(), seeds[0])
            .act(&env.observation());
        let groups = candidates(env.model(), env.state(), own, &self.config);
        // Each group's reference first, then its moves.
        let moves: Vec<Candidate> = groups
            .iter()
            .flat_map(|(r, ms)| std::iter::once(r).chain(ms))
            .copied()
            .collect();
        if moves.len() == 1 {
            return own;
        }
        let returns: Vec<(f64, bool)> = (0..moves.len() * k)
            .into_par_iter()
            .map(|j| self.rollout_return(env, moves[j / k], seeds[j % k]))
            .collect();
        // Each move is paired with the own move over the same futures; it
        // must win by `min_advantage`, so that noise alone does not make the
        // planner worse than its rollout policy.
        let mut per_move = returns.chunks(k);
        // The best move that beats the own move by `min_advantage`. A held
        // move is there to avoid a death: it must also die in fewer of the
        // futures than the own move (else held sleep wins on the noise of
        // long futures and costs reward: docs/decisions/0012-planner.md).
        let mut best = (own, self.config.min_advantage);
        for (_, ms) in &groups {
            let held = ms[0].steps > self.config.commit.max(1);
            let reference = per_move.next().expect("one chunk per move");
            let deaths = |r: &[(f64, bool)]| r.iter().filter(|x| x.1).count();
            for (m, r) in ms.iter().zip(per_move.by_ref()) {
                let advantage =
                    r.iter().zip(reference).map(|(a, b)| a.0 - b.0).sum::<f64>() / k as f64;
                let safer = !held || deaths(r) < deaths(reference);
                if safer && advantage > best.1 {
                    best = (m.action, advantage);
                }
            }
        }
        best.0
    }
}

/// The budget, as reports show it beside the planner's name.
impl std::fmt::Display for PlannerConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} rollouts x {} steps, held x {}, then {}",
            self.rollouts, self.horizon, self.hold_horizon, self.rollout_policy
        )?;
        if self.commit > 1 {
            write!(f, ", every move held {} steps", self.commit)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::EnvOptions;

    /// The no-op grouping is sound: from the same copy and seed, every
    /// action it groups gives the same step, however the state looks.
    #[test]
    fn grouped_noops_step_identically() {
        let mut env = Env::with_defaults(EnvOptions::default());
        let mut h = crate::policy::Heuristic::new(env.model());
        let mut grouped = 0;
        for seed in 0..20 {
            let mut obs = env.reset(Some(seed));
            for t in 0..300u64 {
                let noops: Vec<Action> = Action::ALL
                    .into_iter()
                    .filter(|&a| is_noop(env.model(), env.state(), a))
                    .collect();
                let step_with = |a| {
                    let mut copy = env.clone();
                    copy.reseed_world(seed * 1000 + t);
                    let mut step = copy.step(a).unwrap();
                    // Only this flag may differ: an action without effects
                    // "applies" them when its needs hold.
                    step.info.effect_applied = false;
                    (
                        step,
                        *copy.state(),
                        copy.clone().step(Action::Wait).unwrap(),
                    )
                };
                if let Some((&first, rest)) = noops.split_first() {
                    let reference = step_with(first);
                    for &a in rest {
                        assert_eq!(step_with(a), reference, "{a} vs {first}");
                        grouped += 1;
                    }
                }
                let step = env.step(h.act(&obs)).unwrap();
                obs = step.observation;
                if step.terminated || step.truncated {
                    break;
                }
            }
        }
        assert!(grouped > 1000, "only {grouped} grouped actions checked");
    }

    #[test]
    fn the_rollout_policy_is_the_reference_and_sleep_is_held_in_the_dark() {
        let model = Model::default();
        let c = PlannerConfig::default();
        let mut dark = model.state_with_deficits([30.0; 7], 0.0, 0.0);
        let groups = candidates(&model, &dark, Action::PlayAlone, &c);
        let own = Candidate {
            action: Action::PlayAlone,
            steps: 1,
            horizon: c.horizon,
        };
        assert_eq!(groups[0].0, own);
        // No user and nothing pending: play_with_user, talk, request_affect,
        // planned_activity and tell_reminder do nothing, one of them is
        // scored beside sleep, wait, meditate and call_user.
        assert_eq!(groups[0].1.len(), 5);
        assert!(
            groups[0]
                .1
                .iter()
                .all(|m| m.steps == 1 && m.action != own.action)
        );
        let held = Candidate {
            action: Action::Sleep,
            steps: c.hold,
            horizon: c.hold_horizon,
        };
        let long_own = Candidate {
            horizon: c.hold_horizon,
            ..own
        };
        assert_eq!(groups[1], (long_own, vec![held]));
        assert_eq!(groups.len(), 2);
        dark.light = 50.0;
        assert_eq!(candidates(&model, &dark, Action::PlayAlone, &c).len(), 1);
    }

    #[test]
    fn under_commitment_every_move_is_scored_held() {
        let model = Model::default();
        let c = PlannerConfig {
            commit: 6,
            ..PlannerConfig::default()
        };
        assert_eq!(PlannerConfig::default().commit, 1);
        let state = model.state_with_deficits([30.0; 7], 50.0, 50.0);
        let groups = candidates(&model, &state, Action::PlayAlone, &c);
        assert_eq!(groups.len(), 1);
        let (own, others) = &groups[0];
        assert_eq!(own.steps, 6);
        assert!(others.iter().all(|m| m.steps == 6), "{others:?}");
        assert!(c.to_string().ends_with("every move held 6 steps"), "{c}");
        let bad = PlannerConfig::from_yaml(
            &DEFAULT_PLANNER_YAML.replace("commit: 1", "commit: 0"),
            "test",
        );
        assert!(bad.is_err());
    }
}
