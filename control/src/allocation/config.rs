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
    /// The nominal load is not a positive number.
    #[error("nominal_load_n = {0} N must be finite and > 0")]
    InvalidNominalLoad(f64),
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
    /// The friction force (N) of the object that `f_set` and the robots' preload are written
    /// for: for an object identified lighter (its sliding force `F` below this) both are scaled
    /// by `F / nominal_load_n` ([`force_scale`]), never up. The default is the paper's
    /// rectangle, μ m g = 0.3 · 0.48 kg · g.
    pub nominal_load_n: f64,
}

impl Default for AllocationConfig {
    fn default() -> Self {
        Self {
            q: [1.0, 1.0, 100.0],
            r: 0.01,
            f_set: 0.5,
            q_tilde: 0.05,
            softening: Softening::default(),
            nominal_load_n: 1.41,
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
        if !(self.nominal_load_n.is_finite() && self.nominal_load_n > 0.0) {
            return Err(AllocationConfigError::InvalidNominalLoad(
                self.nominal_load_n,
            ));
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

/// How much of the allocation's force settings an object of identified sliding force `friction_n`
/// gets: `friction_n / nominal_load_n`, at most 1 (an unknown or non-finite load: 1, the settings
/// as written).
///
/// The setpoint and the preload are absolute forces chosen for the paper's objects. On an
/// object whose friction is a fraction of them, the squeeze of every robot holding `f_set` and
/// the preloads of the robots the allocation leaves idle exceed what slides it: a 60 g object
/// (0.18 N) between five robots squeezing at 0.5 N each was thrown about by their
/// force-tracking errors alone. In the object's own measure the same settings hold it as they
/// hold the paper's. The softening is not scaled: it is what lets a formation that cannot exert
/// the demand exactly push at all, and tightened by an underestimate of the load it left a
/// three-robot team re-forming to the time limit (docs/control.md).
pub fn force_scale(nominal_load_n: f64, friction_n: Option<f64>) -> f64 {
    match friction_n {
        Some(f) if f.is_finite() && f > 0.0 => (f / nominal_load_n).min(1.0),
        _ => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_is_the_load_over_the_nominal_and_never_above_one() {
        assert_eq!(force_scale(1.41, Some(0.1763)), 0.1763 / 1.41);
        assert_eq!(force_scale(1.41, Some(1.41)), 1.0);
        assert_eq!(force_scale(1.41, Some(5.0)), 1.0);
        // Nothing known, or nonsense: the settings as written.
        for unknown in [
            None,
            Some(0.0),
            Some(-1.0),
            Some(f64::NAN),
            Some(f64::INFINITY),
        ] {
            assert_eq!(force_scale(1.41, unknown), 1.0, "{unknown:?}");
        }
    }

    #[test]
    fn the_nominal_load_must_be_a_positive_number() {
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let c = AllocationConfig {
                nominal_load_n: bad,
                ..AllocationConfig::default()
            };
            assert!(
                matches!(
                    c.validate(),
                    Err(AllocationConfigError::InvalidNominalLoad(_))
                ),
                "{bad}"
            );
        }
    }
}
