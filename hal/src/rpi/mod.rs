//! The Raspberry Pi backend: the FX29 load cell on the Pi's I²C bus, four wheel motors on PWM +
//! direction GPIO pins, and four quadrature wheel encoders on GPIO interrupts, bundled into one
//! robot [`Hal`] with whatever tracking feed the robot has (over the network).
//!
//! The pin map is [`RpiConfig`] (serde, validated). The composition, [`compose`], is generic
//! over the embedded-hal 1.0 traits and tested here with embedded-hal-mock; opening the real
//! peripherals with rppal (feature `rpi`) is `open`. rppal 0.22 implements embedded-hal's
//! `I2c` and `OutputPin` but not `SetDutyCycle`, so `RpiPwm` (feature `rpi`) adapts its hardware
//! PWM channels and its software PWM on any GPIO.

#[cfg(feature = "rpi")]
mod rppal_backend;

#[cfg(feature = "rpi")]
pub use rppal_backend::{RpiEncoders, RpiHal, RpiPwm, RpiPwmError, open};

use crate::encoder::{EncodedMotors, EncoderConfig, EncoderConfigError, EncoderCounts};
use crate::fx29::{Fx29, Fx29Config, Fx29ConfigError};
use crate::pwm_motors::{PwmMotors, PwmMotorsConfig};
use crate::{Clock, Hal, HalError};
use embedded_hal::digital::OutputPin;
use embedded_hal::i2c::I2c;
use embedded_hal::pwm::SetDutyCycle;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Where one wheel's PWM signal comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum PwmPin {
    /// A hardware PWM channel 0..=3 (Pi 5: four channels; earlier Pis: 0 and 1). Which GPIO
    /// carries it is set by the `pwm` / `pwm-2chan` device-tree overlay (e.g. PWM0 on GPIO 18,
    /// PWM1 on GPIO 19).
    Hardware {
        /// Channel number.
        channel: u8,
    },
    /// Software PWM on a GPIO (rppal's PWM thread; more jitter, fine for a motor driver).
    Software {
        /// BCM GPIO number.
        gpio: u8,
    },
}

/// The Pi backend's pin map and parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RpiConfig {
    /// I²C bus of the FX29 (`/dev/i2c-N`; bus 1 is GPIO 2/3 on the header).
    pub i2c_bus: u8,
    /// The load cell.
    pub fx29: Fx29Config,
    /// PWM → wheel speed mapping.
    pub motors: PwmMotorsConfig,
    /// PWM signal per wheel, FL, FR, RL, RR.
    pub pwm: [PwmPin; 4],
    /// PWM frequency, Hz.
    pub pwm_frequency_hz: f64,
    /// Direction pin per wheel (BCM GPIO), FL, FR, RL, RR.
    pub dir_gpio: [u8; 4],
    /// Encoder channels `[A, B]` per wheel (BCM GPIO), FL, FR, RL, RR.
    pub encoder_gpio: [[u8; 2]; 4],
    /// Encoder resolution and direction.
    pub encoder: EncoderConfig,
}

impl Default for RpiConfig {
    fn default() -> Self {
        Self {
            i2c_bus: 1,
            fx29: Fx29Config::default(),
            motors: PwmMotorsConfig::default(),
            // Two hardware channels for the front wheels, software PWM for the rear ones, so
            // the default works on every Pi with the `pwm-2chan` overlay.
            pwm: [
                PwmPin::Hardware { channel: 0 },
                PwmPin::Hardware { channel: 1 },
                PwmPin::Software { gpio: 16 },
                PwmPin::Software { gpio: 26 },
            ],
            pwm_frequency_hz: 1000.0,
            dir_gpio: [5, 6, 23, 24],
            encoder_gpio: [[17, 27], [22, 10], [9, 11], [20, 21]],
            encoder: EncoderConfig::default(),
        }
    }
}

