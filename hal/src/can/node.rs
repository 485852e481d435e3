//! The robot side of the CAN layout: motors and load cell of one node over one [`CanBus`].
//!
//! Both handles share the bus and a demultiplexer (`Arc<Mutex<…>>`, uncontended): whichever is
//! called drains the receive queue and files every frame of this node as the latest encoder or
//! load-cell value, so neither handle swallows the other's frames.

use super::protocol::{self, Message, TrackedBody};
use super::{CanBus, CanFrame};
use crate::{
    Clock, Device, ForceSample, HalError, LoadCell, Motors, SampleStatus, Time, Tracking,
    TrackingSample, WheelReading, check_wheel_command,
};
use geometry::Pose2;
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;
use thiserror::Error;

/// CAN backend parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CanNodeConfig {
    /// Node (robot) id, 0..=127.
    pub node: u8,
    /// Encoder / load-cell frames older than this are a `Timeout`, s.
    pub feedback_timeout_s: f64,
    /// Most frames drained per call (bounds the time spent in one call), count.
    pub max_frames_per_poll: u32,
    /// Wheel commands are refused (and the wheels stopped) when the drive's heartbeat was not
    /// heard for this long (counted from the first call before the first heartbeat), s.
    pub drive_heartbeat_timeout_s: f64,
}

impl Default for CanNodeConfig {
    fn default() -> Self {
        Self {
            node: 0,
            feedback_timeout_s: 0.05,
            max_frames_per_poll: 64,
            drive_heartbeat_timeout_s: 0.2,
        }
    }
}

/// A bad CAN backend configuration value.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("CanNodeConfig.{field} = {value}: must be {expected}")]
pub struct CanNodeConfigError {
    /// The field.
    pub field: &'static str,
    /// The value.
    pub value: f64,
    /// What it must be.
    pub expected: &'static str,
}

impl CanNodeConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), CanNodeConfigError> {
        if self.node > protocol::MAX_NODE {
            return Err(CanNodeConfigError {
                field: "node",
                value: f64::from(self.node),
                expected: "≤ 127",
            });
        }
        if !(self.feedback_timeout_s.is_finite() && self.feedback_timeout_s > 0.0) {
            return Err(CanNodeConfigError {
                field: "feedback_timeout_s",
                value: self.feedback_timeout_s,
                expected: "finite and > 0 s",
            });
        }
        if !(self.drive_heartbeat_timeout_s.is_finite() && self.drive_heartbeat_timeout_s > 0.0) {
            return Err(CanNodeConfigError {
                field: "drive_heartbeat_timeout_s",
                value: self.drive_heartbeat_timeout_s,
                expected: "finite and > 0 s",
            });
        }
        if self.max_frames_per_poll == 0 {
            return Err(CanNodeConfigError {
                field: "max_frames_per_poll",
                value: 0.0,
                expected: "≥ 1",
            });
        }
        Ok(())
    }
}

#[derive(Debug)]
struct Inner<B> {
    bus: B,
    cfg: CanNodeConfig,
    timeout: Duration,
    encoder: Option<WheelReading>,
    load: Option<(ForceSample, u8)>,
    returned_seq: Option<u8>,
    heartbeat_seq: u8,
    foreign_or_bad_frames: u64,
    hb_timeout: Duration,
    /// First time the node was used (the heartbeat watch starts here).
    opened_at: Option<Time>,
    drive_heartbeat: Option<Time>,
    drive_stopped: bool,
    /// The version of the latest heartbeat that did not match ours.
    version_mismatch: Option<u8>,
    /// Robot and object pose frames waiting for their partner: (sequence, pose, age ms).
    poses: [Option<(u8, Option<Pose2>, u8)>; 2],
    /// The newest complete tracking frame not yet polled.
    tracking: Option<TrackingSample>,
}

impl<B: CanBus> Inner<B> {
    fn pump(&mut self, now: Time) -> Result<(), HalError> {
        self.opened_at.get_or_insert(now);
        for _ in 0..self.cfg.max_frames_per_poll {
            let Some(f) = self.bus.try_recv()? else {
                break;
            };
            self.file(&f, now);
        }
        Ok(())
    }

