//! The node's ROS 2 parameters: defaults, a ROS 2 parameters file
//! (`config/node.yaml`: `mini_decision: ros__parameters: ...`) and `-p`
//! overrides, in that order, checked before the node starts.

use crate::config::MAX_CONFIG_BYTES;
use crate::decision::InputConfig;
use crate::model::Action;
use crate::msg::Topics;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Duration;
use yaml_serde::{Mapping, Value};

/// Every parameter of the node. Names are the ROS parameter names
/// (`topics.faces` for the nested ones).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NodeConfig {
    /// The active policy, relative to `models_dir` or absolute inside it;
    /// empty for the embedded shipped policy.
    pub policy_path: String,
    /// A candidate run beside the active policy, never acting; empty for none.
    pub shadow_policy_path: String,
    /// Policy files are accepted only from under this directory.
    pub models_dir: String,
    /// Model configuration file; empty for the embedded `config/model.yaml`.
    pub model_config: String,
    pub tick_period_s: f64,
    /// Inference slower than this falls back to the heuristic for the tick.
    pub inference_deadline_ms: f64,
    pub face_score_threshold: f64,
    pub face_timeout_s: f64,
    pub light_timeout_s: f64,
    pub lux_full_scale: f64,
    pub max_future_stamp_s: f64,
    pub agenda_queue_max: i64,
    /// Where the state is saved; empty for `$ROS_HOME/mini_decision/state.json`
    /// (`~/.ros` when `ROS_HOME` is unset).
    pub state_file: String,
    pub save_every_ticks: i64,
    pub diagnostics_period_s: f64,
    /// A live swap is rolled back when more than `policy_max_fallback_rate`
    /// of its first `policy_probation_s` of ticks fall back (0 s: never).
    pub policy_probation_s: f64,
    pub policy_max_fallback_rate: f64,
    /// Tick on `/clock` (ROS time) instead of the wall clock; read at start.
    pub use_sim_time: bool,
    /// Configure and activate at start (no lifecycle manager needed); with
    /// false, wait unconfigured for `ros2 lifecycle set`. Read at start.
    pub autostart: bool,
    /// The behaviour layer's `mini_decision_msgs/action/Behave` server:
    /// commands go to it as goals and the model credits what it reports
    /// ran. Empty: no feedback, each command is credited. Read at start.
    pub behaviour_action: String,
    /// Behaviours this robot cannot run (a broken motor, no speaker): their
    /// action names, comma-separated (`play_alone,talk`). They are never
    /// commanded; decisions are made among the others.
    pub unavailable_behaviours: String,
    /// Whether other programs may change the node: with false, its
    /// parameters are read-only to `set_parameters` and its lifecycle to
    /// `change_state` (each request refused, with the reason). Read at
    /// start, so that nothing outside can open it again.
    pub remote_control: bool,
    pub topics: Topics,
}

