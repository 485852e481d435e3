//! The rig of one robot of a team (`cotransport launch --hil`, the binary
//! `cotransport-hil-bridge`): the plant is the world process's, shared by the whole team, so
//! this rig simulates nothing. It plays robot i's drive and load cell on the robot's CAN bus
//! from what the world publishes for a simulated robot over LCM, and gives the world the
//! robot's wheel commands in the robot's place:
//!
//! - `SENSORS_<i>` from the world (sender [`runtime::channels::WORLD_ID`]) → an encoder frame
//!   and a load-cell frame ([`hal::can::protocol`]) at once, the load cell's sequence number
//!   moving on with each new conversion (a repeated world sample repeats it: the robot reads it
//!   as stale, as from the drive's load-cell amplifier);
//! - the robot's wheel-command and stop frames → `WHEEL_CMD_<i>` for the world, sent under
//!   the rig's own id ([`runtime::channels::rig_id`]): the world takes robot i's wheels from
//!   the rig in a HIL run;
//! - the drive's heartbeat at [`RigConfig::heartbeat_rate_hz`], and the drive's timeout: no
//!   command or heartbeat from the robot for [`RigConfig::drive_timeout_s`] and the wheels are
//!   commanded to zero;
//! - while the wheels are held stopped, the zero command is repeated at the heartbeat rate
//!   (one lost packet must not leave the world with the last non-zero command).
//!
//! Every time the robot's wheels go from turning to commanded zero, the rig says so with its
//! time ([`runtime::hil::ZeroSeen`]): the launcher pairs it with an injected fault.

use super::{RigConfig, RigError};
use comms::{Bus, ForceStatus, Message as BusMessage, Receiver, WheelCommandMsg};
use hal::can::protocol::{self, Message};
use hal::can::{CanBus, CanFrame};
use hal::{Clock, HalError, SampleStatus, Time};
use runtime::channels::{WORLD_ID, sensors_channel, wheel_channel};
use runtime::hil::{ZeroBy, ZeroSeen};
use std::time::Duration;

/// What the bridge has seen and done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BridgeStats {
    /// Wheel commands passed to the world.
    pub commands: u64,
    /// Stop frames received.
    pub stops: u64,
    /// Robot heartbeats received.
    pub robot_heartbeats: u64,
    /// CAN frames not for this node, malformed, or of another protocol version.
    pub ignored_frames: u64,
    /// Times the drive timeout stopped the wheels.
    pub timeouts: u64,
    /// World sensor messages passed on as encoder + load-cell frames.
    pub feedback_sent: u64,
    /// Sensor messages not from the world, or about another robot: dropped.
    pub foreign_sensors: u64,
    /// Frames that could not be sent (bus full, interface down).
    pub can_send_errors: u64,
    /// Wheel commands the world transport refused.
    pub bus_send_errors: u64,
}

/// The bridge of robot `index`; see the module documentation.
pub struct TeamRig<B, C> {
    index: usize,
    can: B,
    bus: Box<dyn Bus>,
    rx_sensors: Box<dyn Receiver>,
    wheel_channel: String,
    clock: C,
    cfg: RigConfig,
    heartbeat_period: Duration,
    timeout: Duration,
    next_heartbeat: Time,
    last_heard: Option<Time>,
    /// The wheels are held at zero (stop frame, timeout, a zero command, or none yet).
    stopped: bool,
    load_seq: u8,
    last_force_stamp: Option<f64>,
    heartbeat_seq: u8,
    zeros: Vec<ZeroSeen>,
    stats: BridgeStats,
}

impl<B: CanBus, C: Clock> TeamRig<B, C> {
    /// The rig of robot `index` (CAN node `cfg.node`) on `can`, talking to the world over
    /// `bus` (an endpoint under the rig's id).
    pub fn new(
        index: usize,
        can: B,
        mut bus: Box<dyn Bus>,
        clock: C,
        cfg: RigConfig,
    ) -> Result<Self, anyhow::Error> {
        cfg.validate()?;
        if index >= control::allocation::MAX_ROBOTS {
            return Err(RigError::NoRobot(index).into());
        }
        let rx_sensors = bus.subscribe(&sensors_channel(index))?;
        let now = clock.now();
        Ok(Self {
            index,
            can,
            bus,
            rx_sensors,
            wheel_channel: wheel_channel(index),
            heartbeat_period: super::period(cfg.heartbeat_rate_hz),
            timeout: Duration::from_secs_f64(cfg.drive_timeout_s),
            next_heartbeat: now,
            clock,
            cfg,
            last_heard: None,
            stopped: true,
            load_seq: 0,
            last_force_stamp: None,
            heartbeat_seq: 0,
            zeros: Vec::new(),
            stats: BridgeStats::default(),
        })
    }

