//! The thin PyO3 binding: `glider_gym._core`. All behaviour lives in `glider-env` and
//! `glider-controllers`; this crate converts types and errors, nothing else.

mod plots;
mod policy;
mod records;
mod vector;

use glider_env::dynamics::STATE_NAMES;
use glider_env::env::OBS_NAMES;
use glider_env::{GliderEnv, GliderError, StepOutcome};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::Value;

pub(crate) fn to_py_err(e: GliderError) -> PyErr {
    if e.is_value_error() {
        PyValueError::new_err(e.to_string())
    } else {
        PyRuntimeError::new_err(e.to_string())
    }
}

pub(crate) fn parse_json(what: &str, s: &str) -> PyResult<Value> {
    serde_json::from_str(s)
        .map_err(|e| PyValueError::new_err(format!("invalid JSON for {what}: {e}")))
}

/// Read an action as contiguous f64 values, whatever array-like the caller gave (`dim`: the
/// env's action length, for the error).
pub(crate) fn action_values(action: &Bound<'_, PyAny>, dim: usize) -> PyResult<Vec<f64>> {
    if let Ok(a) = action.extract::<PyReadonlyArray1<'_, f64>>() {
        if let Ok(s) = a.as_slice() {
            return Ok(s.to_vec());
        }
    }
    // float32: the action space's dtype, what SB3 and `action_space.sample()` pass
    if let Ok(a) = action.extract::<PyReadonlyArray1<'_, f32>>() {
        if let Ok(s) = a.as_slice() {
            return Ok(s.iter().map(|&x| f64::from(x)).collect());
        }
    }
    let np = action.py().import("numpy")?;
    let arr = np.call_method1("asarray", (action, "float64"))?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 1 {
        let shape = arr.getattr("shape")?.str()?.to_string();
        return Err(PyValueError::new_err(format!(
            "invalid action: expected a 1-d array of shape ({dim},), got shape {shape}"
        )));
    }
    let a: PyReadonlyArray1<'_, f64> = np.call_method1("ascontiguousarray", (arr,))?.extract()?;
    Ok(a.as_slice()?.to_vec())
}

/// The environment core. Python's `GliderDepthEnv` wraps it.
#[pyclass(module = "glider_gym._core", name = "GliderCore")]
pub struct GliderCore {
    env: GliderEnv,
}

pub(crate) fn info_dict<'py>(
    py: Python<'py>,
    env: &GliderEnv,
    outcome: Option<&StepOutcome>,
) -> PyResult<Bound<'py, PyDict>> {
    use pyo3::intern;
    let i = env.info();
    let d = PyDict::new(py);
    d.set_item(intern!(py, "t"), i.t)?;
    let s = PyDict::new(py);
    let names = [
        intern!(py, "x"),
        intern!(py, "z"),
        intern!(py, "theta"),
        intern!(py, "q"),
        intern!(py, "u"),
        intern!(py, "w"),
    ];
    debug_assert_eq!(names.len(), STATE_NAMES.len());
    for (k, name) in names.iter().enumerate() {
        s.set_item(name, i.state[k])?;
    }
    d.set_item(intern!(py, "state"), s)?;
    d.set_item(intern!(py, "u1"), i.u1)?;
    d.set_item(intern!(py, "u2"), i.u2)?;
    d.set_item(intern!(py, "disturbance"), i.disturbance)?;
    d.set_item(intern!(py, "target_depth"), i.target_depth)?;
    d.set_item(intern!(py, "pitch_reference"), i.pitch_reference)?;
    if let Some(t) = outcome.and_then(|o| o.termination) {
        d.set_item(intern!(py, "termination"), t.as_str())?;
    }
    Ok(d)
}

#[pymethods]
impl GliderCore {
    /// Build from a JSON object of options (see `option_names()`).
    #[new]
    fn new(options_json: &str) -> PyResult<Self> {
        let v = parse_json("options", options_json)?;
        Ok(GliderCore {
            env: GliderEnv::from_json(&v).map_err(to_py_err)?,
        })
    }

