#![warn(missing_docs)]
//! Planar physics simulator: stick-slip friction on a polygon, Mecanum robots, compliant force
//! sensors, tracking, the sim HAL backend.
//!
//! - [`Plant`]: the physics (1 kHz): object with Coulomb friction and true stiction solved by
//!   projected Gauss–Seidel on support-point impulses, robots with wheel lag, saturation and
//!   traction limit, compliant sensor tips, non-penetrating discs.
//! - [`SimParams`]: every parameter, serde-loadable, defaults from docs/architecture.md §6; with
//!   the floor's patches of other friction ([`FloorZone`]) and the object's centre of mass off
//!   its footprint's centroid ([`pressure`]: the linear floor pressure that carries it).
//! - [`SimWorld`]: plant + load cells (100 Hz, offset, noise) + tracking (50 Hz, noise, latency,
//!   dropouts) + the simulated clock, in lockstep.
//! - [`faults`]: tracking dropouts and load-cell faults scheduled on the simulated clock
//!   ([`SimWorld::set_sensor_faults`]).
//! - [`SimRobot`]: one robot's `hal` backend (Motors, LoadCell, Tracking, Clock) on a
//!   [`SharedWorld`].
//!
//! See `docs/sim.md` for the model, its validation and how to use the sim HAL.

pub mod contact;
pub use sim_params::faults;
mod floor;
pub mod hal_backend;
pub mod load_cell;
pub mod mecanum;
pub mod params;
pub mod plant;
pub mod pressure;
mod slide;
mod solver;
pub mod support;
pub mod tracking;
pub mod world;

pub use faults::{
    LoadCellFault, LoadCellFaultMode, SensorFaults, TimeWindow, TrackedBodies, TrackingDropout,
};
pub use hal::TrackingFrame;
pub use hal_backend::{SharedWorld, SimRobot};
pub use mecanum::MecanumGeometry;
pub use params::{SimError, SimParams};
pub use plant::{ExternalLoad, ObjectState, Plant, RobotBody, SupportState};
pub use sim_params::FloorZone;
pub use tracking::TrackingModel;
pub use world::SimWorld;
