//! The ROS 2 contract, with no DDS in it: the messages the node speaks
//! (`types`, field for field as their `.msg` definitions), their CDR
//! encoding ([`cdr`]), the `.msg` texts and schemas that bags store
//! ([`schema`]), and the default topic names. A leaf: the decision loop,
//! bags and the node all build on it.

pub mod cdr;
pub mod lifecycle;
pub mod schema;
mod types;

pub use types::*;

use serde::{Deserialize, Serialize};

/// Topic names (before remapping). The defaults are relative, so that the
/// node's namespace moves them: `mini/faces` is `/mini/faces` in the root
/// namespace and `/robot1/mini/faces` under `__ns:=/robot1`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Topics {
    pub faces: String,
    pub light: String,
    pub touch: String,
    pub agenda: String,
    pub action: String,
    pub state: String,
    /// What the behaviour layer said ran ([`BehaviourReport`]).
    pub behaviour: String,
}

impl Default for Topics {
    fn default() -> Self {
        Topics {
            faces: "mini/faces".into(),
            light: "mini/light".into(),
            touch: "mini/touch".into(),
            agenda: "mini/agenda".into(),
            action: "mini/decision/action".into(),
            state: "mini/decision/state".into(),
            behaviour: "mini/decision/behaviour".into(),
        }
    }
}

impl Topics {
    /// Each name through `f` (resolution in a namespace, remapping).
    pub fn map(&self, f: impl Fn(&str) -> String) -> Topics {
        Topics {
            faces: f(&self.faces),
            light: f(&self.light),
            touch: f(&self.touch),
            agenda: f(&self.agenda),
            action: f(&self.action),
            state: f(&self.state),
            behaviour: f(&self.behaviour),
        }
    }

    /// The names in the root namespace, as a bag recorded there holds them.
    pub fn absolute(&self) -> Topics {
        self.map(|n| {
            if n.starts_with('/') {
                n.to_string()
            } else {
                format!("/{n}")
            }
        })
    }
}

/// DDS type names, as `(package, Type)` of `package/msg/Type`.
pub const FACES_TYPE: (&str, &str) = ("vision_msgs", "Detection2DArray");
pub const LIGHT_TYPE: (&str, &str) = ("sensor_msgs", "Illuminance");
pub const TOUCH_TYPE: (&str, &str) = ("mini_decision_msgs", "Touch");
pub const AGENDA_TYPE: (&str, &str) = ("mini_decision_msgs", "AgendaEvent");
pub const ACTION_TYPE: (&str, &str) = ("mini_decision_msgs", "ActionCommand");
pub const STATE_TYPE: (&str, &str) = ("mini_decision_msgs", "DecisionState");
pub const BEHAVIOUR_TYPE: (&str, &str) = ("mini_decision_msgs", "BehaviourReport");
/// The behaviour action the node is a client of, `package/action/Type`.
pub const BEHAVE_ACTION: (&str, &str) = ("mini_decision_msgs", "Behave");
pub const DIAGNOSTICS_TYPE: (&str, &str) = ("diagnostic_msgs", "DiagnosticArray");
pub const CLOCK_TYPE: (&str, &str) = ("rosgraph_msgs", "Clock");
