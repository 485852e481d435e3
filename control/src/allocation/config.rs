//! Weights, setpoint and softening of the allocation QP (4).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What is wrong with an [`AllocationConfig`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AllocationConfigError {
    /// A weight of `Q` is negative or not finite.
    #[error("q[{index}] = {value} must be finite and ≥ 0")]
    InvalidQ {
        /// Component 0 = f_x, 1 = f_y, 2 = τ.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// `R` must be positive definite (the paper assumes R > 0 for uniqueness).
    #[error("r = {0} must be finite and > 0 (R > 0 makes the QP strictly convex)")]
    InvalidR(f64),
    /// The force setpoint is negative or not finite.
    #[error("f_set = {0} N must be finite and ≥ 0")]
    InvalidFSet(f64),
    /// `q̃` is negative or not finite.
    #[error("q_tilde = {0} must be finite and ≥ 0")]
    InvalidQTilde(f64),
    /// A softening parameter is negative or not finite.
    #[error("softening.{name} = {value} must be finite and ≥ 0")]
    InvalidSoftening {
        /// Field name.
        name: &'static str,
        /// The offending value.
        value: f64,
    },
}

/// Softening of the wrench constraint (4b): a rhombus around `f_t,des` extruded by `±Δτ`.
///
/// Zero in a parameter turns that direction into an equality; all zero recovers (3b).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Softening {
    /// Half-diagonal `a` of the rhombus along `d̂ = f_t,des/‖f_t,des‖`, N.
    pub along: f64,
    /// Half-diagonal `b` of the rhombus across `d̂` (usually `b < a`: direction matters more
    /// than magnitude), N.
    pub across: f64,
    /// Torque half-width `Δτ`, N·m.
    pub torque: f64,
}

impl Default for Softening {
    fn default() -> Self {
        Self {
            along: 0.5,
            across: 0.2,
            torque: 0.05,
        }
    }
}

/// Configuration of the force allocation QP (4):
/// `min ‖G f − f_d‖²_Q + ‖f − f_set‖²_R − q̃ fᵀGᵀf_d` s.t. softened (4b) and `0 ≤ f ≤ f̄`.
///
/// Defaults suit f̄ = 5 N robots on an object of ~0.1 m characteristic length: torque errors are
/// weighted as force errors at a lever arm of 0.1 m, `R` is small so the wrench is matched first,
/// and the setpoint keeps a light preload on robots the wrench does not need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AllocationConfig {
    /// Diagonal of `Q`: `[q_x, q_y, q_τ]`, units 1/N², 1/N², 1/(N·m)².
    pub q: [f64; 3],
    /// `R = r·I`, 1/N². Must be > 0.
    pub r: f64,
    /// Force setpoint `f_set` for every robot, N.
    pub f_set: f64,
    /// Weight `q̃` of the alignment reward `−q̃ fᵀGᵀf_d`, 1/N (with `g` in m for the torque
    /// component, `fᵀGᵀf_d` is in N²).
    pub q_tilde: f64,
    /// Softening of (4b).
    pub softening: Softening,
}

impl Default for AllocationConfig {
    fn default() -> Self {
        Self {
            q: [1.0, 1.0, 100.0],
            r: 0.01,
            f_set: 0.5,
            q_tilde: 0.05,
            softening: Softening::default(),
        }
    }
}

impl AllocationConfig {
    /// Checks every field; see [`AllocationConfigError`].
    pub fn validate(&self) -> Result<(), AllocationConfigError> {
        for (index, &value) in self.q.iter().enumerate() {
            if !(value.is_finite() && value >= 0.0) {
                return Err(AllocationConfigError::InvalidQ { index, value });
            }
        }
        if !(self.r.is_finite() && self.r > 0.0) {
            return Err(AllocationConfigError::InvalidR(self.r));
        }
        if !(self.f_set.is_finite() && self.f_set >= 0.0) {
            return Err(AllocationConfigError::InvalidFSet(self.f_set));
        }
        if !(self.q_tilde.is_finite() && self.q_tilde >= 0.0) {
            return Err(AllocationConfigError::InvalidQTilde(self.q_tilde));
        }
        let s = &self.softening;
        for (name, value) in [
            ("along", s.along),
            ("across", s.across),
            ("torque", s.torque),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(AllocationConfigError::InvalidSoftening { name, value });
            }
        }
        Ok(())
    }
}
