//! The Rust message types must stay field for field with their `.msg`
//! definitions: same names, order, types and array shapes (serde's order is
//! the CDR order), and the constants must match the model's enums.

use mini_decision::decision::{action_code, action_of_code};
use mini_decision::model::{Action, Process};
use mini_decision::msg::schema::{self, Array, Base};
use mini_decision::msg::*;
use serde_reflection::{ContainerFormat, Format, Registry, Tracer, TracerConfig};

fn registry() -> Registry {
    let mut t = Tracer::new(TracerConfig::default());
    macro_rules! trace {
        ($($ty:ty),*) => { $( t.trace_simple_type::<$ty>().unwrap(); )* };
    }
    trace!(
        Illuminance,
        StringMsg,
        Detection2DArray,
        Touch,
        AgendaEvent,
        ActionCommand,
        DecisionState,
        BehaviourReport,
        DiagnosticArray
    );
    t.registry().unwrap()
}

/// A Rust struct's fields as (name, format).
fn rust_fields(fields: &[serde_reflection::Named<Format>]) -> Vec<(String, String)> {
    fields
        .iter()
        .map(|f| (f.name.clone(), format!("{:?}", f.value)))
        .collect()
}

/// A parsed definition's fields as (name, the format its Rust type must have).
fn msg_fields(def: &schema::MsgDef) -> Vec<(String, String)> {
    def.fields
        .iter()
        .map(|f| (f.name.clone(), format!("{:?}", expected(&f.base, f.array))))
        .collect()
}

fn short(full: &str) -> &str {
    full.rsplit('/').next().unwrap()
}

fn expected(base: &Base, array: Array) -> Format {
    let element = match base {
        Base::Message(m) => Format::TypeName(short(m).to_string()),
        Base::Primitive(p) => match p.as_str() {
            "bool" => Format::Bool,
            "byte" | "uint8" | "char" => Format::U8,
            "int8" => Format::I8,
            "int16" => Format::I16,
            "uint16" => Format::U16,
            "int32" => Format::I32,
            "uint32" => Format::U32,
            "int64" => Format::I64,
            "uint64" => Format::U64,
            "float32" => Format::F32,
            "float64" => Format::F64,
            "string" => Format::Str,
            other => panic!("no Rust mapping for {other}"),
        },
    };
    match array {
        Array::Single => element,
        Array::Sequence => Format::Seq(Box::new(element)),
        Array::Fixed(size) => Format::TupleArray {
            content: Box::new(element),
            size,
        },
    }
}

#[test]
fn every_rust_message_matches_its_msg_file() {
    let reg = registry();
    let mut checked = 0;
    for full in schema::known() {
        let def = schema::definition(full).unwrap();
        let Some(ContainerFormat::Struct(fields)) = reg.get(short(full)) else {
            panic!("{full} has no Rust struct {}", short(full));
        };
        let (rust, msg) = (rust_fields(fields), msg_fields(&def));
        assert_eq!(
            rust, msg,
            "{full}: the Rust type (left) drifted from the .msg"
        );
        checked += 1;
    }
    assert_eq!(checked, reg.len(), "a Rust message has no .msg definition");
}

#[test]
fn the_behaviour_action_matches_its_action_file() {
    let mut t = Tracer::new(TracerConfig::default());
    t.trace_simple_type::<BehaveGoal>().unwrap();
    t.trace_simple_type::<BehaveResult>().unwrap();
    t.trace_simple_type::<BehaveFeedback>().unwrap();
    let reg = t.registry().unwrap();
    let text = include_str!("../../msg/action/Behave.action");
    let parts: Vec<&str> = text.split("\n---\n").collect();
    assert_eq!(parts.len(), 3, "goal, result, feedback");
    for (part, rust) in parts
        .iter()
        .zip(["BehaveGoal", "BehaveResult", "BehaveFeedback"])
    {
        let def = schema::parse("mini_decision_msgs/action/Behave", part).unwrap();
        let Some(ContainerFormat::Struct(fields)) = reg.get(rust) else {
            panic!("no struct {rust}");
        };
        assert_eq!(
            rust_fields(fields),
            msg_fields(&def),
            "{rust} drifted from Behave.action"
        );
    }
}

