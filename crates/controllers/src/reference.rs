//! Any registered depth controller behind one type, built by name from JSON overrides (the
//! entry point for the environment, the CLI and the Python bindings). The names, defaults and
//! constructors are the table in [`crate::registry`].
//!
//! Overrides are a flat JSON object of configuration keys (or `null` for the defaults).
//! A limit given as `null` means unbounded, which is also how [`ReferenceController::config_json`]
//! writes an infinite limit, so its output reads back.
//!
//! ```
//! use glider_controllers::{Controller, ReferenceController};
//! let mut c = ReferenceController::from_json(
//!     "FLADRC-paper",
//!     &serde_json::json!({"beta1": 120.0, "e_scale": 0.3, "ec_source": "difference"}),
//! )
//! .unwrap();
//! assert_eq!(c.name(), "fladrc-paper");
//! assert_eq!(c.config_json()["beta1"], 120.0);
//! let out = c.update(100.0, 0.0);
//! assert!(out.parts.get("alpha1").is_some());
//! let err = ReferenceController::from_json("ladrc", &serde_json::json!({"beta4": 1})).unwrap_err();
//! assert!(err.to_string().contains("beta4"));
//! ```

use serde_json::{Map, Value};

use crate::error::ControllerError;
use crate::registry::{lookup, ControllerEntry, DynController};
use crate::{ControlOutput, Controller};

/// A registered depth controller.
#[derive(Debug)]
pub struct ReferenceController {
    entry: &'static ControllerEntry,
    inner: Box<dyn DynController>,
}

impl Clone for ReferenceController {
    fn clone(&self) -> Self {
        ReferenceController {
            entry: self.entry,
            inner: self.inner.clone_box(),
        }
    }
}

impl ReferenceController {
    /// Build a registered controller by name with its defaults, changed by `overrides` (a
    /// JSON object of configuration keys, or `null`).
    ///
    /// Errors: an unknown name, or an unknown key ([`ControllerError::UnknownName`], listing
    /// the valid ones); a value of the wrong type or out of range
    /// ([`ControllerError::InvalidValue`] naming the key).
    pub fn from_json(name: &str, overrides: &Value) -> Result<Self, ControllerError> {
        let entry = lookup(name)?;
        let inner = (entry.build)(&defaults(entry), overrides)?;
        Ok(ReferenceController { entry, inner })
    }

    /// The configuration keys `name` accepts.
    pub fn valid_keys(name: &str) -> Result<Vec<String>, ControllerError> {
        Ok(defaults(lookup(name)?).keys().cloned().collect())
    }

    /// The full effective configuration as a flat JSON object (infinite limits as `null`);
    /// `from_json(self.name(), &self.config_json())` rebuilds the same controller.
    pub fn config_json(&self) -> Value {
        self.inner.config_json()
    }

    /// The registry name (e.g. `"fladrc"`).
    pub fn name(&self) -> &'static str {
        self.entry.name
    }

    /// The registry entry it was built from.
    pub fn entry(&self) -> &'static ControllerEntry {
        self.entry
    }
}

impl Controller for ReferenceController {
    fn reset(&mut self) {
        self.inner.reset();
    }

    #[inline]
    fn update(&mut self, reference: f64, measurement: f64) -> ControlOutput {
        self.inner.update(reference, measurement)
    }

    #[inline]
    fn update_output(&mut self, reference: f64, measurement: f64) -> f64 {
        self.inner.update_output(reference, measurement)
    }

    fn observe_applied(&mut self, applied: f64) {
        self.inner.observe_applied(applied);
    }

    fn dt(&self) -> f64 {
        self.inner.dt()
    }
}

