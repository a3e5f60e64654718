//! `mini_decision_gym._core`: the Rust environment (model + simulated world)
//! behind the Python package. The Gymnasium classes live in Python
//! (`mini_decision_gym/env.py`, `vector.py`) and call these.

use mini_decision::env::{Env, EnvOptions, EpisodeSummary, Step, VecEnv, VecStep};
use mini_decision::model::{Action, ConfigError, Model, ModelConfig, OBS_SIZE, Process};
use mini_decision::world::SimConfig;
use mini_decision::world::sim::Init;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyMapping};
use std::path::PathBuf;
use std::sync::Arc;

/// A configuration error: unreadable file → `OSError`, anything else (bad
/// YAML, unknown key, out-of-range value) → `ValueError`, with the same
/// message the command line prints.
fn config_err(e: ConfigError) -> PyErr {
    match &e {
        ConfigError::Read { source, .. } => PyOSError::new_err(format!("{e}: {source}")),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// The text and origin of a configuration given as a path or a mapping.
/// A mapping goes through JSON (which YAML reads) and then the very parser
/// and validation that files go through.
fn config_source(what: &str, obj: &Bound<'_, PyAny>) -> PyResult<(String, String)> {
    let py = obj.py();
    if obj.cast::<PyMapping>().is_ok() || obj.cast::<PyDict>().is_ok() {
        let text: String = py
            .import("json")?
            .call_method1("dumps", (obj,))
            .map_err(|e| PyTypeError::new_err(format!("{what}: the dict is not plain data: {e}")))?
            .extract()?;
        return Ok((text, format!("{what} dict")));
    }
    let fspath = py.import("os")?.getattr("fspath")?;
    let path: PathBuf = fspath
        .call1((obj,))
        .and_then(|p| p.extract())
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "{what} must be a path (str or os.PathLike), a dict or None, got {}",
                obj.get_type()
                    .name()
                    .map_or_else(|_| "?".into(), |n| n.to_string())
            ))
        })?;
    let text = std::fs::read_to_string(&path).map_err(|source| {
        config_err(ConfigError::Read {
            path: path.display().to_string(),
            source,
        })
    })?;
    Ok((text, path.display().to_string()))
}

/// The model and world configurations, parsed and validated once and
/// shared by every environment made from them.
#[pyclass(module = "mini_decision_gym._core", name = "Config", frozen)]
struct PyConfig {
    model: Arc<Model>,
    sim: SimConfig,
}

#[pymethods]
impl PyConfig {
    #[new]
    #[pyo3(signature = (model = None, sim = None))]
    fn new(model: Option<&Bound<'_, PyAny>>, sim: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let model = match model.filter(|m| !m.is_none()) {
            None => Model::default(),
            Some(m) => {
                let (text, origin) = config_source("model", m)?;
                Model::new(ModelConfig::from_yaml(&text, &origin).map_err(config_err)?)
            }
        };
        let sim = match sim.filter(|s| !s.is_none()) {
            // The shipped world, validated against this model (its light
            // intensities must sit on the right side of the dark threshold).
            None => SimConfig::from_yaml(
                mini_decision::world::sim::DEFAULT_SIM_YAML,
                "embedded config/sim.yaml",
                &model,
            )
            .map_err(config_err)?,
            Some(s) => {
                let (text, origin) = config_source("sim", s)?;
                SimConfig::from_yaml(&text, &origin, &model).map_err(config_err)?
            }
        };
        Ok(PyConfig {
            model: Arc::new(model),
            sim,
        })
    }

    /// SHA-256 of the canonical model configuration (what a policy file
    /// records as `mini_decision.model_config_sha256`).
    #[getter]
    fn model_sha256(&self) -> &str {
        self.model.config_sha256()
    }

    /// The model configuration as JSON (parsed values).
    fn model_json(&self) -> PyResult<String> {
        serde_json_string(self.model.config())
    }

    /// The world configuration as JSON (parsed values).
    fn sim_json(&self) -> PyResult<String> {
        serde_json_string(&self.sim)
    }
}

fn serde_json_string<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

fn parse_init(init: &str) -> PyResult<Init> {
    match init {
        "random" => Ok(Init::Random),
        "ideal" => Ok(Init::Ideal),
        other => Err(PyValueError::new_err(format!(
            "init must be \"random\" or \"ideal\", got {other:?}"
        ))),
    }
}

fn options(max_steps: i64, init: &str) -> PyResult<EnvOptions> {
    let max_steps = u32::try_from(max_steps)
        .ok()
        .filter(|&m| m >= 1)
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "max_steps must be an integer in [1, {}], got {max_steps}",
                u32::MAX
            ))
        })?;
    Ok(EnvOptions {
        max_steps,
        init: parse_init(init)?,
    })
}

