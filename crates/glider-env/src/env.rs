//! The depth-tracking environment: `reset(seed)` and `step(action)` over eq. (5).

use glider_controllers::{Controller, Pid, PidConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

use crate::config::{ActionMode, EnvConfig, Feedforward, RewardConfig};
use crate::cost::{mass_drive_energy_j, max_vertical_speed, pump_energy_j, CostAcc, EpisodeCost};
use crate::dynamics::{glide_trim_u2, steady_glide, Glider, LaneStep, State, Q, THETA, U, W, Z};
use crate::error::{GliderError, Result};
use crate::metrics::{EpisodeAcc, EpisodeMetrics, SegmentAcc};
use crate::model::Surface;
use crate::params::GliderParams;
use crate::scenario::Scenario;

/// Observation layout (indices), in order.
pub const OBS_NAMES: [&str; 10] = [
    "depth_m",
    "target_depth_m",
    "depth_error_m",
    "vertical_speed_m_s",
    "pitch_rad",
    "pitch_rate_rad_s",
    "u1_kg",
    "u2_m",
    "u_m_s",
    "w_m_s",
];
pub const OBS_DIM: usize = 8;
pub const OBS_DIM_WITH_VELOCITIES: usize = 10;
/// Observations are clipped to their bounds; the pitch rate bound, rad/s.
pub const MAX_PITCH_RATE_OBS: f64 = 5.0;
/// Margin beyond the surface / max depth in the depth bounds (sensor noise), m.
pub const DEPTH_OBS_MARGIN: f64 = 10.0;

/// Random streams derived from the reset seed (ChaCha8 stream ids).
pub const STREAM_SCENARIO: u64 = 0;
pub const STREAM_PARAMS: u64 = 1;
pub const STREAM_NOISE: u64 = 2;

fn stream(seed: u64, id: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(id);
    r
}

/// Why an episode terminated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The state became NaN or infinite (the last finite state is kept).
    NonFiniteState,
    /// Speed √(u² + w²) (which bounds |u|, |w| and |ż|) beyond `max_speed_m_s`: outside
    /// eq. (5)'s validity envelope.
    SpeedEnvelope,
    /// |θ| ≥ π/2.
    PitchLimit,
    /// Depth above 0 m.
    Surfaced,
    /// Depth beyond `max_depth_m`.
    MaxDepth,
}

impl Termination {
    pub fn as_str(self) -> &'static str {
        match self {
            Termination::NonFiniteState => "non_finite_state",
            Termination::SpeedEnvelope => "speed_envelope",
            Termination::PitchLimit => "pitch_limit",
            Termination::Surfaced => "surfaced",
            Termination::MaxDepth => "max_depth",
        }
    }
}

/// What the seed made: the realised scenario and parameters. The same for every policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    pub seed: u64,
    pub scenario: Scenario,
    pub params: GliderParams,
    /// Factors applied to the hydrodynamic coefficients (all 1 without uncertainty).
    pub hydro_factors: [f64; 6],
}

impl World {
    pub fn draw(cfg: &EnvConfig, seed: u64) -> World {
        let scenario = cfg.scenario.realise(&mut stream(seed, STREAM_SCENARIO));
        let mut rng = stream(seed, STREAM_PARAMS);
        let d = cfg.scenario.uncertainty.hydro_delta;
        let mut f = [1.0; 6];
        if d > 0.0 {
            use rand::Rng;
            for x in &mut f {
                *x = 1.0 - d + 2.0 * d * rng.random::<f64>();
            }
        }
        World {
            seed,
            params: cfg.params.scaled_hydro(&f),
            scenario,
            hydro_factors: f,
        }
    }
}

/// One actuator: saturation, then an optional first-order lag (exact discretisation), then an
/// optional rate limit. `value` is what is applied to the plant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Actuator {
    pub limits: [f64; 2],
    /// 1 − exp(−dt/τ), or 1 without a lag.
    lag_gain: f64,
    /// Maximum change per substep, or +∞ (stored as None for JSON).
    max_delta: Option<f64>,
    lagged: f64,
    pub value: f64,
}

impl Actuator {
    fn new(limits: [f64; 2], lag_s: Option<f64>, rate: Option<f64>, dt: f64) -> Self {
        Actuator {
            limits,
            lag_gain: lag_s.map_or(1.0, |tau| 1.0 - (-dt / tau).exp()),
            max_delta: rate.map(|r| r * dt),
            lagged: 0.0,
            value: 0.0,
        }
    }

    fn reset_to(&mut self, v: f64) {
        self.lagged = v;
        self.value = v;
    }

