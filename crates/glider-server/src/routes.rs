//! The HTTP routes: gym-http-api v1 (its paths, fields and shapes, so its clients work
//! unchanged) and the Gymnasium-native v2 (options, seeds, terminated/truncated, batches).

use axum::body::Bytes;
use axum::extract::{ConnectInfo, DefaultBodyLimit, Path, Request, State};
use axum::http::{header, HeaderValue, Method, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post, MethodRouter};
use axum::Router;
use glider_env::batch::INFO_NAMES;
use glider_env::env::OBS_NAMES;
use glider_env::{GliderBatch, GliderEnv, ENV_ID};
use rand::Rng;
use serde::Serialize;
use serde_json::{json, Map, Value};
use std::net::SocketAddr;
use std::sync::Arc;

use crate::config::ServerConfig;
use crate::error::{json_error, ApiError, ApiResult};
use crate::registry::{Batch, Entry, Instance, Registry, Single};
use crate::wire::{self, Bools, F64s, InfoColumns};

/// Everything the handlers share.
#[derive(Debug)]
pub struct App {
    pub cfg: ServerConfig,
    pub token: Option<String>,
    pub registry: Registry,
}

type AppState = State<Arc<App>>;
type Peer = ConnectInfo<SocketAddr>;

fn ok_json<T: Serialize>(v: &T) -> Response {
    match serde_json::to_vec(v) {
        Ok(body) => ([(header::CONTENT_TYPE, "application/json")], body).into_response(),
        Err(e) => json_error(
            StatusCode::INTERNAL_SERVER_ERROR,
            &format!("cannot encode the response: {e}"),
        ),
    }
}

fn no_content() -> Response {
    StatusCode::NO_CONTENT.into_response()
}

/// gym-http-api's `get_required_param`: missing, null, "" and [] all count as not given.
fn required<'a>(m: &'a Map<String, Value>, key: &str) -> ApiResult<&'a Value> {
    match m.get(key) {
        None | Some(Value::Null) => None,
        Some(Value::String(s)) if s.is_empty() => None,
        Some(Value::Array(a)) if a.is_empty() => None,
        Some(v) => Some(v),
    }
    .ok_or_else(|| {
        ApiError::bad(format!(
            "A required request parameter '{key}' was not provided"
        ))
    })
}

fn check_env_id(v: Option<&Value>) -> ApiResult<()> {
    match v {
        None | Some(Value::Null) => Ok(()),
        Some(Value::String(s)) if s == ENV_ID => Ok(()),
        Some(other) => Err(ApiError::bad(format!(
            "unknown env_id {other}; valid choices: {ENV_ID} (options such as scenario go in \
             \"options\")"
        ))),
    }
}

fn check_work(app: &App, num_envs: usize, substeps: usize) -> ApiResult<()> {
    let work = num_envs as u64 * substeps as u64;
    if work > app.cfg.max_substeps_per_request {
        return Err(ApiError::bad(format!(
            "a step would run {num_envs} env(s) × {substeps} physics substeps = {work}, more \
             than max_substeps_per_request = {} (raise physics_dt, lower control_dt or \
             num_envs)",
            app.cfg.max_substeps_per_request
        )));
    }
    Ok(())
}

fn time_limit(v: Option<&Value>) -> ApiResult<Option<u64>> {
    let t = wire::optional_u64(v, "max_episode_steps")?;
    if t == Some(0) {
        return Err(ApiError::bad(
            "invalid value for `max_episode_steps`: 0 (must be >= 1 or null)",
        ));
    }
    Ok(t)
}

fn make_single(app: &App, peer: SocketAddr, m: &Map<String, Value>) -> ApiResult<Arc<Entry>> {
    check_env_id(m.get("env_id"))?;
    let options = m.get("options").cloned().unwrap_or(Value::Null);
    let env = GliderEnv::from_json(&options)?;
    check_work(app, 1, env.substeps_per_step())?;
    let limit = time_limit(m.get("max_episode_steps"))?;
    let seed = wire::optional_seed(m.get("seed"), "seed")?;
    let single = Single::new(env, options, limit, seed);
    app.registry
        .insert(&app.cfg, peer.ip(), Instance::Single(Box::new(single)))
}

