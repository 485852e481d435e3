//! What the executor runs, and the lifecycle it runs it through.

use hal::Time;
use thiserror::Error;

/// Why a task ended the plan.
#[derive(Debug, Error)]
pub enum TaskError {
    /// The task's work is done (the path is completed, a time limit reached): the plan stops
    /// normally, every task's `stop` and then `safe_state` hook are called.
    #[error("finished: {0}")]
    Finished(&'static str),
    /// A latched standstill (safety decided): the plan stops in the safe state.
    #[error("standstill: {0:?}")]
    Standstill(safety::StandstillReason),
    /// The task failed (a device error, a broken invariant): the plan stops in the safe state.
    #[error("{0}")]
    Failed(Box<dyn std::error::Error + Send + Sync>),
}

/// A periodic job with a lifecycle, as in copper-rs and ros2_control: `start` once before its
/// first release, `run` once per release, `stop` once when the plan ends, and `safe_state`
/// whenever the plan ends abnormally or normally — an error of any task, a stop, an overrun
/// limit — so that a robot's wheels are zeroed whatever ended it.
///
/// `run` is called with the release time (the task's absolute deadline for starting), not the
/// wall time at which it actually started: under the simulated clock this makes every timestamp
/// exact and every run bit-for-bit reproducible. `run` must not allocate for the 100 Hz loop to
/// be allocation-free.
///
/// Any `FnMut(Time)` closure is a task that never fails and has no lifecycle hooks.
pub trait Task {
    /// Before the first release.
    fn start(&mut self, _now: Time) -> Result<(), TaskError> {
        Ok(())
    }
    /// One run; an error ends the plan.
    fn run(&mut self, now: Time) -> Result<(), TaskError>;
    /// When the plan ends (after the last run of every task).
    fn stop(&mut self, _now: Time) {}
    /// Put what this task drives into its safe state (wheels zeroed). Called on every end of the
    /// plan, after `stop`; must be idempotent.
    fn safe_state(&mut self) {}
}

impl<F: FnMut(Time)> Task for F {
    fn run(&mut self, now: Time) -> Result<(), TaskError> {
        self(now);
        Ok(())
    }
}

/// What the executor does when a task's runs end after their deadlines.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OverrunPolicy {
    /// A background task (the organizer's planning, which may take seconds): overruns are
    /// counted and the missed releases skipped, never a fault.
    Tolerate,
    /// A hard-deadline task (the 100 Hz control loop): this many overruns in a row end the plan
    /// in the safe state. Safety's own loop watchdog (`SafetyConfig::max_consecutive_overruns`)
    /// normally latches a standstill first; this is the backstop when the task cannot even do that.
    Limit(u32),
}

/// Handle of a registered task (its registration index).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TaskId(pub(crate) usize);

impl TaskId {
    /// Registration index (0 = first registered).
    pub fn index(self) -> usize {
        self.0
    }
}

/// A task from a closure that can fail: an error ends the plan as [`TaskError::Failed`].
pub fn fallible<F, E>(f: F) -> impl Task
where
    F: FnMut(Time) -> Result<(), E>,
    E: Into<Box<dyn std::error::Error + Send + Sync>>,
{
    struct Fallible<F>(F);
    impl<F, E> Task for Fallible<F>
    where
        F: FnMut(Time) -> Result<(), E>,
        E: Into<Box<dyn std::error::Error + Send + Sync>>,
    {
        fn run(&mut self, now: Time) -> Result<(), TaskError> {
            (self.0)(now).map_err(|e| TaskError::Failed(e.into()))
        }
    }
    Fallible(f)
}
