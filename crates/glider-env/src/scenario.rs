//! Scenarios: what the world does in an episode (reference schedule, actuator limits,
//! disturbances, uncertainty, noise, duration), JSON-serialisable, named or user-given, fixed
//! or drawn at reset from documented ranges.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::{check_non_negative, check_positive, check_range, GliderError, Result};

/// One segment of the reference: from `t_s` on, hold `depth_m` at pitch `pitch_rad`.
/// `pitch_rad: null` means "auto": −glide_pitch_rad when the new target is deeper than the
/// previous one (or the initial depth), +glide_pitch_rad when shallower.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setpoint {
    pub t_s: f64,
    pub depth_m: f64,
    #[serde(default)]
    pub pitch_rad: Option<f64>,
}

/// Random targets drawn at reset: `count` segments of equal length over the episode, each
/// target uniform in `depth_m`, successive targets at least `min_change_m` apart.
///
/// `pitch_lead_s` (optional, `[min, max]` s): before each change of target the pitch reference
/// turns to the coming glide's `lead` seconds early, `lead` uniform in the range (at most half
/// a segment), while the depth target still holds, as the sawtooth (Figs. 17-19) and a real
/// glider do at the bottom and top of a yo. Absent (the default), no lead is drawn and the
/// realised worlds are those of a scenario without the field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomTargets {
    pub count: [u32; 2],
    pub depth_m: [f64; 2],
    pub min_change_m: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pitch_lead_s: Option<[f64; 2]>,
}

impl Default for RandomTargets {
    fn default() -> Self {
        RandomTargets {
            count: [1, 1],
            depth_m: [30.0, 150.0],
            min_change_m: 10.0,
            pitch_lead_s: None,
        }
    }
}

/// A sinusoidal burst d(t) = A·sin(ω(t − t0) + φ) on [t0, t0 + T], added to m_b (eq. 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Burst {
    pub amplitude_kg: f64,
    pub omega_rad_s: f64,
    #[serde(default)]
    pub phase_rad: f64,
    pub onset_s: f64,
    pub duration_s: f64,
}

impl Burst {
    #[inline(always)]
    pub fn value(&self, t: f64) -> f64 {
        if t >= self.onset_s && t <= self.onset_s + self.duration_s {
            self.amplitude_kg * (self.omega_rad_s * (t - self.onset_s) + self.phase_rad).sin()
        } else {
            0.0
        }
    }
}

/// Ranges for bursts drawn at reset (each uniform; `count` inclusive).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomBursts {
    pub count: [u32; 2],
    pub amplitude_kg: [f64; 2],
    pub omega_rad_s: [f64; 2],
    pub phase_rad: [f64; 2],
    pub onset_s: [f64; 2],
    pub duration_s: [f64; 2],
}

impl Default for RandomBursts {
    fn default() -> Self {
        RandomBursts {
            count: [0, 3],
            amplitude_kg: [0.05, 0.2],
            omega_rad_s: [0.05, 0.3],
            phase_rad: [0.0, std::f64::consts::TAU],
            onset_s: [100.0, 550.0],
            duration_s: [10.0, 60.0],
        }
    }
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Disturbance {
    /// Fixed bursts.
    pub bursts: Vec<Burst>,
    /// Extra bursts drawn at reset (appended to `bursts`).
    pub random: Option<RandomBursts>,
}

/// First-order lags (time constant, s) and rate limits (unit/s) of the actuators; `null` = off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Actuators {
    pub u1_lag_s: Option<f64>,
    pub u2_lag_s: Option<f64>,
    pub u1_rate_kg_s: Option<f64>,
    pub u2_rate_m_s: Option<f64>,
}

