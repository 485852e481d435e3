//! The rates of the onboard tasks (DESIGN.md §5).

use serde::{Deserialize, Serialize};
use std::time::Duration;
use thiserror::Error;

/// A rate is not a positive finite frequency.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("RatesConfig.{field} = {value}: must be finite and > 0 Hz")]
pub struct RatesError {
    /// The field.
    pub field: &'static str,
    /// The value, Hz.
    pub value: f64,
}

/// Task rates of one robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RatesConfig {
    /// Onboard control (estimation, safety, allocation, hybrid controller), Hz.
    pub control_hz: f64,
    /// Tracking feed handling, Hz.
    pub tracking_hz: f64,
    /// Control logic (desired wrench from the path, modes), Hz.
    pub logic_hz: f64,
}

impl Default for RatesConfig {
    fn default() -> Self {
        Self {
            control_hz: 100.0,
            tracking_hz: 50.0,
            logic_hz: 10.0,
        }
    }
}

impl RatesConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), RatesError> {
        for (field, value) in [
            ("control_hz", self.control_hz),
            ("tracking_hz", self.tracking_hz),
            ("logic_hz", self.logic_hz),
        ] {
            // Above 1 MHz a period would round to less than a microsecond.
            if !(value.is_finite() && value > 0.0 && value <= 1e6) {
                return Err(RatesError { field, value });
            }
        }
        Ok(())
    }

    /// Period of a rate in Hz, rounded to whole nanoseconds.
    pub fn period(hz: f64) -> Duration {
        Duration::from_nanos((1e9 / hz).round() as u64)
    }
}
