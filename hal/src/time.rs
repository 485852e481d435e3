//! Monotonic timestamps in integer nanoseconds.
//!
//! Integer nanoseconds keep the simulated clock exact (a 1 ms plant step never drifts) and make
//! "by deadline, then by registration order" comparisons in the executor total and deterministic.

use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign, Sub, SubAssign};
use std::time::Duration;

/// A point on a monotonic time axis, nanoseconds since an arbitrary epoch (the clock's start).
///
/// Differences are [`std::time::Duration`]s; `Time - Time` saturates at zero because a duration
/// cannot be negative — use [`Time::checked_since`] when the order is not known.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct Time(u64);

impl Time {
    /// The epoch.
    pub const ZERO: Time = Time(0);
    /// The latest representable instant (≈ 584 years); a "never" deadline.
    pub const MAX: Time = Time(u64::MAX);

    /// From nanoseconds since the epoch.
    #[inline]
    pub const fn from_nanos(ns: u64) -> Self {
        Time(ns)
    }

    /// From microseconds since the epoch (saturating).
    #[inline]
    pub const fn from_micros(us: u64) -> Self {
        Time(us.saturating_mul(1_000))
    }

    /// From milliseconds since the epoch (saturating).
    #[inline]
    pub const fn from_millis(ms: u64) -> Self {
        Time(ms.saturating_mul(1_000_000))
    }

    /// From seconds since the epoch, rounded to the nearest nanosecond. Negative or NaN input gives
    /// [`Time::ZERO`], too large input [`Time::MAX`] (a timestamp cannot be negative).
    #[inline]
    pub fn from_secs_f64(s: f64) -> Self {
        // `as` saturates for out-of-range floats and maps NaN to 0, which is the documented behaviour.
        Time((s * 1e9).round() as u64)
    }

    /// Nanoseconds since the epoch.
    #[inline]
    pub const fn as_nanos(self) -> u64 {
        self.0
    }

    /// Seconds since the epoch.
    #[inline]
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 * 1e-9
    }

    /// `self − earlier`, or zero when `earlier` is later than `self`.
    #[inline]
    pub fn saturating_since(self, earlier: Time) -> Duration {
        Duration::from_nanos(self.0.saturating_sub(earlier.0))
    }

    /// `self − earlier`, or `None` when `earlier` is later than `self`.
    #[inline]
    pub fn checked_since(self, earlier: Time) -> Option<Duration> {
        self.0.checked_sub(earlier.0).map(Duration::from_nanos)
    }

    /// Signed `self − other` in seconds (negative when `other` is later); for filters that
    /// predict forwards and backwards.
    #[inline]
    pub fn secs_since(self, other: Time) -> f64 {
        if self.0 >= other.0 {
            (self.0 - other.0) as f64 * 1e-9
        } else {
            -((other.0 - self.0) as f64 * 1e-9)
        }
    }

    /// `self + d`, saturating at [`Time::MAX`].
    #[inline]
    pub fn saturating_add(self, d: Duration) -> Time {
        Time(self.0.saturating_add(duration_nanos(d)))
    }

    /// `self − d`, saturating at [`Time::ZERO`].
    #[inline]
    pub fn saturating_sub(self, d: Duration) -> Time {
        Time(self.0.saturating_sub(duration_nanos(d)))
    }
}

/// A `Duration` as u64 nanoseconds, saturating (a `Duration` can exceed u64 ns).
#[inline]
pub fn duration_nanos(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

/// A `Duration` from seconds; negative or NaN gives zero, too large saturates (no panic, unlike
/// `Duration::from_secs_f64`).
#[inline]
pub fn duration_from_secs_f64(s: f64) -> Duration {
    Duration::from_nanos((s * 1e9).round() as u64)
}

impl Add<Duration> for Time {
    type Output = Time;
    /// Saturating, so a "never" deadline plus a period stays "never".
    #[inline]
    fn add(self, d: Duration) -> Time {
        self.saturating_add(d)
    }
}

impl AddAssign<Duration> for Time {
    #[inline]
    fn add_assign(&mut self, d: Duration) {
        *self = *self + d;
    }
}

impl Sub<Duration> for Time {
    type Output = Time;
    /// Saturating at the epoch.
    #[inline]
    fn sub(self, d: Duration) -> Time {
        self.saturating_sub(d)
    }
}

impl SubAssign<Duration> for Time {
    #[inline]
    fn sub_assign(&mut self, d: Duration) {
        *self = *self - d;
    }
}

impl Sub<Time> for Time {
    type Output = Duration;
    /// Saturating at zero, see [`Time::saturating_since`].
    #[inline]
    fn sub(self, earlier: Time) -> Duration {
        self.saturating_since(earlier)
    }
}

impl std::fmt::Display for Time {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.6} s", self.as_secs_f64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_round_trip_and_saturate() {
        assert_eq!(Time::from_secs_f64(1.5).as_nanos(), 1_500_000_000);
        assert_eq!(Time::from_secs_f64(-3.0), Time::ZERO);
        assert_eq!(Time::from_secs_f64(f64::NAN), Time::ZERO);
        assert_eq!(Time::from_secs_f64(1e30), Time::MAX);
        assert!((Time::from_millis(20).as_secs_f64() - 0.02).abs() < 1e-15);
    }

    #[test]
    fn arithmetic_with_durations() {
        let t = Time::from_millis(10);
        assert_eq!(t + Duration::from_millis(5), Time::from_millis(15));
        assert_eq!(t - Duration::from_millis(50), Time::ZERO);
        assert_eq!(Time::from_millis(15) - t, Duration::from_millis(5));
        assert_eq!(t - Time::from_millis(15), Duration::ZERO);
        assert_eq!(t.checked_since(Time::from_millis(15)), None);
        assert!((t.secs_since(Time::from_millis(15)) + 0.005).abs() < 1e-15);
        assert_eq!(Time::MAX + Duration::from_secs(1), Time::MAX);
        assert_eq!(duration_from_secs_f64(-1.0), Duration::ZERO);
    }

    proptest::proptest! {
        #[test]
        fn duration_arithmetic_is_consistent(a in 0u64..1u64 << 62, b in 0u64..1u64 << 62) {
            let (ta, tb) = (Time::from_nanos(a), Time::from_nanos(b));
            let d = ta.saturating_since(tb);
            proptest::prop_assert_eq!(d.as_nanos(), u128::from(a.saturating_sub(b)));
            if a >= b {
                proptest::prop_assert_eq!(tb + d, ta);
                proptest::prop_assert_eq!(ta - d, tb);
            }
            let s = ta.secs_since(tb);
            let want = (i128::from(a) - i128::from(b)) as f64 * 1e-9;
            proptest::prop_assert!((s - want).abs() <= 1e-15 * (1.0 + want.abs()));
            proptest::prop_assert_eq!(ta.checked_since(tb).is_some(), a >= b);
        }
    }
}
