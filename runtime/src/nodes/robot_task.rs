//! One robot's slice of the team's plan, bound in one place for every front end: the in-process
//! simulation (`cotransport run`), the robot process on a simulated robot over LCM
//! (`cotransport launch`) and the robot process on hardware (`cotransport-robot --hal can|rpi`).
//!
//! [`bind_robot`] takes robot i's slice of the [`TaskPlan`] (its `Control`, `Approach` and
//! `Logic` entries, with their periods, offsets and overrun policies) and builds its tasks: the
//! 100 Hz [`ControlTask`] with the robot's safe state, the approach MPC on the controller's
//! link, and the control logic replica whose wrench and verdict go straight to its own robot.
//! What differs between the front ends is only what surrounds the node's tick ([`TickHooks`]:
//! the run log, the assignment inbox, the hardware loop's exit paths), where the logic's
//! output reaches the robot ([`RobotInbox`]: the node itself on one thread, a lock-free queue
//! into the real-time loop) and on which executor each task runs ([`BoundRobot`]).

mod logic_output;

pub use logic_output::{LogicCommand, LogicQueue, LogicReplica, LogicSlot, RobotInbox};

use super::logic::LogicNode;
use super::robot::RobotNode;
use crate::executor::{Executor, ExecutorError, OverrunPolicy, Task, TaskError, TaskId};
use crate::executor::{TaskStats, TimingHandle};
use crate::plan::{Process, Role, TaskPlan, TaskSpec};
use crate::rt::Tick;
use control::approach::{ApproachTask, ApproachTaskConfig};
use control::robot::TickReport;
use crossbeam::queue::ArrayQueue;
use geometry::Vec3;
use hal::{RobotHal, Time};
use safety::StandstillReason;
use std::cell::RefCell;

/// Access to the robot node a control task ticks: shared with the front end's other tasks on
/// one thread (`&RefCell`), or owned by the real-time loop's thread (`&mut`).
pub trait NodeCell<H> {
    /// Runs `f` on the node.
    fn with<R>(&mut self, f: impl FnOnce(&mut RobotNode<H>) -> R) -> R;
}

impl<H> NodeCell<H> for &RefCell<RobotNode<H>> {
    fn with<R>(&mut self, f: impl FnOnce(&mut RobotNode<H>) -> R) -> R {
        f(&mut self.borrow_mut())
    }
}

impl<H> NodeCell<H> for &mut RobotNode<H> {
    fn with<R>(&mut self, f: impl FnOnce(&mut RobotNode<H>) -> R) -> R {
        f(self)
    }
}

/// How the control task's plan ended, as far as its own timing tells: for a safe state that
/// must name its cause.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanEndTiming {
    /// The task's timing at the end.
    pub stats: TaskStats,
    /// The overrun limit of the task's policy (`None`: it tolerates overruns).
    pub overrun_limit: Option<u32>,
}

impl PlanEndTiming {
    /// True when the runs in a row that overran reached the task's limit: the executor ended
    /// the plan for it.
    pub fn overrun_limit_reached(&self) -> bool {
        self.overrun_limit
            .is_some_and(|limit| self.stats.consecutive_overruns >= limit)
    }
}

/// What a front end does around robot i's 100 Hz tick. Every method has a default, so a front
/// end says only what it adds.
pub trait TickHooks<H: RobotHal> {
    /// Before the tick, with the release's timing: the time to tick the node at (`Some(now)`,
    /// the release, by default), `None` to skip this release, or an error to end the plan.
    fn before(
        &mut self,
        _node: &mut RobotNode<H>,
        _tick: &Tick,
        now: Time,
    ) -> Result<Option<Time>, TaskError> {
        Ok(Some(now))
    }

    /// After the tick, with its report.
    fn after(&mut self, _node: &mut RobotNode<H>, _report: &TickReport, _now: Time) {}

    /// The robot's safe state when the plan ends, however it ends: by default the motors are
    /// commanded to zero (a refusal is logged; the drive's own timeout is then the stop).
    fn safe_state(&mut self, node: &mut RobotNode<H>, _end: &PlanEndTiming) {
        if let Err(e) = hal::Motors::stop(node.hal_mut()) {
            tracing::error!(robot = node.index, error = %e, "safe state: the motors did not stop");
        }
    }

    /// Whether the task, when dropped while its thread panics, enters the safe state through
    /// [`TickHooks::dropped`] (the hardware loop's guard against a panic in the tick).
    const GUARDS_DROP: bool = false;