    /// Advance one substep towards `command`; returns Δ applied (signed).
    #[inline(always)]
    fn update(&mut self, command: f64) -> f64 {
        let target = clamp_checked_bounds(command, self.limits[0], self.limits[1]);
        self.lagged += self.lag_gain * (target - self.lagged);
        let prev = self.value;
        self.value = match self.max_delta {
            Some(m) => prev + clamp_checked_bounds(self.lagged - prev, -m, m),
            None => self.lagged,
        };
        self.value - prev
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Status {
    NotReset,
    Running,
    Ended { terminated: Option<Termination> },
}

/// The result of one `step`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub termination: Option<Termination>,
}

/// Per-step facts for `info` and metrics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    pub t: f64,
    pub state: State,
    pub u1: f64,
    pub u2: f64,
    pub disturbance: f64,
    pub target_depth: f64,
    pub pitch_reference: f64,
}

/// The environment. Cloning it, or serialising and restoring it, reproduces its next steps
/// exactly (the noise stream's position is part of the state).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GliderEnv {
    cfg: EnvConfig,
    substeps: usize,
    max_steps: u64,
    obs_dim: usize,
    obs_low: Vec<f64>,
    obs_high: Vec<f64>,
    // --- episode ---
    world: World,
    state: State,
    /// Physics substeps since reset; t = n·physics_dt.
    n: u64,
    steps: u64,
    segment: usize,
    u1: Actuator,
    u2: Actuator,
    autopilot: Pid,
    ff: f64,
    noise: ChaCha8Rng,
    noise_dist: Option<NormalSpec>,
    status: Status,
    obs: Vec<f64>,
    /// (θ, sin θ, cos θ) of the last observed state: the next RK4 step starts from the same θ
    /// and reuses them (one `sin_cos` per substep fewer when every substep is observed, as in
    /// the reference controllers' runs). Not serialised: a restored env recomputes them.
    #[serde(skip, default = "no_trig")]
    trig: [f64; 3],
    /// Control metrics, accumulated every substep when enabled.
    metrics: Option<EpisodeAcc>,
    termination_time: Option<f64>,
    /// The episode cost J, accumulated every substep (the default reward is −ΔJ).
    cost: CostAcc,
    episode_return: f64,
}

/// What the first part of a substep leaves for the integration and the last part.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Substep {
    t: f64,
    prev: State,
    du1: f64,
    du2: f64,
    s0: f64,
    c0: f64,
    burst: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct NormalSpec {
    std: f64,
}

impl GliderEnv {
    pub fn new(cfg: EnvConfig) -> Result<Self> {
        cfg.validate()?;
        let substeps = cfg.substeps()?;
        let obs_dim = if cfg.observe_velocities {
            OBS_DIM_WITH_VELOCITIES
        } else {
            OBS_DIM
        };
        let (obs_low, obs_high) = observation_bounds(&cfg, obs_dim);
        let world = World::draw(&cfg, 0);
        let autopilot = Pid::new(PidConfig {
            kp: cfg.autopilot.kp,
            ki: cfg.autopilot.ki,
            kd: cfg.autopilot.kd,
            dt: cfg.physics_dt,
            output_min: -1.0e3,
            output_max: 1.0e3,
            anti_windup: false,
        })?;
        let s = &cfg.scenario;
        let a = &s.actuators;
        let dt = cfg.physics_dt;
        let mut env = GliderEnv {
            substeps,
            max_steps: cfg.max_episode_steps(),
            obs_dim,
            obs_low,
            obs_high,
            world,
            state: State::zeros(),
            n: 0,
            steps: 0,
            segment: 0,
            u1: Actuator::new(s.u1_limits_kg, a.u1_lag_s, a.u1_rate_kg_s, dt),
            u2: Actuator::new(s.u2_limits_m, a.u2_lag_s, a.u2_rate_m_s, dt),
            autopilot,
            ff: 0.0,
            noise: stream(0, STREAM_NOISE),
            noise_dist: None,
            status: Status::NotReset,
            obs: vec![0.0; obs_dim],
            trig: no_trig(),
            metrics: None,
            termination_time: None,
            cost: CostAcc::new(cfg.reward.cost_weights()),
            episode_return: 0.0,
            cfg,
        };
        env.reset(0);
        env.status = Status::NotReset;
        Ok(env)
    }

