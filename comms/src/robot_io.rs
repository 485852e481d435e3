//! Messages between the world process (plant and motion capture) and simulated robots: tracking
//! frames, wheel commands and the robot's sensor readings. Plain numbers (times in s) so `comms`
//! needs no HAL types; the binaries convert.

use crate::robot_id::RobotId;
use serde::{Deserialize, Serialize};

/// One robot's pose in a tracking frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackedRobot {
    /// Robot id.
    pub robot: RobotId,
    /// Pose `[x m, y m, θ rad]`, world frame.
    pub pose: [f64; 3],
}

/// One frame of the motion-capture system: the object and every robot seen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackingMsg {
    /// When the cameras measured the frame (not when it arrived), s.
    pub stamp: f64,
    /// Object pose `[x m, y m, θ rad]` (frame S, centre of mass), world; `None` when not seen.
    pub object: Option<[f64; 3]>,
    /// Robots seen in this frame; a robot not seen is absent (at most 64).
    pub robots: Vec<TrackedRobot>,
}

/// Wheel-speed command to a simulated robot's motors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WheelCommandMsg {
    /// Robot the command is for.
    pub robot: RobotId,
    /// Robot clock when commanded, s.
    pub stamp: f64,
    /// Wheel speeds `[FL, FR, RL, RR]`, rad/s.
    pub rad_s: [f64; 4],
}

/// The load cell's verdict on a sample (mirrors `hal::SampleStatus`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceStatus {
    /// A fresh, valid conversion.
    Valid,
    /// The same conversion as last time.
    Stale,
    /// The sensor reports a fault; the value must not be used.
    Fault,
}

impl ForceStatus {
    /// Wire code: 0 valid, 1 stale, 2 fault.
    pub fn code(self) -> u8 {
        match self {
            ForceStatus::Valid => 0,
            ForceStatus::Stale => 1,
            ForceStatus::Fault => 2,
        }
    }

    /// The status of a wire code, `None` for unknown codes.
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(ForceStatus::Valid),
            1 => Some(ForceStatus::Stale),
            2 => Some(ForceStatus::Fault),
            _ => None,
        }
    }
}

/// A simulated robot's sensor readings: wheel encoders and one load-cell sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotSensorsMsg {
    /// Robot the readings belong to.
    pub robot: RobotId,
    /// When the wheel speeds were measured, s.
    pub wheel_stamp: f64,
    /// Measured wheel speeds `[FL, FR, RL, RR]`, rad/s.
    pub wheel_rad_s: [f64; 4],
    /// When the load cell was sampled, s.
    pub force_stamp: f64,
    /// Raw (untared) force along the sensor axis, N; finite unless `force_status` is `Fault`.
    pub force_n: f64,
    /// The sensor's verdict on the sample.
    pub force_status: ForceStatus,
}
