//! Native rollouts [`LANES`] episodes at a time: each episode keeps its own [`GliderEnv`]
//! (schedule, actuators, autopilot, cost, metrics, observation), and at every physics substep
//! the RK4 steps of all of them are computed together by [`rk4_lanes`], whose arithmetic the
//! compiler vectorises across the lanes. Every lane does the operations of a lone env's
//! [`GliderEnv::step`] in the same order, so each episode's record is bit for bit the one the
//! single env gives (tests below, and in `rollout` and `mlp`); which episodes share a group,
//! and how many, changes nothing.

use crate::dynamics::{rk4_lanes, LaneParams, LaneStep, LaneWork, LANES, Z};
use crate::env::{GliderEnv, Substep, Termination};
use crate::error::Result;
use rayon::prelude::*;
use std::sync::OnceLock;

/// A row of a depth trace: (t, z, target depth).
pub type TraceRow = (f64, f64, f64);

fn trace_row(env: &GliderEnv) -> TraceRow {
    let i = env.info();
    (i.t, i.state[Z], i.target_depth)
}

/// The depth trace of one episode: a row after the reset, after every `every`-th step and
/// after the last (none with `every` = 0).
struct Tracer {
    every: u64,
    rows: Vec<TraceRow>,
}

impl Tracer {
    fn start(&mut self, env: &GliderEnv) {
        if self.every > 0 {
            self.rows.push(trace_row(env));
        }
    }
    fn step(&mut self, env: &GliderEnv, ended: bool) {
        if self.every > 0 && (ended || env.steps() % self.every == 0) {
            self.rows.push(trace_row(env));
        }
    }
}

/// Groups of fewer episodes run one env at a time: the lanes' RK4 costs the same for any
/// number of lanes in use, and below this many it is slower than stepping them one by one.
const MIN_LANES: usize = 3;

/// A policy the lanes can drive: one per episode, cloned from a prototype.
pub(crate) trait LanePolicy: Clone {
    /// Back to the initial state (called after the env's reset).
    fn reset(&mut self);
    /// The action for `env`'s current observation, into `action` (the env's action length).
    fn act(&mut self, env: &GliderEnv, action: &mut [f64]) -> Result<()>;
}

