//! Load-cell processing: tare, rejection of unusable samples, the paper's 250 ms moving average.
//!
//! The paper's load cells had an uncalibrated offset, so the first `tare_samples` usable samples
//! (taken while the robot is away from the object — the caller's responsibility, e.g. in `Idle`
//! or `Navigate`) are averaged into an offset that is subtracted from every later sample. A tare
//! whose samples spread more than `tare_max_spread_n` is discarded and restarted: something
//! touched the sensor.
//!
//! Unusable samples (non-finite, status `Stale`/`Fault`, time going backwards, implausible
//! magnitude) are *reported* as [`ForceRejection`] and never enter the average.
//!
//! A live strain-gauge ADC always shows noise, so usable samples that repeat one reading exactly
//! while their stamps advance are a stuck sensor, not a steady force: the estimator reports how
//! long the reading has stayed unchanged ([`ForceEstimator::unchanged_for`]) and leaves the
//! judgement to the safety monitor. A sample with the stamp of the previous one is the same
//! conversion read twice; it is rejected as stale and never extends that run.

use crate::error::{ConfigError, check};
use crate::ring::Ring;
use hal::{ForceSample, SampleStatus, Time};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Load-cell processing parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ForceFilterConfig {
    /// Number of usable samples averaged for the tare, count (50 = 0.5 s at 100 Hz).
    pub tare_samples: usize,
    /// Largest admissible spread (max − min) of the tare samples, N.
    pub tare_max_spread_n: f64,
    /// Length of the moving-average window, s (the paper: 0.25 s).
    pub window_s: f64,
    /// Nominal load-cell sample period, s; sizes the window's buffer (10 ms = 100 Hz).
    pub sample_period_s: f64,
    /// Magnitude above which a raw reading is physically implausible and rejected, N.
    pub max_abs_force_n: f64,
}

impl Default for ForceFilterConfig {
    fn default() -> Self {
        Self {
            tare_samples: 50,
            tare_max_spread_n: 0.5,
            window_s: 0.25,
            sample_period_s: 0.01,
            max_abs_force_n: 50.0,
        }
    }
}

/// Most samples one averaging window may hold.
const MAX_WINDOW_SAMPLES: f64 = 1e5;

impl ForceFilterConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        const C: &str = "ForceFilterConfig";
        check(
            self.tare_samples >= 1,
            C,
            "tare_samples",
            self.tare_samples as f64,
            "≥ 1",
        )?;
        check(
            self.tare_max_spread_n > 0.0 && self.tare_max_spread_n.is_finite(),
            C,
            "tare_max_spread_n",
            self.tare_max_spread_n,
            "finite and > 0 N",
        )?;
        check(
            self.sample_period_s > 0.0 && self.sample_period_s.is_finite(),
            C,
            "sample_period_s",
            self.sample_period_s,
            "finite and > 0 s",
        )?;
        check(
            self.window_s >= self.sample_period_s && self.window_s <= 10.0,
            C,
            "window_s",
            self.window_s,
            "between sample_period_s and 10 s",
        )?;
        // The window's buffer is sized from the ratio: a tiny sample period must not ask for
        // an absurd (or overflowing) allocation.
        check(
            self.window_s / self.sample_period_s <= MAX_WINDOW_SAMPLES,
            C,
            "sample_period_s",
            self.sample_period_s,
            "at least window_s / 100000 (at most 1e5 samples per window)",
        )?;
        check(
            self.max_abs_force_n > 0.0 && self.max_abs_force_n.is_finite(),
            C,
            "max_abs_force_n",
            self.max_abs_force_n,
            "finite and > 0 N",
        )
    }

    /// Buffer capacity: samples in one window plus slack for jitter.
    fn window_capacity(&self) -> usize {
        (self.window_s / self.sample_period_s).ceil() as usize + 2
    }
}

