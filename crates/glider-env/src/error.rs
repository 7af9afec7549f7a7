use thiserror::Error;

/// Everything that can go wrong in the core, as a value: each names what was wrong and, where
/// there is a fixed set of choices, lists them. Nothing in this crate panics on user input.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GliderError {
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
    #[error("invalid action: {0}")]
    InvalidAction(String),
    #[error("the episode has ended ({0}); call reset() before step()")]
    EpisodeEnded(String),
    #[error("reset() must be called before step()")]
    NotReset,
    #[error("invalid JSON for {what}: {message}")]
    Json { what: String, message: String },
    #[error("cannot read {path}: {message}")]
    Io { path: String, message: String },
    #[error(transparent)]
    Controller(#[from] glider_controllers::ControllerError),
}

impl GliderError {
    pub fn invalid(field: &str, value: impl std::fmt::Display, expected: &str) -> Self {
        GliderError::InvalidValue {
            field: field.to_string(),
            value: value.to_string(),
            expected: expected.to_string(),
        }
    }
    pub fn unknown(kind: &str, name: &str, valid: &[&str]) -> Self {
        GliderError::UnknownName {
            kind: kind.to_string(),
            name: name.to_string(),
            valid: valid.join(", "),
        }
    }
    /// True for errors caused by the caller's input (a Python `ValueError`).
    pub fn is_value_error(&self) -> bool {
        !matches!(self, GliderError::EpisodeEnded(_) | GliderError::NotReset)
    }
}

pub type Result<T> = std::result::Result<T, GliderError>;

pub(crate) fn check_finite(field: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(GliderError::invalid(field, v, "must be finite"))
    }
}

pub(crate) fn check_positive(field: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(GliderError::invalid(field, v, "must be finite and > 0"))
    }
}

pub(crate) fn check_non_negative(field: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(GliderError::invalid(field, v, "must be finite and >= 0"))
    }
}

/// A `[lo, hi]` interval with lo < hi (or lo <= hi when `allow_equal`), both finite.
pub(crate) fn check_range(field: &str, r: [f64; 2], allow_equal: bool) -> Result<[f64; 2]> {
    let ok = r[0].is_finite() && r[1].is_finite() && (r[0] < r[1] || (allow_equal && r[0] == r[1]));
    if ok {
        Ok(r)
    } else {
        Err(GliderError::invalid(
            field,
            format!("[{}, {}]", r[0], r[1]),
            if allow_equal {
                "need finite [lo, hi] with lo <= hi"
            } else {
                "need finite [lo, hi] with lo < hi"
            },
        ))
    }
}
