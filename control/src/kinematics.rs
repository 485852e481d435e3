//! Mecanum-wheel kinematics: robot-frame twist ↔ four wheel speeds, and saturation that keeps
//! the twist direction.
//!
//! Wheel order: **front-left, front-right, rear-left, rear-right** (indices 0–3). Robot frame:
//! x forward (the sensor axis), y left, ω counter-clockwise. A positive wheel speed rolls that
//! wheel forward. Rollers at 45° in the "X" arrangement seen from above (the roller axes of the
//! front-left and rear-right wheels are parallel, pointing front-right): the usual layout, for
//! which a pure `+v_y` (left) spins front-left and rear-right backward.
//!
//! `ω_FL = (v_x − v_y − kω)/r`, `ω_FR = (v_x + v_y + kω)/r`, `ω_RL = (v_x + v_y − kω)/r`,
//! `ω_RR = (v_x − v_y + kω)/r`, with `k = l_x + l_y`.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Planar velocity of a body in its own frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Forward velocity, m/s.
    pub vx: f64,
    /// Leftward velocity, m/s.
    pub vy: f64,
    /// Angular velocity (counter-clockwise), rad/s.
    pub omega: f64,
}

impl Twist {
    /// New twist.
    pub fn new(vx: f64, vy: f64, omega: f64) -> Self {
        Self { vx, vy, omega }
    }

    /// `self · s`.
    pub fn scaled(self, s: f64) -> Self {
        Self::new(self.vx * s, self.vy * s, self.omega * s)
    }

    /// True when all components are finite.
    pub fn is_finite(&self) -> bool {
        self.vx.is_finite() && self.vy.is_finite() && self.omega.is_finite()
    }
}

/// What is wrong with a [`MecanumConfig`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KinematicsError {
    /// A length or the speed limit is not finite and positive.
    #[error("mecanum.{name} = {value} must be finite and > 0")]
    NotPositive {
        /// Field name.
        name: &'static str,
        /// The offending value.
        value: f64,
    },
}

/// Geometry and limits of the Mecanum base.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MecanumConfig {
    /// Wheel radius `r`, m.
    pub wheel_radius: f64,
    /// Half the distance between front and rear axles `l_x`, m.
    pub lx: f64,
    /// Half the distance between left and right wheels `l_y`, m.
    pub ly: f64,
    /// Largest wheel speed magnitude, rad/s.
    pub max_wheel_speed: f64,
}

impl Default for MecanumConfig {
    fn default() -> Self {
        // A small lab robot of radius 0.135 m: 30 mm wheels, ~0.6 m/s top speed.
        Self {
            wheel_radius: 0.03,
            lx: 0.07,
            ly: 0.09,
            max_wheel_speed: 20.0,
        }
    }
}

impl MecanumConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), KinematicsError> {
        for (name, value) in [
            ("wheel_radius", self.wheel_radius),
            ("lx", self.lx),
            ("ly", self.ly),
            ("max_wheel_speed", self.max_wheel_speed),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(KinematicsError::NotPositive { name, value });
            }
        }
        Ok(())
    }
}

/// Mecanum kinematics for a validated configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Mecanum {
    config: MecanumConfig,
}

impl Mecanum {
    /// New kinematics; fails on an invalid configuration.
    pub fn new(config: MecanumConfig) -> Result<Self, KinematicsError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &MecanumConfig {
        &self.config
    }

    /// Inverse kinematics: wheel speeds (rad/s, FL, FR, RL, RR) for a robot-frame twist.
    pub fn inverse(&self, t: Twist) -> [f64; 4] {
        let c = &self.config;
        let k = (c.lx + c.ly) * t.omega;
        let r = c.wheel_radius;
        [
            (t.vx - t.vy - k) / r,
            (t.vx + t.vy + k) / r,
            (t.vx + t.vy - k) / r,
            (t.vx - t.vy + k) / r,
        ]
    }

