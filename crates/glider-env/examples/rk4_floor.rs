//! The floor under any evaluation job: `SUBSTEPS` bare RK4 substeps of eq. (5) (the default
//! model: signed drag, floating surface) with fixed inputs, no controller, no metrics, no
//! cost, integrated `LANES` episodes at a time by `rk4_lanes` as the native rollouts do, the
//! groups split over all cores with rayon (the count is rounded up to whole groups of
//! 60,000-substep episodes). Used by benchmarks/bench_leaderboard.py to show how fast the main
//! job could be at best.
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

use glider_env::dynamics::{rk4_lanes, LaneParams, LaneStep, LaneWork, LANES, THETA, Z};
use glider_env::rollout::ReferencePolicy;
use glider_env::{Drag, FloatingSurface, GliderParams};
use rayon::prelude::*;
use serde_json::Value;

const CONTROLLERS: [&str; 3] = ["pid", "ladrc", "fladrc"];

/// One group of LANES episodes, `per` substeps each: built for AVX2 where the CPU has it, as
/// the native rollouts' lanes are (`lanes::run_lanes`), so that the floor is not slower than them.
fn group(
    k: u64,
    params: &LaneParams,
    policies: &[ReferencePolicy],
    with_controllers: bool,
    surface: Option<FloatingSurface>,
) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        #[allow(unsafe_code)]
        return unsafe { group_avx2(k, params, policies, with_controllers, surface) };
    }
    group_body(k, params, policies, with_controllers, surface)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn group_avx2(
    k: u64,
    params: &LaneParams,
    policies: &[ReferencePolicy],
    with_controllers: bool,
    surface: Option<FloatingSurface>,
) -> f64 {
    group_body(k, params, policies, with_controllers, surface)
}

#[inline(always)]
fn group_body(
    k: u64,
    params: &LaneParams,
    policies: &[ReferencePolicy],
    with_controllers: bool,
    surface: Option<FloatingSurface>,
) -> f64 {
    let mut st = LaneStep::default();
    let mut work = LaneWork::default();
    for l in 0..LANES {
        st.y[Z][l] = 50.0 + (k as usize * LANES + l) as f64 * 1e-3;
    }
    // episodes 0, 1, 2 of every 6 fly a controller, 3, 4, 5 fixed inputs
    let mut lane_policies: Vec<Option<ReferencePolicy>> = (0..LANES)
        .map(|l| {
            let e = k as usize * LANES + l;
            (with_controllers && e % 6 < 3).then(|| policies[e % 6].clone())
        })
        .collect();
    for _ in 0..PER {
        for (l, pol) in lane_policies.iter_mut().enumerate() {
            st.u1[l] = match pol.as_mut() {
                Some(pol) => pol.act(&[st.y[Z][l], 100.0]).0.clamp(-0.5, 0.5),
                None => black_box(0.1),
            };
            let (s, c) = st.y[THETA][l].sin_cos();
            st.s0[l] = s;
            st.c0[l] = c;
        }
        rk4_lanes(params, Drag::Signed, surface, &mut st, &mut work, 0.01);
    }
    black_box(st.y[Z][0])
}

/// Substeps per episode: 60,000 (600 s at 0.01 s), as most of the suite's episodes have.
const PER: u64 = 60_000;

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
    let per = PER;
    let episodes = substeps.div_ceil(per);
    let policies: Vec<ReferencePolicy> = CONTROLLERS
        .iter()
        .map(|n| ReferencePolicy::new(n, &Value::Null, [-0.5, 0.5]).unwrap())
        .collect();
    // Episodes in groups of LANES, integrated together by `rk4_lanes` as the native rollouts
    // do (the fastest integration the core has); group k holds episodes k·LANES.. .
    let groups = episodes.div_ceil(LANES as u64);
    let params = LaneParams::from_fn(|_| p);
    let run = |k: u64| group(k, &params, &policies, with_controllers, surface);
    let sample = groups.min(3);
    let t0 = Instant::now();
    let single: f64 = (0..sample).map(run).sum();
    let ns = t0.elapsed().as_secs_f64() / (sample * per * LANES as u64) as f64 * 1e9;
    let t1 = Instant::now();
    let all: f64 = (0..groups).into_par_iter().map(run).sum();
    let wall = t1.elapsed().as_secs_f64();
    black_box(single + all);
    println!(
        "{{\"substeps\": {substeps}, \"controllers\": {with_controllers}, \
         \"ns_per_substep_1_thread\": {ns:.1}, \"threads\": {}, \"wall_s_all_threads\": {wall:.3}}}",
        rayon::current_num_threads()
    );
}
