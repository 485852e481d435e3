//! Per-robot processes over LCM (feature `lcm`): the world process (plant and motion capture on
//! the wall clock), one robot process (controller, and on one of them the control logic) and
//! one organizer process per robot, and the launcher that starts them, records the traffic and
//! writes the same outputs as `run`. The nodes are those of the in-process run
//! ([`crate::sim_run`]); only their HAL, bus and tracking source differ. See docs/comms.md.

pub mod common;
pub mod hil;
pub mod launch;
pub mod live;
pub mod organizer;
pub mod trust;
pub mod world;

pub use common::ProcessArgs;
