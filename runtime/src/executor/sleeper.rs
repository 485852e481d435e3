//! Waiting until an absolute deadline. Separate from [`hal::Clock`] because only real time
//! sleeps; a manual clock "sleeps" by jumping.

use hal::{Clock, ManualClock, MonotonicClock, Time};
use std::time::{Duration, Instant};

/// Blocks until `clock` reads at least `deadline`.
pub trait Sleeper<C: Clock + ?Sized> {
    /// Returns once `clock.now() ≥ deadline` (or as close as the platform allows).
    fn sleep_until(&mut self, clock: &C, deadline: Time);
}

/// Real sleeping on a [`MonotonicClock`]: `thread::sleep` to shortly before the deadline, then a
/// short busy-wait (`spin`) to cut the wake-up jitter of the OS timer. The deadline is absolute,
/// so lateness never accumulates from one period to the next.
#[derive(Debug, Clone, Copy)]
pub struct ThreadSleeper {
    /// Busy-wait before the deadline; 0 = sleep only.
    pub spin: Duration,
}

impl Default for ThreadSleeper {
    fn default() -> Self {
        Self {
            spin: Duration::from_micros(50),
        }
    }
}

impl Sleeper<MonotonicClock> for ThreadSleeper {
    fn sleep_until(&mut self, clock: &MonotonicClock, deadline: Time) {
        let target = clock.instant_at(deadline);
        let wake = target.checked_sub(self.spin).unwrap_or(target);
        let now = Instant::now();
        if wake > now {
            std::thread::sleep(wake - now);
        }
        while Instant::now() < target {
            std::hint::spin_loop();
        }
    }
}

/// "Sleeping" on a [`ManualClock`] by setting it to the deadline: the real-time runner's logic
/// (lateness, overruns) can then be tested deterministically with a clock that jumps.
#[derive(Debug, Clone, Copy, Default)]
pub struct JumpSleeper;

impl Sleeper<ManualClock> for JumpSleeper {
    fn sleep_until(&mut self, clock: &ManualClock, deadline: Time) {
        clock.set(deadline);
    }
}
