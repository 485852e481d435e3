//! The executor's lifecycle on the mock HAL: the robot's safe state (motors stopped) on a stop,
//! on another task's error and on an overrun limit; and one plan stepped on the simulated clock
//! and on the real-time path runs the same tasks in the same order when nothing overruns.

use control::robot::{RobotConfig, RobotController};
use geometry::{Polygon, Pose2};
use hal::mock::MockHal;
use hal::{ManualClock, MonotonicClock, Time};
use runtime::executor::{
    Executor, JumpSleeper, OverrunPolicy, PlanEnd, TaskError, ThreadSleeper, fallible,
};
use runtime::nodes::robot::RobotNode;
use runtime::nodes::robot_task::{ControlTask, always_live};
use std::cell::RefCell;
use std::rc::Rc;
use std::time::Duration;

fn mock_node(mock: &MockHal) -> RobotNode<hal::mock::MockHalParts> {
    let shape = Polygon::rectangle(0.6, 0.4).unwrap();
    let path = estimation::Path::new(
        vec![Pose2::new(2.0, 1.5, 0.0), Pose2::new(3.0, 1.5, 0.0)],
        estimation::DEFAULT_CHARACTERISTIC_RADIUS_M,
    )
    .unwrap();
    let ctrl = RobotController::new(0, RobotConfig::default(), &shape, 0.2, path).unwrap();
    let net = comms::InProcessNetwork::new(comms::FaultConfig::default(), 1).unwrap();
    RobotNode::new(0, 1, ctrl, mock.hal(), Box::new(net.endpoint(100))).unwrap()
}

#[test]
fn a_stop_puts_the_robot_in_its_safe_state() {
    let mock = MockHal::new();
    let node = RefCell::new(mock_node(&mock));
    let mut plan = Executor::new(Time::ZERO);
    plan.add(
        "robot-control",
        Duration::from_millis(10),
        ControlTask::new(&node, |_: &mut RobotNode<_>, _: &_| {}, always_live),
    )
    .unwrap();
    plan.step_until(Time::from_millis(500)).unwrap();
    let stops_before = mock.motors.stop_count();
    plan.stop(Time::from_millis(500));
    assert_eq!(mock.motors.stop_count(), stops_before + 1);
    assert!(mock.motors.is_stopped());
    assert!(plan.has_ended());
    // Ended: later steps run nothing, and a second stop does not call the hooks again.
    assert_eq!(plan.step_until(Time::from_secs_f64(2.0)).unwrap(), 0);
    plan.stop(Time::from_secs_f64(2.0));
    assert_eq!(mock.motors.stop_count(), stops_before + 1);
}

#[test]
fn another_tasks_error_puts_the_robot_in_its_safe_state() {
    let mock = MockHal::new();
    let node = RefCell::new(mock_node(&mock));
    let ticks = Rc::new(RefCell::new(0u32));
    let mut plan = Executor::new(Time::ZERO);
    let t = ticks.clone();
    plan.add(
        "robot-control",
        Duration::from_millis(10),
        ControlTask::new(
            &node,
            move |_: &mut RobotNode<_>, _: &_| *t.borrow_mut() += 1,
            always_live,
        ),
    )
    .unwrap();
    plan.add_with_offset(
        "logic",
        Duration::from_millis(100),
        Duration::from_millis(50),
        fallible(|now: Time| {
            if now >= Time::from_millis(250) {
                Err("the logic lost its path".to_string())
            } else {
                Ok(())
            }
        }),
    )
    .unwrap();
    let end = plan.step_until(Time::from_secs_f64(5.0)).unwrap_err();
    assert!(
        matches!(&end, PlanEnd::Task { task: "logic", error: TaskError::Failed(e) } if e.to_string().contains("lost its path")),
        "{end:?}"
    );
    assert!(!end.is_normal());
    assert!(mock.motors.is_stopped(), "wheels zeroed");
    assert!(mock.motors.stop_count() >= 1);
    // Control ran at 0, 10, …, 250 ms (ties go by registration: control before the logic).
    assert_eq!(*ticks.borrow(), 26);
}

