//! One robot's hardware as one value.
//!
//! Two forms, use whichever fits:
//! - the struct [`Hal`] with public fields, so a controller can borrow the motors mutably while it
//!   reads the load cell (disjoint field borrows), and a backend can mix parts (simulated motors,
//!   real load cell …);
//! - the trait [`RobotHal`], implemented by anything that is all four at once (blanket impl), for
//!   code that just wants `&mut impl RobotHal`. [`Hal`] implements it by delegation.

use crate::{
    Clock, ForceSample, HalError, LoadCell, Motors, Time, Tracking, TrackingSample, WheelReading,
};

/// Anything that is motors, load cell, tracking and clock of one robot.
pub trait RobotHal: Motors + LoadCell + Tracking + Clock {}

impl<X: Motors + LoadCell + Tracking + Clock + ?Sized> RobotHal for X {}

/// The four parts of one robot's hardware.
#[derive(Debug, Clone, Default)]
pub struct Hal<M, L, T, C> {
    /// Wheel motors and encoders.
    pub motors: M,
    /// Load cell.
    pub load_cell: L,
    /// Tracking feed.
    pub tracking: T,
    /// Time source.
    pub clock: C,
}

impl<M, L, T, C> Hal<M, L, T, C> {
    /// Bundles the four parts.
    pub fn new(motors: M, load_cell: L, tracking: T, clock: C) -> Self {
        Self {
            motors,
            load_cell,
            tracking,
            clock,
        }
    }
}

impl<M: Motors, L, T, C> Motors for Hal<M, L, T, C> {
    fn set_wheel_speeds(&mut self, rad_s: [f64; 4]) -> Result<(), HalError> {
        self.motors.set_wheel_speeds(rad_s)
    }
    fn wheel_speeds(&mut self) -> Result<WheelReading, HalError> {
        self.motors.wheel_speeds()
    }
    fn stop(&mut self) -> Result<(), HalError> {
        self.motors.stop()
    }
}

impl<M, L: LoadCell, T, C> LoadCell for Hal<M, L, T, C> {
    fn read(&mut self) -> Result<ForceSample, HalError> {
        self.load_cell.read()
    }
}

impl<M, L, T: Tracking, C> Tracking for Hal<M, L, T, C> {
    fn poll(&mut self) -> Result<Option<TrackingSample>, HalError> {
        self.tracking.poll()
    }
}

impl<M, L, T, C: Clock> Clock for Hal<M, L, T, C> {
    fn now(&self) -> Time {
        self.clock.now()
    }
}
