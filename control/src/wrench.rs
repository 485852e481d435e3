//! Desired wrench from the path (DESIGN.md §4, paper §5): proportional to the object's deviation
//! from a reference pose, upper-bounded, expressed in the object frame S:
//!
//! `f_t,des = sat_F(K_t (p_ref − p_obj) + f_ff t̂)`, `τ_des = sat_T(K_τ wrap(θ_ref − θ_obj))`.
//!
//! `sat_F` scales the force vector to norm ≤ F (direction kept); `sat_T` clamps. The optional
//! feed-forward `f_ff t̂` along the path tangent at the reference supplies the push that sliding
//! friction needs (≈ μ m g) without a standing position error; it is off by default (0 N) because
//! with pushing-only robots an overestimate accelerates the object past the reference. The
//! reference pose comes from path-progress tracking (estimation); this module is the pure law.
//! [`crate::logic`] wraps the same law with a carrot reference and velocity damping.

use geometry::{Pose2, Vec2, Vec3, wrap_angle};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What is wrong with a [`WrenchConfig`].
#[derive(Debug, Clone, PartialEq, Error)]
#[error("wrench.{name} = {value} must be finite and ≥ 0")]
pub struct WrenchConfigError {
    /// Field name.
    pub name: &'static str,
    /// The offending value.
    pub value: f64,
}

/// Gains and bounds of the desired-wrench law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WrenchConfig {
    /// Translational gain `K_t`, N/m.
    pub k_t: f64,
    /// Rotational gain `K_τ`, N·m/rad.
    pub k_tau: f64,
    /// Bound of `‖f_t,des‖`, N.
    pub max_force: f64,
    /// Bound of `|τ_des|`, N·m.
    pub max_torque: f64,
    /// Feed-forward force along the path tangent, N (0 = off).
    pub tangent_feedforward: f64,
}

impl Default for WrenchConfig {
    fn default() -> Self {
        // 60 N/m: 5 cm of lag asks for 3 N; bounds below what 3–5 robots of 5 N can exert.
        Self {
            k_t: 60.0,
            k_tau: 2.0,
            max_force: 6.0,
            max_torque: 0.6,
            tangent_feedforward: 0.0,
        }
    }
}

impl WrenchConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), WrenchConfigError> {
        for (name, value) in [
            ("k_t", self.k_t),
            ("k_tau", self.k_tau),
            ("max_force", self.max_force),
            ("max_torque", self.max_torque),
            ("tangent_feedforward", self.tangent_feedforward),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(WrenchConfigError { name, value });
            }
        }
        Ok(())
    }
}

/// Desired wrench `[f_x, f_y, τ]` in S (N, N, N·m) steering `object_w` to `reference_w`.
///
/// `tangent_w` is the path's unit tangent at the reference (world), used only for the
/// feed-forward; pass `None` (or set `tangent_feedforward = 0`) to omit it. Non-finite inputs
/// give a zero wrench (the robots then only hold their preload; safety handles stale inputs).
pub fn desired_wrench(
    config: &WrenchConfig,
    object_w: &Pose2,
    reference_w: &Pose2,
    tangent_w: Option<Vec2>,
) -> Vec3 {
    if !(object_w.is_finite() && reference_w.is_finite()) {
        return Vec3::zeros();
    }
    let mut f_w = (reference_w.position() - object_w.position()) * config.k_t;
    if let Some(t) = tangent_w {
        let n = t.norm();
        if n.is_finite() && n > 0.0 {
            f_w += t * (config.tangent_feedforward / n);
        }
    }
    let norm = f_w.norm();
    if norm > config.max_force {
        f_w *= config.max_force / norm;
    }
    let tau = (config.k_tau * wrap_angle(reference_w.theta - object_w.theta))
        .clamp(-config.max_torque, config.max_torque);
    let f_s = object_w.rotate_inv(f_w);
    Vec3::new(f_s.x, f_s.y, tau)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn on_reference_gives_zero() {
        let p = Pose2::new(1.0, 2.0, 0.3);
        assert_eq!(
            desired_wrench(&WrenchConfig::default(), &p, &p, None),
            Vec3::zeros()
        );
    }

    #[test]
    fn force_is_expressed_in_the_object_frame() {
        let cfg = WrenchConfig::default();
        // Object turned by +90°: world +x is the object's −y.
        let obj = Pose2::new(0.0, 0.0, FRAC_PI_2);
        let reference = Pose2::new(0.02, 0.0, FRAC_PI_2);
        let w = desired_wrench(&cfg, &obj, &reference, None);
        assert!(w.x.abs() < 1e-12 && (w.y + 1.2).abs() < 1e-12 && w.z == 0.0);
    }

    #[test]
    fn saturation_keeps_direction() {
        let cfg = WrenchConfig::default();
        let w = desired_wrench(&cfg, &Pose2::identity(), &Pose2::new(3.0, 4.0, 0.0), None);
        assert!((Vec2::new(w.x, w.y).norm() - cfg.max_force).abs() < 1e-12);
        assert!((w.y / w.x - 4.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn torque_wraps_the_short_way_and_saturates() {
        let cfg = WrenchConfig::default();
        let w = desired_wrench(
            &cfg,
            &Pose2::new(0.0, 0.0, 3.0),
            &Pose2::new(0.0, 0.0, -3.0),
            None,
        );
        // −3 − 3 = −6 rad wraps to +0.283 rad: a small positive torque.
        let expected = cfg.k_tau * wrap_angle(-6.0);
        assert!(expected > 0.0 && (w.z - expected).abs() < 1e-12);
        let w = desired_wrench(&cfg, &Pose2::identity(), &Pose2::new(0.0, 0.0, 2.0), None);
        assert_eq!(w.z, cfg.max_torque);
    }

    #[test]
    fn tangent_feedforward_adds_along_tangent() {
        let cfg = WrenchConfig {
            tangent_feedforward: 0.5,
            ..WrenchConfig::default()
        };
        let p = Pose2::identity();
        let w = desired_wrench(&cfg, &p, &p, Some(Vec2::new(0.0, 2.0)));
        assert!(w.x.abs() < 1e-12 && (w.y - 0.5).abs() < 1e-12);
    }

    #[test]
    fn invalid_config_and_inputs() {
        let cfg = WrenchConfig {
            k_t: -1.0,
            ..WrenchConfig::default()
        };
        assert_eq!(cfg.validate().unwrap_err().name, "k_t");
        let bad = Pose2 {
            x: f64::NAN,
            y: 0.0,
            theta: 0.0,
        };
        let w = desired_wrench(&WrenchConfig::default(), &bad, &Pose2::identity(), None);
        assert_eq!(w, Vec3::zeros());
    }
}
