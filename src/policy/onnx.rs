//! The policy runtime: ONNX policy files run with tract, validated against
//! contract `state11-action10/v1` before anything uses them.

use super::export::{CONTRACT, INPUT, OUTPUT};
use super::{Decision, Policy, Situation};
use crate::model::{Action, Model, OBS_SIZE, Observation};
use anyhow::Context;
use prost::Message;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;
use tract_onnx::pb::{
    self, tensor_proto::DataType, tensor_shape_proto::dimension::Value as Dim, type_proto,
};
use tract_onnx::prelude::{
    Arc, Datum, Framework, InferenceFact, InferenceModelExt, IntoRunnable, TValue, Tensor,
    TractResult, TypedModel, TypedRunnableModel, TypedSimpleState, tvec,
};

const ACTIONS: usize = Action::COUNT;
const CONTRACT_KEY: &str = "mini_decision.contract";
const HASH_KEY: &str = "mini_decision.model_config_sha256";
/// Ticks each decision is meant to run (a policy trained with an action
/// repeat); absent: 1.
const HOLD_KEY: &str = "mini_decision.hold_steps";
const SWITCH_KEY: &str = "mini_decision.switch_cost";

/// Why a policy file cannot be used. The message names the file.
#[derive(Debug, thiserror::Error)]
#[error("policy {origin}: {problem}")]
pub struct PolicyError {
    pub origin: String,
    pub problem: String,
}

/// A validated ONNX policy, ready to run.
pub struct OnnxPolicy {
    origin: String,
    id: String,
    metadata: BTreeMap<String, String>,
    hold_steps: u32,
    switch_cost: f32,
    /// One state, spawned once: the tick's inference then allocates no
    /// plan state (a fresh one per call cost more than the arithmetic).
    /// Only the batch-1 plan is built: nothing here runs batches, and a
    /// second plan kept its own packed weights and plan (the export test
    /// runs the batched graph through tract directly).
    single: Mutex<TypedSimpleState>,
    faults: u64,
}

impl std::fmt::Debug for OnnxPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnnxPolicy")
            .field("origin", &self.origin)
            .field("id", &self.id)
            .finish()
    }
}

/// States every policy must answer with finite values: the ideal state,
/// every motivation at its maximum, and a busy mixed one.
pub fn probe_states() -> Vec<(&'static str, Observation)> {
    vec![
        ("ideal", [0.0; OBS_SIZE]),
        (
            "all needs at 100, dark, alone",
            [
                100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 0.0, 0.0, 0.0, 0.0,
            ],
        ),
        (
            "sleepy in the dark",
            [80.0, 10.0, 10.0, 5.0, 5.0, 0.0, 20.0, 0.0, 0.0, 0.0, 0.0],
        ),
        (
            "bored, user present",
            [5.0, 70.0, 20.0, 30.0, 10.0, 5.0, 10.0, 1.0, 1.0, 0.0, 0.0],
        ),
        (
            "bored, alone",
            [5.0, 70.0, 20.0, 30.0, 10.0, 5.0, 10.0, 1.0, 0.0, 0.0, 0.0],
        ),
        (
            "reminder pending, user present",
            [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 1.0, 1.0, 2.0, 3.0],
        ),
        (
            "tired",
            [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 60.0, 1.0, 0.0, 0.0, 0.0],
        ),
    ]
}

fn check_io(v: &pb::ValueInfoProto, want_name: &str, width: usize) -> Result<(), String> {
    if v.name != want_name {
        return Err(format!("expected {want_name:?}, found {:?}", v.name));
    }
    let Some(type_proto::Value::TensorType(t)) = v.r#type.as_ref().and_then(|t| t.value.as_ref())
    else {
        return Err(format!("{want_name} is not a tensor"));
    };
    if t.elem_type != DataType::Float as i32 {
        return Err(format!(
            "{want_name} must be float32, found element type {}",
            t.elem_type
        ));
    }
    let dims: Vec<Option<i64>> = t
        .shape
        .as_ref()
        .map(|s| {
            s.dim
                .iter()
                .map(|d| match d.value {
                    Some(Dim::DimValue(v)) => Some(v),
                    _ => None,
                })
                .collect()
        })
        .unwrap_or_default();
    match dims.as_slice() {
        [_, Some(w)] if *w == width as i64 => Ok(()),
        [_, None] => Ok(()),
        other => Err(format!(
            "{want_name} must have shape [N, {width}], found {}",
            format_dims(other)
        )),
    }
}

fn format_dims(d: &[Option<i64>]) -> String {
    let parts: Vec<String> = d
        .iter()
        .map(|x| x.map_or("?".into(), |v| v.to_string()))
        .collect();
    format!("[{}]", parts.join(", "))
}

