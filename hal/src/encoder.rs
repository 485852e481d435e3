//! Wheel encoders: a lock-free quadrature decoder fed by edge events (e.g. GPIO interrupts on a
//! Raspberry Pi, one callback thread per pin), and [`EncodedMotors`], which gives any open-loop
//! [`Motors`] (e.g. [`crate::pwm_motors::PwmMotors`]) measured wheel speeds from four counters.
//!
//! Decoding is ×4: every edge of either channel counts one step; channel A leading B is
//! forward (`AB: 00 → 10 → 11 → 01 → 00`). An edge that does not change the stored level (a
//! missed opposite edge) is counted as an error and resynchronises the state.

use crate::{Clock, Device, HalError, Motors, Time, WheelReading};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::sync::atomic::{AtomicI64, AtomicU8, AtomicU64, Ordering};
use std::time::Duration;
use thiserror::Error;

/// One of the two channels of a quadrature encoder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QuadChannel {
    /// Channel A (leads B when turning forward).
    A,
    /// Channel B.
    B,
}

/// A ×4 quadrature counter updated from edge events on any thread, read from any other.
#[derive(Debug, Default)]
pub struct QuadratureCounter {
    /// Levels: bit 1 = A, bit 0 = B.
    state: AtomicU8,
    count: AtomicI64,
    errors: AtomicU64,
}

/// Count change for a transition `old → new` of the 2-bit state (A = bit 1, B = bit 0).
const fn step(old: u8, new: u8) -> i64 {
    match (old, new) {
        (0, 2) | (2, 3) | (3, 1) | (1, 0) => 1,
        (0, 1) | (1, 3) | (3, 2) | (2, 0) => -1,
        _ => 0,
    }
}

impl QuadratureCounter {
    /// A counter at zero with both channels low.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the channels' levels as read at start-up (no count change).
    pub fn set_levels(&self, a: bool, b: bool) {
        self.state
            .store((u8::from(a) << 1) | u8::from(b), Ordering::Release);
    }

    /// An edge: `channel` is now at `high`.
    pub fn edge(&self, channel: QuadChannel, high: bool) {
        let bit = match channel {
            QuadChannel::A => 2u8,
            QuadChannel::B => 1u8,
        };
        let mut old = self.state.load(Ordering::Acquire);
        loop {
            let new = if high { old | bit } else { old & !bit };
            if new == old {
                // The level did not change: the opposite edge was missed.
                self.errors.fetch_add(1, Ordering::Relaxed);
                return;
            }
            match self
                .state
                .compare_exchange_weak(old, new, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => {
                    self.count.fetch_add(step(old, new), Ordering::Relaxed);
                    return;
                }
                Err(actual) => old = actual,
            }
        }
    }

    /// Steps counted (signed).
    pub fn count(&self) -> i64 {
        self.count.load(Ordering::Relaxed)
    }

    /// Edges that did not change the level (missed edges).
    pub fn errors(&self) -> u64 {
        self.errors.load(Ordering::Relaxed)
    }
}

/// Four wheel counters, order FL, FR, RL, RR.
pub trait EncoderCounts {
    /// The current counts.
    fn counts(&self) -> [i64; 4];
}

impl EncoderCounts for [Arc<QuadratureCounter>; 4] {
    fn counts(&self) -> [i64; 4] {
        std::array::from_fn(|i| self[i].count())
    }
}

/// Encoder parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EncoderConfig {
    /// Counts per wheel revolution after ×4 decoding (motor CPR × 4 × gear ratio), counts.
    pub counts_per_rev: f64,
    /// Per wheel (FL, FR, RL, RR): the encoder counts down when the wheel turns forward.
    pub invert: [bool; 4],
    /// A speed is computed over at least this long; calls closer together return the previous
    /// reading, s.
    pub min_interval_s: f64,
    /// No new reading for this long (the caller stopped asking) restarts the measurement, s.
    pub max_interval_s: f64,
}