    /// Called when the task is dropped if [`TickHooks::GUARDS_DROP`]: `panicking` says whether
    /// the thread unwinds.
    fn dropped(&mut self, _node: &mut RobotNode<H>, _end: &PlanEndTiming, _panicking: bool) {}
}

/// Hooks that add nothing (a bare robot tick with the default safe state).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoHooks;

impl<H: RobotHal> TickHooks<H> for NoHooks {}

/// Any `FnMut(&mut RobotNode, &TickReport)` is the hooks that see each tick's report.
impl<H: RobotHal, F: FnMut(&mut RobotNode<H>, &TickReport)> TickHooks<H> for F {
    fn after(&mut self, node: &mut RobotNode<H>, report: &TickReport, _now: Time) {
        self(node, report)
    }
}

/// Whether the robot is alive (the in-process simulation loses robots: a lost robot's tasks no
/// longer run). Every other front end is always alive: [`always_live`].
pub trait Live: Clone {
    /// True while the robot's tasks run.
    fn live(&self) -> bool;
}

impl<F: Fn() -> bool + Clone> Live for F {
    fn live(&self) -> bool {
        self()
    }
}

/// The liveness of a robot that runs until its process ends.
pub fn always_live() -> bool {
    true
}

/// Robot i's 100 Hz tick as the plan's `Control(i)` task: [`TickHooks::before`], the node's
/// tick, [`TickHooks::after`]; on every end of the plan the robot's safe state.
pub struct ControlTask<H: RobotHal, N: NodeCell<H>, K: TickHooks<H>, G: Live> {
    node: N,
    hooks: K,
    live: G,
    timing: TimingHandle,
    overrun_limit: Option<u32>,
    index: u64,
    _hal: std::marker::PhantomData<fn(H)>,
}

impl<H: RobotHal, N: NodeCell<H>, K: TickHooks<H>, G: Live> ControlTask<H, N, K, G> {
    /// The task of `node` with `hooks`, running while `live`. Its timing handle is the
    /// executor's once registered ([`register_control`]).
    pub fn new(node: N, hooks: K, live: G) -> Self {
        Self {
            node,
            hooks,
            live,
            timing: TimingHandle::new(),
            overrun_limit: None,
            index: 0,
            _hal: std::marker::PhantomData,
        }
    }

    fn end_timing(&self) -> PlanEndTiming {
        PlanEndTiming {
            stats: self.timing.snapshot(),
            overrun_limit: self.overrun_limit,
        }
    }
}

impl<H: RobotHal, N: NodeCell<H>, K: TickHooks<H>, G: Live> Task for ControlTask<H, N, K, G> {
    fn run(&mut self, now: Time) -> Result<(), TaskError> {
        if !self.live.live() {
            return Ok(());
        }
        let s = self.timing.snapshot();
        let tick = Tick {
            index: self.index,
            deadline_ns: now.as_nanos(),
            lateness_ns: u64::try_from(s.last_lateness.as_nanos()).unwrap_or(u64::MAX),
            overruns: s.overruns,
            consecutive_overruns: s.consecutive_overruns,
        };
        self.index += 1;
        let hooks = &mut self.hooks;
        self.node.with(|node| {
            let Some(at) = hooks.before(node, &tick, now)? else {
                return Ok(());
            };
            let report = node.tick(at);
            hooks.after(node, &report, at);
            Ok(())
        })
    }

    fn safe_state(&mut self) {
        let end = self.end_timing();
        let hooks = &mut self.hooks;
        self.node.with(|node| hooks.safe_state(node, &end));
    }
}

impl<H: RobotHal, N: NodeCell<H>, K: TickHooks<H>, G: Live> Drop for ControlTask<H, N, K, G> {
    fn drop(&mut self) {
        if K::GUARDS_DROP {
            let end = self.end_timing();
            let panicking = std::thread::panicking();
            let hooks = &mut self.hooks;
            self.node.with(|node| hooks.dropped(node, &end, panicking));
        }
    }
}

