//! Per-pair MACs (docs/comms.md, "Authentication"): the default packet authentication of a
//! launched run. Per-packet Ed25519 verification costs ~0.1 ms, too much at 16 robots on a
//! robot's computer; a MAC costs about a microsecond. A MAC key shared by the whole run would
//! let any holder speak as anyone, so every *pair* of participants has its own key, and every
//! packet carries one short MAC per receiver.
//!
//! **Keys.** The pair key from sender `a` to receiver `b` is
//! `HKDF-SHA256(salt = run id, ikm = X25519(a, b), info = DOMAIN ‖ len ‖ a ‖ len ‖ b)`, where
//! the X25519 keys are the roster's Ed25519 keys converted as libsodium converts them
//! (`crypto_sign_ed25519_sk_to_curve25519`: the first half of SHA-512 of the seed, clamped;
//! `…_pk_to_curve25519`: the Edwards point's Montgomery form). No key material beyond the
//! roster's is needed. The run id in the salt makes every run's keys fresh even with a reused
//! keystore; the names in order make the key one-way (`a → b` differs from `b → a`).
//!
//! **Tags.** A packet's `payload` (header and body) on wire channel `channel` is hashed once,
//! `d = SHA-256(DOMAIN ‖ run id ‖ len(channel) (u64 BE) ‖ channel ‖ payload)`, and the
//! trailer is `tag_0 ‖ … ‖ tag_{n-1}`, `tag_j = HMAC-SHA256(K_{sender → j}, d)[..MAC_LEN]`,
//! one for every participant `j` of the roster in roster order (the sender's own slot too: an
//! endpoint receives its own packets). A receiver finds its tag at its roster index, recomputes
//! it with the pair key of the sender its header names, and compares in constant time.
//!
//! **What it proves.** Only the sender and receiver `j` know `K_{sender → j}`, so receiver `j`
//! knows the packet came from the sender the header names; a key holder can speak only as
//! itself to every other participant. A receiver can forge packets *to itself* (its own slot),
//! which fools nobody else; a sender can tag a packet for some receivers and not others.

use crate::bus::RobotId;
use crate::roster::Roster;
use crate::signed::{Refusal, RunId};
use ed25519_dalek::SigningKey;
use hmac::{Hmac, Mac};
use sha2::{Digest, Sha256};
use std::sync::Arc;

/// Bytes of each receiver's tag. 64 bits: a forger cannot check a guess offline (it needs the
/// pair key), so each guess costs a packet, accepted with probability 2⁻⁶⁴; a flood of 10⁶
/// packets a second for a day (8.6·10¹⁰ guesses) succeeds with probability < 5·10⁻⁹, and the
/// keys change with every run id. 16 bytes would double the trailer (34 participants at 16
/// robots: 544 instead of 272 bytes a packet) for a margin no run needs.
pub const MAC_LEN: usize = 8;
/// Domain separation of the digests and keys from every other use of the same keys.
const DOMAIN: &[u8] = b"cotransport-pairmac-v1\0";

type HmacSha256 = Hmac<Sha256>;

/// Why pair keys could not be derived.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PairError {
    /// The participant is not in the roster.
    #[error("the roster lists no participant {0:?}")]
    NoParticipant(String),
    /// The key is not the roster's key of the participant.
    #[error("the key given for {0} is not the one the roster lists for it")]
    Mismatch(String),
    /// A roster key whose X25519 agreement gives no secret (a point of small order).
    #[error("the public key of {0} is of small order: no shared secret with it")]
    WeakKey(String),
}

/// One participant's pair keys for a run: to every participant (sending) and from every
/// participant (receiving). Its `Debug` output never shows a key.
#[derive(Clone)]
pub struct PairKeys {
    name: String,
    me: usize,
    run: RunId,
    roster: Arc<Roster>,
    /// `K_{me → j}`, keyed HMAC states (pads hashed once), by roster index.
    to: Vec<HmacSha256>,
    /// `K_{j → me}`, by roster index.
    from: Vec<HmacSha256>,
}

