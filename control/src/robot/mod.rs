//! One robot's onboard runtime: the mode machine ([`mode`]), what organization assigns
//! ([`assignment`]), the configuration ([`config`]), the switch between the approach MPC and the
//! controller's own navigation law ([`mpc_switch`]) and the controller that runs it all at
//! 100 Hz on a HAL ([`controller`]).

pub mod assignment;
pub mod config;
pub mod controller;
mod last_allocation;
pub mod mode;
pub mod mpc_switch;
mod targets;

pub use assignment::{Assignment, MAX_WAYPOINTS, Schedule, reached_by_sliding, sample_trajectory};
pub use config::{ModeConfig, RobotConfig, RobotConfigError};
pub use controller::{RobotController, RobotStatus, TickReport};
pub use mode::{Mode, ModeInputs, ModeMachine, Transition, TransitionReason};
pub use mpc_switch::{ApproachEvent, MpcUsage, Unusable};
