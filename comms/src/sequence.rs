//! Making duplicated, reordered, replayed and stray packets harmless, from the sequence numbers
//! in each header.
//!
//! Per sender, session and channel the filter remembers what it has seen:
//! - state messages (status, wrench, tracking, wheel command, sensors: [`Message::is_state`]) are
//!   delivered only when newer than the newest delivered — a duplicate or an older copy arriving
//!   late would move a receiver back in time;
//! - events (negotiation, standstill) are delivered once each, in whatever order they come: a
//!   late proposal still counts. Only a window of recent numbers is remembered, so an event
//!   older than the window is dropped as stale.
//!
//! Sessions: a sender's numbers begin again with each session (incarnation). Up to
//! [`LIVE_SESSIONS`] sessions of a sender are followed side by side, each with its own numbers,
//! so one packet with a new session (or a forged one) cannot make the filter drop the genuine
//! session's packets. A session that stays silent while the sender's other sessions deliver
//! [`SUPERSEDE_AFTER`] packets has ended (the sender restarted): it is retired, and packets
//! still arriving from it are dropped as stale.
//!
//! Sequence jumps: an unauthenticated packet more than [`MAX_UNAUTHENTICATED_JUMP`] ahead of
//! the highest number its session delivered is dropped as implausible (a sender does not send
//! 2³² packets in a run), so one packet numbered 2⁶² cannot make the genuine ones stale. With a
//! run key ([`crate::auth`]) every packet reaching the filter is authenticated and a jump takes
//! effect.
//!
//! [`Message::is_state`]: crate::Message::is_state

use crate::bus::RobotId;
use std::collections::{BTreeMap, BTreeSet, VecDeque};

/// Event sequence numbers remembered per sender, session and channel.
pub const EVENT_WINDOW: usize = 1024;
/// Sessions of one sender followed at the same time.
pub const LIVE_SESSIONS: usize = 4;
/// A session silent while the sender's other sessions delivered this many packets is retired.
pub const SUPERSEDE_AFTER: u64 = 64;
/// Largest step ahead of its session's highest delivered number an unauthenticated packet may
/// take.
pub const MAX_UNAUTHENTICATED_JUMP: u64 = 1 << 32;
/// Retired sessions remembered per sender.
const RETIRED_SESSIONS: usize = 64;

/// What to do with a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Deliver it.
    Deliver,
    /// Seen before: drop.
    Duplicate,
    /// Older than what was delivered (state), outside the window (event), or from a sender's
    /// retired session: drop.
    Stale,
    /// An unauthenticated sequence number too far ahead of its session: drop.
    Implausible,
}

#[derive(Debug, Default)]
struct Track {
    newest_state: Option<u64>,
    events: BTreeSet<u64>,
}

#[derive(Debug)]
struct Session {
    id: u64,
    highest: u64,
    /// The sender's delivered count when this session last delivered.
    last_heard: u64,
    channels: BTreeMap<String, Track>,
}

#[derive(Debug, Default)]
struct SenderState {
    sessions: Vec<Session>,
    retired: VecDeque<u64>,
    /// Packets delivered from this sender over all its sessions.
    delivered: u64,
}

impl SenderState {
    fn retire(&mut self, index: usize) {
        let gone = self.sessions.swap_remove(index);
        self.retired.push_back(gone.id);
        if self.retired.len() > RETIRED_SESSIONS {
            self.retired.pop_front();
        }
    }

    /// The live session `session`, opened if new (`None` if it was retired).
    fn session(&mut self, session: u64, seq: u64) -> Option<usize> {
        if let Some(i) = self.sessions.iter().position(|s| s.id == session) {
            return Some(i);
        }
        if self.retired.contains(&session) {
            return None;
        }
        if self.sessions.len() >= LIVE_SESSIONS {
            // The one heard from least recently makes room.
            let quietest = (0..self.sessions.len()).min_by_key(|&i| self.sessions[i].last_heard);
            if let Some(i) = quietest {
                self.retire(i);
            }
        }
        self.sessions.push(Session {
            id: session,
            highest: seq,
            last_heard: self.delivered,
            channels: BTreeMap::new(),
        });
        Some(self.sessions.len() - 1)
    }
}