#[test]
fn an_overrun_limit_puts_the_robot_in_its_safe_state() {
    let mock = MockHal::new();
    let node = RefCell::new(mock_node(&mock));
    let clock = ManualClock::default();
    let c = clock.clone();
    let mut plan = Executor::new(Time::ZERO);
    let id = plan
        .add(
            "robot-control",
            Duration::from_millis(10),
            ControlTask::new(
                &node,
                move |_: &mut RobotNode<_>, _: &_| {
                    c.advance(Duration::from_millis(15));
                },
                always_live,
            ),
        )
        .unwrap();
    plan.set_overrun_policy(id, OverrunPolicy::Limit(3));
    let end = plan.run_realtime(&clock, &mut JumpSleeper, |now| {
        now >= Time::from_secs_f64(1.0)
    });
    assert!(
        matches!(
            end,
            PlanEnd::OverrunLimit {
                task: "robot-control",
                consecutive: 3
            }
        ),
        "{end:?}"
    );
    assert!(mock.motors.is_stopped());
    assert_eq!(plan.stats(id).unwrap().runs, 3);
}

type Log = Rc<RefCell<Vec<(&'static str, u64)>>>;

/// Three tasks at the onboard rates, each logging (name, release − start).
fn logged_plan(start: Time, log: &Log) -> Executor<'static> {
    let mut plan = Executor::new(start);
    for (name, period_ms, offset_ms) in [
        ("control", 10, 0),
        ("negotiation", 10, 5),
        ("logic", 100, 50),
    ] {
        let log = log.clone();
        plan.add_with_offset(
            name,
            Duration::from_millis(period_ms),
            Duration::from_millis(offset_ms),
            move |t: Time| {
                log.borrow_mut()
                    .push((name, t.as_nanos() - start.as_nanos()))
            },
        )
        .unwrap();
    }
    plan
}

#[test]
fn the_simulated_and_the_real_time_path_run_the_same_plan_in_the_same_order() {
    let span = Duration::from_millis(300);
    let simulated: Log = Rc::default();
    logged_plan(Time::ZERO, &simulated)
        .step_until(Time::ZERO + span - Duration::from_nanos(1))
        .unwrap();
    assert_eq!(simulated.borrow().len(), 30 + 30 + 3);

    // Real time with a clock that jumps to each deadline: nothing can overrun.
    let jumped: Log = Rc::default();
    let clock = ManualClock::default();
    let end = logged_plan(Time::ZERO, &jumped)
        .run_realtime(&clock, &mut JumpSleeper, |now| now >= Time::ZERO + span);
    assert!(matches!(end, PlanEnd::Stopped));
    assert_eq!(*jumped.borrow(), *simulated.borrow());

    // Real time on the monotonic clock: the same sequence whenever nothing overran (a loaded
    // machine may make a run late; then the attempt does not count and is repeated).
    let mut compared = false;
    for _ in 0..5 {
        let wall: Log = Rc::default();
        let clock = MonotonicClock::new();
        let start = hal::Clock::now(&clock) + Duration::from_millis(5);
        let mut plan = logged_plan(start, &wall);
        // Stopped well after the span, so that a release just before its end, started a little
        // late, still runs; the releases after the span are then left out of the comparison.
        plan.run_realtime(&clock, &mut ThreadSleeper::default(), |now| {
            now >= start + span + Duration::from_millis(50)
        });
        if plan
            .report()
            .all(|(_, s)| s.overruns == 0 && s.skipped_releases == 0)
        {
            let span_ns = span.as_nanos() as u64;
            let within: Vec<_> = wall
                .borrow()
                .iter()
                .copied()
                .filter(|(_, t)| *t < span_ns)
                .collect();
            assert_eq!(within, *simulated.borrow());
            compared = true;
            break;
        }
    }
    assert!(
        compared,
        "five real-time attempts all overran: the machine is too busy to compare"
    );
}
