//! Han's tracking differentiator (TD), the first block of the paper's LADRC (Section 3.2.1,
//! eq. 7; Table 4: r = 6000, h = 0.01 s).
//!
//! The paper's eq. (7) is garbled in print (repeated `d0` lines, `a0` defined twice); the
//! function implemented here is Han's time-optimal synthesis function `fhan` as restated in
//! MODEL.md, "Controller equations, cleaned up".

use serde::{Deserialize, Serialize};

use crate::error::{positive, ControllerError};

/// Sign function with `sign(0) = 0` (and `sign(NaN) = NaN`).
///
/// `f64::signum` returns ±1 at ±0, which would make `fhan` push a TD that sits exactly on
/// its target off it by one step of `h²·r`. Han's definition uses the mathematical sign,
/// for which `sign(0) = 0`; with it a TD at rest on its target stays there.
#[inline]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        // 0 for ±0, NaN for NaN (propagate rather than hide a bad input).
        x * 0.0
    }
}

/// Han's discrete time-optimal synthesis function `fhan(x1, x2, r, h)` (eq. 7, cleaned up):
///
/// ```text
/// d = r·h;  d0 = h·d;  y = x1 + h·x2;  a0 = sqrt(d² + 8·r·|y|)
/// a = x2 + (a0 − d)/2 · sign(y)   if |y| > d0,   x2 + y/h  otherwise
/// fhan = −r·sign(a)               if |a| > d,    −r·a/d    otherwise
/// ```
///
/// `x1` is the position error (state − target), `x2` the velocity, `r` the acceleration
/// bound ("fast coefficient") and `h` the step ("filter factor", here equal to the sampling
/// period). The result is an acceleration in `[−r, r]` that brings `(x1, x2)` to the origin
/// in the fewest steps of the Euler double integrator. In continuous time that transient
/// has no overshoot; sampled, the last braking step may carry x1 past 0 by up to about
/// `r·h²/8` (the worst over 20 000 random step sizes, checked outside the project) before it
/// lands on 0 exactly at the next sample. Uses [`sign`], so `fhan(0, 0, r, h) = 0`.
#[inline]
pub fn fhan(x1: f64, x2: f64, r: f64, h: f64) -> f64 {
    let d = r * h;
    let d0 = h * d;
    let y = x1 + h * x2;
    let a = if y.abs() > d0 {
        let a0 = (d * d + 8.0 * r * y.abs()).sqrt();
        x2 + 0.5 * (a0 - d) * sign(y)
    } else {
        x2 + y / h
    };
    if a.abs() > d {
        -r * sign(a)
    } else {
        -r * a / d
    }
}

/// Parameters of the tracking differentiator (Table 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TdConfig {
    /// Speed factor r (acceleration bound of the transient), in the reference's unit per s².
    pub r: f64,
    /// Step h, s; the paper uses the sampling period for both the integration step and the
    /// `fhan` filter factor.
    pub h: f64,
}

impl Default for TdConfig {
    /// Table 4: r = 6000, h = 0.01 s.
    fn default() -> Self {
        TdConfig { r: 6000.0, h: 0.01 }
    }
}

impl TdConfig {
    pub fn validate(&self) -> Result<(), ControllerError> {
        positive("r", self.r)?;
        positive("h", self.h)?;
        Ok(())
    }
}

/// Tracking differentiator of eq. (7): `v1` follows the reference `v` with bounded
/// acceleration `r`, and `v2` is its derivative.
///
/// ```text
/// v1(k+1) = v1(k) + h·v2(k)
/// v2(k+1) = v2(k) + h·fhan(v1(k) − v(k), v2(k), r, h)
/// ```
///
/// [`TrackingDifferentiator::step`] advances the state from `k` to `k+1` and returns the
/// **new** values `(v1(k+1), v2(k+1))`; [`TrackingDifferentiator::v1`] and
/// [`TrackingDifferentiator::v2`] read the current state. The LADRC reads `v1(k)`, `v2(k)`
/// before stepping, so that eq. (9) combines TD and observer states of the same index `k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingDifferentiator {
    r: f64,
    h: f64,
    v1: f64,
    v2: f64,
}

