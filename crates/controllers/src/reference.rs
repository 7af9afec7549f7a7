//! The paper's three depth controllers behind one type, built by name from JSON overrides
//! (the entry point for the environment, the CLI and the Python bindings).
//!
//! * `"pid"`: [`Pid`] with the paper's gains (Section 4: Kp = 0.08, Ki = 1.0e-6), h = 0.01 s,
//!   no output limits;
//! * `"ladrc"`: [`Ladrc`] with Table 4;
//! * `"fladrc"`: [`Fladrc`] with Table 4 and the provisional fuzzy scales.
//!
//! Overrides are a flat JSON object of configuration keys (or `null` for the defaults).
//! A limit given as `null` means unbounded, which is also how [`ReferenceController::config_json`]
//! writes an infinite limit, so its output reads back.
//!
//! ```
//! use glider_controllers::{Controller, ReferenceController};
//! let mut c = ReferenceController::from_json(
//!     "FLADRC",
//!     &serde_json::json!({"beta1": 120.0, "e_scale": 0.3, "ec_source": "difference"}),
//! )
//! .unwrap();
//! assert_eq!(c.name(), "fladrc");
//! assert_eq!(c.config_json()["beta1"], 120.0);
//! let out = c.update(100.0, 0.0);
//! assert!(out.parts.get("alpha1").is_some());
//! let err = ReferenceController::from_json("ladrc", &serde_json::json!({"beta4": 1})).unwrap_err();
//! assert!(err.to_string().contains("beta4"));
//! ```

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{Map, Value};

use crate::error::ControllerError;
use crate::fladrc::{Fladrc, FladrcConfig};
use crate::ladrc::{Ladrc, LadrcConfig};
use crate::pid::{Pid, PidConfig};
use crate::{ControlOutput, Controller};

/// One of the paper's depth controllers.
#[derive(Debug, Clone)]
pub enum ReferenceController {
    Pid(Pid),
    Ladrc(Ladrc),
    Fladrc(Fladrc),
}

impl ReferenceController {
    /// The valid names for [`ReferenceController::from_json`] (matched case-insensitively).
    pub const NAMES: [&'static str; 3] = ["pid", "ladrc", "fladrc"];

    /// Build a controller by name with the paper's defaults, changed by `overrides` (a JSON
    /// object of configuration keys, or `null`).
    ///
    /// Errors: an unknown name, or an unknown key ([`ControllerError::UnknownName`], listing
    /// the valid ones); a value of the wrong type or out of range
    /// ([`ControllerError::InvalidValue`] naming the key).
    pub fn from_json(name: &str, overrides: &Value) -> Result<Self, ControllerError> {
        match name.trim().to_ascii_lowercase().as_str() {
            "pid" => {
                // PidConfig reads limits as plain numbers; map `null` (unbounded) here.
                let (obj, nulls) = take_nulls(overrides, &["output_min", "output_max"])?;
                let mut cfg: PidConfig = parse_config("pid", &obj)?;
                if nulls[0] {
                    cfg.output_min = f64::NEG_INFINITY;
                }
                if nulls[1] {
                    cfg.output_max = f64::INFINITY;
                }
                Ok(ReferenceController::Pid(Pid::new(cfg)?))
            }
            "ladrc" => {
                let cfg: LadrcConfig = parse_config("ladrc", overrides)?;
                Ok(ReferenceController::Ladrc(Ladrc::new(cfg)?))
            }
            "fladrc" => {
                let cfg: FladrcConfig = parse_config("fladrc", overrides)?;
                Ok(ReferenceController::Fladrc(Fladrc::new(cfg)?))
            }
            _ => Err(ControllerError::UnknownName {
                kind: "controller".to_string(),
                name: name.to_string(),
                valid: Self::NAMES.join(", "),
            }),
        }
    }

    /// The configuration keys `name` accepts.
    pub fn valid_keys(name: &str) -> Result<Vec<String>, ControllerError> {
        let defaults = match name.trim().to_ascii_lowercase().as_str() {
            "pid" => default_json::<PidConfig>(),
            "ladrc" => default_json::<LadrcConfig>(),
            "fladrc" => default_json::<FladrcConfig>(),
            _ => {
                return Err(ControllerError::UnknownName {
                    kind: "controller".to_string(),
                    name: name.to_string(),
                    valid: Self::NAMES.join(", "),
                })
            }
        };
        Ok(defaults.keys().cloned().collect())
    }

    /// The full effective configuration as a flat JSON object (infinite limits as `null`);
    /// `from_json(self.name(), &self.config_json())` rebuilds the same controller.
    pub fn config_json(&self) -> Value {
        let v = match self {
            ReferenceController::Pid(c) => serde_json::to_value(c.config()),
            ReferenceController::Ladrc(c) => serde_json::to_value(c.config()),
            ReferenceController::Fladrc(c) => serde_json::to_value(c.config()),
        };
        // Plain structs of numbers, bools and unit enums: serialisation cannot fail.
        v.unwrap_or(Value::Null)
    }

    /// `"pid"`, `"ladrc"` or `"fladrc"`.
    pub fn name(&self) -> &'static str {
        match self {
            ReferenceController::Pid(_) => "pid",
            ReferenceController::Ladrc(_) => "ladrc",
            ReferenceController::Fladrc(_) => "fladrc",
        }
    }
}

