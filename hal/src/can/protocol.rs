//! The robot's CAN frame layout (classic CAN, 11-bit ids, little-endian payloads). `n` is the
//! node (robot) id, 0..=0x7F.
//!
//! | id | direction | payload | meaning |
//! |---|---|---|---|
//! | `0x080 + n` | robot → drive | 0 bytes | stop now (zero all wheels) |
//! | `0x100 + n` | robot → drive | 4 × i16, 0.01 rad/s | wheel-speed command FL, FR, RL, RR |
//! | `0x180 + n` | drive → robot | 4 × i16, 0.01 rad/s | measured wheel speeds (encoders) |
//! | `0x200 + n` | sensor → robot | i32 force, 0.1 mN; u8 status (0 valid, 2 stale, 3 fault); u8 sequence | load cell |
//! | `0x280 + n` | tracker → robot | i16 x, i16 y (0.2 mm); i16 θ (1e-4 rad); u8 age (ms); u8 flags | robot pose |
//! | `0x300 + n` | tracker → robot | as `0x280` | object pose |
//! | `0x700 + n` | robot → drive | u8 sequence; u8 state (0 run, 1 standstill); u8 version | robot heartbeat |
//! | `0x780 + n` | drive → robot | u8 sequence; u8 state (0 run, 1 stopped); u8 version | drive heartbeat |
//!
//! The drive side (motor controller, or the HIL rig) must stop the wheels when neither a command
//! nor a heartbeat arrived for 100 ms ([`DRIVE_TIMEOUT_S`]), and sends its own heartbeat at
//! ≥ 10 Hz; the robot stops commanding a drive whose heartbeat it has not heard for
//! `CanNodeConfig::drive_heartbeat_timeout_s`. Speeds beyond ±327.67 rad/s are not
//! representable and are rejected, never wrapped.
//!
//! Pose frames (the HIL rig's stand-in for motion capture): `flags` bit 0 = pose valid (0: the
//! body's markers were not seen), bits 1–7 = frame sequence (7 bits, wraps); a robot and an object
//! frame with the same sequence form one tracking frame, captured `age` ms before it was sent.
//!
//! **Versioning**: both heartbeats carry [`PROTOCOL_VERSION`]; a heartbeat of another version
//! decodes as [`DecodeError::Version`] and counts as no heartbeat, so mismatched ends never drive.
//! A change of any id, length or scaling bumps the version; payloads only ever grow at the end
//! within the same version.

use super::CanFrame;
use crate::{Device, HalError, SampleStatus};
use geometry::Pose2;
use thiserror::Error;

/// Id base of the stop frame.
pub const STOP_BASE: u16 = 0x080;
/// Id base of the wheel-speed command.
pub const COMMAND_BASE: u16 = 0x100;
/// Id base of the encoder feedback.
pub const ENCODER_BASE: u16 = 0x180;
/// Id base of the load-cell sample.
pub const LOAD_CELL_BASE: u16 = 0x200;
/// Id base of the robot pose frame.
pub const ROBOT_POSE_BASE: u16 = 0x280;
/// Id base of the object pose frame.
pub const OBJECT_POSE_BASE: u16 = 0x300;
/// Position per LSB in pose frames, m.
pub const POSITION_LSB_M: f64 = 2e-4;
/// Angle per LSB in pose frames, rad.
pub const ANGLE_LSB_RAD: f64 = 1e-4;
/// Id base of the robot's heartbeat.
pub const HEARTBEAT_BASE: u16 = 0x700;
/// Id base of the drive's (motor controller's or HIL rig's) heartbeat.
pub const DRIVE_HEARTBEAT_BASE: u16 = 0x780;
/// Version of this layout, carried in both heartbeats.
pub const PROTOCOL_VERSION: u8 = 1;
/// Largest node id.
pub const MAX_NODE: u8 = 0x7F;
/// Wheel speed per LSB, rad/s.
pub const SPEED_LSB_RAD_S: f64 = 0.01;
/// Force per LSB, N.
pub const FORCE_LSB_N: f64 = 1e-4;
/// Drive-side timeout without command or heartbeat, s.
pub const DRIVE_TIMEOUT_S: f64 = 0.1;

