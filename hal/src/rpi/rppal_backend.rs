//! The rppal side of the Pi backend (feature `rpi`): opens the I²C bus, PWM channels, GPIO pins
//! and encoder interrupts named by [`RpiConfig`] and hands them to [`compose`].

use super::{PiHal, PwmPin, RpiConfig, RpiError, compose};
use crate::Clock;
use crate::encoder::{EncoderCounts, QuadChannel, QuadratureCounter};
use rppal::gpio::{Gpio, InputPin, OutputPin, Trigger};
use rppal::i2c::I2c;
use rppal::pwm::{Channel, Polarity, Pwm};
use std::sync::Arc;

fn open_err(what: impl Into<String>, e: impl std::fmt::Display) -> RpiError {
    RpiError::Open {
        what: what.into(),
        message: e.to_string(),
    }
}

/// A PWM output as embedded-hal's `SetDutyCycle` (duty in 1/10000).
pub enum RpiPwm {
    /// A hardware channel.
    Hardware(Pwm),
    /// Software PWM on a GPIO at a frequency, Hz.
    Software(OutputPin, f64),
}

/// A PWM write failed.
#[derive(Debug)]
pub struct RpiPwmError(pub String);

impl embedded_hal::pwm::Error for RpiPwmError {
    fn kind(&self) -> embedded_hal::pwm::ErrorKind {
        embedded_hal::pwm::ErrorKind::Other
    }
}

impl embedded_hal::pwm::ErrorType for RpiPwm {
    type Error = RpiPwmError;
}

/// Duty resolution of [`RpiPwm`].
const MAX_DUTY: u16 = 10_000;

impl embedded_hal::pwm::SetDutyCycle for RpiPwm {
    fn max_duty_cycle(&self) -> u16 {
        MAX_DUTY
    }

    fn set_duty_cycle(&mut self, duty: u16) -> Result<(), RpiPwmError> {
        let frac = f64::from(duty.min(MAX_DUTY)) / f64::from(MAX_DUTY);
        match self {
            RpiPwm::Hardware(p) => p
                .set_duty_cycle(frac)
                .map_err(|e| RpiPwmError(e.to_string())),
            RpiPwm::Software(pin, hz) => pin
                .set_pwm_frequency(*hz, frac)
                .map_err(|e| RpiPwmError(e.to_string())),
        }
    }
}

/// Four quadrature counters fed by rppal's GPIO interrupt threads; the pins are held so their
/// interrupts stay armed.
pub struct RpiEncoders {
    counters: [Arc<QuadratureCounter>; 4],
    _pins: Vec<InputPin>,
}

impl RpiEncoders {
    /// The counters (for diagnostics: missed-edge counts).
    pub fn counters(&self) -> &[Arc<QuadratureCounter>; 4] {
        &self.counters
    }
}

impl EncoderCounts for RpiEncoders {
    fn counts(&self) -> [i64; 4] {
        self.counters.counts()
    }
}

/// The Pi robot's HAL with rppal's peripherals.
pub type RpiHal<T, C> = PiHal<I2c, RpiPwm, OutputPin, RpiEncoders, T, C>;

fn channel(c: u8) -> Channel {
    match c {
        0 => Channel::Pwm0,
        1 => Channel::Pwm1,
        2 => Channel::Pwm2,
        // validate() allows 0..=3 only.
        _ => Channel::Pwm3,
    }
}

/// Opens every peripheral of `cfg` and composes the robot HAL (needs a Raspberry Pi with I²C and
/// the PWM overlay enabled, and access to `/dev/gpiochip*`, `/dev/i2c-*`, `/sys/class/pwm`).
pub fn open<T, C: Clock + Clone>(
    cfg: &RpiConfig,
    tracking: T,
    clock: C,
) -> Result<RpiHal<T, C>, RpiError> {
    cfg.validate()?;
    let gpio = Gpio::new().map_err(|e| open_err("GPIO", e))?;
    let mut i2c =
        I2c::with_bus(cfg.i2c_bus).map_err(|e| open_err(format!("I²C bus {}", cfg.i2c_bus), e))?;
    i2c.set_slave_address(u16::from(cfg.fx29.address))
        .map_err(|e| open_err("I²C address", e))?;
    let mut pwm = Vec::with_capacity(4);
    for p in cfg.pwm {
        pwm.push(match p {
            PwmPin::Hardware { channel: c } => RpiPwm::Hardware(
                Pwm::with_frequency(
                    channel(c),
                    cfg.pwm_frequency_hz,
                    0.0,
                    Polarity::Normal,
                    true,
                )
                .map_err(|e| open_err(format!("PWM channel {c}"), e))?,
            ),
            PwmPin::Software { gpio: g } => RpiPwm::Software(
                gpio.get(g)
                    .map_err(|e| open_err(format!("GPIO {g} (software PWM)"), e))?
                    .into_output_low(),
                cfg.pwm_frequency_hz,
            ),
        });
    }
    let mut dir = Vec::with_capacity(4);
    for g in cfg.dir_gpio {
        dir.push(
            gpio.get(g)
                .map_err(|e| open_err(format!("GPIO {g} (direction)"), e))?
                .into_output_low(),
        );
    }
    let counters: [Arc<QuadratureCounter>; 4] =
        std::array::from_fn(|_| Arc::new(QuadratureCounter::new()));
    let mut pins = Vec::with_capacity(8);
    for (wheel, [a, b]) in cfg.encoder_gpio.into_iter().enumerate() {
        let mut pa = gpio
            .get(a)
            .map_err(|e| open_err(format!("GPIO {a} (encoder A)"), e))?
            .into_input_pullup();
        let mut pb = gpio
            .get(b)
            .map_err(|e| open_err(format!("GPIO {b} (encoder B)"), e))?
            .into_input_pullup();
        let counter = &counters[wheel];
        counter.set_levels(pa.is_high(), pb.is_high());
        for (pin, ch, g) in [(&mut pa, QuadChannel::A, a), (&mut pb, QuadChannel::B, b)] {
            let c = counter.clone();
            pin.set_async_interrupt(Trigger::Both, None, move |ev| {
                c.edge(ch, ev.trigger == Trigger::RisingEdge);
            })
            .map_err(|e| open_err(format!("GPIO {g} interrupt"), e))?;
        }
        pins.push(pa);
        pins.push(pb);
    }
    let to4 = |what: &str, n: usize| open_err(what, format!("{n} of 4 opened"));
    let n = pwm.len();
    let pwm: [RpiPwm; 4] = pwm.try_into().map_err(|_| to4("PWM", n))?;
    let n = dir.len();
    let dir: [OutputPin; 4] = dir.try_into().map_err(|_| to4("direction pins", n))?;
    let encoders = RpiEncoders {
        counters,
        _pins: pins,
    };
    compose(cfg, i2c, pwm, dir, encoders, tracking, clock)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ManualClock;
    use crate::mock::MockTracking;

    #[test]
    fn off_a_pi_open_fails_with_a_clear_error() {
        let on_pi = std::fs::read_to_string("/proc/device-tree/model")
            .is_ok_and(|m| m.contains("Raspberry Pi"));
        if on_pi {
            return;
        }
        let clock = ManualClock::default();
        let e = open(
            &RpiConfig::default(),
            MockTracking::new(clock.clone()),
            clock,
        )
        .err()
        .expect("no Pi peripherals here");
        assert!(matches!(e, RpiError::Open { .. }), "{e}");
        assert!(!e.to_string().is_empty());
    }
}
