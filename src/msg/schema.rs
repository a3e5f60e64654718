//! ROS 2 `.msg` definitions: the texts the node's types follow (ours from
//! `msg/msg/`, the standard ones as Humble and Jazzy ship them), a parser,
//! and the dependency-expanded schema text that rosbag2 stores in MCAP files.
//!
//! The standard texts under `schemas/` were compared field by field with
//! their upstream sources on 2026-12-14 (common_interfaces 4.2.4 and
//! rcl_interfaces 1.2.1, Humble's; vision_msgs 4.1.1): the same fields, in
//! the same order, with the same types.

use std::collections::BTreeSet;
use std::fmt;

/// Every message definition the project knows, by full name.
const TEXTS: &[(&str, &str)] = &[
    (
        "mini_decision_msgs/msg/Touch",
        include_str!("../../msg/msg/Touch.msg"),
    ),
    (
        "mini_decision_msgs/msg/AgendaEvent",
        include_str!("../../msg/msg/AgendaEvent.msg"),
    ),
    (
        "mini_decision_msgs/msg/ActionCommand",
        include_str!("../../msg/msg/ActionCommand.msg"),
    ),
    (
        "mini_decision_msgs/msg/DecisionState",
        include_str!("../../msg/msg/DecisionState.msg"),
    ),
    (
        "mini_decision_msgs/msg/BehaviourReport",
        include_str!("../../msg/msg/BehaviourReport.msg"),
    ),
    (
        "std_msgs/msg/String",
        include_str!("schemas/std_msgs/msg/String.msg"),
    ),
    (
        "builtin_interfaces/msg/Time",
        include_str!("schemas/builtin_interfaces/msg/Time.msg"),
    ),
    (
        "std_msgs/msg/Header",
        include_str!("schemas/std_msgs/msg/Header.msg"),
    ),
    (
        "sensor_msgs/msg/Illuminance",
        include_str!("schemas/sensor_msgs/msg/Illuminance.msg"),
    ),
    (
        "vision_msgs/msg/Detection2DArray",
        include_str!("schemas/vision_msgs/msg/Detection2DArray.msg"),
    ),
    (
        "vision_msgs/msg/Detection2D",
        include_str!("schemas/vision_msgs/msg/Detection2D.msg"),
    ),
    (
        "vision_msgs/msg/ObjectHypothesisWithPose",
        include_str!("schemas/vision_msgs/msg/ObjectHypothesisWithPose.msg"),
    ),
    (
        "vision_msgs/msg/ObjectHypothesis",
        include_str!("schemas/vision_msgs/msg/ObjectHypothesis.msg"),
    ),
    (
        "vision_msgs/msg/BoundingBox2D",
        include_str!("schemas/vision_msgs/msg/BoundingBox2D.msg"),
    ),
    (
        "vision_msgs/msg/Pose2D",
        include_str!("schemas/vision_msgs/msg/Pose2D.msg"),
    ),
    (
        "vision_msgs/msg/Point2D",
        include_str!("schemas/vision_msgs/msg/Point2D.msg"),
    ),
    (
        "geometry_msgs/msg/PoseWithCovariance",
        include_str!("schemas/geometry_msgs/msg/PoseWithCovariance.msg"),
    ),
    (
        "geometry_msgs/msg/Pose",
        include_str!("schemas/geometry_msgs/msg/Pose.msg"),
    ),
    (
        "geometry_msgs/msg/Point",
        include_str!("schemas/geometry_msgs/msg/Point.msg"),
    ),
    (
        "geometry_msgs/msg/Quaternion",
        include_str!("schemas/geometry_msgs/msg/Quaternion.msg"),
    ),
    (
        "diagnostic_msgs/msg/DiagnosticArray",
        include_str!("schemas/diagnostic_msgs/msg/DiagnosticArray.msg"),
    ),
    (
        "diagnostic_msgs/msg/DiagnosticStatus",
        include_str!("schemas/diagnostic_msgs/msg/DiagnosticStatus.msg"),
    ),
    (
        "diagnostic_msgs/msg/KeyValue",
        include_str!("schemas/diagnostic_msgs/msg/KeyValue.msg"),
    ),
];

