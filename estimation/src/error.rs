//! Errors of this crate's configuration and inputs.

use thiserror::Error;

/// A configuration value is out of its admissible range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{config}.{field} = {value}: must be {expected}")]
pub struct ConfigError {
    /// Which config struct.
    pub config: &'static str,
    /// Which field.
    pub field: &'static str,
    /// The offending value (counts converted to f64).
    pub value: f64,
    /// What it must be.
    pub expected: &'static str,
}

/// Checks `ok` and otherwise builds the error; keeps `validate` bodies to one line per field.
pub(crate) fn check(
    ok: bool,
    config: &'static str,
    field: &'static str,
    value: f64,
    expected: &'static str,
) -> Result<(), ConfigError> {
    if ok {
        Ok(())
    } else {
        Err(ConfigError {
            config,
            field,
            value,
            expected,
        })
    }
}