impl Controller for ReferenceController {
    fn reset(&mut self) {
        match self {
            ReferenceController::Pid(c) => c.reset(),
            ReferenceController::Ladrc(c) => c.reset(),
            ReferenceController::Fladrc(c) => c.reset(),
        }
    }

    #[inline]
    fn update(&mut self, reference: f64, measurement: f64) -> ControlOutput {
        match self {
            ReferenceController::Pid(c) => c.update(reference, measurement),
            ReferenceController::Ladrc(c) => c.update(reference, measurement),
            ReferenceController::Fladrc(c) => c.update(reference, measurement),
        }
    }

    fn observe_applied(&mut self, applied: f64) {
        match self {
            ReferenceController::Pid(c) => c.observe_applied(applied),
            ReferenceController::Ladrc(c) => c.observe_applied(applied),
            ReferenceController::Fladrc(c) => c.observe_applied(applied),
        }
    }

    fn dt(&self) -> f64 {
        match self {
            ReferenceController::Pid(c) => c.dt(),
            ReferenceController::Ladrc(c) => c.dt(),
            ReferenceController::Fladrc(c) => c.dt(),
        }
    }
}

fn default_json<T: Serialize + Default>() -> Map<String, Value> {
    match serde_json::to_value(T::default()) {
        Ok(Value::Object(m)) => m,
        _ => Map::new(),
    }
}

/// Overrides as an object (`null` → empty); anything else is an error.
fn as_object(overrides: &Value) -> Result<Map<String, Value>, ControllerError> {
    match overrides {
        Value::Null => Ok(Map::new()),
        Value::Object(m) => Ok(m.clone()),
        other => Err(ControllerError::invalid(
            "overrides",
            other,
            "a JSON object of configuration keys, or null",
        )),
    }
}

/// Remove the `keys` whose value is `null`, reporting which were.
fn take_nulls<const N: usize>(
    overrides: &Value,
    keys: &[&str; N],
) -> Result<(Value, [bool; N]), ControllerError> {
    let mut obj = as_object(overrides)?;
    let mut found = [false; N];
    for (i, k) in keys.iter().enumerate() {
        if obj.get(*k).is_some_and(Value::is_null) {
            obj.remove(*k);
            found[i] = true;
        }
    }
    Ok((Value::Object(obj), found))
}

/// Defaults of `T` changed by `overrides`, with errors that name the offending key.
fn parse_config<T: Serialize + DeserializeOwned + Default>(
    kind: &str,
    overrides: &Value,
) -> Result<T, ControllerError> {
    let obj = as_object(overrides)?;
    let valid = default_json::<T>();
    for key in obj.keys() {
        if !valid.contains_key(key) {
            let names: Vec<&str> = valid.keys().map(String::as_str).collect();
            return Err(ControllerError::UnknownName {
                kind: format!("{kind} option"),
                name: key.clone(),
                valid: names.join(", "),
            });
        }
    }
    // Parse key by key first, so a type error names its key (serde's own message does not).
    for (key, value) in &obj {
        let mut single = Map::new();
        single.insert(key.clone(), value.clone());
        if let Err(e) = serde_json::from_value::<T>(Value::Object(single)) {
            return Err(ControllerError::invalid(key, value, &e.to_string()));
        }
    }
    serde_json::from_value::<T>(Value::Object(obj))
        .map_err(|e| ControllerError::invalid("overrides", overrides, &e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn builds_each_by_name_with_paper_defaults() {
        for name in ReferenceController::NAMES {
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

    #[test]
    fn overrides_apply_and_round_trip() {
        let f = ReferenceController::from_json(
            "fladrc",
            &json!({"beta1": 100.0, "e_scale": 0.5, "control_law": "gao", "u_max": null}),
        )
        .unwrap();
        let cfg = f.config_json();
        assert_eq!(cfg["beta1"], 100.0);
        assert_eq!(cfg["e_scale"], 0.5);
        assert_eq!(cfg["control_law"], "gao");
        assert!(cfg["u_max"].is_null());
        for name in ReferenceController::NAMES {
            let a = ReferenceController::from_json(name, &json!({})).unwrap();
            let b = ReferenceController::from_json(name, &a.config_json()).unwrap();
            assert_eq!(a.config_json(), b.config_json());
        }
        let p =
            ReferenceController::from_json("pid", &json!({"output_min": null, "kp": 1})).unwrap();
        let ReferenceController::Pid(p) = p else {
            panic!()
        };
        assert_eq!(p.config().output_min, f64::NEG_INFINITY);
        assert_eq!(p.config().kp, 1.0);
    }

    #[test]
    fn unknown_name_lists_choices() {
        let e = ReferenceController::from_json("mpc", &Value::Null).unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains("`mpc`") && s.contains("pid, ladrc, fladrc"),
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
        let mut cs: Vec<ReferenceController> = ReferenceController::NAMES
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
