//! Reference policies (the paper's depth controllers driving U1 at the physics rate) and the
//! native parallel rollout over seeds.

use glider_controllers::{Controller, ReferenceController};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::config::{ActionMode, EnvConfig};
use crate::dynamics::{Q, THETA, U, W, X, Z};
use crate::env::GliderEnv;
use crate::episode::EpisodeRecord;
use crate::error::{GliderError, Result};
use crate::lanes::{rollout_lanes, LanePolicy, TraceRow};
use crate::metrics::EpisodeMetrics;

/// A depth controller as a policy: observation → normalised buoyancy action.
#[derive(Debug, Clone)]
pub struct ReferencePolicy {
    controller: ReferenceController,
    /// The U1 limits the action is normalised to (the env's).
    pub u1_limits: [f64; 2],
}

impl ReferencePolicy {
    /// Build a registered controller (`glider_controllers::registry`) by name with overrides;
    /// `u1_limits` are the env's U1 limits. A controller with actuator limits in its
    /// configuration (`u_min`, `u_max`: LADRC's and FLADRC's observer saturation) gets them
    /// unless overridden.
    pub fn new(name: &str, overrides: &Value, u1_limits: [f64; 2]) -> Result<Self> {
        let mut ov = match overrides {
            Value::Null => serde_json::Map::new(),
            Value::Object(m) => m.clone(),
            other => {
                return Err(GliderError::invalid(
                    "policy overrides",
                    other,
                    "must be an object of gains",
                ))
            }
        };
        let keys = ReferenceController::valid_keys(name)?;
        if keys.iter().any(|k| k == "u_min") && keys.iter().any(|k| k == "u_max") {
            ov.entry("u_min").or_insert(Value::from(u1_limits[0]));
            ov.entry("u_max").or_insert(Value::from(u1_limits[1]));
        }
        let controller = ReferenceController::from_json(name, &Value::Object(ov))?;
        Ok(ReferencePolicy {
            controller,
            u1_limits,
        })
    }

    pub fn name(&self) -> &'static str {
        self.controller.name()
    }
    pub fn config_json(&self) -> Value {
        self.controller.config_json()
    }
    /// The control period the controller was designed for, s.
    pub fn dt(&self) -> f64 {
        self.controller.dt()
    }
    pub fn reset(&mut self) {
        self.controller.reset();
    }

    /// One control step: the controller's U1 command (kg) and the action in [−1, 1] that
    /// commands it (`obs[1]`, the target depth, is the reference; `obs[0]`, the measured depth).
    #[inline(always)]
    pub fn act(&mut self, obs: &[f64]) -> (f64, f64) {
        let u = self.controller.update_output(obs[1], obs[0]);
        let l = self.u1_limits;
        let a = (2.0 * (u - l[0]) / (l[1] - l[0]) - 1.0).clamp(-1.0, 1.0);
        // NaN (a diverged controller) becomes 0 so the env never sees a non-finite action
        (u, if a.is_nan() { 0.0 } else { a })
    }
}

/// Per-step trajectory columns (every `record_every`-th step, and the first and last).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub z: Vec<f64>,
    pub theta: Vec<f64>,
    pub q: Vec<f64>,
    pub u: Vec<f64>,
    pub w: Vec<f64>,
    pub u1: Vec<f64>,
    pub u2: Vec<f64>,
    pub target: Vec<f64>,
    pub disturbance: Vec<f64>,
    pub action: Vec<f64>,
    pub u1_command: Vec<f64>,
    pub reward: Vec<f64>,
}

impl Trajectory {
    pub const COLUMNS: [&'static str; 14] = [
        "t",
        "x",
        "z",
        "theta",
        "q",
        "u",
        "w",
        "u1",
        "u2",
        "target",
        "disturbance",
        "action",
        "u1_command",
        "reward",
    ];