/// A decoded frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    /// Stop now.
    Stop {
        /// Node id.
        node: u8,
    },
    /// Wheel-speed command, rad/s, FL, FR, RL, RR.
    WheelCommand {
        /// Node id.
        node: u8,
        /// Speeds, rad/s.
        rad_s: [f64; 4],
    },
    /// Encoder feedback, rad/s.
    Encoder {
        /// Node id.
        node: u8,
        /// Speeds, rad/s.
        rad_s: [f64; 4],
    },
    /// Load-cell sample.
    LoadCell {
        /// Node id.
        node: u8,
        /// Force, N.
        force_n: f64,
        /// Sensor status.
        status: SampleStatus,
        /// Sequence counter (wraps); a repeat means no new conversion.
        seq: u8,
    },
    /// A tracked pose (robot or object).
    Pose {
        /// Node id.
        node: u8,
        /// Which body.
        body: TrackedBody,
        /// The pose in the world frame; `None` when the markers were not seen.
        pose: Option<Pose2>,
        /// Frame sequence, 0..=127 (wraps).
        seq: u8,
        /// Capture-to-send time, ms (saturates at 255).
        age_ms: u8,
    },
    /// The robot's heartbeat.
    Heartbeat {
        /// Node id.
        node: u8,
        /// Sequence counter (wraps).
        seq: u8,
        /// The robot is at a latched standstill.
        standstill: bool,
    },
    /// The drive's heartbeat.
    DriveHeartbeat {
        /// Node id.
        node: u8,
        /// Sequence counter (wraps).
        seq: u8,
        /// The drive holds the wheels stopped (stop frame, or no command within the timeout).
        stopped: bool,
    },
}

/// The body a pose frame is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackedBody {
    /// The robot itself.
    Robot,
    /// The object.
    Object,
}

/// A frame that is not one of ours or is malformed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum DecodeError {
    /// The id belongs to no message of the layout.
    #[error("CAN id {id:#05x} is not in the robot's frame layout")]
    UnknownId {
        /// The id.
        id: u16,
    },
    /// The payload length does not match the message.
    #[error("CAN id {id:#05x}: payload of {len} bytes, expected {expected}")]
    BadLength {
        /// The id.
        id: u16,
        /// Received length.
        len: u8,
        /// Expected length.
        expected: u8,
    },
    /// A heartbeat of another protocol version.
    #[error("CAN id {id:#05x}: protocol version {got}, this end speaks {expected}")]
    Version {
        /// The id.
        id: u16,
        /// The version received.
        got: u8,
        /// [`PROTOCOL_VERSION`].
        expected: u8,
    },
    /// A field holds a value the layout does not define.
    #[error("CAN id {id:#05x}: field {field} holds undefined value {value}")]
    BadField {
        /// The id.
        id: u16,
        /// The field.
        field: &'static str,
        /// The value.
        value: u8,
    },
}

fn node_check(node: u8, device: Device) -> Result<(), HalError> {
    if node > MAX_NODE {
        return Err(HalError::InvalidCommand {
            device,
            index: 0,
            value: f64::from(node),
        });
    }
    Ok(())
}

fn speeds_to_bytes(rad_s: &[f64; 4], device: Device) -> Result<[u8; 8], HalError> {
    let mut b = [0u8; 8];
    for (i, &w) in rad_s.iter().enumerate() {
        let lsb = (w / SPEED_LSB_RAD_S).round();
        if !(lsb.is_finite() && lsb >= f64::from(i16::MIN) && lsb <= f64::from(i16::MAX)) {
            return Err(HalError::InvalidCommand {
                device,
                index: i,
                value: w,
            });
        }
        b[2 * i..2 * i + 2].copy_from_slice(&(lsb as i16).to_le_bytes());
    }
    Ok(b)
}

fn bytes_to_speeds(d: &[u8]) -> [f64; 4] {
    std::array::from_fn(|i| {
        f64::from(i16::from_le_bytes([d[2 * i], d[2 * i + 1]])) * SPEED_LSB_RAD_S
    })
}

