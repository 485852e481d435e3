#![warn(missing_docs)]
//! Scenario files: what is transported (object), by whom (robots), along what (path), and every
//! parameter of the run. A scenario is TOML (`deny_unknown_fields` everywhere) validated on load:
//! [`Scenario::from_toml_str`] / [`Scenario::load`] return a [`ScenarioError`] naming the bad field.
//! That validation ([`Scenario::validate`]) is the only one: `check`, `run` and `launch` all run it.
//! Faults declared in `[[faults]]` become a [`FaultPlan`] ([`Scenario::fault_plan`]).
//!
//! `[object]` and `[floor]` are the world as it is (the simulator's truth: mass, friction, centre
//! of mass, patches of other friction); what the robots are told is apart, in `[object.prior]`
//! ([`Scenario::prior_load`]), and without it they know the shape only.
//!
//! The built-in scenarios (the paper's four experiments, docs/architecture.md §7) are compiled in
//! ([`builtin`]), so the default run needs no file.

pub mod builtin;
pub mod error;
pub mod exact;
pub mod faults;
pub mod fit;
pub mod floor;
mod lab;
pub mod name;
pub mod object;
mod pair;
pub mod path;
mod plausible;
pub mod robots;
mod schema;
pub mod sweep;
mod validate;

pub use error::ScenarioError;
pub use faults::{FaultPlan, FaultSpec, LossAt, LossTime, RobotLoss};
pub use floor::{FloorSpec, ZoneSpec};
pub use lab::Lab;
pub use object::{ObjectSpec, PriorSpec, ShapeSpec};
pub use path::PathSpec;
pub use robots::RobotsSpec;
pub use schema::{ModelMismatch, Scenario};
pub use validate::MIN_ORGANIZER_PERIOD;
