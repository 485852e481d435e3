//! The hard real-time loop of a robot node ([`run_node_rt`]): its `Control` task on the
//! real-time driver, the bridge's pump and the calling thread's side work around it, and the
//! safe state however it ends.

use crate::inbox::AssignmentInbox;
use crate::log_report;
use crate::rt_task::{
    ExitRecord, FaultHook, LoopExit, NodeRtBody, RobotTaskIo, RtHooks, ThreadWatch,
};
use anyhow::Result;
use comms::Receiver;
use comms::bridge::{BridgeCounts, Pump};
use control::approach::ApproachTaskConfig;
use control::robot::Assignment;
use crossbeam::queue::ArrayQueue;
use geometry::FeasibleSet;
use hal::{Clock, MonotonicClock, RobotHal};
use runtime::executor::{Executor, ThreadSleeper};
use runtime::nodes::robot::RobotNode;
use runtime::nodes::robot_task::{
    LogicQueue, LogicReplica, RobotParts, always_live, bind_robot, register_background,
    register_control,
};
use runtime::plan::TaskPlan;
use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

/// How [`run_node_rt`] runs.
pub struct NodeRtOptions<'a> {
    /// The team's plan: robot `node.index`'s slice of it is what runs (`Control` on the
    /// real-time thread with its overrun policy and safe state, `Approach` and `Logic` on the
    /// calling thread).
    pub plan: &'a TaskPlan,
    /// Stop after this many releases (`None`: at SIGINT/SIGTERM or `stop` only).
    pub ticks: Option<u64>,
    /// Set it (from any thread) to stop the loop at its next release.
    pub stop: &'a AtomicBool,
    /// Where the safe state records why the loop ended (readable even when `run_node_rt`
    /// returns an error, a panic's included).
    pub exit: &'a ExitRecord,
    /// A fault injected before each release (`None` in service; tests of the exit paths).
    pub fault: Option<FaultHook<'a>>,
}

/// The transport side of a robot node in the real-time loop.
pub struct NodeRtIo<'a> {
    /// The pump of the [`comms::bridge`] whose [`RtBus`] the node was built on (and its
    /// tracking, if over the network): it runs on a thread of its own meanwhile.
    ///
    /// [`RtBus`]: comms::bridge::RtBus
    pub pump: Pump,
    /// This robot's assignments on the transport; read, checked and built on `set` by the
    /// calling thread, then queued for the loop (building one allocates).
    pub assignments: Box<dyn Receiver>,
    /// The feasible set the assignments refer to.
    pub set: &'a FeasibleSet,
    /// This robot's replica of the control logic, run by the calling thread in the plan's
    /// `Logic` slot (no hard deadline); its wrench and verdict reach the loop through a
    /// lock-free queue.
    pub logic: &'a RefCell<dyn LogicReplica + 'a>,
    /// The approach MPC's configuration: enabled, the MPC runs on the calling thread in the
    /// plan's `Approach` slot (disabled: the controller's own path follower drives Navigate).
    pub approach: &'a ApproachTaskConfig,
}

/// What [`run_node_rt`] measured.
#[derive(Debug)]
pub struct NodeRtReport {
    /// The loop's timing.
    pub rt: runtime::rt::RtReport,
    /// How the loop's plan ended.
    pub end: runtime::executor::PlanEnd,
    /// What its safe state did.
    pub exit: Option<LoopExit>,
    /// The bridge's traffic and drops.
    pub bridge: BridgeCounts,
    /// Tick events (mode changes, standstills) the logging queue had no room for.
    pub events_dropped: u64,
}

/// Sets its flag when dropped while a panic unwinds.
struct FlagOnPanic<'a>(&'a AtomicBool);

impl Drop for FlagOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.store(true, Ordering::SeqCst);
        }
    }
}

/// Sets its flag when dropped.
struct SetOnDrop<'a>(&'a AtomicBool);

impl Drop for SetOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::SeqCst);
    }
}

/// Room for assignments and tick events between the loop and the calling thread.
const SIDE_QUEUE: usize = 32;
/// The calling thread hands assignments over and logs events this often.
const SIDE_PERIOD: Duration = Duration::from_millis(5);

