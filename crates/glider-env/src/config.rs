//! Environment options: everything `gymnasium.make("GliderDepth-v0", ...)` accepts, defined
//! once here and read by Python.

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::cost::CostWeights;
use crate::error::{check_finite, check_non_negative, check_positive, GliderError, Result};
use crate::model::ModelConfig;
use crate::params::GliderParams;
use crate::scenario::Scenario;

/// How the action drives the actuators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActionMode {
    /// `Box(-1, 1, (1,))` scaled to the U1 limits; the pitch autopilot drives U2.
    Buoyancy,
    /// `Box(-1, 1, (2,))` scaled to [U1, U2] limits; no autopilot.
    Direct,
}

pub const ACTION_MODES: &[&str] = &["buoyancy", "direct"];

impl ActionMode {
    pub fn dim(self) -> usize {
        match self {
            ActionMode::Buoyancy => 1,
            ActionMode::Direct => 2,
        }
    }

    /// The option's value, as written (`"buoyancy"`, `"direct"`).
    pub fn as_str(self) -> &'static str {
        match self {
            ActionMode::Buoyancy => "buoyancy",
            ActionMode::Direct => "direct",
        }
    }
}

/// The reward of 0.1.0 (`reward={"kind": "tracking-v0", ...}`), per step:
/// `r = −[ depth_weight·(|e|/depth_scale_m)·control_dt
///        + pump_weight·Σ|ΔU1|/(U1 range) + mass_weight·Σ|ΔU2|/(U2 range) ]`
/// and, on termination, `− termination_penalty − depth_weight·(|e|/depth_scale_m)·t_left`
/// (the cost of holding the final error for the rest of the episode; with the constant part
/// at 100 PPO learned to end episodes on purpose near the target, hence 1000).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingV0Reward {
    pub depth_weight: f64,
    pub depth_scale_m: f64,
    pub pump_weight: f64,
    pub mass_weight: f64,
    pub termination_penalty: f64,
}

impl Default for TrackingV0Reward {
    fn default() -> Self {
        TrackingV0Reward {
            depth_weight: 1.0,
            depth_scale_m: 10.0,
            pump_weight: 0.5,
            mass_weight: 0.05,
            termination_penalty: 1000.0,
        }
    }
}

/// Field names of [`TrackingV0Reward`].
pub const TRACKING_V0_FIELDS: &[&str] = &[
    "depth_weight",
    "depth_scale_m",
    "pump_weight",
    "mass_weight",
    "termination_penalty",
];

/// The reward: `"cost"` (the default) is −(the step's increment of the episode cost J of
/// [`crate::cost`]), so an episode's return is −J; `"tracking-v0"` is 0.1.0's reward. Either
/// way the episode record carries J (with the default weights under `tracking-v0`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum RewardConfig {
    Cost(CostWeights),
    TrackingV0(TrackingV0Reward),
}

/// The reward kinds, the default first.
pub const REWARD_KINDS: &[&str] = &["cost", "tracking-v0"];

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig::Cost(CostWeights::default())
    }
}

impl RewardConfig {
    /// From the `reward` option: an object with `"kind"` (default `"cost"`) and that kind's
    /// fields. Without `"kind"`, an object of 0.1.0's fields keeps meaning the 0.1.0 reward.
    pub fn from_json(v: &Value) -> Result<Self> {
        let mut map = match v {
            Value::Null => return Ok(Self::default()),
            Value::Object(m) => m.clone(),
            other => {
                let expected = format!(
                    "must be an object: {{\"kind\": \"cost\"}} (the default) with {}, or \
                     {{\"kind\": \"tracking-v0\"}} with {}",
                    crate::cost::COST_WEIGHT_NAMES.join(", "),
                    TRACKING_V0_FIELDS.join(", ")
                );
                return Err(GliderError::invalid("reward", other, &expected));
            }
        };
        let kind = match map.remove("kind") {
            None | Some(Value::Null) => {
                if map.keys().any(|k| TRACKING_V0_FIELDS.contains(&k.as_str())) {
                    "tracking-v0".to_string()
                } else {
                    "cost".to_string()
                }
            }
            Some(Value::String(k)) => k,
            Some(other) => {
                return Err(GliderError::unknown(
                    "reward.kind",
                    &other.to_string(),
                    REWARD_KINDS,
                ))
            }
        };
        let rest = Value::Object(map);
        match kind.as_str() {
            "cost" => Ok(RewardConfig::Cost(parse("reward (kind \"cost\")", &rest)?)),
            "tracking-v0" => Ok(RewardConfig::TrackingV0(parse(
                "reward (kind \"tracking-v0\")",
                &rest,
            )?)),
            other => Err(GliderError::unknown("reward.kind", other, REWARD_KINDS)),
        }
    }

