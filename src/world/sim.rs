//! The simulated world (`config/sim.yaml`): a user who comes and goes, light
//! and dark periods, agenda events, and the chances that actions succeed.

use super::World;
use crate::config::{Checks, ConfigError, parse_validated, read_file};
use crate::model::{Action, AgendaEvent, AgendaKind, Model, Perception, Priority, State};
use rand::distr::Bernoulli;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::Path;

pub const DEFAULT_SIM_YAML: &str = include_str!("../../config/sim.yaml");

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UserConfig {
    pub arrive_chance: f64,
    pub leave_chance: f64,
    pub initial_present_chance: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightConfig {
    pub lighted_steps: [u32; 2],
    pub dark_steps: [u32; 2],
    pub initial_lighted_chance: f64,
    pub first_period_max_steps: u32,
    pub lighted_intensity: [f64; 2],
    pub dark_intensity: [f64; 2],
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorityWeights {
    pub low: f64,
    pub moderate: f64,
    pub high: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgendaConfig {
    pub arrive_chance: f64,
    pub activity_chance: f64,
    pub priority_weights: PriorityWeights,
}

/// The whole of `config/sim.yaml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    pub user: UserConfig,
    pub light: LightConfig,
    pub agenda: AgendaConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self::from_yaml(
            DEFAULT_SIM_YAML,
            "embedded config/sim.yaml",
            &Model::default(),
        )
        .expect("the embedded simulation configuration is valid")
    }
}

impl SimConfig {
    /// Parses and validates against `model` (light intensities must fall on
    /// the right side of its dark threshold).
    pub fn from_yaml(text: &str, origin: &str, model: &Model) -> Result<Self, ConfigError> {
        parse_validated(text, origin, |c: &SimConfig| c.validate(model))
    }

    pub fn from_file(path: &Path, model: &Model) -> Result<Self, ConfigError> {
        Self::from_yaml(&read_file(path)?, &path.display().to_string(), model)
    }

    /// SHA-256 (hex) of the parsed values as compact JSON, as
    /// `ModelConfig::sha256`: layout and comments do not change it.
    pub fn sha256(&self) -> String {
        let canonical = serde_json::to_vec(self).expect("sim config serialises");
        Sha256::digest(&canonical)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }

    fn validate(&self, model: &Model) -> Result<(), (String, String)> {
        let mut c = Checks::default();
        c.range("user.arrive_chance", self.user.arrive_chance, 0.0, 1.0);
        c.range("user.leave_chance", self.user.leave_chance, 0.0, 1.0);
        let u = &self.user;
        c.range(
            "user.initial_present_chance",
            u.initial_present_chance,
            0.0,
            1.0,
        );
        let l = &self.light;
        for (key, [lo, hi]) in [
            ("light.lighted_steps", l.lighted_steps),
            ("light.dark_steps", l.dark_steps),
        ] {
            if lo == 0 || lo > hi {
                c.fail(
                    key,
                    format!("must be [min, max] with 1 <= min <= max, got [{lo}, {hi}]"),
                );
            }
        }
        c.range(
            "light.initial_lighted_chance",
            l.initial_lighted_chance,
            0.0,
            1.0,
        );
        if l.first_period_max_steps == 0 {
            c.fail("light.first_period_max_steps", "must be at least 1".into());
        }
        let dark = model.config().stimuli.dark_below;
        let ranges = [
            ("light.lighted_intensity", l.lighted_intensity, dark, 100.0),
            ("light.dark_intensity", l.dark_intensity, 0.0, dark),
        ];
        for (key, [lo, hi], min, max) in ranges {
            let ok = lo.is_finite() && hi.is_finite() && min <= lo && lo <= hi && hi <= max;
            // Dark intensities must stay strictly below the threshold.
            let ok = ok && (key != "light.dark_intensity" || hi < dark);
            if !ok {
                c.fail(key, format!("must be [lo, hi] within the {} side of stimuli.dark_below = {dark} (0..100), got [{lo}, {hi}]", key.trim_start_matches("light.").trim_end_matches("_intensity")));
            }
        }
        let a = &self.agenda;
        c.range("agenda.arrive_chance", a.arrive_chance, 0.0, 1.0);
        c.range("agenda.activity_chance", a.activity_chance, 0.0, 1.0);
        let w = &a.priority_weights;
        c.range("agenda.priority_weights.low", w.low, 0.0, 1e6);
        c.range("agenda.priority_weights.moderate", w.moderate, 0.0, 1e6);
        c.range("agenda.priority_weights.high", w.high, 0.0, 1e6);
        if w.low + w.moderate + w.high <= 0.0 {
            c.fail(
                "agenda.priority_weights",
                "at least one weight must be positive".into(),
            );
        }
        c.first_failure.map_or(Ok(()), Err)
    }
}

/// How an episode starts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Init {
    /// Each deficit uniform in [0, 40] (docs/spec.md: random but not near death);
    /// light and user as the world draws them; no pending event.
    #[default]
    Random,
    /// Every process at its ideal value, stimuli and agenda empty (dark,
    /// no user), the world starting a dark period.
    Ideal,
    /// As `Random`, with each deficit uniform in [0, `max_deficit`]: the
    /// exploring starts of training (`initial_deficit_max` in a value
    /// learner's hyperparameters). Evaluation keeps the spec's `Random`.
    Spread { max_deficit: u8 },
}