/// Every seed's episode in groups of [`LANES`] in parallel (rayon), each finished env turned
/// into a result by `finish`; results in the order of `seeds`, with the first seed's depth trace
/// ([`run_lanes`]'s, every `trace_every` steps).
pub(crate) fn rollout_lanes<P: LanePolicy + Sync, T: Send>(
    proto: &GliderEnv,
    policy: &P,
    seeds: &[u64],
    trace_every: u64,
    finish: impl Fn(&GliderEnv) -> Result<T> + Sync,
) -> Result<(Vec<T>, Vec<TraceRow>)> {
    let groups = seeds
        .par_chunks(LANES)
        .enumerate()
        .map(|(k, group)| {
            let every = if k == 0 { trace_every } else { 0 };
            let (envs, rows) = run_lanes(proto, policy, group, every)?;
            let results = envs.iter().map(&finish).collect::<Result<Vec<_>>>()?;
            Ok((results, rows))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut trace = Vec::new();
    let mut results = Vec::with_capacity(seeds.len());
    for (k, (group, rows)) in groups.into_iter().enumerate() {
        if k == 0 {
            trace = rows;
        }
        results.extend(group);
    }
    Ok((results, trace))
}

/// Run one episode per seed (at most [`LANES`]) of a clone of `policy` in a clone of `proto`
/// (metrics on), all in lock-step; returns the finished envs, in the order of `seeds`, and the
/// first episode's depth trace (a row after its reset, after every `trace_every`-th step and
/// after its last; empty with `trace_every` = 0).
pub(crate) fn run_lanes<P: LanePolicy>(
    proto: &GliderEnv,
    policy: &P,
    seeds: &[u64],
    trace_every: u64,
) -> Result<(Vec<GliderEnv>, Vec<TraceRow>)> {
    run_lanes_on(Isa::detect(), proto, policy, seeds, trace_every)
}

/// The environment variable that, when set (to anything), keeps the lanes on the baseline
/// build even where the CPU has AVX2 (read once per process; for side-by-side timings and as
/// a way out should a CPU misreport its features).
pub(crate) const NO_AVX2_ENV: &str = "GLIDER_GYM_NO_AVX2";

/// Which build of the lanes loop runs ([`run_lanes`]): the same source compiled twice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Isa {
    /// The target's baseline (SSE2 on x86-64): 2-wide vectors.
    Baseline,
    /// AVX2: 4-wide vectors, where the CPU has it.
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Isa {
    /// AVX2 if the CPU has it and [`NO_AVX2_ENV`] is not set, else the baseline.
    pub(crate) fn detect() -> Isa {
        static DETECTED: OnceLock<Isa> = OnceLock::new();
        *DETECTED.get_or_init(|| {
            #[cfg(target_arch = "x86_64")]
            if std::env::var_os(NO_AVX2_ENV).is_none() && std::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
            Isa::Baseline
        })
    }
}

/// [`run_lanes`] on the build `isa` (which the CPU must support).
pub(crate) fn run_lanes_on<P: LanePolicy>(
    isa: Isa,
    proto: &GliderEnv,
    policy: &P,
    seeds: &[u64],
    trace_every: u64,
) -> Result<(Vec<GliderEnv>, Vec<TraceRow>)> {
    match isa {
        Isa::Baseline => run_lanes_body(proto, policy, seeds, trace_every),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            assert!(
                std::is_x86_feature_detected!("avx2"),
                "this CPU has no AVX2"
            );
            // SAFETY: the only requirement of a `target_feature` function is that the CPU has
            // the feature, asserted just above.
            #[allow(unsafe_code)]
            unsafe {
                run_lanes_avx2(proto, policy, seeds, trace_every)
            }
        }
    }
}

/// [`run_lanes_body`] compiled for CPUs with AVX2: the lanes' arithmetic (RK4, and whatever of
/// the env, the policy and the metrics is inlined into the loop) in 4-wide vectors instead of
/// the baseline's 2-wide. The same IEEE operations in the same order give the same bits (the
/// compiler never fuses a multiply and an add on its own): `lanes::tests` compare both builds
/// with the single env, which is baseline code.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_lanes_avx2<P: LanePolicy>(
    proto: &GliderEnv,
    policy: &P,
    seeds: &[u64],
    trace_every: u64,
) -> Result<(Vec<GliderEnv>, Vec<TraceRow>)> {
    run_lanes_body(proto, policy, seeds, trace_every)
}

