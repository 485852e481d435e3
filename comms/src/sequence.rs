//! Making duplicated and reordered packets harmless, from the sequence numbers in each header.
//!
//! Per sender and channel the filter remembers the sender's session and what it has seen:
//! - state messages (status, wrench, tracking, wheel command, sensors: [`Message::is_state`]) are
//!   delivered only when newer than the newest delivered — a duplicate or an older copy arriving
//!   late would move a receiver back in time;
//! - events (negotiation, standstill) are delivered once each, in whatever order they come: a
//!   late proposal still counts. Only a window of recent numbers is remembered, so an event
//!   older than the window is dropped as stale.
//!
//! A new session from a sender means it restarted: its numbers begin again, and packets still
//! arriving from the sessions it left are dropped.
//!
//! [`Message::is_state`]: crate::Message::is_state

use crate::bus::RobotId;
use std::collections::{BTreeMap, BTreeSet, VecDeque};

/// Event sequence numbers remembered per sender and channel.
pub const EVENT_WINDOW: usize = 1024;
/// Retired sessions remembered per sender.
const RETIRED_SESSIONS: usize = 8;

/// What to do with a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Deliver it.
    Deliver,
    /// Seen before: drop.
    Duplicate,
    /// Older than what was delivered (state), outside the window (event), or from a sender's
    /// earlier session: drop.
    Stale,
}

#[derive(Debug, Default)]
struct Track {
    newest_state: Option<u64>,
    events: BTreeSet<u64>,
}

#[derive(Debug, Default)]
struct SenderState {
    session: u64,
    retired: VecDeque<u64>,
    channels: BTreeMap<String, Track>,
}

/// Per-sender, per-channel duplicate and order filter.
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
    /// [`crate::Message::is_state`]. A packet judged [`Verdict::Deliver`] is remembered.
    pub fn check(
        &mut self,
        sender: RobotId,
        session: u64,
        channel: &str,
        seq: u64,
        state: bool,
    ) -> Verdict {
        let s = self.senders.entry(sender).or_insert_with(|| SenderState {
            session,
            ..SenderState::default()
        });
        if s.session != session {
            if s.retired.contains(&session) {
                return Verdict::Stale;
            }
            // A restart: forget the old numbers.
            s.retired.push_back(s.session);
            if s.retired.len() > RETIRED_SESSIONS {
                s.retired.pop_front();
            }
            s.session = session;
            s.channels.clear();
        }
        let t = match s.channels.get_mut(channel) {
            Some(t) => t,
            None => s.channels.entry(channel.to_owned()).or_default(),
        };
        if state {
            match t.newest_state {
                Some(n) if seq == n => Verdict::Duplicate,
                Some(n) if seq < n => Verdict::Stale,
                _ => {
                    t.newest_state = Some(seq);
                    Verdict::Deliver
                }
            }
        } else {
            if t.events.contains(&seq) {
                return Verdict::Duplicate;
            }
            if t.events.len() >= EVENT_WINDOW {
                // Full window: refuse what is older than all of it, else forget the oldest.
                let oldest = t.events.first().copied().unwrap_or(0);
                if seq < oldest {
                    return Verdict::Stale;
                }
                t.events.pop_first();
            }
            t.events.insert(seq);
            Verdict::Deliver
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn state_keeps_only_newer() {
        let mut f = SequenceFilter::new();
        assert_eq!(f.check(1, 7, "S", 5, true), Verdict::Deliver);
        assert_eq!(f.check(1, 7, "S", 5, true), Verdict::Duplicate);
        assert_eq!(f.check(1, 7, "S", 3, true), Verdict::Stale);
        assert_eq!(f.check(1, 7, "S", 9, true), Verdict::Deliver);
        // Another channel and another sender have their own numbers.
        assert_eq!(f.check(1, 7, "T", 4, true), Verdict::Deliver);
        assert_eq!(f.check(2, 7, "S", 1, true), Verdict::Deliver);
    }

    #[test]
    fn events_are_kept_once_in_any_order() {
        let mut f = SequenceFilter::new();
        for seq in [5, 3, 4, 3, 5, 1] {
            let v = f.check(1, 0, "N", seq, false);
            let first = [5, 3, 4, 1].contains(&seq) && v == Verdict::Deliver;
            assert!(first || v == Verdict::Duplicate, "{seq}: {v:?}");
        }
    }

    #[test]
    fn a_restart_resets_numbers_and_retires_the_old_session() {
        let mut f = SequenceFilter::new();
        assert_eq!(f.check(1, 100, "S", 5000, true), Verdict::Deliver);
        assert_eq!(f.check(1, 200, "S", 0, true), Verdict::Deliver);
        assert_eq!(f.check(1, 100, "S", 5001, true), Verdict::Stale);
        assert_eq!(f.check(1, 200, "S", 1, true), Verdict::Deliver);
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
                if f.check(3, 1, "EV", seq, false) == Verdict::Deliver {
                    events.push(seq);
                }
                if f.check(3, 1, "ST", seq, true) == Verdict::Deliver {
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
