use thiserror::Error;

/// A controller could not be built: names the field and what is allowed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControllerError {
    #[error("invalid value for `{field}`: {value} ({expected})")]
    InvalidValue {
        field: String,
        value: String,
        expected: String,
    },
    #[error("unknown {kind} `{name}`; valid choices: {valid}")]
    UnknownName {
        kind: String,
        name: String,
        valid: String,
    },
}

impl ControllerError {
    pub fn invalid(field: &str, value: impl std::fmt::Display, expected: &str) -> Self {
        ControllerError::InvalidValue {
            field: field.to_string(),
            value: value.to_string(),
            expected: expected.to_string(),
        }
    }
}

/// Check a value is finite; `Err` names the field.
pub fn finite(field: &str, v: f64) -> Result<f64, ControllerError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ControllerError::invalid(field, v, "must be finite"))
    }
}

/// Check a value is finite and > 0.
pub fn positive(field: &str, v: f64) -> Result<f64, ControllerError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(ControllerError::invalid(field, v, "must be finite and > 0"))
    }
}

/// Check a value is finite and >= 0.
pub fn non_negative(field: &str, v: f64) -> Result<f64, ControllerError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(ControllerError::invalid(
            field,
            v,
            "must be finite and >= 0",
        ))
    }
}

/// Check a value is finite and != 0 (e.g. an input gain that is divided by).
pub fn nonzero(field: &str, v: f64) -> Result<f64, ControllerError> {
    if v.is_finite() && v != 0.0 {
        Ok(v)
    } else {
        Err(ControllerError::invalid(
            field,
            v,
            "must be finite and != 0",
        ))
    }
}