impl TrackingDifferentiator {
    /// A TD at rest at 0.
    pub fn new(cfg: TdConfig) -> Result<Self, ControllerError> {
        cfg.validate()?;
        Ok(TrackingDifferentiator {
            r: cfg.r,
            h: cfg.h,
            v1: 0.0,
            v2: 0.0,
        })
    }

    /// One step of eq. (7) towards the reference `v`; returns the new `(v1, v2)`.
    #[inline]
    pub fn step(&mut self, v: f64) -> (f64, f64) {
        // Both updates use the state at k (the right-hand sides of eq. 7), so compute the
        // acceleration before overwriting v1.
        let acc = fhan(self.v1 - v, self.v2, self.r, self.h);
        self.v1 += self.h * self.v2;
        self.v2 += self.h * acc;
        (self.v1, self.v2)
    }

    /// Put the TD at `(v1, v2)` (e.g. at the first measurement, at rest).
    pub fn reset_to(&mut self, v1: f64, v2: f64) {
        self.v1 = v1;
        self.v2 = v2;
    }

    /// The tracked reference v1(k).
    pub fn v1(&self) -> f64 {
        self.v1
    }

    /// The reference's derivative v2(k).
    pub fn v2(&self) -> f64 {
        self.v2
    }

    pub fn r(&self) -> f64 {
        self.r
    }

