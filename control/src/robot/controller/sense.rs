//! The tick's first step: its clock, the HAL's tracking frames and load-cell sample, and the
//! estimates they update.

use super::{MAX_TRACKING_FRAMES_PER_TICK, RobotController};
use estimation::{ForceEstimate, ForceUpdate, PoseEstimate};
use hal::{RobotHal, Time};

/// When a tick runs.
#[derive(Debug, Clone, Copy)]
pub(super) struct TickClock {
    pub(super) now: Time,
    /// Since the previous tick, s: 10 ms on the first, never above 100 ms (a stalled loop must
    /// not integrate one huge step).
    pub(super) dt: f64,
    /// Within the start-up grace, while the estimates first fill and staleness is not judged.
    pub(super) in_grace: bool,
}

/// What a tick sensed.
#[derive(Debug, Clone, Copy)]
pub(super) struct Sensed {
    /// The latest force estimate (from this tick's sample or an earlier one).
    pub(super) estimate: Option<ForceEstimate>,
    /// The measured (tared) contact force, N (0 before taring).
    pub(super) f_meas: f64,
    pub(super) robot: Option<PoseEstimate>,
    pub(super) object: Option<PoseEstimate>,
    /// Polling the tracking failed (safety hears of it as a comms fault).
    pub(super) tracking_error: bool,
}

impl RobotController {
    pub(super) fn clock(&mut self, now: Time) -> TickClock {
        let first = *self.first_tick.get_or_insert(now);
        let dt = self
            .last_tick
            .map(|t| now.secs_since(t))
            .filter(|d| *d > 0.0)
            .unwrap_or(0.01)
            .min(0.1);
        self.last_tick = Some(now);
        let in_grace = now.secs_since(first) < self.cfg.modes.startup_grace;
        TickClock { now, dt, in_grace }
    }

    pub(super) fn sense<H: RobotHal + ?Sized>(&mut self, hal: &mut H, clock: &TickClock) -> Sensed {
        let mut tracking_error = false;
        for _ in 0..MAX_TRACKING_FRAMES_PER_TICK {
            match hal.poll() {
                Ok(Some(s)) => {
                    self.tracking.ingest(&s);
                }
                Ok(None) => break,
                Err(_) => {
                    tracking_error = true;
                    break;
                }
            }
        }
        match hal.read() {
            Ok(sample) => {
                self.read_error = false;
                if let ForceUpdate::Estimate(e) = self.force.update(&sample) {
                    if let Some(noise) = self.force.tare_noise_std() {
                        self.contact.set_measured_noise(noise);
                    }
                    self.contact.set_held_force(self.preload());
                    self.contact.update_with_average(e.tared_n, e.filtered_n);
                }
            }
            // NotReady is "no conversion yet, try next tick" (HalError::is_transient), not a
            // fault; a cell that stays silent trips the staleness watch instead.
            Err(e) => self.read_error = !e.is_transient(),
        }
        let estimate = self.force.last_estimate();
        Sensed {
            estimate,
            f_meas: estimate.map_or(0.0, |e| e.tared_n),
            robot: self.tracking.robot(clock.now),
            object: self.tracking.object(clock.now),
            tracking_error,
        }
    }
}
