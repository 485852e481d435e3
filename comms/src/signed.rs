//! Per-participant signatures (docs/comms.md, "Authentication"): every participant of a run
//! (the world or a motion-capture bridge, each robot, each organizer, the launcher) signs what
//! it sends with its own Ed25519 key, and a receiver checks each packet against the run's
//! [`Roster`], which maps the participants' bus ids to their public keys. A receiver can verify
//! but not forge: holding one participant's key lets a device speak as that participant only.
//!
//! What is signed: `DOMAIN ‖ run id (16 bytes) ‖ channel length (u64, BE) ‖ channel ‖ payload`,
//! the payload holding the header (sender, session, sequence number, send time) and the body;
//! the 64-byte signature is appended to the payload. The [`RunId`] is not on the wire as such:
//! a receiver verifies with its own run's id, so a packet signed for another run (a recording
//! replayed with the same keys) fails verification whatever key signed it.

use crate::bus::RobotId;
use crate::roster::Roster;
use ed25519_dalek::{Signature, Signer as _, SigningKey, VerifyingKey};
use std::sync::Arc;

/// Bytes of the signature appended to every signed packet.
pub const SIG_LEN: usize = ed25519_dalek::SIGNATURE_LENGTH;
/// Domain separation: these signatures cannot be taken for another protocol's.
const DOMAIN: &[u8] = b"cotransport-packet-v1\0";

/// A run's identity: 128 random bits, fresh for every run, bound into every signature.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RunId(pub [u8; 16]);

impl std::fmt::Debug for RunId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RunId({self})")
    }
}

impl std::fmt::Display for RunId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&hex::encode(self.0))
    }
}

/// Why a run id did not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("run id {0:?}: expected 32 hexadecimal digits (128 bits, as `launch` prints it)")]
pub struct BadRunId(pub String);

impl std::str::FromStr for RunId {
    type Err = BadRunId;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut out = [0u8; 16];
        hex::decode_to_slice(s, &mut out).map_err(|_| BadRunId(s.to_owned()))?;
        Ok(Self(out))
    }
}

impl serde::Serialize for RunId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> serde::Deserialize<'de> for RunId {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

impl RunId {
    /// A fresh id from the operating system's random source.
    pub fn random() -> Result<Self, getrandom::Error> {
        let mut b = [0u8; 16];
        getrandom::fill(&mut b)?;
        Ok(Self(b))
    }

    /// The 32 bits of the id that every session of the run carries in its upper half
    /// ([`crate::sequence::session_for`]): what separates runs without authentication.
    pub fn session_tag(&self) -> u32 {
        u32::from_be_bytes([self.0[0], self.0[1], self.0[2], self.0[3]])
    }
}

/// The bytes a signature covers.
fn signed_bytes(run: &RunId, channel: &str, payload: &[u8], out: &mut Vec<u8>) {
    out.clear();
    out.reserve(DOMAIN.len() + 16 + 8 + channel.len() + payload.len());
    out.extend_from_slice(DOMAIN);
    out.extend_from_slice(&run.0);
    // The length first, so that channel and payload cannot trade bytes.
    out.extend_from_slice(&(channel.len() as u64).to_be_bytes());
    out.extend_from_slice(channel.as_bytes());
    out.extend_from_slice(payload);
}

/// One participant's signing side. Its `Debug` output never shows the key.
#[derive(Clone)]
pub struct Signer {
    name: String,
    ids: Vec<RobotId>,
    key: SigningKey,
    run: RunId,
}

impl std::fmt::Debug for Signer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Signer({}, run {}, …)", self.name, self.run)
    }
}

impl Signer {
    /// Participant `name`, speaking under bus ids `ids`, signing with `key` for run `run`.
    pub fn new(name: &str, ids: Vec<RobotId>, key: SigningKey, run: RunId) -> Self {
        Self {
            name: name.to_owned(),
            ids,
            key,
            run,
        }
    }

    /// The participant's name in the roster.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// True when this participant may send under bus id `id`.
    pub fn speaks_as(&self, id: RobotId) -> bool {
        self.ids.contains(&id)
    }

