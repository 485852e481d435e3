#![warn(missing_docs)]
//! Organization plug-in: where the robots stand and how they get there.
//!
//! - [`alpso`]: augmented-Lagrangian particle swarm, generic over a constrained problem.
//! - [`assignment`]: exact minimum-cost assignment (Hungarian method).
//! - [`navigation`]: A* on an occupancy grid to the pre-contact poses.
//! - [`negotiation`]: per-robot state machine agreeing on one formation and one assignment.
//!
//! Layering: depends on `geometry` and `comms` (the lower layer); see docs/organization.md.

pub mod alpso;
pub mod assignment;