/// Run `f` on the single env `id`, locked.
fn with_single<T>(
    app: &App,
    id: &str,
    f: impl FnOnce(&mut Single) -> ApiResult<T>,
) -> ApiResult<T> {
    let e = app.registry.single(id)?;
    let out = match &mut *e.lock() {
        Instance::Single(s) => f(s),
        Instance::Batch(_) => Err(ApiError::not_found(format!("`{id}` is a batch"))),
    };
    app.registry.touch(&e);
    out
}

fn describe_single(id: &str, s: &Single) -> Value {
    json!({
        "instance_id": id,
        "env_id": ENV_ID,
        "observation_space": wire::observation_space(&s.env),
        "action_space": wire::action_space(&s.env),
        "max_episode_steps": s.max_episode_steps(),
        "obs_names": &OBS_NAMES[..s.env.obs_dim()],
        "options": s.options,
        "config": serde_json::to_value(s.env.config()).unwrap_or(Value::Null),
        "seed": s.seed,
        "steps": s.env.steps(),
        "total_steps": s.total_steps,
        "episodes": s.episodes,
    })
}

// ------------------------------------------------------------------------------------------
// v1: gym-http-api

async fn v1_create(
    State(app): AppState,
    ConnectInfo(peer): Peer,
    body: Bytes,
) -> ApiResult<Response> {
    let v = wire::parse_body(&body)?;
    let m = wire::object(&v, "POST /v1/envs/", None)?;
    required(&m, "env_id")?;
    let e = make_single(&app, peer, &m)?;
    Ok(ok_json(&json!({ "instance_id": e.id })))
}

async fn v1_list(State(app): AppState) -> Response {
    let all: Map<String, Value> = app
        .registry
        .list()
        .into_iter()
        .filter(|(_, batch, _)| !batch)
        .map(|(id, _, _)| (id, json!(ENV_ID)))
        .collect();
    ok_json(&json!({ "all_envs": all }))
}

async fn v1_reset(
    State(app): AppState,
    Path(id): Path<String>,
    body: Bytes,
) -> ApiResult<Response> {
    let v = wire::parse_body(&body)?;
    let m = wire::object(&v, "POST /v1/envs/{id}/reset/", None)?;
    let seed = wire::optional_seed(m.get("seed"), "seed")?;
    with_single(&app, &id, |s| {
        s.reset(seed);
        Ok(ok_json(&json!({ "observation": s.env.observation() })))
    })
}

async fn v1_step(State(app): AppState, Path(id): Path<String>, body: Bytes) -> ApiResult<Response> {
    let v = wire::parse_body(&body)?;
    let m = wire::object(&v, "POST /v1/envs/{id}/step/", None)?;
    let action = wire::action(required(&m, "action")?, "action", true)?;
    match m.get("render") {
        None | Some(Value::Null) | Some(Value::Bool(_)) => {} // no server-side rendering
        Some(other) => {
            return Err(ApiError::bad(format!(
                "`render` must be true or false, got {}",
                wire::kind(other)
            )))
        }
    }
    with_single(&app, &id, |s| {
        let o = s.step(&action)?;
        let mut info = wire::info(&s.env, Some(&o));
        // old gym's TimeLimit convention: done by the time limit, not by the dynamics
        info.insert(
            "TimeLimit.truncated".into(),
            json!(o.truncated && !o.terminated),
        );
        Ok(ok_json(&json!({
            "observation": s.env.observation(),
            "reward": o.reward,
            "done": o.terminated || o.truncated,
            "info": info,
        })))
    })
}

async fn v1_action_space(State(app): AppState, Path(id): Path<String>) -> ApiResult<Response> {
    with_single(&app, &id, |s| {
        Ok(ok_json(&json!({ "info": wire::action_space(&s.env) })))
    })
}

async fn v1_observation_space(State(app): AppState, Path(id): Path<String>) -> ApiResult<Response> {
    with_single(&app, &id, |s| {
        Ok(ok_json(&json!({ "info": wire::observation_space(&s.env) })))
    })
}

