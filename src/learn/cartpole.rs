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
            ended: false,
            metrics: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gymnasium's own CartPole-v1 transitions (tests/data/cartpole-gymnasium.json, written
    /// by tests/interop/cartpole_oracle.py with gymnasium 1.4.0): from each recorded
    /// float64 state, our step under the recorded action gives Gymnasium's next state
    /// (float64, to 1e-10: the same arithmetic, up to the last bits of sin and cos), its
    /// float32 observation (to one float32 rounding), its reward and its termination,
    /// and truncation at the 500th step of the balanced episode. Gymnasium's TimeLimit
    /// would also flag truncation on a step that terminates at the limit; we report
    /// termination alone there (no episode here ends that way).
    #[test]
    fn steps_as_gymnasium_does() {
        #[derive(serde::Deserialize)]
        struct Episode {
            name: String,
            actions: Vec<usize>,
            states: Vec<[f64; 4]>,
            observations: Vec<[f64; 4]>,
            rewards: Vec<f64>,
            terminated: Vec<bool>,
            truncated: Vec<bool>,
        }
        #[derive(serde::Deserialize)]
        struct Oracle {
            gymnasium: String,
            episodes: Vec<Episode>,
        }
        let oracle: Oracle =
            serde_json::from_str(include_str!("../../tests/data/cartpole-gymnasium.json")).unwrap();
        assert_eq!(oracle.gymnasium, "1.4.0");
        assert_eq!(oracle.episodes.len(), 6);
        let (mut terminations, mut truncations) = (0, 0);
        for e in &oracle.episodes {
            let n = e.actions.len();
            assert!(n > 0 && e.states.len() == n + 1, "{}", e.name);
            let mut c = CartPole::default();
            c.reset(Some(0));
            for i in 0..n {
                // Gymnasium's state, not ours: an error of one step is not
                // carried (and amplified by the falling pole) into the next.
                c.state = e.states[i];
                let s = c.step(e.actions[i]);
                let at = format!("{}, step {}", e.name, i + 1);
                for k in 0..4 {
                    let (ours, theirs) = (c.state[k], e.states[i + 1][k]);
                    assert!(
                        (ours - theirs).abs() <= 1e-10,
                        "{at}: state[{k}] {ours} vs Gymnasium's {theirs}"
                    );
                    let (ours, theirs) = (s.obs[k], e.observations[i][k] as f32);
                    assert!(
                        (ours - theirs).abs() <= f32::EPSILON * theirs.abs().max(1.0),
                        "{at}: observation[{k}] {ours} vs Gymnasium's {theirs}"
                    );
                }
                assert_eq!(s.reward, e.rewards[i], "{at}: reward");
                assert_eq!(s.terminated, e.terminated[i], "{at}: terminated");
                assert_eq!(
                    s.truncated,
                    e.truncated[i] && !e.terminated[i],
                    "{at}: truncated"
                );
            }
            terminations += usize::from(e.terminated[n - 1]);
            truncations += usize::from(e.truncated[n - 1]);
        }
        // Both ways an episode ends are exercised, truncation at v1's cap.
        assert_eq!((terminations, truncations), (5, 1));
        let balanced = oracle
            .episodes
            .iter()
            .find(|e| e.truncated[e.actions.len() - 1]);
        assert_eq!(balanced.unwrap().actions.len(), MAX_STEPS as usize);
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
