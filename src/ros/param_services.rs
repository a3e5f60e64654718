//! The node's parameters as ROS 2 parameter services serve them: declared
//! from the config, each set validated (a policy file loaded and checked)
//! before it is accepted, and handed to the run loop as a [`Change`].

use crate::policy::onnx::OnnxPolicy;
use crate::ros::params::NodeConfig;
use anyhow::Context as _;
use ros2_client::{NodeOptions, ParameterValue};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::mpsc;

/// Parameters that only take effect at start.
const READ_ONLY: &[&str] = &[
    "models_dir",
    "model_config",
    "state_file",
    "autostart",
    "behaviour_action",
    "remote_control",
];

/// Why a request to change the node is refused with `remote_control` off.
pub const CLOSED: &str =
    "remote control is closed on this robot (remote_control: false): restart the node to change it";

/// A parameter that takes effect at start only: a live set is refused.
pub fn is_read_only(name: &str) -> bool {
    READ_ONLY.contains(&name) || name.starts_with("topics.")
}

/// A change from the parameter services, applied by the loop between ticks.
pub enum Change {
    /// A new active policy, and the `policy_path` it replaces (for a
    /// rollback).
    Policy {
        policy: Box<OnnxPolicy>,
        previous_path: String,
    },
    Shadow(Option<Box<OnnxPolicy>>),
    /// Any other live parameter: the loop re-reads the shared config.
    Config,
}

/// Reads and validates a policy file named by the `policy_path` parameters:
/// empty means the embedded policy; anything else must lie under
/// `models_dir`.
pub fn load_policy(cfg: &NodeConfig, path: &str) -> anyhow::Result<OnnxPolicy> {
    if path.is_empty() {
        return Ok(OnnxPolicy::shipped()?);
    }
    let dir = Path::new(&cfg.models_dir);
    let file = if Path::new(path).is_absolute() {
        PathBuf::from(path)
    } else {
        dir.join(path)
    };
    let dir_abs = dir
        .canonicalize()
        .with_context(|| format!("models_dir {}", dir.display()))?;
    let file_abs = file
        .canonicalize()
        .with_context(|| format!("policy {}", file.display()))?;
    anyhow::ensure!(
        file_abs.starts_with(&dir_abs),
        "policy {}: only files under models_dir {} are accepted",
        file.display(),
        dir_abs.display()
    );
    // A swap loads on the node's thread, between ticks: a file far larger
    // than any policy of the contract would stall the ticks while tract
    // optimises it.
    let size = std::fs::metadata(&file_abs)
        .with_context(|| format!("policy {}", file.display()))?
        .len();
    anyhow::ensure!(
        size <= MAX_POLICY_BYTES,
        "policy {}: {size} bytes, more than the {MAX_POLICY_BYTES} a policy file may have \
         (the shipped Rainbow policy has under 0.5 MB)",
        file.display()
    );
    Ok(OnnxPolicy::load(&file_abs)?)
}

/// The largest policy file the node loads (16 MiB; the shipped Rainbow
/// policy is 0.47 MB).
pub const MAX_POLICY_BYTES: u64 = 16 << 20;

