//! Open-loop wheel motors on PWM + direction pins, generic over the embedded-hal 1.0 traits
//! (`SetDutyCycle`, `OutputPin`), so a Raspberry Pi runs it with rppal's pins (rppal's feature
//! `embedded-hal`) and tests run it with embedded-hal-mock.
//!
//! Speed maps linearly to duty: `|ω| / max_speed_rad_s` of the full duty cycle; the direction pin
//! is low for forward (`ω ≥ 0`) unless the wheel is inverted. Commands beyond `max_speed_rad_s`
//! are scaled down together, so the robot keeps its direction of motion. This backend has no
//! encoders: [`Motors::wheel_speeds`] returns the *applied* (scaled) command — open loop, as the
//! reading's doc says; use a motor controller with encoders (e.g. over CAN) for feedback.

use crate::{Clock, Device, HalError, Motors, WheelReading, check_wheel_command};
use embedded_hal::digital::{OutputPin, PinState};
use embedded_hal::pwm::SetDutyCycle;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// PWM motor parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PwmMotorsConfig {
    /// Wheel speed at 100 % duty, rad/s.
    pub max_speed_rad_s: f64,
    /// Per wheel (FL, FR, RL, RR): the motor is mounted reversed.
    pub invert: [bool; 4],
}

impl Default for PwmMotorsConfig {
    fn default() -> Self {
        Self {
            max_speed_rad_s: 20.0,
            invert: [false; 4],
        }
    }
}

/// A bad PWM motor configuration value.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("PwmMotorsConfig.max_speed_rad_s = {0}: must be finite and > 0 rad/s")]
pub struct PwmMotorsConfigError(pub f64);

impl PwmMotorsConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), PwmMotorsConfigError> {
        if self.max_speed_rad_s.is_finite() && self.max_speed_rad_s > 0.0 {
            Ok(())
        } else {
            Err(PwmMotorsConfigError(self.max_speed_rad_s))
        }
    }
}

/// Four PWM channels and four direction pins, order FL, FR, RL, RR.
pub struct PwmMotors<P, D, C> {
    pwm: [P; 4],
    dir: [D; 4],
    clock: C,
    cfg: PwmMotorsConfig,
    max_duty: [u16; 4],
    applied: [f64; 4],
}

fn io(index: usize, what: &str, kind: impl std::fmt::Debug) -> HalError {
    HalError::Io {
        device: Device::Motors,
        message: format!("wheel {index} {what}: {kind:?}"),
    }
}

impl<P: SetDutyCycle, D: OutputPin, C: Clock> PwmMotors<P, D, C> {
    /// Wraps the channels and pins; reads each channel's maximum duty once.
    pub fn new(pwm: [P; 4], dir: [D; 4], clock: C, cfg: PwmMotorsConfig) -> Result<Self, HalError> {
        cfg.validate().map_err(|e| HalError::InvalidCommand {
            device: Device::Motors,
            index: 0,
            value: e.0,
        })?;
        let max_duty = std::array::from_fn(|i| pwm[i].max_duty_cycle());
        Ok(Self {
            pwm,
            dir,
            clock,
            cfg,
            max_duty,
            applied: [0.0; 4],
        })
    }

    fn apply(&mut self, rad_s: [f64; 4]) -> Result<(), HalError> {
        let peak = rad_s.iter().fold(0.0f64, |m, w| m.max(w.abs()));
        let scale = if peak > self.cfg.max_speed_rad_s {
            self.cfg.max_speed_rad_s / peak
        } else {
            1.0
        };
        for (i, w) in rad_s.iter().enumerate() {
            let w = w * scale;
            let reverse = (w < 0.0) != self.cfg.invert[i];
            let state = if reverse {
                PinState::High
            } else {
                PinState::Low
            };
            self.dir[i]
                .set_state(state)
                .map_err(|e| io(i, "direction pin", embedded_hal::digital::Error::kind(&e)))?;
            let frac = (w.abs() / self.cfg.max_speed_rad_s).min(1.0);
            let duty = (frac * f64::from(self.max_duty[i])).round() as u16;
            self.pwm[i]
                .set_duty_cycle(duty)
                .map_err(|e| io(i, "PWM", embedded_hal::pwm::Error::kind(&e)))?;
            self.applied[i] = w;
        }
        Ok(())
    }

