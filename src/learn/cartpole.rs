//! CartPole-v1 as Gymnasium defines it (Barto, Sutton & Anderson 1983):
//! the standard task on which public libraries report their results, so our
//! algorithms can be checked against them.

use super::task::{Task, TaskStep};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const GRAVITY: f64 = 9.8;
const MASS_CART: f64 = 1.0;
const MASS_POLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASS_CART + MASS_POLE;
const HALF_LENGTH: f64 = 0.5;
const POLE_MASS_LENGTH: f64 = MASS_POLE * HALF_LENGTH;
const FORCE: f64 = 10.0;
const TAU: f64 = 0.02;
const THETA_LIMIT: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
const X_LIMIT: f64 = 2.4;
/// v1's episode cap.
pub const MAX_STEPS: u32 = 500;

#[derive(Clone, Debug)]
pub struct CartPole {
    state: [f64; 4],
    steps: u32,
    rng: ChaCha8Rng,
}

impl Default for CartPole {
    fn default() -> Self {
        CartPole {
            state: [0.0; 4],
            steps: 0,
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }
}

impl CartPole {
    fn obs(&self) -> Vec<f32> {
        self.state.iter().map(|&v| v as f32).collect()
    }
}

impl Task for CartPole {
    fn obs_dim(&self) -> usize {
        4
    }

    fn n_actions(&self) -> usize {
        2
    }

    fn normalisation(&self) -> (Vec<f32>, Vec<f32>) {
        (vec![0.0; 4], vec![1.0; 4])
    }

    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        self.state = std::array::from_fn(|_| self.rng.random_range(-0.05..0.05));
        self.steps = 0;
        self.obs()
    }

    /// Euler integration, as Gymnasium's default `kinematics_integrator`.
    fn step(&mut self, action: usize) -> TaskStep {
        let [x, x_dot, theta, theta_dot] = self.state;
        let force = if action == 1 { FORCE } else { -FORCE };
        let (sin, cos) = theta.sin_cos();
        let temp = (force + POLE_MASS_LENGTH * theta_dot * theta_dot * sin) / TOTAL_MASS;
        let theta_acc = (GRAVITY * sin - cos * temp)
            / (HALF_LENGTH * (4.0 / 3.0 - MASS_POLE * cos * cos / TOTAL_MASS));
        let x_acc = temp - POLE_MASS_LENGTH * theta_acc * cos / TOTAL_MASS;
        self.state = [
            x + TAU * x_dot,
            x_dot + TAU * x_acc,
            theta + TAU * theta_dot,
            theta_dot + TAU * theta_acc,
        ];
        self.steps += 1;
        let [x, _, theta, _] = self.state;
        let terminated =
            !(-X_LIMIT..=X_LIMIT).contains(&x) || !(-THETA_LIMIT..=THETA_LIMIT).contains(&theta);
        TaskStep {
            obs: self.obs(),
            reward: 1.0,
            terminated,
            truncated: !terminated && self.steps >= MAX_STEPS,
            metrics: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_step_matches_gymnasium_by_hand() {
        // From the upright rest state, pushing right: theta_acc =
        // -(10/1.1) / (0.5 * (4/3 - 0.1/1.1)), x_acc = 10/1.1 - 0.05 * theta_acc / 1.1.
        let mut c = CartPole {
            state: [0.0; 4],
            ..CartPole::default()
        };
        let s = c.step(1);
        let temp = 10.0 / 1.1;
        let theta_acc = -temp / (0.5 * (4.0 / 3.0 - 0.1 / 1.1));
        let x_acc = temp - 0.05 * theta_acc / 1.1;
        assert_eq!(c.state, [0.0, 0.02 * x_acc, 0.0, 0.02 * theta_acc]);
        assert_eq!((s.reward, s.terminated, s.truncated), (1.0, false, false));
    }

    #[test]
    fn falls_when_pushed_one_way_and_truncates_at_500() {
        let mut c = CartPole::default();
        c.reset(Some(0));
        let mut n = 0;
        while !c.step(1).terminated {
            n += 1;
            assert!(n < 100);
        }
        assert!(n > 5, "the pole takes a few steps to fall ({n})");
        c.reset(Some(0));
        c.state = [0.0; 4];
        c.steps = MAX_STEPS - 1;
        assert!(c.step(0).truncated);
    }

    #[test]
    fn resets_within_005() {
        let mut c = CartPole::default();
        for s in 0..20 {
            assert!(c.reset(Some(s)).iter().all(|v| v.abs() < 0.05));
        }
    }
}
