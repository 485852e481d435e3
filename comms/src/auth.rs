//! Message authentication (docs/comms.md, "Authentication"): an [`Authenticator`] is per-pair
//! MACs ([`crate::pairmac`], what `launch` uses by default), per-participant signatures
//! ([`crate::signed`]), or the older run key described here, one secret shared by every process.
//!
//! LCM has none: anyone who can send to the multicast group can speak for any sender. With a
//! [`RunKey`] every packet carries a tag, the first [`TAG_LEN`] bytes of
//! HMAC-SHA256(key, channel length ‖ channel ‖ payload), appended to the payload. The payload
//! holds the header (sender, session, sequence number), so the tag covers the channel, the
//! header and the body: a packet cannot be altered, forged under another sender or moved to
//! another channel (or prefix) by a device that does not hold the key. Replays of genuine
//! packets are refused by the sequence filter ([`crate::sequence`]), which keeps a window per
//! sender and session.
//!
//! A receiver with a key drops every packet whose tag does not verify and counts it per claimed
//! sender ([`AuthFailures`]), so a key mismatch is reported as such.

use crate::bus::RobotId;
use hmac::{Hmac, Mac};
use sha2::Sha256;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Bytes of the tag appended to every authenticated packet.
pub const TAG_LEN: usize = 16;
/// Shortest key accepted, bytes (128 bits).
pub const MIN_KEY_LEN: usize = 16;
/// Environment variable naming the key file when no `--key-file` is given.
pub const KEY_FILE_ENV: &str = "COTRANSPORT_KEY_FILE";
/// Largest key file read, bytes (a key file is a few dozen bytes; this refuses a wrong path).
const MAX_KEY_FILE: u64 = 4096;

type HmacSha256 = Hmac<Sha256>;

/// Why a run key could not be loaded.
#[derive(Debug, Error)]
pub enum KeyError {
    /// The key file could not be read.
    #[error("cannot read the key file {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The key is too short to be a secret.
    #[error(
        "the key in {} has {len} bytes, at least {MIN_KEY_LEN} are needed (e.g. `head -c 32 /dev/urandom | base64 > run.key`)",
        path.display()
    )]
    TooShort {
        /// The file.
        path: PathBuf,
        /// Bytes after trimming whitespace.
        len: usize,
    },
    /// The key file is far larger than any key.
    #[error("{} is {len} bytes long: not a key file (at most {MAX_KEY_FILE} bytes)", path.display())]
    TooLong {
        /// The file.
        path: PathBuf,
        /// Its size, bytes.
        len: u64,
    },
}

/// The secret shared by every process of a run. Its `Debug` output never shows the key.
#[derive(Clone)]
pub struct RunKey {
    /// The keyed HMAC state (inner and outer pads already hashed), cloned per message.
    mac: HmacSha256,
}

impl std::fmt::Debug for RunKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("RunKey(…)")
    }
}

impl RunKey {
    /// A key from its bytes; `None` when shorter than [`MIN_KEY_LEN`].
    pub fn new(bytes: &[u8]) -> Option<Self> {
        if bytes.len() < MIN_KEY_LEN {
            return None;
        }
        // HMAC takes keys of any length, so this cannot fail.
        let mac = HmacSha256::new_from_slice(bytes).ok()?;
        Some(Self { mac })
    }

    /// Reads a key file: its bytes with leading and trailing ASCII whitespace removed (so a
    /// key written by `base64` or an editor, newline included, works as is).
    pub fn from_file(path: &Path) -> Result<Self, KeyError> {
        let io = |source| KeyError::Io {
            path: path.to_path_buf(),
            source,
        };
        let len = std::fs::metadata(path).map_err(io)?.len();
        if len > MAX_KEY_FILE {
            return Err(KeyError::TooLong {
                path: path.to_path_buf(),
                len,
            });
        }
        let bytes = std::fs::read(path).map_err(io)?;
        let key = bytes.trim_ascii();
        Self::new(key).ok_or(KeyError::TooShort {
            path: path.to_path_buf(),
            len: key.len(),
        })
    }

    /// The key named by `path`, else by the environment variable [`KEY_FILE_ENV`], else none
    /// (authentication off). The file chosen is returned with the key, for passing it on.
    pub fn from_option_or_env(path: Option<&Path>) -> Result<Option<(Self, PathBuf)>, KeyError> {
        let path = match path {
            Some(p) => p.to_path_buf(),
            None => match std::env::var_os(KEY_FILE_ENV) {
                Some(p) if !p.is_empty() => PathBuf::from(p),
                _ => return Ok(None),
            },
        };
        Ok(Some((Self::from_file(&path)?, path)))
    }