async fn v1_sample(State(app): AppState, Path(id): Path<String>) -> ApiResult<Response> {
    with_single(&app, &id, |s| {
        // uniform on the float32 box [-1, 1], as gymnasium's Box.sample
        let a: Vec<f64> = (0..s.env.action_dim())
            .map(|_| f64::from(s.sample_rng.random::<f32>() * 2.0 - 1.0))
            .collect();
        Ok(ok_json(&json!({ "action": a })))
    })
}

/// `x` as gym-http-api clients send it: a number, or several (MATLAB's `num2str` separates a
/// vector's by spaces; JSON-ish `[a, b]` and `a,b` also read).
fn parse_member(x: &str) -> ApiResult<Vec<f64>> {
    let t = x.trim().trim_start_matches('[').trim_end_matches(']');
    let parts: Vec<&str> = t
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|p| !p.is_empty())
        .collect();
    if parts.is_empty() {
        return Err(ApiError::bad(format!(
            "`x` must be a number or numbers separated by commas or spaces, got {x:?}"
        )));
    }
    parts
        .iter()
        .map(|p| {
            p.parse::<f64>().map_err(|_| {
                ApiError::bad(format!(
                    "`x` must be a number or numbers separated by commas or spaces; {p:?} is \
                     not a number"
                ))
            })
        })
        .collect()
}

async fn v1_contains(
    State(app): AppState,
    Path((id, x)): Path<(String, String)>,
) -> ApiResult<Response> {
    let values = parse_member(&x)?;
    with_single(&app, &id, |s| {
        // gymnasium's Box.contains on a float32 box: cast, then compare with the bounds
        let member = values.len() == s.env.action_dim()
            && values.iter().all(|&v| (-1.0..=1.0).contains(&(v as f32)));
        Ok(ok_json(&json!({ "member": member })))
    })
}

fn same(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => x.as_f64() == y.as_f64(),
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same(p, q))
        }
        _ => a == b,
    }
}

async fn v1_observation_contains(
    State(app): AppState,
    Path(id): Path<String>,
    body: Bytes,
) -> ApiResult<Response> {
    let v = wire::parse_body(&body)?;
    let m = wire::object(&v, "POST /v1/envs/{id}/observation_space/contains", None)?;
    with_single(&app, &id, |s| {
        let space = wire::observation_space(&s.env);
        let mut member = true;
        for (k, want) in m.iter() {
            let Some(have) = space.get(k) else {
                return Err(ApiError::bad(format!(
                    "unknown observation_space property `{k}`; valid properties: name, shape, \
                     low, high, dtype"
                )));
            };
            member &= same(have, want);
        }
        Ok(ok_json(&json!({ "member": member })))
    })
}

async fn v1_close(State(app): AppState, Path(id): Path<String>) -> ApiResult<Response> {
    app.registry.remove(&id, false)?;
    Ok(no_content())
}

async fn v1_monitor() -> ApiError {
    ApiError::bad(
        "monitoring is not supported: gym's Monitor wrapper is gone from Gymnasium; record \
         episodes in the client (every step returns the observation, reward and info)",
    )
}

async fn v1_upload() -> ApiError {
    ApiError::bad("the OpenAI Gym scoreboard no longer exists; there is nothing to upload to")
}

async fn v1_shutdown() -> ApiError {
    ApiError::new(
        StatusCode::FORBIDDEN,
        "shutting the server down over HTTP is disabled; send SIGINT (Ctrl-C) or SIGTERM to \
         the server process",
    )
}

// ------------------------------------------------------------------------------------------
// v2: Gymnasium-native

async fn v2_info(State(app): AppState) -> Response {
    let c = &app.cfg;
    ok_json(&json!({
        "server": "glider-gym",
        "version": env!("CARGO_PKG_VERSION"),
        "env_ids": [ENV_ID],
        "options": glider_env::config::OPTIONS,
        "scenarios": glider_env::scenario::SCENARIOS,
        "presets": glider_env::params::PRESETS,
        "action_modes": glider_env::config::ACTION_MODES,
        "obs_names": OBS_NAMES,
        "info_names": INFO_NAMES,
        "encodings": wire::ENCODINGS,
        "auth": app.token.is_some(),
        "limits": {
            "max_envs": c.max_envs,
            "max_envs_per_client": c.max_envs_per_client,
            "max_batch_size": c.max_batch_size,
            "max_body_bytes": c.max_body_bytes,
            "max_substeps_per_request": c.max_substeps_per_request,
            "idle_timeout_s": c.idle_timeout_s,
        },
        "envs_hosted": app.registry.total_envs(),
    }))
}