impl Default for EncoderConfig {
    fn default() -> Self {
        Self {
            // A 12 CPR motor encoder, ×4, behind a 30:1 gearbox.
            counts_per_rev: 1440.0,
            invert: [false; 4],
            min_interval_s: 0.005,
            max_interval_s: 0.5,
        }
    }
}

/// A bad encoder configuration value.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("EncoderConfig.{field} = {value}: must be {expected}")]
pub struct EncoderConfigError {
    /// The field.
    pub field: &'static str,
    /// The value.
    pub value: f64,
    /// What it must be.
    pub expected: &'static str,
}

impl EncoderConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), EncoderConfigError> {
        let err = |field, value, expected| {
            Err(EncoderConfigError {
                field,
                value,
                expected,
            })
        };
        if !(self.counts_per_rev.is_finite() && self.counts_per_rev > 0.0) {
            return err("counts_per_rev", self.counts_per_rev, "finite and > 0");
        }
        if !(self.min_interval_s.is_finite() && self.min_interval_s > 0.0) {
            return err("min_interval_s", self.min_interval_s, "finite and > 0 s");
        }
        if !(self.max_interval_s.is_finite() && self.max_interval_s > self.min_interval_s) {
            return err(
                "max_interval_s",
                self.max_interval_s,
                "finite and > min_interval_s",
            );
        }
        Ok(())
    }
}

/// Open-loop motors with encoder feedback: commands go to `motors`, [`Motors::wheel_speeds`]
/// is measured from the counters (the speed over the interval since the previous reading).
pub struct EncodedMotors<M, E, C> {
    motors: M,
    encoders: E,
    clock: C,
    cfg: EncoderConfig,
    rad_per_count: f64,
    last: Option<(Time, [i64; 4])>,
    reading: Option<WheelReading>,
}

impl<M: Motors, E: EncoderCounts, C: Clock> EncodedMotors<M, E, C> {
    /// Wraps `motors` with `encoders`.
    pub fn new(
        motors: M,
        encoders: E,
        clock: C,
        cfg: EncoderConfig,
    ) -> Result<Self, EncoderConfigError> {
        cfg.validate()?;
        Ok(Self {
            motors,
            encoders,
            clock,
            rad_per_count: std::f64::consts::TAU / cfg.counts_per_rev,
            cfg,
            last: None,
            reading: None,
        })
    }

    /// The wrapped motors and encoders.
    pub fn release(self) -> (M, E) {
        (self.motors, self.encoders)
    }
}

impl<M: Motors, E: EncoderCounts, C: Clock> Motors for EncodedMotors<M, E, C> {
    fn set_wheel_speeds(&mut self, rad_s: [f64; 4]) -> Result<(), HalError> {
        self.motors.set_wheel_speeds(rad_s)
    }

    /// Measured; [`HalError::NotReady`] on the first call (a speed needs two readings).
    fn wheel_speeds(&mut self) -> Result<WheelReading, HalError> {
        let now = self.clock.now();
        let counts = self.encoders.counts();
        let min = Duration::from_secs_f64(self.cfg.min_interval_s);
        let max = Duration::from_secs_f64(self.cfg.max_interval_s);
        match self.last {
            Some((t, _)) if now.saturating_since(t) < min => {
                if let Some(r) = self.reading {
                    return Ok(r);
                }
            }
            Some((t, prev)) if now.saturating_since(t) <= max => {
                let dt = now.secs_since(t);
                let rad_s = std::array::from_fn(|i| {
                    let d = (counts[i] - prev[i]) as f64 * self.rad_per_count / dt;
                    if self.cfg.invert[i] { -d } else { d }
                });
                let r = WheelReading { stamp: now, rad_s };
                self.last = Some((now, counts));
                self.reading = Some(r);
                return Ok(r);
            }
            _ => {}
        }
        self.last = Some((now, counts));
        self.reading = None;
        Err(HalError::NotReady {
            device: Device::Motors,
        })
    }