impl std::fmt::Debug for PairKeys {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "PairKeys({} of {}, run {}, …)",
            self.name,
            self.to.len(),
            self.run
        )
    }
}

/// The pair key from `sender` to `receiver` given their X25519 agreement `shared`.
fn pair_key(shared: &[u8; 32], run: &RunId, sender: &str, receiver: &str) -> [u8; 32] {
    let hk = hkdf::Hkdf::<Sha256>::new(Some(&run.0), shared);
    // Names are at most 64 bytes (the roster checks), so one length byte each suffices.
    let info = [
        DOMAIN,
        &[sender.len() as u8],
        sender.as_bytes(),
        &[receiver.len() as u8],
        receiver.as_bytes(),
    ]
    .concat();
    let mut out = [0u8; 32];
    // 32 bytes is far below HKDF-SHA256's limit of 255 · 32.
    hk.expand(&info, &mut out)
        .expect("32 bytes is a valid HKDF-SHA256 output length");
    out
}

/// `key` as an X25519 secret, the way libsodium converts an Ed25519 key (the scalar half of
/// SHA-512 of the seed; clamped by the multiplication).
fn x25519_secret(key: &SigningKey) -> [u8; 32] {
    key.to_scalar_bytes()
}

impl PairKeys {
    /// The pair keys of participant `name`, holding `key`, for run `run` of `roster`.
    pub fn new(
        roster: Arc<Roster>,
        name: &str,
        key: &SigningKey,
        run: RunId,
    ) -> Result<Self, PairError> {
        let (me, _, public) = roster
            .participant(name)
            .ok_or_else(|| PairError::NoParticipant(name.to_owned()))?;
        if key.verifying_key() != *public {
            return Err(PairError::Mismatch(name.to_owned()));
        }
        let secret = x25519_secret(key);
        let mut to = Vec::with_capacity(roster.len());
        let mut from = Vec::with_capacity(roster.len());
        for j in 0..roster.len() {
            let (other, pk) = roster.at(j);
            let shared = pk.to_montgomery().mul_clamped(secret).to_bytes();
            if shared == [0; 32] {
                return Err(PairError::WeakKey(other.to_owned()));
            }
            let mac = |k: [u8; 32]| {
                HmacSha256::new_from_slice(&k).expect("HMAC takes keys of any length")
            };
            to.push(mac(pair_key(&shared, &run, name, other)));
            from.push(mac(pair_key(&shared, &run, other, name)));
        }
        Ok(Self {
            name: name.to_owned(),
            me,
            run,
            roster,
            to,
            from,
        })
    }

    /// The participant these keys belong to.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its index in the roster: where its tag sits in every packet's trailer.
    pub fn index(&self) -> usize {
        self.me
    }

    /// The roster.
    pub fn roster(&self) -> &Roster {
        &self.roster
    }

    /// The run id the keys are bound to.
    pub fn run(&self) -> RunId {
        self.run
    }

    /// Bytes of every packet's trailer: one tag per participant of the roster.
    pub fn trailer_len(&self) -> usize {
        self.to.len() * MAC_LEN
    }

    /// Appends one tag per participant of the roster, in roster order, to `payload` sent on
    /// `channel` (the name on the wire, prefix included).
    pub fn seal(&self, channel: &str, payload: &mut Vec<u8>) {
        let d = digest(&self.run, channel, payload);
        payload.reserve(self.trailer_len());
        for k in &self.to {
            let full = k.clone().chain_update(d).finalize().into_bytes();
            payload.extend_from_slice(&full[..MAC_LEN]);
        }
    }