/// An entry's defaults as an object (entries are objects by construction; tested).
fn defaults(entry: &ControllerEntry) -> Map<String, Value> {
    match (entry.defaults)() {
        Value::Object(m) => m,
        _ => Map::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn builds_each_by_name_with_paper_defaults() {
        for name in crate::registry::names() {
            let c = ReferenceController::from_json(name, &Value::Null).unwrap();
            assert_eq!(c.name(), name);
            assert_eq!(c.dt(), 0.01);
        }
        let pid = ReferenceController::from_json("PID", &json!({})).unwrap();
        let cfg = pid.config_json();
        assert_eq!(cfg["kp"], 0.08);
        assert_eq!(cfg["ki"], 1.0e-6);
        assert!(cfg["output_max"].is_null()); // unbounded
        let l = ReferenceController::from_json(" LADRC ", &Value::Null).unwrap();
        assert_eq!(l.config_json()["beta2"], 1820.0);
    }

    /// `update_output` is `update(..).output`, bit for bit, for every registered controller
    /// (the native rollouts call it; a plant that responds to the output, so the states move).
    #[test]
    fn update_output_is_the_output_of_update() {
        for name in crate::registry::names() {
            let mut a = ReferenceController::from_json(name, &Value::Null).unwrap();
            let mut b = a.clone();
            let (mut y, mut v) = (0.0_f64, 0.0_f64);
            for k in 0..5_000 {
                let r = if k < 2_500 { 100.0 } else { 40.0 };
                let out = a.update(r, y).output;
                assert_eq!(
                    out.to_bits(),
                    b.update_output(r, y).to_bits(),
                    "{name} at {k}"
                );
                v += 0.01 * (out.clamp(-0.5, 0.5) - 0.1 * v);
                y += 0.01 * v;
            }
        }
    }

    #[test]
    fn overrides_apply_and_round_trip() {
        let f = ReferenceController::from_json(
            "fladrc-paper",
            &json!({"beta1": 100.0, "e_scale": 0.5, "control_law": "gao", "u_max": null}),
        )
        .unwrap();
        // The yardstick derives its β's from omega_o: an explicit β needs omega_o: null.
        let e = ReferenceController::from_json("fladrc", &json!({"beta1": 100.0})).unwrap_err();
        assert!(e.to_string().contains("omega_o"), "{e}");
        let y = ReferenceController::from_json("fladrc", &json!({"beta1": 100.0, "omega_o": null}))
            .unwrap();
        assert_eq!(y.config_json()["beta1"], 100.0);
        let cfg = f.config_json();
        assert_eq!(cfg["beta1"], 100.0);
        assert_eq!(cfg["e_scale"], 0.5);
        assert_eq!(cfg["control_law"], "gao");
        assert!(cfg["u_max"].is_null());
        for name in crate::registry::names() {
            let a = ReferenceController::from_json(name, &json!({})).unwrap();
            let b = ReferenceController::from_json(name, &a.config_json()).unwrap();
            assert_eq!(a.config_json(), b.config_json());
        }
        let p =
            ReferenceController::from_json("pid", &json!({"output_min": null, "kp": 1})).unwrap();
        let cfg: crate::PidConfig = serde_json::from_value(p.config_json()).unwrap();
        assert_eq!(cfg.output_min, f64::NEG_INFINITY);
        assert_eq!(cfg.kp, 1.0);
    }

    #[test]
    fn unknown_name_lists_choices() {
        let e = ReferenceController::from_json("mpc", &Value::Null).unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains("`mpc`") && s.contains(&crate::registry::names().join(", ")),
            "{s}"
        );
        assert!(matches!(e, ControllerError::UnknownName { .. }));
    }

    #[test]
    fn unknown_key_names_it_and_lists_valid_keys() {
        let e = ReferenceController::from_json("ladrc", &json!({"beta4": 1.0})).unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains("`beta4`") && s.contains("beta3") && s.contains("init"),
            "{s}"
        );
        // FLADRC has no alpha1: the gains come from the ranges.
        let e = ReferenceController::from_json("fladrc", &json!({"alpha1": 1.0})).unwrap_err();
        assert!(e.to_string().contains("alpha1_range"), "{e}");
        let e = ReferenceController::from_json("pid", &json!({"beta1": 1.0})).unwrap_err();
        assert!(e.to_string().contains("`beta1`") && e.to_string().contains("kp"));
    }

    #[test]
    fn bad_values_name_the_key() {
        let e = ReferenceController::from_json("ladrc", &json!({"h": "fast"})).unwrap_err();
        assert!(e.to_string().contains("`h`"), "{e}");
        let e = ReferenceController::from_json("ladrc", &json!({"h": -1.0})).unwrap_err();
        assert!(e.to_string().contains("`h`"), "{e}");
        let e =
            ReferenceController::from_json("ladrc", &json!({"control_law": "han"})).unwrap_err();
        let s = e.to_string();
        assert!(s.contains("`control_law`") && s.contains("paper"), "{s}");
        let e = ReferenceController::from_json("fladrc", &json!({"alpha2_range": [3.0, 1.0]}))
            .unwrap_err();
        assert!(e.to_string().contains("`alpha2_range`"), "{e}");
        let e = ReferenceController::from_json("fladrc", &json!({"beta3": -1})).unwrap_err();
        assert!(e.to_string().contains("`beta3`"), "{e}");
        let e = ReferenceController::from_json("pid", &json!([1, 2])).unwrap_err();
        assert!(e.to_string().contains("`overrides`"), "{e}");
    }

    #[test]
    fn valid_keys_and_send() {
        fn assert_send<T: Send + Clone + std::fmt::Debug>() {}
        assert_send::<ReferenceController>();
        let keys = ReferenceController::valid_keys("fladrc").unwrap();
        assert!(keys.iter().any(|k| k == "ec_source"));
        assert!(ReferenceController::valid_keys("x").is_err());
    }

    #[test]
    fn runs_through_the_trait() {
        let mut cs: Vec<ReferenceController> = crate::registry::names()
            .iter()
            .map(|n| ReferenceController::from_json(n, &Value::Null).unwrap())
            .collect();
        for c in &mut cs {
            let o = c.update(100.0, 0.0);
            assert!(o.output.is_finite());
            c.observe_applied(o.output.clamp(-0.5, 0.5));
            c.reset();
        }
    }
}
