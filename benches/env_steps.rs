//! Environment steps per second on one core, scalar and vectorised.
//!
//! `cargo bench --bench env_steps` prints the figures; the actions are a
//! fixed pseudo-random sequence, so episodes end (and reset) as a random
//! policy's do, about every 600 steps.

use mini_decision::env::{Env, EnvOptions, VecEnv, VecStep};
use mini_decision::model::{Action, Model};
use mini_decision::world::SimConfig;
use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

const REPEATS: usize = 5;
const ACTIONS: usize = 4096;
const MASK: usize = ACTIONS - 1;
const TARGET: Duration = Duration::from_millis(800);

fn actions() -> Vec<Action> {
    // A fixed LCG sequence: the benchmark needs no RNG crate of its own.
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    (0..ACTIONS)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            Action::ALL[((x >> 33) % Action::COUNT as u64) as usize]
        })
        .collect()
}

/// Median steps per second of `run(steps)` over several timed repeats.
fn measure(mut run: impl FnMut(usize) -> usize) -> f64 {
    run(100_000); // warm-up
    let mut rates: Vec<f64> = (0..REPEATS)
        .map(|_| {
            let (mut steps, start) = (0, Instant::now());
            while start.elapsed() < TARGET {
                steps += run(1_000_000);
            }
            steps as f64 / start.elapsed().as_secs_f64()
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    rates[REPEATS / 2]
}

fn main() {
    let model = Arc::new(Model::default());
    let sim = SimConfig::default();
    let options = EnvOptions::default();
    let acts = actions();

    let mut env = Env::new(model.clone(), sim.clone(), options);
    env.reset(Some(0));
    let mut k = 0;
    let scalar = measure(|n| {
        for _ in 0..n {
            let step = env.step(acts[k & MASK]).unwrap();
            k += 1;
            if step.terminated || step.truncated {
                env.reset(None);
            }
            black_box(&step);
        }
        n
    });

    println!("environment steps per second, one core (median of {REPEATS})");
    println!("  scalar Env::step              {:>8.2} M/s", scalar / 1e6);
    for width in [16, 256] {
        let mut venv = VecEnv::new(width, model.clone(), sim.clone(), options);
        let mut out = VecStep::default();
        venv.reset(Some(0), &mut out);
        let mut batch = vec![Action::Wait; width];
        let mut k = 0;
        let vector = measure(|n| {
            let calls = n.div_ceil(width);
            for _ in 0..calls {
                for a in batch.iter_mut() {
                    *a = acts[k & MASK];
                    k += 1;
                }
                venv.step(&batch, &mut out).unwrap();
                black_box(&out);
            }
            calls * width
        });
        println!(
            "  VecEnv::step, {width:>3} copies     {:>8.2} M/s  ({:.2}x scalar)",
            vector / 1e6,
            vector / scalar
        );
    }
}
