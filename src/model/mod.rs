//! The motivational model: Mini's artificial biology (docs/spec.md section 2).
//!
//! Pure data and arithmetic, no I/O and no randomness: what happened in the
//! world during a step arrives as a [`Perception`] from a world source (the
//! simulator or the robot), so the simulator, the trainer, the node and bag
//! replay all step this same code.

mod commitment;
pub mod config;
mod types;

pub use commitment::{CRITICAL_MOTIVATION, agenda_arrived};

pub use crate::config::ConfigError;
pub use config::{ModelConfig, RewardKind, Weighting};
pub use types::{
    Action, AgendaEvent, AgendaKind, Need, Priority, Process, Stimulus, UnknownAction,
};

/// Number of inputs of a policy (docs/spec.md section 3).
pub const OBS_SIZE: usize = 11;
/// The policy input: 7 motivations, light, user, agenda kind, agenda priority.
pub type Observation = [f32; OBS_SIZE];

const NP: usize = Process::COUNT;
const NA: usize = Action::COUNT;

/// The model's state: the processes' current values, the stimuli's
/// intensities and the pending agenda event.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// `cv_i`, in [0, 100], in [`Process`] order.
    pub values: [f64; NP],
    /// Light intensity in [0, 100].
    pub light: f64,
    /// User intensity in [0, 100]; the user is present iff it is above 0.
    pub user: f64,
    pub agenda: Option<AgendaEvent>,
}

/// What the world reports about one step (the seam between the model and
/// the simulator or the robot's sensors).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Perception {
    /// A face was detected during the step (drives the user intensity).
    pub face_seen: bool,
    /// Light intensity at the end of the step, 0..100. Non-finite values are
    /// ignored (the last intensity is kept).
    pub light: f64,
    /// Whether the world let the action succeed: the affect arrived during
    /// `request_affect` (70% in simulation, a touch on the robot); the user
    /// answered `call_user`. Always true for the other actions.
    pub action_succeeded: bool,
    /// A new agenda event, offered only while none is pending.
    pub agenda_arrival: Option<AgendaEvent>,
}

/// Quantities derived from a [`State`]: deficits, motivations, well-being.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derived {
    pub deficits: [f64; NP],
    pub motivations: [f64; NP],
    /// The process with the most intense motivation (the first on ties).
    pub dominant: Process,
    /// Physiological well-being, Eq. 6.
    pub phys_wb: f64,
}

/// What one step did, beside the new state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// PhysWb after the step.
    pub phys_wb: f64,
    /// Eq. 5: change of PhysWb + social reward + bonus (or death penalty).
    pub reward: f64,
    /// Social reward earned this step (Table 6).
    pub social_reward: f64,
    /// Social reward made available by an event that arrived this step.
    pub social_available: f64,
    /// The action's needs held and the world let it succeed.
    pub effect_applied: bool,
    /// The deficit of the dominant motivation (as of before the step) fell.
    pub dominant_reduced: bool,
    /// The agenda event this action served (cleared), if any.
    pub served: Option<AgendaEvent>,
    /// The action could do nothing: its needs did not hold (Table 4), or it
    /// serves an agenda kind with no such event pending.
    pub wasted: bool,
    /// The process whose deficit reached the limit (the largest one).
    pub death: Option<Process>,
}

/// A pairwise sum: shorter dependency chains than a running total.
fn sum7(x: &[f64; NP]) -> f64 {
    ((x[0] + x[1]) + (x[2] + x[3])) + ((x[4] + x[5]) + x[6])
}

/// The model with its configuration compiled into flat tables for speed.
#[derive(Clone, Debug)]
pub struct Model {
    config: ModelConfig,
    config_sha256: String,
    drift: [f64; NP],
    ideal: [f64; NP],
    /// Eq. 4's `alpha_i * s_i` as `gain0 + gain_light * light + gain_user * user`,
    /// so that deriving needs no branch per process.
    gain0: [f64; NP],
    gain_light: [f64; NP],
    gain_user: [f64; NP],
    /// Eq. 7's `w_i` as `w_scale * cv_i + w_offset`.
    w_scale: f64,
    w_offset: f64,
    /// The drive's exponent per process (`depleting_exponent` for the
    /// ideal-100 ones where given); unused under the article's reward.
    drive_exponent: [f64; NP],
    effects: [[f64; NP]; NA],
    needs: [Need; NA],
    clears: [Option<AgendaKind>; NA],
    success_chance: [f64; NA],
    user_step: f64,
}

impl Default for Model {
    fn default() -> Self {
        Model::new(ModelConfig::default())
    }
}