    /// Forward kinematics: the robot-frame twist produced by wheel speeds (rad/s, FL, FR, RL,
    /// RR); the least-squares inverse of [`Mecanum::inverse`] (exact for consistent speeds).
    pub fn forward(&self, w: &[f64; 4]) -> Twist {
        let c = &self.config;
        let r4 = c.wheel_radius / 4.0;
        Twist {
            vx: r4 * (w[0] + w[1] + w[2] + w[3]),
            vy: r4 * (-w[0] + w[1] + w[2] - w[3]),
            omega: r4 / (c.lx + c.ly) * (-w[0] + w[1] - w[2] + w[3]),
        }
    }

    /// Scales all four speeds by one factor so that none exceeds the limit; keeps the twist
    /// direction. Returns the factor applied (1 when nothing saturated; 0 for non-finite input,
    /// which is then zeroed so a NaN never reaches the motors).
    pub fn saturate(&self, w: &mut [f64; 4]) -> f64 {
        // f64::max would skip a NaN, so test finiteness first.
        if !w.iter().all(|v| v.is_finite()) {
            *w = [0.0; 4];
            return 0.0;
        }
        let peak = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if peak <= self.config.max_wheel_speed {
            return 1.0;
        }
        let s = self.config.max_wheel_speed / peak;
        for v in w.iter_mut() {
            *v *= s;
        }
        s
    }

    /// Inverse kinematics followed by [`Mecanum::saturate`]; returns the speeds and the factor.
    pub fn wheel_speeds(&self, t: Twist) -> ([f64; 4], f64) {
        let mut w = self.inverse(t);
        let s = self.saturate(&mut w);
        (w, s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn mecanum() -> Mecanum {
        Mecanum::new(MecanumConfig::default()).unwrap()
    }

    #[test]
    fn pure_motions_match_the_roller_convention() {
        let m = mecanum();
        let r = m.config().wheel_radius;
        assert_eq!(m.inverse(Twist::new(0.3, 0.0, 0.0)), [0.3 / r; 4]);
        let w = m.inverse(Twist::new(0.0, 0.3, 0.0));
        assert!(w[0] < 0.0 && w[1] > 0.0 && w[2] > 0.0 && w[3] < 0.0);
        let w = m.inverse(Twist::new(0.0, 0.0, 1.0));
        // Turning left: left wheels back, right wheels forward.
        assert!(w[0] < 0.0 && w[2] < 0.0 && w[1] > 0.0 && w[3] > 0.0);
    }

    #[test]
    fn invalid_config_is_rejected() {
        let c = MecanumConfig {
            lx: 0.0,
            ..MecanumConfig::default()
        };
        assert!(matches!(
            Mecanum::new(c),
            Err(KinematicsError::NotPositive { name: "lx", .. })
        ));
    }

    #[test]
    fn nan_is_zeroed() {
        let mut w = [1.0, f64::NAN, 0.0, 0.0];
        assert_eq!(mecanum().saturate(&mut w), 0.0);
        assert_eq!(w, [0.0; 4]);
    }

    proptest! {
        #[test]
        fn forward_inverts_inverse(vx in -2.0..2.0f64, vy in -2.0..2.0f64, om in -5.0..5.0f64) {
            let m = mecanum();
            let t = m.forward(&m.inverse(Twist::new(vx, vy, om)));
            prop_assert!((t.vx - vx).abs() < 1e-12);
            prop_assert!((t.vy - vy).abs() < 1e-12);
            prop_assert!((t.omega - om).abs() < 1e-12);
        }

        #[test]
        fn saturation_keeps_direction(vx in -2.0..2.0f64, vy in -2.0..2.0f64, om in -5.0..5.0f64) {
            let m = mecanum();
            let t = Twist::new(vx, vy, om);
            let (w, s) = m.wheel_speeds(t);
            prop_assert!(s > 0.0 && s <= 1.0);
            prop_assert!(w.iter().all(|v| v.abs() <= m.config().max_wheel_speed * (1.0 + 1e-12)));
            let out = m.forward(&w);
            // The realised twist is the commanded one scaled by s (same direction).
            prop_assert!((out.vx - s * vx).abs() < 1e-9);
            prop_assert!((out.vy - s * vy).abs() < 1e-9);
            prop_assert!((out.omega - s * om).abs() < 1e-9);
            if s < 1.0 {
                let peak = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                prop_assert!((peak - m.config().max_wheel_speed).abs() < 1e-9);
            }
        }
    }
}
