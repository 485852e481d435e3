//! "A simulated robot over LCM": the HAL of a robot process whose body lives in the world
//! process. Motors publish `wheel_command`s; encoders and the load cell read the world's
//! `robot_sensors`; tracking reads the `TRACKING` frames ([`super::tracking::LcmRobotTracking`],
//! which a hardware robot with motion capture uses too); the clock is the process's own monotonic
//! clock. Sample times are moved onto that clock by the estimated clock offset
//! ([`super::tracking::ClockOffset`]). A world that falls silent leaves the samples' stamps old,
//! and the controller's watchdogs stop the robot.

use super::tracking::{ClockOffset, LcmRobotTracking};
use crate::channels::{TRACKING, sensors_channel, wheel_channel};
use anyhow::Result;
use comms::{Bus, ForceStatus, Message, Receiver, RobotSensorsMsg, WheelCommandMsg};
use hal::{
    Clock, Device, ForceSample, HalError, LoadCell, MonotonicClock, Motors, SampleStatus, Time,
    Tracking, TrackingSample, WheelReading, check_wheel_command,
};

/// The HAL of robot `index` over LCM.
pub struct LcmRobotHal {
    index: usize,
    bus: Box<dyn Bus>,
    channel_cmd: String,
    rx_sensors: Box<dyn Receiver>,
    tracking: LcmRobotTracking,
    clock: MonotonicClock,
    /// Newest sensor message, its force and wheel stamps on our clock.
    sensors: Option<(RobotSensorsMsg, Time, Time)>,
    /// World stamp of the force sample returned last (a repeat is `Stale`).
    last_force: Option<f64>,
    offset: ClockOffset,
    /// Commands that could not be sent (counted, logged once).
    pub send_errors: u64,
}

impl LcmRobotHal {
    /// The HAL of robot `index` of `n` on `bus` (its own endpoint), with `clock`.
    pub fn new(
        index: usize,
        n: usize,
        mut bus: Box<dyn Bus>,
        clock: MonotonicClock,
    ) -> Result<Self> {
        Ok(Self {
            index,
            channel_cmd: wheel_channel(index),
            rx_sensors: bus.subscribe(&sensors_channel(index))?,
            tracking: LcmRobotTracking::new(bus.subscribe(TRACKING)?, index, n, clock),
            bus,
            clock,
            sensors: None,
            last_force: None,
            offset: ClockOffset::default(),
            send_errors: 0,
        })
    }

    /// Reads what arrived; true when a force sample not yet returned by `read` is waiting.
    pub fn sensors_ready(&mut self) -> bool {
        self.drain_sensors();
        self.sensors
            .as_ref()
            .is_some_and(|(m, _, _)| self.last_force != Some(m.force_stamp))
    }

    fn drain_sensors(&mut self) {
        let now = self.clock.now();
        while let Some(env) = self.rx_sensors.try_recv() {
            if let Message::RobotSensors(m) = env.msg
                && m.robot as usize == self.index
                && env.sender == crate::channels::WORLD_ID
            {
                self.offset.observe(now, env.sent_at);
                let fs = self.offset.local(now, m.force_stamp);
                let ws = self.offset.local(now, m.wheel_stamp);
                // Keep the stamp of a force sample already seen (the world repeats it).
                let fs = match &self.sensors {
                    Some((old, t, _)) if old.force_stamp == m.force_stamp => *t,
                    _ => fs,
                };
                self.sensors = Some((m, fs, ws));
            }
        }
    }
}

impl Motors for LcmRobotHal {
    fn set_wheel_speeds(&mut self, rad_s: [f64; 4]) -> Result<(), HalError> {
        let (cmd, res) = match check_wheel_command(&rad_s) {
            Ok(()) => (rad_s, Ok(())),
            Err(e) => ([0.0; 4], Err(e)),
        };
        let msg = Message::WheelCommand(WheelCommandMsg {
            robot: self.index as u32,
            stamp: self.clock.now().as_secs_f64(),
            rad_s: cmd,
        });
        if let Err(e) = self.bus.publish(&self.channel_cmd, msg) {
            if self.send_errors == 0 {
                tracing::warn!(robot = self.index, error = %e, "wheel command not sent");
            }
            self.send_errors += 1;
            return Err(HalError::Disconnected {
                device: Device::Motors,
            });
        }
        res
    }

    fn wheel_speeds(&mut self) -> Result<WheelReading, HalError> {
        self.drain_sensors();
        let (m, _, ws) = self.sensors.as_ref().ok_or(HalError::NotReady {
            device: Device::Motors,
        })?;
        Ok(WheelReading {
            stamp: *ws,
            rad_s: m.wheel_rad_s,
        })
    }

    fn stop(&mut self) -> Result<(), HalError> {
        self.set_wheel_speeds([0.0; 4])
    }
}

impl LoadCell for LcmRobotHal {
    /// The newest sample; `NotReady` (transient) when none arrived since the last read: a late
    /// packet is no sensor fault, and a world that stays silent trips the staleness watch.
    fn read(&mut self) -> Result<ForceSample, HalError> {
        self.drain_sensors();
        let not_ready = HalError::NotReady {
            device: Device::LoadCell,
        };
        let (m, fs, _) = self.sensors.as_ref().ok_or(not_ready.clone())?;
        if self.last_force == Some(m.force_stamp) {
            return Err(not_ready);
        }
        self.last_force = Some(m.force_stamp);
        let status = match m.force_status {
            ForceStatus::Fault => SampleStatus::Fault,
            ForceStatus::Stale => SampleStatus::Stale,
            ForceStatus::Valid => SampleStatus::Valid,
        };
        Ok(ForceSample {
            stamp: *fs,
            force_n: m.force_n,
            status,
        })
    }
}

impl Tracking for LcmRobotHal {
    fn poll(&mut self) -> Result<Option<TrackingSample>, HalError> {
        self.tracking.poll()
    }
}

impl Clock for LcmRobotHal {
    fn now(&self) -> Time {
        self.clock.now()
    }
}