    fn stop(&mut self) -> Result<(), HalError> {
        self.motors.stop()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ManualClock;
    use crate::mock::MockMotors;

    fn forward(c: &QuadratureCounter, cycles: usize) {
        // AB: 00 → 10 → 11 → 01 → 00, four steps per cycle.
        for _ in 0..cycles {
            c.edge(QuadChannel::A, true);
            c.edge(QuadChannel::B, true);
            c.edge(QuadChannel::A, false);
            c.edge(QuadChannel::B, false);
        }
    }

    #[test]
    fn quadrature_counts_both_ways_and_flags_missed_edges() {
        let c = QuadratureCounter::new();
        forward(&c, 10);
        assert_eq!(c.count(), 40);
        // Backwards: B leads.
        for _ in 0..3 {
            c.edge(QuadChannel::B, true);
            c.edge(QuadChannel::A, true);
            c.edge(QuadChannel::B, false);
            c.edge(QuadChannel::A, false);
        }
        assert_eq!(c.count(), 28);
        assert_eq!(c.errors(), 0);
        // A rising edge while A is already high: a missed falling edge.
        c.edge(QuadChannel::A, true);
        c.edge(QuadChannel::A, true);
        assert_eq!(c.errors(), 1);
        assert_eq!(c.count(), 29);
    }

    #[test]
    fn concurrent_edges_from_two_threads_keep_the_count() {
        // One thread per channel, like rppal's one interrupt thread per pin; they alternate
        // through a shared turn counter so the edge order is a valid quadrature sequence.
        let c = Arc::new(QuadratureCounter::new());
        let turn = Arc::new(AtomicU64::new(0));
        let n = 200u64;
        let spawn = |ch: QuadChannel, offset: u64| {
            let (c, turn) = (c.clone(), turn.clone());
            std::thread::spawn(move || {
                for k in 0..n {
                    let my = 2 * k + offset;
                    while turn.load(Ordering::Acquire) != my {
                        std::hint::spin_loop();
                    }
                    // A: rises on even k, falls on odd k; B follows A.
                    c.edge(ch, k % 2 == 0);
                    turn.fetch_add(1, Ordering::Release);
                }
            })
        };
        let a = spawn(QuadChannel::A, 0);
        let b = spawn(QuadChannel::B, 1);
        a.join().unwrap();
        b.join().unwrap();
        assert_eq!(c.count(), 2 * n as i64);
        assert_eq!(c.errors(), 0);
    }

    #[test]
    fn encoded_motors_measure_speed_from_counts() {
        let clock = ManualClock::default();
        let counters: [Arc<QuadratureCounter>; 4] =
            std::array::from_fn(|_| Arc::new(QuadratureCounter::new()));
        let cfg = EncoderConfig {
            counts_per_rev: 400.0,
            invert: [false, false, false, true],
            ..Default::default()
        };
        let motors = MockMotors::new(clock.clone());
        let mut m =
            EncodedMotors::new(motors.clone(), counters.clone(), clock.clone(), cfg).unwrap();
        assert!(matches!(m.wheel_speeds(), Err(HalError::NotReady { .. })));
        // 10 ms: FL +100 counts (¼ rev), RR +100 counts but inverted.
        clock.advance(Duration::from_millis(10));
        forward(&counters[0], 25);
        forward(&counters[3], 25);
        let r = m.wheel_speeds().unwrap();
        let quarter_rev_per_10ms = std::f64::consts::TAU / 4.0 / 0.01;
        assert!((r.rad_s[0] - quarter_rev_per_10ms).abs() < 1e-9);
        assert_eq!((r.rad_s[1], r.rad_s[2]), (0.0, 0.0));
        assert!((r.rad_s[3] + quarter_rev_per_10ms).abs() < 1e-9);
        // Asked again within min_interval: the same reading.
        clock.advance(Duration::from_millis(1));
        assert_eq!(m.wheel_speeds().unwrap(), r);
        // Commands pass through.
        m.set_wheel_speeds([1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(motors.last_command(), Some([1.0, 2.0, 3.0, 4.0]));
        // A long gap restarts the measurement.
        clock.advance(Duration::from_secs(2));
        assert!(matches!(m.wheel_speeds(), Err(HalError::NotReady { .. })));
        let bad = EncoderConfig {
            counts_per_rev: 0.0,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "counts_per_rev");
    }
}