    /// The weights of the recorded J: the reward's own under `"cost"`, the defaults otherwise.
    pub fn cost_weights(&self) -> CostWeights {
        match self {
            RewardConfig::Cost(w) => *w,
            RewardConfig::TrackingV0(_) => CostWeights::default(),
        }
    }

    fn validate(&self) -> Result<()> {
        match self {
            RewardConfig::Cost(w) => {
                check_non_negative("reward.hold_kj_per_m_s", w.hold_kj_per_m_s)?;
                check_non_negative("reward.transit_kj_per_s", w.transit_kj_per_s)?;
                check_non_negative("reward.energy_per_kj", w.energy_per_kj)?;
                check_non_negative("reward.lost_mission_kj", w.lost_mission_kj)?;
            }
            RewardConfig::TrackingV0(r) => {
                check_non_negative("reward.depth_weight", r.depth_weight)?;
                check_positive("reward.depth_scale_m", r.depth_scale_m)?;
                check_non_negative("reward.pump_weight", r.pump_weight)?;
                check_non_negative("reward.mass_weight", r.mass_weight)?;
                check_non_negative("reward.termination_penalty", r.termination_penalty)?;
            }
        }
        Ok(())
    }
}

/// Where the pitch autopilot's feed-forward comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Feedforward {
    /// −R_p·tan θ_ref: the exact balance of a glider at rest (what holds once stopped).
    Static,
    /// The steady-glide trim at θ_ref with |m_b| = the U1 limit (24.4 mm at −1 rad).
    Glide,
    /// None: the PID alone.
    None,
}

/// The pitch autopilot: `U2_cmd = ff(θ_ref) + kp·(θ − θ_ref) + ki·∫(θ − θ_ref)dt + kd·q`,
/// run every physics substep, saturated at the U2 limits, through the U2 lag.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AutopilotConfig {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    pub feedforward: Feedforward,
}

impl Default for AutopilotConfig {
    /// docs/model.md's working PD (0.2 m/rad, 1.0 m·s/rad) with glide-trim feed-forward, plus a
    /// small integral that removes the residual offset once the glider has stopped.
    fn default() -> Self {
        AutopilotConfig {
            kp: 0.2,
            ki: 0.005,
            kd: 1.0,
            feedforward: Feedforward::Glide,
        }
    }
}

/// The whole configuration of one environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvConfig {
    pub scenario: Scenario,
    pub params: GliderParams,
    /// Extensions of eq. (5) at the edges of its validity (docs/model.md).
    pub model: ModelConfig,
    pub control_dt: f64,
    pub physics_dt: f64,
    pub action_mode: ActionMode,
    pub reward: RewardConfig,
    pub autopilot: AutopilotConfig,
    /// Append the hidden body velocities u, w to the observation.
    pub observe_velocities: bool,
}

/// Option names accepted by [`EnvConfig::from_json`].
pub const OPTIONS: &[&str] = &[
    "scenario",
    "params",
    "model",
    "control_dt",
    "physics_dt",
    "action_mode",
    "reward",
    "autopilot",
    "observe_velocities",
];

fn parse<T: serde::de::DeserializeOwned>(what: &str, v: &Value) -> Result<T> {
    serde_json::from_value(v.clone()).map_err(|e| GliderError::Json {
        what: what.into(),
        message: e.to_string(),
    })
}

