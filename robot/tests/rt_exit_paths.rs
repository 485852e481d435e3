//! Every way out of the hardware robot's loop ends in its safe state: the wheels commanded to
//! zero within one period of the cause, the typed reason latched, sent in the robot's last
//! status and recorded with the cause ([`robot::ExitRecord`]). On the mock HAL and on the CAN
//! rig in memory, on a clock that jumps (so "within one period" is exact), through the robot's
//! task as the real-time driver registers it ([`robot::add_robot_task`], the team plan's
//! `Control(0)` slot); and a panic on the real-time driver's own thread through
//! [`robot::run_node_rt`] on the wall clock. SIGINT/SIGTERM is in `rt_exit_signal.rs` (its own
//! process: the stop flag is global).
#![cfg(feature = "lcm")]

use comms::{Bus, InProcessNetwork, Message, Receiver};
use control::robot::{Assignment, Mode, RobotConfig, RobotController, TickReport};
use crossbeam::queue::ArrayQueue;
use geometry::{ContactParams, FeasibleSet, Polygon, Pose2, Vec2};
use hal::can::{CanNode, CanNodeConfig, InMemoryBus};
use hal::mock::{MockHal, MotorCommandKind};
use hal::{Clock, Hal, HalError, ManualClock, RobotHal, Time};
use hil_rig::{HilRig, RigConfig};
use rand::SeedableRng;
use robot::{
    ExitCause, ExitRecord, FaultHook, LoopExit, NodeRtBody, RobotTaskIo, ThreadWatch,
    add_robot_task,
};
use runtime::channels::{self, robot_node_id};
use runtime::executor::{Executor, JumpSleeper, PlanEnd, Sleeper, TaskError};
use runtime::nodes::robot::RobotNode;
use runtime::plan::{HARD_OVERRUN_LIMIT, Role, TaskPlan};
use safety::{ExternalSource, LoopFailure, StandstillKind, StandstillReason};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

const PERIOD_NS: u64 = 10_000_000;

/// The default plan: the approach MPC in its slot, as `[robot.approach] enabled` defaults to.
fn plan() -> TaskPlan {
    let approach = control::approach::ApproachTaskConfig::default();
    TaskPlan::new(
        1,
        Duration::from_millis(500),
        approach
            .enabled
            .then(|| Duration::from_secs_f64(approach.mpc.dt)),
    )
}

/// The fault a test injects, at release `at` (the hook runs before the release's tick).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fault {
    Requested,
    Error,
    Standstill,
    Panic,
    Overrun,
}

/// What the test's hook does at each release: keep the robot driving (tracking frames for the
/// mock), then inject `fault` from release `at` on, noting when it struck.
struct Script {
    fault: Fault,
    at: u64,
    clock: ManualClock,
    stop: Arc<AtomicBool>,
    struck: Arc<Mutex<Option<Time>>>,
    feed: Box<dyn FnMut(u64) + Send>,
}

impl Script {
    fn hook(&mut self, k: u64) -> Result<(), TaskError> {
        (self.feed)(k);
        if k < self.at {
            return Ok(());
        }
        let mut struck = self.struck.lock().unwrap();
        if struck.is_none() {
            *struck = Some(self.clock.now());
        }
        drop(struck);
        match self.fault {
            Fault::Requested => {
                self.stop.store(true, Ordering::SeqCst);
                Ok(())
            }
            Fault::Error => Err(TaskError::Failed("injected device failure".into())),
            Fault::Standstill => Err(TaskError::Standstill(StandstillReason::External(
                ExternalSource::Logic,
            ))),
            Fault::Panic => panic!("injected panic in the robot's loop"),
            Fault::Overrun => {
                // Every run from here takes 2.5 periods.
                self.clock.advance(Duration::from_millis(25));
                Ok(())
            }
        }
    }
}

/// A robot node driving in Navigate, its status heard on `rx`.
struct Rig<H> {
    node: RobotNode<H>,
    rx_status: Box<dyn Receiver>,
    _net: InProcessNetwork,
}

fn navigating_ctrl(
    shape: &Polygon,
    offset: f64,
    path: estimation::Path,
    cfg: RobotConfig,
    target: geometry::ContactPoint,
) -> RobotController {
    let mut ctrl = RobotController::new(0, cfg, shape, offset, path).unwrap();
    ctrl.assign(Assignment::new(1, 0, &[target.generator()], &[5.0], target, &[]).unwrap());
    ctrl
}

fn node_on<H: RobotHal>(hal: H, ctrl: RobotController) -> Rig<H> {
    let net = InProcessNetwork::perfect();
    let mut team = net.endpoint(999);
    let rx_status = team.subscribe(channels::STATUS).unwrap();
    let node = RobotNode::new(0, 1, ctrl, hal, Box::new(net.endpoint(robot_node_id(0)))).unwrap();
    Rig {
        node,
        rx_status,
        _net: net,
    }
}

/// Runs robot task on `plan_exec`-style executor on the jumping clock `clock` with `sleeper`
/// until the plan ends (a panic is caught, as the real-time driver's join does), returning the
/// plan's end (`None` after a panic) and the exit recorded.
fn run_task<H: RobotHal, S: Sleeper<ManualClock>>(
    node: &mut RobotNode<H>,
    clock: &ManualClock,
    sleeper: &mut S,
    script: Script,
    stop: &AtomicBool,
    exit: &ExitRecord,
) -> Option<PlanEnd> {
    run_task_events(node, clock, sleeper, script, stop, exit).0
}

