//! The time source the control code reads. Sleeping belongs to the executor, not to the clock,
//! because a simulated clock never sleeps: time moves when the simulator moves it.

use crate::Time;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// A monotonic time source: successive calls never go backwards.
pub trait Clock {
    /// The current time.
    fn now(&self) -> Time;
}

impl<C: Clock + ?Sized> Clock for &C {
    #[inline]
    fn now(&self) -> Time {
        (**self).now()
    }
}

impl<C: Clock + ?Sized> Clock for Box<C> {
    #[inline]
    fn now(&self) -> Time {
        (**self).now()
    }
}

impl<C: Clock + ?Sized> Clock for Arc<C> {
    #[inline]
    fn now(&self) -> Time {
        (**self).now()
    }
}

/// A clock set by hand: for tests and for the simulator, which owns time.
///
/// Clones share the same time (an `Arc<AtomicU64>`), so the simulator can hold one handle and give
/// clones to every robot's HAL, also across threads. Setting never moves time backwards: a request
/// to go back is ignored so that the [`Clock`] contract holds.
#[derive(Debug, Clone, Default)]
pub struct ManualClock {
    ns: Arc<AtomicU64>,
}

impl ManualClock {
    /// A clock at `start`.
    pub fn new(start: Time) -> Self {
        Self {
            ns: Arc::new(AtomicU64::new(start.as_nanos())),
        }
    }

    /// Moves the clock to `t` (ignored when `t` is earlier than now). Returns the resulting time.
    pub fn set(&self, t: Time) -> Time {
        let prev = self.ns.fetch_max(t.as_nanos(), Ordering::AcqRel);
        Time::from_nanos(prev.max(t.as_nanos()))
    }

    /// Moves the clock forwards by `d`. Returns the resulting time.
    pub fn advance(&self, d: Duration) -> Time {
        let d = crate::time::duration_nanos(d);
        let mut cur = self.ns.load(Ordering::Acquire);
        loop {
            let next = cur.saturating_add(d);
            match self
                .ns
                .compare_exchange_weak(cur, next, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return Time::from_nanos(next),
                Err(actual) => cur = actual,
            }
        }
    }
}

impl Clock for ManualClock {
    #[inline]
    fn now(&self) -> Time {
        Time::from_nanos(self.ns.load(Ordering::Acquire))
    }
}

/// Wall-clock-independent real time from `std::time::Instant`; its epoch is its creation.
#[derive(Debug, Clone, Copy)]
pub struct MonotonicClock {
    origin: Instant,
}

impl MonotonicClock {
    /// A clock whose epoch is now.
    pub fn new() -> Self {
        Self {
            origin: Instant::now(),
        }
    }

    /// The `Instant` corresponding to `t` on this clock, for sleeping until an absolute deadline.
    pub fn instant_at(&self, t: Time) -> Instant {
        // `checked_add` guards against `Time::MAX`; fall back to a far-away instant.
        self.origin
            .checked_add(Duration::from_nanos(t.as_nanos()))
            .unwrap_or_else(|| self.origin + Duration::from_secs(86_400 * 365))
    }
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for MonotonicClock {
    #[inline]
    fn now(&self) -> Time {
        Time::from_nanos(crate::time::duration_nanos(self.origin.elapsed()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manual_clock_is_shared_and_monotone() {
        let a = ManualClock::new(Time::from_millis(5));
        let b = a.clone();
        assert_eq!(b.now(), Time::from_millis(5));
        a.advance(Duration::from_millis(10));
        assert_eq!(b.now(), Time::from_millis(15));
        assert_eq!(b.set(Time::from_millis(3)), Time::from_millis(15));
        assert_eq!(a.now(), Time::from_millis(15));
        b.set(Time::from_secs_f64(1.0));
        assert_eq!(a.now(), Time::from_millis(1000));
    }

    #[test]
    fn monotonic_clock_does_not_go_back() {
        let c = MonotonicClock::new();
        let t0 = c.now();
        let t1 = c.now();
        assert!(t1 >= t0);
        assert!(c.instant_at(Time::MAX) > c.instant_at(t1));
    }
}