impl Default for NodeConfig {
    fn default() -> Self {
        let i = InputConfig::default();
        NodeConfig {
            policy_path: String::new(),
            shadow_policy_path: String::new(),
            models_dir: "models".into(),
            model_config: String::new(),
            tick_period_s: 0.5,
            inference_deadline_ms: 5.0,
            face_score_threshold: i.face_score_threshold,
            face_timeout_s: i.face_timeout_ns as f64 / 1e9,
            light_timeout_s: i.light_timeout_ns as f64 / 1e9,
            lux_full_scale: i.lux_full_scale,
            max_future_stamp_s: i.max_future_ns as f64 / 1e9,
            agenda_queue_max: i.agenda_queue_max as i64,
            state_file: String::new(),
            save_every_ticks: 20,
            diagnostics_period_s: 1.0,
            policy_probation_s: 120.0,
            policy_max_fallback_rate: 0.2,
            use_sim_time: false,
            autostart: true,
            behaviour_action: String::new(),
            remote_control: true,
            unavailable_behaviours: String::new(),
            topics: Topics::default(),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    #[error("parameters file {path}: {problem}")]
    File { path: PathBuf, problem: String },
    #[error("parameter {name}: {problem}")]
    Value { name: String, problem: String },
}

fn secs(s: f64) -> i64 {
    (s * 1e9).round() as i64
}

impl NodeConfig {
    /// Defaults, then each parameters file, then the `-p` overrides.
    pub fn load(
        files: &[PathBuf],
        overrides: &[(String, String)],
        node_fqn: &str,
    ) -> Result<NodeConfig, ParamsError> {
        let mut tree = yaml_serde::to_value(NodeConfig::default()).expect("plain data");
        for path in files {
            let text = crate::config::read_bounded(path, MAX_CONFIG_BYTES).map_err(|e| {
                ParamsError::File {
                    path: path.clone(),
                    problem: e.to_string(),
                }
            })?;
            let params = params_for(&text, node_fqn).map_err(|problem| ParamsError::File {
                path: path.clone(),
                problem,
            })?;
            merge(&mut tree, params);
        }
        for (name, value) in overrides {
            let v: Value = yaml_serde::from_str(value).map_err(|e| ParamsError::Value {
                name: name.clone(),
                problem: format!("`{value}` is not a YAML value: {e}"),
            })?;
            set_dotted(&mut tree, name, v);
        }
        Self::from_tree(tree)
    }

    /// This configuration with one parameter (dotted name) changed, checked
    /// as a file would be.
    pub fn with_param(&self, name: &str, value: Value) -> Result<NodeConfig, ParamsError> {
        let mut tree = yaml_serde::to_value(self).expect("plain data");
        set_dotted(&mut tree, name, value);
        Self::from_tree(tree)
    }

    fn from_tree(tree: Value) -> Result<NodeConfig, ParamsError> {
        check_names_and_types(&tree)?;
        let cfg: NodeConfig = yaml_serde::from_value(tree).map_err(|e| ParamsError::Value {
            name: "(file)".into(),
            problem: e.to_string(),
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    pub fn validate(&self) -> Result<(), ParamsError> {
        let fail = |name: &str, problem: String| {
            Err(ParamsError::Value {
                name: name.into(),
                problem,
            })
        };
        let positive = [
            ("tick_period_s", self.tick_period_s),
            ("inference_deadline_ms", self.inference_deadline_ms),
            ("face_timeout_s", self.face_timeout_s),
            ("light_timeout_s", self.light_timeout_s),
            ("lux_full_scale", self.lux_full_scale),
            ("max_future_stamp_s", self.max_future_stamp_s),
            ("diagnostics_period_s", self.diagnostics_period_s),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return fail(name, format!("must be a positive number, got {v}"));
            }
            // Beyond this a duration overflows, and nothing needs it.
            if v > 1e6 {
                return fail(name, format!("must be at most 1e6, got {v}"));
            }
        }
        if self.tick_period_s < 1e-3 {
            return fail(
                "tick_period_s",
                format!("must be at least 0.001 s, got {}", self.tick_period_s),
            );
        }
        if !(0.0..=1.0).contains(&self.face_score_threshold) {
            return fail(
                "face_score_threshold",
                format!("must be in 0..1, got {}", self.face_score_threshold),
            );
        }
        // Upper bounds: a queue that a flood can grow without end, or saves
        // (two fsyncs each) more often than ten a second, starve the node.
        if !(1..=10_000).contains(&self.agenda_queue_max) {
            return fail(
                "agenda_queue_max",
                format!("must be in 1..10000, got {}", self.agenda_queue_max),
            );
        }
        if !(0.0..=1e6).contains(&self.policy_probation_s) {
            return fail(
                "policy_probation_s",
                format!("must be in 0..1e6, got {}", self.policy_probation_s),
            );
        }
        if !(0.0..=1.0).contains(&self.policy_max_fallback_rate) {
            return fail(
                "policy_max_fallback_rate",
                format!("must be in 0..1, got {}", self.policy_max_fallback_rate),
            );
        }
        if let Err(problem) = parse_behaviours(&self.unavailable_behaviours) {
            return fail("unavailable_behaviours", problem);
        }
        if self.save_every_ticks < 1 {
            return fail("save_every_ticks", "must be at least 1".into());
        }
        if self.save_every_ticks as f64 * self.tick_period_s < 0.1 {
            return fail(
                "save_every_ticks",
                format!(
                    "{} ticks of {} s saves more than ten times a second",
                    self.save_every_ticks, self.tick_period_s
                ),
            );
        }
        Ok(())
    }

    pub fn inputs(&self) -> InputConfig {
        InputConfig {
            face_score_threshold: self.face_score_threshold,
            face_timeout_ns: secs(self.face_timeout_s),
            light_timeout_ns: secs(self.light_timeout_s),
            lux_full_scale: self.lux_full_scale,
            max_future_ns: secs(self.max_future_stamp_s),
            agenda_queue_max: self.agenda_queue_max as usize,
        }
    }

    /// The behaviours named by `unavailable_behaviours` (validated).
    pub fn unavailable(&self) -> Vec<Action> {
        parse_behaviours(&self.unavailable_behaviours).unwrap_or_default()
    }

    pub fn tick_period(&self) -> Duration {
        Duration::from_secs_f64(self.tick_period_s)
    }

    pub fn deadline(&self) -> Duration {
        Duration::from_secs_f64(self.inference_deadline_ms / 1e3)
    }

    pub fn state_path(&self) -> PathBuf {
        if !self.state_file.is_empty() {
            return PathBuf::from(&self.state_file);
        }
        let home = std::env::var_os("ROS_HOME")
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".ros")))
            .unwrap_or_else(|| PathBuf::from(".ros"));
        home.join("mini_decision").join("state.json")
    }

    /// Every parameter as a dotted name and a YAML scalar.
    pub fn flat(&self) -> Vec<(String, Value)> {
        let mut out = Vec::new();
        flatten(
            "",
            &yaml_serde::to_value(self).expect("plain data"),
            &mut out,
        );
        out
    }
}

/// Comma-separated action names; `wait` cannot be unavailable (it asks
/// nothing of the behaviour layer).
fn parse_behaviours(text: &str) -> Result<Vec<Action>, String> {
    let mut out = Vec::new();
    for name in text.split(',').map(str::trim).filter(|n| !n.is_empty()) {
        let a: Action = name
            .parse()
            .map_err(|e: crate::model::UnknownAction| e.to_string())?;
        if a == Action::Wait {
            return Err(
                "wait cannot be unavailable: it asks nothing of the behaviour layer".into(),
            );
        }
        out.push(a);
    }
    Ok(out)
}

/// Every name must be a known parameter with a value of its type (an
/// integer is accepted where a number is expected, as `ros2 param` writes
/// `1` for `1.0`).
fn check_names_and_types(tree: &Value) -> Result<(), ParamsError> {
    let defaults = NodeConfig::default().flat();
    let mut given = Vec::new();
    flatten("", tree, &mut given);
    for (name, v) in given {
        let Some((_, d)) = defaults.iter().find(|(n, _)| *n == name) else {
            return Err(ParamsError::Value {
                name,
                problem: "not a parameter of this node".into(),
            });
        };
        let same = matches!(
            (d, &v),
            (Value::String(_), Value::String(_)) | (Value::Bool(_), Value::Bool(_))
        ) || (d.is_f64() && v.is_number())
            || (d.is_i64() && v.is_i64());
        if !same {
            return Err(ParamsError::Value {
                name,
                problem: format!("expected a value like {d:?}, got {v:?}"),
            });
        }
    }
    Ok(())
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Mapping(m) => {
            for (k, v) in m {
                let k = k.as_str().unwrap_or_default();
                let name = if prefix.is_empty() {
                    k.to_string()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, v, out);
            }
        }
        other => out.push((prefix.to_string(), other.clone())),
    }
}

