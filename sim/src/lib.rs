#![warn(missing_docs)]
//! Planar physics simulator: stick-slip friction on a polygon, Mecanum robots, compliant force
//! sensors, tracking, the sim HAL backend.
//!
//! - [`Plant`]: the physics (1 kHz): object with Coulomb friction and true stiction solved by
//!   projected Gauss–Seidel on support-point impulses, robots with wheel lag, saturation and
//!   traction limit, compliant sensor tips, non-penetrating discs.
//! - [`SimParams`]: every parameter, serde-loadable, defaults from DESIGN.md §6.
//!
//! See `docs/sim.md` for the model, its validation and how to use the sim HAL.

pub mod contact;
pub mod mecanum;
pub mod params;
pub mod plant;
mod solver;
pub mod support;

pub use mecanum::MecanumGeometry;
pub use params::{SimError, SimParams};
pub use plant::{ExternalLoad, ObjectState, Plant, RobotState};
