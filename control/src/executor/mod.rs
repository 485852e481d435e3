//! Fixed-rate task executor on the [`hal::Clock`] abstraction (docs/architecture.md §5).
//!
//! Tasks are registered once with a period and an offset; release `k` of a task is at
//! `start + offset + k·period`. Two ways to drive them:
//!
//! - **Simulated time**: [`Executor::step_until`]`(t)` runs every release `≤ t` in order of release
//!   time, ties by registration order, each with its exact release time. Nothing reads a clock, so
//!   a run is bit-for-bit reproducible. The simulator can use [`Executor::next_release`] to stop
//!   its own clock exactly at releases.
//! - **Real time**: [`Executor::run_realtime`] sleeps until each absolute release (no drift),
//!   measures the start lateness, and counts an *overrun* when a run starts after its deadline
//!   (its next release). Releases missed entirely are skipped, not run in a burst; the phase is
//!   kept. Statistics per task ([`TaskStats`]) are readable through [`TimingHandle`]s, also from
//!   inside a task (the 100 Hz task hands [`TimingHandle::loop_timing`] to safety).
//!
//! Dispatching is allocation-free: tasks are `Box<dyn Task>` created at registration.

mod sleeper;
mod stats;
mod task;

pub use sleeper::{JumpSleeper, Sleeper, ThreadSleeper};
pub use stats::{TaskStats, TimingHandle};
pub use task::{Task, TaskId};

use hal::{Clock, Time, time::duration_nanos};
use std::time::Duration;
use thiserror::Error;

/// A task could not be registered.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ExecutorError {
    /// The period was zero.
    #[error("task {name:?}: period must be > 0")]
    ZeroPeriod {
        /// The task's name.
        name: &'static str,
    },
}

struct Entry<'a> {
    name: &'static str,
    period_ns: u64,
    next_release: Time,
    task: Box<dyn Task + 'a>,
    timing: TimingHandle,
}

/// Why [`Executor::run_realtime`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd {
    /// The stop predicate said so.
    Stopped,
    /// No task is registered.
    NoTasks,
}

/// A set of periodic tasks.
pub struct Executor<'a> {
    start: Time,
    tasks: Vec<Entry<'a>>,
}

impl std::fmt::Debug for Executor<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut l = f.debug_list();
        for e in &self.tasks {
            l.entry(&(e.name, Duration::from_nanos(e.period_ns), e.next_release));
        }
        l.finish()
    }
}

impl<'a> Executor<'a> {
    /// An empty executor whose releases count from `start`.
    pub fn new(start: Time) -> Self {
        Self {
            start,
            tasks: Vec::new(),
        }
    }

    /// Registers a task released every `period`, first at `start`.
    pub fn add(
        &mut self,
        name: &'static str,
        period: Duration,
        task: impl Task + 'a,
    ) -> Result<TaskId, ExecutorError> {
        self.add_with_offset(name, period, Duration::ZERO, task)
    }

    /// Registers a task released every `period`, first at `start + offset` (offsets spread the
    /// load of tasks with common multiples of their periods).
    pub fn add_with_offset(
        &mut self,
        name: &'static str,
        period: Duration,
        offset: Duration,
        task: impl Task + 'a,
    ) -> Result<TaskId, ExecutorError> {
        self.add_starting_at(name, period, self.start + offset, task)
    }

    /// Registers a task whose first release is at the absolute time `first` (for tasks added
    /// while running: releases before `first` are never run, no catch-up burst).
    pub fn add_starting_at(
        &mut self,
        name: &'static str,
        period: Duration,
        first: Time,
        task: impl Task + 'a,
    ) -> Result<TaskId, ExecutorError> {
        let period_ns = duration_nanos(period);
        if period_ns == 0 {
            return Err(ExecutorError::ZeroPeriod { name });
        }
        self.tasks.push(Entry {
            name,
            period_ns,
            next_release: first,
            task: Box::new(task),
            timing: TimingHandle::new(),
        });
        Ok(TaskId(self.tasks.len() - 1))
    }

    /// Number of tasks.
    pub fn len(&self) -> usize {
        self.tasks.len()
    }

    /// True when no task is registered.
    pub fn is_empty(&self) -> bool {
        self.tasks.is_empty()
    }