/// Largest initial deficit under [`Init::Random`].
pub const MAX_INITIAL_DEFICIT: f64 = 40.0;

/// The per-step chances, prepared once (the hot path only compares).
#[derive(Clone, Debug)]
struct Chances {
    user_arrive: Bernoulli,
    user_leave: Bernoulli,
    agenda_arrive: Bernoulli,
    activity: Bernoulli,
}

/// The simulated world's own state and its seeded random stream.
#[derive(Clone, Debug)]
pub struct SimWorld {
    cfg: SimConfig,
    chances: Chances,
    rng: ChaCha8Rng,
    user_here: bool,
    lighted: bool,
    light: f64,
    period_left: u32,
}

impl SimWorld {
    pub fn new(cfg: SimConfig, seed: u64) -> Self {
        let chance = |p: f64| Bernoulli::new(p).expect("validated: a probability");
        SimWorld {
            chances: Chances {
                user_arrive: chance(cfg.user.arrive_chance),
                user_leave: chance(cfg.user.leave_chance),
                agenda_arrive: chance(cfg.agenda.arrive_chance),
                activity: chance(cfg.agenda.activity_chance),
            },
            cfg,
            rng: ChaCha8Rng::seed_from_u64(seed),
            user_here: false,
            lighted: false,
            light: 0.0,
            period_left: 1,
        }
    }

    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Restarts the random stream from `seed`, keeping the world's state (the
    /// user in the room, the light and what is left of its period): a copy
    /// reseeded so samples one possible future of the same present.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// Starts a new episode and returns its initial state. With a seed, the
    /// random stream restarts from it; without, it continues.
    pub fn reset(&mut self, model: &Model, init: Init, seed: Option<u64>) -> State {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        let max = match init {
            Init::Ideal => {
                self.user_here = false;
                self.start_period(false, true);
                self.light = 0.0;
                return model.ideal_state();
            }
            Init::Random => MAX_INITIAL_DEFICIT,
            Init::Spread { max_deficit } => f64::from(max_deficit),
        };
        // The same draws in the same order whatever the range, so that the
        // world's stream does not depend on it.
        let deficits = std::array::from_fn(|_| self.rng.random_range(0.0..=max));
        self.user_here = self.rng.random_bool(self.cfg.user.initial_present_chance);
        let lighted = self.rng.random_bool(self.cfg.light.initial_lighted_chance);
        self.start_period(lighted, true);
        model.state_with_deficits(deficits, self.light, 0.0)
    }

    fn start_period(&mut self, lighted: bool, first: bool) {
        let l = &self.cfg.light;
        let ([lo, hi], [ilo, ihi]) = if lighted {
            (l.lighted_steps, l.lighted_intensity)
        } else {
            (l.dark_steps, l.dark_intensity)
        };
        self.lighted = lighted;
        self.period_left = if first {
            self.rng.random_range(1..=hi.min(l.first_period_max_steps))
        } else {
            self.rng.random_range(lo..=hi)
        };
        self.light = self.rng.random_range(ilo..=ihi);
    }

    fn draw_event(&mut self) -> AgendaEvent {
        let a = &self.cfg.agenda;
        let kind = if self.rng.sample(self.chances.activity) {
            AgendaKind::Activity
        } else {
            AgendaKind::Reminder
        };
        let w = &a.priority_weights;
        let x = self.rng.random_range(0.0..w.low + w.moderate + w.high);
        let priority = if x < w.low {
            Priority::Low
        } else if x < w.low + w.moderate {
            Priority::Moderate
        } else {
            Priority::High
        };
        AgendaEvent { kind, priority }
    }
}

impl World for SimWorld {
    #[inline]
    fn perceive(&mut self, model: &Model, state: &State, action: Action) -> Perception {
        // Draws happen only where they can matter, in a fixed order, so that a
        // seed and an action sequence fix the whole trajectory.
        let mut action_succeeded = true;
        let p = model.success_chance(action);
        if action == Action::CallUser {
            // The call "succeeds" when it brings a user who was not here.
            if !self.user_here {
                action_succeeded = self.rng.random_bool(p);
                self.user_here = action_succeeded;
            }
        } else if p < 1.0 && model.needs_hold(action, state) {
            action_succeeded = self.rng.random_bool(p);
        }
        if !action_succeeded || action != Action::CallUser {
            self.user_here = if self.user_here {
                !self.rng.sample(self.chances.user_leave)
            } else {
                self.rng.sample(self.chances.user_arrive)
            };
        }

        self.period_left -= 1;
        if self.period_left == 0 {
            self.start_period(!self.lighted, false);
        }

        let agenda_arrival = (state.agenda.is_none()
            && self.rng.sample(self.chances.agenda_arrive))
        .then(|| self.draw_event());

        Perception {
            face_seen: self.user_here,
            light: self.light,
            action_succeeded,
            agenda_arrival,
        }
    }
}
