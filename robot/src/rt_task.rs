//! The hardware robot's 100 Hz task (the `Control(i)` slot of the team's plan,
//! [`runtime::plan`]) with its overrun policy and its safe state on every way out of the loop:
//! a requested stop, SIGINT/SIGTERM, a task error, the overrun limit, a panic in the loop's
//! thread (the task is dropped while the panic unwinds) or in the robot's other threads. The
//! safe state ([`RobotNode::enter_safe_state`]) zeroes the wheels, latches the typed reason,
//! sends the robot's last status and logs the cause; [`ExitRecord`] keeps what it did for the
//! caller, which may be on another thread and may be reading it after a panic.

use control::robot::{Assignment, TickReport};
use crossbeam::queue::ArrayQueue;
use hal::{Clock, RobotHal};
use runtime::executor::{Executor, ExecutorError, Task, TaskError, TaskId, TimingHandle};
use runtime::lcm::stop_requested;
use runtime::nodes::robot::RobotNode;
use runtime::plan::{Role, TaskSpec};
use runtime::rt::Tick;
use safety::{ExternalSource, LoopFailure, StandstillReason};
use std::ops::ControlFlow;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Why the hardware loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitCause {
    /// Its stop flag was set or its tick budget (`--seconds`) spent.
    Requested,
    /// SIGINT or SIGTERM.
    Signal,
    /// A run of the task returned an error.
    TaskError,
    /// The plan's overrun policy ([`runtime::executor::OverrunPolicy::Limit`]) ended it.
    OverrunLimit {
        /// Overruns in a row.
        consecutive: u32,
    },
    /// A thread of the robot panicked.
    Panic {
        /// Which: the loop's own, or the side thread or the bridge pump the loop saw die.
        thread: &'static str,
    },
    /// The plan was ended by its driver (`Executor::stop`), or dropped without ending (its
    /// driver failed between runs): neither this task nor its overrun limit ended it.
    Driver,
}

impl std::fmt::Display for ExitCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Requested => f.write_str("stop requested"),
            Self::Signal => f.write_str("SIGINT/SIGTERM"),
            Self::TaskError => f.write_str("task error"),
            Self::OverrunLimit { consecutive } => {
                write!(f, "overrun limit ({consecutive} overruns in a row)")
            }
            Self::Panic { thread } => write!(f, "panic in {thread}"),
            Self::Driver => f.write_str("plan ended by its driver"),
        }
    }
}

/// What the safe state did when the loop ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopExit {
    /// Why the loop ended.
    pub cause: ExitCause,
    /// The standstill latched and sent to the team.
    pub reason: StandstillReason,
    /// When the cause was seen (the loop's clock).
    pub at: hal::Time,
    /// When the zero wheel command had been sent (the loop's clock).
    pub stopped_at: hal::Time,
    /// False when the motors refused the zero command (then the drive's own timeout stops
    /// the wheels: `hal::can::protocol::DRIVE_TIMEOUT_S` on CAN).
    pub motors_stopped: bool,
}

/// Where the safe state records the loop's exit, once; readable from any thread.
#[derive(Debug, Default)]
pub struct ExitRecord(OnceLock<LoopExit>);

impl ExitRecord {
    /// Nothing recorded yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The exit, once the safe state has run.
    pub fn get(&self) -> Option<&LoopExit> {
        self.0.get()
    }
}

/// A fault injected before a run of the task, given the run's index (for testing the exit
/// paths): an error ends the loop as a task error, a panic unwinds the loop's thread, a hook
/// that takes long makes the runs overrun.
pub type FaultHook<'a> = &'a mut (dyn FnMut(u64) -> Result<(), TaskError> + Send);

/// One release of a robot node's real-time loop, as [`crate::run_node_rt`] runs it (public so
/// that its allocation-freedom can be tested on a thread of the test's choosing).
pub struct NodeRtBody<'a, H, C> {
    /// The node.
    pub node: &'a mut RobotNode<H>,
    /// Assignments built by the side thread, taken every release.
    pub assignments: &'a ArrayQueue<Assignment>,
    /// Tick reports with a mode change or a standstill, for the side thread to log.
    pub events: &'a ArrayQueue<TickReport>,
    /// Reports `events` had no room for.
    pub events_dropped: &'a AtomicU64,
    /// The node's clock.
    pub clock: &'a C,
    /// Stop after this many releases.
    pub ticks: Option<u64>,
    /// Stop when set.
    pub stop: &'a AtomicBool,
}

