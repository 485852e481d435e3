//! Messages of the running system (beside organization's negotiation messages): robot status,
//! the control logic's desired wrench, and the system-wide standstill.

use crate::bus::RobotId;
use serde::{Deserialize, Serialize};

/// A robot's status, broadcast by every robot at the control rate (the paper: "each robot
/// communicates its status in the network").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotStatusMsg {
    /// Robot id.
    pub robot: RobotId,
    /// Robot clock, s.
    pub stamp: f64,
    /// Mode code (`control::robot::Mode::code`).
    pub mode: u8,
    /// Formation the robot works in (negotiation digest), 0 = none.
    pub formation: u64,
    /// Debounced contact.
    pub in_contact: bool,
    /// Near its target contact pose.
    pub near_target: bool,
    /// Commanded and measured contact force, N.
    pub f_des: f64,
    /// Measured (tared) contact force, N.
    pub f_meas: f64,
    /// Estimated pose `[x, y, θ]`, world.
    pub pose: [f64; 3],
    /// The allocation QP found the softened wrench infeasible.
    pub allocation_infeasible: bool,
    /// Latched standstill, as text (empty when none).
    pub standstill: String,
}

/// The control logic's desired wrench for the object, with the look-ahead the organizers plan for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesiredWrenchMsg {
    /// Logic clock, s.
    pub stamp: f64,
    /// `[f_x, f_y, τ]` in the object frame S, N and N·m.
    pub f_d: [f64; 3],
    /// Wrenches the path will need next, object frame S.
    pub lookahead: Vec<[f64; 3]>,
    /// Path progress in [0, 1].
    pub progress: f64,
    /// The path is completed.
    pub finished: bool,
}

/// Stop everything (the paper: "a standstill command is sent to all agents").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StandstillMsg {
    /// Who asked.
    pub source: RobotId,
    /// Why.
    pub reason: String,
}
