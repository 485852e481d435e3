//! The Rust side of each `.lcm` struct: the per-message [`Header`], and for every message body
//! its members in file order. Encoding checks the same rules decoding does (lengths, NaN), so
//! whatever we send, every decoder accepts.

use super::codec::{
    DecodeError, EncodeError, Reader, SliceSource, Source, Writer, first_not_increasing,
};
use super::schema::{self, Schema};
use super::vocab;
use crate::bus::RobotId;
use crate::message::{Agreement, FormationProposal, PositionClaim};
use crate::robot_io::{ForceStatus, RobotSensorsMsg, TrackedRobot, TrackingMsg, WheelCommandMsg};
use crate::runtime::{AssignmentMsg, DesiredWrenchMsg, RobotStatusMsg, StandstillMsg};

/// Most robots in one tracking frame, proposal, agreement or `have` list.
pub const MAX_ROBOTS: usize = 64;
/// Most look-ahead wrenches in a desired-wrench message.
pub const MAX_LOOKAHEAD: usize = 1024;
/// Most waypoints in an assignment.
pub const MAX_WAYPOINTS: usize = 1024;

/// An LCM type: its schema (hence fingerprint) and its members' encoding.
pub trait LcmType: Sized {
    /// The `.lcm` definition.
    const SCHEMA: &'static Schema;

    /// Encodes the members (no fingerprint).
    fn encode_fields(&self, w: &mut Writer) -> Result<(), EncodeError>;

    /// Decodes the members (no fingerprint).
    fn decode_fields<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError>;

    /// The fingerprint lcm-gen computes for this type.
    fn fingerprint() -> u64 {
        Self::SCHEMA.fingerprint()
    }

    /// A whole LCM payload: fingerprint, then members.
    fn encode(&self) -> Result<Vec<u8>, EncodeError> {
        let mut w = Writer::new();
        w.u64_bits(Self::fingerprint());
        self.encode_fields(&mut w)?;
        Ok(w.into_bytes())
    }

    /// Decodes a whole LCM payload, refusing a wrong fingerprint and trailing bytes.
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let mut src = SliceSource::new(bytes);
        let mut r = Reader::new(&mut src);
        let found = r.u64_bits("fingerprint")?;
        if found != Self::fingerprint() {
            return Err(DecodeError::WrongFingerprint {
                type_name: Self::SCHEMA.name,
                expected: Self::fingerprint(),
                found,
            });
        }
        let v = Self::decode_fields(&mut r)?;
        match src.remaining() {
            Some(0) | None => Ok(v),
            Some(n) => Err(DecodeError::TrailingBytes(n, Self::SCHEMA.name)),
        }
    }
}

/// `cotransport.header`: who sent a message, in which incarnation, as which number, when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Header {
    /// Sender id.
    pub sender: RobotId,
    /// The sender endpoint's incarnation; a new value means it restarted (sequence begins anew).
    pub session: u64,
    /// Sequence number per sender across all channels (≤ `i64::MAX`).
    pub seq: u64,
    /// Sender's clock when published, s.
    pub sent_at: f64,
}

impl LcmType for Header {
    const SCHEMA: &'static Schema = &schema::HEADER;

    fn encode_fields(&self, w: &mut Writer) -> Result<(), EncodeError> {
        w.i64(i64::from(self.sender));
        w.u64_bits(self.session);
        w.u64_checked("header.seq", self.seq)?;
        w.finite("header.sent_at", self.sent_at)
    }

    fn decode_fields<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        Ok(Self {
            sender: r.u32("header.sender")?,
            session: r.u64_bits("header.session")?,
            seq: r.u63("header.seq")?,
            sent_at: r.finite("header.sent_at")?,
        })
    }
}

impl LcmType for TrackedRobot {
    const SCHEMA: &'static Schema = &schema::TRACKED_ROBOT;

    fn encode_fields(&self, w: &mut Writer) -> Result<(), EncodeError> {
        w.i64(i64::from(self.robot));
        w.finite_array("tracked_robot.pose", &self.pose)
    }

    fn decode_fields<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        Ok(Self {
            robot: r.u32("tracked_robot.robot")?,
            pose: r.finite_array("tracked_robot.pose")?,
        })
    }
}

/// A message body: an LCM struct whose first member is `header hdr`.
pub trait Body: Sized {
    /// The `.lcm` definition (header included).
    const SCHEMA: &'static Schema;
    /// Encodes the members after the header.
    fn encode_body(&self, w: &mut Writer) -> Result<(), EncodeError>;
    /// Decodes the members after the header.
    fn decode_body<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError>;
}

