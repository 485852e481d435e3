#![warn(missing_docs)]
//! The typed words that cross crate and process boundaries: what a robot is doing ([`Mode`]) and
//! why it stands still ([`StandstillReason`], its values-free [`StandstillKind`]). The robot's
//! controller, its safety checks, the messages between processes and the run log all say these
//! things with the same types, so that nothing is turned into a number or a string and back on
//! the way; only the wire (`comms::wire`) maps them to LCM's integers, once, and checks what it
//! reads back.
//!
//! Plain `Copy` data with serde and no other dependency, so that every layer may use it.

pub mod mode;
pub mod standstill;

pub use mode::Mode;
pub use standstill::{
    Body, ExternalSource, LoadCellFaultKind, LoopFailure, NoProgress, StandstillKind,
    StandstillReason,
};
