//! The executor: one plan of periodic tasks on the [`hal::Clock`] abstraction
//! (docs/runtime.md).
//!
//! Tasks are registered once with a name, a period, an offset and an [`OverrunPolicy`]; release
//! `k` of a task is at `start + offset + k·period`. Two drivers step the same plan:
//!
//! - **Simulated time** ([`Executor::step_until`]`(t)`): runs every release `≤ t` in order of
//!   release time, ties by registration order, each with its exact release time. Nothing reads a
//!   clock, so a run is bit-for-bit reproducible (what `cotransport run` uses).
//! - **Real time** ([`Executor::run_realtime`], and [`crate::rt::RtDriver`] which runs it on a
//!   SCHED_FIFO thread with locked memory): sleeps until each absolute release (no drift).
//!
//! **One deadline rule** for both: a run's deadline is its task's next release. A run that ends
//! after its deadline is an *overrun*. The next run is for the latest release that has come due
//! by the end of this one: releases missed entirely are skipped and counted, never run in a burst,
//! and the phase is kept. Under simulated time runs take no time, so nothing overruns.
//!
//! **Lifecycle.** [`Task::start`] before the first run; a task's error, a stop, or a task reaching
//! its overrun limit ends the plan: every task's [`Task::stop`] and then [`Task::safe_state`]
//! are called (wheels zeroed), and the executor reports why in [`PlanEnd`].
//!
//! Statistics per task ([`TaskStats`]) are readable through [`TimingHandle`]s, also from inside
//! a task (the 100 Hz task hands [`TimingHandle::loop_timing`] to safety). Dispatching is
//! allocation-free: tasks are `Box<dyn Task>` created at registration.

mod sleeper;
mod stats;
mod task;

pub use sleeper::{JumpSleeper, Sleeper, ThreadSleeper};
pub use stats::{TaskStats, TimingHandle};
pub use task::{OverrunPolicy, Task, TaskError, TaskId, fallible};

use crate::histogram::Histogram;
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
    policy: OverrunPolicy,
    task: Box<dyn Task + 'a>,
    timing: TimingHandle,
    started: bool,
    /// Timing distributions, for the tasks a real-time driver reports on.
    histograms: Option<Box<TaskHistograms>>,
}

/// The timing distributions of one task under real time (allocated when asked for, once).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskHistograms {
    /// Start minus release time.
    pub wake_latency: Histogram,
    /// |start-to-start interval − period| between consecutive runs (a run after a skipped
    /// release does not count: that interval is not a period).
    pub period_jitter: Histogram,
    /// Run time.
    pub execution: Histogram,
    previous_start: Option<(Time, Time)>,
}

/// Why a plan ended.
#[derive(Debug)]
pub enum PlanEnd {
    /// The driver's stop predicate said so.
    Stopped,
    /// No task is registered.
    NoTasks,
    /// A task ended the plan (finished, a standstill, a failure), in `start` or in `run`.
    Task {
        /// The task's name.
        task: &'static str,
        /// What it returned.
        error: TaskError,
    },
    /// A task with [`OverrunPolicy::Limit`] overran that many times in a row.
    OverrunLimit {
        /// The task's name.
        task: &'static str,
        /// Overruns in a row.
        consecutive: u32,
    },
}

impl PlanEnd {
    /// True for the ends that are not failures: a stop, or a task that finished its work.
    pub fn is_normal(&self) -> bool {
        matches!(
            self,
            PlanEnd::Stopped
                | PlanEnd::Task {
                    error: TaskError::Finished(_),
                    ..
                }
        )
    }
}

/// The old name of [`PlanEnd`].
pub type RunEnd = PlanEnd;