impl Model {
    pub fn new(config: ModelConfig) -> Self {
        let p =
            |f: fn(&config::ProcessConfig) -> f64| Process::ALL.map(|p| f(config.processes.get(p)));
        let mut effects = [[0.0; NP]; NA];
        for a in Action::ALL {
            for (proc, v) in &config.actions.get(a).effects {
                effects[a.index()][proc.index()] = *v;
            }
        }
        // s_i = s0 + sl * light + su * user for each kind of stimulus.
        let linear = |s: Stimulus| match s {
            Stimulus::None => (0.0, 0.0, 0.0),
            Stimulus::Light => (0.0, 1.0, 0.0),
            Stimulus::NotLight => (100.0, -1.0, 0.0),
            Stimulus::User => (0.0, 0.0, 1.0),
            Stimulus::NotUser => (100.0, 0.0, -1.0),
        };
        let gain = |pick: fn((f64, f64, f64)) -> f64| {
            Process::ALL.map(|p| {
                let c = config.processes.get(p);
                c.alpha * pick(linear(c.stimulus))
            })
        };
        let (w_scale, w_offset) = match config.reward.wellbeing_weighting {
            Weighting::CurrentValue => (0.01, 0.0),
            Weighting::Uniform => (0.0, 1.0),
        };
        let drive_exponent = match config.reward.kind {
            RewardKind::Article => [1.0; NP],
            RewardKind::Drive {
                exponent,
                depleting_exponent,
                ..
            } => p(|c| c.ideal).map(|ideal| {
                if ideal >= 50.0 {
                    depleting_exponent.unwrap_or(exponent)
                } else {
                    exponent
                }
            }),
        };
        Model {
            drive_exponent,
            drift: p(|c| c.variation),
            ideal: p(|c| c.ideal),
            gain0: gain(|l| l.0),
            gain_light: gain(|l| l.1),
            gain_user: gain(|l| l.2),
            w_scale,
            w_offset,
            effects,
            needs: Action::ALL.map(|a| config.actions.get(a).needs),
            clears: Action::ALL.map(|a| config.actions.get(a).clears),
            success_chance: Action::ALL.map(|a| config.actions.get(a).success_chance),
            user_step: config.stimuli.user_rate_per_second * config.step_seconds,
            config_sha256: config.sha256(),
            config,
        }
    }

    pub fn config(&self) -> &ModelConfig {
        &self.config
    }

    /// SHA-256 of the canonical configuration; policies record it.
    pub fn config_sha256(&self) -> &str {
        &self.config_sha256
    }

    pub fn ideal(&self, p: Process) -> f64 {
        self.ideal[p.index()]
    }

    pub fn drift(&self, p: Process) -> f64 {
        self.drift[p.index()]
    }

    /// Effect of `a` on process `p` per step, when its needs hold.
    pub fn effect(&self, a: Action, p: Process) -> f64 {
        self.effects[a.index()][p.index()]
    }

    pub fn needs(&self, a: Action) -> Need {
        self.needs[a.index()]
    }

    pub fn clears(&self, a: Action) -> Option<AgendaKind> {
        self.clears[a.index()]
    }

    /// Chance in simulation that `a` succeeds.
    pub fn success_chance(&self, a: Action) -> f64 {
        self.success_chance[a.index()]
    }

    pub fn is_dark(&self, light: f64) -> bool {
        light < self.config.stimuli.dark_below
    }

    pub fn user_present(&self, state: &State) -> bool {
        state.user > 0.0
    }

    #[inline]
    pub fn needs_hold(&self, a: Action, state: &State) -> bool {
        match self.needs[a.index()] {
            Need::None => true,
            Need::User => self.user_present(state),
            Need::Dark => self.is_dark(state.light),
        }
    }

    /// The drive of [`RewardKind::Drive`] for these deficits (0 under the
    /// article's reward, which has none).
    #[inline]
    pub fn drive(&self, deficits: &[f64; NP]) -> f64 {
        match self.config.reward.kind {
            RewardKind::Article => 0.0,
            RewardKind::Drive { scale, .. } => {
                let terms =
                    std::array::from_fn(|i| (deficits[i] / 100.0).powf(self.drive_exponent[i]));
                scale * sum7(&terms)
            }
        }
    }

    /// Social reward for serving an event of this priority (Table 6).
    pub fn social_reward(&self, priority: Priority) -> f64 {
        let s = &self.config.reward.social;
        match priority {
            Priority::Low => s.low,
            Priority::Moderate => s.moderate,
            Priority::High => s.high,
        }
    }

    /// A state whose process values give exactly these deficits.
    pub fn state_with_deficits(&self, deficits: [f64; NP], light: f64, user: f64) -> State {
        let mut values = [0.0; NP];
        for i in 0..NP {
            // The deficit points away from the ideal, into [0, 100].
            values[i] = if self.ideal[i] >= 50.0 {
                self.ideal[i] - deficits[i]
            } else {
                self.ideal[i] + deficits[i]
            }
            .clamp(0.0, 100.0);
        }
        State {
            values,
            light,
            user,
            agenda: None,
        }
    }

    /// Every process at its ideal value, stimuli and agenda empty.
    pub fn ideal_state(&self) -> State {
        State {
            values: self.ideal,
            light: 0.0,
            user: 0.0,
            agenda: None,
        }
    }

    /// Deficits (Eq. 2), motivations (Eq. 4) and PhysWb (Eq. 6-7).
    pub fn derive(&self, state: &State) -> Derived {
        let mut d = Derived {
            deficits: [0.0; NP],
            motivations: [0.0; NP],
            dominant: Process::Sleep,
            phys_wb: 0.0,
        };
        self.derive_into(state, &mut d);
        d
    }

