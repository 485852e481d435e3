//! TE FX29 load cell on I²C (docs/architecture.md §8), generic over `embedded_hal::i2c::I2c` so the
//! same driver runs on a Raspberry Pi (rppal), a Linux i2c-dev, or embedded-hal-mock in tests.
//!
//! Protocol: a zero-length write to the address requests a measurement; reading two bytes
//! returns it big-endian with the status in the top two bits of the first byte
//! (0 = valid, 1 = command mode, 2 = stale, 3 = diagnostic fault) and 14 bits of counts:
//! `counts = ((b0 & 0x3F) << 8) | b1`, `F = (counts − zero) · F_FS / span` with the K0 parts'
//! zero at 1000 and span 14000 counts.
//!
//! [`Fx29::read`] never waits for a conversion: it reads the result of the request made by the
//! previous call, then requests the next one. At 100 Hz the ~1 ms conversion is long done by then;
//! if not, the sensor says "stale" and the sample is marked so. The first call only requests and
//! returns [`HalError::NotReady`].

use crate::{Clock, Device, ForceSample, HalError, LoadCell, SampleStatus};
use embedded_hal::i2c::I2c;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// FX29 parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Fx29Config {
    /// 7-bit I²C address (0x28 for K0 parts).
    pub address: u8,
    /// Force at full scale, N (the 10 lbf part: 44.48 N).
    pub full_scale_n: f64,
    /// Counts at zero force, counts.
    pub zero_counts: u16,
    /// Counts from zero to full scale, counts.
    pub span_counts: u16,
}

impl Default for Fx29Config {
    fn default() -> Self {
        Self {
            address: 0x28,
            full_scale_n: 44.48,
            zero_counts: 1000,
            span_counts: 14000,
        }
    }
}

/// A bad FX29 configuration value.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("Fx29Config.{field} = {value}: must be {expected}")]
pub struct Fx29ConfigError {
    /// The field.
    pub field: &'static str,
    /// The value.
    pub value: f64,
    /// What it must be.
    pub expected: &'static str,
}

impl Fx29Config {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), Fx29ConfigError> {
        if self.address > 0x7F {
            return Err(Fx29ConfigError {
                field: "address",
                value: f64::from(self.address),
                expected: "a 7-bit address (≤ 0x7F)",
            });
        }
        if !(self.full_scale_n.is_finite() && self.full_scale_n > 0.0) {
            return Err(Fx29ConfigError {
                field: "full_scale_n",
                value: self.full_scale_n,
                expected: "finite and > 0 N",
            });
        }
        if self.span_counts == 0
            || u32::from(self.zero_counts) + u32::from(self.span_counts) > 0x3FFF
        {
            return Err(Fx29ConfigError {
                field: "span_counts",
                value: f64::from(self.span_counts),
                expected: "> 0 with zero_counts + span_counts ≤ 16383 (14 bits)",
            });
        }
        Ok(())
    }

    /// Decodes the two measurement bytes into status and force, N.
    pub fn decode(&self, b: [u8; 2]) -> (SampleStatus, f64) {
        let status = match b[0] >> 6 {
            0 => SampleStatus::Valid,
            2 => SampleStatus::Stale,
            // 1 = command mode (not a measurement), 3 = diagnostic fault.
            _ => SampleStatus::Fault,
        };
        let counts = (u16::from(b[0] & 0x3F) << 8) | u16::from(b[1]);
        let force = (f64::from(counts) - f64::from(self.zero_counts)) * self.full_scale_n
            / f64::from(self.span_counts);
        (status, force)
    }
}

/// FX29 driver.
#[derive(Debug)]
pub struct Fx29<I, C> {
    i2c: I,
    clock: C,
    cfg: Fx29Config,
    requested: bool,
}

fn bus_error<E: embedded_hal::i2c::Error>(e: &E) -> HalError {
    HalError::Bus {
        device: Device::LoadCell,
        message: format!("I²C: {:?}", e.kind()),
    }
}

impl<I: I2c, C: Clock> Fx29<I, C> {
    /// A driver on `i2c`, stamping with `clock`. Errors when the config is invalid.
    pub fn new(i2c: I, clock: C, cfg: Fx29Config) -> Result<Self, Fx29ConfigError> {
        cfg.validate()?;
        Ok(Self {
            i2c,
            clock,
            cfg,
            requested: false,
        })
    }

    /// Gives the bus back.
    pub fn release(self) -> I {
        self.i2c
    }

    fn request(&mut self) -> Result<(), HalError> {
        self.requested = false;
        self.i2c
            .write(self.cfg.address, &[])
            .map_err(|e| bus_error(&e))?;
        self.requested = true;
        Ok(())
    }
}

