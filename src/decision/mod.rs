//! The decision loop: one tick every period, shared by the live node and
//! bag replay. Only the source of time and messages differs between them:
//! both feed [`Inputs`] with messages as they arrive and call
//! [`DecisionLoop::tick`] with the clock of the tick.
//!
//! A tick closes the step that the previous decision started (the robot
//! performed that action while the inputs arrived), steps the model with what
//! the inputs saw, and decides the next action from the new state. The
//! policy's answer is used only when it is finite and on time; otherwise the
//! heuristic decides that tick, and the fault is counted.

pub mod feedback;
pub mod inputs;
pub mod persist;

pub use inputs::{Input, InputConfig, Inputs, QueuedEvent, Rejected, Rejection};
pub use persist::{InvalidState, SavedState, StateFileError};

use crate::env::{Behaviours, social_wellbeing};
use crate::model::{Action, Derived, Model, Observation, Process, State};
use crate::msg;
use crate::policy::{Allowed, Decision, Heuristic, Policy, Situation, committed};
use std::time::{Duration, Instant};

/// The `ActionCommand` constant of an action.
pub fn action_code(a: Action) -> u8 {
    msg::ActionCommand::code(a.index())
}

/// The action of an `ActionCommand` constant (none for `ACTION_NONE`).
pub fn action_of_code(code: u8) -> Option<Action> {
    msg::ActionCommand::index(code).and_then(Action::from_index)
}

/// The name under which the heuristic fallback decides (its
/// [`Policy::name`]).
pub const HEURISTIC_ID: &str = "heuristic";

/// Counters since the loop started (or since the restored state).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    pub ticks: u64,
    /// Ticks that fell behind the clock and were skipped, not bunched.
    pub ticks_skipped: u64,
    /// Ticks the policy failed (error, non-finite values or overrun).
    pub policy_faults: u64,
    /// Ticks on which a deficit was at the model's death limit.
    pub deficit_limit_ticks: u64,
    /// Ticks on which the policy's first choice was put aside (the
    /// behaviour layer refused or aborted it lately, or it is unavailable)
    /// and the best allowed action was decided instead.
    pub refused_substituted: u64,
}

struct Shadow {
    policy: Box<dyn Policy>,
    agreed: u64,
    compared: u64,
    /// What the shadow would be running, for one that commits (its own
    /// switching cost, as if it acted).
    running: Option<Action>,
}

/// What one tick produced.
#[derive(Clone, Debug, PartialEq)]
pub struct TickOutput {
    /// The new command, when the action changed (or on the first tick).
    pub command: Option<msg::ActionCommand>,
    /// The loop's state, every tick.
    pub state: msg::DecisionState,
    /// Why the policy was not used this tick.
    pub fault: Option<String>,
    /// The process at the death limit, if any (the robot carries on).
    pub deficit_limit: Option<Process>,
}

pub struct DecisionLoop {
    model: Model,
    state: State,
    derived: Derived,
    pub inputs: Inputs,
    policy: Box<dyn Policy>,
    shadow: Option<Shadow>,
    heuristic: Heuristic,
    /// Longest an inference may take before the heuristic decides instead;
    /// none in replay, where wall time must not change the result.
    deadline: Option<Duration>,
    /// Set by replay for a tick on which the live node fell back (a
    /// wall-clock overrun replay cannot see): the heuristic decides it.
    forced_fallback: Option<String>,
    /// The decision being held and the ticks it has run, for a policy
    /// trained to hold its decisions ([`Policy::hold_steps`]).
    holding: Option<(Action, u32)>,
    /// The observation of the tick before.
    last_obs: Option<Observation>,
    /// The action performed since the last tick.
    action: Option<Action>,
    /// The model's pending agenda event as it was received (`state.agenda`
    /// holds only its kind and priority).
    pending: Option<QueuedEvent>,
    /// The last command sent: its action and the agenda event it served.
    commanded: Option<(Action, Option<String>)>,
    tick: u64,
    pub counters: Counters,
    /// The actions decided, as behaviours (since the loop started).
    pub behaviours: Behaviours,
    social_earned: f64,
    social_available: f64,
}