/// [`run_task`], with the tick reports the loop queued for logging (mode changes,
/// standstills).
fn run_task_events<H: RobotHal, S: Sleeper<ManualClock>>(
    node: &mut RobotNode<H>,
    clock: &ManualClock,
    sleeper: &mut S,
    mut script: Script,
    stop: &AtomicBool,
    exit: &ExitRecord,
) -> (Option<PlanEnd>, Vec<TickReport>) {
    let assignments = ArrayQueue::<Assignment>::new(4);
    let events = ArrayQueue::<TickReport>::new(256);
    let dropped = AtomicU64::new(0);
    let threads = ThreadWatch::default();
    let team = plan();
    let spec = *team.spec(Role::Control(0)).unwrap();
    let mut hook = move |k| script.hook(k);
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        // Built and dropped inside, as on the driver's thread: a panic drops it while unwinding.
        let mut exec = Executor::new(clock.now());
        let body = NodeRtBody {
            node: &mut *node,
            assignments: &assignments,
            logic: None,
            events: &events,
            events_dropped: &dropped,
            clock,
            ticks: Some(5000),
            stop,
        };
        let fault: FaultHook<'_> = &mut hook;
        add_robot_task(
            &mut exec,
            &spec,
            body,
            RobotTaskIo {
                exit,
                threads: &threads,
                fault: Some(fault),
            },
        )
        .unwrap();
        exec.run_realtime(clock, sleeper, |_| false)
    }));
    let mut reports = Vec::new();
    while let Some(r) = events.pop() {
        reports.push(r);
    }
    (r.ok(), reports)
}

/// The exit's common checks: the cause, the typed reason, the zero command within one period
/// of when the fault struck, and the reason in the robot's last status.
fn check_exit(exit: &LoopExit, struck: Time, cause: ExitCause, reason: StandstillReason) {
    assert_eq!(exit.cause, cause, "{exit:?}");
    assert_eq!(exit.reason.name(), reason.name(), "{exit:?}");
    assert!(exit.motors_stopped, "{exit:?}");
    let delay = exit.stopped_at.as_nanos() - struck.as_nanos();
    assert!(
        delay <= PERIOD_NS,
        "zero command {delay} ns after the fault (one period is {PERIOD_NS} ns): {exit:?}"
    );
}

fn last_status_reason(rx: &mut dyn Receiver) -> Option<(Mode, Option<StandstillKind>)> {
    let mut last = None;
    while let Some(env) = rx.try_recv() {
        if let Message::RobotStatus(s) = env.msg {
            last = Some((s.mode, s.standstill));
        }
    }
    last
}

// ---------------------------------------------------------------------------------------------
// The mock HAL.

struct MockCase {
    mock: MockHal,
    rig: Rig<hal::mock::MockHalParts>,
}

fn mock_case() -> MockCase {
    let mock = MockHal::new();
    mock.load_cell.set_constant(Some(0.4));
    let shape = Polygon::rectangle(0.6, 0.4).unwrap();
    let params = ContactParams::default();
    let set = FeasibleSet::new(&shape, &params).unwrap();
    let target = set.closest(Vec2::new(-1.0, 0.0)).unwrap();
    let ctrl = navigating_ctrl(
        &shape,
        params.offset(),
        runtime::rt::bench::object_path(),
        RobotConfig::default(),
        target,
    );
    let rig = node_on(mock.hal(), ctrl);
    MockCase { mock, rig }
}

/// Tracking at 50 Hz while `on` (the mock robot stands still: it keeps navigating).
fn mock_feed(mock: &MockHal, on: Arc<AtomicBool>) -> Box<dyn FnMut(u64) + Send> {
    let mock = mock.clone();
    Box::new(move |k| {
        if on.load(Ordering::Relaxed) && k.is_multiple_of(2) {
            mock.tracking.push_poses(
                mock.clock.now(),
                Pose2::new(0.8, 1.5, 0.0),
                runtime::rt::bench::OBJECT,
            );
        }
    })
}

/// Past the start-up grace and the tare (150 releases), driving, then `fault`.
fn mock_exit(fault: Fault) -> (MockCase, Option<PlanEnd>, LoopExit, Time) {
    let mut case = mock_case();
    let stop = Arc::new(AtomicBool::new(false));
    let struck = Arc::new(Mutex::new(None));
    let driving = Arc::new(Mutex::new(None));
    let script = {
        let mock = case.mock.clone();
        let mut feed = mock_feed(&case.mock, Arc::new(AtomicBool::new(true)));
        let driving = driving.clone();
        Script {
            fault,
            at: 200,
            clock: case.mock.clock.clone(),
            stop: stop.clone(),
            struck: struck.clone(),
            feed: Box::new(move |k| {
                feed(k);
                if k == 200 {
                    *driving.lock().unwrap() = mock.motors.last();
                }
            }),
        }
    };
    let exit = ExitRecord::new();
    let end = run_task(
        &mut case.rig.node,
        &case.mock.clock.clone(),
        &mut JumpSleeper,
        script,
        &stop,
        &exit,
    );
    let before = driving.lock().unwrap().expect("commanded before the fault");
    assert_eq!(
        before.kind,
        MotorCommandKind::Set,
        "driving before the fault"
    );
    assert!(before.rad_s.iter().any(|w| w.abs() > 0.1), "{before:?}");
    let last = case.mock.motors.last().unwrap();
    assert_eq!((last.kind, last.rad_s), (MotorCommandKind::Stop, [0.0; 4]));
    let exit = *exit.get().expect("the safe state recorded the exit");
    // The mock stamps the command with the loop's clock: the same instant the safe state saw.
    assert_eq!(last.stamp, exit.stopped_at);
    let struck = struck.lock().unwrap().expect("the fault struck");
    (case, end, exit, struck)
}

