//! Fast learning tests with known answers: every algorithm on a small
//! corridor whose optimal policy and values are known exactly.

use mini_decision::learn::algo::Algo;
use mini_decision::learn::hyper::{Hyper, Loss, TargetUpdate, ValueHyper};
use mini_decision::learn::offpolicy::{Budget, train_value};
use mini_decision::learn::ppo::train_ppo;
use mini_decision::learn::sac::train_sac;
use mini_decision::learn::schedule::Linear;
use mini_decision::learn::task::{Task, TaskStep};
use std::sync::atomic::AtomicBool;

/// Positions 0..LEN on a line, start at 0. `right` moves on and pays 1 on
/// reaching the end (which terminates); `left` ends the episode at once
/// with 0.1. With gamma 0.9, Q*(s, right) = 0.9^(LEN-2-s) and
/// Q*(s, left) = 0.1: going right is optimal everywhere.
struct Corridor {
    pos: usize,
    steps: u32,
}

const LEN: usize = 4;

impl Corridor {
    fn obs(&self) -> Vec<f32> {
        (0..LEN)
            .map(|i| if i == self.pos { 1.0 } else { 0.0 })
            .collect()
    }
}

impl Task for Corridor {
    fn obs_dim(&self) -> usize {
        LEN
    }
    fn n_actions(&self) -> usize {
        2
    }
    fn normalisation(&self) -> (Vec<f32>, Vec<f32>) {
        (vec![0.0; LEN], vec![1.0; LEN])
    }
    fn reset(&mut self, _seed: Option<u64>) -> Vec<f32> {
        self.pos = 0;
        self.steps = 0;
        self.obs()
    }
    fn step(&mut self, action: usize) -> TaskStep {
        self.steps += 1;
        let (reward, terminated) = if action == 0 {
            (0.1, true)
        } else {
            self.pos += 1;
            if self.pos == LEN - 1 {
                (1.0, true)
            } else {
                (0.0, false)
            }
        };
        TaskStep {
            obs: self.obs(),
            reward,
            terminated,
            truncated: !terminated && self.steps >= 50,
            ended: false,
            metrics: None,
        }
    }
}

/// The preset, scaled down to the corridor.
fn small(algo: Algo) -> ValueHyper {
    let mut h = algo.preset().into_value().unwrap();
    h.gamma = 0.9;
    h.hidden = vec![32, 32];
    h.memory = 5000;
    h.batch_size = 32;
    h.learning_starts = 200;
    h.train_every = 1;
    h.learning_rate = 1e-3;
    if let TargetUpdate::CopyEvery(_) = h.target_update {
        h.target_update = TargetUpdate::CopyEvery(50);
    }
    if let Some(d) = &mut h.distributional {
        d.v_min = -2.0;
        d.v_max = 2.0;
    }
    h.epsilon = Linear {
        start: 1.0,
        end: 0.05,
        steps: 1000,
    };
    if let Some(p) = &mut h.prioritized {
        p.beta.steps = 3000;
    }
    h
}

fn learns_the_corridor(algo: Algo) {
    learns_the_corridor_with(algo, small(algo));
}

fn learns_the_corridor_with(algo: Algo, hp: ValueHyper) {
    let mut task = Corridor { pos: 0, steps: 0 };
    let stop = AtomicBool::new(false);
    let budget = Budget {
        episodes: None,
        env_steps: Some(4000),
    };
    let learner = train_value(&mut task, &hp, 1, budget, &stop, |_, _| {});
    for s in 0..LEN - 1 {
        let mut obs = vec![0.0; LEN];
        obs[s] = 1.0;
        let q = learner.q_values(&obs);
        let want_right = 0.9f32.powi((LEN - 2 - s) as i32);
        assert!(q[1] > q[0], "{algo}: position {s} prefers left: {q:?}");
        // With n-step returns the n-step target is exact here (no
        // exploration in the target), so every variant converges to Q*.
        assert!(
            (q[1] - want_right).abs() < 0.15,
            "{algo}: Q({s}, right) = {}, want {want_right}",
            q[1]
        );
        assert!(
            (q[0] - 0.1).abs() < 0.15,
            "{algo}: Q({s}, left) = {}, want 0.1",
            q[0]
        );
    }
}