/// The hard real-time loop of a robot node, allocation-free: robot `node.index`'s slice of
/// `opts.plan`, bound as on every front end ([`bind_robot`]). Its `Control` task runs on the
/// real-time driver with the plan's overrun policy and the hardware loop's hooks
/// ([`RtHooks`]): at each release the loop's timing goes to safety, queued assignments and the
/// logic's wrench to the controller, and [`RobotNode::tick`] does the rest on the bridge's
/// queues; mode changes and standstills are queued for logging. However the loop ends —
/// `opts.stop`, the tick budget, SIGINT/SIGTERM, a task error, the overrun limit, a panic of
/// the loop's thread or of the threads below — its safe state zeroes the wheels, sends the
/// robot's standstill and records the exit in `opts.exit`. Meanwhile `io.pump` serves the
/// bridge on a thread of its own, and the calling thread builds the assignments, logs the
/// events and runs the plan's `Approach` and `Logic` tasks (so the logic replica needs neither
/// `Send` nor a hard deadline).
pub fn run_node_rt<H>(
    node: &mut RobotNode<H>,
    io: NodeRtIo<'_>,
    rt: runtime::rt::RtConfig,
    opts: NodeRtOptions<'_>,
    clock: MonotonicClock,
) -> Result<NodeRtReport>
where
    H: RobotHal + Send,
{
    let driver = runtime::rt::RtDriver::new(rt)?;
    let NodeRtOptions {
        plan,
        ticks,
        stop,
        exit,
        mut fault,
    } = opts;
    let NodeRtIo {
        pump,
        mut assignments,
        set,
        logic,
        approach,
    } = io;
    let index = node.index;
    let mut inbox = AssignmentInbox::new(index);
    let to_loop = ArrayQueue::<Assignment>::new(SIDE_QUEUE);
    let from_logic = LogicQueue::new();
    let events = ArrayQueue::<control::robot::TickReport>::new(SIDE_QUEUE);
    let events_dropped = AtomicU64::new(0);
    let done = AtomicBool::new(false);
    let pump_stop = AtomicBool::new(false);
    let threads = ThreadWatch::default();
    let exit_io = RobotTaskIo {
        exit,
        threads: &threads,
        // Reborrowed for the plan's lifetime.
        fault: match fault.as_mut() {
            Some(f) => Some(&mut **f),
            None => None,
        },
    };
    let (node, hooks) = RtHooks::new(
        NodeRtBody {
            node,
            assignments: &to_loop,
            logic: Some(&from_logic),
            events: &events,
            events_dropped: &events_dropped,
            clock: &clock,
            ticks,
            stop,
        },
        exit_io,
    );
    let bound = bind_robot(
        plan,
        RobotParts {
            index,
            node,
            hooks,
            logic,
            inbox: &from_logic,
            approach,
            live: always_live as fn() -> bool,
        },
    )?;
    let Some((control, control_task)) = bound.control else {
        anyhow::bail!("the team plan has no control task for robot {index}");
    };
    let log_events = || {
        while let Some(rep) = events.pop() {
            log_report(index, &rep);
        }
    };
    // The calling thread's plan: the side work (assignments in, events out) and the robot's
    // background slots of the team plan, until the loop ends.
    let mut side = Executor::new(clock.now());
    side.add("robot-side", SIDE_PERIOD, |now: hal::Time| {
        inbox.drain(assignments.as_mut(), set, now, |a| {
            // The loop takes them every tick; a full queue means it stopped, and the
            // newest assignment is the one that counts.
            let _ = to_loop.force_push(a);
        });
        log_events();
    })
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    for (spec, task) in bound.background {
        register_background(&mut side, &spec, task).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let (rt_result, bridge, side_result) = std::thread::scope(|s| {
        let pump_thread = s.spawn(|| {
            let _watch = FlagOnPanic(&threads.pump);
            let pump = pump;
            pump.run(&pump_stop, Duration::from_millis(1));
            pump.counts()
        });
        let rt_thread = s.spawn(|| {
            // Set however the loop ends, a panic included, so the threads below stop.
            let _done = SetOnDrop(&done);
            driver.run(
                move |plan| register_control(plan, &control, control_task),
                // Every end is the task's own (it knows the cause) or the overrun limit's.
                |_| false,
            )
        });
        let _pump_stop = SetOnDrop(&pump_stop);
        // A panic of the side work stops the loop (in its safe state) before it is passed on.
        let side_result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let _watch = FlagOnPanic(&threads.side);
            side.run_realtime(
                &clock,
                &mut ThreadSleeper {
                    spin: Duration::ZERO,
                },
                |_| done.load(Ordering::SeqCst),
            );
        }));
        drop(side);
        let rt_result = rt_thread.join();
        log_events();
        // The loop's last statuses and standstills still go out.
        drop(_pump_stop);
        let bridge = pump_thread.join();
        (rt_result, bridge, side_result)
    });
    if let Some(e) = exit.get() {
        tracing::info!(robot = index, cause = %e.cause, reason = %e.reason, "robot loop exit recorded");
    }
    if side_result.is_err() {
        anyhow::bail!("the robot's side thread (assignments, approach MPC, logic) panicked");
    }
    let rt_run =
        rt_result.map_err(|_| anyhow::anyhow!("the real-time loop's thread panicked"))??;
    let bridge = bridge.map_err(|_| anyhow::anyhow!("the bridge's pump thread panicked"))?;
    Ok(NodeRtReport {
        rt: rt_run.report,
        end: rt_run.end,
        exit: exit.get().copied(),
        bridge,
        events_dropped: events_dropped.load(Ordering::Relaxed),
    })
}