#[test]
fn behaviour_report_statuses_are_the_messages_constants() {
    let statuses = constants("mini_decision_msgs/msg/BehaviourReport");
    let ours = [
        ("STATUS_RUNNING", BehaviourReport::STATUS_RUNNING),
        ("STATUS_FINISHED", BehaviourReport::STATUS_FINISHED),
        ("STATUS_REFUSED", BehaviourReport::STATUS_REFUSED),
        ("STATUS_ABORTED", BehaviourReport::STATUS_ABORTED),
        ("STATUS_CANCELED", BehaviourReport::STATUS_CANCELED),
    ]
    .map(|(n, v)| (n.to_string(), i64::from(v)));
    assert_eq!(statuses, ours);
}

fn constants(full: &str) -> Vec<(String, i64)> {
    schema::definition(full)
        .unwrap()
        .constants
        .into_iter()
        .map(|c| (c.name, c.value.parse().unwrap()))
        .collect()
}

#[test]
fn action_and_process_constants_follow_the_model() {
    // 0 is no action; the model's actions follow from 1, in its order.
    let actions: Vec<(String, i64)> = std::iter::once(("ACTION_NONE".to_string(), 0))
        .chain(Action::ALL.iter().map(|a| {
            (
                format!("ACTION_{}", a.name().to_uppercase()),
                a.index() as i64 + 1,
            )
        }))
        .collect();
    assert_eq!(constants("mini_decision_msgs/msg/ActionCommand"), actions);
    for a in Action::ALL {
        assert_eq!(action_of_code(action_code(a)), Some(a));
    }
    assert_eq!(
        ActionCommand::ACTION_TELL_REMINDER,
        action_code(Action::TellReminder)
    );
    assert_eq!(ActionCommand::ACTION_SLEEP, action_code(Action::Sleep));
    assert_eq!(action_of_code(ActionCommand::ACTION_NONE), None);
    assert_eq!(action_of_code(11), None);
    assert_eq!(ActionCommand::default().action, ActionCommand::ACTION_NONE);

    let processes: Vec<(String, i64)> = Process::ALL
        .iter()
        .map(|p| {
            (
                format!("PROCESS_{}", format!("{p:?}").to_uppercase()),
                p.index() as i64,
            )
        })
        .collect();
    // The enum's CamelCase names, upper-cased without separators, against the
    // .msg's SNAKE_CASE: compare with the underscores removed.
    let msg: Vec<(String, i64)> = constants("mini_decision_msgs/msg/DecisionState")
        .into_iter()
        .map(|(n, v)| {
            (
                format!("PROCESS_{}", n["PROCESS_".len()..].replace('_', "")),
                v,
            )
        })
        .collect();
    assert_eq!(msg, processes);
    assert_eq!(
        DecisionState::PROCESS_ENERGY as usize,
        Process::Energy.index()
    );
}

#[test]
fn touch_agenda_and_diagnostic_constants_match_the_rust_ones() {
    assert_eq!(
        constants("mini_decision_msgs/msg/Touch"),
        [
            ("SENSOR_BELLY".to_string(), i64::from(Touch::SENSOR_BELLY)),
            (
                "SENSOR_LEFT_SHOULDER".into(),
                Touch::SENSOR_LEFT_SHOULDER.into()
            ),
            (
                "SENSOR_RIGHT_SHOULDER".into(),
                Touch::SENSOR_RIGHT_SHOULDER.into()
            ),
        ]
    );
    use mini_decision::model::{AgendaKind, Priority};
    assert_eq!(
        constants("mini_decision_msgs/msg/AgendaEvent"),
        [
            ("KIND_ACTIVITY".to_string(), AgendaKind::Activity as i64),
            ("KIND_REMINDER".into(), AgendaKind::Reminder as i64),
            ("PRIORITY_LOW".into(), Priority::Low as i64),
            ("PRIORITY_MODERATE".into(), Priority::Moderate as i64),
            ("PRIORITY_HIGH".into(), Priority::High as i64),
        ]
    );
    assert_eq!(AgendaEvent::KIND_REMINDER, AgendaKind::Reminder as u8);
    assert_eq!(AgendaEvent::PRIORITY_HIGH, Priority::High as u8);
    assert_eq!(
        constants("diagnostic_msgs/msg/DiagnosticStatus"),
        [
            ("OK".to_string(), i64::from(DiagnosticStatus::OK)),
            ("WARN".into(), DiagnosticStatus::WARN.into()),
            ("ERROR".into(), DiagnosticStatus::ERROR.into()),
            ("STALE".into(), DiagnosticStatus::STALE.into()),
        ]
    );
}
