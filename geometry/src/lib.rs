#![warn(missing_docs)]
//! Planar geometry for cooperative pushing: poses and frames ([`pose`]), validated polygonal
//! object shapes ([`polygon`]), the paper's box layouts ([`boxes`]), where robots can push
//! ([`contact`]: the feasible set `I_e`), the grasp map ([`grasp`], [`formation`]) and the
//! manipulation space ([`zonotope`], [`robustness`]: membership, margin, `J_t`, `J_r`).
//!
//! Conventions (docs/architecture.md §3): SI units, angles wrapped to (−π, π], vertices
//! counter-clockwise. Contact geometry and wrenches are in the object frame S (centre of mass at
//! the origin). See `docs/geometry.md` for the math and the benchmark figures.

pub mod angle;
pub mod boxes;
pub mod contact;
pub mod formation;
pub mod grasp;
pub mod polygon;
pub mod pose;
pub mod robustness;
pub mod zonotope;

pub use angle::wrap_angle;
pub use contact::{ContactError, ContactParams, ContactPoint, FeasibleSet, Piece};
pub use formation::{Formation, free_distance};
pub use grasp::{
    GraspError, columns_to_matrix, grasp_columns, grasp_columns_into, grasp_map, wrench,
};
pub use polygon::{Polygon, PolygonError};
pub use pose::Pose2;
pub use robustness::{Robustness, RobustnessScale, ScaleError};
pub use zonotope::{
    Exits, FacetPair, MAX_FACET_PAIRS, MAX_GENERATORS, Zonotope, ZonotopeError, ZonotopeRank,
};

/// 2-D vector in metres (or newtons), the workspace-wide planar vector type.
pub type Vec2 = nalgebra::Vector2<f64>;
/// 3-D vector; used for wrenches `[f_x, f_y, τ]` and poses `[x, y, θ]`.
pub type Vec3 = nalgebra::Vector3<f64>;

/// z-component of the planar cross product `a × b`.
#[inline]
pub fn cross2(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}
