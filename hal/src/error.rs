//! The one error type every HAL backend returns.

use thiserror::Error;

/// Which part of the robot's hardware an error concerns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Device {
    /// The four wheel motors and their encoders.
    Motors,
    /// The one-axis load cell of the force-sensing unit.
    LoadCell,
    /// The external tracking system (poses of robot and object).
    Tracking,
    /// The time source.
    Clock,
}

impl std::fmt::Display for Device {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Device::Motors => "motors",
            Device::LoadCell => "load cell",
            Device::Tracking => "tracking",
            Device::Clock => "clock",
        })
    }
}

/// A HAL operation failed. Variants carrying text allocate only on this (error) path; the success
/// path of every HAL call is allocation-free.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum HalError {
    /// An operating-system I/O operation failed (device file, socket).
    #[error("{device}: I/O error: {message}")]
    Io {
        /// The device.
        device: Device,
        /// What the OS or driver said.
        message: String,
    },
    /// A bus transaction (I²C, CAN, SPI) failed: NACK, arbitration lost, bus off …
    #[error("{device}: bus error: {message}")]
    Bus {
        /// The device.
        device: Device,
        /// What the bus driver said.
        message: String,
    },
    /// The device did not answer within its deadline.
    #[error("{device}: timed out")]
    Timeout {
        /// The device.
        device: Device,
    },
    /// The device has no data yet (still initialising, conversion in progress).
    #[error("{device}: not ready")]
    NotReady {
        /// The device.
        device: Device,
    },
    /// The device answered with something that cannot be a valid reading.
    #[error("{device}: invalid reading: {message}")]
    InvalidReading {
        /// The device.
        device: Device,
        /// What was wrong with it.
        message: String,
    },
    /// A command was rejected before it reached the hardware (e.g. a non-finite wheel speed).
    #[error("{device}: invalid command: element {index} is {value}")]
    InvalidCommand {
        /// The device.
        device: Device,
        /// Index of the offending element (e.g. wheel index).
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The device is gone (unplugged, process on the other side exited).
    #[error("{device}: disconnected")]
    Disconnected {
        /// The device.
        device: Device,
    },
}

impl HalError {
    /// True for conditions that mean "no data yet, try again next tick" rather than a fault
    /// (`NotReady`, e.g. the FX29's first read): callers should not trip a standstill on them.
    pub fn is_transient(&self) -> bool {
        matches!(self, HalError::NotReady { .. })
    }

    /// The device the error concerns.
    pub fn device(&self) -> Device {
        match self {
            HalError::Io { device, .. }
            | HalError::Bus { device, .. }
            | HalError::Timeout { device }
            | HalError::NotReady { device }
            | HalError::InvalidReading { device, .. }
            | HalError::InvalidCommand { device, .. }
            | HalError::Disconnected { device } => *device,
        }
    }
}
