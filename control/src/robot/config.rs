//! Configuration of one robot's onboard runtime.

use crate::allocation::AllocationConfig;
use crate::approach::ApproachTaskConfig;
use crate::hybrid::HybridConfig;
use crate::kinematics::MecanumConfig;
use estimation::{ContactConfig, ForceFilterConfig, PoseFilterConfig};
use safety::SafetyConfig;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Behaviour in the modes other than Push (approach, waiting, backing off, navigating).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModeConfig {
    /// Distance of the pre-contact pose from the contact pose along the outward normal, m.
    pub standoff: f64,
    /// Pre-contact pose reached within this distance, m: the neighbourhood in which the
    /// approach MPC switches off and the cautious approach starts (Navigate → Approach).
    pub pre_contact_tolerance: f64,
    /// … and within this heading error, rad.
    pub pre_contact_heading_tolerance: f64,
    /// Speed of the cautious approach along the contact normal, m/s.
    pub approach_speed: f64,
    /// How far before the expected contact the cautious approach creeps at `approach_speed`,
    /// m; farther out (the rest of the stand-off, and whatever a robot handed over short of the
    /// pre-contact pose still lacks) it closes at `navigate_gain` first. Caution is for where
    /// the contact may be, not for the whole stand-off: 2 cm is ten times the spread of the
    /// tracked relative pose (docs/control.md §4, *The cautious approach*).
    pub approach_caution: f64,
    /// Lateral (along the edge) gain while approaching and navigating the last stretch, 1/s.
    pub approach_lateral_gain: f64,
    /// Heading gain while approaching and navigating, 1/s.
    pub heading_gain: f64,
    /// Force held while waiting in Contact, and the floor of the commanded force in Push (so a
    /// robot the QP leaves idle stays on the object), N — for an object identified lighter than
    /// `allocation.nominal_load_n`, scaled down with it to no less than the contact test sees
    /// (`RobotController::preload`).
    pub preload: f64,
    /// "Near target": lateral offset along the edge below this, m …
    pub near_target_lateral: f64,
    /// … and heading error below this, rad.
    pub near_target_heading: f64,
    /// Speed of backing off the object before navigating elsewhere, m/s.
    pub backoff_speed: f64,
    /// Reorganize gives up backing off after this long and navigates from where it is, s.
    pub backoff_timeout: f64,
    /// Position gain of the navigation follower, 1/s.
    pub navigate_gain: f64,
    /// Speed limit while navigating, m/s.
    pub navigate_max_speed: f64,
    /// Turn-rate limit while navigating, rad/s.
    pub navigate_max_turn_rate: f64,
    /// A waypoint counts as passed within this distance, m.
    pub waypoint_tolerance: f64,
    /// While navigating, do not drive towards a teammate closer than this centre distance (two
    /// robot radii and a little; towards one standing still, less where the robot's own goal
    /// is closer to it; towards a navigating one, at least this less 5 mm), m.
    pub obstacle_clearance: f64,
    /// While navigating, the speed towards a teammate is at most this rate times the distance
    /// left to the guard (`obstacle_clearance`): a barrier, so the robot slows as it nears the
    /// guard and its wheels' lag does not carry it past, 1/s. At 3/s robots passing a braked
    /// teammate near the guard slowed enough to cost three robots round a lost one 10 of 60
    /// completions (rect-square, robot 2 lost); at 10/s the 50 ms wheel lag still leaves them
    /// short of the guard, not past it.
    pub give_way_rate: f64,
    /// A new contact position on the same edge closer than this to the current one is reached
    /// by sliding along the edge, without releasing the object, m.
    pub slide_tolerance: f64,
    /// Tracking is watched by safety only after this long from the first tick, s (lets the
    /// first tracking frames arrive).
    pub startup_grace: f64,
    /// Tracking of the robot or the object older than this holds the robot (wheels stopped,
    /// nothing latched): a short dropout is waited out; safety latches a standstill only at
    /// `safety.tracking_max_age_s`, s.
    pub tracking_hold_s: f64,
}