    fn file(&mut self, f: &CanFrame, now: Time) {
        let node = self.cfg.node;
        match protocol::decode(f) {
            Ok(Message::Encoder { node: n, rad_s }) if n == node => {
                self.encoder = Some(WheelReading { stamp: now, rad_s });
            }
            Ok(Message::LoadCell {
                node: n,
                force_n,
                status,
                seq,
            }) if n == node => {
                self.load = Some((
                    ForceSample {
                        stamp: now,
                        force_n,
                        status,
                    },
                    seq,
                ));
            }
            Ok(Message::DriveHeartbeat {
                node: n, stopped, ..
            }) if n == node => {
                self.drive_heartbeat = Some(now);
                self.drive_stopped = stopped;
                self.version_mismatch = None;
            }
            Ok(Message::Pose {
                node: n,
                body,
                pose,
                seq,
                age_ms,
            }) if n == node => {
                let slot = match body {
                    TrackedBody::Robot => 0,
                    TrackedBody::Object => 1,
                };
                self.poses[slot] = Some((seq, pose, age_ms));
                if let [Some((a, robot, age_a)), Some((b, object, age_b))] = self.poses
                    && a == b
                {
                    let age = Duration::from_millis(u64::from(age_a.max(age_b)));
                    self.tracking = Some(TrackingSample {
                        stamp: now.saturating_sub(age),
                        robot,
                        object,
                    });
                    self.poses = [None, None];
                }
            }
            Err(protocol::DecodeError::Version { id, got, .. })
                if id == protocol::DRIVE_HEARTBEAT_BASE + u16::from(node) =>
            {
                self.version_mismatch = Some(got);
                self.foreign_or_bad_frames += 1;
            }
            // Our own commands echoed, other nodes' traffic, or garbage: counted, not fatal.
            _ => self.foreign_or_bad_frames += 1,
        }
    }

    /// Whether the drive may be commanded now: its heartbeat is recent and of our version.
    fn drive_alive(&self, now: Time) -> Result<(), HalError> {
        if let Some(v) = self.version_mismatch {
            return Err(HalError::InvalidReading {
                device: Device::Motors,
                message: format!(
                    "drive speaks CAN protocol version {v}, this robot {}",
                    protocol::PROTOCOL_VERSION
                ),
            });
        }
        let since = self.drive_heartbeat.or(self.opened_at).unwrap_or(now);
        if now.saturating_since(since) > self.hb_timeout {
            return Err(HalError::Timeout {
                device: Device::Motors,
            });
        }
        Ok(())
    }

    fn send(&mut self, m: &Message) -> Result<(), HalError> {
        let f = protocol::encode(m)?;
        self.bus.send(&f)
    }
}

/// The two handles of one node.
pub type CanParts<B, C> = (CanMotors<B, C>, CanLoadCell<B, C>);

/// The three handles of one node that also takes its tracking from the bus.
pub type CanPartsWithTracking<B, C> = (CanMotors<B, C>, CanLoadCell<B, C>, CanTracking<B, C>);

/// Shared state of one node; split into [`CanMotors`] and [`CanLoadCell`].
pub struct CanNode;

impl CanNode {
    /// Opens node `cfg.node` on `bus`, stamping received frames with `clock`.
    pub fn split<B: CanBus, C: Clock + Clone>(
        bus: B,
        clock: C,
        cfg: CanNodeConfig,
    ) -> Result<CanParts<B, C>, CanNodeConfigError> {
        cfg.validate()?;
        let inner = Arc::new(Mutex::new(Inner {
            bus,
            timeout: crate::time::duration_from_secs_f64(cfg.feedback_timeout_s),
            hb_timeout: crate::time::duration_from_secs_f64(cfg.drive_heartbeat_timeout_s),
            cfg,
            encoder: None,
            load: None,
            returned_seq: None,
            heartbeat_seq: 0,
            foreign_or_bad_frames: 0,
            opened_at: None,
            drive_heartbeat: None,
            drive_stopped: false,
            version_mismatch: None,
            poses: [None, None],
            tracking: None,
        }));
        Ok((
            CanMotors {
                inner: inner.clone(),
                clock: clock.clone(),
            },
            CanLoadCell { inner, clock },
        ))
    }

    /// As [`CanNode::split`], plus the tracking feed from the bus's pose frames (the HIL rig
    /// sends them; on the lab system tracking comes over the network instead).
    pub fn split_with_tracking<B: CanBus, C: Clock + Clone>(
        bus: B,
        clock: C,
        cfg: CanNodeConfig,
    ) -> Result<CanPartsWithTracking<B, C>, CanNodeConfigError> {
        let (motors, load_cell) = Self::split(bus, clock.clone(), cfg)?;
        let tracking = CanTracking {
            inner: motors.inner.clone(),
            clock,
        };
        Ok((motors, load_cell, tracking))
    }
}