/// Tract's optimised batch-1 model of a policy graph, as tract makes it.
fn optimised_model(proto: &pb::ModelProto) -> TractResult<TypedModel> {
    let parsed = tract_onnx::onnx()
        .model_for_proto_model(proto)
        .context("tract cannot load the graph")?;
    parsed
        .with_input_fact(
            0,
            InferenceFact::dt_shape(f32::datum_type(), tvec!(1, OBS_SIZE)),
        )?
        .into_optimized()
        .context("tract cannot optimise the graph")
}

/// The batch-1 plan a policy runs: tract's optimised model, as tract runs it.
pub fn single_state_plan(proto: &pb::ModelProto) -> TractResult<Arc<TypedRunnableModel>> {
    optimised_model(proto)?
        .into_runnable()
        .context("tract cannot run the graph")
}

impl OnnxPolicy {
    pub fn load(path: &Path) -> Result<Self, PolicyError> {
        let origin = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| PolicyError {
            origin: origin.clone(),
            problem: format!("cannot read: {e}"),
        })?;
        Self::from_bytes(&bytes, &origin)
    }

    pub fn from_bytes(bytes: &[u8], origin: &str) -> Result<Self, PolicyError> {
        let fail = |problem: String| PolicyError {
            origin: origin.to_string(),
            problem,
        };
        if bytes.is_empty() {
            return Err(fail("the file is empty".into()));
        }
        let mut proto =
            pb::ModelProto::decode(bytes).map_err(|e| fail(format!("not an ONNX model ({e})")))?;
        let metadata: BTreeMap<String, String> = proto
            .metadata_props
            .iter()
            .map(|p| (p.key.clone(), p.value.clone()))
            .collect();
        match metadata.get(CONTRACT_KEY) {
            Some(c) if c == CONTRACT => {}
            Some(c) => {
                return Err(fail(format!(
                    "contract {c:?}, this program runs {CONTRACT:?}"
                )));
            }
            None => {
                return Err(fail(format!(
                    "no {CONTRACT_KEY} metadata: not a mini-decision policy ({CONTRACT})"
                )));
            }
        }
        // Optional numbers: absent, the default; present, in range or refused.
        fn number<T: std::str::FromStr + PartialOrd>(
            metadata: &BTreeMap<String, String>,
            key: &str,
            default: T,
            range: std::ops::RangeInclusive<T>,
            what: &str,
        ) -> Result<T, String> {
            match metadata.get(key) {
                None => Ok(default),
                Some(v) => v
                    .parse::<T>()
                    .ok()
                    .filter(|x| range.contains(x))
                    .ok_or_else(|| format!("{key} is {v:?}, not {what}")),
            }
        }
        let hold_steps =
            number(&metadata, HOLD_KEY, 1, 1..=100, "a count of 1 to 100").map_err(fail)?;
        let switch_cost = number(
            &metadata,
            SWITCH_KEY,
            0.0,
            0.0..=1000.0,
            "a cost of 0 to 1000",
        )
        .map_err(fail)?;
        let graph = proto
            .graph
            .as_ref()
            .ok_or_else(|| fail("the model has no graph".into()))?;
        let initialisers: Vec<&str> = graph.initializer.iter().map(|t| t.name.as_str()).collect();
        let inputs: Vec<&pb::ValueInfoProto> = graph
            .input
            .iter()
            .filter(|i| !initialisers.contains(&i.name.as_str()))
            .collect();
        let [input] = inputs.as_slice() else {
            return Err(fail(format!(
                "needs exactly one input ({INPUT}), found {}",
                inputs.len()
            )));
        };
        check_io(input, INPUT, OBS_SIZE).map_err(|e| fail(format!("input: {e}")))?;
        let [output] = graph.output.as_slice() else {
            return Err(fail(format!(
                "needs exactly one output ({OUTPUT}), found {}",
                graph.output.len()
            )));
        };
        check_io(output, OUTPUT, ACTIONS).map_err(|e| fail(format!("output: {e}")))?;

        // Intermediate shapes are optional hints, and PyTorch's exporter
        // writes them with its symbolic batch ("N"), which tract will not
        // unify with the single-state plan's batch of 1: drop them, tract
        // infers every shape from the input anyway.
        if let Some(g) = proto.graph.as_mut() {
            g.value_info.clear();
        }
        // tract panics on some malformed graphs (a missing node input, found
        // by tests/it/fuzz.rs) where it would better refuse them: a file is
        // refused all the same, and the node keeps its policy.
        let built = std::panic::catch_unwind(|| single_state_plan(&proto).and_then(|p| p.spawn()));
        let plan = match built {
            Ok(plan) => plan.map_err(|e| fail(format!("{e:#}")))?,
            Err(panic) => {
                let why = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "no message".into());
                return Err(fail(format!("tract could not build the graph ({why})")));
            }
        };
        let policy = OnnxPolicy {
            id: Sha256::digest(bytes)
                .iter()
                .take(6)
                .map(|b| format!("{b:02x}"))
                .collect(),
            origin: origin.to_string(),
            metadata,
            hold_steps,
            switch_cost,
            single: Mutex::new(plan),
            faults: 0,
        };
        for (name, state) in probe_states() {
            let v = policy
                .action_values(&state)
                .map_err(|e| fail(format!("probe state {name:?}: {}", e.problem)))?;
            if v.iter().any(|x| !x.is_finite()) {
                return Err(fail(format!(
                    "probe state {name:?} gives non-finite action values {v:?}"
                )));
            }
        }
        Ok(policy)
    }

    /// First 12 hex digits of the file's SHA-256: names the policy in logs.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// The algorithm that trained it, from the file's metadata.
    pub fn algorithm(&self) -> Option<&str> {
        self.metadata
            .get("mini_decision.algorithm")
            .map(String::as_str)
    }

    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// `mini_decision.*` and other metadata properties.
    pub fn metadata(&self) -> &BTreeMap<String, String> {
        &self.metadata
    }

    /// A warning when the policy was trained against another model
    /// configuration than `model`'s.
    pub fn model_mismatch(&self, model: &Model) -> Option<String> {
        match self.metadata.get(HASH_KEY) {
            Some(h) if h == model.config_sha256() => None,
            Some(h) => Some(format!(
                "policy {} was trained against model configuration {h}, this model is {}",
                self.origin,
                model.config_sha256()
            )),
            None => Some(format!(
                "policy {} does not record its model configuration",
                self.origin
            )),
        }
    }

    /// Inference failures and non-finite outputs met by [`Policy::act`].
    pub fn faults(&self) -> u64 {
        self.faults
    }

    pub fn action_values(&self, obs: &Observation) -> Result<[f32; ACTIONS], PolicyError> {
        let fail = |problem: String| PolicyError {
            origin: self.origin.clone(),
            problem,
        };
        let mut state = self
            .single
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        // One allocation for the input, none for the output, on the tick's path.
        let input = Tensor::from_shape(&[1, OBS_SIZE], obs)
            .map_err(|e| fail(format!("bad input: {e:#}")))?;
        let out = state
            .run(tvec!(TValue::from(input)))
            .map_err(|e| fail(format!("inference failed: {e:#}")))?;
        if out[0].shape() != [1, ACTIONS] {
            return Err(fail(format!(
                "output shape {:?}, expected [1, {ACTIONS}]",
                out[0].shape()
            )));
        }
        let values = out[0]
            .try_as_plain_ram()
            .and_then(|v| v.as_slice::<f32>())
            .map_err(|e| fail(format!("output: {e:#}")))?;
        let mut v = [0.0; ACTIONS];
        v.copy_from_slice(values);
        Ok(v)
    }
}

