//! The managed lifecycle of a ROS 2 node, as rclcpp_lifecycle serves it:
//! the states and transitions of the standard state machine. Its messages
//! (`lifecycle_msgs`) are in [`crate::msg::lifecycle`]. The machine here is
//! pure; the node (`node/transitions.rs`) runs the callbacks.

pub use crate::msg::lifecycle::{
    ChangeStateRequest, ChangeStateResponse, Empty, GetAvailableStatesResponse,
    GetAvailableTransitionsResponse, GetStateResponse, State, Transition, TransitionDescription,
    TransitionEvent,
};

// Services of ros2-client take only its `Message` types.
impl ros2_client::Message for TransitionEvent {}
impl ros2_client::Message for Empty {}
impl ros2_client::Message for ChangeStateRequest {}
impl ros2_client::Message for ChangeStateResponse {}
impl ros2_client::Message for GetStateResponse {}
impl ros2_client::Message for GetAvailableStatesResponse {}
impl ros2_client::Message for GetAvailableTransitionsResponse {}

/// The states of the standard machine (`lifecycle_msgs/msg/State` ids).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lifecycle {
    Unconfigured = 1,
    Inactive = 2,
    Active = 3,
    Finalized = 4,
    Configuring = 10,
    CleaningUp = 11,
    ShuttingDown = 12,
    Activating = 13,
    Deactivating = 14,
}

impl Lifecycle {
    pub fn label(self) -> &'static str {
        match self {
            Lifecycle::Unconfigured => "unconfigured",
            Lifecycle::Inactive => "inactive",
            Lifecycle::Active => "active",
            Lifecycle::Finalized => "finalized",
            Lifecycle::Configuring => "configuring",
            Lifecycle::CleaningUp => "cleaningup",
            Lifecycle::ShuttingDown => "shuttingdown",
            Lifecycle::Activating => "activating",
            Lifecycle::Deactivating => "deactivating",
        }
    }

    pub fn msg(self) -> State {
        State {
            id: self as u8,
            label: self.label().into(),
        }
    }
}

/// Every state of the machine, as `~/get_available_states` lists them
/// (rcl's list: `unknown` and `errorprocessing` too).
pub fn all_states() -> Vec<State> {
    let mut v = vec![State {
        id: 0,
        label: "unknown".into(),
    }];
    v.extend(
        [
            Lifecycle::Unconfigured,
            Lifecycle::Inactive,
            Lifecycle::Active,
            Lifecycle::Finalized,
            Lifecycle::Configuring,
            Lifecycle::CleaningUp,
            Lifecycle::ShuttingDown,
            Lifecycle::Activating,
            Lifecycle::Deactivating,
        ]
        .map(Lifecycle::msg),
    );
    v.push(State {
        id: 15,
        label: "errorprocessing".into(),
    });
    v
}

/// A transition a caller can ask for: its id and label, the primary state
/// it starts from, the transition state it passes and where it ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Step {
    pub id: u8,
    pub label: &'static str,
    pub from: Lifecycle,
    pub via: Lifecycle,
    pub to: Lifecycle,
    /// The id of the transition that ends it (`on_*_success`).
    pub success_id: u8,
}

use Lifecycle::*;

/// The transitions callers may ask for (`lifecycle_msgs/msg/Transition`).
/// A callback that fails is not modelled: every callback here succeeds or
/// works around its problem (a refused policy leaves the embedded one).
#[rustfmt::skip]
pub const STEPS: [Step; 7] = [
    Step { id: 1, label: "configure", from: Unconfigured, via: Configuring, to: Inactive, success_id: 10 },
    Step { id: 2, label: "cleanup", from: Inactive, via: CleaningUp, to: Unconfigured, success_id: 20 },
    Step { id: 3, label: "activate", from: Inactive, via: Activating, to: Active, success_id: 30 },
    Step { id: 4, label: "deactivate", from: Active, via: Deactivating, to: Inactive, success_id: 40 },
    Step { id: 5, label: "shutdown", from: Unconfigured, via: ShuttingDown, to: Finalized, success_id: 50 },
    Step { id: 6, label: "shutdown", from: Inactive, via: ShuttingDown, to: Finalized, success_id: 50 },
    Step { id: 7, label: "shutdown", from: Active, via: ShuttingDown, to: Finalized, success_id: 50 },
];

