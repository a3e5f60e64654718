//! Slow validation against public results on CartPole-v1 (targets and
//! settings in ../shared/notes/rl-reference.md). Ignored by default:
//! `cargo test --test cartpole -- --ignored --nocapture`.

use mini_decision::learn::algo::Algo;
use mini_decision::learn::cartpole::CartPole;
use mini_decision::learn::hyper::{Distributional, Loss, Prioritized, ValueHyper};
use mini_decision::learn::offpolicy::{Budget, train_value};
use mini_decision::learn::schedule::Linear;
use mini_decision::learn::task::Task;
use mini_decision::policy::greedy;
use std::sync::atomic::AtomicBool;

/// CleanRL's DQN settings: Adam 2.5e-4, buffer 10k, batch 128, hard target
/// copy every 500 steps (50 updates at one per 10 steps), epsilon 1 -> 0.05
/// over 250k steps, learning from 10k, gamma 0.99, MLP 120-84, squared TD
/// error (with Huber, these settings diverge: docs/decisions/0006-td-loss.md).
fn cleanrl(algo: Algo) -> ValueHyper {
    let mut h = algo.preset().into_value().unwrap();
    h.loss = Loss::Mse;
    h.learning_rate = 2.5e-4;
    h.adam_eps = 1e-8;
    h.gamma = 0.99;
    h.hidden = vec![120, 84];
    h.memory = 10_000;
    h.batch_size = 128;
    h.target_update = 50.0;
    h.n_step = 1;
    h.noisy = None;
    h.prioritized = None;
    h.epsilon = Linear {
        start: 1.0,
        end: 0.05,
        steps: 250_000,
    };
    h.learning_starts = 10_000;
    h.train_every = 10;
    h
}

/// Trains, then returns (mean of the last 20 training returns, mean greedy
/// return over 20 evaluation episodes).
fn train(hp: &ValueHyper, steps: u64, seed: u64) -> (f64, f64) {
    let mut task = CartPole::default();
    let stop = AtomicBool::new(false);
    let mut returns = Vec::new();
    let budget = Budget {
        episodes: None,
        env_steps: Some(steps),
    };
    let learner = train_value(&mut task, hp, seed, budget, &stop, |r| {
        returns.push(r.reward)
    });
    let tail = &returns[returns.len().saturating_sub(20)..];
    let train_mean = tail.iter().sum::<f64>() / tail.len() as f64;
    let mut eval = CartPole::default();
    let mut total = 0.0;
    for ep in 0..20 {
        let mut obs = eval.reset(Some(10_000 + ep));
        loop {
            let s = eval.step(greedy(&learner.q_values(&obs)));
            total += s.reward;
            obs = s.obs;
            if s.terminated || s.truncated {
                break;
            }
        }
    }
    (train_mean, total / 20.0)
}

fn check(name: &str, (train, eval): (f64, f64), target: f64) {
    println!(
        "{name}: last-20 training mean {train:.1}, greedy evaluation mean {eval:.1} (target {target})"
    );
    assert!(
        train.max(eval) >= target,
        "{name} reached {train:.1} / {eval:.1}, below {target}"
    );
}

#[test]
#[ignore = "slow: trains for 500k steps"]
fn dqn_reaches_cleanrl_on_cartpole() {
    check("dqn", train(&cleanrl(Algo::Dqn), 500_000, 1), 450.0);
}

#[test]
#[ignore = "slow: trains for 500k steps"]
fn ddqn_reaches_cleanrl_on_cartpole() {
    check("ddqn", train(&cleanrl(Algo::Ddqn), 500_000, 1), 450.0);
}

#[test]
#[ignore = "slow: trains for 500k steps"]
fn dueldqn_reaches_cleanrl_on_cartpole() {
    check("dueldqn", train(&cleanrl(Algo::DuelDqn), 500_000, 1), 450.0);
}

#[test]
#[ignore = "slow: trains for 500k steps"]
fn duelddqn_reaches_cleanrl_on_cartpole() {
    check(
        "duelddqn",
        train(&cleanrl(Algo::DuelDdqn), 500_000, 1),
        450.0,
    );
}

#[test]
#[ignore = "slow: trains for 500k steps"]
fn c51_reaches_cleanrl_on_cartpole() {
    // CleanRL's C51: 101 atoms on [-100, 100], otherwise the DQN settings.
    let mut h = cleanrl(Algo::C51);
    h.distributional = Some(Distributional {
        atoms: 101,
        v_min: -100.0,
        v_max: 100.0,
    });
    check("c51", train(&h, 500_000, 1), 450.0);
}

#[test]
#[ignore = "slow: trains for 80k steps"]
fn rainbow_reaches_tianshou_on_cartpole() {
    // Tianshou's test_rainbow: 51 atoms on [-10, 10], noisy sigma 0.1,
    // 3-step returns, lr 1e-3, 4 x 128, PER alpha 0.6 and beta 0.4 -> 1,
    // epsilon 0.1 for training; the target is a test mean of 195.
    let mut h = Algo::Rainbow.preset().into_value().unwrap();
    h.learning_rate = 1e-3;
    h.hidden = vec![128; 4];
    h.distributional = Some(Distributional {
        atoms: 51,
        v_min: -10.0,
        v_max: 10.0,
    });
    h.noisy = Some(0.1);
    h.n_step = 3;
    h.memory = 20_000;
    h.batch_size = 64;
    h.target_update = 80.0;
    h.prioritized = Some(Prioritized {
        alpha: 0.6,
        beta: Linear {
            start: 0.4,
            end: 1.0,
            steps: 80_000,
        },
        eps: 1e-6,
    });
    h.epsilon = Linear {
        start: 0.1,
        end: 0.05,
        steps: 40_000,
    };
    h.learning_starts = 1_000;
    h.train_every = 1;
    check("rainbow", train(&h, 80_000, 1), 195.0);
}