/// The names of all known definitions.
pub fn known() -> impl Iterator<Item = &'static str> {
    TEXTS.iter().map(|(n, _)| *n)
}

/// The `.msg` text of a known type (`pkg/msg/Type`).
pub fn text(full_name: &str) -> Option<&'static str> {
    TEXTS.iter().find(|(n, _)| *n == full_name).map(|(_, t)| *t)
}

/// The element type of a field.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Base {
    /// `bool`, `byte`, `char`, `float32/64`, `int8..64`, `uint8..64`,
    /// `string`, `wstring` (bounds on strings are dropped).
    Primitive(String),
    /// Another message, by full name `pkg/msg/Type`.
    Message(String),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Array {
    Single,
    Fixed(usize),
    /// `T[]` or `T[<=N]`.
    Sequence,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Field {
    pub name: String,
    pub base: Base,
    pub array: Array,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Constant {
    pub name: String,
    /// The primitive type, as written.
    pub ty: String,
    /// The value, as written.
    pub value: String,
}

/// A parsed `.msg` definition.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MsgDef {
    pub name: String,
    pub fields: Vec<Field>,
    pub constants: Vec<Constant>,
}

#[derive(Debug, thiserror::Error)]
#[error("{type_name}, line {line}: {problem}")]
pub struct SchemaError {
    pub type_name: String,
    pub line: usize,
    pub problem: String,
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

impl fmt::Display for Base {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Base::Primitive(p) | Base::Message(p) => f.write_str(p),
        }
    }
}

/// Parses the text of `full_name` (`pkg/msg/Type`). Types without a package
/// are resolved in the same package, as rosidl does; `Header` alone means
/// `std_msgs/msg/Header`.
pub fn parse(full_name: &str, text: &str) -> Result<MsgDef, SchemaError> {
    let package = full_name.split('/').next().unwrap_or_default();
    let err = |line: usize, problem: String| SchemaError {
        type_name: full_name.to_string(),
        line,
        problem,
    };
    let mut def = MsgDef {
        name: full_name.to_string(),
        fields: Vec::new(),
        constants: Vec::new(),
    };
    for (k, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or_default().trim();
        if line.is_empty() {
            continue;
        }
        let (ty, rest) = line
            .split_once(char::is_whitespace)
            .ok_or_else(|| err(k + 1, format!("`{line}` has a type but no name")))?;
        let rest = rest.trim();
        if let Some((name, value)) = rest.split_once('=') {
            def.constants.push(Constant {
                name: name.trim().to_string(),
                ty: ty.to_string(),
                value: value.trim().to_string(),
            });
            continue;
        }
        // A default value may follow the name.
        let name = rest.split_whitespace().next().unwrap_or_default();
        let (base, array) = match ty.split_once('[') {
            None => (ty, Array::Single),
            Some((b, dim)) => {
                let dim = dim
                    .strip_suffix(']')
                    .ok_or_else(|| err(k + 1, format!("unclosed array in `{ty}`")))?;
                let array = if dim.is_empty() || dim.starts_with("<=") {
                    Array::Sequence
                } else {
                    Array::Fixed(
                        dim.parse()
                            .map_err(|_| err(k + 1, format!("bad array size in `{ty}`")))?,
                    )
                };
                (b, array)
            }
        };
        let base = base.split("<=").next().unwrap_or_default();
        let base = if PRIMITIVES.contains(&base) {
            Base::Primitive(base.to_string())
        } else {
            let full = match base.split_once('/') {
                Some((pkg, t)) => format!("{pkg}/msg/{t}"),
                None if base == "Header" => "std_msgs/msg/Header".to_string(),
                None => format!("{package}/msg/{base}"),
            };
            Base::Message(full)
        };
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(err(k + 1, format!("bad field name `{name}`")));
        }
        def.fields.push(Field {
            name: name.to_string(),
            base,
            array,
        });
    }
    Ok(def)
}