/// A listener on the team's `STANDSTILL` channel, as a teammate hears it.
fn team_standstills(case: &MockCase) -> Box<dyn Receiver> {
    case.rig
        ._net
        .endpoint(998)
        .subscribe(channels::STANDSTILL)
        .unwrap()
}

/// The robot left the team without stopping it: nothing was announced on `STANDSTILL`.
fn assert_no_team_standstill(rx: &mut dyn Receiver) {
    let mut announced = Vec::new();
    while let Some(env) = rx.try_recv() {
        announced.push(env.msg);
    }
    assert!(announced.is_empty(), "a team standstill: {announced:?}");
}

fn assert_last_status(case: &mut MockCase, reason: StandstillKind) {
    let (mode, standstill) = last_status_reason(case.rig.rx_status.as_mut()).unwrap();
    assert_eq!(mode, Mode::Standstill);
    assert_eq!(standstill, Some(reason));
}

#[test]
fn mock_requested_stop_zeroes_the_wheels_at_the_next_release() {
    let (mut case, end, exit, struck) = mock_exit(Fault::Requested);
    assert!(matches!(
        end,
        Some(PlanEnd::Task {
            error: TaskError::Finished(_),
            ..
        })
    ));
    let operator = StandstillReason::External(ExternalSource::Operator);
    check_exit(&exit, struck, ExitCause::Requested, operator);
    assert_last_status(&mut case, StandstillKind::External);
}

#[test]
fn mock_task_error_zeroes_the_wheels_in_the_same_release() {
    let (mut case, end, exit, struck) = mock_exit(Fault::Error);
    assert!(matches!(
        end,
        Some(PlanEnd::Task {
            error: TaskError::Failed(_),
            ..
        })
    ));
    let failed = StandstillReason::LoopFailed {
        failure: LoopFailure::TaskError,
    };
    check_exit(&exit, struck, ExitCause::TaskError, failed);
    assert_eq!(exit.stopped_at, struck, "in the release that failed");
    assert_last_status(&mut case, StandstillKind::LoopFailed);
}

#[test]
fn mock_task_standstill_error_keeps_its_reason() {
    let (mut case, _, exit, struck) = mock_exit(Fault::Standstill);
    let logic = StandstillReason::External(ExternalSource::Logic);
    check_exit(&exit, struck, ExitCause::TaskError, logic);
    assert_eq!(exit.reason, logic);
    assert_last_status(&mut case, StandstillKind::External);
}

#[test]
fn mock_panic_zeroes_the_wheels_while_unwinding() {
    let (mut case, end, exit, struck) = mock_exit(Fault::Panic);
    assert!(end.is_none(), "the panic went on to the driver's join");
    let panic = StandstillReason::LoopFailed {
        failure: LoopFailure::Panic,
    };
    check_exit(
        &exit,
        struck,
        ExitCause::Panic {
            thread: "the real-time loop",
        },
        panic,
    );
    assert_last_status(&mut case, StandstillKind::LoopFailed);
}

#[test]
fn mock_overrun_limit_ends_the_loop_in_its_safe_state() {
    let (case, end, exit, struck) = mock_exit(Fault::Overrun);
    assert!(
        matches!(end, Some(PlanEnd::OverrunLimit { consecutive, .. }) if consecutive == HARD_OVERRUN_LIMIT),
        "{end:?}"
    );
    assert_eq!(
        exit.cause,
        ExitCause::OverrunLimit {
            consecutive: HARD_OVERRUN_LIMIT
        }
    );
    assert!(
        matches!(exit.reason, StandstillReason::Overrun { consecutive, .. } if consecutive == HARD_OVERRUN_LIMIT)
    );
    // Safety's own watchdog latched first (the limit is the backstop): the wheels were zeroed
    // within one period of the first late run already.
    let cmds = case.mock.motors.commands();
    let first_stop = cmds
        .iter()
        .find(|c| c.stamp >= struck && c.kind == MotorCommandKind::Stop)
        .expect("a stop after the first overrun");
    let max = u64::from(RobotConfig::default().safety.max_consecutive_overruns);
    // Each late run is 2.5 periods long; safety sees `max` of them in a row at the next run.
    let late_run = 25_000_000u64;
    assert!(
        first_stop.stamp.as_nanos() - struck.as_nanos() <= (max + 1) * late_run + PERIOD_NS,
        "first stop {:?} after the overruns began at {struck:?}",
        first_stop.stamp
    );
    assert!(matches!(
        case.rig.node.ctrl.status().standstill,
        Some(StandstillReason::Overrun { .. })
    ));
}

