//! The load cell as the robot sees it: the sensor unit's true force plus a static offset and
//! Gaussian noise, converted at a fixed rate (100 Hz); between conversions the last value holds.
//! A scheduled [`LoadCellFaultMode`] replaces the reading from its start on.

use crate::faults::LoadCellFaultMode;
use hal::{ForceSample, Time};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// One robot's load cell.
#[derive(Debug, Clone)]
pub struct LoadCellModel {
    offset_n: f64,
    noise: Option<Normal<f64>>,
    period_ns: u64,
    next_ns: u64,
    latest: Option<ForceSample>,
    fault: Option<(Time, LoadCellFaultMode)>,
    /// The reading a stuck cell repeats, fixed at its first faulty conversion.
    stuck_n: Option<f64>,
}

impl LoadCellModel {
    /// A load cell converting every `period_ns`, first at time 0. `noise_std_n = 0` gives exact
    /// readings (no random draws at all, so the RNG stream of the other sensors is unchanged).
    pub fn new(offset_n: f64, noise_std_n: f64, period_ns: u64) -> Self {
        Self {
            offset_n,
            // Normal::new fails only for a negative or non-finite std, which validate() rejects.
            noise: (noise_std_n > 0.0)
                .then(|| Normal::new(0.0, noise_std_n).ok())
                .flatten(),
            period_ns: period_ns.max(1),
            next_ns: 0,
            latest: None,
            fault: None,
            stuck_n: None,
        }
    }

    /// From `from` on, every conversion reports what `mode` says instead of the healthy reading.
    pub fn fail_from(&mut self, from: Time, mode: LoadCellFaultMode) {
        self.fault = Some((from, mode));
        self.stuck_n = None;
    }

    /// Called after every plant step with the current time and the true sensor force; converts
    /// when a conversion is due.
    pub fn update<R: Rng>(&mut self, now: Time, true_force_n: f64, rng: &mut R) {
        if now.as_nanos() < self.next_ns {
            return;
        }
        // Drawn even when a fault replaces the reading, so the other conversions see the same
        // random stream with and without the fault.
        let noise = self.noise.map_or(0.0, |n| n.sample(rng));
        let healthy = true_force_n + self.offset_n + noise;
        let reading = match self.fault {
            Some((from, mode)) if now >= from => match mode {
                LoadCellFaultMode::Stuck => {
                    let last = self.latest.map_or(healthy, |s| s.force_n);
                    *self.stuck_n.get_or_insert(last)
                }
                LoadCellFaultMode::NotANumber => f64::NAN,
                LoadCellFaultMode::Offset { offset_n } => healthy + offset_n,
            },
            _ => healthy,
        };
        self.latest = Some(ForceSample::valid(now, reading));
        while self.next_ns <= now.as_nanos() {
            self.next_ns += self.period_ns;
        }
    }

    /// The newest conversion, if any happened yet.
    pub fn latest(&self) -> Option<ForceSample> {
        self.latest
    }
}

/// Type of the RNG all sim noise comes from.
pub type SimRng = ChaCha8Rng;