fn frame(id: u16, payload: &[u8]) -> CanFrame {
    // Ids are base + node ≤ 0x77F and payloads ≤ 8 bytes by construction.
    let mut data = [0u8; 8];
    data[..payload.len()].copy_from_slice(payload);
    CanFrame {
        id,
        len: payload.len() as u8,
        data,
    }
}

/// Encodes a message; errors for a node id beyond [`MAX_NODE`] or a value the layout cannot
/// represent (non-finite or out-of-range speed or force).
pub fn encode(m: &Message) -> Result<CanFrame, HalError> {
    match *m {
        Message::Stop { node } => {
            node_check(node, Device::Motors)?;
            Ok(frame(STOP_BASE + u16::from(node), &[]))
        }
        Message::WheelCommand { node, rad_s } => {
            node_check(node, Device::Motors)?;
            Ok(frame(
                COMMAND_BASE + u16::from(node),
                &speeds_to_bytes(&rad_s, Device::Motors)?,
            ))
        }
        Message::Encoder { node, rad_s } => {
            node_check(node, Device::Motors)?;
            Ok(frame(
                ENCODER_BASE + u16::from(node),
                &speeds_to_bytes(&rad_s, Device::Motors)?,
            ))
        }
        Message::LoadCell {
            node,
            force_n,
            status,
            seq,
        } => {
            node_check(node, Device::LoadCell)?;
            let lsb = (force_n / FORCE_LSB_N).round();
            if !(lsb.is_finite() && lsb >= f64::from(i32::MIN) && lsb <= f64::from(i32::MAX)) {
                return Err(HalError::InvalidCommand {
                    device: Device::LoadCell,
                    index: 0,
                    value: force_n,
                });
            }
            let st = match status {
                SampleStatus::Valid => 0u8,
                SampleStatus::Stale => 2,
                SampleStatus::Fault => 3,
            };
            let f = (lsb as i32).to_le_bytes();
            Ok(frame(
                LOAD_CELL_BASE + u16::from(node),
                &[f[0], f[1], f[2], f[3], st, seq],
            ))
        }
        Message::Heartbeat {
            node,
            seq,
            standstill,
        } => {
            node_check(node, Device::Motors)?;
            Ok(frame(
                HEARTBEAT_BASE + u16::from(node),
                &[seq, u8::from(standstill), PROTOCOL_VERSION],
            ))
        }
        Message::Pose {
            node,
            body,
            pose,
            seq,
            age_ms,
        } => {
            node_check(node, Device::Tracking)?;
            let base = match body {
                TrackedBody::Robot => ROBOT_POSE_BASE,
                TrackedBody::Object => OBJECT_POSE_BASE,
            };
            let mut b = [0u8; 8];
            if let Some(p) = pose {
                let theta = geometry::wrap_angle(p.theta);
                for (i, (v, lsb)) in [
                    (p.x, POSITION_LSB_M),
                    (p.y, POSITION_LSB_M),
                    (theta, ANGLE_LSB_RAD),
                ]
                .into_iter()
                .enumerate()
                {
                    let q = (v / lsb).round();
                    if !(q.is_finite() && q >= f64::from(i16::MIN) && q <= f64::from(i16::MAX)) {
                        return Err(HalError::InvalidCommand {
                            device: Device::Tracking,
                            index: i,
                            value: v,
                        });
                    }
                    b[2 * i..2 * i + 2].copy_from_slice(&(q as i16).to_le_bytes());
                }
            }
            b[6] = age_ms;
            b[7] = u8::from(pose.is_some()) | ((seq & 0x7F) << 1);
            Ok(frame(base + u16::from(node), &b))
        }
        Message::DriveHeartbeat { node, seq, stopped } => {
            node_check(node, Device::Motors)?;
            Ok(frame(
                DRIVE_HEARTBEAT_BASE + u16::from(node),
                &[seq, u8::from(stopped), PROTOCOL_VERSION],
            ))
        }
    }
}

