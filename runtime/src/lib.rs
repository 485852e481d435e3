//! The runtime of cotransport (docs/architecture.md §5, docs/runtime.md): the executor that runs
//! one plan of periodic tasks, its two drivers — simulated time (deterministic, what
//! `cotransport run` steps) and real time (SCHED_FIFO, locked memory, absolute deadlines, what the
//! robot binary runs) — and the nodes the plan's tasks step: robot, organizer and control logic,
//! with the topic table they talk over.
//!
//! Layering: above the libraries (control, organization, comms, safety, estimation, hal), below
//! the binaries. Nothing here links the simulator or the report code.

#![warn(missing_docs)]

pub mod channels;
pub mod executor;
pub mod hil;
pub mod histogram;
#[cfg(feature = "lcm")]
pub mod lcm;
pub mod nodes;
pub mod obstruction;
pub mod plan;
pub mod rt;
pub mod search_backoff;
pub mod team;
pub mod unpushable;
pub mod view;
