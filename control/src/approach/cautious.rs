//! The cautious approach (paper §4, MPC off): a slow constant speed along the contact normal,
//! lateral offset and orientation held by P control, until the load cell reports contact.

use super::ApproachError;
use crate::kinematics::Twist;
use geometry::{Pose2, Vec2, wrap_angle};
use serde::{Deserialize, Serialize};

/// Configuration of the cautious approach (MPC off).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CautiousApproachConfig {
    /// Constant speed along the contact normal, m/s (small, so the impact force stays low).
    pub speed: f64,
    /// Proportional gain holding the lateral offset at zero, 1/s.
    pub lateral_gain: f64,
    /// Proportional gain holding the orientation, 1/s.
    pub orientation_gain: f64,
    /// Give up when the robot centre is this far past its expected contact position without
    /// contact (the object is not where it was thought to be), m.
    pub overshoot: f64,
    /// Robot centre to sensor tip, m (expected contact when the tip reaches the contact point).
    pub tip_offset: f64,
}

impl Default for CautiousApproachConfig {
    fn default() -> Self {
        Self {
            speed: 0.03,
            lateral_gain: 2.0,
            orientation_gain: 3.0,
            overshoot: 0.03,
            tip_offset: 0.15,
        }
    }
}

impl CautiousApproachConfig {
    /// Checks every field (all finite and > 0).
    pub fn validate(&self) -> Result<(), ApproachError> {
        for (name, value) in [
            ("speed", self.speed),
            ("lateral_gain", self.lateral_gain),
            ("orientation_gain", self.orientation_gain),
            ("overshoot", self.overshoot),
            ("tip_offset", self.tip_offset),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ApproachError::InvalidConfig {
                    name,
                    value,
                    expected: "> 0",
                });
            }
        }
        Ok(())
    }
}

/// What the cautious approach is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CautiousStatus {
    /// Creeping towards the object.
    Approaching,
    /// The load cell reports contact: stop (the mode machine switches to Contact).
    InContact,
    /// Past the expected contact by more than `overshoot` without contact: stop and re-plan.
    Overshot,
}

/// The cautious approach law: slow constant speed along the contact normal, lateral offset and
/// orientation held by P control, until contact.
#[derive(Debug, Clone, PartialEq)]
pub struct CautiousApproach {
    config: CautiousApproachConfig,
}

impl CautiousApproach {
    /// New law; fails on an invalid configuration.
    pub fn new(config: CautiousApproachConfig) -> Result<Self, ApproachError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// Robot-frame twist and status. `contact_w` is the desired contact frame (x = inner normal),
    /// `in_contact` the debounced contact flag from estimation.
    pub fn command(
        &self,
        robot_w: &Pose2,
        contact_w: &Pose2,
        in_contact: bool,
    ) -> Result<(Twist, CautiousStatus), ApproachError> {
        if !robot_w.is_finite() || !contact_w.is_finite() {
            return Err(ApproachError::NonFiniteInput("pose"));
        }
        if in_contact {
            return Ok((Twist::default(), CautiousStatus::InContact));
        }
        let c = &self.config;
        let rel = contact_w.inverse_transform_point(robot_w.position());
        // Expected centre position at contact: tip_offset behind the contact point.
        if rel.x + c.tip_offset > c.overshoot {
            return Ok((Twist::default(), CautiousStatus::Overshot));
        }
        let v_c = Vec2::new(c.speed, -c.lateral_gain * rel.y);
        let v_r = robot_w.rotate_inv(contact_w.rotate(v_c));
        let omega = -c.orientation_gain * wrap_angle(robot_w.theta - contact_w.theta);
        Ok((Twist::new(v_r.x, v_r.y, omega), CautiousStatus::Approaching))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cautious_approach_creeps_along_normal_until_contact() {
        let law = CautiousApproach::new(CautiousApproachConfig::default()).unwrap();
        // Contact frame facing −y (inner normal points to −y), robot slightly off and rotated.
        let contact = Pose2::new(1.0, 1.0, -std::f64::consts::FRAC_PI_2);
        let mut robot = Pose2::new(1.02, 1.25, -std::f64::consts::FRAC_PI_2 + 0.1);
        let dt = 0.01;
        let mut steps = 0;
        loop {
            let tip = robot.transform_point(Vec2::new(0.15, 0.0));
            let in_contact = tip.y <= 1.0;
            let (t, status) = law.command(&robot, &contact, in_contact).unwrap();
            if status == CautiousStatus::InContact {
                break;
            }
            assert_eq!(status, CautiousStatus::Approaching);
            // The speed along the normal is the set constant.
            let v_w = robot.rotate(Vec2::new(t.vx, t.vy));
            assert!((contact.rotate_inv(v_w).x - 0.03).abs() < 1e-12);
            robot = Pose2::new(
                robot.x + v_w.x * dt,
                robot.y + v_w.y * dt,
                robot.theta + t.omega * dt,
            );
            steps += 1;
            assert!(steps < 10_000);
        }
        assert!(
            (robot.x - 1.0).abs() < 0.005,
            "lateral offset {}",
            robot.x - 1.0
        );
        assert!(wrap_angle(robot.theta + std::f64::consts::FRAC_PI_2).abs() < 0.01);
    }

    #[test]
    fn cautious_approach_stops_when_overshooting() {
        let law = CautiousApproach::new(CautiousApproachConfig::default()).unwrap();
        let contact = Pose2::new(1.0, 0.0, 0.0);
        let robot = Pose2::new(1.0, 0.0, 0.0); // centre at the contact point, no contact seen
        let (t, s) = law.command(&robot, &contact, false).unwrap();
        assert_eq!(s, CautiousStatus::Overshot);
        assert_eq!(t, Twist::default());
    }
}