    /// The payload of `packet` received on `channel` (trailer removed) when the sender its
    /// header names is in the roster and this participant's tag verifies with that sender's
    /// pair key. Compared in constant time.
    pub fn open<'a>(&self, channel: &str, packet: &'a [u8]) -> Result<&'a [u8], Refusal> {
        let split = packet
            .len()
            .checked_sub(self.trailer_len())
            .ok_or(Refusal::Unsigned)?;
        let sender = crate::wire::claimed_sender(&packet[..split]).ok_or(Refusal::Unsigned)?;
        self.open_as(channel, packet, sender)
    }

    /// [`PairKeys::open`] for a packet whose sender is known otherwise than from a header.
    pub fn open_as<'a>(
        &self,
        channel: &str,
        packet: &'a [u8],
        sender: RobotId,
    ) -> Result<&'a [u8], Refusal> {
        let split = packet
            .len()
            .checked_sub(self.trailer_len())
            .ok_or(Refusal::Unsigned)?;
        let (payload, tags) = packet.split_at(split);
        let s = self
            .roster
            .index_of(sender)
            .ok_or(Refusal::UnknownSender(sender))?;
        let mine = &tags[self.me * MAC_LEN..(self.me + 1) * MAC_LEN];
        self.from[s]
            .clone()
            .chain_update(digest(&self.run, channel, payload))
            .verify_truncated_left(mine)
            .map(|()| payload)
            .map_err(|_| Refusal::BadSignature(sender))
    }
}

/// What every receiver's tag is computed over.
fn digest(run: &RunId, channel: &str, payload: &[u8]) -> [u8; 32] {
    Sha256::new()
        .chain_update(DOMAIN)
        .chain_update(run.0)
        // The length first, so that channel and payload cannot trade bytes.
        .chain_update((channel.len() as u64).to_be_bytes())
        .chain_update(channel.as_bytes())
        .chain_update(payload)
        .finalize()
        .into()
}

#[cfg(test)]
mod tests {
    use super::*;
    use curve25519_dalek::montgomery::MontgomeryPoint;
    use proptest::prelude::*;

    fn key(b: u8) -> SigningKey {
        SigningKey::from_bytes(&[b; 32])
    }

    const NAMES: [&str; 4] = ["world", "robot-0", "robot-1", "launcher"];

    fn roster() -> Arc<Roster> {
        Arc::new(
            Roster::from_keys(vec![
                ("world".into(), vec![2000], key(1).verifying_key()),
                ("robot-0".into(), vec![100, 1000], key(2).verifying_key()),
                ("robot-1".into(), vec![101, 1001], key(3).verifying_key()),
                ("launcher".into(), vec![3000], key(4).verifying_key()),
            ])
            .unwrap(),
        )
    }

    fn keys_of(i: usize, run: RunId) -> PairKeys {
        PairKeys::new(roster(), NAMES[i], &key(i as u8 + 1), run).unwrap()
    }

    fn status(sender: RobotId, extra: &[u8]) -> Vec<u8> {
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
        let mut b = crate::wire::encode_message(&h, &m).unwrap();
        b.extend_from_slice(extra);
        b
    }

    /// RFC 7748 section 6.1: the X25519 agreement used is the standard one.
    #[test]
    fn x25519_is_rfc_7748s() {
        let h = |s: &str| -> [u8; 32] { hex::decode(s).unwrap().try_into().unwrap() };
        let a = h("77076d0a7318a57d3c16c17251b26645df4c2f87ebc0992ab177fba51db92c2a");
        let b_pub = h("de9edb7d7b7dc1b4d35b61c2ece435373f8343c85b78674dadfc7e146f882b4f");
        let shared = MontgomeryPoint(b_pub).mul_clamped(a);
        assert_eq!(
            hex::encode(shared.to_bytes()),
            "4a5d9d5ba4ce2de1728e3bf480350f25e07e21c947d19e3376f09b3c1e161742"
        );
    }

