//! The four Mecanum wheel motors with encoder feedback.
//!
//! # Wheel order and sign convention
//!
//! Arrays of four are always `[front-left, front-right, rear-left, rear-right]`
//! ([`WHEEL_FL`], [`WHEEL_FR`], [`WHEEL_RL`], [`WHEEL_RR`]). "Front" is the robot's +x axis, which
//! is the load cell's sensor axis (docs/architecture.md §3); +y points left; angles
//! counter-clockwise.
//!
//! A positive wheel speed (rad/s) turns that wheel so that it alone would drive the robot towards
//! +x. The rollers form an "X" seen from above (standard Mecanum layout: front-left and rear-right
//! rollers at +45° to the axle, front-right and rear-left at −45°), so with wheel radius `r` and
//! half wheel-base `lx` (along x) and half track `ly` (along y) the forward kinematics are
//!
//! ```text
//! v_x = r/4 · ( ω_fl + ω_fr + ω_rl + ω_rr)
//! v_y = r/4 · (−ω_fl + ω_fr + ω_rl − ω_rr)
//! ω_z = r/(4(lx+ly)) · (−ω_fl + ω_fr − ω_rl + ω_rr)
//! ```
//!
//! The kinematics themselves live in `control`; this is the contract both sides rely on.

use crate::{HalError, Time};

/// Index of the front-left wheel.
pub const WHEEL_FL: usize = 0;
/// Index of the front-right wheel.
pub const WHEEL_FR: usize = 1;
/// Index of the rear-left wheel.
pub const WHEEL_RL: usize = 2;
/// Index of the rear-right wheel.
pub const WHEEL_RR: usize = 3;

/// Encoder feedback: the measured wheel speeds and when they were measured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelReading {
    /// Measurement time.
    pub stamp: Time,
    /// Wheel speeds, rad/s, in the documented wheel order and sign convention.
    pub rad_s: [f64; 4],
}

/// Four wheel-speed-controlled motors (the motor controller closes the speed loop).
pub trait Motors {
    /// Commands the four wheel speeds, rad/s, `[FL, FR, RL, RR]`. Implementations reject non-finite
    /// values with [`HalError::InvalidCommand`] and stop instead of passing them on.
    fn set_wheel_speeds(&mut self, rad_s: [f64; 4]) -> Result<(), HalError>;
    /// The latest encoder measurement.
    fn wheel_speeds(&mut self) -> Result<WheelReading, HalError>;
    /// Commands zero speed on all wheels (the standstill command).
    fn stop(&mut self) -> Result<(), HalError>;
}

impl<M: Motors + ?Sized> Motors for &mut M {
    fn set_wheel_speeds(&mut self, rad_s: [f64; 4]) -> Result<(), HalError> {
        (**self).set_wheel_speeds(rad_s)
    }
    fn wheel_speeds(&mut self) -> Result<WheelReading, HalError> {
        (**self).wheel_speeds()
    }
    fn stop(&mut self) -> Result<(), HalError> {
        (**self).stop()
    }
}

impl<M: Motors + ?Sized> Motors for Box<M> {
    fn set_wheel_speeds(&mut self, rad_s: [f64; 4]) -> Result<(), HalError> {
        (**self).set_wheel_speeds(rad_s)
    }
    fn wheel_speeds(&mut self) -> Result<WheelReading, HalError> {
        (**self).wheel_speeds()
    }
    fn stop(&mut self) -> Result<(), HalError> {
        (**self).stop()
    }
}

/// Checks a wheel command for non-finite values; backends call this before touching hardware.
pub fn check_wheel_command(rad_s: &[f64; 4]) -> Result<(), HalError> {
    for (index, &value) in rad_s.iter().enumerate() {
        if !value.is_finite() {
            return Err(HalError::InvalidCommand {
                device: crate::Device::Motors,
                index,
                value,
            });
        }
    }
    Ok(())
}
