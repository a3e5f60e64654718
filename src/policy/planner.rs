//! The planner baseline: rollout policy improvement on the true simulator
//! (docs/decisions/0012-planner.md).
//!
//! It reads the whole simulated environment, not the observation, so it is
//! an upper bound for the learned policies and cannot run on the robot.

use super::{Agent, Baseline, Policy};
use crate::env::Env;
use crate::model::config::{Checks, ConfigError, parse_validated, read_file};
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
    /// Steps per sampled future, the candidate's own step included.
    pub horizon: u32,
    /// Discount of the rollout return.
    pub discount: f64,
    /// Value of being alive at a future's end, per step the episode has left.
    pub tail_reward_per_step: f64,
    /// Steps a held candidate repeats its action (below 2: no held candidates).
    pub hold: u32,
    /// How much better than the rollout policy's own action, on average over
    /// the same futures, another move must score to be chosen.
    pub min_advantage: f64,
    /// The baseline that acts after the candidate (not the planner).
    pub rollout_policy: String,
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

    /// Replaces the budget with `ROLLOUTS:HORIZON` (e.g. `8:100`).
    pub fn with_budget(mut self, budget: &str) -> Result<Self, ConfigError> {
        let invalid = |message: String| ConfigError::Invalid {
            origin: "--planner-budget".into(),
            key: budget.into(),
            message,
        };
        let (r, h) = budget.split_once(':').ok_or_else(|| {
            invalid("expected ROLLOUTS:HORIZON, two whole numbers (e.g. 8:100)".into())
        })?;
        let number = |s: &str, what: &str| {
            s.trim()
                .parse::<u32>()
                .map_err(|_| invalid(format!("{what} `{s}` is not a whole number")))
        };
        self.rollouts = number(r, "ROLLOUTS")?;
        self.horizon = number(h, "HORIZON")?;
        self.validate()
            .map_err(|(key, message)| invalid(format!("{key} {message}")))?;
        Ok(self)
    }

    fn validate(&self) -> Result<(), (String, String)> {
        let mut c = Checks::default();
        for (key, v, max) in [
            ("rollouts", self.rollouts, MAX_ROLLOUTS),
            ("horizon", self.horizon, MAX_HORIZON),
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

/// At each step: every distinct candidate action, then the rollout policy,
/// on `rollouts` sampled futures of `horizon` steps; the best mean
/// discounted return wins.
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

    fn rollout_policy(&self, model: &Model, seed: u64) -> Box<dyn Policy + Send> {
        self.rollout
            .policy(model, seed)
            .expect("validated: the rollout policy is not the planner")
    }

    /// The discounted return of the candidate then the rollout policy, on a
    /// copy of `root` whose world draws come from `seed`.
    fn rollout_return(&self, root: &Env, first: Candidate, seed: u64) -> f64 {
        let mut env = root.clone();
        let mut policy = self.rollout_policy(env.model(), seed);
        let (mut ret, mut weight, mut action) = (0.0, 1.0, first.action);
        for t in 0..self.config.horizon {
            // A fresh stream per step: the world's draws at step t are the
            // same for every candidate even where their actions drew a
            // different number of times before (common random numbers that
            // stay common).
            env.reseed_world(seed ^ u64::from(t).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let step = env.step(action).expect("planning happens mid-episode");
            ret += weight * step.reward;
            if step.terminated || step.truncated {
                // A death forfeits the tail below; the episode's end has none.
                return ret;
            }
            weight *= self.config.discount;
            // The rollout policy sees every step (some keep state); a held
            // action gives way to it once it stops acting on anything.
            let next = policy.act(&step.observation);
            if t + 1 >= first.steps || is_noop(env.model(), env.state(), action) {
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
        ret + weight * (self.config.tail_reward_per_step * f64::from(left) - wb_change)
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
/// policy. Only its first step is taken; the planner plans again after it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Candidate {
    action: Action,
    steps: u32,
}

/// The moves worth scoring from `state`: the rollout policy's own choice
/// first (the reference the others must beat), then every other action once
/// in table order, with one representative for all the no-ops; then, with
/// `hold` above 1, each action that needs the dark and acts now, held `hold`
/// steps. The dark is the one need that lapses for hundreds of steps
/// whatever the robot does (the user comes when called): against a lighted
/// period a single step of sleep barely shows, a dark stretch slept through
/// does.
fn candidates(model: &Model, state: &State, own: Action, hold: u32) -> Vec<Candidate> {
    let once = |action| Candidate { action, steps: 1 };
    let mut out = vec![once(own)];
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
        out.push(once(a));
    }
    if hold > 1 {
        for a in Action::ALL {
            if model.needs(a) == Need::Dark && !is_noop(model, state, a) {
                out.push(Candidate {
                    action: a,
                    steps: hold,
                });
            }
        }
    }
    out
}

impl Agent for Planner {
    fn choose(&mut self, env: &Env) -> Action {
        let k = self.config.rollouts as usize;
        // Drawn before the parallel part and shared by every candidate
        // (common random numbers: the candidates are compared on the same
        // futures), so the choice does not depend on the thread count.
        let seeds: Vec<u64> = (0..k).map(|_| self.rng.random()).collect();
        let own = self
            .rollout_policy(env.model(), seeds[0])
            .act(&env.observation());
        let moves = candidates(env.model(), env.state(), own, self.config.hold);
        if moves.len() == 1 {
            return own;
        }
        let returns: Vec<f64> = (0..moves.len() * k)
            .into_par_iter()
            .map(|j| self.rollout_return(env, moves[j / k], seeds[j % k]))
            .collect();
        // Paired with the rollout policy's own move on the same futures; a
        // deviation must win by `min_advantage`, so that noise alone does
        // not make the planner worse than its rollout policy.
        let (reference, others) = returns.split_at(k);
        let mut best = (own, self.config.min_advantage);
        for (m, r) in moves[1..].iter().zip(others.chunks(k)) {
            let advantage = r.iter().zip(reference).map(|(a, b)| a - b).sum::<f64>() / k as f64;
            if advantage > best.1 {
                best = (m.action, advantage);
            }
        }
        best.0
    }

    fn label(&self) -> String {
        let c = &self.config;
        format!(
            "planner ({} rollouts x {} steps, discount {}, then {})",
            c.rollouts, c.horizon, c.discount, c.rollout_policy
        )
    }
}