#[test]
fn dqn_with_the_squared_error_learns_the_corridor() {
    let mut hp = small(Algo::Dqn);
    hp.loss = Loss::Mse;
    learns_the_corridor_with(Algo::Dqn, hp);
}

#[test]
fn dqn_learns_the_corridor() {
    learns_the_corridor(Algo::Dqn);
}

#[test]
fn ddqn_learns_the_corridor() {
    learns_the_corridor(Algo::Ddqn);
}

#[test]
fn dueldqn_learns_the_corridor() {
    learns_the_corridor(Algo::DuelDqn);
}

#[test]
fn duelddqn_learns_the_corridor() {
    learns_the_corridor(Algo::DuelDdqn);
}

#[test]
fn c51_learns_the_corridor() {
    learns_the_corridor(Algo::C51);
}

#[test]
fn rainbow_learns_the_corridor() {
    learns_the_corridor(Algo::Rainbow);
}

#[test]
fn same_seed_same_learning() {
    let run = || {
        let mut task = Corridor { pos: 0, steps: 0 };
        let stop = AtomicBool::new(false);
        let budget = Budget {
            episodes: None,
            env_steps: Some(600),
        };
        let learner = train_value(
            &mut task,
            &small(Algo::Rainbow),
            5,
            budget,
            &stop,
            |_, _| {},
        );
        learner.q_values(&[1.0, 0.0, 0.0, 0.0])
    };
    assert_eq!(run(), run());
}

#[test]
fn rainbow_with_an_averaged_policy_learns_the_corridor() {
    let mut hp = small(Algo::Rainbow);
    hp.policy_average = Some(0.05);
    learns_the_corridor_with(Algo::Rainbow, hp);
}

/// What the learner's greedy policy says at every position after `steps`.
fn corridor_values(hp: &ValueHyper, steps: u64) -> Vec<Vec<f32>> {
    let mut task = Corridor { pos: 0, steps: 0 };
    let stop = AtomicBool::new(false);
    let budget = Budget {
        episodes: None,
        env_steps: Some(steps),
    };
    let learner = train_value(&mut task, hp, 3, budget, &stop, |_, _| {});
    (0..LEN)
        .map(|s| {
            let mut obs = vec![0.0; LEN];
            obs[s] = 1.0;
            learner.q_values(&obs)
        })
        .collect()
}

#[test]
fn the_policy_average_is_the_online_net_at_factor_one_and_the_first_net_near_zero() {
    let plain = small(Algo::Dqn);
    let mut whole = plain.clone();
    whole.policy_average = Some(1.0);
    let mut frozen = plain.clone();
    frozen.policy_average = Some(1e-9);
    let trained = corridor_values(&plain, 1500);
    // Factor 1 replaces the average by the online net at every update.
    assert_eq!(corridor_values(&whole, 1500), trained);
    // A vanishing factor keeps the net the learner started from, which the
    // same seed gives before any update.
    let initial = corridor_values(&plain, 0);
    let averaged = corridor_values(&frozen, 1500);
    assert_ne!(initial, trained);
    for (a, i) in averaged.iter().flatten().zip(initial.iter().flatten()) {
        assert!((a - i).abs() < 1e-4, "averaged {a}, initial {i}");
    }
}

/// Softmax probability of `right` at each position, from a policy's logits.
fn p_right(logits: impl Fn(&[f32]) -> Vec<f32>) -> Vec<f32> {
    (0..LEN - 1)
        .map(|s| {
            let mut obs = vec![0.0; LEN];
            obs[s] = 1.0;
            let l = logits(&obs);
            1.0 / (1.0 + (l[0] - l[1]).exp())
        })
        .collect()
}

fn corridor_budget(steps: u64) -> Budget {
    Budget {
        episodes: None,
        env_steps: Some(steps),
    }
}

#[test]
fn ppo_learns_the_corridor() {
    let Hyper::Ppo(mut hp) = Algo::Ppo.preset() else {
        unreachable!()
    };
    hp.gamma = 0.9;
    hp.hidden = vec![32];
    hp.rollout_steps = 128;
    let mut task = Corridor { pos: 0, steps: 0 };
    let stop = AtomicBool::new(false);
    let learner = train_ppo(&mut task, &hp, 1, corridor_budget(6000), &stop, |_, _| {});
    let p = p_right(|o| learner.logits(o));
    assert!(p.iter().all(|&p| p > 0.9), "PPO: P(right) = {p:?}");
}

