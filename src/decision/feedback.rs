//! What the behaviour layer said ran. Without reports the model credits
//! each step with the commanded action (the article's assumption). With
//! them it credits the behaviour that really ran: the last one reported
//! running during the step, or `wait` (Mini idle) when none ran, since a
//! refused behaviour has no effect and a finished one no longer runs.
//!
//! A finished, refused or aborted behaviour is a decision point: the next
//! tick decides afresh, even inside a held decision. A refused or aborted
//! action is not commanded again for [`REFUSED_FOR_NS`], so that a layer
//! that cannot do something now is not asked every tick.

use crate::decision::{action_code, action_of_code};
use crate::model::Action;
use crate::msg::BehaviourReport;
use serde::{Deserialize, Serialize};

/// A report whose action or status is none of its message's constants.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnknownConstant;

/// How long a refused or aborted action is left out of the decisions.
pub const REFUSED_FOR_NS: i64 = 10_000_000_000;

/// The reports since the node started, and what they leave standing.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Feedback {
    /// Reports are expected (the node has a behaviour action): the model
    /// credits what they say ran.
    pub on: bool,
    /// The behaviour the layer runs now: its command's tick and action.
    running: Option<(u64, u8)>,
    /// The behaviour credited for the step under way.
    ran: Option<u8>,
    /// A behaviour ended since the last tick.
    ended: bool,
    /// Actions left out until the given time.
    refused: Vec<(u8, i64)>,
    /// Reports of each outcome.
    pub counts: Outcomes,
}

/// How many reports said each outcome.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Outcomes {
    pub running: u64,
    pub finished: u64,
    pub refused: u64,
    pub aborted: u64,
    pub canceled: u64,
}

impl Feedback {
    /// A report received at `now_ns`, unless its action or status is
    /// unknown.
    pub fn report(&mut self, now_ns: i64, r: &BehaviourReport) -> Result<(), UnknownConstant> {
        action_of_code(r.action).ok_or(UnknownConstant)?;
        let code = r.action;
        let this = |running: &Option<(u64, u8)>| *running == Some((r.tick, code));
        match r.status {
            BehaviourReport::STATUS_RUNNING => {
                self.counts.running += 1;
                self.running = Some((r.tick, code));
                self.ran = Some(code);
            }
            BehaviourReport::STATUS_FINISHED => {
                self.counts.finished += 1;
                if this(&self.running) {
                    self.running = None;
                }
                self.ended = true;
            }
            BehaviourReport::STATUS_CANCELED => {
                self.counts.canceled += 1;
                if this(&self.running) {
                    self.running = None;
                }
            }
            BehaviourReport::STATUS_REFUSED | BehaviourReport::STATUS_ABORTED => {
                if r.status == BehaviourReport::STATUS_REFUSED {
                    self.counts.refused += 1;
                } else {
                    self.counts.aborted += 1;
                }
                if this(&self.running) {
                    self.running = None;
                }
                self.refused.retain(|(x, _)| *x != code);
                self.refused
                    .push((code, now_ns.saturating_add(REFUSED_FOR_NS)));
                self.ended = true;
            }
            _ => return Err(UnknownConstant),
        }
        Ok(())
    }

    /// Closes the step in which `commanded` was the command: the action the
    /// model credits with it.
    pub fn performed(&mut self, commanded: Action) -> Action {
        if !self.on {
            return commanded;
        }
        let ran = self.ran.and_then(action_of_code).unwrap_or(Action::Wait);
        // The next step starts with what runs now.
        self.ran = self.running.map(|(_, a)| a);
        ran
    }

    /// Whether a behaviour ended since the last call (a decision point).
    pub fn take_ended(&mut self) -> bool {
        std::mem::take(&mut self.ended)
    }

    /// Whether `a` is left out of the decisions at `now_ns`.
    pub fn refused(&mut self, a: Action, now_ns: i64) -> bool {
        self.refused.retain(|(_, until)| *until > now_ns);
        self.refused.iter().any(|(x, _)| *x == action_code(a))
    }

    /// The behaviour the layer runs now, as last reported.
    pub fn running(&self) -> Option<Action> {
        self.running.and_then(|(_, a)| action_of_code(a))
    }
}
