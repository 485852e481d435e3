//! The one-axis load cell of the force-sensing unit.

use crate::{HalError, Time};

/// The sensor's own verdict on a sample (the FX29 reports it in the two status bits).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum SampleStatus {
    /// A fresh, valid conversion.
    #[default]
    Valid,
    /// The same conversion as last time was read again (no new data since).
    Stale,
    /// The sensor reports a fault (diagnostic condition); the value must not be used.
    Fault,
}

/// One load-cell reading.
///
/// `force_n` is the raw calibrated force along the sensor axis (+ = pushing on the object), *not*
/// tared: the offset of an uncalibrated cell is removed in `estimation`. It may be non-finite if
/// the backend passes on garbage; consumers must check (estimation rejects such samples).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceSample {
    /// Measurement time.
    pub stamp: Time,
    /// Force along the sensor axis, N.
    pub force_n: f64,
    /// The sensor's status for this sample.
    pub status: SampleStatus,
}

impl ForceSample {
    /// A valid sample.
    pub fn valid(stamp: Time, force_n: f64) -> Self {
        Self {
            stamp,
            force_n,
            status: SampleStatus::Valid,
        }
    }

    /// True when the status is valid and the value finite: the only samples to use as numbers.
    pub fn is_usable(&self) -> bool {
        self.status == SampleStatus::Valid && self.force_n.is_finite()
    }
}

/// A load cell that can be read on demand (one conversion per call at most).
pub trait LoadCell {
    /// The newest sample.
    fn read(&mut self) -> Result<ForceSample, HalError>;
}

impl<L: LoadCell + ?Sized> LoadCell for &mut L {
    fn read(&mut self) -> Result<ForceSample, HalError> {
        (**self).read()
    }
}

impl<L: LoadCell + ?Sized> LoadCell for Box<L> {
    fn read(&mut self) -> Result<ForceSample, HalError> {
        (**self).read()
    }
}