/// The run id a session carries in its upper 32 bits (see `LcmConfig::run_id` of the `lcm`
/// transport): endpoints of one run share it, so receivers can tell two runs on the same
/// channels apart.
pub fn run_id_of(session: u64) -> u32 {
    (session >> 32) as u32
}

/// The session of an endpoint incarnation (`incarnation` tells incarnations apart) of run
/// `run`: the run id in the upper 32 bits, the incarnation's lower 32 bits below; without a run
/// id, the incarnation itself.
pub fn session_for(run: Option<u32>, incarnation: u64) -> u64 {
    match run {
        Some(r) => (u64::from(r) << 32) | (incarnation & 0xffff_ffff),
        None => incarnation,
    }
}

/// Per-sender, per-session, per-channel duplicate, order and replay filter.
#[derive(Debug, Default)]
pub struct SequenceFilter {
    senders: BTreeMap<RobotId, SenderState>,
}

impl SequenceFilter {
    /// An empty filter.
    pub fn new() -> Self {
        Self::default()
    }

    /// Judges a packet from `sender`'s `session` numbered `seq` on `channel`; `state` as given by
    /// [`crate::Message::is_state`]; `authenticated` when its tag was verified with the run key.
    /// A packet judged [`Verdict::Deliver`] is remembered.
    pub fn check(
        &mut self,
        sender: RobotId,
        session: u64,
        channel: &str,
        seq: u64,
        state: bool,
        authenticated: bool,
    ) -> Verdict {
        let s = self.senders.entry(sender).or_default();
        let Some(i) = s.session(session, seq) else {
            return Verdict::Stale;
        };
        let sess = &mut s.sessions[i];
        if !authenticated && seq > sess.highest.saturating_add(MAX_UNAUTHENTICATED_JUMP) {
            return Verdict::Implausible;
        }
        let t = match sess.channels.get_mut(channel) {
            Some(t) => t,
            None => sess.channels.entry(channel.to_owned()).or_default(),
        };
        let verdict = if state {
            match t.newest_state {
                Some(n) if seq == n => Verdict::Duplicate,
                Some(n) if seq < n => Verdict::Stale,
                _ => {
                    t.newest_state = Some(seq);
                    Verdict::Deliver
                }
            }
        } else if t.events.contains(&seq) {
            Verdict::Duplicate
        } else {
            let full = t.events.len() >= EVENT_WINDOW;
            // Full window: refuse what is older than all of it, else forget the oldest.
            if full && t.events.first().is_some_and(|&oldest| seq < oldest) {
                Verdict::Stale
            } else {
                if full {
                    t.events.pop_first();
                }
                t.events.insert(seq);
                Verdict::Deliver
            }
        };
        if verdict == Verdict::Deliver {
            sess.highest = sess.highest.max(seq);
            s.delivered += 1;
            s.sessions[i].last_heard = s.delivered;
            let delivered = s.delivered;
            if let Some(j) = s
                .sessions
                .iter()
                .position(|o| delivered - o.last_heard >= SUPERSEDE_AFTER)
            {
                s.retire(j);
            }
        }
        verdict
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn state_keeps_only_newer() {
        let mut f = SequenceFilter::new();
        assert_eq!(f.check(1, 7, "S", 5, true, false), Verdict::Deliver);
        assert_eq!(f.check(1, 7, "S", 5, true, false), Verdict::Duplicate);
        assert_eq!(f.check(1, 7, "S", 3, true, false), Verdict::Stale);
        assert_eq!(f.check(1, 7, "S", 9, true, false), Verdict::Deliver);
        // Another channel and another sender have their own numbers.
        assert_eq!(f.check(1, 7, "T", 4, true, false), Verdict::Deliver);
        assert_eq!(f.check(2, 7, "S", 1, true, false), Verdict::Deliver);
    }

    #[test]
    fn events_are_kept_once_in_any_order() {
        let mut f = SequenceFilter::new();
        for seq in [5, 3, 4, 3, 5, 1] {
            let v = f.check(1, 0, "N", seq, false, false);
            let first = [5, 3, 4, 1].contains(&seq) && v == Verdict::Deliver;
            assert!(first || v == Verdict::Duplicate, "{seq}: {v:?}");
        }
    }

    #[test]
    fn a_restart_supersedes_the_old_session() {
        let mut f = SequenceFilter::new();
        assert_eq!(f.check(1, 100, "S", 5000, true, false), Verdict::Deliver);
        // The new session starts from 0 on its own numbers.
        assert_eq!(f.check(1, 200, "S", 0, true, false), Verdict::Deliver);
        for seq in 1..SUPERSEDE_AFTER {
            assert_eq!(f.check(1, 200, "S", seq, true, false), Verdict::Deliver);
        }
        // The old one stayed silent all along: it has ended.
        assert_eq!(f.check(1, 100, "S", 5001, true, false), Verdict::Stale);
        assert_eq!(f.check(1, 200, "E", 70, false, false), Verdict::Deliver);
    }

    /// One packet with the world's sender id and a new session once made every receiver drop
    /// the genuine packets for the rest of the run.
    #[test]
    fn a_stray_session_does_not_silence_the_genuine_one() {
        let mut f = SequenceFilter::new();
        let genuine = 0xaaaa;
        for seq in 0..10 {
            assert_eq!(
                f.check(2000, genuine, "T", seq, true, false),
                Verdict::Deliver
            );
        }
        assert_eq!(f.check(2000, 0xbad, "T", 0, true, false), Verdict::Deliver);
        for seq in 10..1000 {
            assert_eq!(
                f.check(2000, genuine, "T", seq, true, false),
                Verdict::Deliver
            );
        }
        // The stray session, silent meanwhile, was retired.
        assert_eq!(f.check(2000, 0xbad, "T", 1, true, false), Verdict::Stale);
        // Many stray sessions only push each other out.
        for k in 0..100 {
            f.check(2000, 0x1000 + k, "T", 0, true, false);
            assert_eq!(
                f.check(2000, genuine, "T", 1000 + k, true, false),
                Verdict::Deliver
            );
        }
    }

    /// A sequence number of 2^62 once made the genuine packets stale.
    #[test]
    fn a_huge_jump_takes_effect_only_when_authenticated() {
        let mut f = SequenceFilter::new();
        assert_eq!(f.check(2000, 1, "T", 5, true, false), Verdict::Deliver);
        assert_eq!(
            f.check(2000, 1, "T", 1 << 62, true, false),
            Verdict::Implausible
        );
        assert_eq!(
            f.check(2000, 1, "E", 1 << 62, false, false),
            Verdict::Implausible
        );
        assert_eq!(f.check(2000, 1, "T", 6, true, false), Verdict::Deliver);
        assert_eq!(
            f.check(2000, 1, "T", 6 + MAX_UNAUTHENTICATED_JUMP, true, false),
            Verdict::Deliver
        );
        let mut g = SequenceFilter::new();
        assert_eq!(g.check(2000, 1, "T", 5, true, true), Verdict::Deliver);
        assert_eq!(g.check(2000, 1, "T", 1 << 62, true, true), Verdict::Deliver);
        assert_eq!(g.check(2000, 1, "T", 6, true, true), Verdict::Stale);
    }

    #[test]
    fn a_replayed_event_is_delivered_once_per_session() {
        let mut f = SequenceFilter::new();
        assert_eq!(f.check(5, 1, "N", 3, false, true), Verdict::Deliver);
        assert_eq!(f.check(5, 1, "N", 3, false, true), Verdict::Duplicate);
        assert_eq!(f.check(5, 2, "N", 3, false, true), Verdict::Deliver);
    }

    proptest! {
        /// Any mix of duplicates and reordering of packets 0..n delivers each event exactly once
        /// and a strictly increasing subsequence of states ending at the newest received.
        #[test]
        fn duplicates_and_reordering_are_harmless(
            order in proptest::collection::vec(0u64..200, 1..400),
        ) {
            let mut f = SequenceFilter::new();
            let mut events = Vec::new();
            let mut states = Vec::new();
            for &seq in &order {
                if f.check(3, 1, "EV", seq, false, false) == Verdict::Deliver {
                    events.push(seq);
                }
                if f.check(3, 1, "ST", seq, true, false) == Verdict::Deliver {
                    states.push(seq);
                }
            }
            let mut distinct: Vec<u64> = order.clone();
            distinct.sort_unstable();
            distinct.dedup();
            let mut got = events.clone();
            got.sort_unstable();
            prop_assert_eq!(got, distinct.clone());
            prop_assert!(states.windows(2).all(|w| w[0] < w[1]));
            prop_assert_eq!(states.last(), distinct.last());
        }
    }
}