impl<I: I2c, C: Clock> LoadCell for Fx29<I, C> {
    fn read(&mut self) -> Result<ForceSample, HalError> {
        if !self.requested {
            self.request()?;
            return Err(HalError::NotReady {
                device: Device::LoadCell,
            });
        }
        let mut b = [0u8; 2];
        let stamp = self.clock.now();
        if let Err(e) = self.i2c.read(self.cfg.address, &mut b) {
            // Next call starts over with a fresh request.
            self.requested = false;
            return Err(bus_error(&e));
        }
        let (status, force_n) = self.cfg.decode(b);
        self.request()?;
        Ok(ForceSample {
            stamp,
            force_n,
            status,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ManualClock, Time};
    use embedded_hal::i2c::{ErrorKind, NoAcknowledgeSource};
    use embedded_hal_mock::eh1::i2c::{Mock, Transaction as T};

    const A: u8 = 0x28;

    fn bytes(status: u8, counts: u16) -> Vec<u8> {
        vec![(status << 6) | (counts >> 8) as u8, (counts & 0xFF) as u8]
    }

    #[test]
    fn decodes_zero_full_scale_and_status() {
        let c = Fx29Config::default();
        assert_eq!(c.decode([0x03, 0xE8]), (SampleStatus::Valid, 0.0)); // 1000 counts
        let (s, f) = c.decode([0x3A, 0x98]); // 15000 counts
        assert_eq!(s, SampleStatus::Valid);
        assert!((f - 44.48).abs() < 1e-12);
        assert_eq!(c.decode([0x80 | 0x03, 0xE8]).0, SampleStatus::Stale);
        assert_eq!(c.decode([0xC0 | 0x03, 0xE8]).0, SampleStatus::Fault);
        assert_eq!(c.decode([0x40 | 0x03, 0xE8]).0, SampleStatus::Fault);
        // Below zero counts: a negative (pulling) force.
        assert!(c.decode([0x01, 0xF4]).1 < 0.0);
    }

    #[test]
    fn request_then_read_cycle() {
        let clock = ManualClock::new(Time::from_millis(3));
        let ex = [
            T::write(A, vec![]),
            T::read(A, bytes(0, 1000 + 1400)),
            T::write(A, vec![]),
            T::read(A, bytes(2, 1000 + 1400)),
            T::write(A, vec![]),
        ];
        let mut dev = Fx29::new(Mock::new(&ex), clock.clone(), Fx29Config::default()).unwrap();
        assert_eq!(
            dev.read(),
            Err(HalError::NotReady {
                device: Device::LoadCell
            })
        );
        let s = dev.read().unwrap();
        assert_eq!(
            (s.status, s.stamp),
            (SampleStatus::Valid, Time::from_millis(3))
        );
        assert!((s.force_n - 4.448).abs() < 1e-12);
        assert_eq!(dev.read().unwrap().status, SampleStatus::Stale);
        dev.release().done();
    }

    #[test]
    fn command_mode_and_diagnostic_answers_are_faults_not_forces() {
        // Status 1: the part is in command mode (after a power-up with the command window open),
        // status 3: diagnostic fault. Both come back as Fault samples, never as valid forces.
        let ex = [
            T::write(A, vec![]),
            T::read(A, bytes(1, 1000 + 700)),
            T::write(A, vec![]),
            T::read(A, bytes(3, 1000)),
            T::write(A, vec![]),
            T::read(A, bytes(0, 1000 + 700)),
            T::write(A, vec![]),
        ];
        let mut dev = Fx29::new(
            Mock::new(&ex),
            ManualClock::default(),
            Fx29Config::default(),
        )
        .unwrap();
        assert!(dev.read().unwrap_err().is_transient());
        let s = dev.read().unwrap();
        assert_eq!(s.status, SampleStatus::Fault);
        assert!(!s.is_usable());
        assert_eq!(dev.read().unwrap().status, SampleStatus::Fault);
        let s = dev.read().unwrap();
        assert!(s.is_usable() && (s.force_n - 700.0 * 44.48 / 14000.0).abs() < 1e-12);
        dev.release().done();
    }

    #[test]
    fn bus_errors_are_reported_and_recovered_from() {
        let nack = ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address);
        let ex = [
            T::write(A, vec![]).with_error(nack),
            T::write(A, vec![]),
            T::read(A, bytes(0, 1000)).with_error(ErrorKind::Bus),
            T::write(A, vec![]),
            T::read(A, bytes(0, 1000)),
            T::write(A, vec![]),
        ];
        let mut dev = Fx29::new(
            Mock::new(&ex),
            ManualClock::default(),
            Fx29Config::default(),
        )
        .unwrap();
        assert!(matches!(
            dev.read(),
            Err(HalError::Bus {
                device: Device::LoadCell,
                ..
            })
        ));
        assert!(matches!(dev.read(), Err(HalError::NotReady { .. })));
        let e = dev.read().unwrap_err();
        assert!(e.to_string().contains("Bus"), "{e}");
        assert!(!e.is_transient());
        assert!(matches!(dev.read(), Err(HalError::NotReady { .. })));
        assert_eq!(dev.read().unwrap().force_n, 0.0);
        dev.release().done();
    }

    /// A bus that fails everything; unlike the mock it may be dropped unchecked.
    struct NoBus;
    impl embedded_hal::i2c::ErrorType for NoBus {
        type Error = ErrorKind;
    }
    impl I2c for NoBus {
        fn transaction(
            &mut self,
            _address: u8,
            _operations: &mut [embedded_hal::i2c::Operation<'_>],
        ) -> Result<(), ErrorKind> {
            Err(ErrorKind::Other)
        }
    }

    #[test]
    fn config_validation() {
        assert!(Fx29Config::default().validate().is_ok());
        let bad = Fx29Config {
            address: 0x80,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "address");
        let bad = Fx29Config {
            zero_counts: 3000,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "span_counts");
        let bad = Fx29Config {
            full_scale_n: f64::NAN,
            ..Default::default()
        };
        assert!(Fx29::new(NoBus, ManualClock::default(), bad).is_err());
    }
}