/// Decodes a frame.
pub fn decode(f: &CanFrame) -> Result<Message, DecodeError> {
    let id = f.id;
    let (base, node) = match id {
        0x080..=0x0FF => (STOP_BASE, id - STOP_BASE),
        0x100..=0x17F => (COMMAND_BASE, id - COMMAND_BASE),
        0x180..=0x1FF => (ENCODER_BASE, id - ENCODER_BASE),
        0x200..=0x27F => (LOAD_CELL_BASE, id - LOAD_CELL_BASE),
        0x280..=0x2FF => (ROBOT_POSE_BASE, id - ROBOT_POSE_BASE),
        0x300..=0x37F => (OBJECT_POSE_BASE, id - OBJECT_POSE_BASE),
        0x700..=0x77F => (HEARTBEAT_BASE, id - HEARTBEAT_BASE),
        0x780..=0x7FF => (DRIVE_HEARTBEAT_BASE, id - DRIVE_HEARTBEAT_BASE),
        _ => return Err(DecodeError::UnknownId { id }),
    };
    // node < 0x80 by the match ranges.
    let node = node as u8;
    let expected = match base {
        STOP_BASE => 0,
        COMMAND_BASE | ENCODER_BASE | ROBOT_POSE_BASE | OBJECT_POSE_BASE => 8,
        LOAD_CELL_BASE => 6,
        _ => 3,
    };
    if f.len != expected {
        return Err(DecodeError::BadLength {
            id,
            len: f.len,
            expected,
        });
    }
    let d = f.payload();
    Ok(match base {
        STOP_BASE => Message::Stop { node },
        COMMAND_BASE => Message::WheelCommand {
            node,
            rad_s: bytes_to_speeds(d),
        },
        ENCODER_BASE => Message::Encoder {
            node,
            rad_s: bytes_to_speeds(d),
        },
        ROBOT_POSE_BASE | OBJECT_POSE_BASE => {
            let v = |i: usize| f64::from(i16::from_le_bytes([d[2 * i], d[2 * i + 1]]));
            let valid = d[7] & 1 == 1;
            Message::Pose {
                node,
                body: if base == ROBOT_POSE_BASE {
                    TrackedBody::Robot
                } else {
                    TrackedBody::Object
                },
                pose: valid.then(|| {
                    Pose2::new(
                        v(0) * POSITION_LSB_M,
                        v(1) * POSITION_LSB_M,
                        v(2) * ANGLE_LSB_RAD,
                    )
                }),
                seq: d[7] >> 1,
                age_ms: d[6],
            }
        }
        LOAD_CELL_BASE => {
            let status = match d[4] {
                0 => SampleStatus::Valid,
                2 => SampleStatus::Stale,
                3 => SampleStatus::Fault,
                value => {
                    return Err(DecodeError::BadField {
                        id,
                        field: "status",
                        value,
                    });
                }
            };
            Message::LoadCell {
                node,
                force_n: f64::from(i32::from_le_bytes([d[0], d[1], d[2], d[3]])) * FORCE_LSB_N,
                status,
                seq: d[5],
            }
        }
        _ => {
            if d[2] != PROTOCOL_VERSION {
                return Err(DecodeError::Version {
                    id,
                    got: d[2],
                    expected: PROTOCOL_VERSION,
                });
            }
            if d[1] > 1 {
                return Err(DecodeError::BadField {
                    id,
                    field: "state",
                    value: d[1],
                });
            }
            if base == HEARTBEAT_BASE {
                Message::Heartbeat {
                    node,
                    seq: d[0],
                    standstill: d[1] == 1,
                }
            } else {
                Message::DriveHeartbeat {
                    node,
                    seq: d[0],
                    stopped: d[1] == 1,
                }
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_within_one_lsb() {
        let msgs = [
            Message::Stop { node: 3 },
            Message::WheelCommand {
                node: 0x7F,
                rad_s: [1.234, -5.0, 0.0, 327.67],
            },
            Message::Encoder {
                node: 0,
                rad_s: [-327.68, 0.005, -0.004, 12.0],
            },
            Message::LoadCell {
                node: 5,
                force_n: -3.21987,
                status: SampleStatus::Fault,
                seq: 255,
            },
            Message::Heartbeat {
                node: 9,
                seq: 7,
                standstill: true,
            },
            Message::DriveHeartbeat {
                node: 0x7F,
                seq: 255,
                stopped: false,
            },
        ];
        for m in msgs {
            let back = decode(&encode(&m).unwrap()).unwrap();
            match (m, back) {
                (
                    Message::WheelCommand { rad_s: a, .. },
                    Message::WheelCommand { rad_s: b, .. },
                )
                | (Message::Encoder { rad_s: a, .. }, Message::Encoder { rad_s: b, .. }) => {
                    for i in 0..4 {
                        assert!((a[i] - b[i]).abs() <= SPEED_LSB_RAD_S / 2.0 + 1e-12);
                    }
                }
                (Message::LoadCell { force_n: a, .. }, Message::LoadCell { force_n: b, .. }) => {
                    assert!((a - b).abs() <= FORCE_LSB_N / 2.0 + 1e-12);
                }
                (a, b) => assert_eq!(a, b),
            }
        }
        let f = encode(&Message::WheelCommand {
            node: 2,
            rad_s: [1.0, 0.0, 0.0, 0.0],
        })
        .unwrap();
        assert_eq!((f.id, f.len, f.data[0], f.data[1]), (0x102, 8, 100, 0));
    }

    #[test]
    fn rejects_what_the_layout_cannot_hold() {
        let too_fast = Message::WheelCommand {
            node: 1,
            rad_s: [0.0, 400.0, 0.0, 0.0],
        };
        assert!(matches!(
            encode(&too_fast),
            Err(HalError::InvalidCommand { index: 1, .. })
        ));
        let nan = Message::LoadCell {
            node: 1,
            force_n: f64::NAN,
            status: SampleStatus::Valid,
            seq: 0,
        };
        assert!(encode(&nan).is_err());
        assert!(encode(&Message::Stop { node: 0x80 }).is_err());
        assert_eq!(
            decode(&CanFrame::new(0x400, &[]).unwrap()),
            Err(DecodeError::UnknownId { id: 0x400 })
        );
        assert_eq!(
            decode(&CanFrame::new(0x101, &[0; 4]).unwrap()),
            Err(DecodeError::BadLength {
                id: 0x101,
                len: 4,
                expected: 8
            })
        );
        let p = Message::Pose {
            node: 2,
            body: TrackedBody::Object,
            pose: Some(Pose2::new(1.23456, -2.5, 3.1)),
            seq: 130,
            age_ms: 12,
        };
        match decode(&encode(&p).unwrap()).unwrap() {
            Message::Pose {
                node: 2,
                body: TrackedBody::Object,
                pose: Some(q),
                seq: 2,
                age_ms: 12,
            } => {
                assert!((q.x - 1.23456).abs() <= POSITION_LSB_M / 2.0 + 1e-12);
                assert!((q.y + 2.5).abs() <= POSITION_LSB_M / 2.0 + 1e-12);
                assert!((q.theta - 3.1).abs() <= ANGLE_LSB_RAD / 2.0 + 1e-12);
            }
            other => panic!("{other:?}"),
        }
        let lost = Message::Pose {
            node: 2,
            body: TrackedBody::Robot,
            pose: None,
            seq: 5,
            age_ms: 0,
        };
        assert_eq!(decode(&encode(&lost).unwrap()).unwrap(), lost);
        let far = Message::Pose {
            node: 2,
            body: TrackedBody::Robot,
            pose: Some(Pose2::new(7.0, 0.0, 0.0)),
            seq: 5,
            age_ms: 0,
        };
        assert!(matches!(
            encode(&far),
            Err(HalError::InvalidCommand { index: 0, .. })
        ));
        let hb = encode(&Message::DriveHeartbeat {
            node: 3,
            seq: 1,
            stopped: true,
        })
        .unwrap();
        assert_eq!(
            (hb.id, hb.payload()),
            (0x783, &[1u8, 1, PROTOCOL_VERSION][..])
        );
        assert_eq!(
            decode(&CanFrame::new(0x703, &[1, 0, PROTOCOL_VERSION + 1]).unwrap()),
            Err(DecodeError::Version {
                id: 0x703,
                got: PROTOCOL_VERSION + 1,
                expected: PROTOCOL_VERSION
            })
        );
        assert!(matches!(
            decode(&CanFrame::new(0x201, &[0, 0, 0, 0, 1, 0]).unwrap()),
            Err(DecodeError::BadField {
                field: "status",
                ..
            })
        ));
    }
}