/// A plan of periodic tasks.
pub struct Executor<'a> {
    start: Time,
    tasks: Vec<Entry<'a>>,
    /// Set once the plan has ended; every later step returns without running anything.
    ended: bool,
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
            ended: false,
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
            policy: OverrunPolicy::Tolerate,
            task: Box::new(task),
            timing: TimingHandle::new(),
            started: false,
            histograms: None,
        });
        Ok(TaskId(self.tasks.len() - 1))
    }

    /// Registers a task made by `make` from its own timing handle (a task that reads its own
    /// lateness and overruns, as the 100 Hz loop does for safety's watchdog).
    pub fn add_with_timing<T: Task + 'a>(
        &mut self,
        name: &'static str,
        period: Duration,
        offset: Duration,
        make: impl FnOnce(TimingHandle) -> T,
    ) -> Result<TaskId, ExecutorError> {
        let timing = TimingHandle::new();
        let task = make(timing.clone());
        let id = self.add_with_offset(name, period, offset, task)?;
        self.tasks[id.0].timing = timing;
        Ok(id)
    }

    /// Sets the task's overrun policy (registered tasks [`OverrunPolicy::Tolerate`]).
    pub fn set_overrun_policy(&mut self, id: TaskId, policy: OverrunPolicy) {
        if let Some(e) = self.tasks.get_mut(id.0) {
            e.policy = policy;
        }
    }

    /// The plan as registered: name, period, offset of the next release from the start, policy
    /// (for the plan's diagram in docs and logs).
    pub fn plan(&self) -> impl Iterator<Item = (&'static str, Duration, OverrunPolicy)> + '_ {
        self.tasks
            .iter()
            .map(|e| (e.name, Duration::from_nanos(e.period_ns), e.policy))
    }

    /// Starts recording the task's timing distributions (allocates them here, never later).
    pub fn record_histograms(&mut self, id: TaskId) {
        if let Some(e) = self.tasks.get_mut(id.0) {
            e.histograms.get_or_insert_with(|| {
                Box::new(TaskHistograms {
                    wake_latency: Histogram::new(),
                    period_jitter: Histogram::new(),
                    execution: Histogram::new(),
                    previous_start: None,
                })
            });
        }
    }

    /// The task's timing distributions, if recorded.
    pub fn histograms(&self, id: TaskId) -> Option<&TaskHistograms> {
        self.tasks.get(id.0)?.histograms.as_deref()
    }

    /// True once the plan has ended (an error, an overrun limit or [`Executor::stop`]).
    pub fn has_ended(&self) -> bool {
        self.ended
    }

    /// Ends the plan at `now`: every task's `stop`, then every task's `safe_state`. Idempotent.
    pub fn stop(&mut self, now: Time) {
        if self.ended {
            return;
        }
        self.ended = true;
        for e in &mut self.tasks {
            e.task.stop(now);
        }
        for e in &mut self.tasks {
            e.task.safe_state();
        }
    }

    /// Calls `start` on the task if it has not been started; an error ends the plan.
    fn ensure_started(&mut self, i: usize, now: Time) -> Result<(), PlanEnd> {
        let e = &mut self.tasks[i];
        if e.started {
            return Ok(());
        }
        e.started = true;
        match e.task.start(now) {
            Ok(()) => Ok(()),
            Err(error) => {
                let task = e.name;
                self.stop(now);
                Err(PlanEnd::Task { task, error })
            }
        }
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
    /// release time. Returns the number of runs, or why the plan ended (then every task has been
    /// stopped and put in its safe state; later calls run nothing and return `Ok(0)`).
    pub fn step_until(&mut self, t: Time) -> Result<usize, PlanEnd> {
        let mut n = 0;
        while !self.ended {
            let Some(i) = self.earliest() else { break };
            let release = self.tasks[i].next_release;
            if release > t {
                break;
            }
            self.ensure_started(i, release)?;
            // Runs take no time here: start and end at the release.
            self.run_one(i, release, release, |_| release)?;
            n += 1;
        }
        Ok(n)
    }

    /// Real time: repeatedly sleeps until the earliest release and runs that task, until
    /// `stop(now)` returns true (checked before sleeping and again right before each run, so
    /// `|now| now >= end` runs nothing released at or after `end`) or the plan ends. See the
    /// module doc for the deadline rule. On any end every task is stopped and put in its safe
    /// state.
    pub fn run_realtime<C, S>(
        &mut self,
        clock: &C,
        sleeper: &mut S,
        mut stop: impl FnMut(Time) -> bool,
    ) -> PlanEnd
    where
        C: Clock + ?Sized,
        S: Sleeper<C> + ?Sized,
    {
        let end = loop {
            if self.ended {
                break PlanEnd::Stopped;
            }
            let Some(i) = self.earliest() else {
                break PlanEnd::NoTasks;
            };
            let release = self.tasks[i].next_release;
            if stop(clock.now()) {
                break PlanEnd::Stopped;
            }
            if clock.now() < release {
                sleeper.sleep_until(clock, release);
            }
            let started = clock.now();
            // Checked again after sleeping, so that a time limit excludes runs released at it.
            if stop(started) {
                break PlanEnd::Stopped;
            }
            if let Err(e) = self.ensure_started(i, started) {
                return e;
            }
            if let Err(e) = self.run_one(i, release, started, |_| clock.now()) {
                return e;
            }
        };
        self.stop(clock.now());
        end
    }

    /// Runs task `i`'s release (started at `started`; `now` reads the time after the run), then
    /// schedules its next release by the deadline rule.
    fn run_one(
        &mut self,
        i: usize,
        release: Time,
        started: Time,
        now: impl Fn(()) -> Time,
    ) -> Result<(), PlanEnd> {
        let e = &mut self.tasks[i];
        let p = e.period_ns;
        e.timing.record_start(
            release,
            started.as_nanos().saturating_sub(release.as_nanos()),
        );
        let result = e.task.run(release);
        let finished = now(());
        let ran_for = finished.as_nanos().saturating_sub(release.as_nanos());
        // The deadline is the next release; `due` releases (this one included) have come due
        // by the end of the run, and the next run is for the latest of them.
        let due = (ran_for / p).max(1);
        let overrun = ran_for > p;
        let consecutive = e.timing.record_end(
            finished.as_nanos().saturating_sub(started.as_nanos()),
            overrun,
            due - 1,
        );
        if overrun {
            tracing::debug!(task = e.name, late_ns = ran_for - p, "task overrun");
        }
        if let Some(h) = e.histograms.as_deref_mut() {
            h.wake_latency
                .record(started.as_nanos().saturating_sub(release.as_nanos()));
            h.execution
                .record(finished.as_nanos().saturating_sub(started.as_nanos()));
            if let Some((prev_release, prev_start)) = h.previous_start
                && release.as_nanos().saturating_sub(prev_release.as_nanos()) == p
            {
                let interval = started.as_nanos().saturating_sub(prev_start.as_nanos());
                h.period_jitter.record(interval.abs_diff(p));
            }
            h.previous_start = Some((release, started));
        }
        e.next_release = Time::from_nanos(release.as_nanos().saturating_add(p.saturating_mul(due)));
        let (name, policy) = (e.name, e.policy);
        if let Err(error) = result {
            self.stop(finished);
            return Err(PlanEnd::Task { task: name, error });
        }
        if let OverrunPolicy::Limit(limit) = policy
            && consecutive >= limit
        {
            tracing::warn!(task = name, consecutive, "overrun limit: the plan stops");
            self.stop(finished);
            return Err(PlanEnd::OverrunLimit {
                task: name,
                consecutive,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