    pub fn from_json(options: &serde_json::Value) -> Result<Self> {
        Self::new(EnvConfig::from_json(options)?)
    }

    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }
    pub fn world(&self) -> &World {
        &self.world
    }
    pub fn state(&self) -> &State {
        &self.state
    }
    pub fn time(&self) -> f64 {
        substeps_f64(self.n) * self.cfg.physics_dt
    }
    pub fn steps(&self) -> u64 {
        self.steps
    }
    pub fn substeps_per_step(&self) -> usize {
        self.substeps
    }
    pub fn max_episode_steps(&self) -> u64 {
        self.max_steps
    }
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    pub fn action_dim(&self) -> usize {
        self.cfg.action_mode.dim()
    }
    pub fn observation_bounds(&self) -> (&[f64], &[f64]) {
        (&self.obs_low, &self.obs_high)
    }
    pub fn observation(&self) -> &[f64] {
        &self.obs
    }
    pub fn status(&self) -> Status {
        self.status
    }
    pub fn applied(&self) -> (f64, f64) {
        (self.u1.value, self.u2.value)
    }

    /// Start an episode: draw the world from `seed` (scenario, parameters, noise streams) and
    /// put the glider at rest at the initial depth and pitch. Returns the first observation.
    pub fn reset(&mut self, seed: u64) -> &[f64] {
        self.world = World::draw(&self.cfg, seed);
        let s = &self.world.scenario;
        self.state =
            State::from_column_slice(&[0.0, s.initial_depth_m, s.initial_pitch_rad, 0.0, 0.0, 0.0]);
        self.n = 0;
        self.steps = 0;
        self.segment = 0;
        self.u1.reset_to(0.0);
        self.autopilot.reset();
        self.ff = self.feedforward(0);
        // U2 starts at the balance of the initial pitch at rest (the glider is trimmed).
        let u2_0 = self
            .world
            .params
            .static_trim_u2(s.initial_pitch_rad)
            .clamp(s.u2_limits_m[0], s.u2_limits_m[1]);
        self.u2.reset_to(u2_0);
        self.noise = stream(seed, STREAM_NOISE);
        self.noise_dist = (s.depth_noise_std_m > 0.0).then_some(NormalSpec {
            std: s.depth_noise_std_m,
        });
        self.status = Status::Running;
        self.termination_time = None;
        self.episode_return = 0.0;
        self.cost.reset();
        self.start_cost_segment(0);
        if self.metrics.is_some() {
            let mut acc = EpisodeAcc::new();
            acc.current = Some(self.segment_acc(0));
            self.metrics = Some(acc);
        }
        self.write_obs();
        &self.obs
    }

    /// Switch the per-substep control metrics on or off (off by default: training does not pay
    /// for them). Takes effect at the next reset.
    pub fn set_metrics(&mut self, on: bool) {
        self.metrics = on.then(EpisodeAcc::new);
    }

    /// The metrics of the current (or just finished) episode, if enabled.
    pub fn episode_metrics(&self) -> Option<EpisodeMetrics> {
        let acc = self.metrics.as_ref()?;
        let term = match self.status {
            Status::Ended {
                terminated: Some(t),
            } => Some((t.as_str(), self.termination_time.unwrap_or(0.0))),
            _ => None,
        };
        Some(acc.finish(self.world.scenario.duration_s, term))
    }

    fn segment_acc(&self, seg: usize) -> SegmentAcc {
        let s = &self.world.scenario;
        let start = s.schedule[seg].t_s;
        let end = s.schedule.get(seg + 1).map_or(s.duration_s, |n| n.t_s);
        let mut onsets: Vec<f64> = s
            .disturbance
            .bursts
            .iter()
            .map(|b| b.onset_s)
            .filter(|&o| o >= start && o < end)
            .collect();
        onsets.sort_by(f64::total_cmp);
        SegmentAcc::new(
            self.time().max(start),
            end,
            self.state[Z],
            s.schedule[seg].depth_m,
            &onsets,
        )
    }

    /// Start segment `seg` of J: its earliest arrival from the steady glide at the U1 limit
    /// (at the segment's pitch reference, else at the scenario's glide pitch).
    fn start_cost_segment(&mut self, seg: usize) {
        let s = &self.world.scenario;
        let sp = &s.schedule[seg];
        let (z, target) = (self.state[Z], sp.depth_m);
        let diving = target > z;
        let fallback = if diving {
            -s.glide_pitch_rad
        } else {
            s.glide_pitch_rad
        };
        let p = &self.world.params;
        let v_max = sp
            .pitch_rad
            .and_then(|th| max_vertical_speed(p, th, s.u1_limits_kg, diving))
            .or_else(|| max_vertical_speed(p, fallback, s.u1_limits_kg, diving));
        self.cost.start_segment(self.time(), z, target, v_max);
    }

    /// The episode cost J so far, with its terms.
    pub fn episode_cost(&self) -> EpisodeCost {
        self.cost.episode_cost()
    }

    /// The sum of the rewards since the last reset.
    pub fn episode_return(&self) -> f64 {
        self.episode_return
    }

    /// When the episode ended by termination: the reason and the time.
    pub fn termination(&self) -> Option<(Termination, f64)> {
        match self.status {
            Status::Ended {
                terminated: Some(t),
            } => Some((t, self.termination_time.unwrap_or(0.0))),
            _ => None,
        }
    }

    fn feedforward(&self, segment: usize) -> f64 {
        let s = &self.world.scenario;
        let theta = s.schedule[segment].pitch_rad.unwrap_or(0.0);
        let p = &self.world.params;
        match self.cfg.autopilot.feedforward {
            Feedforward::None => 0.0,
            Feedforward::Static => p.static_trim_u2(theta),
            Feedforward::Glide => {
                // diving nose-down with positive m_b, climbing nose-up with negative m_b
                let m_b = if theta <= 0.0 {
                    s.u1_limits_kg[1]
                } else {
                    s.u1_limits_kg[0]
                };
                match steady_glide(p, theta, m_b) {
                    Some((u, w)) if u > 0.0 => glide_trim_u2(p, theta, m_b, u, w),
                    _ => p.static_trim_u2(theta),
                }
            }
        }
    }

    #[inline(always)]
    pub fn target(&self) -> (f64, f64) {
        let sp = &self.world.scenario.schedule[self.segment];
        (sp.depth_m, sp.pitch_rad.unwrap_or(0.0))
    }

    /// Validate an action: right length, all finite. Nothing changes on error.
    pub fn check_action(&self, action: &[f64]) -> Result<()> {
        let dim = self.action_dim();
        if action.len() != dim {
            return Err(GliderError::InvalidAction(format!(
                "expected shape ({dim},) for action_mode {:?}, got {} value(s)",
                self.cfg.action_mode.as_str(),
                action.len()
            )));
        }
        if let Some(i) = action.iter().position(|a| !a.is_finite()) {
            return Err(GliderError::InvalidAction(format!(
                "action[{i}] = {} is not finite",
                action[i]
            )));
        }
        Ok(())
    }

    /// Map an action in [−1, 1] (clipped to it) onto [lo, hi].
    #[inline(always)]
    fn scale(a: f64, lim: [f64; 2]) -> f64 {
        let a = a.clamp(-1.0, 1.0);
        lim[0] + 0.5 * (a + 1.0) * (lim[1] - lim[0])
    }

    /// The action that commands `u1_kg` (for controllers that compute U1 in kg).
    pub fn action_for_u1(&self, u1_kg: f64) -> f64 {
        let l = self.world.scenario.u1_limits_kg;
        (2.0 * (u1_kg - l[0]) / (l[1] - l[0]) - 1.0).clamp(-1.0, 1.0)
    }

    /// Advance one control step (ZOH over `substeps` physics substeps).
    pub fn step(&mut self, action: &[f64]) -> Result<StepOutcome> {
        let (u1_cmd, u2_direct) = self.step_begin(action)?;
        let mut pumped = 0.0;
        let mut moved = 0.0;
        let mut termination = None;
        for _ in 0..self.substeps {
            let (dp, dm, term) = self.substep(u1_cmd, u2_direct);
            pumped += dp;
            moved += dm;
            if term.is_some() {
                termination = term;
                break;
            }
        }
        Ok(self.step_end(pumped, moved, termination))
    }

    /// The start of [`Self::step`]: the checks, and the commands the action gives (U1, and U2
    /// in direct mode). Nothing changes on error.
    #[inline(always)]
    pub(crate) fn step_begin(&mut self, action: &[f64]) -> Result<(f64, Option<f64>)> {
        match self.status {
            Status::Running => {}
            Status::NotReset => return Err(GliderError::NotReset),
            Status::Ended { terminated } => {
                return Err(GliderError::EpisodeEnded(match terminated {
                    Some(t) => format!("terminated: {}", t.as_str()),
                    None => "truncated at the scenario's duration".into(),
                }))
            }
        }
        self.check_action(action)?;
        let u1_cmd = Self::scale(action[0], self.u1.limits);
        let u2_direct = (self.cfg.action_mode == ActionMode::Direct)
            .then(|| Self::scale(action[1], self.u2.limits));
        Ok((u1_cmd, u2_direct))
    }

    /// The end of [`Self::step`] after its substeps (`pumped`, `moved`: the summed |ΔU1|,
    /// |ΔU2|; `termination`: why the last substep ended the episode).
    #[inline(always)]
    pub(crate) fn step_end(
        &mut self,
        pumped: f64,
        moved: f64,
        termination: Option<Termination>,
    ) -> StepOutcome {
        self.steps += 1;
        let t = self.time();
        self.write_obs();
        let (target, _) = self.target();
        let abs_err = (target - self.state[Z]).abs();
        let s = &self.world.scenario;
        let terminated = termination.is_some();
        let t_left = (s.duration_s - t).max(0.0);
        let cost_increment = self.cost.end_step(terminated, abs_err, t_left);
        let reward = match &self.cfg.reward {
            RewardConfig::Cost(_) => -cost_increment,
            RewardConfig::TrackingV0(r) => {
                let err = abs_err / r.depth_scale_m;
                let mut reward = -(r.depth_weight * err * self.cfg.control_dt
                    + r.pump_weight * pumped / (s.u1_limits_kg[1] - s.u1_limits_kg[0])
                    + r.mass_weight * moved / (s.u2_limits_m[1] - s.u2_limits_m[0]));
                if terminated {
                    reward -= r.termination_penalty + r.depth_weight * err * t_left;
                }
                reward
            }
        };
        self.episode_return += reward;
        let truncated = !terminated && self.steps >= self.max_steps;
        if terminated || truncated {
            self.status = Status::Ended {
                terminated: termination,
            };
        }
        StepOutcome {
            reward,
            terminated,
            truncated,
            termination,
        }
    }

    /// Physics substeps per control step.
    #[inline(always)]
    pub(crate) fn substeps(&self) -> usize {
        self.substeps
    }

    /// One physics substep with the actuators commanded; returns (|ΔU1|, |ΔU2|, termination).
    #[inline(always)]
    fn substep(&mut self, u1_cmd: f64, u2_direct: Option<f64>) -> (f64, f64, Option<Termination>) {
        let sub = self.substep_begin(u1_cmd, u2_direct);
        self.integrate(&sub);
        self.substep_end(&sub)
    }

    /// The first part of a substep: the reference schedule, the autopilot, the actuators; what
    /// the integration and [`Self::substep_end`] need.
    #[inline(always)]
    pub(crate) fn substep_begin(&mut self, u1_cmd: f64, u2_direct: Option<f64>) -> Substep {
        let dt = self.cfg.physics_dt;
        let t = self.time();
        // advance the reference schedule
        while self
            .world
            .scenario
            .schedule
            .get(self.segment + 1)
            .is_some_and(|next| t >= next.t_s)
        {
            self.segment += 1;
            self.ff = self.feedforward(self.segment);
            self.start_cost_segment(self.segment);
            if self.metrics.is_some() {
                let next = self.segment_acc(self.segment);
                if let Some(acc) = self.metrics.as_mut() {
                    if let Some(cur) = acc.current.take() {
                        acc.done.push(cur.finish(false));
                    }
                    acc.current = Some(next);
                }
            }
        }
        let u2_cmd = match u2_direct {
            Some(v) => v,
            None => {
                let theta_ref = self.target().1;
                let (theta, q) = (self.state[THETA], self.state[Q]);
                // PID on e = θ_ref − θ with ė = −q; U2 moves forward (nose down) when θ > θ_ref.
                self.ff - self.autopilot.update_with_rate(theta_ref, theta, -q).output
            }
        };
        let du1 = self.u1.update(u1_cmd);
        let du2 = self.u2.update(u2_cmd);
        let theta = self.state[THETA];
        let (s0, c0) = if self.trig[0].to_bits() == theta.to_bits() {
            (self.trig[1], self.trig[2])
        } else {
            theta.sin_cos()
        };
        Substep {
            t,
            prev: self.state,
            du1,
            du2,
            s0,
            c0,
            // Most substeps see no burst: those are integrated with d ≡ 0 (same values, no
            // burst scan at each of RK4's four stages).
            burst: self.world.scenario.disturbance_active_in(t, t + dt),
        }
    }

    /// The substep's RK4 step of this env alone.
    #[inline(always)]
    fn integrate(&mut self, sub: &Substep) {
        let (t, dt, s0, c0) = (sub.t, self.cfg.physics_dt, sub.s0, sub.c0);
        let scenario = &self.world.scenario;
        let (params, u1, u2) = (&self.world.params, self.u1.value, self.u2.value);
        let (drag, surface) = (self.cfg.model.drag, self.cfg.model.floating_surface());
        if sub.burst {
            let f = Glider {
                params,
                u1,
                u2,
                disturbance: |t: f64| scenario.disturbance_at(t),
                drag,
                surface,
            };
            f.rk4_step_trig(t, &mut self.state, dt, s0, c0);
        } else {
            let f = Glider {
                params,
                u1,
                u2,
                disturbance: |_t: f64| 0.0,
                drag,
                surface,
            };
            f.rk4_step_trig(t, &mut self.state, dt, s0, c0);
        }
    }

    /// This env's lane of a [`LaneStep`] for the substep `sub` began: state, applied inputs,
    /// d(t) at the stage times (0 without an active burst, as [`Self::integrate`] does) and
    /// sin θ, cos θ.
    #[inline(always)]
    pub(crate) fn lane_inputs(&self, sub: &Substep, st: &mut LaneStep, l: usize) {
        for (i, v) in self.state.iter().enumerate() {
            st.y[i][l] = *v;
        }
        st.u1[l] = self.u1.value;
        st.u2[l] = self.u2.value;
        let (t, h) = (sub.t, self.cfg.physics_dt);
        let s = &self.world.scenario;
        let d = if sub.burst {
            [
                s.disturbance_at(t),
                s.disturbance_at(t + 0.5 * h),
                s.disturbance_at(t + h),
            ]
        } else {
            [0.0; 3]
        };
        for (k, v) in d.into_iter().enumerate() {
            st.d[k][l] = v;
        }
        st.s0[l] = sub.s0;
        st.c0[l] = sub.c0;
    }

    /// Put lane `l` of an integrated [`LaneStep`] back as this env's state.
    #[inline(always)]
    pub(crate) fn set_lane_state(&mut self, st: &LaneStep, l: usize) {
        for (i, v) in self.state.iter_mut().enumerate() {
            *v = st.y[i][l];
        }
    }

    /// The last part of a substep, after the integration: the clock, the envelope, J and the
    /// metrics. Returns (|ΔU1|, |ΔU2|, termination).
    #[inline(always)]
    pub(crate) fn substep_end(&mut self, sub: &Substep) -> (f64, f64, Option<Termination>) {
        let dt = self.cfg.physics_dt;
        let (du1, du2, prev) = (sub.du1, sub.du2, sub.prev);
        let (dp, dm) = (du1.abs(), du2.abs());
        self.n += 1;
        let term = self.check_envelope();
        if term == Some(Termination::NonFiniteState) {
            // keep the last finite state, and the clock that goes with it
            self.state = prev;
            self.n -= 1;
        }
        // J: the pump works at the depth the move ends at (the substep's end)
        let z = self.state[Z];
        let p = &self.world.params;
        let energy = (
            pump_energy_j(du1, z, p.g),
            mass_drive_energy_j(du2, p.m_p, p.g),
        );
        let t_end = substeps_f64(self.n) * dt;
        let abs_err = (self.world.scenario.schedule[self.segment].depth_m - z).abs();
        self.cost.substep(t_end, dt, abs_err, energy.0, energy.1);
        if let Some(acc) = self.metrics.as_mut() {
            if let Some(cur) = acc.current.as_mut() {
                let l1 = self.u1.limits;
                let l2 = self.u2.limits;
                let (v1, v2) = (self.u1.value, self.u2.value);
                cur.update(
                    t_end,
                    dt,
                    z,
                    dp,
                    dm,
                    v1 <= l1[0] || v1 >= l1[1],
                    v2 <= l2[0] || v2 >= l2[1],
                    energy,
                );
            }
        }
        if term.is_some() {
            self.termination_time = Some(t_end);
        }
        (dp, dm, term)
    }

    #[inline(always)]
    fn check_envelope(&self) -> Option<Termination> {
        let y = &self.state;
        if !y.iter().all(|v| v.is_finite()) {
            return Some(Termination::NonFiniteState);
        }
        let s = &self.world.scenario;
        // |u|, |w| and |ż| are all bounded by the speed √(u² + w²): one check, no trigonometry
        let vmax = s.max_speed_m_s;
        if y[U] * y[U] + y[W] * y[W] > vmax * vmax {
            return Some(Termination::SpeedEnvelope);
        }
        if y[THETA].abs() >= FRAC_PI_2 {
            return Some(Termination::PitchLimit);
        }
        if y[Z] < 0.0 && self.cfg.model.surface == Surface::Terminate {
            return Some(Termination::Surfaced);
        }
        if y[Z] > s.max_depth_m {
            return Some(Termination::MaxDepth);
        }
        None
    }

    fn write_obs(&mut self) {
        let y = self.state;
        let (s, c) = y[THETA].sin_cos();
        self.trig = [y[THETA], s, c];
        let depth = match self.noise_dist {
            Some(n) => y[Z] + Normal::new(0.0, n.std).map_or(0.0, |d| d.sample(&mut self.noise)),
            None => y[Z],
        };
        let (target, _) = self.target();
        let raw = [
            depth,
            target,
            target - depth,
            y[W] * c - y[U] * s,
            y[THETA],
            y[Q],
            self.u1.value,
            self.u2.value,
            y[U],
            y[W],
        ];
        let bounds = self.obs_low.iter().zip(&self.obs_high);
        for ((o, v), (lo, hi)) in self.obs.iter_mut().zip(raw).zip(bounds) {
            *o = clamp_checked_bounds(v, *lo, *hi);
        }
    }

    /// Facts about the last step, for `info`.
    pub fn info(&self) -> StepInfo {
        let (target, pitch) = self.target();
        let t = self.time();
        StepInfo {
            t,
            state: self.state,
            u1: self.u1.value,
            u2: self.u2.value,
            disturbance: self.world.scenario.disturbance_at(t),
            target_depth: target,
            pitch_reference: pitch,
        }
    }
}

