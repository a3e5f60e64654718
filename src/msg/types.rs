//! The ROS 2 messages the node speaks, field for field as their `.msg`
//! definitions (ours in `msg/msg/`, the standard ones as Humble and Jazzy
//! define them). serde's field order is the CDR order, so these structs are
//! the wire format; `tests/it/msg_drift.rs` fails when one drifts from its
//! `.msg` file.

use serde::{Deserialize, Serialize};
use serde_big_array::BigArray;

/// `builtin_interfaces/msg/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// From nanoseconds since the epoch (saturating outside `i32` seconds).
    pub fn from_nanos(ns: i64) -> Self {
        let sec = ns.div_euclid(1_000_000_000);
        Time {
            sec: sec.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32,
            nanosec: ns.rem_euclid(1_000_000_000) as u32,
        }
    }

    pub fn as_nanos(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }
}

/// `rosgraph_msgs/msg/Clock`: simulated time, on `/clock`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Header {
    pub fn at(ns: i64, frame_id: &str) -> Self {
        Header {
            stamp: Time::from_nanos(ns),
            frame_id: frame_id.to_string(),
        }
    }
}

/// `std_msgs/msg/String` (named so by serde, as the message is).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename = "String")]
pub struct StringMsg {
    pub data: String,
}

/// `sensor_msgs/msg/Illuminance`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Illuminance {
    pub header: Header,
    /// Lux.
    pub illuminance: f64,
    /// 0 when unknown.
    pub variance: f64,
}

/// `vision_msgs/msg/Point2D`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point2D {
    pub x: f64,
    pub y: f64,
}

/// `vision_msgs/msg/Pose2D`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose2D {
    pub position: Point2D,
    pub theta: f64,
}

/// `vision_msgs/msg/BoundingBox2D`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BoundingBox2D {
    pub center: Pose2D,
    pub size_x: f64,
    pub size_y: f64,
}

/// `geometry_msgs/msg/Point`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    /// The identity rotation, as ROS 2 defaults `w` to 1.
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}

impl Default for PoseWithCovariance {
    fn default() -> Self {
        PoseWithCovariance {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}

/// `vision_msgs/msg/ObjectHypothesis`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ObjectHypothesis {
    pub class_id: String,
    pub score: f64,
}

/// `vision_msgs/msg/ObjectHypothesisWithPose`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ObjectHypothesisWithPose {
    pub hypothesis: ObjectHypothesis,
    pub pose: PoseWithCovariance,
}

/// `vision_msgs/msg/Detection2D` (vision_msgs 4.x).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Detection2D {
    pub header: Header,
    pub results: Vec<ObjectHypothesisWithPose>,
    pub bbox: BoundingBox2D,
    pub id: String,
}

impl Detection2D {
    /// A face as a face detector reports one: a single `face` hypothesis
    /// with this score (no box, no header).
    pub fn face(score: f64) -> Self {
        Detection2D {
            results: vec![ObjectHypothesisWithPose {
                hypothesis: ObjectHypothesis {
                    class_id: "face".into(),
                    score,
                },
                ..Default::default()
            }],
            ..Default::default()
        }
    }
}

/// `vision_msgs/msg/Detection2DArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Detection2DArray {
    pub header: Header,
    pub detections: Vec<Detection2D>,
}

impl Detection2DArray {
    /// The best score of any hypothesis of any detection (NaN scores are
    /// ignored); `None` when there is none.
    pub fn best_score(&self) -> Option<f64> {
        self.detections
            .iter()
            .flat_map(|d| &d.results)
            .map(|r| r.hypothesis.score)
            .filter(|s| s.is_finite())
            .reduce(f64::max)
    }
}

/// `mini_decision_msgs/msg/Touch`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Touch {
    pub header: Header,
    pub sensor: u8,
    pub pressed: bool,
}

impl Touch {
    pub const SENSOR_BELLY: u8 = 0;
    pub const SENSOR_LEFT_SHOULDER: u8 = 1;
    pub const SENSOR_RIGHT_SHOULDER: u8 = 2;
}

/// `mini_decision_msgs/msg/AgendaEvent`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AgendaEvent {
    pub header: Header,
    pub kind: u8,
    pub priority: u8,
    pub id: String,
    pub text: String,
}

impl AgendaEvent {
    pub const KIND_ACTIVITY: u8 = 1;
    pub const KIND_REMINDER: u8 = 2;
    pub const PRIORITY_LOW: u8 = 1;
    pub const PRIORITY_MODERATE: u8 = 2;
    pub const PRIORITY_HIGH: u8 = 3;
}