impl Default for ModeConfig {
    fn default() -> Self {
        Self {
            standoff: 0.05,
            pre_contact_tolerance: 0.01,
            pre_contact_heading_tolerance: 3f64.to_radians(),
            // The sensor's damping turns the approach speed into an impact force (20 N·s/m ×
            // 0.03 m/s = 0.6 N bounced a light object away); 0.015 m/s touches at 0.3 N.
            approach_speed: 0.015,
            approach_caution: 0.02,
            approach_lateral_gain: 2.0,
            heading_gain: 3.0,
            preload: 0.2,
            near_target_lateral: 0.03,
            near_target_heading: 5f64.to_radians(),
            backoff_speed: 0.08,
            backoff_timeout: 3.0,
            navigate_gain: 2.0,
            navigate_max_speed: 0.25,
            navigate_max_turn_rate: 1.0,
            waypoint_tolerance: 0.015,
            obstacle_clearance: 0.29,
            give_way_rate: 10.0,
            slide_tolerance: 0.06,
            startup_grace: 1.0,
            tracking_hold_s: 0.15,
        }
    }
}

/// Everything one robot's onboard runtime needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// Mode behaviour.
    pub modes: ModeConfig,
    /// Hybrid position/force controller gains.
    pub hybrid: HybridConfig,
    /// Mecanum geometry and wheel limits.
    pub mecanum: MecanumConfig,
    /// Force-allocation QP weights and softening.
    pub allocation: AllocationConfig,
    /// Load-cell tare and filter.
    pub force_filter: ForceFilterConfig,
    /// Contact detection thresholds.
    pub contact: ContactConfig,
    /// Pose filter for the robot's own pose.
    pub robot_filter: PoseFilterConfig,
    /// Pose filter for the object's pose.
    pub object_filter: PoseFilterConfig,
    /// Watchdog and limits.
    pub safety: SafetyConfig,
    /// The approach MPC task (its limits within the navigation limits of `modes`).
    pub approach: ApproachTaskConfig,
}

impl Default for RobotConfig {
    fn default() -> Self {
        // Robots accelerate at several m/s² when they start and stop; the filter's process noise
        // must allow that or it gates real measurements as outliers. The object moves in
        // stick-slip, which is gentler but still abrupt.
        let robot_filter = PoseFilterConfig {
            accel_intensity: 2.0,
            angular_accel_intensity: 8.0,
            ..PoseFilterConfig::default()
        };
        let object_filter = PoseFilterConfig {
            accel_intensity: 0.2,
            angular_accel_intensity: 1.0,
            ..PoseFilterConfig::default()
        };
        // Two lost tracking frames in a row (40 ms) plus latency must not stop a robot; the
        // paper's standstill is for a tracking system that has gone away.
        let safety = SafetyConfig {
            ..SafetyConfig::default()
        };
        // The object's velocity is fed forward, so the force loop must be stiff enough to pull
        // the robot back when the measured force exceeds the desired one; otherwise a robot
        // following a sliding object keeps it sliding. 0.02 m/s per N against a ~1000 N/m
        // sensor is a loop gain of ~20 /s, well inside the 50 ms wheel lag's phase margin.
        let hybrid = HybridConfig {
            force_kp: 0.02,
            force_ki: 0.02,
            ..HybridConfig::default()
        };
        // A sliding light object briefly leaves the sensor; only a separation of 200 ms is a
        // lost contact (every loss drops the whole team out of Push).
        // The force held while waiting for the team (0.2 N) must stay well inside the friction
        // limit of a light object (a 360 g L turns under a 0.5 N push at its end), so contact is
        // declared at 0.15 N and lost below 0.05 N (2.5 σ of the sensor noise, for 200 ms).
        let contact = ContactConfig {
            on_threshold_n: 0.15,
            off_threshold_n: 0.05,
            off_count: 20,
            ..ContactConfig::default()
        };
        Self {
            modes: ModeConfig::default(),
            hybrid,
            mecanum: MecanumConfig::default(),
            allocation: AllocationConfig::default(),
            force_filter: ForceFilterConfig::default(),
            contact,
            robot_filter,
            object_filter,
            safety,
            approach: ApproachTaskConfig::default(),
        }
    }
}

