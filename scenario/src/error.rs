//! Errors of scenario loading and validation.

use thiserror::Error;

/// Why a scenario cannot be used. The message names the file section and field.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario file {path}")]
    Io {
        /// File path.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// TOML syntax error, unknown field, wrong type.
    #[error("invalid scenario {origin}: {message}")]
    Parse {
        /// File path or "(string)".
        origin: String,
        /// The parser's message (includes line and column).
        message: String,
    },
    /// A value is out of range or inconsistent; `field` is the dotted path, e.g. `robots.count`.
    #[error("invalid scenario: {field}: {message}")]
    Invalid {
        /// Dotted path of the offending field.
        field: String,
        /// What is wrong.
        message: String,
    },
}

impl ScenarioError {
    /// Shorthand for [`ScenarioError::Invalid`].
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        ScenarioError::Invalid {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// `Ok(())` when `value` is finite and `> 0`, else an [`ScenarioError::Invalid`] naming `field`.
pub fn positive(field: &str, value: f64) -> Result<(), ScenarioError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::invalid(
            field,
            format!("must be a positive number, got {value}"),
        ))
    }
}

/// `Ok(())` when `value` is finite and `≥ 0`.
pub fn non_negative(field: &str, value: f64) -> Result<(), ScenarioError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::invalid(
            field,
            format!("must be a non-negative number, got {value}"),
        ))
    }
}