#[inline(always)]
fn run_lanes_body<P: LanePolicy>(
    proto: &GliderEnv,
    policy: &P,
    seeds: &[u64],
    trace_every: u64,
) -> Result<(Vec<GliderEnv>, Vec<TraceRow>)> {
    let n = seeds.len();
    assert!(n <= LANES, "at most {LANES} episodes per group, got {n}");
    let mut tracer = Tracer {
        every: trace_every,
        rows: Vec::new(),
    };
    if n == 0 {
        return Ok((Vec::new(), tracer.rows));
    }
    let mut envs = Vec::with_capacity(n);
    let mut policies = Vec::with_capacity(n);
    for &seed in seeds {
        let mut env = proto.clone();
        env.set_metrics(true);
        env.reset(seed);
        let mut p = policy.clone();
        p.reset();
        envs.push(env);
        policies.push(p);
    }
    tracer.start(&envs[0]);
    // Lanes beyond `n` repeat the last world's parameters; their results are never read.
    if n < MIN_LANES {
        // too few to fill the lanes: one env at a time (the same numbers)
        let mut action = vec![0.0; proto.action_dim()];
        for (k, (env, p)) in envs.iter_mut().zip(&mut policies).enumerate() {
            loop {
                p.act(env, &mut action)?;
                let o = env.step(&action)?;
                let ended = o.terminated || o.truncated;
                if k == 0 {
                    tracer.step(env, ended);
                }
                if ended {
                    break;
                }
            }
        }
        return Ok((envs, tracer.rows));
    }
    let params = LaneParams::from_fn(|l| envs[l.min(n - 1)].world().params);
    let cfg = proto.config();
    let (drag, surface, dt) = (cfg.model.drag, cfg.model.floating_surface(), cfg.physics_dt);
    let substeps = proto.substeps();
    let mut active = [false; LANES];
    active[..n].fill(true);
    let mut action = vec![0.0; proto.action_dim()];
    let mut commands = [(0.0, None); LANES];
    let mut st = LaneStep::default();
    let mut work = LaneWork::default();
    // each lane's begun substep, written in place (a copy of it, as `Option`s were, read
    // back stores still in flight: a store-forwarding stall per lane and substep)
    let mut begun = [Substep::default(); LANES];
    let mut began = [false; LANES];
    while active.iter().any(|&a| a) {
        for l in 0..n {
            if active[l] {
                policies[l].act(&envs[l], &mut action)?;
                commands[l] = envs[l].step_begin(&action)?;
            }
        }
        // per lane: Σ|ΔU1|, Σ|ΔU2| over the step's substeps, and a termination
        let mut sums = [(0.0, 0.0, None::<Termination>); LANES];
        let mut running = active;
        for _ in 0..substeps {
            if !running.iter().any(|&r| r) {
                break;
            }
            for l in 0..n {
                if running[l] {
                    let (u1_cmd, u2_direct) = commands[l];
                    begun[l] = envs[l].substep_begin(u1_cmd, u2_direct);
                    envs[l].lane_inputs(&begun[l], &mut st, l);
                    began[l] = true;
                }
            }
            rk4_lanes(&params, drag, surface, &mut st, &mut work, dt);
            for l in 0..n {
                if std::mem::take(&mut began[l]) {
                    let sub = &begun[l];
                    envs[l].set_lane_state(&st, l);
                    let (dp, dm, term) = envs[l].substep_end(sub);
                    sums[l].0 += dp;
                    sums[l].1 += dm;
                    if term.is_some() {
                        sums[l].2 = term;
                        running[l] = false;
                    }
                }
            }
        }
        for l in 0..n {
            if active[l] {
                let (pumped, moved, term) = sums[l];
                let o = envs[l].step_end(pumped, moved, term);
                let ended = o.terminated || o.truncated;
                if l == 0 {
                    tracer.step(&envs[0], ended);
                }
                if ended {
                    active[l] = false;
                }
            }
        }
    }
    Ok((envs, tracer.rows))
}

#[cfg(test)]
mod tests {
    use crate::config::EnvConfig;
    use crate::env::GliderEnv;
    use crate::mlp::{rollout_mlp, run_mlp_episode, Mlp};
    use crate::rollout::{reference_config, rollout, run_episode, ReferencePolicy};
    use serde_json::{json, Value};

    /// standard-v1's options (the current model) with a scenario.
    fn v1(scenario: Value) -> Value {
        json!({"scenario": scenario, "params": "literal", "control_dt": 1.0, "physics_dt": 0.01,
               "model": {"drag": "signed", "surface": "float"},
               "autopilot": {"kp": 0.2, "ki": 0.005, "kd": 1.0, "feedforward": "glide"}})
    }

    /// 0.1.0's model: eq. (5) verbatim, surfacing terminates.
    fn v0(scenario: Value) -> Value {
        json!({"scenario": scenario, "model": {"drag": "paper", "surface": "terminate"}})
    }

