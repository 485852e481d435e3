//! Scripted backend for unit tests of estimation, safety and control.
//!
//! Each part is a cheap-to-clone *handle* on shared state, so a test keeps one handle to script
//! readings and inspect commands while the code under test owns another (inside a [`Hal`]):
//!
//! ```
//! use hal::{mock::MockHal, LoadCell, Motors, Clock};
//! use std::time::Duration;
//! let mock = MockHal::new();
//! let mut hal = mock.hal();               // give this to the code under test
//! mock.load_cell.push_force(1.5);         // script a reading …
//! mock.clock.advance(Duration::from_millis(10));
//! let s = hal.load_cell.read().unwrap();  // … stamped with the clock's time when read
//! assert_eq!((s.force_n, s.stamp), (1.5, hal.clock.now()));
//! hal.motors.set_wheel_speeds([1.0; 4]).unwrap();
//! assert_eq!(mock.motors.last_command(), Some([1.0; 4]));
//! ```
//!
//! Reading from a handle does not allocate (scripted queues are pre-filled by the test); recording
//! motor commands appends to a `Vec`, so tests that count allocations call
//! [`MockMotors::set_recording`]`(false)` or [`MockMotors::reserve`] first.

mod load_cell;
mod motors;
mod tracking;

pub use load_cell::{LoadCellFault, MockLoadCell};
pub use motors::{MockMotors, MotorCommand, MotorCommandKind};
pub use tracking::MockTracking;

use crate::{
    Clock, ForceSample, Hal, HalError, LoadCell, ManualClock, Motors, Time, Tracking,
    TrackingSample, WheelReading,
};
use std::sync::{Mutex, MutexGuard};

/// The HAL type the mock hands to code under test.
pub type MockHalParts = Hal<MockMotors, MockLoadCell, MockTracking, ManualClock>;

/// A whole scripted robot: shared handles to the four parts, all on one [`ManualClock`].
#[derive(Debug, Clone)]
pub struct MockHal {
    /// Motors: records commands, scripted encoder feedback and faults.
    pub motors: MockMotors,
    /// Load cell: scripted samples and faults.
    pub load_cell: MockLoadCell,
    /// Tracking: scripted frames (with latency), dropouts and faults.
    pub tracking: MockTracking,
    /// The clock all parts stamp with; advance it from the test.
    pub clock: ManualClock,
}

impl MockHal {
    /// A mock robot with its clock at zero and nothing scripted.
    pub fn new() -> Self {
        Self::with_clock(ManualClock::new(Time::ZERO))
    }

    /// A mock robot on a given (possibly shared) clock.
    pub fn with_clock(clock: ManualClock) -> Self {
        Self {
            motors: MockMotors::new(clock.clone()),
            load_cell: MockLoadCell::new(clock.clone()),
            tracking: MockTracking::new(clock.clone()),
            clock,
        }
    }

    /// Handles for the code under test (they share state with `self`).
    pub fn hal(&self) -> MockHalParts {
        Hal::new(
            self.motors.clone(),
            self.load_cell.clone(),
            self.tracking.clone(),
            self.clock.clone(),
        )
    }
}

impl Default for MockHal {
    fn default() -> Self {
        Self::new()
    }
}

impl Motors for MockHal {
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

impl LoadCell for MockHal {
    fn read(&mut self) -> Result<ForceSample, HalError> {
        self.load_cell.read()
    }
}

impl Tracking for MockHal {
    fn poll(&mut self) -> Result<Option<TrackingSample>, HalError> {
        self.tracking.poll()
    }
}

impl Clock for MockHal {
    fn now(&self) -> Time {
        self.clock.now()
    }
}

/// Locks shared mock state; a panic in another test thread must not cascade, so poisoning is
/// ignored (the state is plain data and stays consistent between statements).
fn lock<S>(m: &Mutex<S>) -> MutexGuard<'_, S> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RobotHal;
    use std::time::Duration;

    fn uses_robot_hal<H: RobotHal>(h: &mut H) -> Result<f64, HalError> {
        h.set_wheel_speeds([0.5; 4])?;
        Ok(h.read()?.force_n)
    }

    #[test]
    fn mock_and_parts_are_robot_hals_sharing_state() {
        let mut mock = MockHal::new();
        let mut parts = mock.hal();
        mock.load_cell.push_force(2.0);
        mock.load_cell.push_force(3.0);
        assert_eq!(uses_robot_hal(&mut parts), Ok(2.0));
        assert_eq!(uses_robot_hal(&mut mock), Ok(3.0));
        assert_eq!(mock.motors.commands().len(), 2);
        mock.clock.advance(Duration::from_millis(7));
        assert_eq!(parts.now(), Time::from_millis(7));
    }
}
