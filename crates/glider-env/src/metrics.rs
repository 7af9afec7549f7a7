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
//!
//! Phases, disturbance response and energy (docs/metrics.md), all with the absolute band
//! `TIGHT_BAND_M`:
//! * `arrival_time_s`: time from the segment's start to the first substep with |e| ≤ band
//!   (None if never); the *hold phase* is everything from that substep to the segment's end;
//! * `hold_time_s`, `hold_iae` (∫|e|dt), `hold_rms_m` (√(∫e²dt / hold_time_s)),
//!   `hold_max_error_m` (max |e|) over the hold phase (None without one);
//! * `overshoot_m`: the first excursion past the target: max of (depth − target)·sign(S),
//!   floored at 0, from the first substep at or past the target until the first of: the depth
//!   back short of the target; |e| back inside the band after having left it past the target;
//!   the segment's first disturbance onset; the segment's end (0 if never reached);
//! * `steady_offset_m`: mean of e over the last 10 % of the hold phase as planned (from
//!   arrival to the segment's scheduled end; None without a hold phase or if the episode
//!   ended first);
//! * `disturbance`: per burst with its onset in the segment, the window from its onset to the
//!   next burst's onset or the segment's end: `peak_error_m` max |e|, `recovery_time_s` the
//!   last time |e| > band in the window minus the onset (0 if never outside; None if outside
//!   at the window's end);
//! * `pump_energy_j`, `mass_energy_j`, `energy_j`: the actuators' electrical energy
//!   (`cost::pump_energy_j`, `cost::mass_drive_energy_j`); `depth_change_m` = |S|;
//!   `energy_per_100m_j` = energy_j · 100 / depth_change_m (None below 1 m of change).

use serde::{Deserialize, Serialize};

/// Width of the absolute settling band, m.
pub const TIGHT_BAND_M: f64 = 0.5;
/// The relative settling band (fraction of the step).
pub const SETTLING_BAND: f64 = 0.02;

/// The scalar metrics of an episode's `total` ([`SegmentMetrics`] fields that are numbers or
/// undefined), in the order summaries list them: the ones the leaderboard summarises per track
/// (`_core.metadata()["metrics"]`). Not listed: the segment's position (`start_s`, `end_s`,
/// `start_depth_m`, `target_depth_m`) and the per-burst list `disturbance`.
pub const TOTAL_METRICS: &[&str] = &[
    "arrival_time_s",
    "hold_time_s",
    "hold_iae",
    "hold_rms_m",
    "hold_max_error_m",
    "overshoot_m",
    "steady_offset_m",
    "max_overshoot_m",
    "rise_time_s",
    "settling_time_s",
    "settling_time_tight_s",
    "iae",
    "ise",
    "itae",
    "steady_state_error_m",
    "max_error_after_disturbance_m",
    "pumped_kg",
    "mass_travel_m",
    "u1_at_limit_fraction",
    "u2_at_limit_fraction",
    "pump_energy_j",
    "mass_energy_j",
    "energy_j",
    "depth_change_m",
    "energy_per_100m_j",
];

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
    pub arrival_time_s: Option<f64>,
    pub hold_time_s: f64,
    pub hold_iae: f64,
    pub hold_rms_m: Option<f64>,
    pub hold_max_error_m: Option<f64>,
    pub overshoot_m: f64,
    pub steady_offset_m: Option<f64>,
    pub disturbance: Vec<BurstResponse>,
    pub pump_energy_j: f64,
    pub mass_energy_j: f64,
    pub energy_j: f64,
    pub depth_change_m: f64,
    pub energy_per_100m_j: Option<f64>,
}

/// The response to one disturbance burst (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BurstResponse {
    pub onset_s: f64,
    pub peak_error_m: f64,
    pub recovery_time_s: Option<f64>,
}

/// Streaming state of one burst's window.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct BurstAcc {
    onset_s: f64,
    peak: f64,
    last_outside: Option<f64>,
    last_t: f64,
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
    /// The progress (m towards the target) at which t10, t90 are taken: 0.1·|S|, 0.9·|S|.
    progress_10: f64,
    progress_90: f64,
    ss_sum: f64,
    ss_time: f64,
    /// When the steady-state window (the last 10 % of the planned segment) begins, s.
    ss_from_s: f64,
    /// The first burst's onset, s (+∞ without bursts: no time reaches it).
    first_onset_s: f64,
    at_limit_u1: f64,
    at_limit_u2: f64,
    time: f64,
    // phases
    hold_ise: f64,
    /// When the steady offset's window begins, s (+∞ until the arrival sets it).
    offset_from_s: f64,
    offset_sum: f64,
    offset_time: f64,
    crossed: bool,
    left_band_past: bool,
    excursion_done: bool,
    bursts: Vec<BurstAcc>,
    active_burst: usize,
}