/// Why a sample was not used.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ForceRejection {
    /// The force was NaN or infinite.
    #[error("load-cell sample at {stamp} is not finite")]
    NonFinite {
        /// Sample stamp.
        stamp: Time,
    },
    /// The sensor marked the sample stale, or its stamp equals the previous one.
    #[error("load-cell sample at {stamp} is stale")]
    Stale {
        /// Sample stamp.
        stamp: Time,
    },
    /// The sensor marked the sample faulty.
    #[error("load cell reports a fault at {stamp}")]
    SensorFault {
        /// Sample stamp.
        stamp: Time,
    },
    /// The stamp is earlier than the previous usable sample's.
    #[error("load-cell sample at {stamp} is older than the previous one at {previous}")]
    OutOfOrder {
        /// Sample stamp.
        stamp: Time,
        /// Previous usable stamp.
        previous: Time,
    },
    /// The magnitude exceeds `max_abs_force_n`.
    #[error("load-cell sample at {stamp} reads {force_n} N, beyond the plausible range")]
    Implausible {
        /// Sample stamp.
        stamp: Time,
        /// The raw force, N.
        force_n: f64,
    },
}

/// A processed force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceEstimate {
    /// Stamp of the newest sample.
    pub stamp: Time,
    /// The newest sample minus the tare offset, N.
    pub tared_n: f64,
    /// Moving average of the tared samples within the window, N.
    pub filtered_n: f64,
    /// Number of samples in the average.
    pub window_len: usize,
}

/// Outcome of feeding one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ForceUpdate {
    /// The sample went into the tare; no force is available yet.
    Taring {
        /// Usable tare samples so far.
        collected: usize,
        /// Needed in total.
        needed: usize,
    },
    /// A tared, filtered force.
    Estimate(ForceEstimate),
    /// The sample was unusable; the previous estimate (if any) stands.
    Rejected(ForceRejection),
}

/// Tare + moving average over one load cell. Allocation-free after construction.
#[derive(Debug, Clone)]
pub struct ForceEstimator {
    cfg: ForceFilterConfig,
    window: Ring<(Time, f64)>,
    offset_n: Option<f64>,
    tare_sum: f64,
    tare_sum_sq: f64,
    /// The standard deviation of the last completed tare's samples, N.
    tare_noise_n: Option<f64>,
    tare_min: f64,
    tare_max: f64,
    tare_count: usize,
    last_usable: Option<Time>,
    last_estimate: Option<ForceEstimate>,
    consecutive_rejections: u32,
    total_rejections: u64,
    /// The current run of identical readings: the raw value and the stamp of its first sample.
    unchanged: Option<(f64, Time)>,
}

impl ForceEstimator {
    /// A new estimator that starts by taring. Errors when the config is invalid.
    pub fn new(cfg: ForceFilterConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let cap = cfg.window_capacity();
        Ok(Self {
            cfg,
            window: Ring::with_capacity(cap),
            offset_n: None,
            tare_sum: 0.0,
            tare_sum_sq: 0.0,
            tare_noise_n: None,
            tare_min: f64::INFINITY,
            tare_max: f64::NEG_INFINITY,
            tare_count: 0,
            last_usable: None,
            last_estimate: None,
            consecutive_rejections: 0,
            total_rejections: 0,
            unchanged: None,
        })
    }

    /// Discards the offset and the window and collects a new tare.
    pub fn start_tare(&mut self) {
        self.offset_n = None;
        self.tare_noise_n = None;
        self.reset_tare_accumulator();
        self.window.clear();
        self.last_estimate = None;
    }

    /// Uses a known offset instead of taring, N.
    pub fn set_tare_offset(&mut self, offset_n: f64) {
        self.offset_n = Some(offset_n);
        self.tare_noise_n = None;
        self.window.clear();
        self.last_estimate = None;
    }

    /// The tare offset, N, once known.
    pub fn tare_offset(&self) -> Option<f64> {
        self.offset_n
    }

    /// The standard deviation of the samples the last tare averaged, N: the load cell's noise
    /// at rest as measured, for the contact test's scale. `None` before a tare completes and
    /// after [`ForceEstimator::set_tare_offset`] (no samples were taken).
    pub fn tare_noise_std(&self) -> Option<f64> {
        self.tare_noise_n
    }

    /// True once the tare is done.
    pub fn is_tared(&self) -> bool {
        self.offset_n.is_some()
    }

    /// The latest estimate.
    pub fn last_estimate(&self) -> Option<ForceEstimate> {
        self.last_estimate
    }

