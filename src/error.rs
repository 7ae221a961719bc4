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
        // a float's plain decimal form can run to hundreds of digits (1e-300): shortened
        let v = value.to_string();
        let v = match v.parse::<f64>() {
            // (more digits than any 64-bit integer: a float's integer part, as 1e300 prints)
            Ok(x) if v.len() > 12 && (v.contains('.') || v.len() > 20) && x.is_finite() => short(x),
            _ => v,
        };
        Error::OutOfRange { field: field.to_string(), value: v, allowed: allowed.to_string() }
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
    if lo == f64::NEG_INFINITY && hi == f64::INFINITY {
        return Err(Error::range(field, short(value), "finite numbers"));
    }
    let l = if lo_open { "(" } else { "[" };
    let r = if hi_open { ")" } else { "]" };
    Err(Error::range(field, short(value), &format!("{l}{}, {}{r}", short(lo), short(hi))))
}

/// Check that the key `hi_field` (value `hi`) is greater than the key `lo_field` (value `lo`),
/// naming both when it is not.
pub fn check_order(lo_field: &str, lo: f64, hi_field: &str, hi: f64) -> Result<()> {
    if hi > lo {
        return Ok(());
    }
    Err(Error::invalid(hi_field, format!("{} must be greater than {lo_field} = {}", short(hi), short(lo))))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_give_extreme_numbers_in_exponent_form() {
        let e = check_range("steps.max_step", 1e-300, 1e-12, false, 1.0, false).unwrap_err();
        assert_eq!(e.to_string(), "steps.max_step = 1e-300 is out of range: allowed [1e-12, 1]");
        let e = check_range("x.min", 5.0, 1e308, true, f64::INFINITY, true).unwrap_err();
        assert_eq!(e.to_string(), "x.min = 5 is out of range: allowed (1e308, inf)");
        assert_eq!(
            Error::range("mu_s", 1e-300f64, "[0, 1e3]").to_string(),
            "mu_s = 1e-300 is out of range: allowed [0, 1e3]"
        );
        // integers and short values are left as written
        assert_eq!(
            Error::range("n", 123456789012345u64, "[1, 20000]").to_string(),
            "n = 123456789012345 is out of range: allowed [1, 20000]"
        );
        assert_eq!(Error::range("h", 0.5, "(1, 100]").to_string(), "h = 0.5 is out of range: allowed (1, 100]");
    }

    #[test]
    fn an_order_between_two_keys_names_both() {
        assert!(check_order("x.min", 0.1, "x.max", 0.5).is_ok());
        let e = check_order("x.min", 1e308, "x.max", 0.5).unwrap_err();
        assert_eq!(e.to_string(), "x.max: 0.5 must be greater than x.min = 1e308");
        assert!(check_order("x.min", 0.5, "x.max", 0.5).is_err());
        assert!(check_order("x.min", 0.5, "x.max", f64::NAN).is_err());
    }
}