async fn v2_list(State(app): AppState) -> Response {
    let items: Vec<Value> = app
        .registry
        .list()
        .into_iter()
        .map(|(id, batch, n)| {
            json!({"instance_id": id, "kind": if batch { "batch" } else { "env" }, "num_envs": n})
        })
        .collect();
    ok_json(&json!({ "instances": items, "envs_hosted": app.registry.total_envs() }))
}

const V2_CREATE: &[&str] = &["env_id", "options", "seed", "max_episode_steps"];

async fn v2_create(
    State(app): AppState,
    ConnectInfo(peer): Peer,
    body: Bytes,
) -> ApiResult<Response> {
    let v = wire::parse_body(&body)?;
    let m = wire::object(&v, "POST /v2/envs", Some(V2_CREATE))?;
    let e = make_single(&app, peer, &m)?;
    let out = match &*e.lock() {
        Instance::Single(s) => describe_single(&e.id, s),
        Instance::Batch(_) => Value::Null,
    };
    Ok((StatusCode::CREATED, ok_json(&out)).into_response())
}

async fn v2_get(State(app): AppState, Path(id): Path<String>) -> ApiResult<Response> {
    with_single(&app, &id, |s| {
        let mut d = describe_single(&id, s);
        d["world"] = serde_json::to_value(s.env.world()).unwrap_or(Value::Null);
        Ok(ok_json(&d))
    })
}

async fn v2_delete(State(app): AppState, Path(id): Path<String>) -> ApiResult<Response> {
    app.registry.remove(&id, false)?;
    Ok(no_content())
}

fn reset_options(v: Option<&Value>) -> ApiResult<()> {
    match v {
        None | Some(Value::Null) => Ok(()),
        Some(Value::Object(m)) if m.is_empty() => Ok(()),
        Some(Value::Object(m)) => Err(ApiError::bad(format!(
            "unknown reset option(s) {:?}; GliderDepth-v0 takes none (pass options when \
             creating the env)",
            m.keys().collect::<Vec<_>>()
        ))),
        Some(other) => Err(ApiError::bad(format!(
            "`options` must be an object or null, got {}",
            wire::kind(other)
        ))),
    }
}

async fn v2_reset(
    State(app): AppState,
    Path(id): Path<String>,
    body: Bytes,
) -> ApiResult<Response> {
    let v = wire::parse_body(&body)?;
    let m = wire::object(&v, "POST /v2/envs/{id}/reset", Some(&["seed", "options"]))?;
    let seed = wire::optional_seed(m.get("seed"), "seed")?;
    reset_options(m.get("options"))?;
    with_single(&app, &id, |s| {
        s.reset(seed);
        Ok(ok_json(&json!({
            "observation": s.env.observation(),
            "info": wire::info(&s.env, None),
            "seed": s.seed,
        })))
    })
}

async fn v2_step(State(app): AppState, Path(id): Path<String>, body: Bytes) -> ApiResult<Response> {
    let v = wire::parse_body(&body)?;
    let m = wire::object(&v, "POST /v2/envs/{id}/step", Some(&["action"]))?;
    let a = m
        .get("action")
        .ok_or_else(|| ApiError::bad("POST /v2/envs/{id}/step: `action` is required"))?;
    let action = wire::action(a, "action", false)?;
    with_single(&app, &id, |s| {
        let o = s.step(&action)?;
        Ok(ok_json(&json!({
            "observation": s.env.observation(),
            "reward": o.reward,
            "terminated": o.terminated,
            "truncated": o.truncated,
            "info": wire::info(&s.env, Some(&o)),
        })))
    })
}

// --- batches

const BATCH_CREATE: &[&str] = &["env_id", "num_envs", "options", "max_episode_steps"];

