//! Slow validation against public results on CartPole-v1, each algorithm
//! judged on its reference's own metric over several seeds: CleanRL's benchmark
//! (docs.cleanrl.dev, the pages on dqn.py, c51.py and ppo.py: the mean
//! training-episode return, exploration on) and Tianshou's test suite
//! (test/discrete/test_rainbow.py and test_discrete_sac.py: the mean return
//! of 100 test episodes). What each test checks, why, and the results
//! measured: docs/cartpole.md. Ignored by default:
//! `cargo test --release --test it cartpole:: -- --ignored --nocapture`.

use mini_decision::learn::algo::Algo;
use mini_decision::learn::cartpole::CartPole;
use mini_decision::learn::hyper::{
    Distributional, Hyper, Loss, Prioritized, TargetUpdate, ValueHyper,
};
use mini_decision::learn::offpolicy::{Budget, train_value};
use mini_decision::learn::ppo::train_ppo;
use mini_decision::learn::sac::train_sac;
use mini_decision::learn::schedule::Linear;
use mini_decision::learn::task::Task;
use mini_decision::policy::greedy;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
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
    h.target_update = TargetUpdate::CopyEvery(50);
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

/// The seeds each algorithm is trained with; the pass criterion is the mean
/// of their metric (docs/cartpole.md says why the mean). Five where a seed
/// trains in a minute or two; two for C51 and Rainbow, at 4 and 9 minutes
/// a seed.
const SEEDS: &[u64] = &[1, 2, 3, 4, 5];
const FEW_SEEDS: &[u64] = &[1, 2];

/// Training episodes averaged for CleanRL's metric.
const TAIL: usize = 100;

/// Episodes of Tianshou's test (`--test-num 100`).
const TEST_EPISODES: u64 = 100;

/// Mean of the last [`TAIL`] training returns.
fn tail_mean(returns: &[f64]) -> f64 {
    assert!(
        returns.len() >= TAIL,
        "only {} training episodes",
        returns.len()
    );
    let tail = &returns[returns.len() - TAIL..];
    tail.iter().sum::<f64>() / tail.len() as f64
}

/// The learning curve in ten numbers: the mean return of the training
/// episodes that ended in each tenth of the `budget` steps (NaN for a tenth
/// in which none ended), to tell a run that never learned from one that
/// learned and then fell.
fn tenths(episodes: &[(u64, f64)], budget: u64) -> Vec<f64> {
    (0..10)
        .map(|k| {
            let part: Vec<f64> = episodes
                .iter()
                .filter(|(end, _)| (end * 10).div_ceil(budget) == k + 1)
                .map(|&(_, r)| r)
                .collect();
            part.iter().sum::<f64>() / part.len() as f64
        })
        .collect()
}

/// Mean return over `episodes` evaluation episodes of the epsilon-greedy
/// action of `values` (Q-values or logits); epsilon 0 is greedy.
fn evaluate(values: impl Fn(&[f32]) -> Vec<f32>, episodes: u64, epsilon: f64) -> f64 {
    let mut eval = CartPole::default();
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let mut total = 0.0;
    for ep in 0..episodes {
        let mut obs = eval.reset(Some(10_000 + ep));
        loop {
            let action = if rng.random_bool(epsilon) {
                rng.random_range(0..eval.n_actions())
            } else {
                greedy(&values(&obs))
            };
            let s = eval.step(action);
            total += s.reward;
            obs = s.obs;
            if s.terminated || s.truncated {
                break;
            }
        }
    }
    total / episodes as f64
}

/// Where a target comes from, and so which metric it is judged on.
#[derive(Clone, Copy)]
enum Reference {
    /// CleanRL's benchmark: the mean return of the training episodes
    /// (exploration on) at the end of training; here the last [`TAIL`].
    CleanRl,
    /// Tianshou's test: the mean return of [`TEST_EPISODES`] episodes of the
    /// test policy (epsilon-greedy with `epsilon`, greedy at 0), here once,
    /// at the end of the budget.
    Tianshou { epsilon: f64 },
}

/// One seed's run: its training episodes (the environment step at which
/// each ended, and its return), and its trained policy's values.
struct Run<F> {
    seed: u64,
    budget: u64,
    episodes: Vec<(u64, f64)>,
    values: F,
}