/// Parses a known definition.
pub fn definition(full_name: &str) -> Result<MsgDef, SchemaError> {
    let text = text(full_name).ok_or_else(|| SchemaError {
        type_name: full_name.to_string(),
        line: 0,
        problem: "not a known message type".into(),
    })?;
    parse(full_name, text)
}

/// The schema text rosbag2 stores for `full_name` (`ros2msg` encoding): the
/// root definition, then each dependency once, depth-first, after a line of
/// 80 `=` and `MSG: pkg/Type`.
pub fn rosbag2_schema(full_name: &str) -> Result<String, SchemaError> {
    fn visit(
        name: &str,
        seen: &mut BTreeSet<String>,
        out: &mut String,
        root: bool,
    ) -> Result<(), SchemaError> {
        let def = definition(name)?;
        if !root {
            let short = name.replacen("/msg/", "/", 1);
            out.push('\n');
            out.push_str(&"=".repeat(80));
            out.push_str(&format!("\nMSG: {short}\n"));
        }
        out.push_str(text(name).unwrap_or_default());
        for f in &def.fields {
            if let Base::Message(dep) = &f.base
                && seen.insert(dep.clone())
            {
                visit(dep, seen, out, false)?;
            }
        }
        Ok(())
    }
    let mut seen = BTreeSet::from([full_name.to_string()]);
    let mut out = String::new();
    visit(full_name, &mut seen, &mut out, true)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_known_text_parses_and_its_dependencies_are_known() {
        for name in known() {
            let def = definition(name).unwrap();
            for f in &def.fields {
                if let Base::Message(dep) = &f.base {
                    assert!(text(dep).is_some(), "{name}.{} needs {dep}", f.name);
                }
            }
        }
    }

    #[test]
    fn parses_arrays_defaults_constants_and_bounds() {
        let d = parse(
            "p/msg/T",
            "uint8 A=3 # c\nfloat64[36] cov\nstring<=8[] names\nfloat64 w 1\nHeader h\nOther o\n",
        )
        .unwrap();
        assert_eq!(d.constants[0].name, "A");
        assert_eq!(d.constants[0].value, "3");
        assert_eq!(d.fields[0].array, Array::Fixed(36));
        assert_eq!(d.fields[1].base, Base::Primitive("string".into()));
        assert_eq!(d.fields[1].array, Array::Sequence);
        assert_eq!(d.fields[2].name, "w");
        assert_eq!(
            d.fields[3].base,
            Base::Message("std_msgs/msg/Header".into())
        );
        assert_eq!(d.fields[4].base, Base::Message("p/msg/Other".into()));
    }

    #[test]
    fn rejects_a_field_without_a_name() {
        let e = parse("p/msg/T", "uint8 ok\nfloat64\n").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.to_string().contains("p/msg/T, line 2"), "{e}");
    }

    #[test]
    fn rosbag2_schema_lists_each_dependency_once() {
        let s = rosbag2_schema("vision_msgs/msg/Detection2DArray").unwrap();
        assert!(s.starts_with(text("vision_msgs/msg/Detection2DArray").unwrap()));
        assert_eq!(s.matches("\nMSG: std_msgs/Header\n").count(), 1);
        assert_eq!(s.matches("\nMSG: builtin_interfaces/Time\n").count(), 1);
        assert!(s.contains("\nMSG: geometry_msgs/Quaternion\n"));
        assert!(!s.contains("MSG: vision_msgs/Detection2DArray"));
        assert!(s.contains(&format!(
            "\n{}\nMSG: vision_msgs/Detection2D\n",
            "=".repeat(80)
        )));
    }
}