fn parse_seed(seed: Option<&Bound<'_, PyAny>>) -> PyResult<Option<u64>> {
    match seed.filter(|s| !s.is_none()) {
        None => Ok(None),
        Some(s) => s.extract::<u64>().map(Some).map_err(|_| {
            PyValueError::new_err(format!(
                "seed must be None or an integer in [0, 2**64), got {}",
                s.repr().map_or_else(|_| "?".into(), |r| r.to_string())
            ))
        }),
    }
}

fn action_error(got: &dyn std::fmt::Display) -> PyErr {
    let names = Action::ALL.map(Action::name).join(", ");
    PyValueError::new_err(format!(
        "action must be an integer in [0, {}] ({names}), got {got}",
        Action::COUNT - 1
    ))
}

fn parse_action(action: &Bound<'_, PyAny>) -> PyResult<Action> {
    // bool is an int in Python; an action given as True is a bug.
    if action.is_instance_of::<pyo3::types::PyBool>() {
        return Err(PyTypeError::new_err("action must be an integer, got bool"));
    }
    let i: i64 = action.extract().map_err(|_| {
        // An integer too large for i64 is out of range, not of the wrong type.
        if let Ok(index) = action.call_method0("__index__") {
            return action_error(&index);
        }
        PyTypeError::new_err(format!(
            "action must be an integer, got {}",
            action
                .get_type()
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        ))
    })?;
    usize::try_from(i)
        .ok()
        .and_then(Action::from_index)
        .ok_or_else(|| action_error(&i))
}

fn observation<'py>(py: Python<'py>, obs: &[f32]) -> Bound<'py, PyArray1<f32>> {
    PyArray1::from_slice(py, obs)
}

fn episode_dict<'py>(py: Python<'py>, e: &EpisodeSummary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("reward", e.reward)?;
    d.set_item("steps", e.steps)?;
    d.set_item("physiological_wellbeing", e.physiological_wellbeing)?;
    d.set_item("social_wellbeing", e.social_wellbeing)?;
    d.set_item("social_reward", e.social_reward)?;
    d.set_item("social_available", e.social_available)?;
    d.set_item("wasted_actions", e.wasted_actions)?;
    d.set_item("changes_per_minute", e.changes_per_minute)?;
    d.set_item("mean_behaviour_s", e.mean_behaviour_s)?;
    d.set_item("median_behaviour_s", e.median_behaviour_s)?;
    d.set_item("one_tick_behaviours", e.one_tick_behaviours)?;
    d.set_item("end", e.end.to_string())?;
    Ok(d)
}

/// `info` of one step: Rust's `StepInfo`, with `episode` only on the last
/// step of an episode.
fn step_info<'py>(py: Python<'py>, s: &Step) -> PyResult<Bound<'py, PyDict>> {
    let i = &s.info;
    let d = PyDict::new(py);
    d.set_item("phys_wb", i.phys_wb)?;
    d.set_item("social_reward", i.social_reward)?;
    d.set_item("social_available", i.social_available)?;
    d.set_item("dominant", i.dominant.name())?;
    d.set_item("effect_applied", i.effect_applied)?;
    d.set_item("dominant_reduced", i.dominant_reduced)?;
    d.set_item("death", i.death.map(Process::name))?;
    if let Some(e) = &i.episode {
        d.set_item("episode", episode_dict(py, e)?)?;
    }
    Ok(d)
}

type StepResult<'py> = (
    Bound<'py, PyArray1<f32>>,
    f64,
    bool,
    bool,
    Bound<'py, PyDict>,
);

/// One simulated robot: `mini_decision::env::Env`.
#[pyclass(module = "mini_decision_gym._core", name = "Env")]
struct PyEnv {
    env: Env,
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (config, max_steps = 3000, init = "random"))]
    fn new(config: &PyConfig, max_steps: i64, init: &str) -> PyResult<Self> {
        Ok(PyEnv {
            env: Env::new(
                config.model.clone(),
                config.sim.clone(),
                options(max_steps, init)?,
            ),
        })
    }

    /// Starts an episode; returns `(observation, info)`.
    #[pyo3(signature = (seed = None, init = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
        init: Option<&str>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyDict>)> {
        let seed = parse_seed(seed)?;
        let init = init.map_or(Ok(self.env.options().init), parse_init)?;
        let obs = self.env.reset_with(seed, init);
        let info = PyDict::new(py);
        info.set_item("phys_wb", self.env.derived().phys_wb)?;
        info.set_item("dominant", self.env.derived().dominant.name())?;
        Ok((observation(py, &obs), info))
    }

    /// Returns `(observation, reward, terminated, truncated, info)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<StepResult<'py>> {
        let action = parse_action(action)?;
        let s = self
            .env
            .step(action)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok((
            observation(py, &s.observation),
            s.reward,
            s.terminated,
            s.truncated,
            step_info(py, &s)?,
        ))
    }

    #[getter]
    fn max_steps(&self) -> u32 {
        self.env.options().max_steps
    }

    /// Steps taken in the current episode.
    #[getter]
    fn steps(&self) -> u32 {
        self.env.steps()
    }
}