    /// Start an episode with `seed`; returns (observation, info).
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: u64,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
        let obs = PyArray1::from_slice(py, self.env.reset(seed));
        Ok((obs, info_dict(py, &self.env, None)?))
    }

    /// One control step; returns (observation, reward, terminated, truncated, info).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        f64,
        bool,
        bool,
        Bound<'py, PyDict>,
    )> {
        let a = action_values(action, self.env.action_dim())?;
        let o = self.env.step(&a).map_err(to_py_err)?;
        let obs = PyArray1::from_slice(py, self.env.observation());
        Ok((
            obs,
            o.reward,
            o.terminated,
            o.truncated,
            info_dict(py, &self.env, Some(&o))?,
        ))
    }

    #[getter]
    fn obs_low<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.env.observation_bounds().0)
    }
    #[getter]
    fn obs_high<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.env.observation_bounds().1)
    }
    #[getter]
    fn obs_names(&self) -> Vec<&'static str> {
        OBS_NAMES[..self.env.obs_dim()].to_vec()
    }
    #[getter]
    fn action_dim(&self) -> usize {
        self.env.action_dim()
    }
    #[getter]
    fn max_episode_steps(&self) -> u64 {
        self.env.max_episode_steps()
    }
    #[getter]
    fn substeps(&self) -> usize {
        self.env.substeps_per_step()
    }
    #[getter]
    fn time(&self) -> f64 {
        self.env.time()
    }
    #[getter]
    fn u1_limits(&self) -> (f64, f64) {
        let l = self.env.config().scenario.u1_limits_kg;
        (l[0], l[1])
    }
    #[getter]
    fn u2_limits(&self) -> (f64, f64) {
        let l = self.env.config().scenario.u2_limits_m;
        (l[0], l[1])
    }
    /// Switch per-substep control metrics on or off (from the next reset).
    fn set_metrics(&mut self, on: bool) {
        self.env.set_metrics(on);
    }
    /// The control metrics of the current or last episode as JSON, or None if not enabled.
    fn episode_metrics_json(&self) -> PyResult<Option<String>> {
        self.env
            .episode_metrics()
            .map(|m| serde_json::to_string(&m))
            .transpose()
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }
    /// The episode record of the current or last episode (canonical JSON; `metrics` is null
    /// unless metrics are on).
    fn episode_record_json(&self) -> PyResult<String> {
        glider_env::EpisodeRecord::from_env(&self.env, false)
            .and_then(|r| r.to_json())
            .map_err(to_py_err)
    }
    /// The full effective configuration, as JSON.
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(self.env.config()).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }
    /// The world the last reset drew (seed, realised scenario, parameters), as JSON.
    fn world_json(&self) -> PyResult<String> {
        serde_json::to_string(self.env.world()).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }
    /// The whole state (for pickling): restoring it reproduces the next steps exactly.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.env).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }
    #[staticmethod]
    fn from_json(state: &str) -> PyResult<Self> {
        let env: GliderEnv = serde_json::from_str(state)
            .map_err(|e| PyValueError::new_err(format!("invalid GliderCore state: {e}")))?;
        Ok(GliderCore { env })
    }
}

/// Facts defined once in Rust and read by Python.
#[pyfunction]
fn metadata(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("env_id", glider_env::ENV_ID)?;
    d.set_item("scenarios", glider_env::scenario::SCENARIOS.to_vec())?;
    d.set_item("default_scenario", glider_env::scenario::DEFAULT_SCENARIO)?;
    d.set_item("presets", glider_env::params::PRESETS.to_vec())?;
    d.set_item("default_preset", glider_env::params::DEFAULT_PRESET)?;
    d.set_item("options", glider_env::config::OPTIONS.to_vec())?;
    d.set_item("action_modes", glider_env::config::ACTION_MODES.to_vec())?;
    d.set_item("param_fields", glider_env::GliderParams::field_names())?;
    d.set_item("obs_names", OBS_NAMES.to_vec())?;
    d.set_item("state_names", STATE_NAMES.to_vec())?;
    d.set_item("version", env!("CARGO_PKG_VERSION"))?;
    d.set_item("reward_kinds", glider_env::config::REWARD_KINDS.to_vec())?;
    d.set_item(
        "cost_weight_names",
        glider_env::cost::COST_WEIGHT_NAMES.to_vec(),
    )?;
    let w = glider_env::cost::CostWeights::default();
    let defaults = PyDict::new(py);
    defaults.set_item("hold_kj_per_m_s", w.hold_kj_per_m_s)?;
    defaults.set_item("transit_kj_per_s", w.transit_kj_per_s)?;
    defaults.set_item("energy_per_kj", w.energy_per_kj)?;
    defaults.set_item("lost_mission_kj", w.lost_mission_kj)?;
    d.set_item("cost_weights", defaults)?;
    d.set_item("mlp_activations", glider_env::mlp::ACTIVATIONS.to_vec())?;
    d.set_item("metrics", glider_env::metrics::TOTAL_METRICS.to_vec())?;
    d.set_item("controllers", controllers(py)?)?;
    Ok(d)
}