    fn mac_of(&self, channel: &str, payload: &[u8]) -> HmacSha256 {
        let mut mac = self.mac.clone();
        // The length first, so that channel and payload cannot trade bytes.
        mac.update(&(channel.len() as u64).to_be_bytes());
        mac.update(channel.as_bytes());
        mac.update(payload);
        mac
    }

    /// The tag of `payload` sent on `channel` (the name on the wire, prefix included).
    pub fn tag(&self, channel: &str, payload: &[u8]) -> [u8; TAG_LEN] {
        let full = self.mac_of(channel, payload).finalize().into_bytes();
        let mut tag = [0; TAG_LEN];
        tag.copy_from_slice(&full[..TAG_LEN]);
        tag
    }

    /// Appends the tag of `payload` on `channel` to it.
    pub fn sign(&self, channel: &str, payload: &mut Vec<u8>) {
        let tag = self.tag(channel, payload);
        payload.extend_from_slice(&tag);
    }

    /// The payload of an authenticated `packet` received on `channel` (tag removed), or `None`
    /// when the tag is missing or wrong. The comparison takes the same time wherever the tag
    /// differs.
    pub fn verify<'a>(&self, channel: &str, packet: &'a [u8]) -> Option<&'a [u8]> {
        let split = packet.len().checked_sub(TAG_LEN)?;
        let (payload, tag) = packet.split_at(split);
        self.mac_of(channel, payload)
            .verify_truncated_left(tag)
            .ok()
            .map(|()| payload)
    }
}

/// How an endpoint (or a reader of a recording) authenticates packets.
#[derive(Debug, Clone)]
pub enum Authenticator {
    /// One HMAC key shared by every process: whoever holds it can speak as any participant.
    Shared(RunKey),
    /// Per-participant Ed25519 signatures checked against the run's roster, bound to the run's
    /// id: a key holder can speak only as its own participant, and only in this run.
    Signed {
        /// This participant's key; `None` for a receiver that only verifies (a report).
        signer: Option<crate::signed::Signer>,
        /// The run's roster and id.
        verifier: crate::signed::Verifier,
    },
    /// Per-pair MACs ([`crate::pairmac`]): one tag per participant of the roster in every
    /// packet, keyed per (sender, receiver) pair from the roster's keys and the run id, so a
    /// key holder can speak only as its own participant to anyone but itself. The run header
    /// keeps an Ed25519 signature ([`Authenticator::seal_header`]): sent once a second, and
    /// checkable without private keys.
    PairMac {
        /// This participant's Ed25519 key (its bus ids, the run header); `None` for a receiver
        /// that only verifies (a report holding the launcher's pair keys).
        signer: Option<crate::signed::Signer>,
        /// This participant's pair keys.
        pairs: std::sync::Arc<crate::pairmac::PairKeys>,
        /// The run's roster and id, for the run header's signature.
        verifier: crate::signed::Verifier,
    },
}

/// True when `n` trailing bytes after a decoded message look like an authentication trailer
/// (a run-key tag, a signature, or a whole number of pair-MAC tags): what a receiver without
/// keys sees of an authenticated run.
pub fn looks_like_trailer(n: usize) -> bool {
    use crate::pairmac::MAC_LEN;
    n == TAG_LEN || n == crate::signed::SIG_LEN || (n >= 2 * MAC_LEN && n.is_multiple_of(MAC_LEN))
}

impl Authenticator {
    /// Bytes appended to every packet (tag or signature).
    pub fn trailer_len(&self) -> usize {
        match self {
            Authenticator::Shared(_) => TAG_LEN,
            Authenticator::Signed { .. } => crate::signed::SIG_LEN,
            Authenticator::PairMac { pairs, .. } => pairs.trailer_len(),
        }
    }

    /// True when a verified packet's sender is known to be the participant its header names
    /// (signatures); false when any key holder could have sent it (a shared key).
    pub fn proves_sender(&self) -> bool {
        matches!(
            self,
            Authenticator::Signed { .. } | Authenticator::PairMac { .. }
        )
    }

    /// The run's roster and id, when authentication is per participant.
    pub fn verifier(&self) -> Option<&crate::signed::Verifier> {
        match self {
            Authenticator::Signed { verifier, .. } | Authenticator::PairMac { verifier, .. } => {
                Some(verifier)
            }
            Authenticator::Shared(_) => None,
        }
    }