impl SegmentAcc {
    pub(crate) fn new(
        start_s: f64,
        planned_end_s: f64,
        depth: f64,
        target: f64,
        onsets: &[f64],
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
                arrival_time_s: None,
                hold_time_s: 0.0,
                hold_iae: 0.0,
                hold_rms_m: None,
                hold_max_error_m: None,
                overshoot_m: 0.0,
                steady_offset_m: None,
                disturbance: Vec::new(),
                pump_energy_j: 0.0,
                mass_energy_j: 0.0,
                energy_j: 0.0,
                depth_change_m: step.abs(),
                energy_per_100m_j: None,
            },
            planned_end_s,
            sign: if step >= 0.0 { 1.0 } else { -1.0 },
            band: SETTLING_BAND * step.abs(),
            last_outside: None,
            last_outside_tight: None,
            ever_outside: false,
            t10: None,
            t90: None,
            progress_10: 0.1 * step.abs(),
            progress_90: 0.9 * step.abs(),
            ss_sum: 0.0,
            ss_time: 0.0,
            ss_from_s: planned_end_s - 0.1 * (planned_end_s - start_s),
            first_onset_s: onsets.first().copied().unwrap_or(f64::INFINITY),
            at_limit_u1: 0.0,
            at_limit_u2: 0.0,
            time: 0.0,
            hold_ise: 0.0,
            offset_from_s: f64::INFINITY,
            offset_sum: 0.0,
            offset_time: 0.0,
            crossed: false,
            left_band_past: false,
            excursion_done: false,
            bursts: onsets
                .iter()
                .map(|&o| BurstAcc {
                    onset_s: o,
                    peak: 0.0,
                    last_outside: None,
                    last_t: o,
                })
                .collect(),
            active_burst: 0,
        }
    }

    /// One substep ending at `t` (length dt) with depth z, applied actuators' |change| and
    /// the energy that change took.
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
        energy_j: (f64, f64),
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
        // (the thresholds are constants of the segment, computed once by `new`)
        let progress = (z - m.start_depth_m) * self.sign;
        if self.t10.is_none() && progress >= self.progress_10 {
            self.t10 = Some(t);
        }
        if self.t90.is_none() && progress >= self.progress_90 {
            self.t90 = Some(t);
        }
        if ae > self.band {
            self.last_outside = Some(t);
            self.ever_outside = true;
        }
        if ae > TIGHT_BAND_M {
            self.last_outside_tight = Some(t);
        }
        if t >= self.ss_from_s {
            self.ss_sum += e * dt;
            self.ss_time += dt;
        }
        if t >= self.first_onset_s {
            let cur = m.max_error_after_disturbance_m.unwrap_or(0.0);
            m.max_error_after_disturbance_m = Some(cur.max(ae));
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
        m.pump_energy_j += energy_j.0;
        m.mass_energy_j += energy_j.1;
        // phases
        if m.arrival_time_s.is_none() && ae <= TIGHT_BAND_M {
            m.arrival_time_s = Some(ts);
            self.offset_from_s = self.planned_end_s - 0.1 * (self.planned_end_s - t);
        }
        if m.arrival_time_s.is_some() {
            m.hold_time_s += dt;
            m.hold_iae += ae * dt;
            self.hold_ise += e * e * dt;
            m.hold_max_error_m = Some(m.hold_max_error_m.unwrap_or(0.0).max(ae));
            if t >= self.offset_from_s {
                self.offset_sum += e * dt;
                self.offset_time += dt;
            }
        }
        // the first excursion past the target
        let past = -e * self.sign;
        if !self.excursion_done {
            if t >= self.first_onset_s {
                self.excursion_done = true;
            } else if !self.crossed {
                if past >= 0.0 {
                    self.crossed = true;
                    m.overshoot_m = m.overshoot_m.max(past);
                }
            } else if past < 0.0 || (self.left_band_past && past <= TIGHT_BAND_M) {
                self.excursion_done = true;
            } else {
                m.overshoot_m = m.overshoot_m.max(past);
                self.left_band_past |= past > TIGHT_BAND_M;
            }
        }
        // disturbance windows
        let b = &mut self.bursts;
        if !b.is_empty() {
            while self.active_burst + 1 < b.len() && t >= b[self.active_burst + 1].onset_s {
                self.active_burst += 1;
            }
            let w = &mut b[self.active_burst];
            if t >= w.onset_s {
                w.peak = w.peak.max(ae);
                w.last_t = t;
                if ae > TIGHT_BAND_M {
                    w.last_outside = Some(t);
                }
            }
        }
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
        if m.hold_time_s > 0.0 {
            m.hold_rms_m = Some((self.hold_ise / m.hold_time_s).sqrt());
        }
        m.steady_offset_m =
            (self.offset_time > 0.0 && !terminated && m.end_s >= self.planned_end_s - 1e-9)
                .then(|| self.offset_sum / self.offset_time);
        m.disturbance = self
            .bursts
            .iter()
            .filter(|w| w.onset_s <= m.end_s)
            .map(|w| BurstResponse {
                onset_s: w.onset_s,
                peak_error_m: w.peak,
                recovery_time_s: match w.last_outside {
                    None => Some(0.0),
                    Some(t) if t < w.last_t => Some(t - w.onset_s),
                    Some(_) => None,
                },
            })
            .collect();
        m.energy_j = m.pump_energy_j + m.mass_energy_j;
        m.energy_per_100m_j = energy_per_100m(m.energy_j, m.depth_change_m);
        m
    }
}

