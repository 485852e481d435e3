//! SIGTERM ends the hardware robot's loop in its safe state (its own test binary: the stop flag
//! that SIGINT/SIGTERM set is the process's). Through `run_node_rt` on the wall clock, as the
//! robot binary runs it, on the mock HAL.
#![cfg(feature = "lcm")]

use comms::{Bus, InProcessNetwork};
use control::robot::{RobotConfig, RobotController};
use geometry::{ContactParams, FeasibleSet, Polygon};
use hal::mock::{MockHal, MotorCommandKind};
use hal::{Clock, MonotonicClock};
use robot::{ExitCause, ExitRecord, NodeRtIo, NodeRtOptions, run_node_rt};
use runtime::channels::robot_node_id;
use runtime::executor::TaskError;
use runtime::nodes::robot::RobotNode;
use runtime::plan::TaskPlan;
use safety::{ExternalSource, StandstillReason};
use std::sync::Mutex;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

#[test]
fn sigterm_zeroes_the_wheels_at_the_next_release() {
    runtime::lcm::install_stop_handler();
    let mock = MockHal::new();
    let shape = Polygon::rectangle(0.6, 0.4).unwrap();
    let set = FeasibleSet::new(&shape, &ContactParams::default()).unwrap();
    let ctrl = RobotController::new(
        0,
        RobotConfig::default(),
        &shape,
        0.2,
        runtime::rt::bench::object_path(),
    )
    .unwrap();
    let net = InProcessNetwork::perfect();
    let (rt_bus, pump) =
        comms::bridge::bridge(Box::new(net.endpoint(robot_node_id(0))), Default::default())
            .unwrap();
    let mut node = RobotNode::new(0, 1, ctrl, mock.hal(), Box::new(rt_bus)).unwrap();
    let clock = MonotonicClock::new();
    let raised = Mutex::new(None);
    let mut hook = |k: u64| -> Result<(), TaskError> {
        if k == 50 {
            *raised.lock().unwrap() = Some(clock.now());
            // SAFETY: raise(3) with a signal whose handler only stores to an atomic.
            let rc = unsafe { libc::raise(libc::SIGTERM) };
            assert_eq!(rc, 0);
        }
        Ok(())
    };
    let approach = control::approach::ApproachTaskConfig::default();
    let plan = TaskPlan::new(
        1,
        Duration::from_millis(500),
        approach
            .enabled
            .then(|| Duration::from_secs_f64(approach.mpc.dt)),
    );
    let exit = ExitRecord::new();
    let report = run_node_rt(
        &mut node,
        NodeRtIo {
            pump,
            assignments: net.endpoint(100).subscribe("ASSIGNMENT_0").unwrap(),
            set: &set,
            logic: &std::cell::RefCell::new(|_: hal::Time| {}),
            approach: &Default::default(),
        },
        runtime::rt::RtConfig {
            rate_hz: 100.0,
            priority: None,
            cpu: None,
            lock_memory: false,
            spin_us: 0,
        },
        NodeRtOptions {
            plan: &plan,
            ticks: Some(500),
            stop: &AtomicBool::new(false),
            exit: &exit,
            fault: Some(&mut hook),
        },
        clock,
    )
    .expect("a signal is a normal end");
    let exit = report.exit.expect("recorded");
    assert_eq!(exit.cause, ExitCause::Signal);
    assert_eq!(
        exit.reason,
        StandstillReason::External(ExternalSource::Operator)
    );
    assert!(exit.motors_stopped);
    assert_eq!(mock.motors.last().unwrap().kind, MotorCommandKind::Stop);
    // The flag is read at every release (the one that raised it already: the hook runs before
    // the release's checks). On the wall clock, a loaded machine may add its scheduling delay;
    // the exact bound is tested on the jumping clock in rt_exit_paths.rs.
    let raised = raised.lock().unwrap().unwrap();
    let delay = exit.stopped_at.as_nanos() - raised.as_nanos();
    assert!(delay < 10_000_000, "zero command {delay} ns after SIGTERM");
    assert!(
        report.rt.ticks < 100,
        "stopped at the signal: {} ticks",
        report.rt.ticks
    );
}
