//! The floor under any evaluation job: `SUBSTEPS` bare RK4 substeps of eq. (5) (the default
//! model: signed drag, floating surface) with fixed inputs, no controller, no metrics, no
//! cost, split over all cores with rayon as the leaderboard's batch is. Used by
//! benchmarks/bench_leaderboard.py to show how fast the main job could be at best.
//!
//! With `controllers` as a second argument, half of the episodes (the share of the main job's
//! substeps that the three reference controllers fly) also run one of the registered
//! controllers PID, LADRC, FLADRC in closed loop at every substep (their 0.01 s period: the
//! depth in, U1 out, clamped to ±0.5 kg), still with no env bookkeeping, metrics or Python:
//! the floor of a suite whose reference controllers must run at 100 Hz.
//!
//!     cargo run --release -p glider-env --example rk4_floor -- 110000000 [controllers]

use std::hint::black_box;
use std::time::Instant;

use glider_env::rollout::ReferencePolicy;
use glider_env::{Drag, FloatingSurface, Glider, GliderParams, State};
use rayon::prelude::*;
use serde_json::Value;

const CONTROLLERS: [&str; 3] = ["pid", "ladrc", "fladrc"];

fn main() {
    let substeps: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("SUBSTEPS must be a whole number"))
        .unwrap_or(10_000_000);
    let with_controllers = match std::env::args().nth(2).as_deref() {
        None => false,
        Some("controllers") => true,
        Some(other) => panic!("unknown mode {other:?}; valid: controllers"),
    };
    let p = GliderParams::literal();
    let surface = Some(FloatingSurface::default());
    // episodes of 60,000 substeps (600 s at 0.01 s), as most of the suite's are
    let per = 60_000u64;
    let episodes = substeps.div_ceil(per);
    let policies: Vec<ReferencePolicy> = CONTROLLERS
        .iter()
        .map(|n| ReferencePolicy::new(n, &Value::Null, [-0.5, 0.5]).unwrap())
        .collect();
    let run = |k: u64| {
        let mut y = State::zeros();
        y[1] = 50.0 + k as f64 * 1e-3;
        let n = per.min(substeps - k * per);
        // episodes 0, 1, 2 of every 6 fly a controller, 3, 4, 5 fixed inputs
        let mut policy =
            (with_controllers && k % 6 < 3).then(|| policies[(k % 6) as usize].clone());
        for i in 0..n {
            let u1 = match policy.as_mut() {
                Some(pol) => pol.act(&[y[1], 100.0]).0.clamp(-0.5, 0.5),
                None => black_box(0.1),
            };
            let g = Glider {
                params: &p,
                u1,
                u2: black_box(0.0),
                disturbance: |_t: f64| 0.0,
                drag: Drag::Signed,
                surface,
            };
            g.rk4_step(i as f64 * 0.01, &mut y, 0.01);
        }
        black_box(y[1])
    };
    let sample = episodes.min(24);
    let t0 = Instant::now();
    let single: f64 = (0..sample).map(run).sum();
    let ns = t0.elapsed().as_secs_f64() / (sample * per) as f64 * 1e9;
    let t1 = Instant::now();
    let all: f64 = (0..episodes).into_par_iter().map(run).sum();
    let wall = t1.elapsed().as_secs_f64();
    black_box(single + all);
    println!(
        "{{\"substeps\": {substeps}, \"controllers\": {with_controllers}, \
         \"ns_per_substep_1_thread\": {ns:.1}, \"threads\": {}, \"wall_s_all_threads\": {wall:.3}}}",
        rayon::current_num_threads()
    );
}