/// A bad Pi configuration, or a peripheral that could not be opened.
#[derive(Debug, Error)]
pub enum RpiError {
    /// A pin-map value.
    #[error("RpiConfig.{field}: {message}")]
    Config {
        /// The field.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The load-cell configuration.
    #[error("RpiConfig.fx29: {0}")]
    Fx29(#[from] Fx29ConfigError),
    /// The encoder configuration.
    #[error("RpiConfig.encoder: {0}")]
    Encoder(#[from] EncoderConfigError),
    /// The motors (configuration or first access).
    #[error("RpiConfig.motors: {0}")]
    Motors(#[from] HalError),
    /// A peripheral could not be opened (not a Pi, no permission, overlay missing …).
    #[error("{what}: {message}")]
    Open {
        /// Which peripheral.
        what: String,
        /// What rppal said.
        message: String,
    },
}

/// Highest BCM GPIO number on the 40-pin header.
pub const MAX_GPIO: u8 = 27;

impl RpiConfig {
    /// Checks every field: GPIOs on the header, used once, not the I²C-1 pins 2/3; hardware
    /// channels 0..=3 used once; positive frequency; the parts' own checks.
    pub fn validate(&self) -> Result<(), RpiError> {
        let cfg = |field, message: String| Err(RpiError::Config { field, message });
        self.fx29.validate()?;
        self.encoder.validate()?;
        if let Err(e) = self.motors.validate() {
            return cfg("motors", e.to_string());
        }
        if !(self.pwm_frequency_hz.is_finite()
            && self.pwm_frequency_hz > 0.0
            && self.pwm_frequency_hz <= 100_000.0)
        {
            return cfg(
                "pwm_frequency_hz",
                format!("{} must be in (0, 100000] Hz", self.pwm_frequency_hz),
            );
        }
        let mut used: [Option<&'static str>; MAX_GPIO as usize + 1] = [None; MAX_GPIO as usize + 1];
        let mut claim = |field: &'static str, gpio: u8| -> Result<(), RpiError> {
            if gpio > MAX_GPIO {
                return cfg(field, format!("GPIO {gpio} is not on the header (0..=27)"));
            }
            if self.i2c_bus == 1 && (gpio == 2 || gpio == 3) {
                return cfg(field, format!("GPIO {gpio} is I²C bus 1 (SDA/SCL)"));
            }
            if let Some(other) = used[gpio as usize] {
                return cfg(field, format!("GPIO {gpio} is already used by {other}"));
            }
            used[gpio as usize] = Some(field);
            Ok(())
        };
        for g in self.dir_gpio {
            claim("dir_gpio", g)?;
        }
        for [a, b] in self.encoder_gpio {
            claim("encoder_gpio", a)?;
            claim("encoder_gpio", b)?;
        }
        let mut channels = [false; 4];
        for p in self.pwm {
            match p {
                PwmPin::Software { gpio } => claim("pwm", gpio)?,
                PwmPin::Hardware { channel } => {
                    let Some(slot) = channels.get_mut(usize::from(channel)) else {
                        return cfg("pwm", format!("hardware PWM channel {channel} (0..=3)"));
                    };
                    if *slot {
                        return cfg("pwm", format!("hardware PWM channel {channel} used twice"));
                    }
                    *slot = true;
                }
            }
        }
        Ok(())
    }
}

/// The motors of the Pi backend: PWM + direction pins, with encoder feedback.
pub type PiMotors<P, D, E, C> = EncodedMotors<PwmMotors<P, D, C>, E, C>;

/// The Pi robot's HAL over any embedded-hal parts.
pub type PiHal<I, P, D, E, T, C> = Hal<PiMotors<P, D, E, C>, Fx29<I, C>, T, C>;

/// Builds the robot HAL from its parts (generic: rppal's on a Pi, mocks in tests). The motors
/// are stopped once, so a restarted robot never keeps a previous run's duty cycle.
pub fn compose<I, P, D, E, T, C>(
    cfg: &RpiConfig,
    i2c: I,
    pwm: [P; 4],
    dir: [D; 4],
    encoders: E,
    tracking: T,
    clock: C,
) -> Result<PiHal<I, P, D, E, T, C>, RpiError>
where
    I: I2c,
    P: SetDutyCycle,
    D: OutputPin,
    E: EncoderCounts,
    C: Clock + Clone,
{
    cfg.validate()?;
    let motors = PwmMotors::new(pwm, dir, clock.clone(), cfg.motors.clone())?;
    let mut motors = EncodedMotors::new(motors, encoders, clock.clone(), cfg.encoder.clone())?;
    crate::Motors::stop(&mut motors)?;
    let load_cell = Fx29::new(i2c, clock.clone(), cfg.fx29.clone())?;
    Ok(Hal::new(motors, load_cell, tracking, clock))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::encoder::QuadratureCounter;
    use crate::mock::MockTracking;
    use crate::{LoadCell, ManualClock, Motors, SampleStatus};
    use embedded_hal_mock::eh1::digital::{Mock as Pin, State, Transaction as PinT};
    use embedded_hal_mock::eh1::i2c::{Mock as I2cMock, Transaction as I2cT};
    use embedded_hal_mock::eh1::pwm::{Mock as Pwm, Transaction as PwmT};
    use std::sync::Arc;

    #[test]
    fn default_pin_map_is_valid_and_round_trips_through_serde() {
        let c = RpiConfig::default();
        c.validate().unwrap();
        let json = serde_json::to_string(&c).unwrap();
        assert!(
            json.contains(r#"{"kind":"hardware","channel":0}"#),
            "{json}"
        );
        assert!(json.contains(r#"{"kind":"software","gpio":16}"#), "{json}");
        let back: RpiConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, c);
        // Partial files take the defaults; unknown keys are refused.
        let partial: RpiConfig = serde_json::from_str(r#"{"i2c_bus": 0}"#).unwrap();
        assert_eq!(partial.dir_gpio, c.dir_gpio);
        assert!(serde_json::from_str::<RpiConfig>(r#"{"i2c": 0}"#).is_err());
    }

    #[test]
    fn validation_names_the_bad_pin() {
        let bad = |f: &dyn Fn(&mut RpiConfig)| {
            let mut c = RpiConfig::default();
            f(&mut c);
            c.validate().unwrap_err().to_string()
        };
        let e = bad(&|c| c.dir_gpio[2] = 17);
        assert!(
            e.contains("GPIO 17 is already used by dir_gpio") || e.contains("GPIO 17"),
            "{e}"
        );
        assert!(bad(&|c| c.encoder_gpio[0][0] = 2).contains("I²C"));
        assert!(bad(&|c| c.dir_gpio[0] = 40).contains("not on the header"));
        assert!(bad(&|c| c.pwm[1] = PwmPin::Hardware { channel: 0 }).contains("used twice"));
        assert!(bad(&|c| c.pwm[1] = PwmPin::Hardware { channel: 7 }).contains("channel 7"));
        assert!(bad(&|c| c.pwm[2] = PwmPin::Software { gpio: 5 }).contains("GPIO 5"));
        assert!(bad(&|c| c.pwm_frequency_hz = 0.0).contains("pwm_frequency_hz"));
        assert!(bad(&|c| c.fx29.address = 0x90).contains("fx29"));
        assert!(bad(&|c| c.encoder.counts_per_rev = -1.0).contains("counts_per_rev"));
        assert!(bad(&|c| c.motors.max_speed_rad_s = 0.0).contains("motors"));
    }

    #[test]
    fn composed_hal_drives_pwm_reads_fx29_and_measures_encoders() {
        use State::{High as H, Low as L};
        let clock = ManualClock::default();
        let cfg = RpiConfig {
            motors: PwmMotorsConfig {
                max_speed_rad_s: 10.0,
                invert: [false; 4],
            },
            encoder: EncoderConfig {
                counts_per_rev: 400.0,
                ..Default::default()
            },
            ..Default::default()
        };
        // The initial stop, then [5, -5, 0, 10].
        let pwm = |d: u16| {
            Pwm::new(&[
                PwmT::max_duty_cycle(1000),
                PwmT::set_duty_cycle(0),
                PwmT::set_duty_cycle(d),
            ])
        };
        let pin = |s: State| Pin::new(&[PinT::set(L), PinT::set(s)]);
        let pwms = [pwm(500), pwm(500), pwm(0), pwm(1000)];
        let pins = [pin(L), pin(H), pin(L), pin(L)];
        let i2c = I2cMock::new(&[
            I2cT::write(0x28, vec![]),
            I2cT::read(0x28, vec![0x03 + 0x05, 0xE8]), // 1000 + 0x500 counts
            I2cT::write(0x28, vec![]),
        ]);
        let counters: [Arc<QuadratureCounter>; 4] =
            std::array::from_fn(|_| Arc::new(QuadratureCounter::new()));
        let mock_tracking = MockTracking::new(clock.clone());
        let mut hal = compose(
            &cfg,
            i2c,
            pwms,
            pins,
            counters.clone(),
            mock_tracking,
            clock.clone(),
        )
        .unwrap();
        hal.set_wheel_speeds([5.0, -5.0, 0.0, 10.0]).unwrap();
        assert!(matches!(
            hal.load_cell.read(),
            Err(HalError::NotReady { .. })
        ));
        let s = hal.load_cell.read().unwrap();
        assert_eq!(s.status, SampleStatus::Valid);
        assert!((s.force_n - 0x500 as f64 * 44.48 / 14000.0).abs() < 1e-9);
        assert!(
            hal.motors.wheel_speeds().is_err(),
            "first encoder read is NotReady"
        );
        clock.advance(std::time::Duration::from_millis(10));
        for _ in 0..10 {
            // 40 counts forward on FL in 10 ms.
            counters[0].edge(crate::encoder::QuadChannel::A, true);
            counters[0].edge(crate::encoder::QuadChannel::B, true);
            counters[0].edge(crate::encoder::QuadChannel::A, false);
            counters[0].edge(crate::encoder::QuadChannel::B, false);
        }
        let w = hal.motors.wheel_speeds().unwrap();
        assert!((w.rad_s[0] - 40.0 / 400.0 * std::f64::consts::TAU / 0.01).abs() < 1e-9);
        let (pwm_motors, _) = hal.motors.release();
        let (pwms, pins) = pwm_motors.release();
        for mut p in pwms {
            p.done();
        }
        for mut p in pins {
            p.done();
        }
        hal.load_cell.release().done();
    }
}