fn describe_batch(id: &str, b: &Batch) -> Value {
    let env = b.batch.env(0);
    json!({
        "batch_id": id,
        "env_id": ENV_ID,
        "num_envs": b.batch.num_envs(),
        "observation_space": wire::observation_space(env),
        "action_space": wire::action_space(env),
        "max_episode_steps": b.batch.max_episode_steps(),
        "obs_names": &OBS_NAMES[..b.batch.obs_dim()],
        "info_names": INFO_NAMES,
        "options": b.options,
        "config": serde_json::to_value(env.config()).unwrap_or(Value::Null),
        "seeds": if b.is_reset { json!(b.batch.seeds()) } else { Value::Null },
        "total_steps": b.total_steps,
    })
}

async fn batch_create(
    State(app): AppState,
    ConnectInfo(peer): Peer,
    body: Bytes,
) -> ApiResult<Response> {
    let v = wire::parse_body(&body)?;
    let m = wire::object(&v, "POST /v2/batches", Some(BATCH_CREATE))?;
    check_env_id(m.get("env_id"))?;
    let max = app.cfg.max_batch_size;
    let n = match m.get("num_envs") {
        None => {
            return Err(ApiError::bad(format!(
                "`num_envs` is required: an integer in [1, max_batch_size = {max}]"
            )))
        }
        Some(v) => v.as_u64().filter(|&n| n >= 1).ok_or_else(|| {
            ApiError::bad(format!(
                "invalid value for `num_envs`: {v} (must be an integer in [1, max_batch_size = \
                 {max}])"
            ))
        })?,
    };
    if n > app.cfg.max_batch_size as u64 {
        return Err(ApiError::bad(format!(
            "`num_envs` = {n} is more than max_batch_size = {}",
            app.cfg.max_batch_size
        )));
    }
    let n = n as usize;
    let options = m.get("options").cloned().unwrap_or(Value::Null);
    let limit = time_limit(m.get("max_episode_steps"))?;
    // validate the options (and the work per step) on one env before building n
    let probe = GliderEnv::from_json(&options)?;
    check_work(&app, n, probe.substeps_per_step())?;
    let batch = GliderBatch::from_json(&options, n)?.with_max_episode_steps(limit)?;
    let b = Batch {
        batch,
        options,
        is_reset: false,
        total_steps: 0,
    };
    let e = app
        .registry
        .insert(&app.cfg, peer.ip(), Instance::Batch(Box::new(b)))?;
    let out = match &*e.lock() {
        Instance::Batch(b) => describe_batch(&e.id, b),
        Instance::Single(_) => Value::Null,
    };
    Ok((StatusCode::CREATED, ok_json(&out)).into_response())
}

/// Run `f` on batch `id`, locked. A batch step is up to `max_substeps_per_request` of work
/// (and may use the rayon pool): the runtime is told this worker blocks, so its other tasks
/// move to another worker, but the step runs right here, without a hand-off to another
/// thread (which costs a wake-up each way).
async fn with_batch(
    app: Arc<App>,
    id: String,
    f: impl FnOnce(&mut Batch) -> ApiResult<Response>,
) -> ApiResult<Response> {
    let e = app.registry.batch(&id)?;
    let run = || {
        let out = match &mut *e.lock() {
            Instance::Batch(b) => f(b),
            Instance::Single(_) => Err(ApiError::not_found(format!("`{id}` is a single env"))),
        };
        app.registry.touch(&e);
        out
    };
    match tokio::runtime::Handle::current().runtime_flavor() {
        tokio::runtime::RuntimeFlavor::MultiThread => tokio::task::block_in_place(run),
        _ => run(),
    }
}

async fn batch_get(State(app): AppState, Path(id): Path<String>) -> ApiResult<Response> {
    let id2 = id.clone();
    with_batch(app, id, move |b| Ok(ok_json(&describe_batch(&id2, b)))).await
}

async fn batch_delete(State(app): AppState, Path(id): Path<String>) -> ApiResult<Response> {
    app.registry.remove(&id, true)?;
    Ok(no_content())
}

