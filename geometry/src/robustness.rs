//! Robustness of a formation for a desired wrench: `J_t` and `J_r` of the paper's cost (3a), read as
//! ray-exit distances inside the manipulation space (docs/architecture.md §4 "Robustness metrics").
//!
//! * `J_t` (N): exit distance from `f_d` along `[f̂_t,des; 0]` — how much more push the formation
//!   has in the desired direction at the desired torque. The ray keeps `τ = τ_des`, so this is also
//!   the distance to the boundary of the planar slice of `Z` at `τ_des` along `f̂_t,des` (the paper's
//!   Fig. 2c picture). If `f_t,des` is (near) zero there is no direction; then `J_t` is the smallest
//!   exit over all planar directions, `min_j (s_j − |a_j·x|)/‖a_j,xy‖`.
//! * `J_r` (N·m): `min(exit along +e_τ, exit along −e_τ)` — spare torque both ways at the current
//!   force.
//!
//! Scaling: `J̃_t = J_t / F_c` and `J̃_r = J_r / (L_c F_c)` are dimensionless, so the cost weights
//! `c1, c2` are too. The default characteristic length is the object's radius of gyration
//! `ρ = √(J/m)`: a torque `τ` gives the same angular acceleration times `ρ` as a force `τ/ρ` gives
//! linear acceleration, so "1 N of spare push" and "ρ N·m of spare torque" weigh the same. The force
//! scale is a robot's force limit `f̄`.

use crate::{Polygon, Vec3, Zonotope};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// `‖f_t,des‖` below this (N) counts as "no translation wanted".
const NO_PUSH: f64 = 1e-9;

/// Characteristic length and force that make `J_t`, `J_r` dimensionless.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobustnessScale {
    /// Characteristic length `L_c`, m (default: the object's radius of gyration).
    pub length: f64,
    /// Characteristic force `F_c`, N (default: one robot's force limit `f̄`).
    pub force: f64,
}

/// A scale that is not positive and finite.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("robustness scale `{field}` = {value} must be finite and > 0")]
pub struct ScaleError {
    /// Which field.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
}

impl RobustnessScale {
    /// A scale from a length (m) and a force (N), both positive.
    pub fn new(length: f64, force: f64) -> Result<Self, ScaleError> {
        for (field, value) in [("length", length), ("force", force)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ScaleError { field, value });
            }
        }
        Ok(Self { length, force })
    }

    /// The default scale for an object: its radius of gyration and the robots' force limit `f̄` (N).
    pub fn for_object(polygon: &Polygon, f_max: f64) -> Result<Self, ScaleError> {
        Self::new(polygon.polar_inertia_per_mass().sqrt(), f_max)
    }
}

/// The robustness figures of one formation for one desired wrench.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Robustness {
    /// Signed zonotope margin (constraint (3b) as a number: ≥ 0 ⇔ reachable), wrench units.
    pub margin: f64,
    /// Spare push along the desired force direction, N.
    pub j_t: f64,
    /// Spare torque, the smaller of both senses, N·m.
    pub j_r: f64,
}

impl Robustness {
    /// Evaluates margin, `J_t` and `J_r` of `z` at `f_d = [f_x, f_y, τ]` (no allocation).
    #[inline]
    pub fn evaluate(z: &Zonotope, f_d: Vec3) -> Self {
        let ft = f_d.xy();
        let norm = ft.norm();
        if norm > NO_PUSH {
            let e = z.exits(f_d, ft / norm);
            Self {
                margin: e.margin,
                j_t: e.along,
                j_r: e.torque_up.min(e.torque_down),
            }
        } else {
            let e = z.exits(f_d, crate::Vec2::x());
            Self {
                margin: e.margin,
                j_t: planar_exit_min(z, f_d),
                j_r: e.torque_up.min(e.torque_down),
            }
        }
    }

    /// `J_t / F_c` (dimensionless).
    pub fn j_t_scaled(&self, scale: &RobustnessScale) -> f64 {
        self.j_t / scale.force
    }

    /// `J_r / (L_c F_c)` (dimensionless).
    pub fn j_r_scaled(&self, scale: &RobustnessScale) -> f64 {
        self.j_r / (scale.length * scale.force)
    }

    /// The paper's cost (3a), `−c1 J̃_t − c2 J̃_r`, with dimensionless weights.
    pub fn cost(&self, scale: &RobustnessScale, c1: f64, c2: f64) -> f64 {
        -c1 * self.j_t_scaled(scale) - c2 * self.j_r_scaled(scale)
    }
}

/// Smallest exit distance over all directions in the force plane (τ fixed).
fn planar_exit_min(z: &Zonotope, f_d: Vec3) -> f64 {
    let x = f_d - z.center();
    let mut best = f64::INFINITY;
    for p in z.facet_pairs() {
        let axy = p.normal.xy().norm();
        if axy > 1e-12 {
            best = best.min((p.half_width - p.normal.dot(&x).abs()) / axy);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_zonotope_has_closed_form_exits() {
        // Generators along the axes: Z = [0, 4] × [0, 6] × [0, 2].
        let z = Zonotope::new(&[Vec3::x(), Vec3::y(), Vec3::z()], &[4.0, 6.0, 2.0]).unwrap();
        let r = Robustness::evaluate(&z, Vec3::new(1.0, 0.0, 0.5));
        assert!((r.j_t - 3.0).abs() < 1e-12);
        assert!((r.j_r - 0.5).abs() < 1e-12);
        assert!((r.margin - 0.0).abs() < 1e-12);
        let r1 = Robustness::evaluate(&z, Vec3::new(1.0, 2.0, 1.0));
        assert!((r1.j_t - 2.0 * 5f64.sqrt()).abs() < 1e-12);
        // No push wanted: the nearest wall in the force plane. Anti-parallel columns give
        // x ∈ [−3, 1], y ∈ [−2, 2], τ ∈ [0, 2].
        let cols = [Vec3::x(), -Vec3::x(), Vec3::y(), -Vec3::y(), Vec3::z()];
        let z2 = Zonotope::new(&cols, &[1.0, 3.0, 2.0, 2.0, 2.0]).unwrap();
        let r0 = Robustness::evaluate(&z2, Vec3::new(0.0, 0.0, 1.5));
        assert!((r0.j_t - 1.0).abs() < 1e-12);
        assert!((r0.j_r - 0.5).abs() < 1e-12);
        let scale = RobustnessScale::new(0.5, 4.0).unwrap();
        assert!((r.cost(&scale, 1.0, 1.0) - (-(3.0 / 4.0) - 0.5 / 2.0)).abs() < 1e-12);
        assert!(RobustnessScale::new(0.0, 1.0).is_err());
    }
}