#[test]
fn sac_learns_the_corridor() {
    let Hyper::Sac(mut hp) = Algo::Sac.preset() else {
        unreachable!()
    };
    hp.gamma = 0.9;
    hp.hidden = vec![32, 32];
    hp.memory = 5000;
    hp.batch_size = 32;
    hp.learning_starts = 200;
    hp.critic_learning_rate = 1e-3;
    // A low entropy target: two actions, and one of them is right.
    hp.target_entropy_fraction = 0.2;
    let mut task = Corridor { pos: 0, steps: 0 };
    let stop = AtomicBool::new(false);
    let learner = train_sac(&mut task, &hp, 1, corridor_budget(4000), &stop, |_, _| {});
    let p = p_right(|o| learner.logits(o));
    assert!(
        p.iter().all(|&p| p > 0.8),
        "SAC: P(right) = {p:?}, alpha {}",
        learner.alpha()
    );
}

/// Two phases by turns, A and B (the observation says which). The action
/// of the phase pays 1, the other 0.8. Free to switch, the best is to
/// follow the phase; at a switching cost of 0.5 it is to keep one action.
struct Alternating {
    phase: usize,
    steps: u32,
}

impl Task for Alternating {
    fn obs_dim(&self) -> usize {
        2
    }
    fn n_actions(&self) -> usize {
        2
    }
    fn normalisation(&self) -> (Vec<f32>, Vec<f32>) {
        (vec![0.0; 2], vec![1.0; 2])
    }
    fn reset(&mut self, _seed: Option<u64>) -> Vec<f32> {
        (self.phase, self.steps) = (0, 0);
        vec![1.0, 0.0]
    }
    fn step(&mut self, action: usize) -> TaskStep {
        let reward = if action == self.phase { 1.0 } else { 0.8 };
        self.phase = 1 - self.phase;
        self.steps += 1;
        let mut obs = vec![0.0; 2];
        obs[self.phase] = 1.0;
        TaskStep {
            obs,
            reward,
            terminated: false,
            truncated: self.steps >= 20,
            ended: false,
            metrics: None,
        }
    }
}

/// The trained values in phase A, and the switches the greedy policy
/// makes over 10 steps keeping what runs unless another action is better
/// by the cost.
fn alternating_after_training(cost: Option<f64>) -> (Vec<f32>, usize) {
    let mut hp = small(Algo::Dqn);
    hp.gamma = 0.5;
    hp.switch_cost = cost;
    let mut task = Alternating { phase: 0, steps: 0 };
    let stop = AtomicBool::new(false);
    let learner = train_value(&mut task, &hp, 2, corridor_budget(4000), &stop, |_, _| {});
    let mut obs = task.reset(None);
    let values = learner.q_values(&obs);
    let mut running: Option<usize> = None;
    let mut switches = 0;
    for _ in 0..10 {
        let mut q = learner.q_values(&obs);
        if let Some(r) = running {
            q[r] += cost.unwrap_or(0.0) as f32;
        }
        let a = mini_decision::policy::greedy(&q);
        switches += usize::from(running.is_some_and(|r| r != a));
        running = Some(a);
        obs = task.step(a).obs;
    }
    (values, switches)
}

#[test]
fn a_switching_cost_is_learnt_as_a_reason_to_keep_what_runs() {
    let near =
        |got: &[f32], want: [f32; 2]| got.iter().zip(want).all(|(g, w)| (g - w).abs() < 0.05);
    // Free, Q*(A, .) = (2, 1.8): the policy follows the phase.
    let (free, switches) = alternating_after_training(None);
    assert!(near(&free, [2.0, 1.8]), "{free:?}");
    assert_eq!(switches, 9);
    // At cost 0.5 the values bootstrap from keeping what runs, which earns
    // 0.5 a step: x = 1 + 0.5 (y + 0.5), y = 0.8 + 0.5 (x + 0.5), so
    // (71/30, 67/30), not the free values plus a margin; and the running
    // action stays.
    let (costly, switches) = alternating_after_training(Some(0.5));
    assert!(near(&costly, [71.0 / 30.0, 67.0 / 30.0]), "{costly:?}");
    assert_eq!(switches, 0);
}