#[test]
fn mock_lost_tracking_zeroes_the_wheels_within_one_period_of_the_limit() {
    let mut case = mock_case();
    let stop = Arc::new(AtomicBool::new(false));
    let on = Arc::new(AtomicBool::new(true));
    let last_frame = Arc::new(Mutex::new(None));
    let mock = case.mock.clone();
    let limit = RobotConfig::default().safety.tracking_max_age_s;
    let script = {
        let mut feed = mock_feed(&case.mock, on.clone());
        let (on, last_frame, stop) = (on.clone(), last_frame.clone(), stop.clone());
        Script {
            fault: Fault::Requested,
            // The test stops the loop itself, a second after the tracking went.
            at: u64::MAX,
            clock: case.mock.clock.clone(),
            stop: stop.clone(),
            struck: Arc::new(Mutex::new(None)),
            feed: Box::new(move |k| {
                if k == 200 {
                    on.store(false, Ordering::Relaxed);
                }
                if on.load(Ordering::Relaxed) && k.is_multiple_of(2) {
                    *last_frame.lock().unwrap() = Some(mock.clock.now());
                }
                feed(k);
                if k == 300 {
                    stop.store(true, Ordering::SeqCst);
                }
            }),
        }
    };
    let exit = ExitRecord::new();
    run_task(
        &mut case.rig.node,
        &case.mock.clock.clone(),
        &mut JumpSleeper,
        script,
        &stop,
        &exit,
    );
    let last_frame = last_frame.lock().unwrap().unwrap();
    let first_stop = case
        .mock
        .motors
        .commands()
        .into_iter()
        .find(|c| c.stamp > last_frame && c.kind == MotorCommandKind::Stop)
        .expect("a stop after the tracking went");
    let trip = last_frame.as_nanos() + (limit * 1e9) as u64;
    assert!(
        first_stop.stamp.as_nanos() <= trip + PERIOD_NS,
        "stopped at {:?}, tracking lost since {last_frame:?} (limit {limit} s)",
        first_stop.stamp
    );
    assert!(matches!(
        case.rig.node.ctrl.status().standstill,
        Some(StandstillReason::TrackingStale { .. })
    ));
    // The loop stopped later on request; the latched reason stays the robot's.
    let exit = exit.get().unwrap();
    assert_eq!(exit.cause, ExitCause::Requested);
    assert_last_status(&mut case, StandstillKind::TrackingStale);
}

/// The hardware robot whose own tracking is lost leaves the team as one whose drive is lost
/// (`set_leave_on_own_fault`): the loop ends by itself within one period of the latch, cause
/// `OwnFault { TrackingStale }`, and no team standstill stops the others.
#[test]
fn mock_lost_tracking_ends_the_loop_and_leaves_the_team_without_a_team_standstill() {
    let mut case = mock_case();
    case.rig.node.set_leave_on_own_fault(true);
    let mut rx_stop = team_standstills(&case);
    let stop = Arc::new(AtomicBool::new(false));
    let on = Arc::new(AtomicBool::new(true));
    let script = {
        let mut feed = mock_feed(&case.mock, on.clone());
        let (on, stop) = (on.clone(), stop.clone());
        Script {
            fault: Fault::Requested,
            at: u64::MAX,
            clock: case.mock.clock.clone(),
            stop: stop.clone(),
            struck: Arc::new(Mutex::new(None)),
            feed: Box::new(move |k| {
                if k == 200 {
                    on.store(false, Ordering::Relaxed);
                }
                feed(k);
                // Only if the loop did not end by itself (the test then fails on the cause).
                if k == 400 {
                    stop.store(true, Ordering::SeqCst);
                }
            }),
        }
    };
    let exit = ExitRecord::new();
    run_task(
        &mut case.rig.node,
        &case.mock.clock.clone(),
        &mut JumpSleeper,
        script,
        &stop,
        &exit,
    );
    let exit = exit.get().expect("the safe state ran");
    let ExitCause::OwnFault { reason } = exit.cause else {
        panic!("cause {:?}", exit.cause);
    };
    assert!(
        matches!(
            reason,
            StandstillReason::TrackingStale {
                body: safety::Body::Robot,
                ..
            }
        ),
        "{reason:?}"
    );
    assert_eq!(exit.reason, reason);
    assert!(exit.stopped_at.as_nanos() - exit.at.as_nanos() <= PERIOD_NS);
    let first_stop = case
        .mock
        .motors
        .commands()
        .into_iter()
        .find(|c| c.stamp >= exit.at && c.kind == MotorCommandKind::Stop)
        .expect("a stop after the latch");
    assert!(first_stop.stamp.as_nanos() - exit.at.as_nanos() <= PERIOD_NS);
    assert_no_team_standstill(rx_stop.as_mut());
    assert_last_status(&mut case, StandstillKind::TrackingStale);
}

