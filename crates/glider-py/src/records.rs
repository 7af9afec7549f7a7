//! Episode records for Python: native evaluation of reference controllers and exported MLP
//! policies over seeds. Records are returned as canonical JSON strings
//! (`glider_env::episode::canonical_json`), parsed on the Python side.

use glider_env::episode::{fingerprinted, sha256_hex, EpisodeRecord};
use glider_env::mlp::{rollout_mlp_traced, Mlp};
use glider_env::rollout::{rollout_traced, ReferencePolicy};
use glider_env::{EnvConfig, GliderError, TraceRow, World};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::{parse_json, to_py_err};

/// Run `job` on `num_threads` threads (None: rayon's global pool, all cores).
fn on_threads<T: Send>(
    num_threads: Option<usize>,
    job: impl FnOnce() -> glider_env::Result<T> + Send,
) -> PyResult<T> {
    match num_threads {
        None => job().map_err(to_py_err),
        Some(0) => Err(PyValueError::new_err(
            "invalid value for `num_threads`: 0 (must be >= 1, or None for all cores)",
        )),
        Some(k) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .map_err(|e| PyRuntimeError::new_err(format!("cannot start {k} threads: {e}")))?;
            pool.install(job).map_err(to_py_err)
        }
    }
}

fn to_json(records: Vec<EpisodeRecord>) -> PyResult<Vec<String>> {
    records
        .iter()
        .map(|r| r.to_json().map_err(to_py_err))
        .collect()
}

/// Evaluate the reference controller `name` (with gain overrides) over `seeds`, natively in
/// parallel with the GIL released, in the env built from `options_json` (at the controller's
/// rate: `control_dt = physics_dt`). Returns one episode record (JSON) per seed, in order.
#[pyfunction]
#[pyo3(signature = (name, overrides_json, options_json, seeds, num_threads=None))]
pub fn evaluate_reference(
    py: Python<'_>,
    name: &str,
    overrides_json: &str,
    options_json: &str,
    seeds: Vec<u64>,
    num_threads: Option<usize>,
) -> PyResult<Vec<String>> {
    let (records, _) = evaluate_reference_traced(
        py,
        name,
        overrides_json,
        options_json,
        seeds,
        0,
        num_threads,
    )?;
    Ok(records)
}

/// [`evaluate_reference`] and the depth trace of the first seed's episode from the same run:
/// rows (t, z, target) after the reset, after every `trace_every`-th step and after the last
/// (no rows with `trace_every` = 0).
#[pyfunction]
#[pyo3(signature = (name, overrides_json, options_json, seeds, trace_every, num_threads=None))]
pub fn evaluate_reference_traced(
    py: Python<'_>,
    name: &str,
    overrides_json: &str,
    options_json: &str,
    seeds: Vec<u64>,
    trace_every: u64,
    num_threads: Option<usize>,
) -> PyResult<(Vec<String>, Vec<TraceRow>)> {
    let ov = parse_json("policy overrides", overrides_json)?;
    let v = parse_json("options", options_json)?;
    let cfg = EnvConfig::from_json(&v).map_err(to_py_err)?;
    let policy = ReferencePolicy::new(name, &ov, cfg.scenario.u1_limits_kg).map_err(to_py_err)?;
    let (records, rows) = py.allow_threads(|| {
        on_threads(num_threads, || {
            rollout_traced(&cfg, &policy, &seeds, trace_every)
                .map(|(rs, rows)| (rs.into_iter().map(|r| r.record).collect::<Vec<_>>(), rows))
        })
    })?;
    Ok((to_json(records)?, rows))
}

/// Evaluate an exported policy (the JSON text of a `glider-gym-policy` file) over `seeds`,
/// natively in parallel with the GIL released, in the env built from `options_json`.
/// Returns one episode record (JSON) per seed, in order.
#[pyfunction]
#[pyo3(signature = (mlp_json, options_json, seeds, num_threads=None))]
pub fn evaluate_mlp(
    py: Python<'_>,
    mlp_json: &str,
    options_json: &str,
    seeds: Vec<u64>,
    num_threads: Option<usize>,
) -> PyResult<Vec<String>> {
    let (records, _) = evaluate_mlp_traced(py, mlp_json, options_json, seeds, 0, num_threads)?;
    Ok(records)
}

/// [`evaluate_mlp`] and the depth trace of the first seed's episode from the same run: rows
/// (t, z, target) after the reset, after every `trace_every`-th control step and after the
/// last (no rows with `trace_every` = 0).
#[pyfunction]
#[pyo3(signature = (mlp_json, options_json, seeds, trace_every, num_threads=None))]
pub fn evaluate_mlp_traced(
    py: Python<'_>,
    mlp_json: &str,
    options_json: &str,
    seeds: Vec<u64>,
    trace_every: u64,
    num_threads: Option<usize>,
) -> PyResult<(Vec<String>, Vec<TraceRow>)> {
    let doc = parse_json("exported policy", mlp_json)?;
    let mlp = Mlp::from_json(&doc).map_err(to_py_err)?;
    let v = parse_json("options", options_json)?;
    let cfg = EnvConfig::from_json(&v).map_err(to_py_err)?;
    let (records, rows) = py.allow_threads(|| {
        on_threads(num_threads, || {
            rollout_mlp_traced(&cfg, &mlp, &seeds, trace_every)
        })
    })?;
    Ok((to_json(records)?, rows))
}