    /// Stamp of the newest usable sample (for staleness checks).
    pub fn last_usable_stamp(&self) -> Option<Time> {
        self.last_usable
    }

    /// Rejections since the last usable sample.
    pub fn consecutive_rejections(&self) -> u32 {
        self.consecutive_rejections
    }

    /// Rejections since construction.
    pub fn total_rejections(&self) -> u64 {
        self.total_rejections
    }

    /// How long the raw reading has stayed exactly the same: from the first to the newest usable
    /// sample of the current run of identical readings (zero while the reading changes, and
    /// before any usable sample). Rejected samples neither extend nor break the run. Taring does
    /// not reset it: a cell stuck before the tare is as stuck after it.
    pub fn unchanged_for(&self) -> std::time::Duration {
        match (self.unchanged, self.last_usable) {
            (Some((_, since)), Some(newest)) => newest.saturating_since(since),
            _ => std::time::Duration::ZERO,
        }
    }

    fn reset_tare_accumulator(&mut self) {
        self.tare_sum = 0.0;
        self.tare_sum_sq = 0.0;
        self.tare_min = f64::INFINITY;
        self.tare_max = f64::NEG_INFINITY;
        self.tare_count = 0;
    }

    fn classify(&self, s: &ForceSample) -> Option<ForceRejection> {
        let stamp = s.stamp;
        match s.status {
            SampleStatus::Fault => return Some(ForceRejection::SensorFault { stamp }),
            SampleStatus::Stale => return Some(ForceRejection::Stale { stamp }),
            SampleStatus::Valid => {}
        }
        if !s.force_n.is_finite() {
            return Some(ForceRejection::NonFinite { stamp });
        }
        if let Some(previous) = self.last_usable {
            if stamp == previous {
                return Some(ForceRejection::Stale { stamp });
            }
            if stamp < previous {
                return Some(ForceRejection::OutOfOrder { stamp, previous });
            }
        }
        if s.force_n.abs() > self.cfg.max_abs_force_n {
            return Some(ForceRejection::Implausible {
                stamp,
                force_n: s.force_n,
            });
        }
        None
    }

    /// Feeds one sample.
    pub fn update(&mut self, s: &ForceSample) -> ForceUpdate {
        if let Some(r) = self.classify(s) {
            self.consecutive_rejections = self.consecutive_rejections.saturating_add(1);
            self.total_rejections += 1;
            tracing::debug!(%r, "load-cell sample rejected");
            return ForceUpdate::Rejected(r);
        }
        self.consecutive_rejections = 0;
        self.last_usable = Some(s.stamp);
        match self.unchanged {
            Some((value, _)) if value == s.force_n => {}
            _ => self.unchanged = Some((s.force_n, s.stamp)),
        }
        let Some(offset) = self.offset_n else {
            return self.tare_step(s.force_n);
        };
        let tared = s.force_n - offset;
        let w = window_nanos(self.cfg.window_s);
        let now = s.stamp.as_nanos();
        while self
            .window
            .front()
            .is_some_and(|(t, _)| t.as_nanos().saturating_add(w) <= now)
        {
            self.window.pop_front();
        }
        self.window.push((s.stamp, tared));
        // Summing ≤ ~30 values each time is cheaper than reasoning about a running sum's drift.
        let sum: f64 = self.window.iter().map(|(_, f)| f).sum();
        let est = ForceEstimate {
            stamp: s.stamp,
            tared_n: tared,
            filtered_n: sum / self.window.len() as f64,
            window_len: self.window.len(),
        };
        self.last_estimate = Some(est);
        ForceUpdate::Estimate(est)
    }

