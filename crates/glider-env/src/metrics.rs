//! Control metrics computed from the trajectory at every physics substep (so they mean the
//! same whatever rate a policy acts at), per reference segment and in total.
//!
//! Definitions (e = target − depth, true depth; step S = target − depth at segment start):
//! * `max_overshoot_m`: max over the segment of (depth − target)·sign(S), floored at 0;
//! * `rise_time_s`: from the first crossing of 10 % of S to the first crossing of 90 % of S;
//! * `settling_time_s`: time from the segment's start after which |e| stays within 2 % of |S|
//!   (None if it was outside at the segment's end); `settling_time_tight_s`: the same with the
//!   absolute band `TIGHT_BAND_M` (0.5 m), our reading of the paper's "converge to the target";
//! * `iae`, `ise`, `itae` (time from segment start): ∫|e|dt, ∫e²dt, ∫t|e|dt;
//! * `steady_state_error_m`: mean of e over the segment's last 10 %;
//! * `max_error_after_disturbance_m`: max |e| from the first disturbance onset in the segment
//!   to the segment's end (None without a burst);
//! * `pumped_kg` Σ|ΔU1|, `mass_travel_m` Σ|ΔU2| (applied values);
//! * `u1_at_limit_fraction`, `u2_at_limit_fraction`: fraction of time at a saturation limit.

use serde::{Deserialize, Serialize};

/// Width of the absolute settling band, m.
pub const TIGHT_BAND_M: f64 = 0.5;
/// The relative settling band (fraction of the step).
pub const SETTLING_BAND: f64 = 0.02;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentMetrics {
    pub start_s: f64,
    pub end_s: f64,
    pub start_depth_m: f64,
    pub target_depth_m: f64,
    pub max_overshoot_m: f64,
    pub rise_time_s: Option<f64>,
    pub settling_time_s: Option<f64>,
    pub settling_time_tight_s: Option<f64>,
    pub iae: f64,
    pub ise: f64,
    pub itae: f64,
    pub steady_state_error_m: f64,
    pub max_error_after_disturbance_m: Option<f64>,
    pub pumped_kg: f64,
    pub mass_travel_m: f64,
    pub u1_at_limit_fraction: f64,
    pub u2_at_limit_fraction: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    pub segments: Vec<SegmentMetrics>,
    /// Totals over the episode: sums of the integrals and effort, max of overshoot and
    /// disturbance error, time-weighted at-limit fractions; settling/rise of the last segment.
    pub total: SegmentMetrics,
    pub duration_s: f64,
    pub terminated: bool,
    pub termination: Option<String>,
    pub termination_time_s: Option<f64>,
}

/// Streaming accumulator for one segment.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct SegmentAcc {
    m: SegmentMetrics,
    planned_end_s: f64,
    sign: f64,
    band: f64,
    last_outside: Option<f64>,
    last_outside_tight: Option<f64>,
    ever_outside: bool,
    t10: Option<f64>,
    t90: Option<f64>,
    ss_sum: f64,
    ss_time: f64,
    first_onset: Option<f64>,
    at_limit_u1: f64,
    at_limit_u2: f64,
    time: f64,
}

impl SegmentAcc {
    pub(crate) fn new(
        start_s: f64,
        planned_end_s: f64,
        depth: f64,
        target: f64,
        first_onset: Option<f64>,
    ) -> Self {
        let step = target - depth;
        SegmentAcc {
            m: SegmentMetrics {
                start_s,
                end_s: start_s,
                start_depth_m: depth,
                target_depth_m: target,
                max_overshoot_m: 0.0,
                rise_time_s: None,
                settling_time_s: None,
                settling_time_tight_s: None,
                iae: 0.0,
                ise: 0.0,
                itae: 0.0,
                steady_state_error_m: 0.0,
                max_error_after_disturbance_m: None,
                pumped_kg: 0.0,
                mass_travel_m: 0.0,
                u1_at_limit_fraction: 0.0,
                u2_at_limit_fraction: 0.0,
            },
            planned_end_s,
            sign: if step >= 0.0 { 1.0 } else { -1.0 },
            band: SETTLING_BAND * step.abs(),
            last_outside: None,
            last_outside_tight: None,
            ever_outside: false,
            t10: None,
            t90: None,
            ss_sum: 0.0,
            ss_time: 0.0,
            first_onset,
            at_limit_u1: 0.0,
            at_limit_u2: 0.0,
            time: 0.0,
        }
    }