impl<H: RobotHal, C: Clock> NodeRtBody<'_, H, C> {
    /// The loop's timing to safety, queued assignments to the controller, one node tick;
    /// `Break` with the cause at SIGINT/SIGTERM, `stop` or the tick budget (then nothing is
    /// ticked).
    pub fn tick(&mut self, tick: &Tick) -> ControlFlow<ExitCause> {
        if stop_requested() {
            return ControlFlow::Break(ExitCause::Signal);
        }
        if self.stop.load(Ordering::Relaxed) || self.ticks.is_some_and(|t| tick.index >= t) {
            return ControlFlow::Break(ExitCause::Requested);
        }
        self.node.ctrl.set_loop_timing(tick.loop_timing());
        let now = self.clock.now();
        while let Some(a) = self.assignments.pop() {
            self.node.ctrl.assign(a);
        }
        let rep = self.node.tick(now);
        if (rep.transition.is_some() || rep.standstill.is_some()) && self.events.push(rep).is_err()
        {
            self.events_dropped.fetch_add(1, Ordering::Relaxed);
        }
        ControlFlow::Continue(())
    }
}

/// The robot's other threads, watched by the loop: set when one of them panicked.
#[derive(Debug, Default)]
pub struct ThreadWatch {
    /// The side thread (assignments, logging, the approach MPC, the logic replica).
    pub side: AtomicBool,
    /// The bridge's pump.
    pub pump: AtomicBool,
}

impl ThreadWatch {
    fn failed(&self) -> Option<&'static str> {
        if self.side.load(Ordering::Relaxed) {
            Some("the side thread")
        } else if self.pump.load(Ordering::Relaxed) {
            Some("the bridge pump")
        } else {
            None
        }
    }
}

/// The `Control(i)` task on hardware: [`NodeRtBody`] per release, the safe state however the
/// plan ends.
struct RobotRtTask<'a, H: RobotHal, C: Clock> {
    body: NodeRtBody<'a, H, C>,
    timing: TimingHandle,
    index: u64,
    exit: &'a ExitRecord,
    threads: &'a ThreadWatch,
    fault: Option<FaultHook<'a>>,
    /// The overrun limit of the task's policy.
    limit: Option<u32>,
    /// The cause the task itself saw, and when.
    ended: Option<(ExitCause, StandstillReason, hal::Time)>,
    safe: bool,
}

impl<H: RobotHal, C: Clock> RobotRtTask<'_, H, C> {
    fn end(&mut self, cause: ExitCause, reason: StandstillReason) {
        self.ended = Some((cause, reason, self.body.clock.now()));
    }

    /// Zeroes the wheels first, then records and logs why (once). `fallback` is the cause
    /// when the task did not see one itself: a panic unwinding, or (`Driver`) an end the
    /// executor or its driver decided — the overrun limit, when the runs in a row say so.
    fn enter_safe_state(&mut self, fallback: ExitCause) {
        if self.safe {
            return;
        }
        self.safe = true;
        let now = self.body.clock.now();
        let (cause, reason, at) = self.ended.unwrap_or_else(|| {
            let s = self.timing.snapshot();
            let overrun = StandstillReason::Overrun {
                consecutive: s.consecutive_overruns,
                lateness_s: s.last_lateness.as_secs_f64(),
            };
            match self.limit {
                Some(limit) if s.consecutive_overruns >= limit && fallback == ExitCause::Driver => {
                    (
                        ExitCause::OverrunLimit {
                            consecutive: s.consecutive_overruns,
                        },
                        overrun,
                        now,
                    )
                }
                _ => (fallback, reason_of(fallback), now),
            }
        });
        let stopped = self.body.node.enter_safe_state(reason, now);
        let stopped_at = self.body.clock.now();
        let robot = self.body.node.index;
        match &stopped {
            Ok(()) => tracing::error!(
                robot,
                %cause,
                %reason,
                "the real-time loop ended: wheels commanded to zero, standstill sent to the team"
            ),
            Err(e) => tracing::error!(
                robot,
                %cause,
                %reason,
                error = %e,
                "the real-time loop ended and the zero wheel command FAILED: the drive's own timeout must stop the wheels"
            ),
        }
        let _ = self.exit.0.set(LoopExit {
            cause,
            reason,
            at,
            stopped_at,
            motors_stopped: stopped.is_ok(),
        });
    }
}

