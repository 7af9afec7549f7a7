//! Linear active disturbance rejection control (LADRC) of the paper's Section 3.2.1: the
//! tracking differentiator of eq. (7) ([`crate::td`]), the LESO of eq. (8) ([`crate::leso`])
//! and the LSEF of eq. (9) ([`crate::lsef`]); defaults are Table 4.
//!
//! Order of one control period k (see [`Ladrc::update_detail`]):
//!
//! 0. low-pass the measurement if `measurement_filter_s` > 0 ([`crate::filter`]);
//! 1. read the TD outputs v1(k), v2(k), then step the TD on the reference v(k) to k+1;
//! 2. compute u(k) by eq. (9) from v1(k), v2(k) and the observer states z(k);
//! 3. update the observer to z(k+1) by eq. (8) from y(k) and u(k), where the u fed to the
//!    observer is `clamp(u, u_min, u_max)` ([`ObserverInput::Saturated`]) or the raw command
//!    ([`ObserverInput::Commanded`]).
//!
//! The returned output is the raw command u(k); the plant applies its own saturation.
//! `Controller::observe_applied` is not used: the observer has already been updated inside
//! `update` (eq. 8 needs u(k) at step k), and [`ObserverInput::Saturated`] gives it the same
//! clamp the actuator applies.

use serde::{Deserialize, Serialize};

use crate::error::{finite, non_negative, nonzero, positive, ControllerError};
use crate::filter::LowPass;
use crate::leso::{bandwidth_gains, Leso, LesoConfig};
use crate::lsef::{ControlLaw, Lsef, LsefOutput};
use crate::td::{TdConfig, TrackingDifferentiator};
use crate::{ControlOutput, Controller, Parts};

/// Which input the observer's `b·u` term sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObserverInput {
    /// `clamp(u, u_min, u_max)`: what a saturating actuator actually applies, so z3 does not
    /// absorb the saturation as a fictitious disturbance (and wind up). JSON `"saturated"`.
    Saturated,
    /// The raw command u (default). The paper's eq. (8) feeds the LESO `b·u(k)` with u the
    /// controller output, which Fig. 2 distinguishes from the constrained c = sat(u) of eq.
    /// (6); it also reproduces MODEL.md's independent LADRC figures. JSON `"commanded"`.
    #[default]
    Commanded,
}

/// How the TD and observer states start (at construction and after `reset`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InitMode {
    /// At the first `update`, v1 and z1 are set to that update's measurement and v2, z2, z3
    /// to 0: the TD then plans a smooth transient from where the plant is, and the observer
    /// starts without an initial estimation error (no kick). JSON `"measurement"`.
    #[default]
    Measurement,
    /// All states start at 0 (a Simulink model with zero initial conditions). JSON `"zero"`.
    Zero,
}

/// LADRC parameters (Table 4 by default). JSON keys are the field names; a `null` limit
/// means unbounded (serde_json writes infinities as `null`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LadrcConfig {
    /// TD speed factor r (eq. 7).
    pub r: f64,
    /// Sampling period h, s (TD, LESO and the control period).
    pub h: f64,
    /// LSEF position gain α1 (eq. 9).
    pub alpha1: f64,
    /// LSEF rate gain α2 (eq. 9).
    pub alpha2: f64,
    /// Input gain estimate b (eqs. 8, 9).
    pub b: f64,
    /// LESO gains (eq. 8).
    pub beta1: f64,
    pub beta2: f64,
    pub beta3: f64,
    /// Observer bandwidth ωo, s⁻¹: when set, β1..β3 are derived from it
    /// ([`crate::leso::bandwidth_gains`]: 3ωo, 3ωo², ωo³). `null` (default): the β's as given.
    pub omega_o: Option<f64>,
    /// Time constant of a first-order low-pass on the measurement, s ([`crate::filter`]);
    /// 0 (default) = none.
    pub measurement_filter_s: f64,
    pub control_law: ControlLaw,
    pub observer_input: ObserverInput,
    /// Actuator limits used by [`ObserverInput::Saturated`] (the paper's U1 = m_b ∈ ±0.5 kg).
    #[serde(deserialize_with = "limits::lower")]
    pub u_min: f64,
    #[serde(deserialize_with = "limits::upper")]
    pub u_max: f64,
    pub init: InitMode,
}