/// `[[index, seed], ...]`: the seed env `index` is autoreset with when its episode ends.
fn next_seeds(v: Option<&Value>, n: usize) -> ApiResult<Vec<(usize, u64)>> {
    let items = match v {
        None | Some(Value::Null) => return Ok(Vec::new()),
        Some(Value::Array(a)) => a,
        Some(other) => {
            return Err(ApiError::bad(format!(
                "`next_seeds` must be a list of [index, seed] pairs, got {}",
                wire::kind(other)
            )))
        }
    };
    items
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let pair = p.as_array().filter(|p| p.len() == 2).ok_or_else(|| {
                ApiError::bad(format!("`next_seeds[{k}]` must be an [index, seed] pair"))
            })?;
            let i = pair[0]
                .as_u64()
                .filter(|&i| (i as usize) < n && i < n as u64)
                .ok_or_else(|| {
                    ApiError::bad(format!(
                        "`next_seeds[{k}][0]` must be an env index < num_envs = {n}"
                    ))
                })?;
            Ok((
                i as usize,
                wire::seed(&pair[1], &format!("next_seeds[{k}][1]"))?,
            ))
        })
        .collect()
}

#[derive(Serialize)]
struct BatchObs<'a> {
    observations: F64s<'a>,
    info: InfoColumns<'a>,
    seeds: Vec<u64>,
}

async fn batch_reset(
    State(app): AppState,
    Path(id): Path<String>,
    body: Bytes,
) -> ApiResult<Response> {
    let v = wire::parse_body(&body)?;
    let m = wire::object(
        &v,
        "POST /v2/batches/{id}/reset",
        Some(&["seed", "indices", "next_seeds", "options", "encoding"]),
    )?
    .into_owned();
    reset_options(m.get("options"))?;
    let enc = wire::encoding(m.get("encoding"))?;
    with_batch(app, id, move |b| {
        let n = b.batch.num_envs();
        // one seed (or None: its next seed) per env
        let explicit: Vec<Option<u64>> = match m.get("seed") {
            None | Some(Value::Null) => vec![None; n],
            Some(Value::Array(a)) => {
                if a.len() != n {
                    return Err(ApiError::bad(format!(
                        "`seed`: a list of {} seed(s); need one per env (num_envs = {n})",
                        a.len()
                    )));
                }
                a.iter()
                    .enumerate()
                    .map(|(i, s)| wire::optional_seed(Some(s), &format!("seed[{i}]")))
                    .collect::<ApiResult<_>>()?
            }
            Some(s) => {
                let s = wire::seed(s, "seed")?;
                if s.checked_add(n as u64 - 1).is_none() {
                    return Err(ApiError::bad(format!(
                        "`seed` = {s}: seed + {} overflows a u64",
                        n - 1
                    )));
                }
                (0..n as u64).map(|i| Some(s + i)).collect()
            }
        };
        let indices: Option<Vec<usize>> = match m.get("indices") {
            None | Some(Value::Null) => None,
            Some(Value::Array(a)) if !a.is_empty() => Some(
                a.iter()
                    .map(|i| {
                        i.as_u64()
                            .filter(|&i| i < n as u64)
                            .map(|i| i as usize)
                            .ok_or_else(|| {
                                ApiError::bad(format!(
                                    "`indices` must be env indices < num_envs = {n}, got {i}"
                                ))
                            })
                    })
                    .collect::<ApiResult<_>>()?,
            ),
            Some(_) => {
                return Err(ApiError::bad(
                    "`indices` must be a non-empty list of env indices, or null for all",
                ))
            }
        };
        if indices.is_some() && !b.is_reset {
            return Err(ApiError::conflict(
                "reset() of all envs must come before a reset of some `indices`",
            ));
        }
        let pending = next_seeds(m.get("next_seeds"), n)?;
        let chained = b.batch.next_seeds();
        let base = rand::rng().random::<u64>() >> 1;
        let seed_of = |i: usize| {
            explicit[i].unwrap_or(if b.is_reset {
                chained[i]
            } else {
                base + i as u64
            })
        };
        match &indices {
            None => {
                let seeds: Vec<u64> = (0..n).map(seed_of).collect();
                b.batch.reset_with_seeds(&seeds)?;
            }
            Some(idx) => {
                let seeds: Vec<u64> = idx.iter().map(|&i| seed_of(i)).collect();
                b.batch.reset_envs(idx, &seeds)?;
            }
        }
        b.is_reset = true;
        for (i, s) in pending {
            b.batch.set_next_seed(i, s)?;
        }
        Ok(ok_json(&BatchObs {
            observations: F64s::rows(b.batch.observations(), b.batch.obs_dim(), enc),
            info: InfoColumns {
                infos: b.batch.infos(),
                enc,
            },
            seeds: b.batch.seeds(),
        }))
    })
    .await
}