    /// Counters.
    pub fn stats(&self) -> BridgeStats {
        self.stats
    }

    /// The wheels are held at zero.
    pub fn is_stopped(&self) -> bool {
        self.stopped
    }

    /// The observations of zeroed wheels since the last call.
    pub fn take_zeros(&mut self) -> Vec<ZeroSeen> {
        std::mem::take(&mut self.zeros)
    }

    fn send_can(&mut self, m: &Message) {
        let ok = protocol::encode(m).and_then(|f: CanFrame| self.can.send(&f));
        if ok.is_err() {
            self.stats.can_send_errors += 1;
        }
    }

    fn command_world(&mut self, rad_s: [f64; 4]) {
        let msg = BusMessage::WheelCommand(WheelCommandMsg {
            robot: self.index as u32,
            stamp: self.clock.now().as_secs_f64(),
            rad_s,
        });
        if self.bus.publish(&self.wheel_channel, msg).is_err() {
            if self.stats.bus_send_errors == 0 {
                tracing::warn!(robot = self.index, "wheel command to the world not sent");
            }
            self.stats.bus_send_errors += 1;
        }
    }

    /// The wheels go to zero: said once per stop, with `by`.
    fn zeroed(&mut self, by: ZeroBy) {
        if !self.stopped {
            self.zeros.push(ZeroSeen {
                robot: self.index,
                unix_us: runtime::hil::unix_us_now(),
                by,
            });
        }
        self.stopped = true;
    }

    fn handle(&mut self, f: &CanFrame, now: Time) {
        let node = self.cfg.node;
        match protocol::decode(f) {
            Ok(Message::WheelCommand { node: n, rad_s }) if n == node => {
                self.last_heard = Some(now);
                self.stats.commands += 1;
                if rad_s.iter().all(|w| *w == 0.0) {
                    self.zeroed(ZeroBy::RigCommand);
                } else {
                    self.stopped = false;
                }
                self.command_world(rad_s);
            }
            Ok(Message::Stop { node: n }) if n == node => {
                self.last_heard = Some(now);
                self.stats.stops += 1;
                self.zeroed(ZeroBy::RigStop);
                self.command_world([0.0; 4]);
            }
            Ok(Message::Heartbeat { node: n, .. }) if n == node => {
                self.last_heard = Some(now);
                self.stats.robot_heartbeats += 1;
            }
            Err(protocol::DecodeError::Version { got, .. }) => {
                tracing::warn!(
                    got,
                    ours = protocol::PROTOCOL_VERSION,
                    "robot speaks another CAN protocol version: ignored"
                );
                self.stats.ignored_frames += 1;
            }
            _ => self.stats.ignored_frames += 1,
        }
    }

    fn pass_sensors(&mut self) {
        let node = self.cfg.node;
        while let Some(env) = self.rx_sensors.try_recv() {
            let BusMessage::RobotSensors(m) = env.msg else {
                continue;
            };
            if env.sender != WORLD_ID || m.robot as usize != self.index {
                self.stats.foreign_sensors += 1;
                continue;
            }
            if self.last_force_stamp != Some(m.force_stamp) {
                self.last_force_stamp = Some(m.force_stamp);
                self.load_seq = self.load_seq.wrapping_add(1);
            }
            let status = match m.force_status {
                ForceStatus::Valid => SampleStatus::Valid,
                ForceStatus::Stale => SampleStatus::Stale,
                ForceStatus::Fault => SampleStatus::Fault,
            };
            self.send_can(&Message::Encoder {
                node,
                rad_s: m.wheel_rad_s,
            });
            self.send_can(&Message::LoadCell {
                node,
                force_n: m.force_n,
                status,
                seq: self.load_seq,
            });
            self.stats.feedback_sent += 1;
        }
    }

