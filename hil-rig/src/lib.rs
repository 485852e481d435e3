//! The hardware-in-the-loop rig (docs/architecture.md §8): plays the plant for **one** robot on a
//! CAN bus. It answers the robot's wheel-command frames by driving a simulated robot in a
//! [`sim::SimWorld`] with an object, and sends back encoder and load-cell frames from the
//! simulator, per the frame layout of [`hal::can::protocol`] (docs/hal.md): encoders and load cell
//! at [`RigConfig::feedback_rate_hz`], its drive heartbeat at [`RigConfig::heartbeat_rate_hz`], and
//! wheels stopped when the robot has sent neither a command nor a heartbeat for
//! [`RigConfig::drive_timeout_s`].
//!
//! **Tracking**: on the lab system it comes from motion capture over the network (LCM). Against
//! the rig there is no motion capture, so the rig also sends the simulator's tracking frames
//! (capture time, noise, latency and dropouts as the simulator models them) as robot and object
//! pose frames on the bus ([`RigConfig::send_tracking`]); the robot reads them with
//! `hal::can::CanTracking` (`CanNode::split_with_tracking`).
//!
//! For a team ([`bridge`], `cotransport launch --hil`) the plant is the world process's: the
//! rig of each robot plays its drive and load cell from the world's data over LCM instead.
//!
//! The rig is generic over [`CanBus`]: an `InMemoryBus` in tests and in loopback mode, a
//! `SocketCanBus` (`--iface can0`, feature `can`) against a real robot. [`HilRig::step`] is one
//! plant step (1 ms by default); run it on the simulated clock (tests) or on the wall clock
//! ([`run_wall_clock`]).

#![warn(missing_docs)]

pub mod bridge;
pub mod loopback;

use hal::can::protocol::{self, Message};
use hal::can::{CanBus, CanFrame};
use hal::{Clock, HalError, ManualClock, Time};
use serde::{Deserialize, Serialize};
use sim::SharedWorld;
use sim::hal_backend::lock;
use std::time::Duration;
use thiserror::Error;

/// Rig parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RigConfig {
    /// CAN node id of the robot the rig plays, 0..=127.
    pub node: u8,
    /// Encoder and load-cell frames per second, Hz.
    pub feedback_rate_hz: f64,
    /// Drive heartbeats per second, Hz (≥ 10 Hz per the protocol).
    pub heartbeat_rate_hz: f64,
    /// Wheels stop when neither a command nor a heartbeat arrived for this long, s.
    pub drive_timeout_s: f64,
    /// Most frames handled per plant step, count.
    pub max_frames_per_step: u32,
    /// Send the simulator's tracking frames as robot + object pose frames (the robot's
    /// stand-in for motion capture when it runs against the rig).
    pub send_tracking: bool,
}

impl Default for RigConfig {
    fn default() -> Self {
        Self {
            node: 0,
            feedback_rate_hz: 100.0,
            heartbeat_rate_hz: 20.0,
            drive_timeout_s: protocol::DRIVE_TIMEOUT_S,
            max_frames_per_step: 64,
            send_tracking: true,
        }
    }
}

/// A bad rig configuration or set-up.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RigError {
    /// A configuration value.
    #[error("RigConfig.{field} = {value}: must be {expected}")]
    Config {
        /// The field.
        field: &'static str,
        /// The value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// The world has no robot of that index.
    #[error("the simulated world has no robot {0}")]
    NoRobot(usize),
}

impl RigConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), RigError> {
        let bad = |field, value, expected| {
            Err(RigError::Config {
                field,
                value,
                expected,
            })
        };
        if self.node > protocol::MAX_NODE {
            return bad("node", f64::from(self.node), "≤ 127");
        }
        if !(self.feedback_rate_hz.is_finite() && self.feedback_rate_hz > 0.0) {
            return bad(
                "feedback_rate_hz",
                self.feedback_rate_hz,
                "finite and > 0 Hz",
            );
        }
        if !(self.heartbeat_rate_hz.is_finite() && self.heartbeat_rate_hz >= 10.0) {
            return bad(
                "heartbeat_rate_hz",
                self.heartbeat_rate_hz,
                "finite and ≥ 10 Hz",
            );
        }
        if !(self.drive_timeout_s.is_finite() && self.drive_timeout_s > 0.0) {
            return bad("drive_timeout_s", self.drive_timeout_s, "finite and > 0 s");
        }
        if self.max_frames_per_step == 0 {
            return bad("max_frames_per_step", 0.0, "≥ 1");
        }
        Ok(())
    }
}