/// Energy per 100 m of depth change, J (None below 1 m of change).
fn energy_per_100m(energy_j: f64, depth_change_m: f64) -> Option<f64> {
    (depth_change_m >= 1.0).then(|| energy_j * 100.0 / depth_change_m)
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
            .unwrap_or_else(|| SegmentAcc::new(0.0, 0.0, 0.0, 0.0, &[]).finish(terminated));
        if let Some(last) = segments.last() {
            total.end_s = last.end_s;
            total.target_depth_m = last.target_depth_m;
            total.rise_time_s = last.rise_time_s;
            total.settling_time_s = last.settling_time_s;
            total.settling_time_tight_s = last.settling_time_tight_s;
            total.steady_state_error_m = last.steady_state_error_m;
            total.arrival_time_s = last.arrival_time_s;
            total.steady_offset_m = last.steady_offset_m;
        }
        let mut hold_ise = 0.0;
        let mut time = 0.0;
        let (mut f1, mut f2) = (0.0, 0.0);
        for (i, s) in segments.iter().enumerate() {
            let len = s.end_s - s.start_s;
            time += len;
            f1 += s.u1_at_limit_fraction * len;
            f2 += s.u2_at_limit_fraction * len;
            hold_ise += s.hold_rms_m.map_or(0.0, |r| r * r * s.hold_time_s);
            if i == 0 {
                continue;
            }
            total.hold_time_s += s.hold_time_s;
            total.hold_iae += s.hold_iae;
            total.hold_max_error_m = match (total.hold_max_error_m, s.hold_max_error_m) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
            total.overshoot_m = total.overshoot_m.max(s.overshoot_m);
            total.disturbance.extend(s.disturbance.iter().cloned());
            total.pump_energy_j += s.pump_energy_j;
            total.mass_energy_j += s.mass_energy_j;
            total.depth_change_m += s.depth_change_m;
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
        total.hold_rms_m = (total.hold_time_s > 0.0).then(|| (hold_ise / total.hold_time_s).sqrt());
        total.energy_j = total.pump_energy_j + total.mass_energy_j;
        total.energy_per_100m_j = energy_per_100m(total.energy_j, total.depth_change_m);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Feed a segment from 0 to 100 m (planned end 100 s) with depth z(t) at dt = 0.1 s.
    fn feed(z: impl Fn(f64) -> f64, onsets: &[f64], end_s: f64) -> SegmentMetrics {
        let mut acc = SegmentAcc::new(0.0, 100.0, 0.0, 100.0, onsets);
        let dt = 0.1;
        let n = (end_s / dt).round() as usize;
        for k in 1..=n {
            let t = k as f64 * dt;
            acc.update(t, dt, z(t), 0.0, 0.0, false, false, (1.0, 0.5));
        }
        acc.finish(false)
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    /// Ramp at 2 m/s to 100.8 m at t = 50.4 s, back to 100.3 m by 60 s, then held there.
    #[test]
    fn arrival_hold_overshoot_offset() {
        let z = |t: f64| {
            if t <= 50.4 {
                2.0 * t
            } else if t <= 60.0 {
                100.8 - 0.5 * (t - 50.4) / 9.6
            } else {
                100.3
            }
        };
        let m = feed(z, &[], 100.0);
        // first |e| <= 0.5 at z >= 99.5: t = 49.8 s
        assert!(
            close(m.arrival_time_s.unwrap(), 49.8, 1e-9),
            "{:?}",
            m.arrival_time_s
        );
        // the excursion past the target peaks at 0.8 m; it never recrosses, it leaves the band
        // (0.8 > 0.5) and comes back inside it: the window closes there
        assert!(close(m.overshoot_m, 0.8, 1e-9), "{}", m.overshoot_m);
        assert!(close(m.max_overshoot_m, 0.8, 1e-9));
        // offset: mean e over the last 10 % of the hold (49.8 .. 100 s): e = −0.3
        assert!(
            close(m.steady_offset_m.unwrap(), -0.3, 1e-9),
            "{:?}",
            m.steady_offset_m
        );
        assert!(
            close(m.hold_time_s, 100.0 - 49.7, 1e-6),
            "{}",
            m.hold_time_s
        );
        assert!(close(m.hold_max_error_m.unwrap(), 0.8, 1e-9));
        assert!(m.hold_iae < m.iae && m.hold_iae > 0.3 * 40.0);
        let rms = m.hold_rms_m.unwrap();
        assert!(rms > 0.3 && rms < 0.8, "{rms}");
        // energy: 1 J + 0.5 J per substep, 1000 substeps, over a 100 m change
        assert!(close(m.energy_j, 1500.0, 1e-6));
        assert!(close(m.energy_per_100m_j.unwrap(), 1500.0, 1e-6));
    }

    /// An excursion that recrosses the target ends the first overshoot; a later, larger one
    /// (past a disturbance onset) does not count as overshoot.
    #[test]
    fn overshoot_ends_at_recrossing_and_at_a_disturbance() {
        let z = |t: f64| {
            if t <= 50.0 {
                2.0 * t
            } else if t <= 52.0 {
                100.0 + 0.2 * (t - 50.0) // to 100.4
            } else if t <= 56.0 {
                100.4 - 0.2 * (t - 52.0) // back to 99.6: recrosses at 54 s
            } else if t < 70.0 {
                99.6
            } else if t < 75.0 {
                101.5 // a 1.5 m excursion from 70 to 75 s
            } else {
                100.0
            }
        };
        let m = feed(z, &[70.0], 100.0);
        assert!(close(m.overshoot_m, 0.4, 1e-9), "{}", m.overshoot_m);
        assert!(close(m.max_overshoot_m, 1.5, 1e-9));
        // the burst at 70 s: peak 1.5 m, outside the band until 74.9 s
        assert_eq!(m.disturbance.len(), 1);
        let b = &m.disturbance[0];
        assert!(close(b.peak_error_m, 1.5, 1e-9));
        assert!(
            close(b.recovery_time_s.unwrap(), 4.9, 1e-6),
            "{:?}",
            b.recovery_time_s
        );
        // without the onset the window stays open until the error is back in the band after
        // leaving it: here the first recrossing closes it anyway
        let m = feed(z, &[], 100.0);
        assert!(close(m.overshoot_m, 0.4, 1e-9));
        assert!(m.disturbance.is_empty());
    }

    #[test]
    fn never_arriving_and_unrecovered() {
        // stops 2 m short: no arrival, no hold, no offset, no overshoot
        let m = feed(|t| (2.0 * t).min(98.0), &[80.0], 100.0);
        assert_eq!(m.arrival_time_s, None);
        assert_eq!(m.hold_time_s, 0.0);
        assert_eq!(
            (m.hold_rms_m, m.hold_max_error_m, m.steady_offset_m),
            (None, None, None)
        );
        assert_eq!(m.overshoot_m, 0.0);
        // outside the band at the window's end: not recovered
        assert_eq!(m.disturbance[0].recovery_time_s, None);
        assert!(close(m.disturbance[0].peak_error_m, 2.0, 1e-9));
        // a burst the glider never notices: recovered at once
        let m = feed(|t| (2.0 * t).min(100.0), &[80.0, 90.0], 100.0);
        assert_eq!(m.disturbance.len(), 2);
        assert!(m.disturbance.iter().all(|b| b.recovery_time_s == Some(0.0)));
        assert!(m.disturbance.iter().all(|b| b.peak_error_m == 0.0));
        // an episode cut before the segment's planned end has no offset
        let m = feed(|t| (2.0 * t).min(100.0), &[], 60.0);
        assert_eq!(m.steady_offset_m, None);
    }
}

#[cfg(test)]
mod total_metrics_tests {
    use super::*;

    /// TOTAL_METRICS is exactly the scalar fields of SegmentMetrics but the segment's position.
    #[test]
    fn total_metrics_lists_every_scalar_field() {
        let mut acc = SegmentAcc::new(0.0, 10.0, 0.0, 5.0, &[]);
        acc.update(0.1, 0.1, 1.0, 0.0, 0.0, false, false, (1.0, 0.5));
        let v = serde_json::to_value(acc.finish(false)).unwrap();
        let obj = v.as_object().unwrap();
        let position = ["start_s", "end_s", "start_depth_m", "target_depth_m"];
        let mut scalar: Vec<&str> = obj
            .iter()
            .filter(|(k, x)| (x.is_number() || x.is_null()) && !position.contains(&k.as_str()))
            .map(|(k, _)| k.as_str())
            .collect();
        let mut listed = TOTAL_METRICS.to_vec();
        scalar.sort_unstable();
        listed.sort_unstable();
        assert_eq!(scalar, listed);
    }
}