    /// One substep ending at `t` (length dt) with depth z, applied actuators and their change.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn update(
        &mut self,
        t: f64,
        dt: f64,
        z: f64,
        du1: f64,
        du2: f64,
        u1_at: bool,
        u2_at: bool,
    ) {
        let m = &mut self.m;
        let e = m.target_depth_m - z;
        let ae = e.abs();
        let ts = t - m.start_s;
        m.end_s = t;
        m.iae += ae * dt;
        m.ise += e * e * dt;
        m.itae += ts * ae * dt;
        m.max_overshoot_m = m.max_overshoot_m.max(-e * self.sign);
        let progress = (z - m.start_depth_m) * self.sign;
        let step = (m.target_depth_m - m.start_depth_m).abs();
        if self.t10.is_none() && progress >= 0.1 * step {
            self.t10 = Some(t);
        }
        if self.t90.is_none() && progress >= 0.9 * step {
            self.t90 = Some(t);
        }
        if ae > self.band {
            self.last_outside = Some(t);
            self.ever_outside = true;
        }
        if ae > TIGHT_BAND_M {
            self.last_outside_tight = Some(t);
        }
        if t >= self.planned_end_s - 0.1 * (self.planned_end_s - m.start_s) {
            self.ss_sum += e * dt;
            self.ss_time += dt;
        }
        if let Some(on) = self.first_onset {
            if t >= on {
                let cur = m.max_error_after_disturbance_m.unwrap_or(0.0);
                m.max_error_after_disturbance_m = Some(cur.max(ae));
            }
        }
        m.pumped_kg += du1;
        m.mass_travel_m += du2;
        if u1_at {
            self.at_limit_u1 += dt;
        }
        if u2_at {
            self.at_limit_u2 += dt;
        }
        self.time += dt;
    }

    pub(crate) fn finish(&self, terminated: bool) -> SegmentMetrics {
        let mut m = self.m.clone();
        let settled = |last: Option<f64>| -> Option<f64> {
            if terminated {
                return None;
            }
            match last {
                None => Some(0.0),
                Some(t) if t < m.end_s => Some(t - m.start_s),
                Some(_) => None,
            }
        };
        m.settling_time_s = settled(self.last_outside);
        m.settling_time_tight_s = settled(self.last_outside_tight);
        m.rise_time_s = match (self.t10, self.t90) {
            (Some(a), Some(b)) => Some(b - a),
            _ => None,
        };
        m.steady_state_error_m = if self.ss_time > 0.0 {
            self.ss_sum / self.ss_time
        } else {
            f64::NAN
        };
        if self.time > 0.0 {
            m.u1_at_limit_fraction = self.at_limit_u1 / self.time;
            m.u2_at_limit_fraction = self.at_limit_u2 / self.time;
        }
        if m.steady_state_error_m.is_nan() {
            m.steady_state_error_m = 0.0;
        }
        m
    }
}

/// Metrics of a whole episode, segment by segment.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct EpisodeAcc {
    pub(crate) done: Vec<SegmentMetrics>,
    pub(crate) current: Option<SegmentAcc>,
}

impl EpisodeAcc {
    pub(crate) fn new() -> Self {
        EpisodeAcc {
            done: Vec::new(),
            current: None,
        }
    }

    pub(crate) fn finish(
        &self,
        duration_s: f64,
        termination: Option<(&str, f64)>,
    ) -> EpisodeMetrics {
        let terminated = termination.is_some();
        let mut segments = self.done.clone();
        if let Some(c) = &self.current {
            segments.push(c.finish(terminated));
        }
        let mut total = segments
            .first()
            .cloned()
            .unwrap_or_else(|| SegmentAcc::new(0.0, 0.0, 0.0, 0.0, None).finish(terminated));
        if let Some(last) = segments.last() {
            total.end_s = last.end_s;
            total.target_depth_m = last.target_depth_m;
            total.rise_time_s = last.rise_time_s;
            total.settling_time_s = last.settling_time_s;
            total.settling_time_tight_s = last.settling_time_tight_s;
            total.steady_state_error_m = last.steady_state_error_m;
        }
        let mut time = 0.0;
        let (mut f1, mut f2) = (0.0, 0.0);
        for (i, s) in segments.iter().enumerate() {
            let len = s.end_s - s.start_s;
            time += len;
            f1 += s.u1_at_limit_fraction * len;
            f2 += s.u2_at_limit_fraction * len;
            if i == 0 {
                continue;
            }
            total.iae += s.iae;
            total.ise += s.ise;
            // ITAE in total uses time from the episode start
            total.itae += s.itae + s.start_s * s.iae;
            total.max_overshoot_m = total.max_overshoot_m.max(s.max_overshoot_m);
            total.pumped_kg += s.pumped_kg;
            total.mass_travel_m += s.mass_travel_m;
            total.max_error_after_disturbance_m = match (
                total.max_error_after_disturbance_m,
                s.max_error_after_disturbance_m,
            ) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
        }
        if time > 0.0 {
            total.u1_at_limit_fraction = f1 / time;
            total.u2_at_limit_fraction = f2 / time;
        }
        EpisodeMetrics {
            segments,
            total,
            duration_s,
            terminated,
            termination: termination.map(|(r, _)| r.to_string()),
            termination_time_s: termination.map(|(_, t)| t),
        }
    }
}
