//! Planar rigid-body pose `(x, y, θ)` and frame transforms.

use crate::{Vec2, Vec3, wrap_angle};
use serde::{Deserialize, Serialize};

/// Pose of a frame `B` in a frame `A`: position of B's origin in A and B's orientation in A.
///
/// `pose.transform_point(p_b)` maps a point given in B into A.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// x of the origin, m.
    pub x: f64,
    /// y of the origin, m.
    pub y: f64,
    /// Orientation, rad, wrapped to (−π, π].
    pub theta: f64,
}

impl Pose2 {
    /// New pose; the angle is wrapped.
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Self {
            x,
            y,
            theta: wrap_angle(theta),
        }
    }

    /// The identity pose.
    pub fn identity() -> Self {
        Self::default()
    }

    /// Position of the origin.
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// `[x, y, θ]`.
    pub fn to_vec3(&self) -> Vec3 {
        Vec3::new(self.x, self.y, self.theta)
    }

    /// Rotates a vector from B into A.
    #[inline]
    pub fn rotate(&self, v_b: Vec2) -> Vec2 {
        let (s, c) = self.theta.sin_cos();
        Vec2::new(c * v_b.x - s * v_b.y, s * v_b.x + c * v_b.y)
    }

    /// Rotates a vector from A into B.
    #[inline]
    pub fn rotate_inv(&self, v_a: Vec2) -> Vec2 {
        let (s, c) = self.theta.sin_cos();
        Vec2::new(c * v_a.x + s * v_a.y, -s * v_a.x + c * v_a.y)
    }

    /// Maps a point given in B into A.
    #[inline]
    pub fn transform_point(&self, p_b: Vec2) -> Vec2 {
        self.rotate(p_b) + self.position()
    }

    /// Maps a point given in A into B.
    #[inline]
    pub fn inverse_transform_point(&self, p_a: Vec2) -> Vec2 {
        self.rotate_inv(p_a - self.position())
    }

    /// Composition: `self ∘ other` is the pose of C in A when `self` is B in A and `other` C in B.
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let p = self.transform_point(other.position());
        Pose2::new(p.x, p.y, self.theta + other.theta)
    }

    /// Inverse: the pose of A in B.
    pub fn inverse(&self) -> Pose2 {
        let p = self.rotate_inv(-self.position());
        Pose2::new(p.x, p.y, -self.theta)
    }

    /// The pose of `other` expressed in `self` (both given in the same frame).
    pub fn relative(&self, other: &Pose2) -> Pose2 {
        self.inverse().compose(other)
    }

    /// True when all three components are finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn inverse_undoes_transform(x in -5.0..5.0f64, y in -5.0..5.0f64, t in -4.0..4.0f64,
                                    px in -2.0..2.0f64, py in -2.0..2.0f64) {
            let pose = Pose2::new(x, y, t);
            let p = Vec2::new(px, py);
            let back = pose.inverse_transform_point(pose.transform_point(p));
            prop_assert!((back - p).norm() < 1e-12);
            let id = pose.compose(&pose.inverse());
            prop_assert!(id.position().norm() < 1e-12 && id.theta.abs() < 1e-12);
        }
    }

    #[test]
    fn rotation_by_quarter_turn() {
        let pose = Pose2::new(1.0, 0.0, std::f64::consts::FRAC_PI_2);
        let p = pose.transform_point(Vec2::new(1.0, 0.0));
        assert!((p - Vec2::new(1.0, 1.0)).norm() < 1e-12);
    }
}