impl Default for LadrcConfig {
    /// Table 4 (r = 6000, h = 0.01, α = 0.25, 0.75, b = 0.5, β = 160, 1820, 0.069), the
    /// paper's law (9), and the net-buoyancy limits ±0.5 kg of Table 3.
    fn default() -> Self {
        LadrcConfig {
            r: 6000.0,
            h: 0.01,
            alpha1: 0.25,
            alpha2: 0.75,
            b: 0.5,
            beta1: 160.0,
            beta2: 1820.0,
            beta3: 0.069,
            omega_o: None,
            measurement_filter_s: 0.0,
            control_law: ControlLaw::Paper,
            observer_input: ObserverInput::Commanded,
            u_min: -0.5,
            u_max: 0.5,
            init: InitMode::Measurement,
        }
    }
}

impl LadrcConfig {
    pub fn validate(&self) -> Result<(), ControllerError> {
        positive("r", self.r)?;
        positive("h", self.h)?;
        finite("alpha1", self.alpha1)?;
        finite("alpha2", self.alpha2)?;
        nonzero("b", self.b)?;
        non_negative("beta1", self.beta1)?;
        non_negative("beta2", self.beta2)?;
        non_negative("beta3", self.beta3)?;
        if let Some(w) = self.omega_o {
            positive("omega_o", w)?;
        }
        non_negative("measurement_filter_s", self.measurement_filter_s)?;
        check_limits(self.u_min, self.u_max)
    }

    /// The configuration with β1..β3 derived from `omega_o` when it is set (what
    /// [`Ladrc::new`] runs and [`Ladrc::config`] reports).
    pub fn resolved(mut self) -> Self {
        if let Some(w) = self.omega_o {
            [self.beta1, self.beta2, self.beta3] = bandwidth_gains(w);
        }
        self
    }

    pub fn td_config(&self) -> TdConfig {
        TdConfig {
            r: self.r,
            h: self.h,
        }
    }

    pub fn leso_config(&self) -> LesoConfig {
        LesoConfig {
            beta1: self.beta1,
            beta2: self.beta2,
            beta3: self.beta3,
            b: self.b,
            h: self.h,
        }
    }
}

/// `u_min < u_max`, neither NaN (infinite = unbounded is allowed).
pub(crate) fn check_limits(u_min: f64, u_max: f64) -> Result<(), ControllerError> {
    if u_min.is_nan() || u_max.is_nan() || u_min >= u_max {
        return Err(ControllerError::invalid(
            "u_min/u_max",
            format!("[{u_min}, {u_max}]"),
            "need u_min < u_max, not NaN",
        ));
    }
    Ok(())
}

/// Serde helpers for actuator limits: a number, or `null` for unbounded (−∞ / +∞), so that
/// a configuration written by serde_json (which writes infinities as `null`) reads back.
pub(crate) mod limits {
    use serde::{Deserialize, Deserializer};

    pub fn lower<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NEG_INFINITY))
    }

    pub fn upper<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}

/// The LADRC depth controller (TD + LESO + LSEF).
#[derive(Debug, Clone, PartialEq)]
pub struct Ladrc {
    cfg: LadrcConfig,
    filter: LowPass,
    td: TrackingDifferentiator,
    leso: Leso,
    lsef: Lsef,
    /// Whether the states have been initialised for this run (see [`InitMode`]).
    started: bool,
}

