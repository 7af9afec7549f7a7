//! The floor under any evaluation job: `SUBSTEPS` bare RK4 substeps of eq. (5) (the default
//! model: signed drag, floating surface) with fixed inputs, no controller, no metrics, no
//! cost, split over all cores with rayon as the leaderboard's batch is. Used by
//! benchmarks/bench_leaderboard.py to show how fast the main job could be at best.
//!
//!     cargo run --release -p glider-env --example rk4_floor -- 110000000

use std::hint::black_box;
use std::time::Instant;

use glider_env::{Drag, FloatingSurface, Glider, GliderParams, State};
use rayon::prelude::*;

fn main() {
    let substeps: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("SUBSTEPS must be a whole number"))
        .unwrap_or(10_000_000);
    let p = GliderParams::literal();
    let surface = Some(FloatingSurface::default());
    // episodes of 60,000 substeps (600 s at 0.01 s), as most of the suite's are
    let per = 60_000u64;
    let episodes = substeps.div_ceil(per);
    let run = |k: u64| {
        let mut y = State::zeros();
        y[1] = 50.0 + k as f64 * 1e-3;
        let n = per.min(substeps - k * per);
        for i in 0..n {
            let g = Glider {
                params: &p,
                u1: black_box(0.1),
                u2: black_box(0.0),
                disturbance: |_t: f64| 0.0,
                drag: Drag::Signed,
                surface,
            };
            g.rk4_step(i as f64 * 0.01, &mut y, 0.01);
        }
        black_box(y[1])
    };
    let t0 = Instant::now();
    let single: f64 = (0..episodes.min(20)).map(run).sum();
    let single_n = episodes.min(20) * per;
    let ns = t0.elapsed().as_secs_f64() / single_n as f64 * 1e9;
    let t1 = Instant::now();
    let all: f64 = (0..episodes).into_par_iter().map(run).sum();
    let wall = t1.elapsed().as_secs_f64();
    black_box(single + all);
    println!(
        "{{\"substeps\": {substeps}, \"ns_per_substep_1_thread\": {ns:.1}, \
         \"threads\": {}, \"wall_s_all_threads\": {wall:.3}}}",
        rayon::current_num_threads()
    );
}