    /// The public half of the key.
    pub fn verifying_key(&self) -> VerifyingKey {
        self.key.verifying_key()
    }

    /// Appends the signature of `payload` sent on `channel` (the name on the wire, prefix
    /// included); `scratch` is reused between calls.
    pub fn sign(&self, channel: &str, payload: &mut Vec<u8>, scratch: &mut Vec<u8>) {
        signed_bytes(&self.run, channel, payload, scratch);
        let sig = self.key.sign(scratch);
        payload.extend_from_slice(&sig.to_bytes());
    }
}

/// Why a signed packet was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Shorter than a signature, or no sender could be read from its header.
    Unsigned,
    /// Its header names a sender that no participant of the roster speaks for.
    UnknownSender(RobotId),
    /// The signature does not verify with the claimed sender's key for this run (forged,
    /// altered, another participant's key, or another run).
    BadSignature(RobotId),
}

/// The receiving side: the run's roster and id.
#[derive(Debug, Clone)]
pub struct Verifier {
    roster: Arc<Roster>,
    run: RunId,
}

impl Verifier {
    /// Checks packets of run `run` against `roster`.
    pub fn new(roster: Arc<Roster>, run: RunId) -> Self {
        Self { roster, run }
    }

    /// The roster.
    pub fn roster(&self) -> &Roster {
        &self.roster
    }

    /// The run id packets must be signed for.
    pub fn run(&self) -> RunId {
        self.run
    }