/// Node options that declare every parameter of `shared` and validate each
/// set; accepted changes go to `changes`. Read-only parameters are refused
/// only once `running` is set (declaration validates the initial values).
/// While `restoring` is set, a `policy_path` set only records the value: the
/// loop itself has put the previous policy back (a rollback).
pub fn declare(
    shared: &Arc<Mutex<NodeConfig>>,
    changes: mpsc::UnboundedSender<Change>,
    running: &Arc<AtomicBool>,
    restoring: &Arc<AtomicBool>,
) -> NodeOptions {
    let cfg = shared.lock().expect("config lock").clone();
    // The services are the node's own (`services`), in the middleware's
    // request/reply mapping; the store, its validation and the parameter
    // events stay ros2-client's.
    let mut options = NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(false);
    for (name, value) in cfg.flat() {
        options = options.declare_parameter(&name, to_param(&value));
    }
    let (validate_cfg, set_cfg) = (shared.clone(), shared.clone());
    let (is_running, set_running) = (running.clone(), running.clone());
    let restoring = restoring.clone();
    options
        .parameter_validator(Box::new(move |name, value| {
            let started = is_running.load(Ordering::SeqCst);
            if started && !validate_cfg.lock().expect("config lock").remote_control {
                return Err(CLOSED.to_string());
            }
            if started && is_read_only(name) {
                return Err(format!(
                    "{name} is read at start only; restart the node to change it"
                ));
            }
            let cfg = validate_cfg.lock().expect("config lock");
            with_param(&cfg, name, value).map(|_| ())
        }))
        .parameter_set_action(Box::new(move |name, value| {
            if !set_running.load(Ordering::SeqCst) {
                return Ok(()); // the declared initial values
            }
            let mut cfg = set_cfg.lock().expect("config lock");
            let next = with_param(&cfg, name, value)?;
            if name == "policy_path" && restoring.load(Ordering::SeqCst) {
                *cfg = next;
                return Ok(());
            }
            // Load (and so validate) a policy here: a refusal keeps both the
            // parameter and the running policy as they were.
            let load = |path: &str| load_policy(&next, path).map_err(|e| format!("{e:#}"));
            let change = match name {
                "policy_path" => Change::Policy {
                    policy: Box::new(load(&next.policy_path)?),
                    previous_path: cfg.policy_path.clone(),
                },
                "shadow_policy_path" if next.shadow_policy_path.is_empty() => Change::Shadow(None),
                "shadow_policy_path" => {
                    Change::Shadow(Some(Box::new(load(&next.shadow_policy_path)?)))
                }
                _ => Change::Config,
            };
            *cfg = next;
            changes
                .send(change)
                .map_err(|_| "the node is shutting down".to_string())
        }))
}

fn to_param(v: &yaml_serde::Value) -> ParameterValue {
    match v {
        yaml_serde::Value::Bool(b) => ParameterValue::Boolean(*b),
        yaml_serde::Value::Number(n) if n.is_i64() => {
            ParameterValue::Integer(n.as_i64().unwrap_or(0))
        }
        yaml_serde::Value::Number(n) => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        yaml_serde::Value::String(s) => ParameterValue::String(s.clone()),
        _ => ParameterValue::NotSet,
    }
}

fn to_yaml(v: &ParameterValue) -> Option<yaml_serde::Value> {
    Some(match v {
        ParameterValue::Boolean(b) => (*b).into(),
        ParameterValue::Integer(i) => (*i).into(),
        ParameterValue::Double(d) => (*d).into(),
        ParameterValue::String(s) => s.clone().into(),
        _ => return None,
    })
}

/// `cfg` with one parameter changed, validated.
fn with_param(cfg: &NodeConfig, name: &str, value: &ParameterValue) -> Result<NodeConfig, String> {
    let v = to_yaml(value).ok_or_else(|| format!("{name}: unsupported value type"))?;
    cfg.with_param(name, v).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policy_files_are_sandboxed_and_bounded() {
        let dir = std::env::temp_dir().join(format!("mini-policies-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cfg = NodeConfig {
            models_dir: dir.display().to_string(),
            ..NodeConfig::default()
        };
        std::fs::copy("models/ddqn.onnx", dir.join("ddqn.onnx")).unwrap();
        assert!(load_policy(&cfg, "ddqn.onnx").is_ok());
        let huge = std::fs::File::create(dir.join("huge.onnx")).unwrap();
        huge.set_len(MAX_POLICY_BYTES + 1).unwrap(); // sparse: no disk used
        let err = format!("{:#}", load_policy(&cfg, "huge.onnx").unwrap_err());
        assert!(err.contains("more than the 16777216"), "{err}");
        let outside = concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml");
        let err = format!("{:#}", load_policy(&cfg, outside).unwrap_err());
        assert!(err.contains("only files under models_dir"), "{err}");
        let err = format!("{:#}", load_policy(&cfg, "missing.onnx").unwrap_err());
        assert!(err.contains("missing.onnx"), "{err}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
