//! What the executor runs.

use hal::Time;

/// A periodic job. `run` is called once per release with the release time (the task's absolute
/// deadline for starting), not the wall time at which it actually started: under the simulated
/// clock this makes every timestamp exact and every run bit-for-bit reproducible.
///
/// The executor owns tasks as `Box<dyn Task>` created once at registration; `run` must not
/// allocate for the 100 Hz loop to be allocation-free.
pub trait Task {
    /// One run.
    fn run(&mut self, now: Time);
}

impl<F: FnMut(Time)> Task for F {
    fn run(&mut self, now: Time) {
        self(now)
    }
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