/// The node's tracking feed over CAN: a robot and an object pose frame of the same sequence make
/// one [`TrackingSample`], stamped with the receipt time minus the frames' age.
pub struct CanTracking<B, C> {
    inner: Arc<Mutex<Inner<B>>>,
    clock: C,
}

impl<B: CanBus, C: Clock> Tracking for CanTracking<B, C> {
    fn poll(&mut self) -> Result<Option<TrackingSample>, HalError> {
        let now = self.clock.now();
        let mut s = lock(&self.inner);
        s.pump(now)?;
        Ok(s.tracking.take())
    }
}

fn lock<B>(m: &Mutex<Inner<B>>) -> MutexGuard<'_, Inner<B>> {
    // Plain data; a panic elsewhere leaves it consistent.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The node's motors over CAN.
pub struct CanMotors<B, C> {
    inner: Arc<Mutex<Inner<B>>>,
    clock: C,
}

impl<B: CanBus, C: Clock> CanMotors<B, C> {
    /// Sends a heartbeat (call at ≥ 10 Hz when no commands are sent, e.g. at a standstill).
    pub fn heartbeat(&mut self, standstill: bool) -> Result<(), HalError> {
        let mut s = lock(&self.inner);
        s.heartbeat_seq = s.heartbeat_seq.wrapping_add(1);
        let m = Message::Heartbeat {
            node: s.cfg.node,
            seq: s.heartbeat_seq,
            standstill,
        };
        s.send(&m)
    }

    /// Frames received that were not this node's feedback (or did not decode).
    pub fn foreign_or_bad_frames(&self) -> u64 {
        lock(&self.inner).foreign_or_bad_frames
    }

    /// The drive's latest heartbeat said it holds the wheels stopped.
    pub fn drive_reports_stopped(&self) -> bool {
        lock(&self.inner).drive_stopped
    }
}

impl<B: CanBus, C: Clock> Motors for CanMotors<B, C> {
    fn set_wheel_speeds(&mut self, rad_s: [f64; 4]) -> Result<(), HalError> {
        if let Err(e) = check_wheel_command(&rad_s) {
            // Reject and stop, as the Motors contract asks.
            let _ = self.stop();
            return Err(e);
        }
        let now = self.clock.now();
        let mut s = lock(&self.inner);
        s.pump(now)?;
        if let Err(e) = s.drive_alive(now) {
            // A drive that has gone quiet (or speaks another version) is told to stop, and the
            // controller is told why (it latches a standstill on a command error).
            let node = s.cfg.node;
            let _ = s.send(&Message::Stop { node });
            return Err(e);
        }
        let node = s.cfg.node;
        s.send(&Message::WheelCommand { node, rad_s })
    }

    fn wheel_speeds(&mut self) -> Result<WheelReading, HalError> {
        let now = self.clock.now();
        let mut s = lock(&self.inner);
        s.pump(now)?;
        match s.encoder {
            None => Err(HalError::NotReady {
                device: Device::Motors,
            }),
            Some(r) if now.saturating_since(r.stamp) > s.timeout => Err(HalError::Timeout {
                device: Device::Motors,
            }),
            Some(r) => Ok(r),
        }
    }

    fn stop(&mut self) -> Result<(), HalError> {
        let mut s = lock(&self.inner);
        let node = s.cfg.node;
        s.send(&Message::Stop { node })?;
        s.send(&Message::WheelCommand {
            node,
            rad_s: [0.0; 4],
        })
    }
}

/// The node's load cell over CAN.
pub struct CanLoadCell<B, C> {
    inner: Arc<Mutex<Inner<B>>>,
    clock: C,
}

