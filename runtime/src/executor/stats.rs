//! Per-task timing statistics, shared through atomics so that a task (e.g. the 100 Hz loop that
//! also runs the safety checks) can read its own overrun state while the executor owns it.

use hal::Time;
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::time::Duration;

/// A snapshot of one task's timing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TaskStats {
    /// Completed runs.
    pub runs: u64,
    /// Runs that ended after their deadline (the next release time).
    pub overruns: u64,
    /// Overruns in a row up to the latest run (0 after an on-time run).
    pub consecutive_overruns: u32,
    /// Releases skipped because they came due before the previous run ended (not run at all).
    pub skipped_releases: u64,
    /// Start time minus release time of the latest run.
    pub last_lateness: Duration,
    /// Largest start lateness so far.
    pub max_lateness: Duration,
    /// Sum of start latenesses (for the mean), ns.
    pub total_lateness_ns: u64,
    /// Largest execution time of one run (0 under the simulated clock, where runs take no time).
    pub max_execution: Duration,
    /// Release time of the latest run.
    pub last_release: Option<Time>,
}

impl TaskStats {
    /// Mean start lateness.
    pub fn mean_lateness(&self) -> Duration {
        Duration::from_nanos(self.total_lateness_ns.checked_div(self.runs).unwrap_or(0))
    }

    /// The view safety's watchdog takes.
    pub fn loop_timing(&self) -> safety::LoopTiming {
        safety::LoopTiming {
            consecutive_overruns: self.consecutive_overruns,
            total_overruns: self.overruns,
            last_lateness: self.last_lateness,
        }
    }
}

const NONE: u64 = u64::MAX;

#[derive(Debug, Default)]
struct Shared {
    runs: AtomicU64,
    overruns: AtomicU64,
    consecutive: AtomicU32,
    skipped: AtomicU64,
    last_lateness_ns: AtomicU64,
    max_lateness_ns: AtomicU64,
    total_lateness_ns: AtomicU64,
    max_execution_ns: AtomicU64,
    last_release_ns: AtomicU64,
}

/// A read handle on one task's statistics; cheap to clone, readable from any thread and from
/// inside the task itself (lock-free, allocation-free reads).
#[derive(Debug, Clone)]
pub struct TimingHandle(Arc<Shared>);

impl TimingHandle {
    pub(crate) fn new() -> Self {
        let s = Shared::default();
        s.last_release_ns.store(NONE, Ordering::Relaxed);
        TimingHandle(Arc::new(s))
    }

    /// The current statistics. Fields are read individually, so a snapshot taken from another
    /// thread while the task runs may mix two consecutive runs; from inside the task it is exact.
    pub fn snapshot(&self) -> TaskStats {
        let s = &self.0;
        let r = |a: &AtomicU64| a.load(Ordering::Relaxed);
        let last = r(&s.last_release_ns);
        TaskStats {
            runs: r(&s.runs),
            overruns: r(&s.overruns),
            consecutive_overruns: s.consecutive.load(Ordering::Relaxed),
            skipped_releases: r(&s.skipped),
            last_lateness: Duration::from_nanos(r(&s.last_lateness_ns)),
            max_lateness: Duration::from_nanos(r(&s.max_lateness_ns)),
            total_lateness_ns: r(&s.total_lateness_ns),
            max_execution: Duration::from_nanos(r(&s.max_execution_ns)),
            last_release: (last != NONE).then(|| Time::from_nanos(last)),
        }
    }

    /// Safety's view, see [`TaskStats::loop_timing`].
    pub fn loop_timing(&self) -> safety::LoopTiming {
        self.snapshot().loop_timing()
    }

    /// Records the start of a run (before `run` is called, so the task sees its own lateness).
    pub(crate) fn record_start(&self, release: Time, lateness_ns: u64) {
        let s = &self.0;
        s.last_release_ns
            .store(release.as_nanos(), Ordering::Relaxed);
        s.last_lateness_ns.store(lateness_ns, Ordering::Relaxed);
        s.max_lateness_ns.fetch_max(lateness_ns, Ordering::Relaxed);
        s.total_lateness_ns
            .fetch_add(lateness_ns, Ordering::Relaxed);
    }

    /// Records the end of a run.
    /// Returns the overruns in a row, this one included.
    pub(crate) fn record_end(&self, execution_ns: u64, overrun: bool, skipped: u64) -> u32 {
        let s = &self.0;
        s.runs.fetch_add(1, Ordering::Relaxed);
        s.skipped.fetch_add(skipped, Ordering::Relaxed);
        let consecutive = if overrun {
            s.overruns.fetch_add(1, Ordering::Relaxed);
            s.consecutive.load(Ordering::Relaxed).saturating_add(1)
        } else {
            0
        };
        s.consecutive.store(consecutive, Ordering::Relaxed);
        s.max_execution_ns
            .fetch_max(execution_ns, Ordering::Relaxed);
        consecutive
    }
}