    /// The payload of `packet` received on `channel` (signature removed) when the sender its
    /// header names is in the roster and the signature verifies with that participant's key.
    pub fn verify<'a>(&self, channel: &str, packet: &'a [u8]) -> Result<&'a [u8], Refusal> {
        let split = packet.len().checked_sub(SIG_LEN).ok_or(Refusal::Unsigned)?;
        let sender = crate::wire::claimed_sender(&packet[..split]).ok_or(Refusal::Unsigned)?;
        self.verify_as(channel, packet, sender)
    }

    /// [`Verifier::verify`] for a packet whose sender is known from its channel rather than a
    /// header (the run header, JSON).
    pub fn verify_as<'a>(
        &self,
        channel: &str,
        packet: &'a [u8],
        sender: RobotId,
    ) -> Result<&'a [u8], Refusal> {
        let split = packet.len().checked_sub(SIG_LEN).ok_or(Refusal::Unsigned)?;
        let (payload, sig) = packet.split_at(split);
        let key = self
            .roster
            .key_of(sender)
            .ok_or(Refusal::UnknownSender(sender))?;
        let sig = Signature::from_slice(sig).map_err(|_| Refusal::BadSignature(sender))?;
        let mut bytes = Vec::new();
        signed_bytes(&self.run, channel, payload, &mut bytes);
        key.verify_strict(&bytes, &sig)
            .map(|()| payload)
            .map_err(|_| Refusal::BadSignature(sender))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::roster::Roster;
    use proptest::prelude::*;

    fn key(b: u8) -> SigningKey {
        SigningKey::from_bytes(&[b; 32])
    }

    fn status(sender: RobotId) -> Vec<u8> {
        let h = crate::wire::Header {
            sender,
            session: 1,
            seq: 0,
            sent_at: 0.0,
        };
        let m = crate::Message::Standstill(crate::StandstillMsg {
            source: sender,
            reason: vocabulary::StandstillReason::External(vocabulary::ExternalSource::Operator),
        });
        crate::wire::encode_message(&h, &m).unwrap()
    }

    fn roster() -> Arc<Roster> {
        Arc::new(
            Roster::from_keys(vec![
                ("robot-0".into(), vec![100, 1000], key(1).verifying_key()),
                ("robot-1".into(), vec![101, 1001], key(2).verifying_key()),
            ])
            .unwrap(),
        )
    }

    /// RFC 8032 test 1 (the empty message): checks that the signatures are Ed25519's.
    #[test]
    fn signatures_are_rfc_8032_ed25519() {
        let seed: [u8; 32] =
            hex::decode("9d61b19deffd5a60ba844af492ec2cc44449c5697b326919703bac031cae7f60")
                .unwrap()
                .try_into()
                .unwrap();
        let k = SigningKey::from_bytes(&seed);
        assert_eq!(
            hex::encode(k.verifying_key().as_bytes()),
            "d75a980182b10ab7d54bfed3c964073a0ee172f3daa62325af021a68f707511a"
        );
        assert_eq!(
            hex::encode(k.sign(b"").to_bytes()),
            "e5564300c360ac729086e2cc806e828a84877f1eb8e5d974d873e06522490155\
             5fb8821590a33bacc61e39701cf9b46bd25bf5f0595bbe24655141438e7a100b"
        );
    }

    #[test]
    fn a_participant_speaks_only_as_itself_and_only_in_its_run() {
        let run = RunId([7; 16]);
        let r0 = Signer::new("robot-0", vec![100, 1000], key(1), run);
        let v = Verifier::new(roster(), run);
        let mut p = status(100);
        let plain = p.clone();
        let mut scratch = Vec::new();
        r0.sign("A/STANDSTILL", &mut p, &mut scratch);
        assert_eq!(v.verify("A/STANDSTILL", &p), Ok(&plain[..]));
        // Robot 0's key, robot 1's id: refused, named by the claimed id.
        let mut as_other = status(101);
        r0.sign("A/STANDSTILL", &mut as_other, &mut scratch);
        assert_eq!(
            v.verify("A/STANDSTILL", &as_other),
            Err(Refusal::BadSignature(101))
        );
        // An id nobody speaks for.
        let mut stranger = status(4242);
        r0.sign("A/STANDSTILL", &mut stranger, &mut scratch);
        assert_eq!(
            v.verify("A/STANDSTILL", &stranger),
            Err(Refusal::UnknownSender(4242))
        );
        // Another run, same keys: refused.
        let other = Verifier::new(roster(), RunId([8; 16]));
        assert_eq!(
            other.verify("A/STANDSTILL", &p),
            Err(Refusal::BadSignature(100))
        );
        assert_eq!(v.verify("A/STANDSTILL", b"short"), Err(Refusal::Unsigned));
    }

    #[test]
    fn run_ids_print_and_parse_as_hex() {
        let r = RunId::random().unwrap();
        assert_ne!(r, RunId::random().unwrap());
        let s = r.to_string();
        assert_eq!(s.len(), 32);
        assert_eq!(s.parse::<RunId>().unwrap(), r);
        assert!("12".parse::<RunId>().is_err());
        assert!("zz".repeat(16).parse::<RunId>().is_err());
        let j = serde_json::to_string(&r).unwrap();
        assert_eq!(serde_json::from_str::<RunId>(&j).unwrap(), r);
        assert_eq!(
            RunId([0xab, 0xcd, 0, 1, 9, 9, 9, 9, 9, 9, 9, 9, 9, 9, 9, 9]).session_tag(),
            0xabcd_0001
        );
    }

    proptest! {
        /// A signed packet verifies on its channel in its run and on nothing else: another
        /// channel, any flipped bit or a cut refuses it.
        #[test]
        fn only_the_exact_packet_verifies(
            extra in proptest::collection::vec(any::<u8>(), 0..100),
            flip in any::<prop::sample::Index>(),
            bit in 0u8..8,
        ) {
            let run = RunId([3; 16]);
            let s = Signer::new("robot-1", vec![101, 1001], key(2), run);
            let v = Verifier::new(roster(), run);
            // A packet whose body is longer than the decoder wants still names its sender.
            let mut payload = status(1001);
            payload.extend_from_slice(&extra);
            let mut p = payload.clone();
            s.sign("X/S", &mut p, &mut Vec::new());
            prop_assert_eq!(v.verify("X/S", &p), Ok(&payload[..]));
            prop_assert!(v.verify("Y/S", &p).is_err());
            let mut bad = p.clone();
            let i = flip.index(bad.len());
            bad[i] ^= 1 << bit;
            prop_assert!(v.verify("X/S", &bad).is_err());
            prop_assert!(v.verify("X/S", &p[..p.len() - 1]).is_err());
        }
    }
}
