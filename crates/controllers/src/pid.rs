//! Discrete PID (positional form), used for the paper's depth PID (Section 4: Kp = 0.08,
//! Ki = 1.0e-6, Kd = 0) and for the environment's pitch autopilot.

use serde::{Deserialize, Serialize};

use crate::error::{finite, positive, ControllerError};
use crate::{ControlOutput, Controller, Parts};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidConfig {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    /// Control period, s.
    pub dt: f64,
    /// Output limits (min, max); the output is clamped to them. Infinite = none (`null` in
    /// JSON, which is how serde_json writes an infinity).
    #[serde(deserialize_with = "crate::ladrc::limits::lower")]
    pub output_min: f64,
    #[serde(deserialize_with = "crate::ladrc::limits::upper")]
    pub output_max: f64,
    /// Conditional-integration anti-windup: the integral does not grow while the output is
    /// saturated in the error's direction. Off by default, as in the paper.
    pub anti_windup: bool,
}

impl Default for PidConfig {
    /// The paper's depth PID (Section 4) at h = 0.01 s, no output limits.
    fn default() -> Self {
        PidConfig {
            kp: 0.08,
            ki: 1.0e-6,
            kd: 0.0,
            dt: 0.01,
            output_min: f64::NEG_INFINITY,
            output_max: f64::INFINITY,
            anti_windup: false,
        }
    }
}

impl PidConfig {
    pub fn validate(&self) -> Result<(), ControllerError> {
        finite("kp", self.kp)?;
        finite("ki", self.ki)?;
        finite("kd", self.kd)?;
        positive("dt", self.dt)?;
        if self.output_min.is_nan()
            || self.output_max.is_nan()
            || self.output_min >= self.output_max
        {
            return Err(ControllerError::invalid(
                "output_min/output_max",
                format!("[{}, {}]", self.output_min, self.output_max),
                "need output_min < output_max",
            ));
        }
        Ok(())
    }
}

/// PID on the error `e = reference − measurement`: `u = kp·e + ki·Σe·dt + kd·ė`.
///
/// The derivative is the backward difference of the error, or, through
/// [`Pid::update_with_rate`], a measured rate (the pitch autopilot uses the pitch rate q).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Pid {
    cfg: PidConfig,
    integral: f64,
    prev_error: Option<f64>,
}

impl Pid {
    pub fn new(cfg: PidConfig) -> Result<Self, ControllerError> {
        cfg.validate()?;
        Ok(Pid {
            cfg,
            integral: 0.0,
            prev_error: None,
        })
    }

    pub fn config(&self) -> &PidConfig {
        &self.cfg
    }

    /// The accumulated integral Σe·dt.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// One step with the error rate given directly (`error_rate` = d(reference − measurement)/dt).
    pub fn update_with_rate(
        &mut self,
        reference: f64,
        measurement: f64,
        error_rate: f64,
    ) -> ControlOutput {
        let e = reference - measurement;
        self.prev_error = Some(e);
        self.finish(e, error_rate)
    }

    fn finish(&mut self, e: f64, e_rate: f64) -> ControlOutput {
        let c = &self.cfg;
        let candidate = self.integral + e * c.dt;
        let p = c.kp * e;
        let d = c.kd * e_rate;
        let unclamped = p + c.ki * candidate + d;
        let saturated_same_way = (unclamped > c.output_max && e * c.ki > 0.0)
            || (unclamped < c.output_min && e * c.ki < 0.0);
        if !(c.anti_windup && saturated_same_way) {
            self.integral = candidate;
        }
        let i = c.ki * self.integral;
        let output = (p + i + d).clamp(c.output_min, c.output_max);
        ControlOutput {
            output,
            parts: Parts::new(&[("p", p), ("i", i), ("d", d)]),
        }
    }
}

impl Controller for Pid {
    fn reset(&mut self) {
        self.integral = 0.0;
        self.prev_error = None;
    }

    #[inline]
    fn update(&mut self, reference: f64, measurement: f64) -> ControlOutput {
        let e = reference - measurement;
        let rate = match self.prev_error {
            Some(prev) => (e - prev) / self.cfg.dt,
            None => 0.0,
        };
        self.prev_error = Some(e);
        self.finish(e, rate)
    }

    fn dt(&self) -> f64 {
        self.cfg.dt
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proportional_and_integral() {
        let mut pid = Pid::new(PidConfig {
            kp: 2.0,
            ki: 0.5,
            kd: 0.0,
            dt: 0.1,
            ..PidConfig::default()
        })
        .unwrap();
        let o = pid.update(1.0, 0.0);
        assert!((o.output - (2.0 + 0.5 * 0.1)).abs() < 1e-12);
        let o = pid.update(1.0, 0.0);
        assert!((o.output - (2.0 + 0.5 * 0.2)).abs() < 1e-12);
        pid.reset();
        assert_eq!(pid.integral(), 0.0);
    }

    #[test]
    fn derivative_on_error_difference_and_given_rate() {
        let mut pid = Pid::new(PidConfig {
            kp: 0.0,
            ki: 0.0,
            kd: 1.0,
            dt: 0.5,
            ..PidConfig::default()
        })
        .unwrap();
        assert_eq!(pid.update(1.0, 0.0).output, 0.0); // no kick on the first step
        assert!((pid.update(1.0, 0.5).output - (-1.0)).abs() < 1e-12);
        assert!((pid.update_with_rate(0.0, 0.0, 3.0).output - 3.0).abs() < 1e-12);
    }

    #[test]
    fn clamps_and_anti_windup() {
        let cfg = PidConfig {
            kp: 1.0,
            ki: 1.0,
            kd: 0.0,
            dt: 1.0,
            output_min: -1.0,
            output_max: 1.0,
            anti_windup: true,
        };
        let mut pid = Pid::new(cfg).unwrap();
        for _ in 0..10 {
            assert_eq!(pid.update(5.0, 0.0).output, 1.0);
        }
        assert_eq!(pid.integral(), 0.0);
        let mut windup = Pid::new(PidConfig {
            anti_windup: false,
            ..cfg
        })
        .unwrap();
        for _ in 0..10 {
            windup.update(5.0, 0.0);
        }
        assert_eq!(windup.integral(), 50.0);
    }

    #[test]
    fn rejects_bad_gains() {
        let err = Pid::new(PidConfig {
            dt: 0.0,
            ..PidConfig::default()
        })
        .unwrap_err();
        assert!(err.to_string().contains("`dt`"));
        assert!(Pid::new(PidConfig {
            kp: f64::NAN,
            ..PidConfig::default()
        })
        .is_err());
        assert!(Pid::new(PidConfig {
            output_min: 1.0,
            output_max: -1.0,
            ..PidConfig::default()
        })
        .is_err());
    }
}