#[test]
fn mock_lost_drive_zeroes_the_wheels_within_one_period() {
    let mut case = mock_case();
    let stop = Arc::new(AtomicBool::new(false));
    let lost_at = Arc::new(Mutex::new(None));
    let mock = case.mock.clone();
    let script = {
        let mut feed = mock_feed(&case.mock, Arc::new(AtomicBool::new(true)));
        let (lost_at, stop) = (lost_at.clone(), stop.clone());
        Script {
            fault: Fault::Requested,
            at: u64::MAX,
            clock: case.mock.clock.clone(),
            stop: stop.clone(),
            struck: Arc::new(Mutex::new(None)),
            feed: Box::new(move |k| {
                feed(k);
                if k == 200 {
                    // The drive does not answer the next speed command.
                    mock.motors.push_command_error(HalError::Timeout {
                        device: hal::Device::Motors,
                    });
                    *lost_at.lock().unwrap() = Some(mock.clock.now());
                }
                if k == 250 {
                    stop.store(true, Ordering::SeqCst);
                }
            }),
        }
    };
    let exit = ExitRecord::new();
    run_task(
        &mut case.rig.node,
        &case.mock.clock.clone(),
        &mut JumpSleeper,
        script,
        &stop,
        &exit,
    );
    let lost_at = lost_at.lock().unwrap().unwrap();
    let status = case.rig.node.ctrl.status();
    assert_eq!(
        status.standstill,
        Some(StandstillReason::External(ExternalSource::Motors)),
        "{status:?}"
    );
    // The failed command latches the standstill; the next release commands zero.
    let first_stop = case
        .mock
        .motors
        .commands()
        .into_iter()
        .find(|c| c.stamp >= lost_at && c.kind == MotorCommandKind::Stop)
        .expect("a stop after the drive was lost");
    assert!(first_stop.stamp.as_nanos() - lost_at.as_nanos() <= PERIOD_NS);
    assert!(exit.get().is_some());
    assert_last_status(&mut case, StandstillKind::External);
}

/// The hardware robot leaves the team when its drive is lost (`set_leave_on_own_fault`, as
/// the robot binary sets it): the loop ends by itself in its safe state, cause `OwnFault`,
/// and no team standstill is announced (the others re-form without it).
#[test]
fn mock_lost_drive_ends_the_loop_and_leaves_the_team_without_a_team_standstill() {
    let mut case = mock_case();
    case.rig.node.set_leave_on_own_fault(true);
    let mut rx_stop = team_standstills(&case);
    let stop = Arc::new(AtomicBool::new(false));
    let lost_at = Arc::new(Mutex::new(None));
    let mock = case.mock.clone();
    let script = {
        let mut feed = mock_feed(&case.mock, Arc::new(AtomicBool::new(true)));
        let (lost_at, stop) = (lost_at.clone(), stop.clone());
        Script {
            fault: Fault::Requested,
            at: u64::MAX,
            clock: case.mock.clock.clone(),
            stop: stop.clone(),
            struck: Arc::new(Mutex::new(None)),
            feed: Box::new(move |k| {
                feed(k);
                if k == 200 {
                    mock.motors.push_command_error(HalError::Timeout {
                        device: hal::Device::Motors,
                    });
                    *lost_at.lock().unwrap() = Some(mock.clock.now());
                }
                // Only if the loop did not end by itself (the test then fails on the cause).
                if k == 400 {
                    stop.store(true, Ordering::SeqCst);
                }
            }),
        }
    };
    let exit = ExitRecord::new();
    run_task(
        &mut case.rig.node,
        &case.mock.clock.clone(),
        &mut JumpSleeper,
        script,
        &stop,
        &exit,
    );
    let lost_at = lost_at.lock().unwrap().unwrap();
    let exit = exit.get().expect("the safe state ran");
    assert_eq!(
        exit.cause,
        ExitCause::OwnFault {
            reason: StandstillReason::External(ExternalSource::Motors)
        }
    );
    assert_eq!(
        exit.reason,
        StandstillReason::External(ExternalSource::Motors)
    );
    assert!(exit.at.as_nanos() - lost_at.as_nanos() <= PERIOD_NS);
    assert!(exit.stopped_at.as_nanos() - lost_at.as_nanos() <= 2 * PERIOD_NS);
    let first_stop = case
        .mock
        .motors
        .commands()
        .into_iter()
        .find(|c| c.stamp >= lost_at && c.kind == MotorCommandKind::Stop)
        .expect("a stop after the drive was lost");
    assert!(first_stop.stamp.as_nanos() - lost_at.as_nanos() <= PERIOD_NS);
    assert_no_team_standstill(rx_stop.as_mut());
    assert_last_status(&mut case, StandstillKind::External);
}

// ---------------------------------------------------------------------------------------------
// The CAN rig in memory: the robot's motors, load cell and tracking over CAN frames, the rig
// playing the plant on the same jumping clock (its steps are the loop's "sleep").

/// Sleeps by stepping the rig (1 ms plant steps) up to the deadline; `running = false` pauses
/// the rig (its frames and heartbeats stop) while the clock goes on.
struct RigSleeper {
    rig: HilRig<InMemoryBus>,
    running: Arc<AtomicBool>,
    dt: Duration,
}

impl Sleeper<ManualClock> for RigSleeper {
    fn sleep_until(&mut self, clock: &ManualClock, deadline: Time) {
        while clock.now() < deadline {
            if self.running.load(Ordering::Relaxed) {
                self.rig.step().unwrap();
            } else {
                clock.advance(self.dt);
            }
        }
    }
}

type CanHal = Hal<
    hal::can::CanMotors<InMemoryBus, ManualClock>,
    hal::can::CanLoadCell<InMemoryBus, ManualClock>,
    hal::can::CanTracking<InMemoryBus, ManualClock>,
    ManualClock,
>;

struct CanCase {
    sleeper: RigSleeper,
    rig: Rig<CanHal>,
    clock: ManualClock,
}