    /// (what, options, number of seeds): the fixed paper worlds with 4 and 3 seeds (a part
    /// of the lanes idle), the random ones with 13 (a full group of 8 and one of 5).
    fn worlds() -> Vec<(&'static str, Value, u64)> {
        let noisy = json!({"base": "random", "duration_s": 200.0, "depth_noise_std_m": 0.02,
                           "uncertainty": {"hydro_delta": 0.2}});
        vec![
            ("paper-case3 (bursts)", v1(json!("paper-case3")), 4),
            ("sawtooth (climbs and dives)", v1(json!("sawtooth")), 3),
            ("random from the surface, noise, uncertainty", v1(noisy), 13),
            (
                "0.1.0 model, random",
                v0(json!({"base": "random", "duration_s": 200.0})),
                13,
            ),
        ]
    }

    fn json_of(r: &crate::episode::EpisodeRecord) -> String {
        r.to_json().unwrap()
    }

    /// Every seed's record from the lanes is the single env's, bit for bit (the JSON prints
    /// every float exactly), for any group size.
    #[test]
    fn reference_lanes_give_the_single_env_records() {
        let mut terminated = 0;
        for (what, opts, n) in worlds() {
            let seeds: Vec<u64> = (0..n).collect();
            let cfg = EnvConfig::from_json(&opts).unwrap();
            for name in ["pid", "fladrc"] {
                let p = ReferencePolicy::new(name, &Value::Null, [-0.5, 0.5]).unwrap();
                let lanes = rollout(&cfg, &p, &seeds, 0).unwrap();
                let mut env = GliderEnv::new(reference_config(&cfg).unwrap()).unwrap();
                for (r, &seed) in lanes.iter().zip(&seeds) {
                    let mut pol = p.clone();
                    let single = run_episode(&mut env, &mut pol, seed, 0).unwrap();
                    assert_eq!(r.seed, seed);
                    assert_eq!(
                        json_of(&r.record),
                        json_of(&single.record),
                        "{what}, {name}, seed {seed}"
                    );
                    assert_eq!(r.episode_return.to_bits(), single.episode_return.to_bits());
                    assert_eq!(r.steps, single.steps);
                    terminated += usize::from(r.record.terminated);
                }
            }
        }
        // the 0.1.0 model makes some episodes end early: lanes that stop while others go on
        assert!(
            terminated > 0,
            "no episode terminated: the test misses that case"
        );
    }

    /// An exported policy with `layers` for `obs_dim` observations and one clipped action.
    fn mlp_with(obs_dim: usize, layers: Value) -> Mlp {
        let doc = json!({
            "format": crate::mlp::FORMAT, "format_version": 1, "name": "test", "algo": "ppo",
            "observation_space": {"shape": [obs_dim], "low": vec![-1e9; obs_dim],
                                  "high": vec![1e9; obs_dim]},
            "action_space": {"shape": [1], "low": [-1.0], "high": [1.0]},
            "network": {"obs_scale": null, "obs_normalization": null, "output": "clip",
                        "layers": layers},
        });
        Mlp::from_json(&doc).unwrap()
    }

    fn constant_mlp(obs_dim: usize, bias: f64) -> Mlp {
        mlp_with(
            obs_dim,
            json!([
                {"weight": vec![vec![0.01; obs_dim]; 4], "bias": [0.1, -0.2, 0.3, 0.0],
                 "activation": "tanh"},
                {"weight": [[1.0, -1.0, 0.5, 2.0]], "bias": [bias], "activation": "identity"}]),
        )
    }

    /// The same for an exported policy at 100 substeps per step, including episodes that end
    /// in the middle of a step (0.1.0's model, surfacing).
    #[test]
    fn mlp_lanes_give_the_single_env_records() {
        let mut terminated = 0;
        for (what, opts, n) in worlds() {
            let seeds: Vec<u64> = (100..100 + n).collect();
            let cfg = EnvConfig::from_json(&opts).unwrap();
            let mut env = GliderEnv::new(cfg.clone()).unwrap();
            for bias in [0.4, -3.0] {
                let mlp = constant_mlp(env.obs_dim(), bias);
                let lanes = rollout_mlp(&cfg, &mlp, &seeds).unwrap();
                for (r, &seed) in lanes.iter().zip(&seeds) {
                    let single = run_mlp_episode(&mut env, &mlp, seed).unwrap();
                    assert_eq!(
                        json_of(r),
                        json_of(&single),
                        "{what}, bias {bias}, seed {seed}"
                    );
                    terminated += usize::from(r.terminated);
                }
            }
        }
        assert!(
            terminated > 0,
            "no episode terminated: the test misses that case"
        );
    }

