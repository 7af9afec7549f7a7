//! Per-substep cost of each evaluation path on standard-v1's random dive, one thread, best of
//! 5 (a development tool: `cargo run --release -p glider-env --example substep_cost`).
use glider_env::config::EnvConfig;
use glider_env::env::GliderEnv;
use glider_env::mlp::{rollout_mlp, run_mlp_episode, Mlp};
use glider_env::rollout::{reference_config, rollout, run_episode, ReferencePolicy};
use serde_json::{json, Value};
use std::time::Instant;

fn opts(scn: Value) -> Value {
    json!({"scenario": scn, "params": "literal", "control_dt": 1.0, "physics_dt": 0.01,
      "action_mode": "buoyancy", "model": {"drag": "signed", "surface": "float"},
      "reward": {"kind": "cost", "hold_kj_per_m_s": 0.1, "transit_kj_per_s": 0.05,
                 "energy_per_kj": 1.0, "lost_mission_kj": 1000.0},
      "autopilot": {"kp": 0.2, "ki": 0.005, "kd": 1.0, "feedforward": "glide"},
      "observe_velocities": false})
}

fn best(mut f: impl FnMut() -> f64) -> f64 {
    (0..5).map(|_| f()).fold(f64::INFINITY, f64::min)
}

fn main() {
    // one thread: the rollouts' rayon work stays on this one
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global()
        .unwrap();
    let seeds: Vec<u64> = (1_000_000..1_000_008).collect();
    let cfg = EnvConfig::from_json(&opts(json!("random"))).unwrap();
    let rc = reference_config(&cfg).unwrap();
    for name in ["pid", "ladrc", "fladrc"] {
        let ns = best(|| {
            let mut env = GliderEnv::new(rc.clone()).unwrap();
            let mut p = ReferencePolicy::new(name, &Value::Null, [-0.5, 0.5]).unwrap();
            let t0 = Instant::now();
            let n: u64 = seeds
                .iter()
                .map(|&s| run_episode(&mut env, &mut p, s, 0).unwrap().steps)
                .sum();
            t0.elapsed().as_secs_f64() / n as f64 * 1e9
        });
        let lanes = best(|| {
            let p = ReferencePolicy::new(name, &Value::Null, [-0.5, 0.5]).unwrap();
            let t0 = Instant::now();
            let n: u64 = rollout(&cfg, &p, &seeds, 0)
                .unwrap()
                .iter()
                .map(|r| r.steps)
                .sum();
            t0.elapsed().as_secs_f64() / n as f64 * 1e9
        });
        println!(
            "{name:6} reference rollout: {ns:6.1} ns/substep one by one, {lanes:6.1} in lanes"
        );
    }
    for m in ["ppo", "sac", "td3"] {
        let path = format!("python/glider_gym/models/{m}.json");
        let doc: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let mlp = Mlp::from_json(&doc).unwrap();
        let ns = best(|| {
            let mut env = GliderEnv::new(cfg.clone()).unwrap();
            let t0 = Instant::now();
            let n: u64 = seeds
                .iter()
                .map(|&s| run_mlp_episode(&mut env, &mlp, s).unwrap().steps * 100)
                .sum();
            t0.elapsed().as_secs_f64() / n as f64 * 1e9
        });
        let obs = [10.0, 50.0, 40.0, 0.5, -0.5, 0.0, 0.3, 0.01];
        let act = best(|| {
            let (mut sc, mut a) = (mlp.scratch(), vec![0.0]);
            let t0 = Instant::now();
            for _ in 0..20_000 {
                mlp.act_into(std::hint::black_box(&obs), &mut sc, &mut a);
            }
            t0.elapsed().as_secs_f64() / 2e4 * 1e9
        });
        let lanes = best(|| {
            let t0 = Instant::now();
            let n: u64 = rollout_mlp(&cfg, &mlp, &seeds)
                .unwrap()
                .iter()
                .map(|r| r.steps * 100)
                .sum();
            t0.elapsed().as_secs_f64() / n as f64 * 1e9
        });
        println!(
            "{m:6} MLP rollout:       {ns:6.1} ns/substep one by one, {lanes:6.1} in lanes \
             (act {act:.0} ns/call)"
        );
    }
    for metrics in [true, false] {
        let ns = best(|| {
            let mut env = GliderEnv::new(cfg.clone()).unwrap();
            env.set_metrics(metrics);
            let t0 = Instant::now();
            let mut n = 0u64;
            for &s in &seeds {
                env.reset(s);
                let mut k = 0;
                loop {
                    k += 1;
                    let a = if (k / 50) % 2 == 0 { 0.3 } else { -0.3 };
                    let o = env.step(&[a]).unwrap();
                    n += 100;
                    if o.terminated || o.truncated {
                        break;
                    }
                }
            }
            t0.elapsed().as_secs_f64() / n as f64 * 1e9
        });
        println!("fixed action, metrics {metrics:5}: {ns:6.1} ns/substep");
    }
}
