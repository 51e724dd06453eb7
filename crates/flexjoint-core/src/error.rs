//! Configuration errors: every one names the field, the value and what is allowed.

use core::fmt;

/// A parameter outside its allowed range. Returned by every constructor; the engine never panics
/// on user input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConfigError {
    /// Dotted path of the offending field, e.g. `controller.dob.order`.
    pub field: &'static str,
    /// The value that was given.
    pub value: f64,
    /// Human-readable description of the allowed values, e.g. `finite and > 0`.
    pub allowed: &'static str,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: allowed values are {}", self.field, self.value, self.allowed)
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ConfigError {}

/// Checks that `value` is finite and strictly positive.
pub fn positive(field: &'static str, value: f64) -> Result<f64, ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ConfigError { field, value, allowed: "finite and > 0" })
    }
}

/// Checks that `value` is finite and not negative.
pub fn non_negative(field: &'static str, value: f64) -> Result<f64, ConfigError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ConfigError { field, value, allowed: "finite and >= 0" })
    }
}

/// Checks that `value` is finite.
pub fn finite(field: &'static str, value: f64) -> Result<f64, ConfigError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ConfigError { field, value, allowed: "finite" })
    }
}
