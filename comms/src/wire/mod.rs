//! The LCM wire format of every [`Message`], in pure Rust: no C library is needed to encode,
//! decode or fingerprint, so the default build and the decoders' property tests run without
//! liblcm. The `.lcm` definitions live in `comms/lcm/`; [`schema`] mirrors them and computes
//! lcm-gen's fingerprints, [`types`] encodes their members, [`vocab`] maps the shared vocabulary
//! (modes, standstill kinds and reasons) to and from their wire integers.
//!
//! A payload is what LCM puts in a packet: the 8-byte fingerprint, then the members big-endian.
//! Every message struct starts with `header hdr` (sender, session, sequence number, send time).
//! With the `lcm` feature the types also implement the `lcm` crate's `Message` trait.

pub mod codec;
#[cfg(feature = "lcm")]
mod lcm_impl;
pub mod schema;
pub mod types;
pub mod vocab;

pub use codec::{DecodeError, EncodeError};
pub use types::{Header, LcmType, Stamped};

use crate::message::Message;
use codec::{Reader, SliceSource, Source};
use types::Body;

fn encode_stamped<T: Body + Clone>(header: &Header, body: &T) -> Result<Vec<u8>, EncodeError> {
    // Encoding borrows; the clone-free path writes header and body directly.
    let mut w = codec::Writer::new();
    w.u64_bits(T::SCHEMA.fingerprint());
    header.encode_fields(&mut w)?;
    body.encode_body(&mut w)?;
    Ok(w.into_bytes())
}

/// Encodes `msg` as its LCM type (fingerprint first), stamped with `header`.
pub fn encode_message(header: &Header, msg: &Message) -> Result<Vec<u8>, EncodeError> {
    match msg {
        Message::FormationProposal(m) => encode_stamped(header, m),
        Message::Agreement(m) => encode_stamped(header, m),
        Message::PositionClaim(m) => encode_stamped(header, m),
        Message::RobotStatus(m) => encode_stamped(header, m),
        Message::DesiredWrench(m) => encode_stamped(header, m),
        Message::Standstill(m) => encode_stamped(header, m),
        Message::Tracking(m) => encode_stamped(header, m),
        Message::WheelCommand(m) => encode_stamped(header, m),
        Message::RobotSensors(m) => encode_stamped(header, m),
        Message::Assignment(m) => encode_stamped(header, m),
    }
}

/// The LCM type name (`cotransport.robot_status`, …) a message is sent as.
pub fn lcm_type_name(msg: &Message) -> &'static str {
    use types::Body as B;
    match msg {
        Message::FormationProposal(_) => <crate::FormationProposal as B>::SCHEMA.name,
        Message::Agreement(_) => <crate::Agreement as B>::SCHEMA.name,
        Message::PositionClaim(_) => <crate::PositionClaim as B>::SCHEMA.name,
        Message::RobotStatus(_) => <crate::RobotStatusMsg as B>::SCHEMA.name,
        Message::DesiredWrench(_) => <crate::DesiredWrenchMsg as B>::SCHEMA.name,
        Message::Standstill(_) => <crate::StandstillMsg as B>::SCHEMA.name,
        Message::Tracking(_) => <crate::TrackingMsg as B>::SCHEMA.name,
        Message::WheelCommand(_) => <crate::WheelCommandMsg as B>::SCHEMA.name,
        Message::RobotSensors(_) => <crate::RobotSensorsMsg as B>::SCHEMA.name,
        Message::Assignment(_) => <crate::AssignmentMsg as B>::SCHEMA.name,
    }
}

fn body<T: Body, S: Source + ?Sized>(
    r: &mut Reader<'_, S>,
    wrap: fn(T) -> Message,
) -> Result<(Header, Message), DecodeError> {
    let header = Header::decode_fields(r)?;
    Ok((header, wrap(T::decode_body(r)?)))
}

/// The sender a packet's header names, if its fingerprint is ours and its header decodes (the
/// body is not looked at): for naming who an unauthenticated packet claims to come from.
pub fn claimed_sender(bytes: &[u8]) -> Option<crate::RobotId> {
    let mut src = SliceSource::new(bytes);
    let mut r = Reader::new(&mut src);
    let fp = r.u64_bits("fingerprint").ok()?;
    let ours = [
        &schema::ROBOT_STATUS,
        &schema::TRACKING_POSES,
        &schema::DESIRED_WRENCH,
        &schema::FORMATION_PROPOSAL,
        &schema::AGREEMENT,
        &schema::POSITION_CLAIM,
        &schema::WHEEL_COMMAND,
        &schema::ROBOT_SENSORS,
        &schema::STANDSTILL,
        &schema::ASSIGNMENT,
    ]
    .iter()
    .any(|s| s.fingerprint() == fp);
    if !ours {
        return None;
    }
    Header::decode_fields(&mut r).ok().map(|h| h.sender)
}

/// Decodes any cotransport payload, choosing the type by its fingerprint (one channel may carry
/// several types, as the negotiation channel does). Foreign, malformed or trailing bytes are a
/// typed error.
pub fn decode_message(bytes: &[u8]) -> Result<(Header, Message), DecodeError> {
    use crate::*;
    let mut src = SliceSource::new(bytes);
    let mut r = Reader::new(&mut src);
    let fp = r.u64_bits("fingerprint")?;
    let fingerprint_of = |s: &schema::Schema| s.fingerprint();
    let out = if fp == fingerprint_of(&schema::ROBOT_STATUS) {
        body::<RobotStatusMsg, _>(&mut r, Message::RobotStatus)
    } else if fp == fingerprint_of(&schema::TRACKING_POSES) {
        body::<TrackingMsg, _>(&mut r, Message::Tracking)
    } else if fp == fingerprint_of(&schema::DESIRED_WRENCH) {
        body::<DesiredWrenchMsg, _>(&mut r, Message::DesiredWrench)
    } else if fp == fingerprint_of(&schema::FORMATION_PROPOSAL) {
        body::<FormationProposal, _>(&mut r, Message::FormationProposal)
    } else if fp == fingerprint_of(&schema::AGREEMENT) {
        body::<Agreement, _>(&mut r, Message::Agreement)
    } else if fp == fingerprint_of(&schema::POSITION_CLAIM) {
        body::<PositionClaim, _>(&mut r, Message::PositionClaim)
    } else if fp == fingerprint_of(&schema::WHEEL_COMMAND) {
        body::<WheelCommandMsg, _>(&mut r, Message::WheelCommand)
    } else if fp == fingerprint_of(&schema::ROBOT_SENSORS) {
        body::<RobotSensorsMsg, _>(&mut r, Message::RobotSensors)
    } else if fp == fingerprint_of(&schema::STANDSTILL) {
        body::<StandstillMsg, _>(&mut r, Message::Standstill)
    } else if fp == fingerprint_of(&schema::ASSIGNMENT) {
        body::<AssignmentMsg, _>(&mut r, Message::Assignment)
    } else {
        Err(DecodeError::UnknownFingerprint(fp))
    }?;
    match src.remaining() {
        Some(0) | None => Ok(out),
        Some(n) => Err(DecodeError::TrailingBytes(n, "message")),
    }
}