/// What the rig has seen and done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RigStats {
    /// Plant steps.
    pub steps: u64,
    /// Wheel commands applied.
    pub commands: u64,
    /// Stop frames received.
    pub stops: u64,
    /// Robot heartbeats received.
    pub robot_heartbeats: u64,
    /// Frames not for this node, or malformed, or of another protocol version.
    pub ignored_frames: u64,
    /// Times the drive timeout stopped the wheels.
    pub timeouts: u64,
    /// Encoder + load-cell frame pairs sent.
    pub feedback_sent: u64,
    /// Tracking frames (robot + object pose frame pairs) sent.
    pub tracking_sent: u64,
    /// Frames that could not be sent (bus full, interface down).
    pub send_errors: u64,
}

/// The rig; see the module documentation.
pub struct HilRig<B> {
    world: SharedWorld,
    robot: usize,
    clock: ManualClock,
    bus: B,
    cfg: RigConfig,
    feedback_period: Duration,
    heartbeat_period: Duration,
    timeout: Duration,
    next_feedback: Time,
    next_heartbeat: Time,
    last_heard: Option<Time>,
    stopped: bool,
    load_seq: u8,
    last_load_stamp: Option<Time>,
    heartbeat_seq: u8,
    tracking_seq: u64,
    stats: RigStats,
}

fn period(hz: f64) -> Duration {
    Duration::from_nanos((1e9 / hz).round() as u64)
}

impl<B: CanBus> HilRig<B> {
    /// A rig playing robot `robot` of `world` on `bus`.
    pub fn new(world: SharedWorld, robot: usize, bus: B, cfg: RigConfig) -> Result<Self, RigError> {
        cfg.validate()?;
        let (clock, n) = {
            let w = lock(&world);
            (w.clock(), w.robot_count())
        };
        if robot >= n {
            return Err(RigError::NoRobot(robot));
        }
        let now = clock.now();
        Ok(Self {
            world,
            robot,
            feedback_period: period(cfg.feedback_rate_hz),
            heartbeat_period: period(cfg.heartbeat_rate_hz),
            timeout: Duration::from_secs_f64(cfg.drive_timeout_s),
            next_feedback: now,
            next_heartbeat: now,
            clock,
            bus,
            cfg,
            last_heard: None,
            // Wheels stay stopped until the first command.
            stopped: true,
            load_seq: 0,
            last_load_stamp: None,
            heartbeat_seq: 0,
            tracking_seq: 0,
            stats: RigStats::default(),
        })
    }

    /// The simulated world (shared: tests and the loopback robot read it).
    pub fn world(&self) -> &SharedWorld {
        &self.world
    }

    /// The simulated clock.
    pub fn clock(&self) -> &ManualClock {
        &self.clock
    }

    /// Counters.
    pub fn stats(&self) -> RigStats {
        self.stats
    }

    /// The wheels are held stopped (stop frame, drive timeout, or no command yet).
    pub fn is_stopped(&self) -> bool {
        self.stopped
    }

    fn set_wheels(&mut self, rad_s: [f64; 4]) {
        // The index was checked in `new`.
        let _ = lock(&self.world).set_wheel_speeds(self.robot, rad_s);
    }

    fn send(&mut self, m: &Message) {
        let ok = protocol::encode(m).and_then(|f: CanFrame| self.bus.send(&f));
        if ok.is_err() {
            self.stats.send_errors += 1;
        }
    }