fn can_case() -> CanCase {
    let s = scenario::builtin::builtin(scenario::builtin::DEFAULT).unwrap();
    let object = s.object().unwrap();
    let set = s.feasible_set().unwrap();
    let params = s.sim_params().unwrap();
    let cfg = s.robot_config_for_sim().unwrap();
    let object_pose = s.path_poses().unwrap()[0];
    let target = set.closest(Vec2::new(-10.0, 0.0)).unwrap();
    let normal_w = object_pose.rotate(target.normal);
    // Half a metre back from pre-contact: it is still driving when the faults strike.
    let pre =
        object_pose.transform_point(target.robot_center) - normal_w * (cfg.modes.standoff + 0.5);
    let start = Pose2::new(pre.x, pre.y, object_pose.theta + target.heading);
    let world = sim::SimWorld::new(
        &params,
        &object.shape,
        object_pose,
        &[start],
        sim::load_cell::SimRng::seed_from_u64(1),
    )
    .unwrap();
    let (robot_can, rig_can) = InMemoryBus::pair(256);
    let rig = HilRig::new(
        Arc::new(Mutex::new(world)),
        0,
        rig_can,
        RigConfig::default(),
    )
    .unwrap();
    let clock = rig.clock().clone();
    let (m, l, t) =
        CanNode::split_with_tracking(robot_can, clock.clone(), CanNodeConfig::default()).unwrap();
    let ctrl = navigating_ctrl(
        &object.shape,
        s.robots.contact_params().offset(),
        s.logic_path().unwrap(),
        cfg,
        target,
    );
    let rig_node = node_on(Hal::new(m, l, t, clock.clone()), ctrl);
    CanCase {
        sleeper: RigSleeper {
            rig,
            running: Arc::new(AtomicBool::new(true)),
            dt: Duration::from_secs_f64(params.dt_s),
        },
        rig: rig_node,
        clock,
    }
}

fn plant_wheels(rig: &HilRig<InMemoryBus>) -> [f64; 4] {
    sim::hal_backend::lock(rig.world())
        .plant()
        .robots()
        .first()
        .map_or([f64::NAN; 4], |r| r.wheel_cmd_rad_s)
}

/// The rig's plant steps after the exit until its drive holds the wheels stopped; returns when
/// (the loop's clock), at most one period after `from`.
fn rig_sees_the_stop(case: &mut CanCase, from: Time) -> Time {
    let rig = &mut case.sleeper.rig;
    loop {
        // The robot's stop is a stop frame and a zero command (`hal::can::CanMotors::stop`).
        if plant_wheels(rig) == [0.0; 4] {
            return case.clock.now();
        }
        assert!(
            case.clock.now().as_nanos() <= from.as_nanos() + PERIOD_NS,
            "the rig's drive still runs one period after the exit: {:?}",
            plant_wheels(rig)
        );
        rig.step().unwrap();
    }
}

fn can_exit(fault: Fault) -> (CanCase, Option<PlanEnd>, LoopExit, Time) {
    let mut case = can_case();
    let stop = Arc::new(AtomicBool::new(false));
    let struck = Arc::new(Mutex::new(None));
    let driving = Arc::new(Mutex::new(None));
    let world = case.sleeper.rig.world().clone();
    let script = Script {
        fault,
        at: 300,
        clock: case.clock.clone(),
        stop: stop.clone(),
        struck: struck.clone(),
        feed: {
            let driving = driving.clone();
            Box::new(move |k| {
                if k == 300 {
                    let w = sim::hal_backend::lock(&world).plant().robots()[0].wheel_cmd_rad_s;
                    *driving.lock().unwrap() = Some(w);
                }
            })
        },
    };
    let exit = ExitRecord::new();
    let clock = case.clock.clone();
    let stops_before = case.sleeper.rig.stats().stops;
    let end = run_task(
        &mut case.rig.node,
        &clock,
        &mut case.sleeper,
        script,
        &stop,
        &exit,
    );
    let driving = driving.lock().unwrap().unwrap();
    assert!(
        driving.iter().any(|w| w.abs() > 0.1),
        "the rig's wheels turned before the fault: {driving:?} ({})",
        case.rig.node.ctrl.mode()
    );
    let exit = *exit.get().expect("the safe state recorded the exit");
    let struck = struck.lock().unwrap().expect("the fault struck");
    let seen = rig_sees_the_stop(&mut case, exit.stopped_at);
    assert!(
        case.sleeper.rig.stats().stops > stops_before,
        "a stop frame reached the rig"
    );
    // Within one period of the fault, and of the zero command (a plant step to spare: the rig
    // reads its frames at its 1 ms steps). The overrun limit ends the loop ten late runs after
    // the first (safety's watchdog zeroed the wheels before: the mock's test measures that).
    let from = if fault == Fault::Overrun {
        exit.stopped_at
    } else {
        struck
    };
    assert!(
        seen.as_nanos() - from.as_nanos() <= PERIOD_NS + 1_000_000,
        "the rig saw the stop {} ns after the fault",
        seen.as_nanos() - from.as_nanos()
    );
    (case, end, exit, struck)
}

#[test]
fn can_requested_stop_reaches_the_rig_within_one_period() {
    let (_, _, exit, struck) = can_exit(Fault::Requested);
    check_exit(
        &exit,
        struck,
        ExitCause::Requested,
        StandstillReason::External(ExternalSource::Operator),
    );
}

#[test]
fn can_task_error_reaches_the_rig_within_one_period() {
    let (_, _, exit, struck) = can_exit(Fault::Error);
    check_exit(
        &exit,
        struck,
        ExitCause::TaskError,
        StandstillReason::LoopFailed {
            failure: LoopFailure::TaskError,
        },
    );
}

