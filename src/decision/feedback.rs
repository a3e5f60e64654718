//! What the behaviour layer said ran. Without reports the model credits
//! each step with the commanded action (the article's assumption). With
//! them it credits the behaviour that really ran: the last one reported
//! running during the step, or `wait` (Mini idle) when none ran, since a
//! refused behaviour has no effect and a finished one no longer runs.
//!
//! A finished, refused or aborted behaviour is a decision point: the next
//! tick decides afresh, even inside a held decision. A refused or aborted
//! action is put aside ([`Aside`]): not commanded again for 10 s, twice as
//! long each time it fails again, until it runs as asked; so that a layer
//! that cannot do something is not asked every tick, and one that cannot do
//! it at all is asked ever more rarely, and reported unavailable once.

use crate::decision::action_of_code;
use crate::model::Action;
use crate::msg::BehaviourReport;
use crate::policy::aside::Unavailable;
use crate::policy::{Allowed, Aside};
use serde::{Deserialize, Serialize};

/// A report whose action or status is none of its message's constants.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnknownConstant;

/// A change in what the behaviour layer can do, for the node to say once.
#[derive(Clone, Debug, PartialEq)]
pub enum Availability {
    /// Failed so often that it counts as unavailable.
    Lost(Unavailable),
    /// An unavailable behaviour ran as asked again.
    Back(Action),
}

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
    /// The actions put aside.
    #[serde(default)]
    aside: Aside,
    /// Actions left out until the given time, as files before the book
    /// of put-aside actions wrote them (read, never written).
    #[serde(default, skip_serializing)]
    refused: Vec<(u8, i64)>,
    /// Reports of each outcome.
    pub counts: Outcomes,
    /// Changes of availability not yet said.
    #[serde(skip)]
    changes: Vec<Availability>,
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
                self.ran_as_asked(code);
                self.ended = true;
            }
            // Cancelled by the node: it ran until it was replaced.
            BehaviourReport::STATUS_CANCELED => {
                self.counts.canceled += 1;
                if this(&self.running) {
                    self.running = None;
                }
                self.ran_as_asked(code);
            }
            BehaviourReport::STATUS_REFUSED | BehaviourReport::STATUS_ABORTED => {
                if r.status == BehaviourReport::STATUS_REFUSED {
                    self.counts.refused += 1;
                } else {
                    self.counts.aborted += 1;
                }
                // Aborted while it ran: it works, for a while.
                let ran = r.status == BehaviourReport::STATUS_ABORTED && this(&self.running);
                if this(&self.running) {
                    self.running = None;
                }
                let a = action_of_code(code).ok_or(UnknownConstant)?;
                let why = if r.message.is_empty() {
                    "no reason given"
                } else {
                    r.message.as_str()
                };
                if ran {
                    if self.aside.cut_short(a, now_ns, why) {
                        self.changes.push(Availability::Back(a));
                    }
                } else if let Some(u) = self.aside.failed(a, now_ns, why) {
                    self.changes.push(Availability::Lost(u));
                }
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

    fn ran_as_asked(&mut self, code: u8) {
        if let Some(a) = action_of_code(code)
            && self.aside.succeeded(a)
        {
            self.changes.push(Availability::Back(a));
        }
    }

    /// Whether `a` is left out of the decisions at `now_ns`.
    pub fn refused(&mut self, a: Action, now_ns: i64) -> bool {
        self.migrate();
        self.aside.is_aside(a, now_ns)
    }

    /// The actions that may be decided at `now_ns`.
    pub fn allowed(&mut self, now_ns: i64) -> Allowed {
        self.migrate();
        self.aside.allowed(now_ns)
    }

    /// The behaviours the deployment says are unavailable
    /// (`unavailable_behaviours`), replacing those it said before.
    pub fn set_unavailable(&mut self, actions: &[Action]) {
        self.aside.set_configured(actions);
    }

    /// The book of put-aside behaviours.
    pub fn aside(&self) -> &Aside {
        &self.aside
    }

    /// The changes of availability since the last call, to be said once.
    pub fn take_changes(&mut self) -> Vec<Availability> {
        std::mem::take(&mut self.changes)
    }

    /// Put-aside times read from a file of the older form join the book.
    fn migrate(&mut self) {
        for (code, until) in std::mem::take(&mut self.refused) {
            if let Some(a) = action_of_code(code) {
                let first = until.saturating_sub(crate::policy::aside::FIRST_NS);
                self.aside.failed(a, first, "refused before a restart");
            }
        }
    }

    /// The behaviour the layer runs now, as last reported.
    pub fn running(&self) -> Option<Action> {
        self.running.and_then(|(_, a)| action_of_code(a))
    }
}