/// A message body with its header: the Rust type of one `.lcm` message struct.
#[derive(Debug, Clone, PartialEq)]
pub struct Stamped<T> {
    /// The `hdr` member.
    pub header: Header,
    /// The other members.
    pub body: T,
}

impl<T: Body> LcmType for Stamped<T> {
    const SCHEMA: &'static Schema = T::SCHEMA;

    fn encode_fields(&self, w: &mut Writer) -> Result<(), EncodeError> {
        self.header.encode_fields(w)?;
        self.body.encode_body(w)
    }

    fn decode_fields<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        let header = Header::decode_fields(r)?;
        let body = T::decode_body(r)?;
        Ok(Self { header, body })
    }
}

/// `cotransport.robot_status`.
pub type RobotStatusLcm = Stamped<RobotStatusMsg>;
/// `cotransport.tracking_poses`.
pub type TrackingPosesLcm = Stamped<TrackingMsg>;
/// `cotransport.desired_wrench`.
pub type DesiredWrenchLcm = Stamped<DesiredWrenchMsg>;
/// `cotransport.formation_proposal`.
pub type FormationProposalLcm = Stamped<FormationProposal>;
/// `cotransport.agreement`.
pub type AgreementLcm = Stamped<Agreement>;
/// `cotransport.position_claim`.
pub type PositionClaimLcm = Stamped<PositionClaim>;
/// `cotransport.wheel_command`.
pub type WheelCommandLcm = Stamped<WheelCommandMsg>;
/// `cotransport.robot_sensors`.
pub type RobotSensorsLcm = Stamped<RobotSensorsMsg>;
/// `cotransport.standstill`.
pub type StandstillLcm = Stamped<StandstillMsg>;
/// `cotransport.assignment`.
pub type AssignmentLcm = Stamped<AssignmentMsg>;

impl Body for RobotStatusMsg {
    const SCHEMA: &'static Schema = &schema::ROBOT_STATUS;

    fn encode_body(&self, w: &mut Writer) -> Result<(), EncodeError> {
        w.i64(i64::from(self.robot));
        w.finite("robot_status.stamp", self.stamp)?;
        w.u8(vocab::mode_to_wire(self.mode));
        w.u64_bits(vocab::formation_to_wire(self.formation));
        w.bool(self.in_contact);
        w.bool(self.near_target);
        w.finite("robot_status.f_des", self.f_des)?;
        w.finite("robot_status.f_meas", self.f_meas)?;
        w.finite_array("robot_status.pose", &self.pose)?;
        w.finite("robot_status.lateral_error", self.lateral_error)?;
        w.finite("robot_status.orientation_error", self.orientation_error)?;
        w.bool(self.allocation_infeasible);
        w.string(
            "robot_status.standstill",
            vocab::standstill_kind_to_wire(self.standstill),
        )
    }

    fn decode_body<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        Ok(Self {
            robot: r.u32("robot_status.robot")?,
            stamp: r.finite("robot_status.stamp")?,
            mode: vocab::mode_from_wire("robot_status.mode", r.u8("robot_status.mode")?)?,
            formation: vocab::formation_from_wire(r.u64_bits("robot_status.formation")?),
            in_contact: r.bool("robot_status.in_contact")?,
            near_target: r.bool("robot_status.near_target")?,
            f_des: r.finite("robot_status.f_des")?,
            f_meas: r.finite("robot_status.f_meas")?,
            pose: r.finite_array("robot_status.pose")?,
            lateral_error: r.finite("robot_status.lateral_error")?,
            orientation_error: r.finite("robot_status.orientation_error")?,
            allocation_infeasible: r.bool("robot_status.allocation_infeasible")?,
            standstill: vocab::standstill_kind_from_wire(
                "robot_status.standstill",
                r.string("robot_status.standstill")?,
            )?,
        })
    }
}

impl Body for TrackingMsg {
    const SCHEMA: &'static Schema = &schema::TRACKING_POSES;

    fn encode_body(&self, w: &mut Writer) -> Result<(), EncodeError> {
        w.finite("tracking_poses.stamp", self.stamp)?;
        w.bool(self.object.is_some());
        w.finite_array(
            "tracking_poses.object_pose",
            &self.object.unwrap_or([0.0; 3]),
        )?;
        w.count("tracking_poses.num_robots", self.robots.len(), MAX_ROBOTS)?;
        self.robots.iter().try_for_each(|t| t.encode_fields(w))
    }