impl Default for Actuators {
    /// The paper smooths U2 by "a first-order inertia element" (2 s: docs/model.md); the pump acts
    /// directly.
    fn default() -> Self {
        Actuators {
            u1_lag_s: None,
            u2_lag_s: Some(2.0),
            u1_rate_kg_s: None,
            u2_rate_m_s: None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Uncertainty {
    /// Each hydrodynamic coefficient is scaled by a factor uniform in [1 − δ, 1 + δ] at reset.
    pub hydro_delta: f64,
}

/// A scenario. Every field has a default, so a dict may give only what it changes; `"base"`
/// (in the input only) starts from a named scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    pub name: String,
    /// Episode length, s (truncation).
    pub duration_s: f64,
    pub initial_depth_m: f64,
    pub initial_pitch_rad: f64,
    /// Fixed reference schedule (sorted by `t_s`, first at 0). Ignored if `random_targets`.
    pub schedule: Vec<Setpoint>,
    pub random_targets: Option<RandomTargets>,
    /// |θ_ref| for `pitch_rad: null` segments.
    pub glide_pitch_rad: f64,
    pub u1_limits_kg: [f64; 2],
    pub u2_limits_m: [f64; 2],
    pub actuators: Actuators,
    pub disturbance: Disturbance,
    pub uncertainty: Uncertainty,
    /// Standard deviation of Gaussian noise on the depth measurement, m.
    pub depth_noise_std_m: f64,
    /// Terminate beyond this depth, m.
    pub max_depth_m: f64,
    /// Terminate when the speed √(u² + w²) — which bounds |u|, |w| and |ż| — exceeds this,
    /// m/s (eq. 5's validity envelope; a glider's speeds are below 1 m/s).
    pub max_speed_m_s: f64,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            name: "custom".into(),
            duration_s: 600.0,
            initial_depth_m: 0.0,
            initial_pitch_rad: 0.0,
            schedule: vec![Setpoint {
                t_s: 0.0,
                depth_m: 100.0,
                pitch_rad: Some(-1.0),
            }],
            random_targets: None,
            glide_pitch_rad: 1.0,
            u1_limits_kg: [-0.5, 0.5],
            u2_limits_m: [-0.05, 0.05],
            actuators: Actuators::default(),
            disturbance: Disturbance::default(),
            uncertainty: Uncertainty::default(),
            depth_noise_std_m: 0.0,
            max_depth_m: 300.0,
            max_speed_m_s: 3.0,
        }
    }
}

/// Names of the built-in scenarios; `random` is the default of `GliderDepth-v0`.
pub const SCENARIOS: &[&str] = &[
    "random",
    "paper-case1",
    "paper-case2",
    "paper-case3",
    "sawtooth",
];

pub const DEFAULT_SCENARIO: &str = "random";

fn dive_100m(name: &str) -> Scenario {
    Scenario {
        name: name.into(),
        ..Scenario::default()
    }
}