    fn tare_step(&mut self, f: f64) -> ForceUpdate {
        self.tare_sum += f;
        self.tare_sum_sq += f * f;
        self.tare_min = self.tare_min.min(f);
        self.tare_max = self.tare_max.max(f);
        self.tare_count += 1;
        if self.tare_max - self.tare_min > self.cfg.tare_max_spread_n {
            tracing::warn!(
                spread_n = self.tare_max - self.tare_min,
                "load-cell tare restarted: samples spread too much (sensor touched?)"
            );
            self.reset_tare_accumulator();
            self.tare_sum = f;
            self.tare_sum_sq = f * f;
            self.tare_min = f;
            self.tare_max = f;
            self.tare_count = 1;
        }
        let needed = self.cfg.tare_samples;
        if self.tare_count >= needed {
            let n = self.tare_count as f64;
            let offset = self.tare_sum / n;
            // The samples are within `tare_max_spread_n` of each other, so the one-pass variance
            // loses nothing that matters; a rounding below zero is zero.
            let variance =
                (self.tare_sum_sq / n - offset * offset).max(0.0) * n / (n - 1.0).max(1.0);
            let noise = variance.sqrt();
            tracing::info!(
                offset_n = offset,
                noise_std_n = noise,
                "load-cell tare done"
            );
            self.offset_n = Some(offset);
            self.tare_noise_n = Some(noise);
        }
        ForceUpdate::Taring {
            collected: self.tare_count,
            needed,
        }
    }
}