    /// The Ed25519 → X25519 conversion is libsodium's: the converted secret times the base
    /// point is the Montgomery form of the Ed25519 public key (two independent routes), and
    /// on libsodium's own test seed (test/default/ed25519_convert) both halves match.
    #[test]
    fn the_key_conversion_is_libsodiums() {
        for b in [0u8, 1, 7, 200] {
            let k = key(b);
            assert_eq!(
                MontgomeryPoint::mul_base_clamped(x25519_secret(&k)),
                k.verifying_key().to_montgomery()
            );
        }
        let seed: [u8; 32] =
            hex::decode("421151a459faeade3d247115f94aedae42318124095afabe4d1451a559faedee")
                .unwrap()
                .try_into()
                .unwrap();
        let k = SigningKey::from_bytes(&seed);
        let mut clamped = x25519_secret(&k);
        clamped[0] &= 248;
        clamped[31] &= 127;
        clamped[31] |= 64;
        assert_eq!(
            hex::encode(clamped),
            "8052030376d47112be7f73ed7a019293dd12ad910b654455798b4667d73de166"
        );
        assert_eq!(
            hex::encode(k.verifying_key().to_montgomery().to_bytes()),
            "f1814f0e8ff1043d8a44d25babff3cedcae6c22c3edaa48f857ae70de2baae50"
        );
    }

    /// Both ends derive the same key for a direction, and the two directions differ.
    #[test]
    fn both_ends_agree_on_each_direction() {
        let run = RunId([5; 16]);
        let (w, r1) = (keys_of(0, run), keys_of(2, run));
        let tag = |m: &HmacSha256| m.clone().chain_update(b"x").finalize().into_bytes();
        assert_eq!(tag(&w.to[2]), tag(&r1.from[0]));
        assert_eq!(tag(&r1.to[0]), tag(&w.from[2]));
        assert_ne!(tag(&w.to[2]), tag(&w.from[2]));
        // Another run: other keys.
        let w2 = keys_of(0, RunId([6; 16]));
        assert_ne!(tag(&w.to[2]), tag(&w2.to[2]));
        // The key must be the roster's.
        let e = PairKeys::new(roster(), "world", &key(9), run).unwrap_err();
        assert_eq!(e, PairError::Mismatch("world".into()));
        assert!(PairKeys::new(roster(), "robot-7", &key(9), run).is_err());
        assert!(!format!("{w:?}").contains(&hex::encode([1u8; 4])));
    }

    /// The trailer is one tag per participant, in roster order, each the truncated HMAC of
    /// the digest under that receiver's pair key (recomputed here from the definition).
    #[test]
    fn the_trailer_layout_is_one_tag_per_participant_in_roster_order() {
        let run = RunId([1; 16]);
        let r0 = keys_of(1, run);
        let payload = status(100, &[]);
        let mut p = payload.clone();
        r0.seal("P/STANDSTILL", &mut p);
        assert_eq!(p.len(), payload.len() + 4 * MAC_LEN);
        assert_eq!(&p[..payload.len()], &payload[..]);
        let mut d = Vec::new();
        d.extend_from_slice(DOMAIN);
        d.extend_from_slice(&run.0);
        d.extend_from_slice(&12u64.to_be_bytes());
        d.extend_from_slice(b"P/STANDSTILL");
        d.extend_from_slice(&payload);
        let d = Sha256::digest(&d);
        for (j, name) in NAMES.iter().enumerate() {
            let shared = key(j as u8 + 1)
                .verifying_key()
                .to_montgomery()
                .mul_clamped(x25519_secret(&key(2)))
                .to_bytes();
            let k = pair_key(&shared, &run, "robot-0", name);
            let want = HmacSha256::new_from_slice(&k)
                .unwrap()
                .chain_update(d)
                .finalize()
                .into_bytes();
            let at = payload.len() + j * MAC_LEN;
            assert_eq!(&p[at..at + MAC_LEN], &want[..MAC_LEN], "slot of {name}");
            // And receiver j takes it.
            assert_eq!(keys_of(j, run).open("P/STANDSTILL", &p), Ok(&payload[..]));
        }
    }