/// A substep count as f64: the same value as `n as f64` (exact below 2⁵³ either way, and a
/// count never reaches 2⁶³), through the signed conversion: one instruction where the unsigned
/// one takes a five-instruction sequence on x86-64 before AVX-512 (two of them per substep).
#[inline(always)]
fn substeps_f64(n: u64) -> f64 {
    debug_assert!(n < 1 << 53);
    n as i64 as f64
}

/// `v.clamp(lo, hi)` for bounds already checked (lo ≤ hi, neither NaN) when the env was built:
/// the same two comparisons as `f64::clamp`, so the same value (NaN included), without its
/// check of the bounds at every call (ten observations and two actuators per substep).
#[inline(always)]
fn clamp_checked_bounds(v: f64, lo: f64, hi: f64) -> f64 {
    debug_assert!(lo <= hi);
    let mut x = v;
    if x < lo {
        x = lo;
    }
    if x > hi {
        x = hi;
    }
    x
}

/// The cache value that matches no state (NaN never equals θ's bits of a finite state).
fn no_trig() -> [f64; 3] {
    [f64::NAN; 3]
}

/// ż = w cos θ − u sin θ (the observation writes the same expression with its own sin/cos).
#[inline(always)]
pub fn vertical_speed(y: &State) -> f64 {
    let (s, c) = y[THETA].sin_cos();
    y[W] * c - y[U] * s
}

