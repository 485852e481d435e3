#![warn(missing_docs)]
//! Onboard control: force allocation QP ([`allocation`]), hybrid position/force controller
//! ([`hybrid`]), Mecanum kinematics ([`kinematics`]), the approach phase ([`approach`]: MPC with
//! its structured solver and clarabel reference, its periodic task and the lock-free link to the
//! controller, the cautious approach), the control logic with the desired-wrench law
//! ([`logic`]), the robot runtime ([`robot`]) and the scheduled executor.
//!
//! Conventions (docs/architecture.md §3): SI units, angles wrapped to (−π, π]; frames world `W`,
//! object `S`, robot `i`, contact `c`.

pub mod allocation;
pub mod approach;
pub mod capacity;
pub mod friction;
pub mod hybrid;
pub mod kinematics;
pub mod load_estimate;
pub mod logic;
mod planar;
pub mod robot;
