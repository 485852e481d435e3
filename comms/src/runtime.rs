//! Messages of the running system (beside organization's negotiation messages): robot status,
//! the control logic's desired wrench, and the system-wide standstill.

use crate::robot_id::RobotId;
use serde::{Deserialize, Serialize};
use vocabulary::{Mode, StandstillKind, StandstillReason};

/// A robot's status, broadcast by every robot at the control rate (the paper: "each robot
/// communicates its status in the network").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotStatusMsg {
    /// Robot id.
    pub robot: RobotId,
    /// Robot clock, s.
    pub stamp: f64,
    /// What the robot is doing.
    pub mode: Mode,
    /// Formation the robot works in (its negotiation digest), `None` when it works in none. On
    /// the wire `None` is 0, which no digest is (organization's negotiation never makes it).
    pub formation: Option<u64>,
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
    /// Offset along the edge from the desired contact point, m (0 when not on the object).
    pub lateral_error: f64,
    /// Heading error against the contact frame, rad (0 when not on the object).
    pub orientation_error: f64,
    /// The allocation QP found the softened wrench infeasible.
    pub allocation_infeasible: bool,
    /// Latched standstill, its kind (`None` while none is latched): a `Copy` word, so a status
    /// is built at the control rate without allocating; the values come once, in the
    /// [`StandstillMsg`].
    pub standstill: Option<StandstillKind>,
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
    /// Why, with the values the check saw.
    pub reason: StandstillReason,
}

/// An organizer's hand-over to its robot (organizer and robot may be separate processes): the
/// robot's slot in an agreed formation and the path there. The robot rebuilds the grasp-map
/// columns and its contact point from `positions` and the object's feasible contact set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssignmentMsg {
    /// Robot the assignment is for.
    pub robot: RobotId,
    /// Formation id (negotiation digest).
    pub formation: u64,
    /// This robot's slot, an index into `positions`.
    pub slot: usize,
    /// Contact positions `w ∈ I_e` per slot, m of arc length.
    pub positions: Vec<f64>,
    /// Force limit per slot, N (as many as `positions`).
    pub f_max: Vec<f64>,
    /// Navigation waypoints `[x, y]`, world frame, m.
    pub waypoints: Vec<[f64; 2]>,
    /// The team plan's time zero on the sender's clock, s (0 for a path): the receiver moves it
    /// onto its own clock as it does the header's `sent_at`.
    pub time_zero: f64,
    /// Empty: `waypoints` is a path, driven as fast as the robot may. Otherwise one time per
    /// waypoint, s from `time_zero`, strictly increasing: a timed trajectory.
    pub times: Vec<f64>,
}