fn observation_bounds(cfg: &EnvConfig, dim: usize) -> (Vec<f64>, Vec<f64>) {
    let s = &cfg.scenario;
    let dmax = s.max_depth_m + DEPTH_OBS_MARGIN;
    let v = s.max_speed_m_s;
    let low = [
        -DEPTH_OBS_MARGIN,
        0.0,
        -dmax - DEPTH_OBS_MARGIN,
        -v,
        -FRAC_PI_2,
        -MAX_PITCH_RATE_OBS,
        s.u1_limits_kg[0],
        s.u2_limits_m[0],
        -v,
        -v,
    ];
    let high = [
        dmax,
        s.max_depth_m,
        dmax + DEPTH_OBS_MARGIN,
        v,
        FRAC_PI_2,
        MAX_PITCH_RATE_OBS,
        s.u1_limits_kg[1],
        s.u2_limits_m[1],
        v,
        v,
    ];
    (low[..dim].to_vec(), high[..dim].to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn env(opts: serde_json::Value) -> GliderEnv {
        GliderEnv::from_json(&opts).unwrap()
    }

    fn run(
        e: &mut GliderEnv,
        seed: u64,
        actions: impl Fn(usize) -> f64,
        n: usize,
    ) -> Vec<Vec<f64>> {
        e.reset(seed);
        let mut out = vec![e.observation().to_vec()];
        for k in 0..n {
            let o = e.step(&[actions(k)]).unwrap();
            out.push(e.observation().to_vec());
            if o.terminated || o.truncated {
                break;
            }
        }
        out
    }

    #[test]
    fn same_seed_same_trajectory_bitwise() {
        let mut a = env(json!({"scenario": {"base": "random", "depth_noise_std_m": 0.1}}));
        let mut b = a.clone();
        let ta = run(&mut a, 42, |k| (k as f64 * 0.1).sin(), 200);
        let tb = run(&mut b, 42, |k| (k as f64 * 0.1).sin(), 200);
        assert_eq!(ta, tb);
        let tc = run(&mut b, 43, |k| (k as f64 * 0.1).sin(), 200);
        assert_ne!(ta, tc);
    }

    #[test]
    fn world_independent_of_actions() {
        let cfg = json!({"scenario": {"base": "random", "uncertainty": {"hydro_delta": 0.2},
                          "depth_noise_std_m": 0.5}});
        let mut a = env(cfg.clone());
        let mut b = env(cfg);
        a.reset(9);
        b.reset(9);
        assert_eq!(a.world(), b.world());
        for _ in 0..50 {
            a.step(&[1.0]).unwrap();
            b.step(&[0.2]).unwrap();
        }
        // same world after different actions; reset again gives the same draw too
        assert_eq!(a.world(), b.world());
        let w = a.world().clone();
        a.reset(9);
        assert_eq!(a.world(), &w);
        assert!(w.hydro_factors.iter().all(|f| (0.8..=1.2).contains(f)));
        assert!(w.hydro_factors.iter().any(|f| *f != 1.0));
    }

    #[test]
    fn bad_action_changes_nothing() {
        let mut a = env(json!({"scenario": "paper-case2"}));
        let mut b = a.clone();
        a.reset(1);
        b.reset(1);
        a.step(&[0.5]).unwrap();
        b.step(&[0.5]).unwrap();
        for bad in [vec![f64::NAN], vec![0.1, 0.2], vec![], vec![f64::INFINITY]] {
            let e = a.step(&bad).unwrap_err();
            assert!(matches!(e, GliderError::InvalidAction(_)), "{e}");
        }
        a.step(&[0.5]).unwrap();
        b.step(&[0.5]).unwrap();
        assert_eq!(a.observation(), b.observation());
        assert_eq!(a.state(), b.state());
    }

    #[test]
    fn out_of_range_action_is_clipped() {
        let mut a = env(json!({"scenario": "paper-case2"}));
        let mut b = a.clone();
        a.reset(1);
        b.reset(1);
        a.step(&[7.0]).unwrap();
        b.step(&[1.0]).unwrap();
        assert_eq!(a.observation(), b.observation());
        assert_eq!(a.applied().0, 0.5);
    }

    #[test]
    fn step_needs_reset() {
        let mut e = env(json!({"scenario": {"base": "paper-case2", "duration_s": 3.0}}));
        assert_eq!(e.step(&[0.0]).unwrap_err(), GliderError::NotReset);
        e.reset(0);
        assert!(!e.step(&[1.0]).unwrap().truncated);
        assert!(!e.step(&[1.0]).unwrap().truncated);
        assert!(e.step(&[1.0]).unwrap().truncated);
        assert!(matches!(e.step(&[1.0]), Err(GliderError::EpisodeEnded(_))));
        e.reset(0);
        assert!(e.step(&[1.0]).is_ok());
    }

    #[test]
    fn surfacing_terminates_with_reason() {
        let mut e = env(json!({"scenario": "paper-case2", "model": {"surface": "terminate"}}));
        e.reset(0);
        let o = e.step(&[-1.0]).unwrap();
        assert!(o.terminated && !o.truncated);
        assert_eq!(o.termination, Some(Termination::Surfaced));
        assert!(o.reward < -100.0);
        assert!(e.observation().iter().all(|v| v.is_finite()));
    }

    #[test]
    fn blow_up_is_caught_not_returned() {
        // an absurd buoyancy range drives w past the envelope within a step
        let mut e =
            env(json!({"scenario": {"base": "paper-case2", "u1_limits_kg": [-500.0, 500.0]}}));
        e.reset(0);
        let mut term = None;
        for _ in 0..100 {
            let o = e.step(&[1.0]).unwrap();
            if o.terminated {
                term = o.termination;
                break;
            }
        }
        assert_eq!(term, Some(Termination::SpeedEnvelope));
        let (lo, hi) = e.observation_bounds();
        for (i, v) in e.observation().iter().enumerate() {
            assert!(v.is_finite() && *v >= lo[i] && *v <= hi[i]);
        }
    }

    /// The pitch autopilot brings pitch from rest to −1 rad, holds it in the dive and after the
    /// glider has stopped at depth, in both presets (docs/model.md's hazard).
    #[test]
    fn autopilot_holds_pitch_after_stopping() {
        for preset in ["literal", "rigid-body"] {
            let mut e = env(
                json!({"scenario": {"base": "paper-case2", "duration_s": 900.0},
                                   "params": preset, "control_dt": 0.1}),
            );
            e.reset(0);
            let mut worst_late: f64 = 0.0;
            for k in 0..9000 {
                // a depth PD (0.05 kg/m on the error, 1 kg·s/m on ż) that stops the glider
                let obs = e.observation().to_vec();
                let a = e.action_for_u1(0.05 * obs[2] - 1.0 * obs[3]);
                let o = e.step(&[a]).unwrap();
                assert!(
                    !o.terminated,
                    "{preset}: terminated {:?} at step {k}",
                    o.termination
                );
                if k > 3000 {
                    worst_late = worst_late.max((e.state()[THETA] + 1.0).abs());
                }
            }
            assert!(
                (e.state()[Z] - 100.0).abs() < 1.0,
                "{preset}: z = {}",
                e.state()[Z]
            );
            assert!(e.state()[U].abs() < 0.05, "{preset}: still moving");
            assert!(worst_late < 0.02, "{preset}: pitch error {worst_late}");
        }
    }

    #[test]
    fn validation_errors_name_the_field() {
        for (opts, field) in [
            (json!({"control_dt": 0.015}), "control_dt"),
            (json!({"physics_dt": 0.0}), "physics_dt"),
            (json!({"physics_dt": -1.0}), "physics_dt"),
            (json!({"control_dt": "x"}), "control_dt"),
            (json!({"action_mode": "thrust"}), "buoyancy"),
            (json!({"bogus": 1}), "scenario"),
            (json!({"reward": {"depth_scale_m": 0.0}}), "depth_scale_m"),
            (json!({"reward": {"nope": 1.0}}), "nope"),
            (json!({"autopilot": {"kp": "nan"}}), "autopilot"),
            (json!({"params": {"m_f3": 0.0}}), "m_f3"),
            (json!({"scenario": {"max_depth_m": -5.0}}), "max_depth_m"),
        ] {
            let e = GliderEnv::from_json(&opts).unwrap_err().to_string();
            assert!(e.contains(field), "{opts}: {e}");
        }
    }

    #[test]
    fn serde_round_trip_continues_identically() {
        let mut a = env(json!({"scenario": {"base": "random", "depth_noise_std_m": 0.2}}));
        a.reset(5);
        for _ in 0..10 {
            a.step(&[0.7]).unwrap();
        }
        let s = serde_json::to_string(&a).unwrap();
        let mut b: GliderEnv = serde_json::from_str(&s).unwrap();
        for _ in 0..20 {
            a.step(&[0.1]).unwrap();
            b.step(&[0.1]).unwrap();
            assert_eq!(a.observation(), b.observation());
        }
    }
}