/// The controller registry (`glider_controllers::registry::REGISTRY`), one dict per entry in
/// registry order: name, description, defaults (a dict), leaderboard, reproduction.
fn controllers(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let loads = py.import("json")?.getattr("loads")?;
    glider_controllers::REGISTRY
        .iter()
        .map(|e| {
            let d = PyDict::new(py);
            d.set_item("name", e.name)?;
            d.set_item("description", e.description)?;
            d.set_item("defaults", loads.call1(((e.defaults)().to_string(),))?)?;
            d.set_item("leaderboard", e.leaderboard)?;
            d.set_item("reproduction", e.reproduction)?;
            Ok(d)
        })
        .collect()
}

/// A named scenario (or any scenario spec) as JSON, validated.
#[pyfunction]
fn scenario_json(spec_json: &str) -> PyResult<String> {
    let v = parse_json("scenario", spec_json)?;
    let s = glider_env::Scenario::from_spec(&v).map_err(to_py_err)?;
    serde_json::to_string(&s).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Parameters (a preset name or overrides) as JSON, validated.
#[pyfunction]
fn params_json(spec_json: &str) -> PyResult<String> {
    let v = parse_json("params", spec_json)?;
    let p = glider_env::GliderParams::from_spec(&v).map_err(to_py_err)?;
    serde_json::to_string(&p).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Benchmark helper: run `steps` control steps of a fresh env natively (no Python in the loop),
/// GIL released, with a fixed action (resetting with seed+1 when an episode ends). Returns
/// (seconds, physics substeps run).
#[pyfunction]
fn bench_native(
    py: Python<'_>,
    options_json: &str,
    steps: u64,
    seed: u64,
    action: f64,
) -> PyResult<(f64, u64)> {
    let v = parse_json("options", options_json)?;
    let mut env = GliderEnv::from_json(&v).map_err(to_py_err)?;
    let a = vec![action; env.action_dim()];
    env.check_action(&a).map_err(to_py_err)?;
    py.allow_threads(move || {
        let mut seed = seed;
        env.reset(seed);
        let start = std::time::Instant::now();
        let mut substeps = 0u64;
        for _ in 0..steps {
            let before = env.time();
            let o = env.step(&a)?;
            substeps += ((env.time() - before) / env.config().physics_dt).round() as u64;
            if o.terminated || o.truncated {
                seed += 1;
                env.reset(seed);
            }
        }
        Ok((start.elapsed().as_secs_f64(), substeps))
    })
    .map_err(to_py_err)
}

/// Run the HTTP service (crates/glider-server) with `settings_json` (any of its settings) until
/// SIGINT or SIGTERM, with the GIL released. Prints the bound address first.
#[pyfunction]
fn serve(py: Python<'_>, settings_json: &str) -> PyResult<()> {
    let cfg =
        glider_server::ServerConfig::from_json(settings_json).map_err(PyValueError::new_err)?;
    let result = py.allow_threads(move || glider_server::run(cfg));
    // The server's signal handler also ran Python's: a Ctrl-C that stopped the server is
    // answered, not re-raised as a KeyboardInterrupt.
    if let Err(e) = py.check_signals() {
        if !e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) {
            return Err(e);
        }
    }
    result.map_err(PyRuntimeError::new_err)
}

/// The service's default settings, as JSON.
#[pyfunction]
fn server_defaults_json() -> PyResult<String> {
    serde_json::to_string(&glider_server::ServerConfig::default())
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<GliderCore>()?;
    m.add_class::<vector::GliderBatchCore>()?;
    m.add_function(wrap_pyfunction!(metadata, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_json, m)?)?;
    m.add_function(wrap_pyfunction!(params_json, m)?)?;
    m.add_function(wrap_pyfunction!(bench_native, m)?)?;
    m.add_function(wrap_pyfunction!(serve, m)?)?;
    m.add_function(wrap_pyfunction!(server_defaults_json, m)?)?;
    m.add_class::<policy::PyReferencePolicy>()?;
    m.add_function(wrap_pyfunction!(policy::rollout, m)?)?;
    m.add_function(wrap_pyfunction!(records::evaluate_reference, m)?)?;
    m.add_function(wrap_pyfunction!(records::evaluate_mlp, m)?)?;
    m.add_function(wrap_pyfunction!(records::mlp_actions, m)?)?;
    m.add_function(wrap_pyfunction!(records::evaluate_reference_traced, m)?)?;
    m.add_function(wrap_pyfunction!(records::evaluate_mlp_traced, m)?)?;
    m.add_function(wrap_pyfunction!(records::world_sha256, m)?)?;
    m.add_function(wrap_pyfunction!(records::canonical_json_sha256, m)?)?;
    m.add_function(wrap_pyfunction!(records::leaderboard_lines, m)?)?;
    m.add_function(wrap_pyfunction!(records::leaderboard_lines_and_records, m)?)?;
    m.add_function(wrap_pyfunction!(plots::render_plots, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