/// The actions of an exported policy for a batch of observations (rows), natively: the same
/// arithmetic as `evaluate_mlp` (for comparing with the numpy evaluation).
#[pyfunction]
pub fn mlp_actions(mlp_json: &str, observations: Vec<Vec<f64>>) -> PyResult<Vec<Vec<f64>>> {
    let doc = parse_json("exported policy", mlp_json)?;
    let mlp = Mlp::from_json(&doc).map_err(to_py_err)?;
    observations
        .iter()
        .enumerate()
        .map(|(i, o)| {
            if o.len() != mlp.obs_dim {
                return Err(PyValueError::new_err(format!(
                    "invalid value for `observations`: row {i} has {} values (the policy takes {})",
                    o.len(),
                    mlp.obs_dim
                )));
            }
            Ok(mlp.act(o))
        })
        .collect()
}

/// SHA-256 of a world's canonical JSON (as `world_sha256` in a record), from any JSON text
/// of the world (e.g. a record's `world`, re-serialised by Python).
#[pyfunction]
pub fn world_sha256(world_json: &str) -> PyResult<String> {
    let v = parse_json("world", world_json)?;
    let world: World = serde_json::from_value(v).map_err(|e| {
        to_py_err(GliderError::Json {
            what: "world".into(),
            message: e.to_string(),
        })
    })?;
    glider_env::episode::world_sha256(&world).map_err(to_py_err)
}

/// SHA-256 (hex) of the canonical JSON of any JSON text (sorted keys, compact, Rust's float
/// formatting): the hash the records use.
#[pyfunction]
pub fn canonical_json_sha256(json_text: &str) -> PyResult<String> {
    let v = parse_json("value", json_text)?;
    Ok(sha256_hex(&v.to_string()))
}

/// The leaderboard's lines of a chunk's records (`glider_gym.leaderboard.run.chunk_lines`),
/// with the GIL released: each record (the core's JSON text) with the keys of `head_json` (an
/// object: entry, track, chunk) before its own, `first_trace_json` (if given) as the first
/// record's `"trace"`, and `"fingerprint"`, the SHA-256 of the canonical JSON of the rest;
/// each line that object's canonical JSON, the bytes Python's `canonical_json` writes for it
/// (`glider_env::episode::python_canonical_json`).
#[pyfunction]
#[pyo3(signature = (records, head_json, first_trace_json=None))]
pub fn leaderboard_lines(
    py: Python<'_>,
    records: Vec<String>,
    head_json: &str,
    first_trace_json: Option<&str>,
) -> PyResult<Vec<String>> {
    let objects = fingerprinted_records(py, &records, head_json, first_trace_json)?;
    Ok(objects.into_iter().map(|(_, line)| line).collect())
}

/// [`leaderboard_lines`] and the records they print, as Python objects: each the dict that
/// `json.loads` of its line gives (the same keys in the same order, the same numbers), made
/// from the core's values instead of by parsing the text again.
#[pyfunction]
#[pyo3(signature = (records, head_json, first_trace_json=None))]
pub fn leaderboard_lines_and_records<'py>(
    py: Python<'py>,
    records: Vec<String>,
    head_json: &str,
    first_trace_json: Option<&str>,
) -> PyResult<(Vec<String>, Vec<Bound<'py, PyAny>>)> {
    let objects = fingerprinted_records(py, &records, head_json, first_trace_json)?;
    let mut lines = Vec::with_capacity(objects.len());
    let mut dicts = Vec::with_capacity(objects.len());
    for (value, line) in objects {
        dicts.push(pythonize::pythonize(py, &value).map_err(|e| {
            PyRuntimeError::new_err(format!("cannot make a Python object of a record: {e}"))
        })?);
        lines.push(line);
    }
    Ok((lines, dicts))
}

fn fingerprinted_records(
    py: Python<'_>,
    records: &[String],
    head_json: &str,
    first_trace_json: Option<&str>,
) -> PyResult<Vec<(serde_json::Value, String)>> {
    let object = |what: &str, text: &str| match parse_json(what, text)? {
        serde_json::Value::Object(o) => Ok(o),
        other => Err(PyValueError::new_err(format!(
            "invalid value for {what}: expected a JSON object, got {}",
            glider_server::wire::kind(&other)
        ))),
    };
    let head = object("the records' head", head_json)?;
    let trace = first_trace_json
        .map(|t| parse_json("trace", t))
        .transpose()?;
    py.allow_threads(|| {
        records
            .iter()
            .enumerate()
            .map(|(k, text)| {
                let mut obj = head.clone();
                obj.extend(object("episode record", text)?);
                if let (0, Some(t)) = (k, &trace) {
                    obj.insert("trace".into(), t.clone());
                }
                Ok(fingerprinted(obj))
            })
            .collect()
    })
}