/// The reason latched for a cause the safety monitor did not decide.
fn reason_of(cause: ExitCause) -> StandstillReason {
    match cause {
        ExitCause::Requested | ExitCause::Signal => {
            StandstillReason::External(ExternalSource::Operator)
        }
        ExitCause::OverrunLimit { consecutive } => StandstillReason::Overrun {
            consecutive,
            lateness_s: f64::NAN,
        },
        ExitCause::TaskError | ExitCause::Driver => StandstillReason::LoopFailed {
            failure: LoopFailure::TaskError,
        },
        ExitCause::Panic { .. } => StandstillReason::LoopFailed {
            failure: LoopFailure::Panic,
        },
    }
}

impl<H: RobotHal, C: Clock> Task for RobotRtTask<'_, H, C> {
    fn run(&mut self, now: hal::Time) -> Result<(), TaskError> {
        let s = self.timing.snapshot();
        let tick = Tick {
            index: self.index,
            deadline_ns: now.as_nanos(),
            lateness_ns: u64::try_from(s.last_lateness.as_nanos()).unwrap_or(u64::MAX),
            overruns: s.overruns,
            consecutive_overruns: s.consecutive_overruns,
        };
        self.index += 1;
        if let Some(thread) = self.threads.failed() {
            let cause = ExitCause::Panic { thread };
            self.end(cause, reason_of(cause));
            return Err(TaskError::Finished("a thread of the robot panicked"));
        }
        if let Some(fault) = self.fault.as_mut()
            && let Err(e) = fault(tick.index)
        {
            let reason = match &e {
                TaskError::Standstill(r) => *r,
                _ => reason_of(ExitCause::TaskError),
            };
            self.end(ExitCause::TaskError, reason);
            return Err(e);
        }
        match self.body.tick(&tick) {
            ControlFlow::Continue(()) => Ok(()),
            ControlFlow::Break(cause) => {
                self.end(cause, reason_of(cause));
                Err(TaskError::Finished("the robot's loop"))
            }
        }
    }

    fn safe_state(&mut self) {
        // An end the task did not see itself is the executor's: the overrun limit.
        self.enter_safe_state(ExitCause::Driver);
    }
}

impl<H: RobotHal, C: Clock> Drop for RobotRtTask<'_, H, C> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.enter_safe_state(ExitCause::Panic {
                thread: "the real-time loop",
            });
        } else {
            self.enter_safe_state(ExitCause::Driver);
        }
    }
}

/// What the robot's task is bound with besides its body.
pub struct RobotTaskIo<'a> {
    /// Where the safe state records the exit.
    pub exit: &'a ExitRecord,
    /// The robot's other threads.
    pub threads: &'a ThreadWatch,
    /// A fault to inject before each run (`None` in service).
    pub fault: Option<FaultHook<'a>>,
}

/// Registers robot `body.node`'s 100 Hz task on `plan` as the team plan's `spec` (a
/// `Control(i)` entry: its period, offset and overrun policy) with the robot's safe state on
/// every end of the plan; returns its id (the hard-deadline task whose timing the real-time
/// driver reports).
pub fn add_robot_task<'a, H, C>(
    plan: &mut Executor<'a>,
    spec: &TaskSpec,
    body: NodeRtBody<'a, H, C>,
    io: RobotTaskIo<'a>,
) -> Result<TaskId, ExecutorError>
where
    H: RobotHal + 'a,
    C: Clock + 'a,
{
    debug_assert!(matches!(spec.role, Role::Control(_)));
    let limit = match spec.policy {
        runtime::executor::OverrunPolicy::Limit(n) => Some(n),
        runtime::executor::OverrunPolicy::Tolerate => None,
    };
    let id = plan.add_with_timing(spec.role.name(), spec.period, spec.offset, |timing| {
        RobotRtTask {
            body,
            timing,
            index: 0,
            exit: io.exit,
            threads: io.threads,
            fault: io.fault,
            limit,
            ended: None,
            safe: false,
        }
    })?;
    plan.set_overrun_policy(id, spec.policy);
    Ok(id)
}
