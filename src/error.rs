//! Typed errors of the library: every one names the offending field, its value and what is allowed.
use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// A parameter outside its domain (`field` is the flag or spec key as the user wrote it).
    #[error("{field} = {value} is out of range: allowed {allowed}")]
    OutOfRange { field: String, value: String, allowed: String },
    /// A parameter that is missing or given together with an incompatible one.
    #[error("{field}: {message}")]
    Invalid { field: String, message: String },
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    /// A run that cannot go on (its state was saved first where it has a checkpoint).
    #[error("{0}")]
    Stopped(String),
    /// The reader of the output went away (a closed pipe, as in `orbit | head`): not a failure.
    #[error("output closed by its reader")]
    Closed,
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn range(field: &str, value: impl std::fmt::Display, allowed: &str) -> Self {
        Error::OutOfRange { field: field.to_string(), value: value.to_string(), allowed: allowed.to_string() }
    }
    pub fn invalid(field: &str, message: impl Into<String>) -> Self {
        Error::Invalid { field: field.to_string(), message: message.into() }
    }
    pub fn io(path: impl std::fmt::Display, err: impl std::fmt::Display) -> Self {
        Error::Io { path: path.to_string(), message: err.to_string() }
    }
}

/// Check that `value` is finite and inside `[lo, hi]` (bounds open where `*_open`).
pub fn check_range(field: &str, value: f64, lo: f64, lo_open: bool, hi: f64, hi_open: bool) -> Result<f64> {
    let ok = value.is_finite()
        && (if lo_open { value > lo } else { value >= lo })
        && (if hi_open { value < hi } else { value <= hi });
    if ok {
        return Ok(value);
    }
    let l = if lo_open { "(" } else { "[" };
    let r = if hi_open { ")" } else { "]" };
    let fmt = |x: f64| {
        if x.is_infinite() {
            if x > 0.0 {
                "inf".to_string()
            } else {
                "-inf".to_string()
            }
        } else {
            format!("{x}")
        }
    };
    Err(Error::range(field, short(value), &format!("{l}{}, {}{r}", fmt(lo), fmt(hi))))
}

/// A number as users read it: plain, or in exponent form when very large or small (1e300, not
/// three hundred digits).
pub fn short(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e7).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}