#[test]
fn can_panic_reaches_the_rig_within_one_period() {
    let (mut case, end, exit, struck) = can_exit(Fault::Panic);
    assert!(end.is_none());
    check_exit(
        &exit,
        struck,
        ExitCause::Panic {
            thread: "the real-time loop",
        },
        StandstillReason::LoopFailed {
            failure: LoopFailure::Panic,
        },
    );
    let (mode, reason) = last_status_reason(case.rig.rx_status.as_mut()).unwrap();
    assert_eq!(
        (mode, reason),
        (Mode::Standstill, Some(StandstillKind::LoopFailed))
    );
}

#[test]
fn can_overrun_limit_reaches_the_rig() {
    let (case, end, exit, _) = can_exit(Fault::Overrun);
    assert!(matches!(end, Some(PlanEnd::OverrunLimit { .. })), "{end:?}");
    assert_eq!(
        exit.cause,
        ExitCause::OverrunLimit {
            consecutive: HARD_OVERRUN_LIMIT
        }
    );
    assert_eq!(plant_wheels(&case.sleeper.rig), [0.0; 4]);
}

#[test]
fn can_lost_drive_zeroes_the_wheels_within_one_period_of_the_feedback_timeout() {
    let mut case = can_case();
    let stop = Arc::new(AtomicBool::new(false));
    let paused_at = Arc::new(Mutex::new(None));
    let script = {
        let (running, paused_at, clock, stop) = (
            case.sleeper.running.clone(),
            paused_at.clone(),
            case.clock.clone(),
            stop.clone(),
        );
        Script {
            fault: Fault::Requested,
            at: u64::MAX,
            clock: case.clock.clone(),
            stop: stop.clone(),
            struck: Arc::new(Mutex::new(None)),
            feed: Box::new(move |k| {
                if k == 300 {
                    // The drive (and everything else on the rig) falls silent.
                    running.store(false, Ordering::Relaxed);
                    *paused_at.lock().unwrap() = Some(clock.now());
                }
                if k == 400 {
                    stop.store(true, Ordering::SeqCst);
                }
            }),
        }
    };
    let exit = ExitRecord::new();
    let clock = case.clock.clone();
    let (_, reports) = run_task_events(
        &mut case.rig.node,
        &clock,
        &mut case.sleeper,
        script,
        &stop,
        &exit,
    );
    let paused_at = paused_at.lock().unwrap().unwrap();
    let latched = reports
        .iter()
        .find_map(|r| r.standstill)
        .expect("a standstill latched while the rig was silent");
    assert!(latched.at > paused_at);
    assert_eq!(case.rig.node.ctrl.status().standstill, Some(latched.reason));
    let timeout = CanNodeConfig::default().feedback_timeout_s;
    assert_eq!(exit.get().unwrap().cause, ExitCause::Requested);
    // The stop frames wait on the bus: the rig, listening again, zeroes the wheels at its
    // first step.
    case.sleeper.running.store(true, Ordering::Relaxed);
    let stops = case.sleeper.rig.stats().stops;
    case.sleeper.rig.step().unwrap();
    assert!(
        case.sleeper.rig.stats().stops > stops,
        "stop frames were queued"
    );
    assert_eq!(plant_wheels(&case.sleeper.rig), [0.0; 4]);
    // The robot latched within one period of the feedback timeout, its zero command queued
    // for the rig in that tick.
    assert!(
        latched.at.as_nanos() <= paused_at.as_nanos() + (timeout * 1e9) as u64 + PERIOD_NS,
        "latched at {:?} ({}), rig silent since {paused_at:?}",
        latched.at,
        latched.reason
    );
}

#[test]
fn can_lost_tracking_zeroes_the_wheels_within_one_period_of_the_limit() {
    let mut case = can_case();
    // Motion capture loses the robot from 3 s on (its pose frames on the bus go empty).
    let from = Time::from_secs_f64(3.0);
    sim::hal_backend::lock(case.sleeper.rig.world())
        .set_sensor_faults(sim::faults::SensorFaults {
            tracking_dropouts: vec![sim::faults::TrackingDropout {
                window: sim::faults::TimeWindow::from_secs(3.0, 100.0),
                bodies: sim::faults::TrackedBodies::All,
            }],
            load_cell_faults: vec![],
        })
        .unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let script = {
        let (clock, stop) = (case.clock.clone(), stop.clone());
        Script {
            fault: Fault::Requested,
            at: u64::MAX,
            clock: case.clock.clone(),
            stop: stop.clone(),
            struck: Arc::new(Mutex::new(None)),
            feed: Box::new(move |_| {
                if clock.now() >= Time::from_secs_f64(5.0) {
                    stop.store(true, Ordering::SeqCst);
                }
            }),
        }
    };
    let exit = ExitRecord::new();
    let clock = case.clock.clone();
    let (_, reports) = run_task_events(
        &mut case.rig.node,
        &clock,
        &mut case.sleeper,
        script,
        &stop,
        &exit,
    );
    let latched = reports
        .iter()
        .find_map(|r| r.standstill)
        .expect("a standstill latched after the tracking went");
    assert!(
        matches!(latched.reason, StandstillReason::TrackingStale { .. }),
        "{}",
        latched.reason
    );
    // The last frame with poses was captured before 3 s (and reached the robot up to the
    // tracking's latency later): the limit runs from its capture.
    let limit = scenario::builtin::builtin(scenario::builtin::DEFAULT)
        .unwrap()
        .robot_config_for_sim()
        .unwrap()
        .safety
        .tracking_max_age_s;
    assert!(
        latched.at > from + Duration::from_secs_f64(limit * 0.5)
            && latched.at.as_nanos() <= from.as_nanos() + (limit * 1e9) as u64 + PERIOD_NS,
        "latched at {:?} (limit {limit} s from {from:?})",
        latched.at
    );
    // The controller commands zero in the tick it latches (hil-rig/tests/hw_faults.rs); the
    // plant's wheels are zero at the end.
    assert_eq!(plant_wheels(&case.sleeper.rig), [0.0; 4]);
    assert_eq!(exit.get().unwrap().cause, ExitCause::Requested);
    let (_, reason) = last_status_reason(case.rig.rx_status.as_mut()).unwrap();
    assert_eq!(reason, Some(StandstillKind::TrackingStale));
}