    #[test]
    fn a_key_holder_speaks_only_as_itself_and_only_in_its_run() {
        let run = RunId([2; 16]);
        let (r0, r1, launcher) = (keys_of(1, run), keys_of(2, run), keys_of(3, run));
        // Robot 1's keys, robot 0's id: every other receiver refuses it.
        let mut as_r0 = status(100, &[]);
        r1.seal("P/S", &mut as_r0);
        for k in [&keys_of(0, run), &r0, &launcher] {
            assert_eq!(k.open("P/S", &as_r0), Err(Refusal::BadSignature(100)));
        }
        // A receiver can forge to itself only: robot 1 puts the tag it would expect from
        // robot 0 in its own slot; robot 1 accepts it, nobody else does.
        let payload = status(100, &[]);
        let mut forged = payload.clone();
        forged.resize(payload.len() + r1.trailer_len(), 0);
        let own = r1.from[1]
            .clone()
            .chain_update(digest(&run, "P/S", &payload))
            .finalize()
            .into_bytes();
        let at = payload.len() + 2 * MAC_LEN;
        forged[at..at + MAC_LEN].copy_from_slice(&own[..MAC_LEN]);
        assert_eq!(r1.open("P/S", &forged), Ok(&payload[..]));
        assert!(launcher.open("P/S", &forged).is_err());
        assert!(keys_of(0, run).open("P/S", &forged).is_err());
        // A genuine packet of another run (same keystore) is refused.
        let mut p = status(100, &[]);
        r0.seal("P/S", &mut p);
        assert!(keys_of(3, RunId([3; 16])).open("P/S", &p).is_err());
        // Senders nobody speaks for, and packets too short for a trailer.
        let mut stranger = status(4242, &[]);
        r0.seal("P/S", &mut stranger);
        assert_eq!(
            launcher.open("P/S", &stranger),
            Err(Refusal::UnknownSender(4242))
        );
        assert_eq!(launcher.open("P/S", &[0; 31]), Err(Refusal::Unsigned));
    }

    proptest! {
        /// A sealed packet opens for every receiver on its channel, and for no receiver after
        /// any byte is changed, after a cut or an extension, on another channel, with another
        /// receiver's tag swapped into its slot, or read at another receiver's index.
        #[test]
        fn only_the_exact_packet_opens(
            sender in 0usize..4,
            extra in proptest::collection::vec(any::<u8>(), 0..80),
            at in any::<prop::sample::Index>(),
            xor in 1u8..=255,
            receiver in 0usize..4,
            other in 1usize..4,
        ) {
            let run = RunId([4; 16]);
            let ids = [2000, 1000, 1001, 3000];
            let s = keys_of(sender, run);
            let r = keys_of(receiver, run);
            let payload = status(ids[sender], &extra);
            let mut p = payload.clone();
            s.seal("X/C", &mut p);
            prop_assert_eq!(r.open("X/C", &p), Ok(&payload[..]));
            prop_assert!(r.open("Y/C", &p).is_err());
            // Every byte matters to this receiver: header, body and its own tag (a flip in
            // another receiver's slot is that receiver's business, checked below).
            let i = at.index(p.len());
            let own = payload.len() + receiver * MAC_LEN..payload.len() + (receiver + 1) * MAC_LEN;
            let mut bad = p.clone();
            bad[i] ^= xor;
            if i < payload.len() || own.contains(&i) {
                prop_assert!(r.open("X/C", &bad).is_err(), "byte {} flipped", i);
            } else {
                prop_assert_eq!(r.open("X/C", &bad), Ok(&payload[..]));
                let slot = (i - payload.len()) / MAC_LEN;
                prop_assert!(keys_of(slot, run).open("X/C", &bad).is_err());
            }
            prop_assert!(r.open("X/C", &p[..p.len() - 1]).is_err());
            let mut longer = p.clone();
            longer.push(0);
            prop_assert!(r.open("X/C", &longer).is_err());
            // Another receiver's tag in this receiver's slot.
            let j = (receiver + other) % 4;
            let mut swapped = p.clone();
            let (a, b) = (payload.len() + receiver * MAC_LEN, payload.len() + j * MAC_LEN);
            let theirs = p[b..b + MAC_LEN].to_vec();
            swapped[a..a + MAC_LEN].copy_from_slice(&theirs);
            prop_assert!(r.open("X/C", &swapped).is_err());
            // Read at another receiver's index (a receiver that took a wrong roster index).
            let mut misplaced = r.clone();
            misplaced.me = j;
            prop_assert!(misplaced.open("X/C", &p).is_err());
        }
    }
}