    /// One step: the robot's frames to the world, the drive timeout, the world's sensor data
    /// to the robot, the drive heartbeat when due. Errors only when the CAN bus fails to
    /// receive.
    pub fn step(&mut self) -> Result<(), HalError> {
        let now = self.clock.now();
        for _ in 0..self.cfg.max_frames_per_step {
            let Some(f) = self.can.try_recv()? else {
                break;
            };
            self.handle(&f, now);
        }
        if !self.stopped
            && self
                .last_heard
                .is_none_or(|t| now.saturating_since(t) > self.timeout)
        {
            tracing::warn!(
                robot = self.index,
                "no command or heartbeat for {} ms: wheels stopped",
                self.timeout.as_millis()
            );
            self.stats.timeouts += 1;
            self.zeroed(ZeroBy::RigTimeout);
            self.command_world([0.0; 4]);
        }
        self.pass_sensors();
        if now >= self.next_heartbeat {
            self.next_heartbeat = now + self.heartbeat_period;
            self.heartbeat_seq = self.heartbeat_seq.wrapping_add(1);
            let stopped = self.stopped;
            self.send_can(&Message::DriveHeartbeat {
                node: self.cfg.node,
                seq: self.heartbeat_seq,
                stopped,
            });
            if stopped && self.last_heard.is_some() {
                self.command_world([0.0; 4]);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use comms::RobotSensorsMsg;
    use comms::inproc::InProcessNetwork;
    use hal::ManualClock;
    use hal::can::InMemoryBus;
    use runtime::channels::rig_id;

    struct Case {
        rig: TeamRig<InMemoryBus, ManualClock>,
        robot: InMemoryBus,
        world: comms::inproc::InProcessBus,
        rx_wheels: Box<dyn Receiver>,
        clock: ManualClock,
        net: InProcessNetwork,
    }

    fn case() -> Case {
        let net = InProcessNetwork::perfect();
        let mut world = net.endpoint(WORLD_ID);
        let rx_wheels = world.subscribe(&wheel_channel(2)).unwrap();
        let (robot, rig_end) = InMemoryBus::pair(256);
        let clock = ManualClock::default();
        let cfg = RigConfig {
            node: 2,
            send_tracking: false,
            ..RigConfig::default()
        };
        let rig = TeamRig::new(
            2,
            rig_end,
            Box::new(net.endpoint(rig_id(2))),
            clock.clone(),
            cfg,
        )
        .unwrap();
        Case {
            rig,
            robot,
            world,
            rx_wheels,
            clock,
            net,
        }
    }

    impl Case {
        fn step_ms(&mut self, ms: u64) {
            for _ in 0..ms {
                self.clock.advance(Duration::from_millis(1));
                self.net.set_time(self.clock.now().as_secs_f64());
                self.rig.step().unwrap();
            }
        }
        fn send_to_rig(&mut self, m: Message) {
            self.robot.send(&protocol::encode(&m).unwrap()).unwrap();
        }
        fn frames_from_rig(&mut self) -> Vec<Message> {
            let mut v = Vec::new();
            while let Some(f) = self.robot.try_recv().unwrap() {
                v.push(protocol::decode(&f).unwrap());
            }
            v
        }
        /// Wheel commands the world received, with their senders.
        fn world_commands(&mut self) -> Vec<(u32, [f64; 4])> {
            let mut v = Vec::new();
            while let Some(env) = self.rx_wheels.try_recv() {
                if let BusMessage::WheelCommand(c) = env.msg {
                    assert_eq!(c.robot, 2);
                    v.push((env.sender, c.rad_s));
                }
            }
            v
        }
        fn sensors(&mut self, sender_is_world: bool, robot: u32, force_stamp: f64, force: f64) {
            let m = BusMessage::RobotSensors(RobotSensorsMsg {
                robot,
                wheel_stamp: force_stamp,
                wheel_rad_s: [1.0, -2.0, 3.0, -4.0],
                force_stamp,
                force_n: force,
                force_status: ForceStatus::Valid,
            });
            if sender_is_world {
                self.world.publish(&sensors_channel(2), m).unwrap();
            } else {
                self.net
                    .endpoint(4343)
                    .publish(&sensors_channel(2), m)
                    .unwrap();
            }
        }
    }

    #[test]
    fn the_robots_commands_reach_the_world_under_the_rigs_id() {
        let mut c = case();
        c.send_to_rig(Message::WheelCommand {
            node: 2,
            rad_s: [1.5, -1.5, 0.5, 0.25],
        });
        // Another node's command is not this robot's.
        c.send_to_rig(Message::WheelCommand {
            node: 3,
            rad_s: [9.0; 4],
        });
        c.step_ms(1);
        assert_eq!(
            c.world_commands(),
            vec![(rig_id(2), [1.5, -1.5, 0.5, 0.25])]
        );
        assert_eq!(c.rig.stats().ignored_frames, 1);
        assert!(!c.rig.is_stopped());
        assert!(c.rig.take_zeros().is_empty());
    }

    #[test]
    fn world_sensor_data_becomes_encoder_and_load_cell_frames() {
        let mut c = case();
        c.sensors(true, 2, 0.5, 3.25);
        c.sensors(true, 2, 0.5, 3.25); // the same conversion again
        c.sensors(true, 2, 0.51, 4.0);
        c.sensors(false, 2, 0.52, 99.0); // not from the world
        c.sensors(true, 1, 0.53, 99.0); // another robot's
        c.step_ms(1);
        let got: Vec<Message> = c
            .frames_from_rig()
            .into_iter()
            .filter(|m| !matches!(m, Message::DriveHeartbeat { .. }))
            .collect();
        let enc = Message::Encoder {
            node: 2,
            rad_s: [1.0, -2.0, 3.0, -4.0],
        };
        let load = |force_n, seq| Message::LoadCell {
            node: 2,
            force_n,
            status: SampleStatus::Valid,
            seq,
        };
        assert_eq!(
            got,
            vec![enc, load(3.25, 1), enc, load(3.25, 1), enc, load(4.0, 2)]
        );
        assert_eq!(c.rig.stats().foreign_sensors, 2);
    }

    #[test]
    fn zeroed_wheels_are_observed_once_per_stop_and_held() {
        let mut c = case();
        // A zero command before the wheels ever turned is no stop.
        c.send_to_rig(Message::WheelCommand {
            node: 2,
            rad_s: [0.0; 4],
        });
        c.step_ms(1);
        assert!(c.rig.take_zeros().is_empty());
        c.send_to_rig(Message::WheelCommand {
            node: 2,
            rad_s: [1.0; 4],
        });
        c.step_ms(1);
        let before = runtime::hil::unix_us_now();
        c.send_to_rig(Message::WheelCommand {
            node: 2,
            rad_s: [0.0; 4],
        });
        c.send_to_rig(Message::Stop { node: 2 });
        c.step_ms(1);
        let zeros = c.rig.take_zeros();
        assert_eq!(zeros.len(), 1, "{zeros:?}");
        assert_eq!((zeros[0].robot, zeros[0].by), (2, ZeroBy::RigCommand));
        assert!(zeros[0].unix_us >= before);
        c.world_commands();
        // Held: the zero command is repeated at the heartbeat rate (20 Hz: 5 in 250 ms).
        c.step_ms(250);
        let held = c.world_commands();
        assert!((4..=6).contains(&held.len()), "{held:?}");
        assert!(held.iter().all(|(_, w)| *w == [0.0; 4]));
        c.send_to_rig(Message::WheelCommand {
            node: 2,
            rad_s: [2.0; 4],
        });
        c.step_ms(1);
        c.send_to_rig(Message::Stop { node: 2 });
        c.step_ms(1);
        let zeros = c.rig.take_zeros();
        assert_eq!(
            zeros.iter().map(|z| z.by).collect::<Vec<_>>(),
            [ZeroBy::RigStop]
        );
    }

    #[test]
    fn a_silent_robot_is_stopped_by_the_drive_timeout() {
        let mut c = case();
        c.send_to_rig(Message::WheelCommand {
            node: 2,
            rad_s: [1.0; 4],
        });
        c.step_ms(1);
        c.world_commands();
        let timeout_ms = (c.rig.cfg.drive_timeout_s * 1e3) as u64;
        c.step_ms(timeout_ms);
        assert!(!c.rig.is_stopped(), "not before the timeout");
        c.step_ms(2);
        assert!(c.rig.is_stopped());
        assert_eq!(c.rig.stats().timeouts, 1);
        let zeros = c.rig.take_zeros();
        assert_eq!(
            zeros.iter().map(|z| z.by).collect::<Vec<_>>(),
            [ZeroBy::RigTimeout]
        );
        assert_eq!(c.world_commands().first().map(|c| c.1), Some([0.0; 4]));
        // The drive's next heartbeat says so.
        c.step_ms(60);
        assert!(
            c.frames_from_rig()
                .iter()
                .any(|m| matches!(m, Message::DriveHeartbeat { stopped: true, .. }))
        );
    }
}