    fn decode_body<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        let stamp = r.finite("tracking_poses.stamp")?;
        let visible = r.bool("tracking_poses.object_visible")?;
        // An unseen object's pose means nothing; other senders may leave NaN there.
        let mut pose = [0.0; 3];
        for p in &mut pose {
            *p = r.f64_raw("tracking_poses.object_pose")?;
            if visible && !p.is_finite() {
                return Err(DecodeError::NotFinite {
                    field: "tracking_poses.object_pose",
                    value: *p,
                    rule: "finite",
                });
            }
        }
        let n = r.count("tracking_poses.num_robots", MAX_ROBOTS, 32)?;
        let robots = (0..n)
            .map(|_| TrackedRobot::decode_fields(r))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            stamp,
            object: visible.then_some(pose),
            robots,
        })
    }
}

impl Body for DesiredWrenchMsg {
    const SCHEMA: &'static Schema = &schema::DESIRED_WRENCH;

    fn encode_body(&self, w: &mut Writer) -> Result<(), EncodeError> {
        w.finite("desired_wrench.stamp", self.stamp)?;
        w.finite_array("desired_wrench.f_d", &self.f_d)?;
        w.count(
            "desired_wrench.num_lookahead",
            self.lookahead.len(),
            MAX_LOOKAHEAD,
        )?;
        for l in &self.lookahead {
            w.finite_array("desired_wrench.lookahead", l)?;
        }
        w.finite("desired_wrench.progress", self.progress)?;
        w.bool(self.finished);
        Ok(())
    }

    fn decode_body<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        let stamp = r.finite("desired_wrench.stamp")?;
        let f_d = r.finite_array("desired_wrench.f_d")?;
        let n = r.count("desired_wrench.num_lookahead", MAX_LOOKAHEAD, 24)?;
        let lookahead = (0..n)
            .map(|_| r.finite_array("desired_wrench.lookahead"))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            stamp,
            f_d,
            lookahead,
            progress: r.finite("desired_wrench.progress")?,
            finished: r.bool("desired_wrench.finished")?,
        })
    }
}

fn encode_ids(w: &mut Writer, field: &'static str, ids: &[RobotId]) -> Result<(), EncodeError> {
    w.count(field, ids.len(), MAX_ROBOTS)?;
    ids.iter().for_each(|&id| w.i64(i64::from(id)));
    Ok(())
}

fn decode_ids<S: Source + ?Sized>(
    r: &mut Reader<'_, S>,
    count: &'static str,
    field: &'static str,
) -> Result<Vec<RobotId>, DecodeError> {
    let n = r.count(count, MAX_ROBOTS, 8)?;
    (0..n).map(|_| r.u32(field)).collect()
}

impl Body for FormationProposal {
    const SCHEMA: &'static Schema = &schema::FORMATION_PROPOSAL;

    fn encode_body(&self, w: &mut Writer) -> Result<(), EncodeError> {
        w.i64(i64::from(self.round));
        w.count(
            "formation_proposal.num_positions",
            self.positions.len(),
            MAX_ROBOTS,
        )?;
        w.finite_array("formation_proposal.positions", &self.positions)?;
        w.count(
            "formation_proposal.num_targets",
            self.targets.len(),
            MAX_ROBOTS,
        )?;
        for t in &self.targets {
            w.finite_array("formation_proposal.targets", t)?;
        }
        w.not_nan("formation_proposal.cost", self.cost)?;
        w.bool(self.feasible);
        w.not_nan("formation_proposal.margin", self.margin)?;
        w.finite_array("formation_proposal.robot_position", &self.robot_position)?;
        encode_ids(w, "formation_proposal.num_have", &self.have)
    }

    fn decode_body<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        let round = r.u32("formation_proposal.round")?;
        let n = r.count("formation_proposal.num_positions", MAX_ROBOTS, 8)?;
        let positions = (0..n)
            .map(|_| r.finite("formation_proposal.positions"))
            .collect::<Result<_, _>>()?;
        let n = r.count("formation_proposal.num_targets", MAX_ROBOTS, 16)?;
        let targets = (0..n)
            .map(|_| r.finite_array("formation_proposal.targets"))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            round,
            positions,
            targets,
            cost: r.not_nan("formation_proposal.cost")?,
            feasible: r.bool("formation_proposal.feasible")?,
            margin: r.not_nan("formation_proposal.margin")?,
            robot_position: r.finite_array("formation_proposal.robot_position")?,
            have: decode_ids(r, "formation_proposal.num_have", "formation_proposal.have")?,
        })
    }
}