    /// A 2-layer network with 40 hidden units (two full blocks of 16 rows and a padded one)
    /// and weights of both signs.
    fn wide_mlp(obs_dim: usize) -> Mlp {
        let w = |rows: usize, cols: usize, k: usize| -> Vec<Vec<f64>> {
            (0..rows)
                .map(|i| {
                    (0..cols)
                        .map(|j| 0.05 * ((i * 7 + j * 3 + k) as f64 * 0.37).sin())
                        .collect()
                })
                .collect()
        };
        mlp_with(
            obs_dim,
            json!([
                {"weight": w(40, obs_dim, 1), "bias": vec![0.05; 40], "activation": "relu"},
                {"weight": w(40, 40, 2), "bias": vec![-0.02; 40], "activation": "tanh"},
                {"weight": w(1, 40, 3), "bias": [0.3], "activation": "identity"}]),
        )
    }

    /// The two builds of the lanes loop, the baseline and (on a CPU with it) AVX2, give the
    /// same records bit for bit: the reference controllers and an exported policy, in every
    /// world of [`worlds`]. (The tests above compare whichever build the CPU selects with the
    /// single env, which is baseline code.)
    #[test]
    fn baseline_and_avx2_builds_give_the_same_records() {
        use super::{run_lanes_on, Isa, LanePolicy};
        use crate::episode::EpisodeRecord;
        use crate::mlp::MlpActor;

        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            fn records(isa: Isa, proto: &GliderEnv, p: &impl LanePolicy, seeds: &[u64]) -> String {
                let (envs, _) = run_lanes_on(isa, proto, p, seeds, 0).unwrap();
                let recs = envs
                    .iter()
                    .map(|e| EpisodeRecord::from_env(e, false).unwrap());
                recs.map(|r| r.to_json().unwrap())
                    .collect::<Vec<_>>()
                    .join("\n")
            }
            fn assert_builds_agree(
                proto: &GliderEnv,
                p: &impl LanePolicy,
                seeds: &[u64],
                what: &str,
            ) {
                assert_eq!(
                    records(Isa::Baseline, proto, p, seeds),
                    records(Isa::Avx2, proto, p, seeds),
                    "{what}"
                );
            }
            let mut compared = 0;
            for (what, opts, n) in worlds() {
                let seeds: Vec<u64> = (0..n.min(8)).collect();
                let cfg = EnvConfig::from_json(&opts).unwrap();
                let proto = GliderEnv::new(reference_config(&cfg).unwrap()).unwrap();
                for name in ["pid", "ladrc", "fladrc"] {
                    let p = ReferencePolicy::new(name, &Value::Null, [-0.5, 0.5]).unwrap();
                    assert_builds_agree(&proto, &p, &seeds, &format!("{what}, {name}"));
                    compared += 1;
                }
                let proto = GliderEnv::new(cfg.clone()).unwrap();
                let mlp = wide_mlp(proto.obs_dim());
                let actor = MlpActor::new(&mlp);
                assert_builds_agree(&proto, &actor, &seeds, &format!("{what}, mlp"));
                compared += 1;
            }
            assert_eq!(compared, 16);
        }
    }

    /// Groups too small for the lanes (1, 2 seeds) step one env at a time: the same records.
    #[test]
    fn small_groups_give_the_same_records() {
        let cfg =
            EnvConfig::from_json(&v1(json!({"base": "random", "duration_s": 100.0}))).unwrap();
        let p = ReferencePolicy::new("fladrc", &Value::Null, [-0.5, 0.5]).unwrap();
        let all = rollout(&cfg, &p, &[5, 6, 7, 8], 0).unwrap();
        for (k, seeds) in [vec![5u64], vec![6, 7], vec![8]].into_iter().enumerate() {
            let few = rollout(&cfg, &p, &seeds, 0).unwrap();
            for r in &few {
                let same = all.iter().find(|a| a.seed == r.seed).unwrap();
                assert_eq!(json_of(&r.record), json_of(&same.record), "group {k}");
            }
        }
    }

    /// The first seed's trace from the lanes is the single env's trajectory at the same steps
    /// (reference: every 100 steps; MLP: every step), whether the lanes or one env ran it.
    #[test]
    fn traces_are_the_first_episodes_trajectory() {
        use crate::mlp::{rollout_mlp_traced, run_mlp_episode_observed};
        use crate::rollout::rollout_traced;
        let cfg =
            EnvConfig::from_json(&v1(json!({"base": "random", "duration_s": 150.0}))).unwrap();
        let p = ReferencePolicy::new("ladrc", &Value::Null, [-0.5, 0.5]).unwrap();
        let mut env = GliderEnv::new(reference_config(&cfg).unwrap()).unwrap();
        let single = run_episode(&mut env, &mut p.clone(), 3, 100).unwrap();
        let tr = single.trajectory.unwrap();
        let want: Vec<(f64, f64, f64)> = (0..tr.t.len())
            .map(|i| (tr.t[i], tr.z[i], tr.target[i]))
            .collect();
        for seeds in [vec![3u64, 4, 5, 6, 7], vec![3]] {
            let (results, rows) = rollout_traced(&cfg, &p, &seeds, 100).unwrap();
            assert_eq!(rows, want, "{} seeds", seeds.len());
            assert_eq!(json_of(&results[0].record), json_of(&single.record));
        }
        let mut env = GliderEnv::new(cfg.clone()).unwrap();
        let mlp = constant_mlp(env.obs_dim(), 0.4);
        let mut want = Vec::new();
        run_mlp_episode_observed(&mut env, &mlp, 3, |e| {
            let i = e.info();
            want.push((i.t, i.state[crate::dynamics::Z], i.target_depth));
        })
        .unwrap();
        for seeds in [vec![3u64, 4, 5, 6], vec![3, 4]] {
            let (_, rows) = rollout_mlp_traced(&cfg, &mlp, &seeds, 1).unwrap();
            assert_eq!(rows, want, "{} seeds", seeds.len());
        }
        let (_, none) = rollout_mlp_traced(&cfg, &mlp, &[3], 0).unwrap();
        assert!(none.is_empty());
    }

    /// A policy whose action overflows to infinity gets the single env's error, naming it,
    /// from the lanes too (and nothing is returned for the group).
    #[test]
    fn a_non_finite_action_is_an_error_in_lanes() {
        let cfg = EnvConfig::from_json(&v1(json!({"base": "random", "duration_s": 60.0}))).unwrap();
        let d = GliderEnv::new(cfg.clone()).unwrap().obs_dim();
        let doc = json!({
            "format": crate::mlp::FORMAT, "format_version": 1, "name": "overflow", "algo": "ppo",
            "observation_space": {"shape": [d], "low": vec![-1e9; d], "high": vec![1e9; d]},
            "action_space": {"shape": [1], "low": [-1.0], "high": [1.0]},
            "network": {"obs_scale": null, "obs_normalization": null, "output": "rescale",
                        "layers": [{"weight": [vec![1e308; d]], "bias": [0.0],
                                    "activation": "identity"}]},
        });
        let mlp = Mlp::from_json(&doc).unwrap();
        let single = run_mlp_episode(&mut GliderEnv::new(cfg.clone()).unwrap(), &mlp, 1)
            .unwrap_err()
            .to_string();
        let lanes = rollout_mlp(&cfg, &mlp, &[1, 2, 3, 4])
            .unwrap_err()
            .to_string();
        assert!(
            lanes.contains("overflow") && lanes.contains("non-finite"),
            "{lanes}"
        );
        assert_eq!(lanes, single);
    }
}