impl RobotConfig {
    /// Checks the approach task's configuration against the navigation limits: the MPC drives
    /// where the fallback law drove, so no faster and no quicker to turn.
    pub fn validate_approach(&self) -> Result<(), RobotConfigError> {
        self.approach
            .validate()
            .map_err(|e| RobotConfigError(e.to_string()))?;
        let (mpc, m) = (&self.approach.mpc, &self.modes);
        if mpc.max_speed > m.navigate_max_speed {
            return Err(RobotConfigError(format!(
                "approach.mpc.max_speed = {} exceeds modes.navigate_max_speed = {}",
                mpc.max_speed, m.navigate_max_speed
            )));
        }
        if mpc.max_angular_speed > m.navigate_max_turn_rate {
            return Err(RobotConfigError(format!(
                "approach.mpc.max_angular_speed = {} exceeds modes.navigate_max_turn_rate = {}",
                mpc.max_angular_speed, m.navigate_max_turn_rate
            )));
        }
        Ok(())
    }
}

/// A robot configuration value is invalid.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("invalid robot configuration: {0}")]
pub struct RobotConfigError(pub String);

impl ModeConfig {
    /// Checks every field is finite and positive.
    pub fn validate(&self) -> Result<(), RobotConfigError> {
        let fields = [
            ("standoff", self.standoff),
            ("pre_contact_tolerance", self.pre_contact_tolerance),
            (
                "pre_contact_heading_tolerance",
                self.pre_contact_heading_tolerance,
            ),
            ("approach_speed", self.approach_speed),
            ("approach_caution", self.approach_caution),
            ("approach_lateral_gain", self.approach_lateral_gain),
            ("heading_gain", self.heading_gain),
            ("preload", self.preload),
            ("near_target_lateral", self.near_target_lateral),
            ("near_target_heading", self.near_target_heading),
            ("backoff_speed", self.backoff_speed),
            ("backoff_timeout", self.backoff_timeout),
            ("navigate_gain", self.navigate_gain),
            ("navigate_max_speed", self.navigate_max_speed),
            ("waypoint_tolerance", self.waypoint_tolerance),
            ("obstacle_clearance", self.obstacle_clearance),
            ("give_way_rate", self.give_way_rate),
            ("navigate_max_turn_rate", self.navigate_max_turn_rate),
            ("startup_grace", self.startup_grace),
            ("tracking_hold_s", self.tracking_hold_s),
            ("slide_tolerance", self.slide_tolerance),
        ];
        for (name, v) in fields {
            if !(v.is_finite() && v > 0.0) {
                return Err(RobotConfigError(format!(
                    "modes.{name} = {v} must be finite and > 0"
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_approach_mpc_may_not_drive_faster_or_turn_quicker_than_navigation_allows() {
        let mut c = RobotConfig::default();
        assert_eq!(c.validate_approach(), Ok(()));
        c.modes.navigate_max_speed = 0.2;
        let e = c.validate_approach().unwrap_err();
        assert!(e.0.contains("approach.mpc.max_speed"), "{e}");
        c.approach.mpc.max_speed = 0.2;
        c.approach.reference_speed = 0.15;
        assert_eq!(c.validate_approach(), Ok(()));
        c.modes.navigate_max_turn_rate = 0.5;
        assert!(
            c.validate_approach()
                .unwrap_err()
                .0
                .contains("max_angular_speed")
        );
        c.modes.navigate_max_turn_rate = 1.0;
        c.approach.mpc.dt = f64::NAN;
        assert!(c.validate_approach().is_err(), "NaN refused");
    }
}