    fn handle(&mut self, f: &CanFrame, now: Time) {
        let node = self.cfg.node;
        match protocol::decode(f) {
            Ok(Message::WheelCommand { node: n, rad_s }) if n == node => {
                self.last_heard = Some(now);
                self.stopped = false;
                self.stats.commands += 1;
                self.set_wheels(rad_s);
            }
            Ok(Message::Stop { node: n }) if n == node => {
                self.last_heard = Some(now);
                self.stopped = true;
                self.stats.stops += 1;
                self.set_wheels([0.0; 4]);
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

    /// One plant step: handle received frames, apply the drive timeout, step the simulator,
    /// send whatever feedback and heartbeat is due. Errors only when the bus fails to receive.
    pub fn step(&mut self) -> Result<(), HalError> {
        let now = self.clock.now();
        for _ in 0..self.cfg.max_frames_per_step {
            let Some(f) = self.bus.try_recv()? else {
                break;
            };
            self.handle(&f, now);
        }
        if !self.stopped {
            let silent = self
                .last_heard
                .is_none_or(|t| now.saturating_since(t) > self.timeout);
            if silent {
                tracing::warn!(
                    node = self.cfg.node,
                    "no command or heartbeat for {} ms: wheels stopped",
                    self.timeout.as_millis()
                );
                self.stopped = true;
                self.stats.timeouts += 1;
                self.set_wheels([0.0; 4]);
            }
        }
        let (wheels, load, frame) = {
            let mut w = lock(&self.world);
            w.step();
            let f = w.tracking_frame();
            let frame = (f.seq != self.tracking_seq && f.seq != 0).then(|| {
                (
                    f.seq,
                    f.stamp,
                    f.robots.get(self.robot).copied().flatten(),
                    f.object,
                )
            });
            // The index was checked in `new`.
            (
                w.wheel_reading(self.robot).ok(),
                w.load_cell(self.robot).ok().flatten(),
                frame,
            )
        };
        self.stats.steps += 1;
        let now = self.clock.now();
        let node = self.cfg.node;
        if now >= self.next_feedback {
            // On schedule; after a stall, from now (no burst of catch-up frames).
            self.next_feedback += self.feedback_period;
            if self.next_feedback <= now {
                self.next_feedback = now + self.feedback_period;
            }
            if let Some(r) = wheels {
                self.send(&Message::Encoder {
                    node,
                    rad_s: r.rad_s,
                });
            }
            if let Some(s) = load {
                if self.last_load_stamp != Some(s.stamp) {
                    self.last_load_stamp = Some(s.stamp);
                    self.load_seq = self.load_seq.wrapping_add(1);
                }
                self.send(&Message::LoadCell {
                    node,
                    force_n: s.force_n,
                    status: s.status,
                    seq: self.load_seq,
                });
            }
            self.stats.feedback_sent += 1;
        }
        if let Some((seq, stamp, robot, object)) = frame {
            self.tracking_seq = seq;
            if self.cfg.send_tracking {
                let age_ms = now.saturating_since(stamp).as_millis().min(255) as u8;
                let seq = (seq & 0x7F) as u8;
                for (body, pose) in [
                    (protocol::TrackedBody::Robot, robot),
                    (protocol::TrackedBody::Object, object),
                ] {
                    self.send(&Message::Pose {
                        node,
                        body,
                        pose,
                        seq,
                        age_ms,
                    });
                }
                self.stats.tracking_sent += 1;
            }
        }
        if now >= self.next_heartbeat {
            self.next_heartbeat = now + self.heartbeat_period;
            self.heartbeat_seq = self.heartbeat_seq.wrapping_add(1);
            let stopped = self.stopped;
            self.send(&Message::DriveHeartbeat {
                node,
                seq: self.heartbeat_seq,
                stopped,
            });
        }
        Ok(())
    }
}

/// Runs the rig on the wall clock: one plant step per plant period (absolute deadlines, on the
/// real-time loop) until `seconds` have passed (`None`: until `stop` is set).
pub fn run_wall_clock<B: CanBus + Send>(
    rig: &mut HilRig<B>,
    rt: runtime::rt::RtConfig,
    seconds: Option<f64>,
    stop: &std::sync::atomic::AtomicBool,
) -> anyhow::Result<(RigStats, runtime::rt::RtReport)> {
    use std::ops::ControlFlow;
    use std::sync::atomic::Ordering;
    let ticks = seconds.map(|s| (s * rt.rate_hz).round() as u64);
    let lp = runtime::rt::RtLoop::new(rt)?;
    let mut failure = None;
    let report = lp.run(|tick| {
        if let Err(e) = rig.step() {
            failure = Some(e);
            return ControlFlow::Break(());
        }
        let done = ticks.is_some_and(|n| tick.index + 1 >= n) || stop.load(Ordering::Relaxed);
        if done {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })?;
    if let Some(e) = failure {
        anyhow::bail!("CAN bus: {e}");
    }
    Ok((rig.stats(), report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use hal::can::InMemoryBus;
    use rand::SeedableRng;
    use std::sync::{Arc, Mutex};

    fn rig(cfg: RigConfig) -> (HilRig<InMemoryBus>, InMemoryBus) {
        let s = scenario::builtin::builtin(scenario::builtin::DEFAULT).unwrap();
        let world = sim::SimWorld::new(
            &s.sim_params().unwrap(),
            &s.object().unwrap().shape,
            s.path_poses().unwrap()[0],
            &[geometry::Pose2::new(0.5, 0.5, 0.0)],
            sim::load_cell::SimRng::seed_from_u64(3),
        )
        .unwrap();
        let (robot, rig_end) = InMemoryBus::pair(1024);
        (
            HilRig::new(Arc::new(Mutex::new(world)), 0, rig_end, cfg).unwrap(),
            robot,
        )
    }

    fn drain(bus: &mut InMemoryBus) -> Vec<Message> {
        let mut v = Vec::new();
        while let Some(f) = bus.try_recv().unwrap() {
            v.push(protocol::decode(&f).unwrap());
        }
        v
    }

    fn send(bus: &mut InMemoryBus, m: Message) {
        bus.send(&protocol::encode(&m).unwrap()).unwrap();
    }

    fn wheel_cmd(rig: &HilRig<InMemoryBus>) -> [f64; 4] {
        lock(rig.world()).plant().robots()[0].wheel_cmd_rad_s
    }

    #[test]
    fn commands_feedback_heartbeats_stop_and_timeout() {
        let (mut rig, mut robot) = rig(RigConfig {
            node: 3,
            ..Default::default()
        });
        assert!(rig.is_stopped(), "stopped until the first command");
        send(
            &mut robot,
            Message::WheelCommand {
                node: 3,
                rad_s: [1.0, 2.0, 3.0, 4.0],
            },
        );
        // Another node's command and a robot heartbeat of another version are ignored.
        send(
            &mut robot,
            Message::WheelCommand {
                node: 4,
                rad_s: [9.0; 4],
            },
        );
        let mut hb = protocol::encode(&Message::Heartbeat {
            node: 3,
            seq: 1,
            standstill: false,
        })
        .unwrap();
        hb.data[2] = protocol::PROTOCOL_VERSION + 1;
        robot.send(&hb).unwrap();
        for _ in 0..50 {
            rig.step().unwrap();
        }
        assert_eq!(wheel_cmd(&rig), [1.0, 2.0, 3.0, 4.0]);
        let st = rig.stats();
        assert_eq!((st.commands, st.ignored_frames), (1, 2));
        let got = drain(&mut robot);
        let count = |f: &dyn Fn(&Message) -> bool| got.iter().filter(|m| f(m)).count();
        // 50 steps of 1 ms: feedback after the steps ending at 1, 10, 20, …, 50 ms → 6 encoder
        // and 6 load-cell frames; one heartbeat (at 1 ms; 20 Hz, the next is due at 51 ms).
        assert_eq!(count(&|m| matches!(m, Message::Encoder { node: 3, .. })), 6);
        assert_eq!(
            count(&|m| matches!(m, Message::LoadCell { node: 3, .. })),
            6
        );
        assert_eq!(
            count(&|m| matches!(
                m,
                Message::DriveHeartbeat {
                    node: 3,
                    stopped: false,
                    ..
                }
            )),
            1
        );
        assert!(count(&|m| matches!(m, Message::Pose { node: 3, .. })) >= 2);
        // Stop frame: zero at once.
        send(&mut robot, Message::Stop { node: 3 });
        rig.step().unwrap();
        assert!(rig.is_stopped());
        assert_eq!(wheel_cmd(&rig), [0.0; 4]);
        // Command again, then silence: stopped after the drive timeout, counted once.
        send(
            &mut robot,
            Message::WheelCommand {
                node: 3,
                rad_s: [1.0; 4],
            },
        );
        rig.step().unwrap();
        assert_eq!(wheel_cmd(&rig), [1.0; 4]);
        for _ in 0..101 {
            rig.step().unwrap();
        }
        assert!(rig.is_stopped());
        assert_eq!(wheel_cmd(&rig), [0.0; 4]);
        assert_eq!(rig.stats().timeouts, 1);
        // The next heartbeat (within 50 ms) says so.
        for _ in 0..50 {
            rig.step().unwrap();
        }
        let stopped_hb = drain(&mut robot)
            .into_iter()
            .rev()
            .find(|m| matches!(m, Message::DriveHeartbeat { .. }));
        assert!(matches!(
            stopped_hb,
            Some(Message::DriveHeartbeat { stopped: true, .. })
        ));
    }

    #[test]
    fn config_validation_and_wall_clock_run() {
        let bad = RigConfig {
            heartbeat_rate_hz: 5.0,
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("heartbeat_rate_hz")
        );
        let (mut rig, mut robot) = rig(RigConfig::default());
        let stop = std::sync::atomic::AtomicBool::new(false);
        let (stats, report) = run_wall_clock(
            &mut rig,
            runtime::rt::RtConfig {
                rate_hz: 1000.0,
                priority: None,
                cpu: None,
                lock_memory: false,
                spin_us: 0,
            },
            Some(0.1),
            &stop,
        )
        .unwrap();
        assert_eq!((stats.steps, report.ticks), (100, 100));
        assert!(drain(&mut robot).len() >= 20);
    }
}
