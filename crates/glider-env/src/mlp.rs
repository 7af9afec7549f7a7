//! Exported policies run natively: the torch-free MLP of `python/glider_gym/export.py`
//! (`format: "glider-gym-policy"`, version 1), evaluated exactly as its numpy reference
//! `ExportedPolicy._act` does, and a native parallel rollout of it producing episode records.
//!
//! Evaluation, per observation x (f64 throughout):
//! 1. `obs_normalization` (if any): `x = clip((x − mean) / sqrt(var + epsilon), −clip, clip)`;
//! 2. `obs_scale` (if any): `x = x · scale`;
//! 3. each layer: `x = act(W x + b)` (W is `[out][in]`), activations `identity`, `tanh`,
//!    `relu`, `elu` (`expm1` for x ≤ 0), `leaky_relu` (slope 0.01);
//! 4. `output`: `"clip"` clips to the action box, `"rescale"` maps [−1, 1] linearly onto it
//!    (`low + 0.5·(x + 1)·(high − low)`).
//!
//! The dot products are summed in input order; numpy's matmul (BLAS) may group the sum
//! differently, so the two agree to rounding, not bit for bit (tests/test_records.py measures
//! the difference).

use serde::Deserialize;
use serde_json::Value;

use crate::config::EnvConfig;
use crate::env::GliderEnv;
use crate::episode::EpisodeRecord;
use crate::error::{GliderError, Result};
use crate::lanes::{rollout_lanes, LanePolicy, TraceRow};

pub const FORMAT: &str = "glider-gym-policy";
pub const FORMAT_VERSION: u64 = 1;
pub const ACTIVATIONS: &[&str] = &["identity", "tanh", "relu", "elu", "leaky_relu"];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Activation {
    Identity,
    Tanh,
    Relu,
    Elu,
    LeakyRelu,
}

impl Activation {
    fn parse(name: &str, layer: usize) -> Result<Self> {
        Ok(match name {
            "identity" => Activation::Identity,
            "tanh" => Activation::Tanh,
            "relu" => Activation::Relu,
            "elu" => Activation::Elu,
            "leaky_relu" => Activation::LeakyRelu,
            _ => {
                return Err(GliderError::unknown(
                    &format!("network.layers[{layer}].activation"),
                    name,
                    ACTIVATIONS,
                ))
            }
        })
    }

    #[inline(always)]
    fn apply(self, x: f64) -> f64 {
        match self {
            Activation::Identity => x,
            Activation::Tanh => x.tanh(),
            // np.maximum(x, 0.0): NaN stays NaN, −0.0 vs 0.0 as numpy
            Activation::Relu => {
                if x > 0.0 || x.is_nan() {
                    x
                } else {
                    0.0
                }
            }
            Activation::Elu => {
                if x > 0.0 {
                    x
                } else {
                    x.min(0.0).exp_m1()
                }
            }
            Activation::LeakyRelu => {
                if x > 0.0 {
                    x
                } else {
                    0.01 * x
                }
            }
        }
    }
}

/// Outputs of a layer computed together (see [`Layer::blocks`]).
const BLOCK: usize = 16;

#[derive(Debug, Clone)]
struct Layer {
    /// The weights by blocks of [`BLOCK`] output rows, each block input-major: element
    /// `(b·inputs + i)·BLOCK + k` is W[b·BLOCK + k][i] (zero past the last row). One input's
    /// weights for a block's rows are contiguous, so the rows' sums advance together in vector
    /// registers, each still summed alone in input order (bit for bit one row at a time).
    blocks: Vec<f64>,
    bias: Vec<f64>,
    inputs: usize,
    activation: Activation,
}