#[derive(Serialize)]
struct BatchStep<'a> {
    observations: F64s<'a>,
    rewards: F64s<'a>,
    terminated: Bools<'a>,
    truncated: Bools<'a>,
    info: InfoColumns<'a>,
    ended: Vec<usize>,
    final_observations: F64s<'a>,
    final_infos: Vec<Map<String, Value>>,
}

async fn batch_step(
    State(app): AppState,
    Path(id): Path<String>,
    body: Bytes,
) -> ApiResult<Response> {
    let v = wire::parse_body(&body)?;
    let mut m = wire::object(
        &v,
        "POST /v2/batches/{id}/step",
        Some(&["actions", "next_seeds", "encoding"]),
    )?
    .into_owned();
    let enc = wire::encoding(m.get("encoding"))?;
    let acts = m
        .remove("actions")
        .ok_or_else(|| ApiError::bad("POST /v2/batches/{id}/step: `actions` is required"))?;
    with_batch(app, id, move |b| {
        if !b.is_reset {
            return Err(ApiError::conflict("reset() must be called before step()"));
        }
        let (n, dim, d) = (b.batch.num_envs(), b.batch.action_dim(), b.batch.obs_dim());
        let actions = wire::actions(&acts, n, dim)?;
        b.batch.check_actions(&actions)?;
        let pending = next_seeds(m.get("next_seeds"), n)?;
        for (i, s) in pending {
            b.batch.set_next_seed(i, s)?;
        }
        b.batch.step(&actions)?;
        b.total_steps += 1;
        let ended: Vec<usize> = (0..n).filter(|&i| b.batch.ended(i)).collect();
        let mut finals = Vec::with_capacity(ended.len() * d);
        let mut final_infos = Vec::with_capacity(ended.len());
        for &i in &ended {
            if let (Some(o), Some(env)) = (b.batch.final_observation(i), b.batch.final_env(i)) {
                finals.extend_from_slice(o);
                final_infos.push(wire::info(env, Some(b.batch.outcome(i))));
            }
        }
        Ok(ok_json(&BatchStep {
            observations: F64s::rows(b.batch.observations(), d, enc),
            rewards: F64s::flat(b.batch.rewards(), enc),
            terminated: Bools(b.batch.terminated(), enc),
            truncated: Bools(b.batch.truncated(), enc),
            info: InfoColumns {
                infos: b.batch.infos(),
                enc,
            },
            ended,
            final_observations: F64s::rows(&finals, d, enc),
            final_infos,
        }))
    })
    .await
}

async fn openapi() -> Response {
    ok_json(&crate::openapi::document())
}

// ------------------------------------------------------------------------------------------
// middleware and the router

/// Bearer-token check on every route (constant-time comparison).
async fn auth(State(app): AppState, req: Request, next: Next) -> Response {
    if let Some(token) = &app.token {
        let given = req
            .headers()
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|s| s.strip_prefix("Bearer "));
        let ok = given.is_some_and(|g| {
            g.len() == token.len()
                && g.bytes()
                    .zip(token.bytes())
                    .fold(0u8, |acc, (a, b)| acc | (a ^ b))
                    == 0
        });
        if !ok {
            let mut r = json_error(
                StatusCode::UNAUTHORIZED,
                if given.is_some() {
                    "wrong bearer token"
                } else {
                    "this server requires `Authorization: Bearer <token>` (the token it was \
                     started with: --token or GLIDER_GYM_TOKEN)"
                },
            );
            r.headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
            return r;
        }
    }
    next.run(req).await
}