impl Scenario {
    /// A built-in scenario by name.
    pub fn named(name: &str) -> Result<Self> {
        Ok(match name {
            // Section 4, case 1: 100 m at θ = −1 rad "without strict input constraints". The
            // paper prints no limits for it; we widen U1 tenfold and U2 twofold.
            "paper-case1" => Scenario {
                u1_limits_kg: [-5.0, 5.0],
                u2_limits_m: [-0.1, 0.1],
                ..dive_100m(name)
            },
            // Case 2: strict limits U1 ±0.5 kg, U2 ±0.05 m.
            "paper-case2" => dive_100m(name),
            // Case 3: case 2 plus d(t) = 0.2·sin(0.1(t − 400)) for 30 s from t = 400 s.
            "paper-case3" => Scenario {
                disturbance: Disturbance {
                    bursts: vec![Burst {
                        amplitude_kg: 0.2,
                        omega_rad_s: 0.1,
                        phase_rad: 0.0,
                        onset_s: 400.0,
                        duration_s: 30.0,
                    }],
                    random: None,
                },
                ..dive_100m(name)
            },
            // Figs. 17–19: dive to 100 m, climb to 20 m, twice. As the paper's Section 1
            // describes the conversion, the pitch reference flips 60 s before the depth target
            // changes, while the glider is stopped: pumping to negative buoyancy while still
            // nose-down would fly it backward, outside eq. (5)'s validity.
            "sawtooth" => {
                let sp = |t_s: f64, depth_m: f64, pitch: f64| Setpoint {
                    t_s,
                    depth_m,
                    pitch_rad: Some(pitch),
                };
                Scenario {
                    duration_s: 2400.0,
                    schedule: vec![
                        sp(0.0, 100.0, -1.0),
                        sp(540.0, 100.0, 1.0),
                        sp(600.0, 20.0, 1.0),
                        sp(1140.0, 20.0, -1.0),
                        sp(1200.0, 100.0, -1.0),
                        sp(1740.0, 100.0, 1.0),
                        sp(1800.0, 20.0, 1.0),
                    ],
                    ..dive_100m(name)
                }
            }
            // Random target depth in [30, 150] m, 0–3 random bursts, strict limits.
            "random" => Scenario {
                schedule: Vec::new(),
                random_targets: Some(RandomTargets::default()),
                disturbance: Disturbance {
                    bursts: Vec::new(),
                    random: Some(RandomBursts::default()),
                },
                ..dive_100m(name)
            },
            _ => return Err(GliderError::unknown("scenario", name, SCENARIOS)),
        })
    }

    /// Build from JSON: `null` (default), a name, a path to a JSON file, or an object (with an
    /// optional `"base"` naming the scenario it modifies).
    pub fn from_spec(spec: &Value) -> Result<Self> {
        let s = match spec {
            Value::Null => Self::named(DEFAULT_SCENARIO)?,
            Value::String(s) if SCENARIOS.contains(&s.as_str()) => Self::named(s)?,
            Value::String(s) if s.ends_with(".json") || s.contains('/') => {
                let text = std::fs::read_to_string(s).map_err(|e| GliderError::Io {
                    path: s.clone(),
                    message: e.to_string(),
                })?;
                let v: Value = serde_json::from_str(&text).map_err(|e| GliderError::Json {
                    what: format!("scenario file {s}"),
                    message: e.to_string(),
                })?;
                if !v.is_object() {
                    return Err(GliderError::Json {
                        what: format!("scenario file {s}"),
                        message: "the top level must be an object".into(),
                    });
                }
                Self::from_spec(&v)?
            }
            Value::String(s) => {
                return Err(GliderError::UnknownName {
                    kind: "scenario".into(),
                    name: s.clone(),
                    valid: format!("{}, or a path to a .json file", SCENARIOS.join(", ")),
                })
            }
            Value::Object(map) => {
                let mut map = map.clone();
                let base = match map.remove("base") {
                    None | Some(Value::Null) => Scenario::default(),
                    Some(Value::String(b)) => Self::named(&b)?,
                    Some(other) => {
                        return Err(GliderError::invalid(
                            "scenario.base",
                            other,
                            &format!("a scenario name: {}", SCENARIOS.join(", ")),
                        ))
                    }
                };
                let mut merged = match serde_json::to_value(&base) {
                    Ok(Value::Object(m)) => m,
                    _ => unreachable!("Scenario serialises to an object"),
                };
                if !map.contains_key("name") && !map.is_empty() {
                    merged.insert("name".into(), Value::from("custom"));
                }
                for (k, v) in map {
                    merged.insert(k, v);
                }
                serde_json::from_value(Value::Object(merged)).map_err(|e| GliderError::Json {
                    what: "scenario".into(),
                    message: e.to_string(),
                })?
            }
            other => {
                return Err(GliderError::invalid(
                    "scenario",
                    other,
                    &format!(
                        "a scenario name ({}), a dict, or a path to a .json file",
                        SCENARIOS.join(", ")
                    ),
                ))
            }
        };
        s.validate()?;
        Ok(s)
    }