impl Policy for OnnxPolicy {
    fn name(&self) -> &str {
        &self.id
    }

    fn hold_steps(&self) -> u32 {
        self.hold_steps
    }

    fn switch_cost(&self) -> f32 {
        self.switch_cost
    }

    /// The greedy action of the file's values. Non-finite values (which
    /// validation makes unlikely) are returned as they are, for the caller
    /// to refuse; they and failed inferences count as faults.
    fn decide(&mut self, situation: Situation<'_>) -> Result<Decision, PolicyError> {
        let values = self.action_values(situation.observation);
        match values {
            Ok(v) if v.iter().all(|x| x.is_finite()) => {}
            _ => self.faults += 1,
        }
        let v = values?;
        Ok(Decision {
            action: Action::ALL[super::greedy(&v)],
            values: Some(v),
        })
    }
}

/// The shipped default, Rainbow trained to commit (a switching cost,
/// decision 0033), embedded so that `sim` runs anywhere (see
/// models/README.md).
pub const DEFAULT_POLICY: &[u8] = include_bytes!("../../models/rainbow-committed.onnx");
pub const DEFAULT_POLICY_NAME: &str = "embedded models/rainbow-committed.onnx";

impl OnnxPolicy {
    /// The embedded default policy.
    pub fn shipped() -> Result<Self, PolicyError> {
        Self::from_bytes(DEFAULT_POLICY, DEFAULT_POLICY_NAME)
    }
}