fn number(field: &str, v: &Value) -> Result<f64> {
    v.as_f64()
        .ok_or_else(|| GliderError::invalid(field, v, "must be a finite number"))
}

impl EnvConfig {
    /// Build and validate from a JSON object of options (any subset of [`OPTIONS`]).
    pub fn from_json(v: &Value) -> Result<Self> {
        let empty = serde_json::Map::new();
        let map = match v {
            Value::Object(m) => m,
            Value::Null => &empty,
            other => return Err(GliderError::invalid("options", other, "must be an object")),
        };
        if let Some(k) = map.keys().find(|k| !OPTIONS.contains(&k.as_str())) {
            return Err(GliderError::unknown("option", k, OPTIONS));
        }
        let get = |k: &str| map.get(k).unwrap_or(&Value::Null);
        let scenario = Scenario::from_spec(get("scenario"))?;
        let params = GliderParams::from_spec(get("params"))?;
        let model = ModelConfig::from_spec(get("model"))?;
        let control_dt = match get("control_dt") {
            Value::Null => 1.0,
            v => number("control_dt", v)?,
        };
        let physics_dt = match get("physics_dt") {
            Value::Null => 0.01,
            v => number("physics_dt", v)?,
        };
        let action_mode = match get("action_mode") {
            Value::Null => ActionMode::Buoyancy,
            Value::String(s) => match s.as_str() {
                "buoyancy" => ActionMode::Buoyancy,
                "direct" => ActionMode::Direct,
                _ => return Err(GliderError::unknown("action_mode", s, ACTION_MODES)),
            },
            other => {
                return Err(GliderError::unknown(
                    "action_mode",
                    &other.to_string(),
                    ACTION_MODES,
                ))
            }
        };
        let reward = RewardConfig::from_json(get("reward"))?;
        let autopilot = match get("autopilot") {
            Value::Null => AutopilotConfig::default(),
            v => parse("autopilot", v)?,
        };
        let observe_velocities = match get("observe_velocities") {
            Value::Null => false,
            Value::Bool(b) => *b,
            other => {
                return Err(GliderError::invalid(
                    "observe_velocities",
                    other,
                    "must be true or false",
                ))
            }
        };
        let cfg = EnvConfig {
            scenario,
            params,
            model,
            control_dt,
            physics_dt,
            action_mode,
            reward,
            autopilot,
            observe_velocities,
        };
        cfg.validate()?;
        Ok(cfg)
    }

    pub fn validate(&self) -> Result<()> {
        self.scenario.validate()?;
        self.params.validate()?;
        self.model.validate()?;
        check_positive("physics_dt", self.physics_dt)?;
        check_positive("control_dt", self.control_dt)?;
        self.substeps()?;
        self.reward.validate()?;
        let a = &self.autopilot;
        check_finite("autopilot.kp", a.kp)?;
        check_finite("autopilot.ki", a.ki)?;
        check_finite("autopilot.kd", a.kd)?;
        Ok(())
    }

    /// Physics substeps per control step; `control_dt` must be a whole multiple of `physics_dt`.
    pub fn substeps(&self) -> Result<usize> {
        let n = (self.control_dt / self.physics_dt).round();
        if n < 1.0 || (n * self.physics_dt - self.control_dt).abs() > 1e-9 * self.control_dt {
            return Err(GliderError::invalid(
                "control_dt",
                self.control_dt,
                &format!(
                    "must be a whole multiple (>= 1) of physics_dt = {}",
                    self.physics_dt
                ),
            ));
        }
        if n > 1e7 {
            return Err(GliderError::invalid(
                "control_dt",
                self.control_dt,
                "more than 1e7 substeps per step",
            ));
        }
        Ok(n as usize)
    }

    /// Control steps in an episode (the truncation step).
    pub fn max_episode_steps(&self) -> u64 {
        (self.scenario.duration_s / self.control_dt - 1e-9)
            .ceil()
            .max(1.0) as u64
    }
}