impl Layer {
    fn new(weight: &[Vec<f64>], bias: Vec<f64>, inputs: usize, activation: Activation) -> Self {
        let nblocks = weight.len().div_ceil(BLOCK);
        let mut blocks = vec![0.0; nblocks * inputs * BLOCK];
        for (j, row) in weight.iter().enumerate() {
            let (b, k) = (j / BLOCK, j % BLOCK);
            for (i, w) in row.iter().enumerate() {
                blocks[(b * inputs + i) * BLOCK + k] = *w;
            }
        }
        Layer {
            blocks,
            bias,
            inputs,
            activation,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Output {
    Clip,
    Rescale,
}

/// An exported policy network with its input scaling and action mapping.
#[derive(Debug, Clone)]
pub struct Mlp {
    pub name: String,
    pub obs_dim: usize,
    pub act_dim: usize,
    obs_scale: Option<Vec<f64>>,
    /// (mean, sqrt(var + eps), clip)
    normalization: Option<(Vec<f64>, Vec<f64>, f64)>,
    layers: Vec<Layer>,
    output: Output,
    low: Vec<f64>,
    high: Vec<f64>,
    widest: usize,
}

#[derive(Deserialize)]
struct SpaceDoc {
    shape: Vec<usize>,
    low: Vec<f64>,
    high: Vec<f64>,
}

#[derive(Deserialize)]
struct NormDoc {
    mean: Vec<f64>,
    var: Vec<f64>,
    epsilon: f64,
    clip: f64,
}

#[derive(Deserialize)]
struct LayerDoc {
    weight: Vec<Vec<f64>>,
    bias: Vec<f64>,
    activation: String,
}

#[derive(Deserialize)]
struct NetworkDoc {
    obs_scale: Option<Vec<f64>>,
    obs_normalization: Option<NormDoc>,
    layers: Vec<LayerDoc>,
    output: String,
}

fn bad(field: &str, why: &str) -> GliderError {
    GliderError::invalid(field, "(exported policy)", why)
}

impl Mlp {
    /// From an exported policy document (the whole file's JSON). Checks the format, the
    /// shapes and that all weights are finite; the weights' hash is checked by the Python
    /// loader (`export.read_exported`).
    pub fn from_json(doc: &Value) -> Result<Self> {
        let json_err = |what: &str, e: serde_json::Error| GliderError::Json {
            what: format!("exported policy {what}"),
            message: e.to_string(),
        };
        if doc.get("format").and_then(Value::as_str) != Some(FORMAT) {
            return Err(bad("format", &format!("must be \"{FORMAT}\"")));
        }
        if doc.get("format_version").and_then(Value::as_u64) != Some(FORMAT_VERSION) {
            return Err(bad(
                "format_version",
                &format!("this glider-gym reads version {FORMAT_VERSION}"),
            ));
        }
        let get = |k: &str| doc.get(k).cloned().unwrap_or(Value::Null);
        let obs: SpaceDoc = serde_json::from_value(get("observation_space"))
            .map_err(|e| json_err("observation_space", e))?;
        let act: SpaceDoc =
            serde_json::from_value(get("action_space")).map_err(|e| json_err("action_space", e))?;
        let net: NetworkDoc =
            serde_json::from_value(get("network")).map_err(|e| json_err("network", e))?;
        let (obs_dim, act_dim) = match (obs.shape.as_slice(), act.shape.as_slice()) {
            ([o], [a]) => (*o, *a),
            _ => return Err(bad("observation_space.shape", "spaces must be 1-d")),
        };
        if act.low.len() != act_dim || act.high.len() != act_dim {
            return Err(bad("action_space", "low/high do not match the shape"));
        }
        if obs.low.len() != obs_dim || obs.high.len() != obs_dim {
            return Err(bad("observation_space", "low/high do not match the shape"));
        }
        let output = match net.output.as_str() {
            "clip" => Output::Clip,
            "rescale" => Output::Rescale,
            other => {
                return Err(GliderError::unknown(
                    "network.output",
                    other,
                    &["clip", "rescale"],
                ))
            }
        };
        if let Some(s) = &net.obs_scale {
            if s.len() != obs_dim {
                return Err(bad("network.obs_scale", "needs one value per observation"));
            }
        }
        let normalization = match net.obs_normalization {
            None => None,
            Some(n) => {
                if n.mean.len() != obs_dim || n.var.len() != obs_dim {
                    return Err(bad(
                        "network.obs_normalization",
                        "needs one mean and var per observation",
                    ));
                }
                let std = n.var.iter().map(|v| (v + n.epsilon).sqrt()).collect();
                Some((n.mean, std, n.clip))
            }
        };
        if net.layers.is_empty() {
            return Err(bad("network.layers", "the network has no layers"));
        }
        let mut width = obs_dim;
        let mut widest = obs_dim;
        let mut layers = Vec::with_capacity(net.layers.len());
        for (i, l) in net.layers.into_iter().enumerate() {
            let out = l.weight.len();
            if out == 0 || l.bias.len() != out || l.weight.iter().any(|r| r.len() != width) {
                return Err(bad(
                    &format!("network.layers[{i}]"),
                    &format!("weight/bias do not take {width} inputs"),
                ));
            }
            if !l
                .weight
                .iter()
                .flatten()
                .chain(&l.bias)
                .all(|v| v.is_finite())
            {
                return Err(bad(
                    &format!("network.layers[{i}]"),
                    "has non-finite weights",
                ));
            }
            let activation = Activation::parse(&l.activation, i)?;
            layers.push(Layer::new(&l.weight, l.bias, width, activation));
            width = out;
            widest = widest.max(out);
        }
        if width != act_dim {
            return Err(bad(
                "network.layers",
                &format!("the network outputs {width} values for actions of shape ({act_dim},)"),
            ));
        }
        let name = doc
            .get("name")
            .and_then(Value::as_str)
            .unwrap_or("mlp")
            .to_string();
        Ok(Mlp {
            name,
            obs_dim,
            act_dim,
            obs_scale: net.obs_scale,
            normalization,
            layers,
            output,
            low: act.low,
            high: act.high,
            widest,
        })
    }

    /// Scratch buffers for [`Self::act_into`] (two of the widest layer).
    pub fn scratch(&self) -> [Vec<f64>; 2] {
        [vec![0.0; self.widest], vec![0.0; self.widest]]
    }

    /// The action for one observation, written into `action` (`act_dim` values).
    #[inline(always)]
    pub fn act_into(&self, obs: &[f64], scratch: &mut [Vec<f64>; 2], action: &mut [f64]) {
        let [a, b] = scratch;
        let x = &mut a[..self.obs_dim];
        x.copy_from_slice(obs);
        if let Some((mean, std, clip)) = &self.normalization {
            for ((v, m), s) in x.iter_mut().zip(mean).zip(std) {
                *v = ((*v - m) / s).clamp(-clip, *clip);
            }
        }
        if let Some(scale) = &self.obs_scale {
            for (v, s) in x.iter_mut().zip(scale) {
                *v *= s;
            }
        }
        let (mut cur, mut next) = (a, b);
        for l in &self.layers {
            let (n, out) = (l.inputs, l.bias.len());
            let x = &cur[..n];
            for (b, w) in l.blocks.chunks_exact(n * BLOCK).enumerate() {
                let mut acc = [0.0f64; BLOCK];
                for (v, wi) in x.iter().zip(w.chunks_exact(BLOCK)) {
                    for (a, w) in acc.iter_mut().zip(wi) {
                        *a += v * w;
                    }
                }
                let j0 = b * BLOCK;
                let rows = next[j0..out].iter_mut().zip(&l.bias[j0..]).zip(acc);
                for ((y, bias), a) in rows {
                    *y = l.activation.apply(a + bias);
                }
            }
            std::mem::swap(&mut cur, &mut next);
        }
        for (k, o) in action.iter_mut().enumerate() {
            let x = cur[k];
            *o = match self.output {
                Output::Clip => clip_like_numpy(x, self.low[k], self.high[k]),
                Output::Rescale => self.low[k] + 0.5 * (x + 1.0) * (self.high[k] - self.low[k]),
            };
        }
    }

    /// The action for one observation.
    pub fn act(&self, obs: &[f64]) -> Vec<f64> {
        let mut scratch = self.scratch();
        let mut a = vec![0.0; self.act_dim];
        self.act_into(obs, &mut scratch, &mut a);
        a
    }
}

/// `np.clip(x, lo, hi)` = min(max(x, lo), hi), NaN propagating.
#[inline(always)]
fn clip_like_numpy(x: f64, lo: f64, hi: f64) -> f64 {
    if x.is_nan() {
        x
    } else {
        x.max(lo).min(hi)
    }
}

/// Run one episode of `mlp` in `env` from `seed` (reset(seed), then action = mlp(obs);
/// env.step(action) to the end) with metrics on; returns its record.
pub fn run_mlp_episode(env: &mut GliderEnv, mlp: &Mlp, seed: u64) -> Result<EpisodeRecord> {
    run_mlp_episode_observed(env, mlp, seed, |_| {})
}

/// [`run_mlp_episode`], calling `observe(env)` after the reset and after every step (the same
/// episode: the observer only reads the env).
pub fn run_mlp_episode_observed(
    env: &mut GliderEnv,
    mlp: &Mlp,
    seed: u64,
    mut observe: impl FnMut(&GliderEnv),
) -> Result<EpisodeRecord> {
    check_dims(env, mlp)?;
    env.set_metrics(true);
    env.reset(seed);
    observe(env);
    let mut scratch = mlp.scratch();
    let mut action = vec![0.0; mlp.act_dim];
    loop {
        mlp.act_into(env.observation(), &mut scratch, &mut action);
        check_action_finite(mlp, env, &action)?;
        let o = env.step(&action)?;
        observe(env);
        if o.terminated || o.truncated {
            break;
        }
    }
    EpisodeRecord::from_env(env, false)
}

fn check_dims(env: &GliderEnv, mlp: &Mlp) -> Result<()> {
    if env.obs_dim() != mlp.obs_dim || env.action_dim() != mlp.act_dim {
        return Err(GliderError::invalid(
            "policy",
            &mlp.name,
            &format!(
                "it takes observations of shape ({},) and gives actions of shape ({},), but the \
                 env has ({},) and ({},)",
                mlp.obs_dim,
                mlp.act_dim,
                env.obs_dim(),
                env.action_dim()
            ),
        ));
    }
    Ok(())
}

/// Roll `mlp` out over `seeds` in parallel (rayon), one fresh env of `cfg` per episode;
/// records in the order of `seeds`, independent of the number of threads.
pub fn rollout_mlp(cfg: &EnvConfig, mlp: &Mlp, seeds: &[u64]) -> Result<Vec<EpisodeRecord>> {
    Ok(rollout_mlp_traced(cfg, mlp, seeds, 0)?.0)
}

/// [`rollout_mlp`] with the depth trace of the first seed's episode from the same run: (t, z,
/// target) after the reset, after every `trace_every`-th control step and after the last
/// (none with `trace_every` = 0).
pub fn rollout_mlp_traced(
    cfg: &EnvConfig,
    mlp: &Mlp,
    seeds: &[u64],
    trace_every: u64,
) -> Result<(Vec<EpisodeRecord>, Vec<TraceRow>)> {
    let proto = GliderEnv::new(cfg.clone())?;
    check_dims(&proto, mlp)?;
    let actor = MlpActor::new(mlp);
    rollout_lanes(&proto, &actor, seeds, trace_every, |env| {
        EpisodeRecord::from_env(env, false)
    })
}

/// An exported policy as a lane policy (its own scratch buffers), with
/// [`run_mlp_episode`]'s check of the actions.
#[derive(Clone)]
pub(crate) struct MlpActor<'a> {
    mlp: &'a Mlp,
    scratch: [Vec<f64>; 2],
}

impl<'a> MlpActor<'a> {
    pub(crate) fn new(mlp: &'a Mlp) -> Self {
        MlpActor {
            mlp,
            scratch: mlp.scratch(),
        }
    }
}

impl LanePolicy for MlpActor<'_> {
    fn reset(&mut self) {}
    #[inline(always)]
    fn act(&mut self, env: &GliderEnv, action: &mut [f64]) -> Result<()> {
        self.mlp
            .act_into(env.observation(), &mut self.scratch, action);
        check_action_finite(self.mlp, env, action)
    }
}

fn check_action_finite(mlp: &Mlp, env: &GliderEnv, action: &[f64]) -> Result<()> {
    if action.iter().any(|a| !a.is_finite()) {
        return Err(GliderError::InvalidAction(format!(
            "policy {} returned a non-finite action {action:?} at step {}",
            mlp.name,
            env.steps()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn doc(layers: Value, output: &str, norm: Value, scale: Value) -> Value {
        json!({
            "format": FORMAT, "format_version": 1, "name": "t", "algo": "ppo",
            "observation_space": {"shape": [2], "low": [-9.0, -9.0], "high": [9.0, 9.0]},
            "action_space": {"shape": [1], "low": [-1.0], "high": [1.0]},
            "network": {"obs_scale": scale, "obs_normalization": norm, "layers": layers,
                        "output": output},
        })
    }

    #[test]
    fn evaluates_layers_scaling_and_outputs() {
        let layers = json!([
            {"weight": [[1.0, 2.0], [-1.0, 0.5]], "bias": [0.1, -0.2], "activation": "tanh"},
            {"weight": [[3.0, -1.0]], "bias": [0.05], "activation": "identity"}
        ]);
        let m =
            Mlp::from_json(&doc(layers.clone(), "clip", Value::Null, json!([0.5, 2.0]))).unwrap();
        let x = [0.3, -0.1];
        let (x0, x1) = (0.3 * 0.5, -0.1 * 2.0);
        let h0 = (x0 * 1.0 + x1 * 2.0 + 0.1f64).tanh();
        let h1 = (-x0 + x1 * 0.5 - 0.2f64).tanh();
        let y = h0 * 3.0 - h1 + 0.05;
        assert_eq!(m.act(&x), vec![y.clamp(-1.0, 1.0)]);
        // clipping to the box
        assert_eq!(m.act(&[9.0, 9.0]), vec![1.0]);
        // rescale with a normalisation
        let norm = json!({"mean": [1.0, -1.0], "var": [4.0, 0.25], "epsilon": 1e-8, "clip": 0.5});
        let m = Mlp::from_json(&doc(layers, "rescale", norm, Value::Null)).unwrap();
        let n0 = ((2.0 - 1.0) / (4.0f64 + 1e-8).sqrt()).clamp(-0.5, 0.5);
        let n1 = ((-1.0 + 1.0) / (0.25f64 + 1e-8).sqrt()).clamp(-0.5, 0.5);
        let h0 = (n0 + n1 * 2.0 + 0.1f64).tanh();
        let h1 = (-n0 + n1 * 0.5 - 0.2f64).tanh();
        let y = h0 * 3.0 - h1 + 0.05;
        assert_eq!(m.act(&[2.0, -1.0]), vec![-1.0 + 0.5 * (y + 1.0) * 2.0]);
    }

    #[test]
    fn activations() {
        use Activation::*;
        assert_eq!(Relu.apply(-2.0), 0.0);
        assert_eq!(Relu.apply(2.0), 2.0);
        assert_eq!(Elu.apply(-1.0), (-1.0f64).exp_m1());
        assert_eq!(LeakyRelu.apply(-2.0), -0.02);
        assert_eq!(Identity.apply(-2.0), -2.0);
    }

    #[test]
    fn bad_documents_name_the_problem() {
        let ok = json!([{"weight": [[1.0, 2.0]], "bias": [0.0], "activation": "tanh"}]);
        let cases = [
            (
                doc(
                    json!([{"weight": [[1.0]], "bias": [0.0], "activation": "tanh"}]),
                    "clip",
                    Value::Null,
                    Value::Null,
                ),
                "layers[0]",
            ),
            (
                doc(
                    json!([{"weight": [[1.0, 2.0]], "bias": [0.0], "activation": "gelu"}]),
                    "clip",
                    Value::Null,
                    Value::Null,
                ),
                "gelu",
            ),
            (
                doc(ok.clone(), "squash", Value::Null, Value::Null),
                "output",
            ),
            (
                doc(ok.clone(), "clip", Value::Null, json!([1.0])),
                "obs_scale",
            ),
            (
                doc(json!([]), "clip", Value::Null, Value::Null),
                "no layers",
            ),
        ];
        for (d, what) in cases {
            let e = Mlp::from_json(&d).unwrap_err().to_string();
            assert!(e.contains(what), "{what}: {e}");
        }
        let mut d = doc(ok, "clip", Value::Null, Value::Null);
        d["format"] = json!("other");
        assert!(Mlp::from_json(&d)
            .unwrap_err()
            .to_string()
            .contains("format"));
    }

    #[test]
    fn native_rollout_matches_a_step_loop() {
        // a linear depth controller as an MLP: a = clip(0.1·(target − depth))
        let d = json!({
            "format": FORMAT, "format_version": 1, "name": "lin", "algo": "ppo",
            "observation_space": {"shape": [8], "low": vec![-1e3; 8], "high": vec![1e3; 8]},
            "action_space": {"shape": [1], "low": [-1.0], "high": [1.0]},
            "network": {"obs_scale": null, "obs_normalization": null, "output": "clip",
                        "layers": [{"weight": [[0.0, 0.0, 0.1, -1.0, 0.0, 0.0, 0.0, 0.0]],
                                    "bias": [0.0], "activation": "identity"}]},
        });
        let m = Mlp::from_json(&d).unwrap();
        let cfg =
            EnvConfig::from_json(&json!({"scenario": {"base": "random", "duration_s": 120.0},
                                                "control_dt": 0.5}))
            .unwrap();
        let recs = rollout_mlp(&cfg, &m, &[5, 6]).unwrap();
        let mut env = GliderEnv::new(cfg).unwrap();
        env.set_metrics(true);
        env.reset(6);
        loop {
            let a = m.act(env.observation());
            let o = env.step(&a).unwrap();
            if o.terminated || o.truncated {
                break;
            }
        }
        let by_hand = EpisodeRecord::from_env(&env, false).unwrap();
        assert_eq!(recs[1].to_json().unwrap(), by_hand.to_json().unwrap());
        assert_eq!(recs[1].episode_return, -recs[1].cost.total);
        // wrong dims
        let c2 = EnvConfig::from_json(&json!({"observe_velocities": true})).unwrap();
        assert!(rollout_mlp(&c2, &m, &[0])
            .unwrap_err()
            .to_string()
            .contains("shape"));
    }

    /// Rows evaluated four at a time give exactly the sums of one row at a time (widths that
    /// are and are not multiples of 4).
    #[test]
    fn blocked_rows_are_bit_identical_to_one_row_at_a_time() {
        let mut seed = 12345u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let sizes = [(13usize, 9usize), (9, 8), (8, 3)];
        let mut layers = Vec::new();
        let mut raw = Vec::new();
        for &(inputs, out) in &sizes {
            let w: Vec<Vec<f64>> = (0..out)
                .map(|_| (0..inputs).map(|_| rnd()).collect())
                .collect();
            let b: Vec<f64> = (0..out).map(|_| rnd()).collect();
            layers.push(json!({"weight": w, "bias": b, "activation": "tanh"}));
            raw.push((w, b));
        }
        let mut d = doc(Value::Array(layers), "clip", Value::Null, Value::Null);
        d["observation_space"] =
            json!({"shape": [13], "low": vec![-9.0; 13], "high": vec![9.0; 13]});
        d["action_space"] = json!({"shape": [3], "low": vec![-9.0; 3], "high": vec![9.0; 3]});
        let m = Mlp::from_json(&d).unwrap();
        for _ in 0..50 {
            let obs: Vec<f64> = (0..13).map(|_| 3.0 * rnd()).collect();
            let mut x = obs.clone();
            for (w, b) in &raw {
                x = w
                    .iter()
                    .zip(b)
                    .map(|(row, bj)| {
                        let mut acc = 0.0;
                        for (wi, xi) in row.iter().zip(&x) {
                            acc += xi * wi;
                        }
                        (acc + bj).tanh()
                    })
                    .collect();
            }
            let want: Vec<u64> = x.iter().map(|v| v.clamp(-9.0, 9.0).to_bits()).collect();
            let got: Vec<u64> = m.act(&obs).iter().map(|v| v.to_bits()).collect();
            assert_eq!(got, want);
        }
    }
}