/// Registers `task` as the plan's `spec` (a `Control(i)` entry) on `exec`: its period, offset
/// and overrun policy, the task reading its own timing; returns its id.
pub fn register_control<'a, H, N, K, G>(
    exec: &mut Executor<'a>,
    spec: &TaskSpec,
    mut task: ControlTask<H, N, K, G>,
) -> Result<TaskId, ExecutorError>
where
    H: RobotHal + 'a,
    N: NodeCell<H> + 'a,
    K: TickHooks<H> + 'a,
    G: Live + 'a,
{
    debug_assert!(matches!(spec.role, Role::Control(_)));
    task.overrun_limit = match spec.policy {
        OverrunPolicy::Limit(n) => Some(n),
        OverrunPolicy::Tolerate => None,
    };
    let id = exec.add_with_timing(spec.role.name(), spec.period, spec.offset, |timing| {
        task.timing = timing;
        task
    })?;
    exec.set_overrun_policy(id, spec.policy);
    Ok(id)
}

/// Robot i's approach MPC as the plan's `Approach(i)` task.
pub struct ApproachSlot<G> {
    task: ApproachTask,
    live: G,
}

impl<G: Live> Task for ApproachSlot<G> {
    fn run(&mut self, now: Time) -> Result<(), TaskError> {
        if self.live.live() {
            // An idle or skipped solve is no fault: the controller's own path follower drives
            // while the MPC has no fresh command.
            let _ = self.task.run(now);
        }
        Ok(())
    }
}

/// A robot's background task (off the 100 Hz release: no hard deadline).
pub enum Background<'a, O, G> {
    /// The approach MPC (boxed: its solver's workspace is large beside the logic's slot).
    Approach(Box<ApproachSlot<G>>),
    /// The control logic replica.
    Logic(LogicSlot<'a, O, G>),
}

impl<O: RobotInbox, G: Live> Task for Background<'_, O, G> {
    fn run(&mut self, now: Time) -> Result<(), TaskError> {
        match self {
            Self::Approach(t) => t.run(now),
            Self::Logic(t) => t.run(now),
        }
    }
}

/// What robot i's tasks are built from.
pub struct RobotParts<'a, N, K, O, G> {
    /// The robot.
    pub index: usize,
    /// Its node, as the control task holds it.
    pub node: N,
    /// What its front end does around each tick.
    pub hooks: K,
    /// Its replica of the control logic.
    pub logic: &'a RefCell<dyn LogicReplica + 'a>,
    /// Where the logic's output reaches the robot.
    pub inbox: O,
    /// The approach MPC's configuration (its `enabled` decides whether the robot runs one; the
    /// plan must then have an `Approach(i)` task).
    pub approach: &'a ApproachTaskConfig,
    /// Whether the robot's tasks run.
    pub live: G,
}

/// Why a robot's slice could not be bound.
#[derive(Debug, thiserror::Error)]
pub enum BindError {
    /// The plan has no `Control(i)` or `Logic(i)` task for the robot.
    #[error("the team plan has no {role} task for robot {robot}")]
    Missing {
        /// The robot.
        robot: usize,
        /// The missing task's name.
        role: &'static str,
    },
    /// The robot runs an approach MPC the plan has no slot for, or the other way round.
    #[error(
        "robot {robot}'s approach MPC is {} but the team plan {} for it",
        if *.configured { "enabled" } else { "disabled" },
        if *.configured { "has no approach task" } else { "has an approach task" }
    )]
    Approach {
        /// The robot.
        robot: usize,
        /// Whether the robot's configuration enables the MPC.
        configured: bool,
    },
    /// The approach MPC's configuration was refused.
    #[error("robot {robot}'s approach MPC: {source}")]
    ApproachConfig {
        /// The robot.
        robot: usize,
        /// Why.
        source: control::approach::ApproachError,
    },
}

/// Robot i's slice of the plan, bound: each task with the plan's entry it runs as.
pub struct BoundRobot<'a, H: RobotHal, N: NodeCell<H>, K: TickHooks<H>, O, G: Live> {
    /// The `Control(i)` task.
    pub control: Option<(TaskSpec, ControlTask<H, N, K, G>)>,
    /// The background tasks (`Approach(i)` if any, `Logic(i)`), in the plan's order.
    pub background: Vec<(TaskSpec, Background<'a, O, G>)>,
}