    /// Gives the channels and pins back.
    pub fn release(self) -> ([P; 4], [D; 4]) {
        (self.pwm, self.dir)
    }
}

impl<P: SetDutyCycle, D: OutputPin, C: Clock> Motors for PwmMotors<P, D, C> {
    fn set_wheel_speeds(&mut self, rad_s: [f64; 4]) -> Result<(), HalError> {
        if let Err(e) = check_wheel_command(&rad_s) {
            let _ = self.apply([0.0; 4]);
            return Err(e);
        }
        self.apply(rad_s)
    }

    /// Open loop: the applied command, stamped now.
    fn wheel_speeds(&mut self) -> Result<WheelReading, HalError> {
        Ok(WheelReading {
            stamp: self.clock.now(),
            rad_s: self.applied,
        })
    }

    fn stop(&mut self) -> Result<(), HalError> {
        self.apply([0.0; 4])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ManualClock;
    use embedded_hal_mock::eh1::MockError;
    use embedded_hal_mock::eh1::digital::{Mock as Pin, State, Transaction as PinT};
    use embedded_hal_mock::eh1::pwm::{Mock as Pwm, Transaction as PwmT};

    fn pwm(duties: &[u16]) -> Pwm {
        let mut t = vec![PwmT::max_duty_cycle(1000)];
        t.extend(duties.iter().map(|d| PwmT::set_duty_cycle(*d)));
        Pwm::new(&t)
    }

    fn pin(states: &[State]) -> Pin {
        Pin::new(&states.iter().map(|s| PinT::set(*s)).collect::<Vec<_>>())
    }

    #[test]
    fn speeds_map_to_duty_and_direction_and_saturate_together() {
        use State::{High as H, Low as L};
        let cfg = PwmMotorsConfig {
            max_speed_rad_s: 10.0,
            invert: [false, true, false, false],
        };
        // Command 1: [5, 5, −2.5, 0] → duty 500, 500, 250, 0; FR inverted → High.
        // Command 2: [40, −20, 0, 10] peaks at 40 → scaled ×¼ → [10, −5, 0, 2.5].
        // Stop: zeros, forward.
        let pwms = [
            pwm(&[500, 1000, 0]),
            pwm(&[500, 500, 0]),
            pwm(&[250, 0, 0]),
            pwm(&[0, 250, 0]),
        ];
        let pins = [
            pin(&[L, L, L]),
            pin(&[H, L, H]),
            pin(&[H, L, L]),
            pin(&[L, L, L]),
        ];
        let clock = ManualClock::default();
        let mut m = PwmMotors::new(pwms, pins, clock, cfg).unwrap();
        m.set_wheel_speeds([5.0, 5.0, -2.5, 0.0]).unwrap();
        m.set_wheel_speeds([40.0, -20.0, 0.0, 10.0]).unwrap();
        assert_eq!(m.wheel_speeds().unwrap().rad_s, [10.0, -5.0, 0.0, 2.5]);
        m.stop().unwrap();
        let (pwms, pins) = m.release();
        for mut p in pwms {
            p.done();
        }
        for mut p in pins {
            p.done();
        }
    }

    #[test]
    fn pin_errors_and_nan_commands() {
        use State::Low as L;
        let err = MockError::Io(std::io::ErrorKind::BrokenPipe);
        let pwms = [pwm(&[0]), pwm(&[0]), pwm(&[0]), pwm(&[0])];
        let mut bad_pin = vec![PinT::set(L)];
        bad_pin.push(PinT::set(L).with_error(err));
        let pins = [Pin::new(&bad_pin), pin(&[L]), pin(&[L]), pin(&[L])];
        let mut m = PwmMotors::new(pwms, pins, ManualClock::default(), Default::default()).unwrap();
        // NaN: rejected, wheels stopped (zero duty on all).
        let e = m.set_wheel_speeds([0.0, f64::NAN, 0.0, 0.0]).unwrap_err();
        assert!(matches!(e, HalError::InvalidCommand { index: 1, .. }));
        // The next command hits the failing pin.
        let e = m.set_wheel_speeds([1.0; 4]).unwrap_err();
        assert!(
            matches!(
                e,
                HalError::Io {
                    device: Device::Motors,
                    ..
                }
            ),
            "{e}"
        );
        let (pwms, pins) = m.release();
        for mut p in pwms {
            p.done();
        }
        for mut p in pins {
            p.done();
        }
    }
}