    /// [`Model::derive`] in place (the hot path copies nothing).
    #[inline]
    pub fn derive_into(&self, state: &State, out: &mut Derived) {
        let Derived {
            deficits,
            motivations,
            ..
        } = out;
        let mut weighted = [0.0; NP];
        for i in 0..NP {
            let cv = state.values[i];
            let d = (self.ideal[i] - cv).abs();
            let gain =
                self.gain0[i] + self.gain_light[i] * state.light + self.gain_user[i] * state.user;
            deficits[i] = d;
            motivations[i] = (d + gain * d).clamp(0.0, 100.0);
            weighted[i] = (self.w_scale * cv + self.w_offset) * d;
        }
        let mut dominant = 0;
        for i in 1..NP {
            if motivations[i] > motivations[dominant] {
                dominant = i;
            }
        }
        out.dominant = Process::ALL[dominant];
        out.phys_wb = 100.0 - sum7(&weighted) / NP as f64;
    }

    /// The observation a policy sees (docs/spec.md section 3), in raw units.
    #[inline]
    pub fn observe(&self, state: &State, derived: &Derived) -> Observation {
        let mut obs = [0.0f32; OBS_SIZE];
        for (o, m) in obs.iter_mut().zip(derived.motivations) {
            *o = m as f32;
        }
        obs[7] = if self.is_dark(state.light) { 0.0 } else { 1.0 };
        obs[8] = if self.user_present(state) { 1.0 } else { 0.0 };
        if let Some(ev) = state.agenda {
            obs[9] = ev.kind as u8 as f32;
            obs[10] = ev.priority as u8 as f32;
        }
        obs
    }

    /// One step of the model, in the spec's fixed order:
    ///
    /// 1. `derived` holds the dominant motivation and PhysWb before the step
    ///    (on return it holds the new state's);
    /// 2. natural drift;
    /// 3. the action's effects, if its needs hold (judged on the stimuli as
    ///    they were when the action was chosen) and the world let it
    ///    succeed; the agenda event it serves is cleared;
    /// 4. clamp to [0, 100];
    /// 5. the world's stimuli and agenda arrival;
    /// 6. deficits, motivations, well-being, reward;
    /// 7. death.
    #[inline]
    pub fn step(
        &self,
        state: &mut State,
        derived: &mut Derived,
        action: Action,
        world: &Perception,
    ) -> Transition {
        let before_dominant = derived.dominant.index();
        let before_deficit = derived.deficits[before_dominant];
        let before_wb = derived.phys_wb;
        let a = action.index();
        let needs_held = self.needs_hold(action, state);
        let effect_applied = world.action_succeeded && needs_held;
        let event_missing =
            self.clears[a].is_some_and(|k| state.agenda.is_none_or(|e| e.kind != k));
        let before_drive = self.drive(&derived.deficits);
        let user_present = self.user_present(state);

        // 2-4
        for i in 0..NP {
            let mut v = state.values[i] + self.drift[i];
            if effect_applied {
                v += self.effects[a][i];
            }
            state.values[i] = v.clamp(0.0, 100.0);
        }
        let mut served = None;
        let mut social_reward = 0.0;
        if let (Some(kind), Some(ev)) = (self.clears[a], state.agenda)
            && ev.kind == kind
        {
            // Serving clears the event even in an empty room, which wastes it.
            state.agenda = None;
            served = Some(ev);
            if user_present {
                social_reward = self.social_reward(ev.priority);
            }
        }

        // 5
        let du = if world.face_seen {
            self.user_step
        } else {
            -self.user_step
        };
        state.user = (state.user + du).clamp(0.0, 100.0);
        if world.light.is_finite() {
            state.light = world.light.clamp(0.0, 100.0);
        }
        let mut social_available = 0.0;
        if state.agenda.is_none()
            && let Some(ev) = world.agenda_arrival
        {
            state.agenda = Some(ev);
            social_available = self.social_reward(ev.priority);
        }

        // 6-7
        self.derive_into(state, derived);
        let dominant_reduced = derived.deficits[before_dominant] < before_deficit;
        let mut worst = 0;
        for i in 1..NP {
            if derived.deficits[i] > derived.deficits[worst] {
                worst = i;
            }
        }
        let death = (derived.deficits[worst] >= self.config.reward.death_deficit)
            .then_some(Process::ALL[worst]);
        let r = &self.config.reward;
        let shaped = match r.kind {
            RewardKind::Article => {
                let bonus = if dominant_reduced && death.is_none() {
                    r.dominant_bonus
                } else {
                    0.0
                };
                (derived.phys_wb - before_wb) + bonus
            }
            RewardKind::Drive { .. } => before_drive - self.drive(&derived.deficits),
        };
        let death_penalty = if death.is_some() {
            r.death_penalty
        } else {
            0.0
        };
        Transition {
            reward: shaped + social_reward + death_penalty,
            wasted: !needs_held || event_missing,
            phys_wb: derived.phys_wb,
            social_reward,
            social_available,
            effect_applied,
            dominant_reduced,
            served,
            death,
        }
    }
}