    pub fn h(&self) -> f64 {
        self.h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_is_zero_at_zero() {
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(sign(-0.0), 0.0);
        assert_eq!(sign(2.5), 1.0);
        assert_eq!(sign(-1e-300), -1.0);
        assert!(sign(f64::NAN).is_nan());
    }

    #[test]
    fn fhan_hand_computed() {
        // r = 1, h = 0.1  =>  d = 0.1, d0 = 0.01.
        let (r, h) = (1.0, 0.1);

        // (1) x1 = 1, x2 = 0: y = 1 > d0, a0 = sqrt(0.01 + 8) = 2.830194,
        //     a = 0 + (2.830194 − 0.1)/2 = 1.365097 > d  =>  fhan = −r·sign(a) = −1.
        assert_eq!(fhan(1.0, 0.0, r, h), -1.0);

        // (2) x1 = 0.001, x2 = 0: y = 0.001 ≤ d0  =>  a = 0 + 0.001/0.1 = 0.01 ≤ d
        //     =>  fhan = −r·a/d = −0.1.
        assert!((fhan(0.001, 0.0, r, h) - (-0.1)).abs() < 1e-12);

        // (3) x1 = −0.005, x2 = 0.02: y = −0.005 + 0.002 = −0.003, |y| ≤ d0
        //     =>  a = 0.02 − 0.03 = −0.01, |a| ≤ d  =>  fhan = +0.1.
        assert!((fhan(-0.005, 0.02, r, h) - 0.1).abs() < 1e-12);

        // (4) x1 = −2, x2 = 0.5: y = −1.95, |y| > d0, a0 = sqrt(0.01 + 15.6) = 3.950949,
        //     a = 0.5 − (3.950949 − 0.1)/2 = −1.425475, |a| > d  =>  fhan = +1.
        assert_eq!(fhan(-2.0, 0.5, r, h), 1.0);

        // (5) x1 = 0.05, x2 = −0.19 (near the switching curve): y = 0.05 − 0.019 = 0.031 > d0,
        //     a0 = sqrt(0.01 + 0.248) = 0.5079370, a = −0.19 + (0.5079370 − 0.1)/2 = 0.0139685,
        //     |a| ≤ d  =>  fhan = −a/d = −0.139685.
        assert!((fhan(0.05, -0.19, r, h) - (-0.139_685_019_840_059)).abs() < 1e-9);

        // (6) At rest on the target: y = 0, a = 0  =>  0 (this is why sign(0) = 0 matters).
        assert_eq!(fhan(0.0, 0.0, r, h), 0.0);
        // Bounded by r everywhere.
        for &(x1, x2) in &[(1e6, -1e3), (-3.0, 40.0), (1e-9, 1e-9)] {
            assert!(fhan(x1, x2, 6000.0, 0.01).abs() <= 6000.0);
        }
    }

    /// Step of `size` from rest at 0: returns (largest v1 − size, first step index at which
    /// the TD sits on the target at rest, or None).
    fn step_run(size: f64, steps: usize) -> (f64, Option<usize>, TrackingDifferentiator) {
        let mut td = TrackingDifferentiator::new(TdConfig::default()).unwrap();
        let mut over = f64::NEG_INFINITY;
        let mut settled_at = None;
        for k in 0..steps {
            let (v1, v2) = td.step(size);
            over = over.max(v1 - size);
            if settled_at.is_none() && (v1 - size).abs() < 1e-9 && v2.abs() < 1e-6 {
                settled_at = Some(k);
            }
        }
        (over, settled_at, td)
    }

    #[test]
    fn step_response_settles_with_bounded_overshoot() {
        // The discrete TD is time-optimal for x1(k+1) = x1 + h·x2(k), x2(k+1) = x2 + h·u,
        // |u| ≤ r; its last braking step can carry v1 past the target by up to ≈ r·h²/8
        // (0.075 m at Table 4's r = 6000, h = 0.01) before landing on it exactly at the next
        // sample. So "no overshoot" holds only to that bound, not to 1e-9: for the 100 m step
        // v1 reaches 100.0431 at step 25 and sits on 100 from step 26 on.
        let (r, h) = (6000.0, 0.01);
        let bound = r * h * h / 8.0 + 1e-9;
        let (over, settled, td) = step_run(100.0, 2000);
        assert!(over <= bound, "overshoot {over} > r·h²/8");
        assert!(
            (over - 0.043_109_439_731_5).abs() < 1e-9,
            "overshoot {over}"
        );
        // Time-optimal with a = r: 2·sqrt(100/6000) = 0.258 s ≈ 26 steps.
        let k = settled.expect("TD did not settle");
        assert!(k <= 27, "settled only after {k} steps");
        assert!((td.v1() - 100.0).abs() < 1e-9 && td.v2().abs() < 1e-6);
        // The same bounds over a range of step sizes (tiny to large).
        for &size in &[1e-4, 0.05, 0.6, 3.7, 25.0, 100.0, 333.3, 1000.0] {
            let (over, settled, _) = step_run(size, 2000);
            assert!(over <= bound, "step {size}: overshoot {over}");
            let optimal = 2.0 * (size / r).sqrt() / h;
            let k = settled.unwrap_or_else(|| panic!("step {size} did not settle"));
            assert!(
                (k as f64) <= optimal + 3.0,
                "step {size}: {k} steps vs {optimal}"
            );
        }
    }

    #[test]
    fn reset_to_and_rest() {
        let mut td = TrackingDifferentiator::new(TdConfig::default()).unwrap();
        td.reset_to(5.0, 0.0);
        // At rest on the reference: stays exactly there.
        for _ in 0..10 {
            assert_eq!(td.step(5.0), (5.0, 0.0));
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        let e = TrackingDifferentiator::new(TdConfig { r: 0.0, h: 0.01 }).unwrap_err();
        assert!(e.to_string().contains("`r`"));
        let e = TrackingDifferentiator::new(TdConfig { r: 1.0, h: -0.01 }).unwrap_err();
        assert!(e.to_string().contains("`h`"));
        assert!(TrackingDifferentiator::new(TdConfig {
            r: 1.0,
            h: f64::NAN
        })
        .is_err());
    }
}