impl Ladrc {
    /// Validates `cfg`; with `omega_o` set, β1..β3 are derived from it.
    pub fn new(cfg: LadrcConfig) -> Result<Self, ControllerError> {
        cfg.validate()?;
        let cfg = cfg.resolved();
        Ok(Ladrc {
            cfg,
            filter: LowPass::new(cfg.measurement_filter_s, cfg.h)?,
            td: TrackingDifferentiator::new(cfg.td_config())?,
            leso: Leso::new(cfg.leso_config())?,
            lsef: Lsef::new(cfg.alpha1, cfg.alpha2, cfg.b, cfg.control_law)?,
            started: false,
        })
    }

    /// The configuration it was built with (the gains there are the initial ones; see
    /// [`Ladrc::gains`] for the current ones).
    pub fn config(&self) -> &LadrcConfig {
        &self.cfg
    }

    /// Change the LSEF gains (FLADRC does so every period). Not validated here, to keep the
    /// hot path branch-free; callers pass finite values.
    #[inline]
    pub fn set_gains(&mut self, alpha1: f64, alpha2: f64) {
        debug_assert!(alpha1.is_finite() && alpha2.is_finite());
        self.lsef.alpha1 = alpha1;
        self.lsef.alpha2 = alpha2;
    }

    /// The current LSEF gains `(α1, α2)`.
    pub fn gains(&self) -> (f64, f64) {
        (self.lsef.alpha1, self.lsef.alpha2)
    }

    /// Observer states `(z1, z2, z3)` at the current index.
    pub fn observer_states(&self) -> (f64, f64, f64) {
        self.leso.states()
    }

    /// TD states `(v1, v2)` at the current index.
    pub fn td_states(&self) -> (f64, f64) {
        (self.td.v1(), self.td.v2())
    }

    pub fn td(&self) -> &TrackingDifferentiator {
        &self.td
    }

    pub fn leso(&self) -> &Leso {
        &self.leso
    }

    /// Whether the first `update` since construction/reset has run.
    pub fn started(&self) -> bool {
        self.started
    }

    /// Initialise the states per [`InitMode`] if this is the first period of a run; `update`
    /// calls it. Public so FLADRC can read consistent states before the first update.
    #[inline]
    pub fn start_if_needed(&mut self, measurement: f64) {
        if !self.started {
            self.started = true;
            match self.cfg.init {
                InitMode::Measurement => {
                    self.td.reset_to(measurement, 0.0);
                    self.leso.reset_to(measurement, 0.0, 0.0);
                }
                InitMode::Zero => {
                    self.td.reset_to(0.0, 0.0);
                    self.leso.reset_to(0.0, 0.0, 0.0);
                }
            }
        }
    }

    /// The measurement as the controller uses it (low-passed when `measurement_filter_s` > 0),
    /// with the states initialised on the first call of a run. Call once per period, then
    /// [`Ladrc::update_filtered`] with the result; [`Ladrc::update_detail`] does both.
    #[inline]
    pub fn filter_measurement(&mut self, measurement: f64) -> f64 {
        let y = self.filter.step(measurement);
        self.start_if_needed(y);
        y
    }

    /// One control period (see the module docs for the order); returns the LSEF's terms.
    #[inline]
    pub fn update_detail(&mut self, reference: f64, measurement: f64) -> LsefOutput {
        let y = self.filter_measurement(measurement);
        self.update_filtered(reference, y)
    }

    /// Steps 1–3 of a period on an already filtered measurement `y` (see
    /// [`Ladrc::filter_measurement`]).
    #[inline]
    pub fn update_filtered(&mut self, reference: f64, y: f64) -> LsefOutput {
        let measurement = y;
        // TD outputs at k, then advance the TD with v(k) (eq. 7).
        let (v1, v2) = (self.td.v1(), self.td.v2());
        self.td.step(reference);
        // Eq. (9) with z(k).
        let (z1, z2, z3) = self.leso.states();
        let out = self.lsef.compute(v1, v2, z1, z2, z3);
        // Eq. (8): z(k+1) from y(k) and the u(k) the observer is told about.
        let u_obs = match self.cfg.observer_input {
            ObserverInput::Saturated => out.u.clamp(self.cfg.u_min, self.cfg.u_max),
            ObserverInput::Commanded => out.u,
        };
        self.leso.update(measurement, u_obs);
        out
    }
}