/// Judges the runs on the reference's metric: the mean over the seeds must
/// reach `target`. A 20-episode greedy evaluation is printed as well, as
/// information only.
fn check<F: Fn(&[f32]) -> Vec<f32>>(
    name: &str,
    reference: Reference,
    runs: &[Run<F>],
    target: f64,
) {
    let mut scores = Vec::new();
    for r in runs {
        let returns: Vec<f64> = r.episodes.iter().map(|&(_, ret)| ret).collect();
        let training = tail_mean(&returns);
        let greedy = evaluate(&r.values, 20, 0.0);
        let score = match reference {
            Reference::CleanRl => training,
            Reference::Tianshou { epsilon } => {
                let test = evaluate(&r.values, TEST_EPISODES, epsilon);
                println!(
                    "{name} seed {}: {TEST_EPISODES}-episode test mean {test:.1} (epsilon {epsilon})",
                    r.seed
                );
                test
            }
        };
        println!(
            "{name} seed {}: {} training episodes, last-{TAIL} training mean {training:.1}; \
             greedy evaluation mean over 20 episodes {greedy:.1} (information)",
            r.seed,
            returns.len()
        );
        println!(
            "{name} seed {}: training means by tenth of the budget {:.0?}",
            r.seed,
            tenths(&r.episodes, r.budget)
        );
        scores.push(score);
    }
    let metric = match reference {
        Reference::CleanRl => format!("last-{TAIL} training mean (CleanRL)"),
        Reference::Tianshou { .. } => format!("{TEST_EPISODES}-episode test mean (Tianshou)"),
    };
    let mean = scores.iter().sum::<f64>() / scores.len() as f64;
    let seeds: Vec<u64> = runs.iter().map(|r| r.seed).collect();
    println!(
        "{name}: {metric} over seeds {seeds:?}: {scores:.1?}, mean {mean:.1}, target {target}"
    );
    assert!(
        mean >= target,
        "{name}: {metric} {mean:.1} over seeds {seeds:?} ({scores:.1?}), below {target}"
    );
}

fn steps(n: u64) -> Budget {
    Budget {
        episodes: None,
        env_steps: Some(n),
    }
}

/// Trains a value learner for `budget` steps on each of `seeds`.
fn train(hp: &ValueHyper, budget: u64, seeds: &[u64]) -> Vec<Run<impl Fn(&[f32]) -> Vec<f32>>> {
    seeds
        .iter()
        .map(|&seed| {
            let mut episodes = Vec::new();
            let stop = AtomicBool::new(false);
            let learner = train_value(
                &mut CartPole::default(),
                hp,
                seed,
                steps(budget),
                &stop,
                |r, _| episodes.push((r.env_steps, r.reward)),
            );
            Run {
                seed,
                budget,
                episodes,
                values: move |o: &[f32]| learner.q_values(o),
            }
        })
        .collect()
}

#[test]
#[ignore = "slow: trains for 500k steps, on 5 seeds"]
fn dqn_reaches_cleanrl_on_cartpole() {
    check(
        "dqn",
        Reference::CleanRl,
        &train(&cleanrl(Algo::Dqn), 500_000, SEEDS),
        450.0,
    );
}

#[test]
#[ignore = "slow: trains for 500k steps, on 5 seeds"]
fn ddqn_reaches_cleanrl_on_cartpole() {
    check(
        "ddqn",
        Reference::CleanRl,
        &train(&cleanrl(Algo::Ddqn), 500_000, SEEDS),
        450.0,
    );
}

#[test]
#[ignore = "slow: trains for 500k steps, on 5 seeds"]
fn dueldqn_reaches_cleanrl_on_cartpole() {
    check(
        "dueldqn",
        Reference::CleanRl,
        &train(&cleanrl(Algo::DuelDqn), 500_000, SEEDS),
        450.0,
    );
}

#[test]
#[ignore = "slow: trains for 500k steps, on 5 seeds"]
fn duelddqn_reaches_cleanrl_on_cartpole() {
    check(
        "duelddqn",
        Reference::CleanRl,
        &train(&cleanrl(Algo::DuelDdqn), 500_000, SEEDS),
        450.0,
    );
}