/// Every error answer is JSON `{"message"}`, also those of the framework (405, 413, bad
/// paths), naming what was wrong.
async fn json_errors(State(app): AppState, req: Request, next: Next) -> Response {
    let method = req.method().clone();
    let path = req.uri().path().to_string();
    let res = next.run(req).await;
    let status = res.status();
    let is_json = res
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes().starts_with(b"application/json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return res;
    }
    let (parts, body) = res.into_parts();
    let text = axum::body::to_bytes(body, 64 * 1024)
        .await
        .unwrap_or_default();
    let text = String::from_utf8_lossy(&text);
    let message = match status {
        StatusCode::METHOD_NOT_ALLOWED => {
            let allow = parts
                .headers
                .get(header::ALLOW)
                .and_then(|v| v.to_str().ok())
                .unwrap_or("");
            if allow.is_empty() {
                format!("method {method} is not allowed on {path}")
            } else {
                format!("method {method} is not allowed on {path} (allowed: {allow})")
            }
        }
        StatusCode::PAYLOAD_TOO_LARGE => format!(
            "the request body is larger than max_body_bytes = {} bytes",
            app.cfg.max_body_bytes
        ),
        _ => format!("{method} {path}: {text}"),
    };
    let mut r = json_error(status, &message);
    if let Some(allow) = parts.headers.get(header::ALLOW) {
        r.headers_mut().insert(header::ALLOW, allow.clone());
    }
    r
}

async fn fallback(method: Method, uri: axum::http::Uri) -> ApiError {
    ApiError::not_found(format!(
        "no route {method} {}; the routes are listed in GET /openapi.json",
        uri.path()
    ))
}

/// Serve `path` both with and without its trailing slash (Flask redirects the other form;
/// gym-http-api's clients use both).
fn both(r: Router<Arc<App>>, path: &str, m: MethodRouter<Arc<App>>) -> Router<Arc<App>> {
    let other = match path.strip_suffix('/') {
        Some(p) => p.to_string(),
        None => format!("{path}/"),
    };
    r.route(path, m.clone()).route(&other, m)
}

pub fn router(app: Arc<App>) -> Router {
    let mut r = Router::new();
    let v1 = "/v1/envs/{instance_id}";
    let routes: Vec<(String, MethodRouter<Arc<App>>)> = vec![
        ("/v1/envs/".into(), post(v1_create).get(v1_list)),
        (format!("{v1}/reset/"), post(v1_reset)),
        (format!("{v1}/step/"), post(v1_step)),
        (format!("{v1}/action_space/"), get(v1_action_space)),
        (format!("{v1}/action_space/sample"), get(v1_sample)),
        (
            format!("{v1}/action_space/contains/{{x}}"),
            get(v1_contains),
        ),
        (
            format!("{v1}/observation_space/"),
            get(v1_observation_space),
        ),
        (
            format!("{v1}/observation_space/contains"),
            post(v1_observation_contains),
        ),
        (format!("{v1}/close/"), post(v1_close)),
        (format!("{v1}/monitor/start/"), post(v1_monitor)),
        (format!("{v1}/monitor/close/"), post(v1_monitor)),
        ("/v1/upload/".into(), post(v1_upload)),
        ("/v1/shutdown/".into(), post(v1_shutdown)),
        ("/v2".into(), get(v2_info)),
        ("/v2/envs".into(), get(v2_list).post(v2_create)),
        (
            "/v2/envs/{instance_id}".into(),
            get(v2_get).delete(v2_delete),
        ),
        ("/v2/envs/{instance_id}/reset".into(), post(v2_reset)),
        ("/v2/envs/{instance_id}/step".into(), post(v2_step)),
        ("/v2/batches".into(), post(batch_create)),
        (
            "/v2/batches/{batch_id}".into(),
            get(batch_get).delete(batch_delete),
        ),
        ("/v2/batches/{batch_id}/reset".into(), post(batch_reset)),
        ("/v2/batches/{batch_id}/step".into(), post(batch_step)),
    ];
    for (path, m) in routes {
        r = both(r, &path, m);
    }
    r.route("/openapi.json", get(openapi))
        .fallback(fallback)
        .layer(DefaultBodyLimit::max(app.cfg.max_body_bytes))
        .layer(middleware::from_fn_with_state(app.clone(), auth))
        .layer(middleware::from_fn_with_state(app.clone(), json_errors))
        .with_state(app)
}