impl<B: CanBus, C: Clock> LoadCell for CanLoadCell<B, C> {
    /// The newest load-cell frame; a frame with the sequence number already returned comes back
    /// marked `Stale` (no new conversion); none yet is `NotReady`; too old is `Timeout`.
    fn read(&mut self) -> Result<ForceSample, HalError> {
        let now = self.clock.now();
        let mut s = lock(&self.inner);
        s.pump(now)?;
        let Some((sample, seq)) = s.load else {
            return Err(HalError::NotReady {
                device: Device::LoadCell,
            });
        };
        if now.saturating_since(sample.stamp) > s.timeout {
            return Err(HalError::Timeout {
                device: Device::LoadCell,
            });
        }
        if s.returned_seq == Some(seq) {
            return Ok(ForceSample {
                status: SampleStatus::Stale,
                ..sample
            });
        }
        s.returned_seq = Some(seq);
        Ok(sample)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ManualClock;
    use crate::can::InMemoryBus;

    fn setup() -> (
        CanMotors<InMemoryBus, ManualClock>,
        CanLoadCell<InMemoryBus, ManualClock>,
        InMemoryBus,
        ManualClock,
    ) {
        let (robot, rig) = InMemoryBus::pair(64);
        let clock = ManualClock::default();
        let cfg = CanNodeConfig {
            node: 4,
            ..Default::default()
        };
        let (m, l) = CanNode::split(robot, clock.clone(), cfg).unwrap();
        (m, l, rig, clock)
    }

    fn send(rig: &mut InMemoryBus, m: Message) {
        rig.send(&protocol::encode(&m).unwrap()).unwrap();
    }

    #[test]
    fn commands_reach_the_rig_and_feedback_comes_back() {
        let (mut motors, mut cell, mut rig, clock) = setup();
        motors.set_wheel_speeds([1.0, -1.0, 0.5, 0.25]).unwrap();
        let got = protocol::decode(&rig.try_recv().unwrap().unwrap()).unwrap();
        assert_eq!(
            got,
            Message::WheelCommand {
                node: 4,
                rad_s: [1.0, -1.0, 0.5, 0.25]
            }
        );
        assert!(matches!(
            motors.wheel_speeds(),
            Err(HalError::NotReady { .. })
        ));
        assert!(matches!(cell.read(), Err(HalError::NotReady { .. })));
        clock.set(Time::from_millis(10));
        send(
            &mut rig,
            Message::Encoder {
                node: 4,
                rad_s: [0.9, -0.9, 0.5, 0.2],
            },
        );
        send(
            &mut rig,
            Message::Encoder {
                node: 5,
                rad_s: [9.0; 4],
            },
        ); // other robot
        send(
            &mut rig,
            Message::LoadCell {
                node: 4,
                force_n: 1.5,
                status: SampleStatus::Valid,
                seq: 1,
            },
        );
        // Reading the load cell first must not lose the encoder frame.
        let s = cell.read().unwrap();
        assert_eq!(
            (s.force_n, s.status, s.stamp),
            (1.5, SampleStatus::Valid, Time::from_millis(10))
        );
        assert_eq!(cell.read().unwrap().status, SampleStatus::Stale);
        let w = motors.wheel_speeds().unwrap();
        assert_eq!(w.rad_s, [0.9, -0.9, 0.5, 0.2]);
        assert_eq!(motors.foreign_or_bad_frames(), 1);
        send(
            &mut rig,
            Message::LoadCell {
                node: 4,
                force_n: 2.0,
                status: SampleStatus::Valid,
                seq: 2,
            },
        );
        assert_eq!(cell.read().unwrap().force_n, 2.0);
        // Silence: both time out.
        clock.set(Time::from_millis(100));
        assert!(matches!(cell.read(), Err(HalError::Timeout { .. })));
        assert!(matches!(
            motors.wheel_speeds(),
            Err(HalError::Timeout { .. })
        ));
    }

    #[test]
    fn drive_heartbeat_loss_and_version_mismatch_refuse_commands() {
        let (mut motors, _cell, mut rig, clock) = setup();
        let hb = |rig: &mut InMemoryBus, seq| {
            send(
                rig,
                Message::DriveHeartbeat {
                    node: 4,
                    seq,
                    stopped: false,
                },
            )
        };
        // Before any heartbeat: allowed for the timeout from the first call.
        motors.set_wheel_speeds([1.0; 4]).unwrap();
        clock.set(Time::from_millis(150));
        hb(&mut rig, 1);
        // Frames are stamped when received: this call files the heartbeat at 150 ms.
        motors.set_wheel_speeds([1.0; 4]).unwrap();
        // 201 ms after the last heartbeat: refused, and a stop goes out.
        clock.set(Time::from_millis(351));
        while rig.try_recv().unwrap().is_some() {}
        let e = motors.set_wheel_speeds([1.0; 4]).unwrap_err();
        assert_eq!(
            e,
            HalError::Timeout {
                device: Device::Motors
            }
        );
        assert_eq!(
            protocol::decode(&rig.try_recv().unwrap().unwrap()).unwrap(),
            Message::Stop { node: 4 }
        );
        assert!(rig.try_recv().unwrap().is_none(), "no wheel command sent");
        // Heard again: commands flow.
        hb(&mut rig, 2);
        motors.set_wheel_speeds([1.0; 4]).unwrap();
        // A drive of another version: refused with a message naming both versions.
        let mut f = protocol::encode(&Message::DriveHeartbeat {
            node: 4,
            seq: 3,
            stopped: false,
        })
        .unwrap();
        f.data[2] = protocol::PROTOCOL_VERSION + 1;
        rig.send(&f).unwrap();
        let e = motors.set_wheel_speeds([1.0; 4]).unwrap_err();
        assert!(e.to_string().contains("version 2"), "{e}");
    }

    #[test]
    fn pose_frames_pair_into_tracking_samples() {
        let (robot, mut rig) = InMemoryBus::pair(64);
        let clock = ManualClock::new(Time::from_millis(100));
        let cfg = CanNodeConfig {
            node: 4,
            ..Default::default()
        };
        let (_m, _l, mut tr) = CanNode::split_with_tracking(robot, clock.clone(), cfg).unwrap();
        let pose = |body, pose, seq| Message::Pose {
            node: 4,
            body,
            pose,
            seq,
            age_ms: 20,
        };
        assert_eq!(tr.poll().unwrap(), None);
        send(
            &mut rig,
            pose(TrackedBody::Robot, Some(Pose2::new(1.0, 2.0, 0.5)), 7),
        );
        assert_eq!(tr.poll().unwrap(), None, "waits for the object frame");
        send(&mut rig, pose(TrackedBody::Object, None, 7));
        let s = tr.poll().unwrap().unwrap();
        assert_eq!(s.stamp, Time::from_millis(80));
        assert_eq!(s.object, None);
        let r = s.robot.unwrap();
        assert!(
            (r.x - 1.0).abs() < 1e-3 && (r.y - 2.0).abs() < 1e-3 && (r.theta - 0.5).abs() < 1e-3
        );
        assert_eq!(tr.poll().unwrap(), None, "each frame once");
        // A robot frame whose object partner was lost does not pair with the next object frame.
        send(
            &mut rig,
            pose(TrackedBody::Robot, Some(Pose2::new(1.0, 2.0, 0.5)), 8),
        );
        send(
            &mut rig,
            pose(TrackedBody::Object, Some(Pose2::new(2.0, 2.0, 0.0)), 9),
        );
        assert_eq!(tr.poll().unwrap(), None);
    }

    #[test]
    fn stop_heartbeat_and_invalid_commands() {
        let (mut motors, _cell, mut rig, _clock) = setup();
        motors.heartbeat(true).unwrap();
        assert_eq!(
            protocol::decode(&rig.try_recv().unwrap().unwrap()).unwrap(),
            Message::Heartbeat {
                node: 4,
                seq: 1,
                standstill: true
            }
        );
        let e = motors
            .set_wheel_speeds([f64::NAN, 0.0, 0.0, 0.0])
            .unwrap_err();
        assert!(matches!(e, HalError::InvalidCommand { index: 0, .. }));
        assert_eq!(
            protocol::decode(&rig.try_recv().unwrap().unwrap()).unwrap(),
            Message::Stop { node: 4 }
        );
        assert_eq!(
            protocol::decode(&rig.try_recv().unwrap().unwrap()).unwrap(),
            Message::WheelCommand {
                node: 4,
                rad_s: [0.0; 4]
            }
        );
        // Out of the layout's range: rejected (not wrapped).
        assert!(motors.set_wheel_speeds([0.0, 0.0, 0.0, 1000.0]).is_err());
        assert!(rig.try_recv().unwrap().is_none());
        let bad = CanNodeConfig {
            node: 200,
            ..Default::default()
        };
        assert!(CanNode::split(rig.clone(), ManualClock::default(), bad).is_err());
        let bad = CanNodeConfig {
            drive_heartbeat_timeout_s: 0.0,
            ..Default::default()
        };
        let e = CanNode::split(rig, ManualClock::default(), bad)
            .err()
            .unwrap();
        assert_eq!(e.field, "drive_heartbeat_timeout_s");
    }
}