fn window_nanos(window_s: f64) -> u64 {
    (window_s * 1e9).round() as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn at(ms: u64, f: f64) -> ForceSample {
        ForceSample::valid(Time::from_millis(ms), f)
    }

    #[test]
    fn tare_removes_offset_and_average_is_250ms() {
        let mut e = ForceEstimator::new(ForceFilterConfig::default()).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0, 0.02).unwrap();
        let offset = 1.37;
        let mut ms = 0;
        for k in 0..50 {
            let u = e.update(&at(ms, offset + noise.sample(&mut rng)));
            assert_eq!(
                u,
                ForceUpdate::Taring {
                    collected: k + 1,
                    needed: 50
                }
            );
            ms += 10;
        }
        let tare = e.tare_offset().unwrap();
        // Mean of 50 samples with σ = 0.02: standard error 0.0028; 5σ bound.
        assert!((tare - offset).abs() < 0.015, "tare {tare}");
        // Their standard deviation is the noise's: σ/√(2·49) = 0.002 standard error, 5σ bound.
        let noise = e.tare_noise_std().unwrap();
        assert!((noise - 0.02).abs() < 0.01, "tare's noise {noise}");
        // A step to 2 N (true): the average reaches 2 N after 25 samples (250 ms) exactly.
        let mut last = None;
        for k in 0..40 {
            if let ForceUpdate::Estimate(est) = e.update(&at(ms, offset + 2.0)) {
                if k < 24 {
                    assert!(est.window_len == k + 1);
                }
                last = Some(est);
            }
            ms += 10;
        }
        let est = last.unwrap();
        assert_eq!(est.window_len, 25);
        assert!((est.filtered_n - (2.0 + offset - tare)).abs() < 1e-12);
    }

    #[test]
    fn moving_average_of_a_ramp_lags_by_half_the_window() {
        let mut e = ForceEstimator::new(ForceFilterConfig::default()).unwrap();
        e.set_tare_offset(0.0);
        let mut est = None;
        for k in 0..100u64 {
            if let ForceUpdate::Estimate(x) = e.update(&at(10 * k, 0.01 * k as f64)) {
                est = Some(x);
            }
        }
        let x = est.unwrap();
        // Mean of the last 25 samples of f = k/100: (99 + 75)/2 /100.
        assert!((x.filtered_n - 0.87).abs() < 1e-12);
    }

    #[test]
    fn unusable_samples_are_reported_never_averaged() {
        let mut e = ForceEstimator::new(ForceFilterConfig::default()).unwrap();
        e.set_tare_offset(0.5);
        assert!(matches!(e.update(&at(0, 1.5)), ForceUpdate::Estimate(_)));
        let bad = [
            (at(10, f64::NAN), "nan"),
            (at(10, f64::INFINITY), "inf"),
            (
                ForceSample {
                    status: SampleStatus::Stale,
                    ..at(10, 9.0)
                },
                "stale",
            ),
            (
                ForceSample {
                    status: SampleStatus::Fault,
                    ..at(10, 9.0)
                },
                "fault",
            ),
            (at(0, 9.0), "same stamp"),
            (at(20, 80.0), "implausible"),
        ];
        for (s, what) in bad {
            assert!(matches!(e.update(&s), ForceUpdate::Rejected(_)), "{what}");
        }
        assert_eq!(e.consecutive_rejections(), 6);
        match e.update(&at(30, 2.5)) {
            ForceUpdate::Estimate(x) => {
                assert_eq!(x.window_len, 2);
                assert!((x.filtered_n - 1.5).abs() < 1e-12);
                assert!(x.filtered_n.is_finite());
            }
            other => panic!("expected an estimate, got {other:?}"),
        }
        assert_eq!(e.consecutive_rejections(), 0);
        assert_eq!(e.total_rejections(), 6);
        assert!(matches!(
            e.update(&at(25, 1.0)),
            ForceUpdate::Rejected(ForceRejection::OutOfOrder { .. })
        ));
    }

    #[test]
    fn disturbed_tare_restarts() {
        let cfg = ForceFilterConfig {
            tare_samples: 5,
            ..Default::default()
        };
        let mut e = ForceEstimator::new(cfg).unwrap();
        for k in 0..3 {
            e.update(&at(10 * k, 0.2));
        }
        e.update(&at(30, 3.0)); // bumped
        for k in 4..8 {
            e.update(&at(10 * k, 3.0));
        }
        assert!((e.tare_offset().unwrap() - 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_repeated_reading_counts_as_unchanged_from_its_first_stamp() {
        let mut e = ForceEstimator::new(ForceFilterConfig::default()).unwrap();
        assert_eq!(e.unchanged_for(), std::time::Duration::ZERO);
        e.update(&at(0, 0.31));
        e.update(&at(10, 0.32));
        assert_eq!(e.unchanged_for(), std::time::Duration::ZERO);
        for k in 2..=60 {
            e.update(&at(10 * k, 0.32));
        }
        // From the first 0.32 at 10 ms to the newest at 600 ms, through the tare (50 samples).
        assert!(e.is_tared());
        assert_eq!(e.unchanged_for(), std::time::Duration::from_millis(590));
        // The same conversion read again (same stamp) and a NaN are rejected: no change.
        e.update(&at(600, 0.32));
        e.update(&at(610, f64::NAN));
        assert_eq!(e.unchanged_for(), std::time::Duration::from_millis(590));
        e.update(&at(620, 0.32));
        assert_eq!(e.unchanged_for(), std::time::Duration::from_millis(610));
        e.update(&at(630, 0.33));
        assert_eq!(e.unchanged_for(), std::time::Duration::ZERO);
    }

    proptest::proptest! {
        /// A live cell's reading, quantised to ADC counts of any plausible size and noisy by at
        /// least one count, never stays unchanged for anything near a stuck cell's time (the
        /// safety's default threshold is 0.5 s; a run of 25 equal counts has a chance < 1e-13).
        #[test]
        fn noisy_quantised_readings_never_stay_unchanged(
            seed in 0u64..1000,
            count_n in 1e-4f64..0.01,
            sigma_counts in 1.0f64..50.0,
            force in -5.0f64..5.0,
        ) {
            let mut e = ForceEstimator::new(ForceFilterConfig::default()).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let noise = Normal::new(0.0, sigma_counts * count_n).unwrap();
            let mut longest = std::time::Duration::ZERO;
            for k in 0..1000 {
                let reading = ((force + noise.sample(&mut rng)) / count_n).round() * count_n;
                e.update(&at(10 * k, reading));
                longest = longest.max(e.unchanged_for());
            }
            proptest::prop_assert!(longest < std::time::Duration::from_millis(250), "{longest:?}");
        }
    }

    #[test]
    fn config_validation_and_toml() {
        assert!(ForceFilterConfig::default().validate().is_ok());
        let bad = ForceFilterConfig {
            window_s: 0.0,
            ..Default::default()
        };
        let err = bad.validate().unwrap_err();
        assert_eq!(err.field, "window_s");
        let cfg: ForceFilterConfig = toml::from_str("window_s = 0.5").unwrap();
        assert_eq!(cfg.window_s, 0.5);
        assert_eq!(cfg.tare_samples, 50);
        assert!(toml::from_str::<ForceFilterConfig>("windw_s = 0.5").is_err());
        assert!(ForceEstimator::new(bad).is_err());
    }
}