impl Controller for Ladrc {
    /// States back to their initial values (re-initialised at the next update) and the gains
    /// back to the configured α1, α2.
    fn reset(&mut self) {
        self.started = false;
        self.filter.reset();
        self.td.reset_to(0.0, 0.0);
        self.leso.reset_to(0.0, 0.0, 0.0);
        self.set_gains(self.cfg.alpha1, self.cfg.alpha2);
    }

    /// Parts: `u0` (the feedback term as it enters u: α1·e1 + α2·e2, divided by b under
    /// [`ControlLaw::Gao`]), `z3_comp` (−z3/b), `e1`, `e2`; `u0 + z3_comp = output`.
    fn update(&mut self, reference: f64, measurement: f64) -> ControlOutput {
        let o = self.update_detail(reference, measurement);
        ControlOutput {
            output: o.u,
            parts: Parts::new(&[
                ("u0", o.feedback),
                ("z3_comp", o.z3_comp),
                ("e1", o.e1),
                ("e2", o.e2),
            ]),
        }
    }

    fn update_output(&mut self, reference: f64, measurement: f64) -> f64 {
        self.update_detail(reference, measurement).u
    }

    fn dt(&self) -> f64 {
        self.cfg.h
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Double integrator `ÿ = f + b·sat(u)` (exact ZOH step), the simplest plant LADRC's
    /// model describes.
    pub(crate) struct DoubleIntegrator {
        pub y: f64,
        pub yd: f64,
        pub b: f64,
        pub f: f64,
        pub u_lim: f64,
    }

    impl DoubleIntegrator {
        pub fn step(&mut self, u: f64, h: f64) -> f64 {
            let applied = u.clamp(-self.u_lim, self.u_lim);
            let acc = self.f + self.b * applied;
            self.y += h * self.yd + 0.5 * h * h * acc;
            self.yd += h * acc;
            applied
        }
    }

    #[test]
    fn paper_gains_step_response_stays_finite() {
        let mut c = Ladrc::new(LadrcConfig::default()).unwrap();
        let mut p = DoubleIntegrator {
            y: 0.0,
            yd: 0.0,
            b: 0.5,
            f: 0.0,
            u_lim: 0.5,
        };
        for _ in 0..60_000 {
            let o = c.update(100.0, p.y);
            assert!(o.output.is_finite());
            let sum: f64 = o.parts.get("u0").unwrap() + o.parts.get("z3_comp").unwrap();
            assert!((sum - o.output).abs() <= 1e-9 * o.output.abs().max(1.0));
            p.step(o.output, c.dt());
            assert!(p.y.is_finite() && p.y.abs() < 1e4);
        }
        let (z1, z2, z3) = c.observer_states();
        assert!(z1.is_finite() && z2.is_finite() && z3.is_finite());
    }

    #[test]
    fn well_tuned_gao_law_rejects_a_constant_disturbance() {
        // Bandwidth tuning: controller ωc = 1 (α1 = ωc², α2 = 2ωc), observer ωo = 5.
        let cfg = LadrcConfig {
            alpha1: 1.0,
            alpha2: 2.0,
            beta1: 15.0,
            beta2: 75.0,
            beta3: 125.0,
            control_law: ControlLaw::Gao,
            u_min: f64::NEG_INFINITY,
            u_max: f64::INFINITY,
            ..LadrcConfig::default()
        };
        let mut c = Ladrc::new(cfg).unwrap();
        let mut p = DoubleIntegrator {
            y: 0.0,
            yd: 0.0,
            b: 0.5,
            f: 0.3,
            u_lim: f64::INFINITY,
        };
        for _ in 0..2000 {
            let u = c.update(1.0, p.y).output;
            p.step(u, c.dt());
        }
        assert!((p.y - 1.0).abs() < 1e-3, "y = {}", p.y);
        assert!((c.observer_states().2 - 0.3).abs() < 1e-2);
    }

    #[test]
    fn starts_at_measurement_and_resets() {
        let mut c = Ladrc::new(LadrcConfig::default()).unwrap();
        let o = c.update(50.0, 50.0);
        // At rest on the reference: no command.
        assert_eq!(o.output, 0.0);
        assert_eq!(c.observer_states(), (50.0, 0.0, 0.0));
        c.set_gains(1.0, 2.0);
        c.update(60.0, 50.0);
        c.reset();
        assert!(!c.started());
        assert_eq!(c.gains(), (0.25, 0.75));
        let mut z = Ladrc::new(LadrcConfig {
            init: InitMode::Zero,
            ..LadrcConfig::default()
        })
        .unwrap();
        // z1 = 0 while y = 50: the observer sees an error, the TD starts at 0.
        let o = z.update(50.0, 50.0);
        assert_eq!(o.parts.get("e1"), Some(0.0));
        assert!(z.observer_states().0 > 0.0);
    }

    #[test]
    fn observer_input_saturated_vs_commanded() {
        let mk = |oi| {
            Ladrc::new(LadrcConfig {
                observer_input: oi,
                ..LadrcConfig::default()
            })
            .unwrap()
        };
        let (mut s, mut c) = (mk(ObserverInput::Saturated), mk(ObserverInput::Commanded));
        // Large error: |u| ≫ 0.5 after the TD starts moving.
        for _ in 0..3 {
            s.update(100.0, 0.0);
            c.update(100.0, 0.0);
        }
        assert!(s.observer_states().1.abs() < c.observer_states().1.abs());
    }

    #[test]
    fn json_round_trip_with_unbounded_limits() {
        let cfg = LadrcConfig {
            u_min: f64::NEG_INFINITY,
            u_max: f64::INFINITY,
            control_law: ControlLaw::Gao,
            ..LadrcConfig::default()
        };
        let v = serde_json::to_value(cfg).unwrap();
        assert!(v["u_max"].is_null());
        assert_eq!(v["control_law"], "gao");
        let back: LadrcConfig = serde_json::from_value(v).unwrap();
        assert_eq!(back, cfg);
        let partial: LadrcConfig = serde_json::from_str(r#"{"beta1": 100}"#).unwrap();
        assert_eq!(partial.beta1, 100.0);
        assert_eq!(partial.r, 6000.0);
        let err = serde_json::from_str::<LadrcConfig>(r#"{"beta4": 1}"#).unwrap_err();
        assert!(err.to_string().contains("beta4"));
    }

    #[test]
    fn rejects_bad_parameters() {
        let d = LadrcConfig::default();
        for (cfg, field) in [
            (LadrcConfig { h: 0.0, ..d }, "`h`"),
            (LadrcConfig { h: f64::NAN, ..d }, "`h`"),
            (LadrcConfig { r: -1.0, ..d }, "`r`"),
            (LadrcConfig { beta1: -1.0, ..d }, "`beta1`"),
            (LadrcConfig { beta2: -1.0, ..d }, "`beta2`"),
            (LadrcConfig { beta3: -0.1, ..d }, "`beta3`"),
            (LadrcConfig { b: 0.0, ..d }, "`b`"),
            (
                LadrcConfig {
                    b: f64::INFINITY,
                    ..d
                },
                "`b`",
            ),
            (
                LadrcConfig {
                    alpha1: f64::NAN,
                    ..d
                },
                "`alpha1`",
            ),
            (
                LadrcConfig {
                    alpha2: f64::NAN,
                    ..d
                },
                "`alpha2`",
            ),
            (
                LadrcConfig {
                    u_min: 0.5,
                    u_max: 0.5,
                    ..d
                },
                "`u_min/u_max`",
            ),
            (
                LadrcConfig {
                    u_min: f64::NAN,
                    ..d
                },
                "`u_min/u_max`",
            ),
        ] {
            let e = Ladrc::new(cfg).unwrap_err();
            assert!(e.to_string().contains(field), "{e} should name {field}");
        }
    }
}