/// Binds robot `parts.index`'s slice of `plan`: its control tick with `parts.hooks` and the
/// robot's safe state, its approach MPC (on the controller's link, if the configuration
/// enables it) and its control logic replica feeding `parts.inbox`, each with the plan's
/// period, offset and overrun policy. The one place a robot's tasks are made, for every front
/// end.
pub fn bind_robot<'a, H, N, K, O, G>(
    plan: &TaskPlan,
    parts: RobotParts<'a, N, K, O, G>,
) -> Result<BoundRobot<'a, H, N, K, O, G>, BindError>
where
    H: RobotHal,
    N: NodeCell<H>,
    K: TickHooks<H>,
    O: RobotInbox + Clone,
    G: Live,
{
    let RobotParts {
        index,
        mut node,
        hooks,
        logic,
        inbox,
        approach,
        live,
    } = parts;
    let has = |role| plan.spec(role).is_some();
    for (role, present) in [
        (Role::Control(index), has(Role::Control(index))),
        (Role::Logic(index), has(Role::Logic(index))),
    ] {
        if !present {
            return Err(BindError::Missing {
                robot: index,
                role: role.name(),
            });
        }
    }
    if approach.enabled != has(Role::Approach(index)) {
        return Err(BindError::Approach {
            robot: index,
            configured: approach.enabled,
        });
    }
    let mut control = None;
    let mut background = Vec::with_capacity(2);
    let mut approach_task = if approach.enabled {
        let link = node.with(|n| n.ctrl.approach_link());
        Some(
            ApproachTask::new(approach, link).map_err(|source| BindError::ApproachConfig {
                robot: index,
                source,
            })?,
        )
    } else {
        None
    };
    let mut hooks = Some(hooks);
    let mut node = Some(node);
    for spec in plan.slice(Process::Robot(index)) {
        match spec.role {
            Role::Control(_) => {
                if let (Some(node), Some(hooks)) = (node.take(), hooks.take()) {
                    control = Some((*spec, ControlTask::new(node, hooks, live.clone())));
                }
            }
            Role::Approach(_) => {
                if let Some(task) = approach_task.take() {
                    background.push((
                        *spec,
                        Background::Approach(Box::new(ApproachSlot {
                            task,
                            live: live.clone(),
                        })),
                    ));
                }
            }
            Role::Logic(_) => background.push((
                *spec,
                Background::Logic(LogicSlot {
                    logic,
                    inbox: inbox.clone(),
                    live: live.clone(),
                }),
            )),
            Role::Negotiation(_) | Role::Planning(_) => {}
        }
    }
    Ok(BoundRobot {
        control,
        background,
    })
}

/// Registers a background task as the plan's `spec` on `exec`.
pub fn register_background<'a, O, G>(
    exec: &mut Executor<'a>,
    spec: &TaskSpec,
    task: Background<'a, O, G>,
) -> Result<TaskId, ExecutorError>
where
    O: RobotInbox + 'a,
    G: Live + 'a,
{
    let id = exec.add_with_offset(spec.role.name(), spec.period, spec.offset, task)?;
    exec.set_overrun_policy(id, spec.policy);
    Ok(id)
}

impl<'a, H, N, K, O, G> BoundRobot<'a, H, N, K, O, G>
where
    H: RobotHal + 'a,
    N: NodeCell<H> + 'a,
    K: TickHooks<H> + 'a,
    O: RobotInbox + 'a,
    G: Live + 'a,
{
    /// Registers the task of `role` on `exec`, if this robot has it and it is not registered
    /// yet (the in-process simulation registers the whole team's plan in the plan's order).
    pub fn register_role(
        &mut self,
        exec: &mut Executor<'a>,
        role: Role,
    ) -> Result<Option<TaskId>, ExecutorError> {
        if matches!(role, Role::Control(_)) {
            return match self.control.take() {
                Some((spec, task)) if spec.role == role => {
                    register_control(exec, &spec, task).map(Some)
                }
                other => {
                    self.control = other;
                    Ok(None)
                }
            };
        }
        let Some(k) = self.background.iter().position(|(s, _)| s.role == role) else {
            return Ok(None);
        };
        let (spec, task) = self.background.remove(k);
        register_background(exec, &spec, task).map(Some)
    }

    /// Registers every task on `exec` in the plan's order (one thread runs the whole slice);
    /// returns the control task's id.
    pub fn register_all(self, exec: &mut Executor<'a>) -> Result<Option<TaskId>, ExecutorError> {
        let control = match self.control {
            Some((spec, task)) => Some(register_control(exec, &spec, task)?),
            None => None,
        };
        for (spec, task) in self.background {
            register_background(exec, &spec, task)?;
        }
        Ok(control)
    }
}