/// Many copies stepped in one call: `mini_decision::env::VecEnv`, which
/// resets a copy in the step that ends its episode.
#[pyclass(module = "mini_decision_gym._core", name = "VecEnv")]
struct PyVecEnv {
    env: VecEnv,
    out: VecStep,
    actions: Vec<Action>,
}

type VecStepResult<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Option<(Vec<usize>, Bound<'py, PyAny>, Vec<Bound<'py, PyDict>>)>,
);

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (config, num_envs, max_steps = 3000, init = "random"))]
    fn new(config: &PyConfig, num_envs: i64, max_steps: i64, init: &str) -> PyResult<Self> {
        let n = usize::try_from(num_envs)
            .ok()
            .filter(|&n| n >= 1)
            .ok_or_else(|| {
                PyValueError::new_err(format!("num_envs must be at least 1, got {num_envs}"))
            })?;
        Ok(PyVecEnv {
            env: VecEnv::new(
                n,
                config.model.clone(),
                config.sim.clone(),
                options(max_steps, init)?,
            ),
            out: VecStep::default(),
            actions: Vec::with_capacity(n),
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.env.len()
    }

    /// Resets every copy, copy `i` with `seed + i`; returns the `(n, 11)`
    /// observations.
    #[pyo3(signature = (seed = None, init = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
        init: Option<&str>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let seed = parse_seed(seed)?;
        let init = init.map_or(Ok(self.env.envs()[0].options().init), parse_init)?;
        self.env.reset_with(seed, init, &mut self.out);
        self.observations(py)
    }

    /// Steps copy `i` with `actions[i]` (int64). Returns the observations,
    /// rewards, terminated and truncated arrays, and for the copies whose
    /// episode ended this step `(indices, final observations, episodes)`,
    /// else `None`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
    ) -> PyResult<VecStepResult<'py>> {
        let n = self.env.len();
        let actions = actions.as_array();
        if actions.len() != n {
            return Err(PyValueError::new_err(format!(
                "expected {n} actions (one per environment), got {}",
                actions.len()
            )));
        }
        self.actions.clear();
        for &a in actions {
            let action = usize::try_from(a).ok().and_then(Action::from_index);
            self.actions.push(action.ok_or_else(|| action_error(&a))?);
        }
        self.env
            .step(&self.actions, &mut self.out)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let out = &self.out;
        let ended: Vec<usize> = (0..n)
            .filter(|&i| out.terminated[i] || out.truncated[i])
            .collect();
        let finals = if ended.is_empty() {
            None
        } else {
            let mut rows = Vec::with_capacity(ended.len() * OBS_SIZE);
            let mut episodes = Vec::with_capacity(ended.len());
            for &i in &ended {
                rows.extend_from_slice(&out.final_observations[i * OBS_SIZE..(i + 1) * OBS_SIZE]);
                let e = out.episodes[i]
                    .as_ref()
                    .expect("an ended episode has metrics");
                episodes.push(episode_dict(py, e)?);
            }
            let rows = PyArray1::from_vec(py, rows)
                .reshape([ended.len(), OBS_SIZE])?
                .into_any();
            Some((ended, rows, episodes))
        };
        Ok((
            self.observations(py)?,
            PyArray1::from_slice(py, &out.rewards),
            PyArray1::from_slice(py, &out.terminated),
            PyArray1::from_slice(py, &out.truncated),
            finals,
        ))
    }
}

impl PyVecEnv {
    fn observations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let n = self.env.len();
        Ok(PyArray1::from_slice(py, &self.out.observations)
            .reshape([n, OBS_SIZE])?
            .into_any())
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyConfig>()?;
    m.add_class::<PyEnv>()?;
    m.add_class::<PyVecEnv>()?;
    m.add("ACTIONS", Action::ALL.map(Action::name).to_vec())?;
    m.add("PROCESSES", Process::ALL.map(Process::name).to_vec())?;
    m.add("OBS_SIZE", OBS_SIZE)?;
    Ok(())
}