    pub fn validate(&self) -> Result<()> {
        check_positive("scenario.duration_s", self.duration_s)?;
        check_non_negative("scenario.initial_depth_m", self.initial_depth_m)?;
        check_positive("scenario.max_depth_m", self.max_depth_m)?;
        check_positive("scenario.max_speed_m_s", self.max_speed_m_s)?;
        check_positive("scenario.glide_pitch_rad", self.glide_pitch_rad)?;
        if self.glide_pitch_rad >= std::f64::consts::FRAC_PI_2 {
            return Err(GliderError::invalid(
                "scenario.glide_pitch_rad",
                self.glide_pitch_rad,
                "must be < π/2",
            ));
        }
        if self.initial_pitch_rad.is_nan()
            || self.initial_pitch_rad.abs() >= std::f64::consts::FRAC_PI_2
        {
            return Err(GliderError::invalid(
                "scenario.initial_pitch_rad",
                self.initial_pitch_rad,
                "must be finite with |θ0| < π/2",
            ));
        }
        if self.initial_depth_m >= self.max_depth_m {
            return Err(GliderError::invalid(
                "scenario.initial_depth_m",
                self.initial_depth_m,
                "must be < max_depth_m",
            ));
        }
        check_range("scenario.u1_limits_kg", self.u1_limits_kg, false)?;
        check_range("scenario.u2_limits_m", self.u2_limits_m, false)?;
        check_non_negative("scenario.depth_noise_std_m", self.depth_noise_std_m)?;
        let d = self.uncertainty.hydro_delta;
        if !(d.is_finite() && (0.0..1.0).contains(&d)) {
            return Err(GliderError::invalid(
                "scenario.uncertainty.hydro_delta",
                d,
                "must be in [0, 1)",
            ));
        }
        let a = &self.actuators;
        for (field, v) in [
            ("scenario.actuators.u1_lag_s", a.u1_lag_s),
            ("scenario.actuators.u2_lag_s", a.u2_lag_s),
            ("scenario.actuators.u1_rate_kg_s", a.u1_rate_kg_s),
            ("scenario.actuators.u2_rate_m_s", a.u2_rate_m_s),
        ] {
            if let Some(v) = v {
                check_positive(field, v)?;
            }
        }
        match &self.random_targets {
            Some(r) => {
                if r.count[0] < 1 || r.count[0] > r.count[1] {
                    return Err(GliderError::invalid(
                        "scenario.random_targets.count",
                        format!("[{}, {}]", r.count[0], r.count[1]),
                        "need 1 <= min <= max",
                    ));
                }
                check_range("scenario.random_targets.depth_m", r.depth_m, true)?;
                check_non_negative("scenario.random_targets.min_change_m", r.min_change_m)?;
                if r.depth_m[0] < 0.0 || r.depth_m[1] >= self.max_depth_m {
                    return Err(GliderError::invalid(
                        "scenario.random_targets.depth_m",
                        format!("[{}, {}]", r.depth_m[0], r.depth_m[1]),
                        "must lie in [0, max_depth_m)",
                    ));
                }
                if let Some(lead) = r.pitch_lead_s {
                    check_range("scenario.random_targets.pitch_lead_s", lead, true)?;
                    if lead[0] < 0.0 {
                        return Err(GliderError::invalid(
                            "scenario.random_targets.pitch_lead_s",
                            format!("[{}, {}]", lead[0], lead[1]),
                            "must be >= 0 s",
                        ));
                    }
                }
                if r.count[1] > 1 && r.min_change_m > r.depth_m[1] - r.depth_m[0] {
                    return Err(GliderError::invalid(
                        "scenario.random_targets.min_change_m",
                        r.min_change_m,
                        "must not exceed the width of depth_m",
                    ));
                }
            }
            None => self.validate_schedule()?,
        }
        for (i, b) in self.disturbance.bursts.iter().enumerate() {
            let f = |n: &str| format!("scenario.disturbance.bursts[{i}].{n}");
            crate::error::check_finite(&f("amplitude_kg"), b.amplitude_kg)?;
            crate::error::check_finite(&f("omega_rad_s"), b.omega_rad_s)?;
            crate::error::check_finite(&f("phase_rad"), b.phase_rad)?;
            crate::error::check_finite(&f("onset_s"), b.onset_s)?;
            check_non_negative(&f("duration_s"), b.duration_s)?;
        }
        if let Some(r) = &self.disturbance.random {
            if r.count[0] > r.count[1] {
                return Err(GliderError::invalid(
                    "scenario.disturbance.random.count",
                    format!("[{}, {}]", r.count[0], r.count[1]),
                    "need min <= max",
                ));
            }
            check_range(
                "scenario.disturbance.random.amplitude_kg",
                r.amplitude_kg,
                true,
            )?;
            check_range(
                "scenario.disturbance.random.omega_rad_s",
                r.omega_rad_s,
                true,
            )?;
            check_range("scenario.disturbance.random.phase_rad", r.phase_rad, true)?;
            check_range("scenario.disturbance.random.onset_s", r.onset_s, true)?;
            check_range("scenario.disturbance.random.duration_s", r.duration_s, true)?;
            if r.duration_s[0] < 0.0 {
                return Err(GliderError::invalid(
                    "scenario.disturbance.random.duration_s",
                    format!("[{}, {}]", r.duration_s[0], r.duration_s[1]),
                    "durations must be >= 0",
                ));
            }
        }
        Ok(())
    }