impl DecisionLoop {
    /// Starts from the model's ideal state.
    pub fn new(
        model: Model,
        policy: Box<dyn Policy>,
        inputs: InputConfig,
        deadline: Option<Duration>,
    ) -> Self {
        let state = model.ideal_state();
        let derived = model.derive(&state);
        let behaviours = Behaviours::new(model.config().step_seconds);
        DecisionLoop {
            heuristic: Heuristic::new(&model),
            model,
            state,
            derived,
            inputs: Inputs::new(inputs),
            policy,
            shadow: None,
            deadline,
            forced_fallback: None,
            holding: None,
            last_obs: None,
            action: None,
            pending: None,
            commanded: None,
            tick: 0,
            counters: Counters::default(),
            behaviours,
            social_earned: 0.0,
            social_available: 0.0,
        }
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    pub fn tick_count(&self) -> u64 {
        self.tick
    }

    pub fn policy_id(&self) -> &str {
        self.policy.name()
    }

    pub fn shadow_id(&self) -> Option<&str> {
        self.shadow.as_ref().map(|s| s.policy.name())
    }

    /// Swaps the active policy (between ticks, by construction); returns
    /// the old one.
    pub fn set_policy(&mut self, policy: Box<dyn Policy>) -> Box<dyn Policy> {
        self.holding = None;
        std::mem::replace(&mut self.policy, policy)
    }

    /// Starts (or stops, with `None`) a shadow policy: it sees every state
    /// the active one sees, and never acts.
    pub fn set_shadow(&mut self, policy: Option<Box<dyn Policy>>) {
        self.shadow = policy.map(|policy| Shadow {
            policy,
            agreed: 0,
            compared: 0,
            running: None,
        });
    }

    pub fn set_deadline(&mut self, deadline: Option<Duration>) {
        self.deadline = deadline;
    }

    /// The time between two ticks, which behaviours are measured in (the
    /// model's step until told): starts the count of behaviours afresh.
    /// Whether the behaviour layer reports what ran ([`feedback`]): with
    /// reports, the model credits what they say ran.
    pub fn set_feedback(&mut self, on: bool) {
        self.inputs.feedback.on = on;
    }

    pub fn set_tick_period(&mut self, period: Duration) {
        self.behaviours = Behaviours::new(period.as_secs_f64());
    }

    /// The next tick sends its command even when the action is unchanged
    /// (the behaviour layer was told to stop in between).
    pub fn command_again(&mut self) {
        self.commanded = None;
    }

    /// Ticks the clock passed without running (the caller skips them rather
    /// than running them late in a burst).
    pub fn skipped(&mut self, n: u64) {
        self.counters.ticks_skipped += n;
    }

    /// The next tick falls back to the heuristic, for `why` (replay of a
    /// tick on which the live node did).
    pub fn force_fallback(&mut self, why: &str) {
        self.forced_fallback = Some(why.to_string());
    }

    /// One tick at `now_ns` (the node's clock or the bag's).
    pub fn tick(&mut self, now_ns: i64) -> TickOutput {
        let mut social_reward = 0.0;
        let mut deficit_limit = None;
        if let Some(commanded) = self.action {
            let performed = self.inputs.feedback.performed(commanded);
            let (seen, offered) = self.inputs.perceive(now_ns, &self.state, performed);
            let t = self
                .model
                .step(&mut self.state, &mut self.derived, performed, &seen);
            if self.state.agenda.is_none() {
                self.pending = None;
            } else if offered.is_some() {
                self.pending = offered;
            }
            social_reward = t.social_reward;
            self.social_earned += t.social_reward;
            self.social_available += t.social_available;
            if t.death.is_some() {
                self.counters.deficit_limit_ticks += 1;
            }
            deficit_limit = t.death;
        }
        let obs = self.model.observe(&self.state, &self.derived);
        let before = self.last_obs.replace(obs);
        // The behaviour under way ends for a reason of its own.
        let held_ends = match (self.action, before) {
            (Some(a), Some(b)) => self.model.hold_ends(&b, &obs, a),
            _ => false,
        };
        // A behaviour that ended is a reason to decide again, and its next
        // command goes out even when it repeats the last one.
        let ended = self.inputs.feedback.take_ended();
        if ended {
            self.commanded = None;
        }
        // Decisions are made among what the behaviour layer can run now.
        let allowed = self.inputs.feedback.allowed(now_ns);
        let held_allowed = self.holding.is_none_or(|(a, _)| allowed[a.index()]);
        let (action, values, fault) = match self.hold_on(held_ends || ended || !held_allowed) {
            Some(held) => (held, None, None),
            None => {
                let (first, values, fault) = self.decide(&obs, &allowed);
                if !allowed[first.index()] {
                    self.counters.refused_substituted += 1;
                }
                // A policy trained with a switching cost keeps what runs
                // unless another allowed action is better by that cost.
                let running = self.action.filter(|_| !(held_ends || ended));
                let action = committed(
                    &Decision {
                        action: first,
                        values,
                    },
                    running,
                    self.policy.switch_cost(),
                    &allowed,
                );
                let hold = fault.is_none() && self.policy.hold_steps() > 1;
                self.holding = hold.then_some((action, 1));
                (action, values, fault)
            }
        };
        let fallback = fault.is_some();
        if fallback {
            self.counters.policy_faults += 1;
        }
        let model = &self.model;
        let shadow_action = self.shadow.as_mut().map(|s| {
            let running = s
                .running
                .filter(|r| !before.is_some_and(|b| model.hold_ends(&b, &obs, *r)));
            let a = s
                .policy
                .decide(Situation::observed_among(&obs, allowed))
                .ok()
                .filter(|d| d.is_finite())
                .map(|d| committed(&d, running, s.policy.switch_cost(), &allowed));
            s.running = a;
            // Compared with the active policy's choices only: on a fallback
            // tick the heuristic chose. A failed shadow disagrees.
            if !fallback {
                s.compared += 1;
                if a == Some(action) {
                    s.agreed += 1;
                }
            }
            a
        });
        self.action = Some(action);
        self.behaviours.record(action);
        self.tick += 1;
        self.counters.ticks += 1;
        let policy_id = if fallback {
            HEURISTIC_ID.to_string()
        } else {
            self.policy.name().to_string()
        };
        let header = msg::Header::at(now_ns, "");
        let serves = |e: &QueuedEvent| {
            e.event()
                .is_some_and(|e| self.model.clears(action) == Some(e.kind))
        };
        let served = self.pending.as_ref().filter(|e| serves(e));
        let key = (action, served.map(|e| e.id.clone()));
        let command = (self.commanded.as_ref() != Some(&key)).then(|| {
            self.commanded = Some(key);
            let e = served.cloned().unwrap_or_default();
            msg::ActionCommand {
                header: header.clone(),
                action: action_code(action),
                action_name: action.name().to_string(),
                tick: self.tick,
                action_values: values.map(|v| v.to_vec()).unwrap_or_default(),
                policy_id: policy_id.clone(),
                fallback,
                agenda_id: e.id,
                agenda_kind: e.kind,
                agenda_priority: e.priority,
                agenda_text: e.text,
            }
        });
        let stale = self.inputs.staleness(now_ns);
        let (agenda_kind, agenda_priority) = self
            .state
            .agenda
            .map_or((0, 0), |e| (e.kind as u8, e.priority as u8));
        let state = msg::DecisionState {
            header,
            tick: self.tick,
            processes: self.state.values,
            deficits: self.derived.deficits,
            motivations: self.derived.motivations,
            dominant_motivation: self.derived.dominant.index() as u8,
            light: self.state.light,
            user: self.state.user,
            agenda_kind,
            agenda_priority,
            agenda_queued: self.inputs.queued().len() as u32,
            physiological_wellbeing: self.derived.phys_wb,
            social_reward,
            social_wellbeing: social_wellbeing(self.social_earned, self.social_available),
            action: action_code(action),
            action_name: action.name().to_string(),
            policy_id,
            fallback,
            shadow_policy_id: self
                .shadow
                .as_ref()
                .map(|s| s.policy.name().to_string())
                .unwrap_or_default(),
            shadow_action: shadow_action
                .flatten()
                .map_or(msg::ActionCommand::ACTION_NONE, action_code),
            shadow_agreement: self.shadow_agreement().unwrap_or(0.0),
            face_stale: stale.face,
            light_stale: stale.light,
            ticks_skipped: self.counters.ticks_skipped,
            policy_faults: self.counters.policy_faults,
            inputs_rejected: self.inputs.rejected.total(),
        };
        TickOutput {
            command,
            state,
            fault,
            deficit_limit,
        }
    }

    /// The fraction of ticks on which the shadow chose the active action.
    pub fn shadow_agreement(&self) -> Option<f64> {
        self.shadow
            .as_ref()
            .filter(|s| s.compared > 0)
            .map(|s| s.agreed as f64 / s.compared as f64)
    }

    /// The held action, while a committed policy's decision still runs: it
    /// runs its `hold_steps` ticks unless it ends for a reason a person
    /// accepts ([`Model::hold_ends`], or the behaviour layer said it ended)
    /// or replay forces a fallback.
    fn hold_on(&mut self, ends: bool) -> Option<Action> {
        let every = self.policy.hold_steps();
        match &mut self.holding {
            Some((a, n)) if *n < every && !ends && self.forced_fallback.is_none() => {
                *n += 1;
                Some(*a)
            }
            _ => None,
        }
    }

    /// The policy's first choice and its values; the heuristic's choice
    /// among the `allowed` actions, and why, when the policy failed.
    fn decide(
        &mut self,
        obs: &Observation,
        allowed: &Allowed,
    ) -> (Action, Option<[f32; Action::COUNT]>, Option<String>) {
        if let Some(why) = self.forced_fallback.take() {
            return (self.heuristic.choose_among(obs, allowed), None, Some(why));
        }
        let started = Instant::now();
        let result = self.policy.decide(Situation::observed_among(obs, *allowed));
        let elapsed = started.elapsed();
        let fault = match &result {
            Err(e) => Some(e.to_string()),
            Ok(d) if !d.is_finite() => Some(format!(
                "policy {} gave non-finite values {:?}",
                self.policy.name(),
                d.values.unwrap_or_default()
            )),
            Ok(_) => self.deadline.filter(|d| elapsed > *d).map(|d| {
                format!(
                    "policy {} took {} us, over the {} us deadline",
                    self.policy.name(),
                    elapsed.as_micros(),
                    d.as_micros()
                )
            }),
        };
        match (result, fault) {
            (Ok(d), None) => (d.action, d.values, None),
            (_, fault) => (self.heuristic.choose_among(obs, allowed), None, fault),
        }
    }

    /// What must survive a restart.
    pub fn snapshot(&self, model_config_sha256: &str) -> SavedState {
        SavedState {
            version: persist::VERSION,
            model_config_sha256: model_config_sha256.to_string(),
            tick: self.tick,
            values: self.state.values,
            light: self.state.light,
            user: self.state.user,
            agenda: self.state.agenda.map(|e| {
                self.pending.clone().unwrap_or(QueuedEvent {
                    kind: e.kind as u8,
                    priority: e.priority as u8,
                    id: String::new(),
                    text: String::new(),
                })
            }),
            queue: self.inputs.queued().iter().cloned().collect(),
            social_earned: self.social_earned,
            social_available: self.social_available,
            action: self.action.map(|a| a.index() as u8),
            inputs: Some(self.inputs.memory()),
        }
    }

    /// Continues from a saved state (already validated by
    /// [`SavedState::validate`]).
    pub fn restore(&mut self, saved: &SavedState) {
        self.tick = saved.tick;
        self.state = State {
            values: saved.values,
            light: saved.light,
            user: saved.user,
            agenda: saved.agenda.as_ref().and_then(QueuedEvent::event),
        };
        self.pending = saved.agenda.clone().filter(|e| e.event().is_some());
        self.derived = self.model.derive(&self.state);
        self.inputs.restore_queue(saved.queue.clone());
        self.social_earned = saved.social_earned;
        self.social_available = saved.social_available;
        self.action = saved.action.and_then(|a| Action::from_index(a.into()));
        // The behaviour layer may have restarted too: send the command again.
        self.commanded = None;
    }

    /// [`Self::restore`], and the inputs' memory too: a recording's file
    /// continues the very loop that wrote it (replay), where a restart
    /// hears its sensors afresh.
    pub fn restore_recorded(&mut self, saved: &SavedState) {
        self.restore(saved);
        if let Some(m) = &saved.inputs {
            self.inputs.restore_memory(m);
        }
    }
}
