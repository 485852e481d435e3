//! Why a robot is at a standstill. The reason's types are the shared vocabulary's
//! (`vocabulary::standstill`), re-exported here where safety's users have always found them;
//! what safety adds is the moment it latched.

use hal::Time;
use serde::{Deserialize, Serialize};

pub use vocabulary::standstill::{
    Body, ExternalSource, LoadCellFaultKind, LoopFailure, StandstillKind, StandstillReason,
};

/// A latched standstill: why and when.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StandstillEvent {
    /// Why.
    pub reason: StandstillReason,
    /// When it tripped.
    pub at: Time,
}