#[test]
#[ignore = "slow: trains for 500k steps, on 2 seeds"]
fn c51_reaches_cleanrl_on_cartpole() {
    // CleanRL's C51: 101 atoms on [-100, 100], otherwise the DQN settings.
    let mut h = cleanrl(Algo::C51);
    h.distributional = Some(Distributional {
        atoms: 101,
        v_min: -100.0,
        v_max: 100.0,
    });
    check(
        "c51",
        Reference::CleanRl,
        &train(&h, 500_000, FEW_SEEDS),
        450.0,
    );
}

#[test]
#[ignore = "slow: trains for 80k steps, on 2 seeds"]
fn rainbow_reaches_tianshou_on_cartpole() {
    // Tianshou's test_rainbow: 51 atoms on [-10, 10], noisy sigma 0.1,
    // 3-step returns, lr 1e-3, 4 x 128, PER alpha 0.6 and beta 0.4 -> 1,
    // epsilon 0.1 for training; the target is a mean of 195 over 100 test
    // episodes at epsilon 0.05 (`--eps-test`), noise off.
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
    h.target_update = TargetUpdate::CopyEvery(80);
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
    check(
        "rainbow",
        Reference::Tianshou { epsilon: 0.05 },
        &train(&h, 80_000, FEW_SEEDS),
        195.0,
    );
}

#[test]
#[ignore = "slow: trains for 500k steps, on 5 seeds"]
fn ppo_reaches_cleanrl_on_cartpole() {
    // CleanRL's ppo.py: 4 envs x 128 steps (one env x 512 here), 4 epochs of
    // 4 minibatches, lr 2.5e-4, gamma 0.99, lambda 0.95, clip 0.2, entropy
    // 0.01, gradient norm 0.5, 64 x 64; target 475 (ref 490.0 +- 6.1).
    let Hyper::Ppo(mut h) = Algo::Ppo.preset() else {
        unreachable!()
    };
    h.learning_rate = 2.5e-4;
    h.critic_learning_rate = 2.5e-4;
    h.hidden = vec![64, 64];
    h.rollout_steps = 512;
    h.minibatch_size = 128;
    let runs: Vec<_> = SEEDS
        .iter()
        .map(|&seed| {
            let mut episodes = Vec::new();
            let stop = AtomicBool::new(false);
            let l = train_ppo(
                &mut CartPole::default(),
                &h,
                seed,
                steps(500_000),
                &stop,
                |r, _| episodes.push((r.env_steps, r.reward)),
            );
            Run {
                seed,
                budget: 500_000,
                episodes,
                values: move |o: &[f32]| l.logits(o),
            }
        })
        .collect();
    check("ppo", Reference::CleanRl, &runs, 475.0);
}

#[test]
#[ignore = "slow: trains for 50k steps, on 5 seeds"]
fn sac_reaches_tianshou_on_cartpole() {
    // Tianshou's test_discrete_sac: actor lr 1e-4, critic lr 1e-3, alpha lr
    // 3e-4, gamma 0.95, tau 0.005, 64 x 64, buffer 20k, batch 64; the
    // target is a mean of 170 over 100 test episodes after 50k steps, the
    // actor's most probable action (Tianshou's `deterministic_eval`).
    let Hyper::Sac(mut h) = Algo::Sac.preset() else {
        unreachable!()
    };
    h.learning_rate = 1e-4;
    h.critic_learning_rate = 1e-3;
    h.alpha_learning_rate = 3e-4;
    h.gamma = 0.95;
    h.hidden = vec![64, 64];
    h.memory = 20_000;
    h.batch_size = 64;
    h.target_entropy_fraction = 0.7;
    let runs: Vec<_> = SEEDS
        .iter()
        .map(|&seed| {
            let mut episodes = Vec::new();
            let stop = AtomicBool::new(false);
            let l = train_sac(
                &mut CartPole::default(),
                &h,
                seed,
                steps(50_000),
                &stop,
                |r, _| episodes.push((r.env_steps, r.reward)),
            );
            Run {
                seed,
                budget: 50_000,
                episodes,
                values: move |o: &[f32]| l.logits(o),
            }
        })
        .collect();
    check("sac", Reference::Tianshou { epsilon: 0.0 }, &runs, 170.0);
}