// ---------------------------------------------------------------------------------------------
// On the real-time driver's own thread, on the wall clock (`run_node_rt`, as the robot binary
// runs it): a panic there, and one on the side thread.

/// Runs the mock robot through `run_node_rt` for at most 2 s with `fault` and `slow`; returns
/// the result, the exit and the mock.
fn wall_clock_run(
    fault: FaultHook<'_>,
    slow: impl FnMut(Time),
) -> (
    anyhow::Result<robot::NodeRtReport>,
    Option<LoopExit>,
    MockHal,
) {
    let mut case = mock_case();
    let net = InProcessNetwork::perfect();
    let (rt_bus, pump) =
        comms::bridge::bridge(Box::new(net.endpoint(robot_node_id(0))), Default::default())
            .unwrap();
    // The node on the bridge's real-time side, as in the binary.
    let ctrl = std::mem::replace(
        &mut case.rig.node.ctrl,
        RobotController::new(
            0,
            RobotConfig::default(),
            &Polygon::rectangle(0.6, 0.4).unwrap(),
            0.2,
            runtime::rt::bench::object_path(),
        )
        .unwrap(),
    );
    let mut node = RobotNode::new(0, 1, ctrl, case.mock.hal(), Box::new(rt_bus)).unwrap();
    let set = FeasibleSet::new(
        &Polygon::rectangle(0.6, 0.4).unwrap(),
        &ContactParams::default(),
    )
    .unwrap();
    let team = plan();
    let exit = ExitRecord::new();
    let stop = AtomicBool::new(false);
    let result = robot::run_node_rt(
        &mut node,
        robot::NodeRtIo {
            pump,
            assignments: net.endpoint(100).subscribe("ASSIGNMENT_0").unwrap(),
            set: &set,
            logic: &std::cell::RefCell::new(slow),
            approach: &Default::default(),
        },
        runtime::rt::RtConfig {
            rate_hz: 100.0,
            priority: None,
            cpu: None,
            lock_memory: false,
            spin_us: 0,
        },
        robot::NodeRtOptions {
            plan: &team,
            ticks: Some(200),
            stop: &stop,
            exit: &exit,
            fault: Some(fault),
        },
        hal::MonotonicClock::new(),
    );
    (result, exit.get().copied(), case.mock)
}

#[test]
fn a_panic_on_the_drivers_thread_zeroes_the_wheels_and_fails_the_run() {
    let mut hook = |k: u64| -> Result<(), TaskError> {
        if k == 30 {
            panic!("injected panic on the real-time thread");
        }
        Ok(())
    };
    let (result, exit, mock) = wall_clock_run(&mut hook, |_| {});
    let err = result.expect_err("a panic fails the run");
    assert!(format!("{err:#}").contains("panicked"), "{err:#}");
    let exit = exit.expect("recorded while unwinding");
    assert_eq!(
        exit.cause,
        ExitCause::Panic {
            thread: "the real-time loop"
        }
    );
    assert!(exit.motors_stopped);
    // Same thread, right after the panic: far below a period however loaded the machine.
    assert!(exit.stopped_at.as_nanos() - exit.at.as_nanos() < PERIOD_NS);
    assert_eq!(mock.motors.last().unwrap().kind, MotorCommandKind::Stop);
}

#[test]
fn a_panic_on_the_side_thread_ends_the_loop_in_its_safe_state() {
    let mut hook = |_k: u64| -> Result<(), TaskError> { Ok(()) };
    let mut calls = 0;
    let slow = |_t: Time| {
        calls += 1;
        if calls == 3 {
            panic!("injected panic in the control logic replica");
        }
    };
    let (result, exit, mock) = wall_clock_run(&mut hook, slow);
    let err = result.expect_err("a side panic fails the run");
    assert!(format!("{err:#}").contains("side thread"), "{err:#}");
    let exit = exit.expect("recorded");
    assert_eq!(
        exit.cause,
        ExitCause::Panic {
            thread: "the side thread"
        }
    );
    assert_eq!(
        exit.reason,
        StandstillReason::LoopFailed {
            failure: LoopFailure::Panic
        }
    );
    assert!(exit.motors_stopped);
    assert_eq!(mock.motors.last().unwrap().kind, MotorCommandKind::Stop);
    // The loop ended early: 3 logic periods (≈ 250 ms) of the 2 s budget.
    assert!(exit.at.as_secs_f64() < 1.5, "{exit:?}");
}
