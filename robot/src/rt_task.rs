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
use runtime::executor::{Executor, ExecutorError, TaskError, TaskId};
use runtime::lcm::stop_requested;
use runtime::nodes::robot::RobotNode;
use runtime::nodes::robot_task::{
    ControlTask, LogicQueue, PlanEndTiming, TickHooks, always_live, register_control,
};
use runtime::plan::TaskSpec;
use runtime::rt::Tick;
use safety::{ExternalSource, LoopFailure, StandstillReason};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Why the hardware loop ended.
#[derive(Debug, Clone, Copy, PartialEq)]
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
    /// The robot's own fault latched a standstill (`runtime::nodes::robot::is_own_fault`: its
    /// drive refused a command or stopped answering, its loop ran late, its load cell or its
    /// own tracking failed): the robot leaves the team
    /// ([`RobotNode::set_leave_on_own_fault`]).
    OwnFault {
        /// What the safety monitor latched.
        reason: StandstillReason,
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
            Self::OwnFault { reason } => write!(f, "own fault ({})", reason.name()),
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
    /// The control logic replica's wrench and verdict, queued by the side thread (`None`: the
    /// wrench comes over the bus only).
    pub logic: Option<&'a LogicQueue>,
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

/// What the hardware loop adds around the `Control(i)` tick ([`TickHooks`] of the one robot
/// task, [`runtime::nodes::robot_task`]): the loop's timing to safety, the side thread's
/// assignments and the logic's commands in, the events out, and the exit paths with their
/// causes.
pub struct RtHooks<'a, C: Clock> {
    assignments: &'a ArrayQueue<Assignment>,
    logic: Option<&'a LogicQueue>,
    events: &'a ArrayQueue<TickReport>,
    events_dropped: &'a AtomicU64,
    clock: &'a C,
    ticks: Option<u64>,
    stop: &'a AtomicBool,
    exit: &'a ExitRecord,
    threads: &'a ThreadWatch,
    fault: Option<FaultHook<'a>>,
    /// The cause the task itself saw, and when.
    ended: Option<(ExitCause, StandstillReason, hal::Time)>,
    safe: bool,
}

impl<'a, C: Clock> RtHooks<'a, C> {
    /// The hooks of `body` (whose node goes to the task) with `io`.
    pub fn new<H>(body: NodeRtBody<'a, H, C>, io: RobotTaskIo<'a>) -> (&'a mut RobotNode<H>, Self) {
        let NodeRtBody {
            node,
            assignments,
            logic,
            events,
            events_dropped,
            clock,
            ticks,
            stop,
        } = body;
        (
            node,
            Self {
                assignments,
                logic,
                events,
                events_dropped,
                clock,
                ticks,
                stop,
                exit: io.exit,
                threads: io.threads,
                fault: io.fault,
                ended: None,
                safe: false,
            },
        )
    }

    fn end(&mut self, cause: ExitCause, reason: StandstillReason) {
        self.ended = Some((cause, reason, self.clock.now()));
    }

    /// Zeroes the wheels first, then records and logs why (once). `fallback` is the cause
    /// when the task did not see one itself: a panic unwinding, or (`Driver`) an end the
    /// executor or its driver decided — the overrun limit, when the runs in a row say so.
    fn enter_safe_state<H: RobotHal>(
        &mut self,
        node: &mut RobotNode<H>,
        end: &PlanEndTiming,
        fallback: ExitCause,
    ) {
        if self.safe {
            return;
        }
        self.safe = true;
        let now = self.clock.now();
        let (cause, reason, at) = self.ended.unwrap_or_else(|| {
            let s = end.stats;
            if fallback == ExitCause::Driver && end.overrun_limit_reached() {
                (
                    ExitCause::OverrunLimit {
                        consecutive: s.consecutive_overruns,
                    },
                    StandstillReason::Overrun {
                        consecutive: s.consecutive_overruns,
                        lateness_s: s.last_lateness.as_secs_f64(),
                    },
                    now,
                )
            } else {
                (fallback, reason_of(fallback), now)
            }
        });
        let stopped = node.enter_safe_state(reason, now);
        let stopped_at = self.clock.now();
        let robot = node.index;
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
        ExitCause::OwnFault { reason } => reason,
        ExitCause::TaskError | ExitCause::Driver => StandstillReason::LoopFailed {
            failure: LoopFailure::TaskError,
        },
        ExitCause::Panic { .. } => StandstillReason::LoopFailed {
            failure: LoopFailure::Panic,
        },
    }
}

impl<H: RobotHal, C: Clock> TickHooks<H> for RtHooks<'_, C> {
    /// The exit checks (an own fault seen by the last run, a dead thread, an injected fault,
    /// SIGINT/SIGTERM, the stop flag, the tick budget), then the loop's timing to safety and
    /// the queued inputs; the node ticks on the clock's time.
    fn before(
        &mut self,
        node: &mut RobotNode<H>,
        tick: &Tick,
        _release: hal::Time,
    ) -> Result<Option<hal::Time>, TaskError> {
        // The last run latched a fault of the robot's own: the loop ends now, in its safe state.
        if self.ended.is_some() {
            return Err(TaskError::Finished(
                "the robot's own fault latched a standstill",
            ));
        }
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
        let cause = if stop_requested() {
            Some(ExitCause::Signal)
        } else if self.stop.load(Ordering::Relaxed) || self.ticks.is_some_and(|t| tick.index >= t) {
            Some(ExitCause::Requested)
        } else {
            None
        };
        if let Some(cause) = cause {
            self.end(cause, reason_of(cause));
            return Err(TaskError::Finished("the robot's loop"));
        }
        node.ctrl.set_loop_timing(tick.loop_timing());
        let now = self.clock.now();
        while let Some(a) = self.assignments.pop() {
            node.ctrl.assign(a);
        }
        if let Some(q) = self.logic {
            q.apply(node);
        }
        Ok(Some(now))
    }

    fn after(&mut self, node: &mut RobotNode<H>, rep: &TickReport, _now: hal::Time) {
        if let Some(ev) = &rep.standstill
            && node.leaves_on_own_fault()
            && runtime::nodes::robot::is_own_fault(&ev.reason)
        {
            self.ended = Some((ExitCause::OwnFault { reason: ev.reason }, ev.reason, ev.at));
        }
        if (rep.transition.is_some() || rep.standstill.is_some()) && self.events.push(*rep).is_err()
        {
            self.events_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn safe_state(&mut self, node: &mut RobotNode<H>, end: &PlanEndTiming) {
        // An end the task did not see itself is the executor's: the overrun limit.
        self.enter_safe_state(node, end, ExitCause::Driver);
    }

    const GUARDS_DROP: bool = true;

    fn dropped(&mut self, node: &mut RobotNode<H>, end: &PlanEndTiming, panicking: bool) {
        let cause = if panicking {
            ExitCause::Panic {
                thread: "the real-time loop",
            }
        } else {
            ExitCause::Driver
        };
        self.enter_safe_state(node, end, cause);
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
/// every end of the plan — the one robot task ([`ControlTask`]) with the hardware loop's hooks
/// ([`RtHooks`]); returns its id (the hard-deadline task whose timing the real-time driver
/// reports). [`crate::run_node_rt`] binds the whole slice ([`runtime::nodes::robot_task::bind_robot`]);
/// this registers the control task alone, for tests of its releases.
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
    let (node, hooks) = RtHooks::new(body, io);
    register_control(
        plan,
        spec,
        ControlTask::new(node, hooks, always_live as fn() -> bool),
    )
}