/// The step `requested` asks for from `current`: by id, or by label when
/// the id is 0 (as rclcpp_lifecycle reads a `ChangeState` request).
pub fn step(current: Lifecycle, requested: &Transition) -> Result<Step, String> {
    let found = STEPS.iter().find(|s| {
        s.from == current
            && if requested.id == 0 {
                s.label == requested.label
            } else {
                s.id == requested.id
            }
    });
    found.copied().ok_or_else(|| {
        let asked = if requested.id == 0 {
            format!("'{}'", requested.label)
        } else {
            format!("{} ('{}')", requested.id, requested.label)
        };
        format!(
            "transition {asked} is not available from state {}",
            current.label()
        )
    })
}

fn description(s: &Step, to_via: bool) -> TransitionDescription {
    TransitionDescription {
        transition: Transition {
            id: s.id,
            label: s.label.into(),
        },
        start_state: s.from.msg(),
        goal_state: if to_via { s.via.msg() } else { s.to.msg() },
    }
}

/// `~/get_available_transitions` from `current`: each step to its
/// transition state, as rcl lists them.
pub fn available(current: Lifecycle) -> Vec<TransitionDescription> {
    STEPS
        .iter()
        .filter(|s| s.from == current)
        .map(|s| description(s, true))
        .collect()
}

/// `~/get_transition_graph`: every step, to its transition state and from
/// there to its goal.
pub fn graph() -> Vec<TransitionDescription> {
    let mut v: Vec<TransitionDescription> = STEPS.iter().map(|s| description(s, true)).collect();
    let mut ends: Vec<TransitionDescription> = Vec::new();
    for s in &STEPS {
        let end = TransitionDescription {
            transition: Transition {
                id: s.success_id,
                label: "transition_success".into(),
            },
            start_state: s.via.msg(),
            goal_state: s.to.msg(),
        };
        if !ends.contains(&end) {
            ends.push(end);
        }
    }
    v.extend(ends);
    v
}

/// The two events of a step: into its transition state, then to its goal.
pub fn events(s: &Step, timestamp: u64) -> [TransitionEvent; 2] {
    let t = |id, label: &str| Transition {
        id,
        label: label.into(),
    };
    [
        TransitionEvent {
            timestamp,
            transition: t(s.id, s.label),
            start_state: s.from.msg(),
            goal_state: s.via.msg(),
        },
        TransitionEvent {
            timestamp,
            transition: t(s.success_id, "transition_success"),
            start_state: s.via.msg(),
            goal_state: s.to.msg(),
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn by_label(l: &str) -> Transition {
        Transition {
            id: 0,
            label: l.into(),
        }
    }

    #[test]
    fn the_standard_machine_configures_activates_and_shuts_down() {
        let mut at = Unconfigured;
        for (ask, want) in [
            ("configure", Inactive),
            ("activate", Active),
            ("deactivate", Inactive),
            ("cleanup", Unconfigured),
            ("configure", Inactive),
            ("activate", Active),
            ("shutdown", Finalized),
        ] {
            let s = step(at, &by_label(ask)).unwrap();
            assert_eq!(s.to, want, "{ask} from {at:?}");
            at = s.to;
        }
        assert!(available(Finalized).is_empty());
        let e = step(Active, &by_label("configure")).unwrap_err();
        assert_eq!(
            e,
            "transition 'configure' is not available from state active"
        );
        // By id: 7 is the shutdown of an active node only.
        let shutdown = Transition {
            id: 7,
            label: String::new(),
        };
        assert_eq!(step(Active, &shutdown).unwrap().to, Finalized);
        assert!(step(Inactive, &shutdown).is_err());
    }

    #[test]
    fn what_the_services_list_follows_rcl() {
        let labels: Vec<(u8, String)> = available(Inactive)
            .into_iter()
            .map(|d| (d.transition.id, d.goal_state.label))
            .collect();
        assert_eq!(
            labels,
            [
                (2, "cleaningup".to_string()),
                (3, "activating".into()),
                (6, "shuttingdown".into())
            ]
        );
        assert_eq!(all_states().len(), 11);
        // Seven steps in, five distinct ends out (the shutdowns share one).
        assert_eq!(graph().len(), 7 + 5);
        let [into, out] = events(&step(Unconfigured, &by_label("configure")).unwrap(), 5);
        assert_eq!(
            (
                into.goal_state.label.as_str(),
                out.goal_state.label.as_str()
            ),
            ("configuring", "inactive")
        );
        assert_eq!(out.transition.id, 10);
    }
}
