#![warn(missing_docs)]
//! Safety logic for one robot: a watchdog over stale tracking, stale wrench commands and loop
//! overruns; a latched standstill with a typed reason, cleared only explicitly; the contact-force
//! limit; the admissible workspace (the 4 m × 3 m lab); the object's path-error limit.
//!
//! The paper sends a standstill to all agents "if the admissible state space is left or if the
//! object's posture error with respect to the predefined path becomes too large"; peers'
//! standstills come in as [`ExternalSource::Peer`]. Everything here is allocation-free.

pub mod config;
pub mod latch;
pub mod monitor;
pub mod progress;
pub mod reason;
pub mod workspace;

pub use config::{LOAD_CELL_STUCK_AFTER_S, SafetyConfig, SafetyConfigError, WorkspaceConfig};
pub use latch::StandstillLatch;
pub use monitor::{LoadCellHealth, LoopTiming, SafetyInputs, SafetyMonitor, Stamp};
pub use progress::{
    NO_PROGRESS_LIMIT_S, NO_PROGRESS_MIN_ADVANCE_M, NoProgress, ProgressWatch, ProgressWatchError,
};
pub use reason::{
    Body, ExternalSource, LoadCellFaultKind, LoopFailure, StandstillEvent, StandstillKind,
    StandstillReason,
};
pub use workspace::Workspace;