    pub fn columns(&self) -> [(&'static str, &Vec<f64>); 14] {
        [
            ("t", &self.t),
            ("x", &self.x),
            ("z", &self.z),
            ("theta", &self.theta),
            ("q", &self.q),
            ("u", &self.u),
            ("w", &self.w),
            ("u1", &self.u1),
            ("u2", &self.u2),
            ("target", &self.target),
            ("disturbance", &self.disturbance),
            ("action", &self.action),
            ("u1_command", &self.u1_command),
            ("reward", &self.reward),
        ]
    }

    fn push(&mut self, env: &GliderEnv, action: f64, command: f64, reward: f64) {
        let i = env.info();
        let y = i.state;
        self.t.push(i.t);
        self.x.push(y[X]);
        self.z.push(y[Z]);
        self.theta.push(y[THETA]);
        self.q.push(y[Q]);
        self.u.push(y[U]);
        self.w.push(y[W]);
        self.u1.push(i.u1);
        self.u2.push(i.u2);
        self.target.push(i.target_depth);
        self.disturbance.push(i.disturbance);
        self.action.push(action);
        self.u1_command.push(command);
        self.reward.push(reward);
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    pub seed: u64,
    pub steps: u64,
    pub episode_return: f64,
    pub metrics: EpisodeMetrics,
    pub trajectory: Option<Trajectory>,
    /// The episode record (the same as a batch's or an MLP rollout's for the same episode).
    pub record: EpisodeRecord,
}

/// The env a reference policy runs in: the given options with `control_dt = physics_dt`
/// (the controllers' own rate, h = 0.01 s) and buoyancy actions.
pub fn reference_config(cfg: &EnvConfig) -> Result<EnvConfig> {
    if cfg.action_mode != ActionMode::Buoyancy {
        return Err(GliderError::invalid(
            "action_mode",
            "\"direct\"",
            "reference policies drive U1 only: use action_mode \"buoyancy\"",
        ));
    }
    let mut c = cfg.clone();
    c.control_dt = c.physics_dt;
    c.validate()?;
    Ok(c)
}

/// Run one episode of `policy` from `seed` (the same sequence of calls a Gymnasium loop makes:
/// reset(seed), policy.reset(), then action = policy(obs); env.step(action) until the end).
pub fn run_episode(
    env: &mut GliderEnv,
    policy: &mut ReferencePolicy,
    seed: u64,
    record_every: usize,
) -> Result<EpisodeResult> {
    env.set_metrics(true);
    env.reset(seed);
    policy.reset();
    let mut traj = (record_every > 0).then(Trajectory::default);
    if let Some(tr) = traj.as_mut() {
        tr.push(env, f64::NAN, f64::NAN, 0.0);
    }
    let mut ret = 0.0;
    let mut steps = 0u64;
    loop {
        let (cmd, a) = policy.act(env.observation());
        let o = env.step(&[a])?;
        steps += 1;
        ret += o.reward;
        let end = o.terminated || o.truncated;
        if let Some(tr) = traj.as_mut() {
            if end || steps % record_every as u64 == 0 {
                tr.push(env, a, cmd, o.reward);
            }
        }
        if end {
            break;
        }
    }
    Ok(EpisodeResult {
        seed,
        steps,
        episode_return: ret,
        metrics: env.episode_metrics().ok_or_else(|| {
            GliderError::invalid("metrics", "off", "run_episode enables them before reset")
        })?,
        trajectory: traj,
        record: EpisodeRecord::from_env(env, false)?,
    })
}

impl LanePolicy for ReferencePolicy {
    fn reset(&mut self) {
        ReferencePolicy::reset(self);
    }
    #[inline(always)]
    fn act(&mut self, env: &GliderEnv, action: &mut [f64]) -> Result<()> {
        action[0] = ReferencePolicy::act(self, env.observation()).1;
        Ok(())
    }
}

/// The result of an episode a [`run_lanes`] group ran to its end.
fn lane_result(env: &GliderEnv) -> Result<EpisodeResult> {
    Ok(EpisodeResult {
        seed: env.world().seed,
        steps: env.steps(),
        episode_return: env.episode_return(),
        metrics: env.episode_metrics().ok_or_else(|| {
            GliderError::invalid("metrics", "off", "run_lanes enables them before reset")
        })?,
        trajectory: None,
        record: EpisodeRecord::from_env(env, false)?,
    })
}

/// [`rollout`] without trajectories ([`LANES`](crate::dynamics::LANES) episodes at a time), with the depth trace of the
/// first seed's episode from the same run: (t, z, target) after the reset, after every
/// `trace_every`-th step and after the last (none with `trace_every` = 0).
pub fn rollout_traced(
    cfg: &EnvConfig,
    policy: &ReferencePolicy,
    seeds: &[u64],
    trace_every: u64,
) -> Result<(Vec<EpisodeResult>, Vec<TraceRow>)> {
    let proto = GliderEnv::new(reference_config(cfg)?)?;
    rollout_lanes(&proto, policy, seeds, trace_every, lane_result)
}

/// Roll `policy` out over `seeds` in parallel (rayon), one fresh env per episode.
/// Results are in the order of `seeds` and do not depend on the number of threads. Without a
/// trajectory (`record_every = 0`) the episodes run [`LANES`](crate::dynamics::LANES) at a time (`run_lanes`: the
/// same numbers as [`run_episode`], bit for bit, faster).
pub fn rollout(
    cfg: &EnvConfig,
    policy: &ReferencePolicy,
    seeds: &[u64],
    record_every: usize,
) -> Result<Vec<EpisodeResult>> {
    if record_every == 0 {
        return Ok(rollout_traced(cfg, policy, seeds, 0)?.0);
    }
    let cfg = reference_config(cfg)?;
    let proto = GliderEnv::new(cfg)?;
    seeds
        .par_iter()
        .map(|&seed| {
            let mut env = proto.clone();
            let mut p = policy.clone();
            run_episode(&mut env, &mut p, seed, record_every)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn cfg(scenario: &str) -> EnvConfig {
        EnvConfig::from_json(&json!({"scenario": scenario})).unwrap()
    }

    #[test]
    fn each_controller_reaches_100m_in_case2() {
        for name in glider_controllers::registry::names() {
            let p = ReferencePolicy::new(name, &Value::Null, [-0.5, 0.5]).unwrap();
            let r = rollout(&cfg("paper-case2"), &p, &[0], 0).unwrap();
            let m = &r[0].metrics;
            assert!(!m.terminated, "{name}: {:?}", m.termination);
            let s = &m.total;
            assert!(s.settling_time_s.is_some(), "{name} did not settle");
            assert!(
                s.max_overshoot_m < 5.0,
                "{name}: overshoot {}",
                s.max_overshoot_m
            );
            assert!(
                s.steady_state_error_m.abs() < 0.5,
                "{name}: sse {}",
                s.steady_state_error_m
            );
        }
    }

    #[test]
    fn rollout_is_parallel_but_deterministic() {
        let p = ReferencePolicy::new("fladrc", &Value::Null, [-0.5, 0.5]).unwrap();
        let c = EnvConfig::from_json(&json!({"scenario": {"base": "random", "duration_s": 60.0,
            "depth_noise_std_m": 0.05}}))
        .unwrap();
        let a = rollout(&c, &p, &[1, 2, 3, 4], 10).unwrap();
        let b = rollout(&c, &p, &[4, 3, 2, 1], 10).unwrap();
        for (x, y) in [(&a[0], &b[3]), (&a[3], &b[0])] {
            assert_eq!(x.seed, y.seed);
            assert_eq!(x.metrics, y.metrics, "metrics differ for seed {}", x.seed);
            let (tx, ty) = (
                x.trajectory.as_ref().unwrap(),
                y.trajectory.as_ref().unwrap(),
            );
            for ((n, cx), (_, cy)) in tx.columns().iter().zip(ty.columns().iter()) {
                let same = cx.len() == cy.len()
                    && cx
                        .iter()
                        .zip(cy.iter())
                        .all(|(p, q)| p.to_bits() == q.to_bits());
                assert!(same, "column {n} differs for seed {}", x.seed);
            }
        }
        assert_ne!(a[0].trajectory, a[1].trajectory);
    }

    #[test]
    fn bad_policy_names_and_gains() {
        let e = ReferencePolicy::new("lqr", &Value::Null, [-0.5, 0.5])
            .unwrap_err()
            .to_string();
        assert!(e.contains("lqr") && e.contains("fladrc"), "{e}");
        let e = ReferencePolicy::new("ladrc", &json!({"h": 0.0}), [-0.5, 0.5])
            .unwrap_err()
            .to_string();
        assert!(e.contains('h'), "{e}");
        let e = ReferencePolicy::new("ladrc", &json!({"beta1": -1.0}), [-0.5, 0.5])
            .unwrap_err()
            .to_string();
        assert!(e.contains("beta1"), "{e}");
    }
}