    /// The participant's signer, if this authenticator signs per participant.
    pub fn signer(&self) -> Option<&crate::signed::Signer> {
        match self {
            Authenticator::Signed { signer, .. } | Authenticator::PairMac { signer, .. } => {
                signer.as_ref()
            }
            Authenticator::Shared(_) => None,
        }
    }

    /// Appends the tag or signature of `payload` on `channel` (the name on the wire);
    /// `scratch` is reused between calls. A verify-only authenticator appends nothing (its
    /// packets are refused by every receiver).
    pub fn seal(&self, channel: &str, payload: &mut Vec<u8>, scratch: &mut Vec<u8>) {
        match self {
            Authenticator::Shared(k) => k.sign(channel, payload),
            Authenticator::Signed {
                signer: Some(s), ..
            } => s.sign(channel, payload, scratch),
            Authenticator::Signed { signer: None, .. } => {}
            Authenticator::PairMac {
                signer: Some(_),
                pairs,
                ..
            } => pairs.seal(channel, payload),
            Authenticator::PairMac { signer: None, .. } => {}
        }
    }

    /// [`Authenticator::seal`] for the run header: with pair MACs it is signed with the
    /// participant's Ed25519 key instead, as with per-packet signatures, so that a reader of a
    /// recording can check it without private keys ([`Authenticator::open_as`]).
    pub fn seal_header(&self, channel: &str, payload: &mut Vec<u8>, scratch: &mut Vec<u8>) {
        match self {
            Authenticator::PairMac {
                signer: Some(s), ..
            } => s.sign(channel, payload, scratch),
            _ => self.seal(channel, payload, scratch),
        }
    }

    /// The payload of `packet` on `channel`, trailer removed, when it authenticates.
    pub fn open<'a>(&self, channel: &str, packet: &'a [u8]) -> Option<&'a [u8]> {
        match self {
            Authenticator::Shared(k) => k.verify(channel, packet),
            Authenticator::Signed { verifier, .. } => verifier.verify(channel, packet).ok(),
            Authenticator::PairMac { pairs, .. } => pairs.open(channel, packet).ok(),
        }
    }

    /// What [`Authenticator::seal_header`] sealed: the run header (JSON, without a packet
    /// header) sent by bus id `sender`, the launcher.
    pub fn open_as<'a>(
        &self,
        channel: &str,
        packet: &'a [u8],
        sender: RobotId,
    ) -> Option<&'a [u8]> {
        match self {
            Authenticator::Shared(k) => k.verify(channel, packet),
            Authenticator::Signed { verifier, .. } | Authenticator::PairMac { verifier, .. } => {
                verifier.verify_as(channel, packet, sender).ok()
            }
        }
    }
}

/// Packets that failed authentication, counted per sender named in their (unverified) header.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct AuthFailures {
    /// Failures per claimed sender id.
    pub by_sender: BTreeMap<RobotId, u64>,
    /// Failures whose header does not even decode (no sender to name).
    pub unknown_sender: u64,
}

impl AuthFailures {
    /// Counts one failed `packet` (the whole packet as received).
    pub fn record(&mut self, packet: &[u8]) {
        match crate::wire::claimed_sender(packet) {
            Some(s) => *self.by_sender.entry(s).or_default() += 1,
            None => self.unknown_sender += 1,
        }
    }

    /// Adds another count.
    pub fn merge(&mut self, other: &AuthFailures) {
        for (s, n) in &other.by_sender {
            *self.by_sender.entry(*s).or_default() += n;
        }
        self.unknown_sender += other.unknown_sender;
    }

    /// All failures.
    pub fn total(&self) -> u64 {
        self.by_sender.values().sum::<u64>() + self.unknown_sender
    }

    /// True when nothing failed.
    pub fn is_empty(&self) -> bool {
        self.total() == 0
    }

    /// One line per sender: "N packets from sender S failed authentication".
    pub fn lines(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .by_sender
            .iter()
            .map(|(s, n)| format!("{n} packets from sender {s} failed authentication"))
            .collect();
        if self.unknown_sender > 0 {
            out.push(format!(
                "{} packets with an unreadable header failed authentication",
                self.unknown_sender
            ));
        }
        out
    }