/// The `ros__parameters` of the section for this node: its fully qualified
/// name, its base name, or the `/**` wildcard, merged in that order of
/// precedence (most specific last).
fn params_for(text: &str, node_fqn: &str) -> Result<Value, String> {
    let doc: Value = yaml_serde::from_str(text).map_err(|e| e.to_string())?;
    let Value::Mapping(top) = doc else {
        return Err("expected a mapping of node names".into());
    };
    let base = node_fqn.rsplit('/').next().unwrap_or(node_fqn);
    let mut out = Value::Mapping(Mapping::new());
    for key in ["/**", base, node_fqn.trim_start_matches('/'), node_fqn] {
        if let Some(section) = top.get(key) {
            let params = section
                .get("ros__parameters")
                .ok_or_else(|| format!("section `{key}` has no `ros__parameters`"))?;
            merge(&mut out, params.clone());
        }
    }
    Ok(out)
}

fn merge(into: &mut Value, from: Value) {
    match (into, from) {
        (Value::Mapping(a), Value::Mapping(b)) => {
            for (k, v) in b {
                // Flat dotted names in files mean the same as nesting.
                if let Some(name) = k.as_str().filter(|n| n.contains('.')) {
                    set_dotted_map(a, name, v);
                    continue;
                }
                match a.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        a.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

fn set_dotted(tree: &mut Value, name: &str, v: Value) {
    if let Value::Mapping(m) = tree {
        set_dotted_map(m, name, v);
    }
}

fn set_dotted_map(m: &mut Mapping, name: &str, v: Value) {
    match name.split_once('.') {
        None => {
            m.insert(Value::from(name), v);
        }
        Some((head, rest)) => {
            let slot = m
                .entry(Value::from(head))
                .or_insert_with(|| Value::Mapping(Mapping::new()));
            set_dotted(slot, rest, v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(text: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!(
            "mini-params-{}-{}.yaml",
            std::process::id(),
            text.len()
        ));
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn the_shipped_file_is_a_valid_parameters_file() {
        let cfg = NodeConfig::load(
            &[PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/config/node.yaml"
            ))],
            &[],
            "/mini_decision",
        )
        .unwrap();
        assert_eq!(cfg, NodeConfig::default());
    }

    #[test]
    fn files_then_overrides_with_wildcards_and_dotted_names() {
        let p = write(
            "/**:\n  ros__parameters:\n    tick_period_s: 1.0\nmini_decision:\n  ros__parameters:\n    face_timeout_s: 2.0\n    topics.faces: /cam/faces\n",
        );
        let cfg = NodeConfig::load(
            std::slice::from_ref(&p),
            &[
                ("tick_period_s".into(), "0.25".into()),
                ("topics.light".into(), "/lux".into()),
            ],
            "/mini_decision",
        )
        .unwrap();
        assert_eq!(cfg.tick_period_s, 0.25);
        assert_eq!(cfg.face_timeout_s, 2.0);
        assert_eq!(cfg.topics.faces, "/cam/faces");
        assert_eq!(cfg.topics.light, "/lux");
        assert!(cfg.flat().iter().any(|(n, _)| n == "topics.agenda"));
        std::fs::remove_file(p).ok();
    }

    /// A device or a huge file named as a parameters file is refused, not
    /// read without end.
    #[test]
    fn a_parameters_file_is_bounded() {
        let e = NodeConfig::load(&[PathBuf::from("/dev/zero")], &[], "/mini_decision")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/dev/zero") && e.contains("not a configuration file"),
            "{e}"
        );
    }

    /// Every `ros2 param dump` holds `use_sim_time`: a file of it, and
    /// `-p use_sim_time:=true`, are taken.
    #[test]
    fn use_sim_time_is_a_parameter() {
        let p = write("/mini_decision:\n  ros__parameters:\n    use_sim_time: false\n");
        let cfg = NodeConfig::load(
            std::slice::from_ref(&p),
            &[("use_sim_time".into(), "true".into())],
            "/mini_decision",
        )
        .unwrap();
        assert!(cfg.use_sim_time);
        let e = NodeConfig::load(
            &[],
            &[("use_sim_time".into(), "2".into())],
            "/mini_decision",
        );
        assert!(e.unwrap_err().to_string().contains("use_sim_time"));
        std::fs::remove_file(p).ok();
    }

    #[test]
    fn wrong_values_and_unknown_names_are_refused_by_name() {
        let e = NodeConfig::load(&[], &[("tick_period_s".into(), "-1".into())], "/n").unwrap_err();
        assert!(e.to_string().contains("tick_period_s"), "{e}");
        for (name, v) in [
            ("tick_period_s", "1e-12"),
            ("diagnostics_period_s", "1e300"),
        ] {
            let e = NodeConfig::load(&[], &[(name.into(), v.into())], "/n").unwrap_err();
            assert!(e.to_string().contains(name), "{e}");
        }
        let e = NodeConfig::load(&[], &[("tick_periodd".into(), "1".into())], "/n").unwrap_err();
        assert!(e.to_string().contains("tick_periodd"), "{e}");
        let e =
            NodeConfig::load(&[], &[("face_timeout_s".into(), "soon".into())], "/n").unwrap_err();
        assert!(e.to_string().contains("face_timeout_s"), "{e}");
        let p = write("mini_decision:\n  tick_period_s: 1\n");
        let e = NodeConfig::load(std::slice::from_ref(&p), &[], "/mini_decision").unwrap_err();
        assert!(e.to_string().contains("ros__parameters"), "{e}");
        std::fs::remove_file(p).ok();
    }

    #[test]
    fn parameters_that_could_starve_the_node_are_bounded() {
        let base = NodeConfig::default();
        let refused = |name: &str, v: yaml_serde::Value| {
            let e = base.with_param(name, v).unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        };
        refused("agenda_queue_max", 1_000_000.into());
        refused("agenda_queue_max", 0.into());
        refused("tick_period_s", 1e-4.into());
        refused("tick_period_s", 1e7.into());
        refused("policy_probation_s", (-1.0).into());
        refused("policy_max_fallback_rate", 1.5.into());
        refused("unavailable_behaviours", "play_alone,fly".into());
        refused("unavailable_behaviours", "wait".into());
        let broken = base
            .with_param("unavailable_behaviours", " play_alone, talk ,".into())
            .unwrap();
        assert_eq!(broken.unavailable(), [Action::PlayAlone, Action::Talk]);
        assert!(base.with_param("policy_probation_s", 0.0.into()).is_ok());
        // At the default 0.5 s, every tick is fine; at 1 ms, one in 100.
        assert!(base.with_param("save_every_ticks", 1.into()).is_ok());
        assert!(base.with_param("tick_period_s", 0.001.into()).is_err());
        let rare = base.with_param("save_every_ticks", 100.into()).unwrap();
        let fast = rare.with_param("tick_period_s", 0.001.into()).unwrap();
        assert!(fast.with_param("save_every_ticks", 10.into()).is_err());
    }
}
