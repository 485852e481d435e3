//! Planar motion helpers shared by the controllers, written once so that every caller rounds
//! the same way.

use geometry::Vec2;

/// `v` shortened to at most `max` long, its direction kept: the one limit on a commanded
/// velocity or force, so that a capped command points where the uncapped one did.
pub(crate) fn saturate_norm(v: Vec2, max: f64) -> Vec2 {
    let n = v.norm();
    if n > max { v * (max / n) } else { v }
}

/// The velocity of a point of a rigid body moving at `linear` and turning at `omega`, `arm`
/// from the body's reference point: what a robot touching the body has to match.
pub(crate) fn point_velocity(linear: Vec2, omega: f64, arm: Vec2) -> Vec2 {
    linear + Vec2::new(-arm.y, arm.x) * omega
}
