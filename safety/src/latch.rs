//! The standstill latch: once tripped it stays tripped, keeping the *first* reason (the root
//! cause; later trips are usually consequences), until cleared explicitly.

use crate::reason::{StandstillEvent, StandstillReason};
use hal::Time;

/// Latched standstill state.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StandstillLatch {
    event: Option<StandstillEvent>,
    trips: u64,
}

impl StandstillLatch {
    /// An untripped latch.
    pub fn new() -> Self {
        Self::default()
    }

    /// Trips the latch. Returns `true` when it was not latched before (the reason is recorded and
    /// logged); a trip while latched is counted but keeps the first reason.
    pub fn trip(&mut self, reason: StandstillReason, at: Time) -> bool {
        self.trips += 1;
        if self.event.is_some() {
            return false;
        }
        tracing::warn!(%reason, at = %at, "standstill latched");
        self.event = Some(StandstillEvent { reason, at });
        true
    }

    /// True while latched.
    pub fn is_latched(&self) -> bool {
        self.event.is_some()
    }

    /// The latched event.
    pub fn event(&self) -> Option<StandstillEvent> {
        self.event
    }

    /// Number of trips (including those while already latched).
    pub fn trips(&self) -> u64 {
        self.trips
    }

    /// Clears the latch and returns what was latched. If the cause persists, the next check trips
    /// it again.
    pub fn clear(&mut self) -> Option<StandstillEvent> {
        let e = self.event.take();
        if let Some(e) = &e {
            tracing::info!(reason = %e.reason, "standstill cleared");
        }
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reason::ExternalSource;

    #[test]
    fn keeps_first_reason_until_cleared() {
        let mut l = StandstillLatch::new();
        assert!(l.trip(
            StandstillReason::WrenchStale { age_s: 1.0 },
            Time::from_millis(5)
        ));
        assert!(!l.trip(
            StandstillReason::External(ExternalSource::Operator),
            Time::from_millis(6)
        ));
        let e = l.event().unwrap();
        assert_eq!(e.reason, StandstillReason::WrenchStale { age_s: 1.0 });
        assert_eq!(e.at, Time::from_millis(5));
        assert_eq!(l.trips(), 2);
        assert_eq!(l.clear(), Some(e));
        assert!(!l.is_latched());
        assert_eq!(l.clear(), None);
    }
}