impl Body for Agreement {
    const SCHEMA: &'static Schema = &schema::AGREEMENT;

    fn encode_body(&self, w: &mut Writer) -> Result<(), EncodeError> {
        w.i64(i64::from(self.round));
        w.i64(i64::from(self.chosen));
        w.u64_bits(self.digest);
        w.count(
            "agreement.num_assignment",
            self.assignment.len(),
            MAX_ROBOTS,
        )?;
        for &a in &self.assignment {
            w.index("agreement.assignment", a)?;
        }
        encode_ids(w, "agreement.num_have", &self.have)?;
        w.not_nan("agreement.decided_at", self.decided_at)
    }

    fn decode_body<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        let round = r.u32("agreement.round")?;
        let chosen = r.u32("agreement.chosen")?;
        let digest = r.u64_bits("agreement.digest")?;
        let n = r.count("agreement.num_assignment", MAX_ROBOTS, 4)?;
        let assignment = (0..n)
            .map(|_| r.index("agreement.assignment"))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            round,
            chosen,
            digest,
            assignment,
            have: decode_ids(r, "agreement.num_have", "agreement.have")?,
            decided_at: r.not_nan("agreement.decided_at")?,
        })
    }
}

impl Body for PositionClaim {
    const SCHEMA: &'static Schema = &schema::POSITION_CLAIM;

    fn encode_body(&self, w: &mut Writer) -> Result<(), EncodeError> {
        w.i64(i64::from(self.round));
        w.index("position_claim.slot", self.slot)?;
        w.finite("position_claim.position", self.position)
    }

    fn decode_body<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        Ok(Self {
            round: r.u32("position_claim.round")?,
            slot: r.index("position_claim.slot")?,
            position: r.finite("position_claim.position")?,
        })
    }
}

impl Body for WheelCommandMsg {
    const SCHEMA: &'static Schema = &schema::WHEEL_COMMAND;

    fn encode_body(&self, w: &mut Writer) -> Result<(), EncodeError> {
        w.i64(i64::from(self.robot));
        w.finite("wheel_command.stamp", self.stamp)?;
        w.finite_array("wheel_command.rad_s", &self.rad_s)
    }

    fn decode_body<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        Ok(Self {
            robot: r.u32("wheel_command.robot")?,
            stamp: r.finite("wheel_command.stamp")?,
            rad_s: r.finite_array("wheel_command.rad_s")?,
        })
    }
}

impl Body for RobotSensorsMsg {
    const SCHEMA: &'static Schema = &schema::ROBOT_SENSORS;

    fn encode_body(&self, w: &mut Writer) -> Result<(), EncodeError> {
        w.i64(i64::from(self.robot));
        w.finite("robot_sensors.wheel_stamp", self.wheel_stamp)?;
        w.finite_array("robot_sensors.wheel_rad_s", &self.wheel_rad_s)?;
        w.finite("robot_sensors.force_stamp", self.force_stamp)?;
        if self.force_status == ForceStatus::Fault {
            w.f64_raw(self.force_n);
        } else {
            w.finite("robot_sensors.force_n", self.force_n)?;
        }
        w.u8(self.force_status.code());
        Ok(())
    }

    fn decode_body<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        let robot = r.u32("robot_sensors.robot")?;
        let wheel_stamp = r.finite("robot_sensors.wheel_stamp")?;
        let wheel_rad_s = r.finite_array("robot_sensors.wheel_rad_s")?;
        let force_stamp = r.finite("robot_sensors.force_stamp")?;
        let force_n = r.f64_raw("robot_sensors.force_n")?;
        let code = r.u8("robot_sensors.force_status")?;
        let force_status = ForceStatus::from_code(code).ok_or(DecodeError::OutOfRange {
            field: "robot_sensors.force_status",
            value: i64::from(code),
            min: 0,
            max: 2,
        })?;
        if force_status != ForceStatus::Fault && !force_n.is_finite() {
            return Err(DecodeError::NotFinite {
                field: "robot_sensors.force_n",
                value: force_n,
                rule: "finite",
            });
        }
        Ok(Self {
            robot,
            wheel_stamp,
            wheel_rad_s,
            force_stamp,
            force_n,
            force_status,
        })
    }
}

