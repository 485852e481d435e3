//! How a run ended, as code reads it: the outcome's `reason` is its words for a person, this is
//! what a runner, the loss table or a launcher matches on ([`crate::RunOutcome::end`]).

use serde::{Deserialize, Serialize};
use vocabulary::StandstillReason;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RunEnd {
    /// The object reached the path's end.
    Completed,
    /// A node latched a standstill and the team stopped.
    Standstill {
        /// The node that stopped the team (a robot's id for a robot).
        source: u32,
        /// Why.
        reason: StandstillReason,
    },
    /// The scenario's time limit was reached.
    TimeLimit,
    /// The run was interrupted (SIGINT or SIGTERM): its outputs hold what ran until then.
    Interrupted,
    /// Anything else (the plan ended, a process exited, a recording stops before the end): the
    /// reason's words say what.
    #[default]
    Other,
}

impl RunEnd {
    /// The standstill's reason, if the team stopped on one.
    pub fn standstill(&self) -> Option<&StandstillReason> {
        match self {
            RunEnd::Standstill { reason, .. } => Some(reason),
            _ => None,
        }
    }
}