    /// [`AuthFailures::lines`] with each sender's participant name where `name` knows it.
    pub fn lines_named(&self, name: impl Fn(RobotId) -> Option<String>) -> Vec<String> {
        let mut out: Vec<String> = self
            .by_sender
            .iter()
            .map(|(s, n)| match name(*s) {
                Some(p) => format!("{n} packets from sender {s} ({p}) failed authentication"),
                None => format!(
                    "{n} packets from sender {s} (no participant of the run) failed authentication"
                ),
            })
            .collect();
        if self.unknown_sender > 0 {
            out.push(format!(
                "{} packets with an unreadable header failed authentication",
                self.unknown_sender
            ));
        }
        out
    }

    /// The lines joined with "; " (empty when nothing failed).
    pub fn summary(&self) -> String {
        self.lines().join("; ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn key(b: u8) -> RunKey {
        RunKey::new(&[b; 32]).unwrap()
    }

    /// RFC 4231 test case 2 (key "Jefe"): checks that the tag is HMAC-SHA256's prefix.
    #[test]
    fn tag_is_the_truncated_rfc_4231_hmac() {
        let mac = HmacSha256::new_from_slice(b"Jefe")
            .unwrap()
            .chain_update(b"what do ya want for nothing?")
            .finalize()
            .into_bytes();
        let want = "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843";
        let got: String = mac.iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(got, want);
        // Our tag: the same HMAC over length ‖ channel ‖ payload, cut to 16 bytes.
        let k = RunKey::new(b"0123456789abcdef").unwrap();
        let mut input = 3u64.to_be_bytes().to_vec();
        input.extend_from_slice(b"CH/payload");
        let full = HmacSha256::new_from_slice(b"0123456789abcdef")
            .unwrap()
            .chain_update(&input)
            .finalize()
            .into_bytes();
        assert_eq!(k.tag("CH/", b"payload")[..], full[..TAG_LEN]);
    }

    #[test]
    fn short_keys_are_refused_and_files_are_trimmed() {
        assert!(RunKey::new(&[1; MIN_KEY_LEN - 1]).is_none());
        let dir = std::env::temp_dir().join(format!("ct-key-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("k");
        std::fs::write(&f, b"  short\n").unwrap();
        let e = RunKey::from_file(&f).unwrap_err();
        assert!(matches!(e, KeyError::TooShort { len: 5, .. }), "{e}");
        std::fs::write(&f, b"0123456789abcdef0123\n").unwrap();
        let a = RunKey::from_file(&f).unwrap();
        let b = RunKey::new(b"0123456789abcdef0123").unwrap();
        assert_eq!(a.tag("X", b"y"), b.tag("X", b"y"));
        assert!(format!("{a:?}").contains('…') && !format!("{a:?}").contains("0123"));
        let missing = RunKey::from_file(&dir.join("none")).unwrap_err();
        assert!(matches!(missing, KeyError::Io { .. }));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failures_are_named_per_sender() {
        let mut f = AuthFailures::default();
        let h = crate::wire::Header {
            sender: 2000,
            session: 1,
            seq: 0,
            sent_at: 0.0,
        };
        let m = crate::Message::Standstill(crate::StandstillMsg {
            source: 1,
            reason: vocabulary::StandstillReason::External(vocabulary::ExternalSource::Operator),
        });
        let bytes = crate::wire::encode_message(&h, &m).unwrap();
        f.record(&bytes);
        f.record(&bytes);
        f.record(b"junk");
        assert_eq!(f.total(), 3);
        assert_eq!(
            f.summary(),
            "2 packets from sender 2000 failed authentication; \
             1 packets with an unreadable header failed authentication"
        );
    }

    proptest! {
        /// A signed packet verifies on its channel with its key and on nothing else: another
        /// key, another channel, any flipped bit or a cut refuses it.
        #[test]
        fn only_the_exact_packet_verifies(
            payload in proptest::collection::vec(any::<u8>(), 0..300),
            flip in any::<prop::sample::Index>(),
            bit in 0u8..8,
        ) {
            let k = key(7);
            let mut p = payload.clone();
            k.sign("A/STATUS", &mut p);
            prop_assert_eq!(k.verify("A/STATUS", &p), Some(&payload[..]));
            prop_assert_eq!(key(8).verify("A/STATUS", &p), None);
            prop_assert_eq!(k.verify("B/STATUS", &p), None);
            let mut bad = p.clone();
            let i = flip.index(bad.len());
            bad[i] ^= 1 << bit;
            prop_assert_eq!(k.verify("A/STATUS", &bad), None);
            prop_assert_eq!(k.verify("A/STATUS", &p[..p.len() - 1]), None);
        }
    }
}
