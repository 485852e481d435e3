//! Planar geometry for cooperative pushing: poses and frames ([`pose`]), validated polygonal
//! object shapes ([`polygon`]), the paper's box layouts ([`boxes`]).
//!
//! Conventions (DESIGN.md §3): SI units, angles wrapped to (−π, π], vertices counter-clockwise.

pub mod angle;
pub mod boxes;
pub mod polygon;
pub mod pose;

pub use angle::wrap_angle;
pub use polygon::{Polygon, PolygonError};
pub use pose::Pose2;

/// 2-D vector in metres (or newtons), the workspace-wide planar vector type.
pub type Vec2 = nalgebra::Vector2<f64>;
/// 3-D vector; used for wrenches `[f_x, f_y, τ]` and poses `[x, y, θ]`.
pub type Vec3 = nalgebra::Vector3<f64>;

/// z-component of the planar cross product `a × b`.
#[inline]
pub fn cross2(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}