    fn validate_schedule(&self) -> Result<()> {
        if self.schedule.is_empty() {
            return Err(GliderError::invalid(
                "scenario.schedule",
                "[]",
                "needs at least one setpoint (or random_targets)",
            ));
        }
        let mut prev_t = f64::NEG_INFINITY;
        for (i, s) in self.schedule.iter().enumerate() {
            let f = |n: &str| format!("scenario.schedule[{i}].{n}");
            check_non_negative(&f("t_s"), s.t_s)?;
            if i == 0 && s.t_s != 0.0 {
                return Err(GliderError::invalid(
                    &f("t_s"),
                    s.t_s,
                    "the first setpoint must be at t_s = 0",
                ));
            }
            if s.t_s <= prev_t {
                return Err(GliderError::invalid(
                    &f("t_s"),
                    s.t_s,
                    "setpoint times must increase",
                ));
            }
            prev_t = s.t_s;
            check_non_negative(&f("depth_m"), s.depth_m)?;
            if s.depth_m >= self.max_depth_m {
                return Err(GliderError::invalid(
                    &f("depth_m"),
                    s.depth_m,
                    "must be < max_depth_m",
                ));
            }
            if let Some(p) = s.pitch_rad {
                if p.is_nan() || p.abs() >= std::f64::consts::FRAC_PI_2 {
                    return Err(GliderError::invalid(
                        &f("pitch_rad"),
                        p,
                        "must be finite with |θ| < π/2, or null for auto",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Draw the random parts with `rng` (the scenario stream of the reset seed) and return the
    /// fixed scenario they make: schedule with explicit pitch, bursts listed, no random specs.
    pub fn realise(&self, rng: &mut ChaCha8Rng) -> Scenario {
        let mut out = self.clone();
        if let Some(r) = &self.random_targets {
            let n = rng.random_range(r.count[0]..=r.count[1]);
            let seg = self.duration_s / n as f64;
            let mut prev = self.initial_depth_m;
            out.schedule = (0..n)
                .map(|k| {
                    let mut d = uniform(rng, r.depth_m);
                    // redraw (bounded) until it differs enough from the previous target
                    for _ in 0..64 {
                        if k == 0 || (d - prev).abs() >= r.min_change_m {
                            break;
                        }
                        d = uniform(rng, r.depth_m);
                    }
                    prev = d;
                    Setpoint {
                        t_s: k as f64 * seg,
                        depth_m: d,
                        pitch_rad: None,
                    }
                })
                .collect::<Vec<_>>();
            if let Some(lead) = r.pitch_lead_s {
                let mut with_lead = Vec::with_capacity(2 * out.schedule.len());
                let mut prev = self.initial_depth_m;
                for (k, s) in out.schedule.iter().enumerate() {
                    if k > 0 {
                        let l = uniform(rng, lead).min(0.5 * seg);
                        let sign = if s.depth_m >= prev { -1.0 } else { 1.0 };
                        with_lead.push(Setpoint {
                            t_s: s.t_s - l,
                            depth_m: prev,
                            pitch_rad: Some(sign * self.glide_pitch_rad),
                        });
                    }
                    prev = s.depth_m;
                    with_lead.push(s.clone());
                }
                out.schedule = with_lead;
            }
            out.random_targets = None;
        }
        // resolve "auto" pitch from the world alone (previous target), never from the state
        let mut prev = self.initial_depth_m;
        for s in &mut out.schedule {
            if s.pitch_rad.is_none() {
                let sign = if s.depth_m >= prev { -1.0 } else { 1.0 };
                s.pitch_rad = Some(sign * self.glide_pitch_rad);
            }
            prev = s.depth_m;
        }
        if let Some(r) = &self.disturbance.random {
            let n = rng.random_range(r.count[0]..=r.count[1]);
            for _ in 0..n {
                out.disturbance.bursts.push(Burst {
                    amplitude_kg: uniform(rng, r.amplitude_kg),
                    omega_rad_s: uniform(rng, r.omega_rad_s),
                    phase_rad: uniform(rng, r.phase_rad),
                    onset_s: uniform(rng, r.onset_s),
                    duration_s: uniform(rng, r.duration_s),
                });
            }
            out.disturbance.random = None;
        }
        out
    }

    /// Whether any burst overlaps [t0, t1].
    #[inline(always)]
    pub fn disturbance_active_in(&self, t0: f64, t1: f64) -> bool {
        self.disturbance
            .bursts
            .iter()
            .any(|b| t1 >= b.onset_s && t0 <= b.onset_s + b.duration_s)
    }

    /// d(t) of all bursts.
    #[inline(always)]
    pub fn disturbance_at(&self, t: f64) -> f64 {
        // start from +0.0 (an empty f64 sum is −0.0)
        self.disturbance
            .bursts
            .iter()
            .fold(0.0, |acc, b| acc + b.value(t))
    }
}

fn uniform(rng: &mut ChaCha8Rng, r: [f64; 2]) -> f64 {
    if r[0] == r[1] {
        r[0]
    } else {
        r[0] + (r[1] - r[0]) * rng.random::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use serde_json::json;

    #[test]
    fn case3_disturbance_values() {
        let s = Scenario::named("paper-case3").unwrap();
        assert_eq!(s.disturbance_at(399.0), 0.0);
        assert_eq!(s.disturbance_at(400.0), 0.0);
        let at = |t: f64| 0.2 * (0.1 * (t - 400.0)).sin();
        for t in [401.0, 405.0, 410.0, 415.7, 429.99, 430.0] {
            assert!((s.disturbance_at(t) - at(t)).abs() < 1e-15, "t = {t}");
        }
        assert!((s.disturbance_at(415.707963267949) - 0.2).abs() < 1e-12); // peak at π/2/0.1
        assert_eq!(s.disturbance_at(430.01), 0.0);
        assert_eq!(s.disturbance_at(500.0), 0.0);
    }

    #[test]
    fn named_and_specs() {
        for n in SCENARIOS {
            let s = Scenario::from_spec(&json!(n)).unwrap();
            assert_eq!(&s.name, n);
        }
        let s = Scenario::from_spec(&json!({"base": "paper-case2", "duration_s": 100.0})).unwrap();
        assert_eq!(s.duration_s, 100.0);
        assert_eq!(s.u1_limits_kg, [-0.5, 0.5]);
        let e = Scenario::from_spec(&json!("case9"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("case9") && e.contains("paper-case2"), "{e}");
        let e = Scenario::from_spec(&json!({"durationx": 1}))
            .unwrap_err()
            .to_string();
        assert!(e.contains("durationx") && e.contains("duration_s"), "{e}");
        for (bad, field) in [
            (json!({"duration_s": -1.0}), "duration_s"),
            (json!({"u1_limits_kg": [0.5, -0.5]}), "u1_limits_kg"),
            (json!({"depth_noise_std_m": -0.1}), "depth_noise_std_m"),
            (json!({"actuators": {"u2_lag_s": 0.0}}), "u2_lag_s"),
            (json!({"schedule": []}), "schedule"),
            (json!({"schedule": [{"t_s": 5.0, "depth_m": 10.0}]}), "t_s"),
            (json!({"uncertainty": {"hydro_delta": 1.5}}), "hydro_delta"),
            (
                json!({"base": "random", "random_targets": {"depth_m": [50.0, 10.0]}}),
                "depth_m",
            ),
        ] {
            let e = Scenario::from_spec(&bad).unwrap_err().to_string();
            assert!(e.contains(field), "{bad}: {e}");
        }
        let e = Scenario::from_spec(&json!("/nonexistent/x.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/x.json"), "{e}");
    }

    #[test]
    fn pitch_lead_turns_the_pitch_before_each_change_only_when_asked() {
        let plain = Scenario::from_spec(&json!({"base": "random", "duration_s": 1200.0,
            "random_targets": {"count": [3, 3], "depth_m": [20.0, 150.0]}}))
        .unwrap();
        let led = Scenario::from_spec(&json!({"base": "random", "duration_s": 1200.0,
            "random_targets": {"count": [3, 3], "depth_m": [20.0, 150.0],
                               "pitch_lead_s": [30.0, 90.0]}}))
        .unwrap();
        let p = plain.realise(&mut ChaCha8Rng::seed_from_u64(5));
        let l = led.realise(&mut ChaCha8Rng::seed_from_u64(5));
        assert_eq!(p.schedule.len(), 3);
        assert_eq!(l.schedule.len(), 5);
        for k in 1..3 {
            let (before, change) = (&l.schedule[2 * k - 1], &l.schedule[2 * k]);
            assert_eq!(change, &p.schedule[k]);
            let lead = change.t_s - before.t_s;
            assert!((30.0..=90.0).contains(&lead), "lead {lead}");
            assert_eq!(before.depth_m, p.schedule[k - 1].depth_m);
            assert_eq!(before.pitch_rad, change.pitch_rad);
        }
        // without the field no lead is drawn: the worlds (and what follows in the stream) are
        // those of 0.2.0's scenario
        assert!(!serde_json::to_string(&plain)
            .unwrap()
            .contains("pitch_lead_s"));
        let e = Scenario::from_spec(&json!({"base": "random",
            "random_targets": {"pitch_lead_s": [-1.0, 5.0]}}))
        .unwrap_err()
        .to_string();
        assert!(e.contains("pitch_lead_s"), "{e}");
    }

    #[test]
    fn seeded_draws_reproducible() {
        let s = Scenario::named("random").unwrap();
        let draw = |seed: u64| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            s.realise(&mut rng)
        };
        assert_eq!(draw(7), draw(7));
        assert_ne!(draw(7), draw(8));
        let r = draw(7);
        assert!(r.random_targets.is_none() && r.disturbance.random.is_none());
        assert!(r.schedule.iter().all(|p| p.pitch_rad.is_some()));
        let d = r.schedule[0].depth_m;
        assert!((30.0..=150.0).contains(&d));
        // a realised scenario round-trips through JSON and is fixed
        let v = serde_json::to_value(&r).unwrap();
        let back = Scenario::from_spec(&v).unwrap();
        assert_eq!(back, r);
    }
}
