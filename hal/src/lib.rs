#![warn(missing_docs)]
//! Hardware abstraction layer: the traits the control code talks to (motors, load cell, tracking,
//! clock) for **one** robot, and the [`mock`] backend for unit tests.
//!
//! Backends (the simulator, hardware drivers) implement [`Motors`], [`LoadCell`], [`Tracking`] and
//! [`Clock`]; [`Hal`] bundles them, [`RobotHal`] names "all four at once". Every call returns a
//! [`HalError`] on failure and allocates nothing on success, so the 100 Hz loop can call them.
//!
//! Hardware drivers: [`fx29`] (the TE FX29 load cell over any `embedded_hal` I²C bus) and [`can`]
//! (motors and load cell over a CAN bus with a documented frame layout), [`pwm_motors`]
//! (open-loop PWM + direction pins over embedded-hal, e.g. rppal on a Raspberry Pi), [`encoder`]
//! (quadrature wheel encoders), [`rpi`] (the Raspberry Pi robot: pin map, composition; the rppal
//! peripherals with feature `rpi`).
//!
//! Time is [`Time`], integer nanoseconds on a monotonic axis; differences are
//! `std::time::Duration`.

pub mod can;
pub mod clock;
pub mod encoder;
pub mod error;
pub mod fx29;
pub mod load_cell;
pub mod mock;
pub mod motors;
pub mod pwm_motors;
pub mod robot;
pub mod rpi;
pub mod time;
pub mod tracking;

pub use clock::{Clock, ManualClock, MonotonicClock};
pub use error::{Device, HalError};
pub use load_cell::{ForceSample, LoadCell, SampleStatus};
pub use motors::{
    Motors, WHEEL_FL, WHEEL_FR, WHEEL_RL, WHEEL_RR, WheelReading, check_wheel_command,
};
pub use robot::{Hal, RobotHal};
pub use time::Time;
pub use tracking::{Tracking, TrackingFrame, TrackingSample};