impl Body for StandstillMsg {
    const SCHEMA: &'static Schema = &schema::STANDSTILL;

    fn encode_body(&self, w: &mut Writer) -> Result<(), EncodeError> {
        w.i64(i64::from(self.source));
        let reason = vocab::WireReason::from_reason(&self.reason)?;
        w.u8(reason.kind);
        w.u8(reason.detail);
        for c in reason.counts {
            w.i64(c);
        }
        for v in reason.values {
            w.f64_raw(v);
        }
        Ok(())
    }

    fn decode_body<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        Ok(Self {
            source: r.u32("standstill.source")?,
            reason: vocab::WireReason {
                kind: r.u8(vocab::KIND)?,
                detail: r.u8(vocab::DETAIL)?,
                counts: [r.i64(vocab::COUNTS)?, r.i64(vocab::COUNTS)?],
                values: [
                    r.f64_raw(vocab::VALUES)?,
                    r.f64_raw(vocab::VALUES)?,
                    r.f64_raw(vocab::VALUES)?,
                ],
            }
            .to_reason()?,
        })
    }
}

impl Body for AssignmentMsg {
    const SCHEMA: &'static Schema = &schema::ASSIGNMENT;

    fn encode_body(&self, w: &mut Writer) -> Result<(), EncodeError> {
        if self.f_max.len() != self.positions.len() {
            return Err(EncodeError::Mismatch {
                field: "assignment.f_max",
                len: self.f_max.len(),
                expected: self.positions.len(),
            });
        }
        w.i64(i64::from(self.robot));
        w.u64_bits(self.formation);
        w.index("assignment.slot", self.slot)?;
        w.count("assignment.num_positions", self.positions.len(), MAX_ROBOTS)?;
        w.finite_array("assignment.positions", &self.positions)?;
        w.finite_array("assignment.f_max", &self.f_max)?;
        w.count(
            "assignment.num_waypoints",
            self.waypoints.len(),
            MAX_WAYPOINTS,
        )?;
        for p in &self.waypoints {
            w.finite_array("assignment.waypoints", p)?;
        }
        if !self.times.is_empty() && self.times.len() != self.waypoints.len() {
            return Err(EncodeError::Mismatch {
                field: "assignment.times",
                len: self.times.len(),
                expected: self.waypoints.len(),
            });
        }
        if let Some(index) = first_not_increasing(&self.times) {
            return Err(EncodeError::NotIncreasing {
                field: "assignment.times",
                index,
            });
        }
        w.finite("assignment.time_zero", self.time_zero)?;
        w.count("assignment.num_times", self.times.len(), MAX_WAYPOINTS)?;
        w.finite_array("assignment.times", &self.times)
    }

    fn decode_body<S: Source + ?Sized>(r: &mut Reader<'_, S>) -> Result<Self, DecodeError> {
        let robot = r.u32("assignment.robot")?;
        let formation = r.u64_bits("assignment.formation")?;
        let slot = r.index("assignment.slot")?;
        let n = r.count("assignment.num_positions", MAX_ROBOTS, 16)?;
        let positions = (0..n)
            .map(|_| r.finite("assignment.positions"))
            .collect::<Result<_, _>>()?;
        let f_max = (0..n)
            .map(|_| r.finite("assignment.f_max"))
            .collect::<Result<_, _>>()?;
        let m = r.count("assignment.num_waypoints", MAX_WAYPOINTS, 16)?;
        let waypoints = (0..m)
            .map(|_| r.finite_array("assignment.waypoints"))
            .collect::<Result<_, _>>()?;
        let time_zero = r.finite("assignment.time_zero")?;
        let k = r.count("assignment.num_times", MAX_WAYPOINTS, 8)?;
        if k != 0 && k != m {
            return Err(DecodeError::LengthMismatch {
                field: "assignment.num_times",
                len: k,
                expected: m,
            });
        }
        let times: Vec<f64> = (0..k)
            .map(|_| r.finite("assignment.times"))
            .collect::<Result<_, _>>()?;
        if let Some(index) = first_not_increasing(&times) {
            return Err(DecodeError::NotIncreasing {
                field: "assignment.times",
                index,
            });
        }
        Ok(Self {
            robot,
            formation,
            slot,
            positions,
            f_max,
            waypoints,
            time_zero,
            times,
        })
    }
}