    /// The task's name, `None` for an id from another executor.
    pub fn name(&self, id: TaskId) -> Option<&'static str> {
        self.tasks.get(id.0).map(|e| e.name)
    }

    /// The task's statistics.
    pub fn stats(&self, id: TaskId) -> Option<TaskStats> {
        self.tasks.get(id.0).map(|e| e.timing.snapshot())
    }

    /// A shared read handle on the task's statistics (hand it to the task itself or a monitor).
    pub fn timing_handle(&self, id: TaskId) -> Option<TimingHandle> {
        self.tasks.get(id.0).map(|e| e.timing.clone())
    }

    /// Statistics of all tasks, in registration order, with their names.
    pub fn report(&self) -> impl Iterator<Item = (&'static str, TaskStats)> + '_ {
        self.tasks.iter().map(|e| (e.name, e.timing.snapshot()))
    }

    /// The earliest pending release.
    pub fn next_release(&self) -> Option<Time> {
        self.tasks.iter().map(|e| e.next_release).min()
    }

    /// Index of the earliest pending release, ties by registration order.
    fn earliest(&self) -> Option<usize> {
        let mut best: Option<usize> = None;
        for (i, e) in self.tasks.iter().enumerate() {
            // Strict `<` keeps the earlier-registered task on ties.
            if best.is_none_or(|b| e.next_release < self.tasks[b].next_release) {
                best = Some(i);
            }
        }
        best
    }

    /// Simulated time: runs every release `≤ t` in (release, registration) order, each with its
    /// release time. Returns the number of runs. Tasks never count as late here.
    pub fn step_until(&mut self, t: Time) -> usize {
        let mut n = 0;
        while let Some(i) = self.earliest() {
            let e = &mut self.tasks[i];
            let release = e.next_release;
            if release > t {
                break;
            }
            e.timing.record_start(release, 0, false, 0);
            e.task.run(release);
            e.timing.record_end(0);
            e.next_release = Time::from_nanos(release.as_nanos().saturating_add(e.period_ns));
            n += 1;
        }
        n
    }

    /// Real time: repeatedly sleeps until the earliest release and runs that task, until
    /// `stop(now)` returns true (checked before sleeping and again right before each run, so
    /// `|now| now >= end` runs nothing released at or after `end`). See the module doc for the
    /// overrun rule.
    pub fn run_realtime<C, S>(
        &mut self,
        clock: &C,
        sleeper: &mut S,
        mut stop: impl FnMut(Time) -> bool,
    ) -> RunEnd
    where
        C: Clock + ?Sized,
        S: Sleeper<C> + ?Sized,
    {
        loop {
            let Some(i) = self.earliest() else {
                return RunEnd::NoTasks;
            };
            let release = self.tasks[i].next_release;
            if stop(clock.now()) {
                return RunEnd::Stopped;
            }
            if clock.now() < release {
                sleeper.sleep_until(clock, release);
            }
            let started = clock.now();
            // Checked again after sleeping, so that a time limit excludes runs released at it.
            if stop(started) {
                return RunEnd::Stopped;
            }
            self.run_one(i, release, started, clock);
        }
    }

    /// Runs task `i`'s release at real time `started`, then schedules its next release.
    fn run_one<C: Clock + ?Sized>(&mut self, i: usize, release: Time, started: Time, clock: &C) {
        let e = &mut self.tasks[i];
        let p = e.period_ns;
        let lateness = started.as_nanos().saturating_sub(release.as_nanos());
        // Releases that came due while this one waited are skipped (keeping the phase); starting
        // at or after the deadline (the next release) is an overrun.
        let behind = lateness / p;
        let overrun = behind > 0;
        if overrun {
            tracing::debug!(task = e.name, lateness_ns = lateness, "task overrun");
        }
        e.timing.record_start(release, lateness, overrun, behind);
        e.task.run(release);
        let finished = clock.now();
        e.timing
            .record_end(finished.as_nanos().saturating_sub(started.as_nanos()));
        let next = release
            .as_nanos()
            .saturating_add(p.saturating_mul(behind.saturating_add(1)));
        e.next_release = Time::from_nanos(next);
    }
}

#[cfg(test)]
mod tests;