/// `mini_decision_msgs/msg/ActionCommand`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ActionCommand {
    pub header: Header,
    pub action: u8,
    pub action_name: String,
    pub tick: u64,
    pub action_values: Vec<f32>,
    pub policy_id: String,
    pub fallback: bool,
    pub agenda_id: String,
    pub agenda_kind: u8,
    pub agenda_priority: u8,
    pub agenda_text: String,
}

impl ActionCommand {
    pub const ACTION_NONE: u8 = 0;
    pub const ACTION_SLEEP: u8 = 1;
    pub const ACTION_WAIT: u8 = 2;
    pub const ACTION_PLAY_WITH_USER: u8 = 3;
    pub const ACTION_PLAY_ALONE: u8 = 4;
    pub const ACTION_TALK: u8 = 5;
    pub const ACTION_MEDITATE: u8 = 6;
    pub const ACTION_REQUEST_AFFECT: u8 = 7;
    pub const ACTION_CALL_USER: u8 = 8;
    pub const ACTION_PLANNED_ACTIVITY: u8 = 9;
    pub const ACTION_TELL_REMINDER: u8 = 10;

    /// The `ACTION_` constant of the model's action number `index` (the
    /// policy's output index, from 0).
    pub const fn code(index: usize) -> u8 {
        index as u8 + 1
    }

    /// The model's action number of an `ACTION_` constant: none for
    /// `ACTION_NONE` or an unknown value.
    pub fn index(code: u8) -> Option<usize> {
        (Self::ACTION_SLEEP..=Self::ACTION_TELL_REMINDER)
            .contains(&code)
            .then(|| usize::from(code - 1))
    }

    /// "Stop commanding": no action, with the tick and policy
    /// that were deciding.
    pub fn none(header: Header, tick: u64, policy_id: &str) -> ActionCommand {
        ActionCommand {
            header,
            action: Self::ACTION_NONE,
            action_name: "none".into(),
            tick,
            policy_id: policy_id.into(),
            ..ActionCommand::default()
        }
    }
}

/// `mini_decision_msgs/msg/BehaviourReport`: what the behaviour layer said
/// of a command, as the node credited it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BehaviourReport {
    pub header: Header,
    pub tick: u64,
    pub action: u8,
    pub action_name: String,
    pub status: u8,
    pub message: String,
}

impl BehaviourReport {
    pub const STATUS_RUNNING: u8 = 1;
    pub const STATUS_FINISHED: u8 = 2;
    pub const STATUS_REFUSED: u8 = 3;
    pub const STATUS_ABORTED: u8 = 4;
    pub const STATUS_CANCELED: u8 = 5;
}

/// The goal of `mini_decision_msgs/action/Behave`: one behaviour.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BehaveGoal {
    pub action: u8,
    pub action_name: String,
    pub tick: u64,
    pub agenda_id: String,
}

/// The result of `mini_decision_msgs/action/Behave`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BehaveResult {
    pub message: String,
}

/// The feedback of `mini_decision_msgs/action/Behave`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BehaveFeedback {
    pub phase: String,
}

/// `mini_decision_msgs/msg/DecisionState`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DecisionState {
    pub header: Header,
    pub tick: u64,
    pub processes: [f64; 7],
    pub deficits: [f64; 7],
    pub motivations: [f64; 7],
    pub dominant_motivation: u8,
    pub light: f64,
    pub user: f64,
    pub agenda_kind: u8,
    pub agenda_priority: u8,
    pub agenda_queued: u32,
    pub physiological_wellbeing: f64,
    pub social_reward: f64,
    pub social_wellbeing: f64,
    pub action: u8,
    pub action_name: String,
    pub policy_id: String,
    pub fallback: bool,
    pub shadow_policy_id: String,
    pub shadow_action: u8,
    pub shadow_agreement: f64,
    pub face_stale: bool,
    pub light_stale: bool,
    pub ticks_skipped: u64,
    pub policy_faults: u64,
    pub inputs_rejected: u64,
}

impl DecisionState {
    pub const PROCESS_SLEEP: u8 = 0;
    pub const PROCESS_SOCIAL_ENTERTAINMENT: u8 = 1;
    pub const PROCESS_SELF_ENTERTAINMENT: u8 = 2;
    pub const PROCESS_COGNITIVE_INTERACTION: u8 = 3;
    pub const PROCESS_PHYSICAL_INTERACTION: u8 = 4;
    pub const PROCESS_STRESS: u8 = 5;
    pub const PROCESS_ENERGY: u8 = 6;
}

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}
