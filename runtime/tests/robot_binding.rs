//! The one binding of a robot's slice of the plan (`runtime::nodes::robot_task::bind_robot`):
//! the tasks it registers are the plan's slice, with the plan's periods, offsets and overrun
//! policies; a plan that does not fit the robot's configuration is refused by name; the logic
//! replica's wrench reaches the robot the same way on one thread and across the real-time
//! queue; the control task's safe state zeroes the wheels on every end of the plan.

use control::approach::ApproachTaskConfig;
use control::robot::{RobotConfig, RobotController};
use geometry::{Polygon, Pose2, Vec3};
use hal::Time;
use hal::mock::{MockHal, MockHalParts};
use runtime::executor::{Executor, OverrunPolicy};
use runtime::nodes::robot::RobotNode;
use runtime::nodes::robot_task::{
    BindError, LogicQueue, LogicReplica, NoHooks, RobotParts, always_live, bind_robot,
};
use runtime::plan::{Process, TaskPlan};
use safety::StandstillReason;
use std::cell::{Cell, RefCell};
use std::rc::Rc;
use std::time::Duration;

fn mock_node(mock: &MockHal, index: usize, n: usize) -> RobotNode<MockHalParts> {
    let shape = Polygon::rectangle(0.6, 0.4).unwrap();
    let path = estimation::Path::new(
        vec![Pose2::new(2.0, 1.5, 0.0), Pose2::new(3.0, 1.5, 0.0)],
        estimation::DEFAULT_CHARACTERISTIC_RADIUS_M,
    )
    .unwrap();
    let ctrl =
        RobotController::new(index as u32, RobotConfig::default(), &shape, 0.2, path).unwrap();
    let net = comms::InProcessNetwork::new(comms::FaultConfig::default(), 1).unwrap();
    RobotNode::new(index, n, ctrl, mock.hal(), Box::new(net.endpoint(100))).unwrap()
}

/// The sliding force the scripted logic identifies, N: light enough that the robot's preload
/// falls to the smallest force its contact test sees.
const LIGHT_OBJECT_N: f64 = 0.1;

/// A scripted logic: a fixed wrench from its first tick, a verdict from its `verdict_at`-th.
struct Scripted {
    ticks: Rc<Cell<u32>>,
    wrench: Vec3,
    verdict_at: u32,
}

impl LogicReplica for Scripted {
    fn tick(&mut self, _now: Time) {
        self.ticks.set(self.ticks.get() + 1);
    }

    fn wrench(&self) -> Option<Vec3> {
        (self.ticks.get() > 0).then_some(self.wrench)
    }

    fn object_friction(&self) -> Option<f64> {
        (self.ticks.get() > 0).then_some(LIGHT_OBJECT_N)
    }

    fn verdict(&self) -> Option<StandstillReason> {
        (self.ticks.get() >= self.verdict_at).then_some(StandstillReason::ObjectTooHeavy {
            withstood_n: 9.0,
            team_limit_n: 8.0,
        })
    }
}

fn approach(enabled: bool) -> ApproachTaskConfig {
    ApproachTaskConfig {
        enabled,
        ..ApproachTaskConfig::default()
    }
}

#[test]
fn the_bound_tasks_are_the_plans_slice_with_its_rates_and_policies() {
    for enabled in [false, true] {
        let cfg = approach(enabled);
        let plan = TaskPlan::new(
            3,
            Duration::from_millis(400),
            enabled.then(|| Duration::from_secs_f64(cfg.mpc.dt)),
        );
        let mock = MockHal::new();
        let node = RefCell::new(mock_node(&mock, 1, 3));
        let logic = RefCell::new(|_: Time| {});
        let mut exec = Executor::new(Time::ZERO);
        let id = bind_robot(
            &plan,
            RobotParts {
                index: 1,
                node: &node,
                hooks: NoHooks,
                logic: &logic,
                inbox: &node,
                approach: &cfg,
                live: always_live as fn() -> bool,
            },
        )
        .unwrap()
        .register_all(&mut exec)
        .unwrap();
        assert_eq!(id.map(|i| i.index()), Some(0), "the control task first");
        let registered: Vec<_> = exec.plan().collect();
        let slice: Vec<_> = plan
            .slice(Process::Robot(1))
            .map(|s| (s.role.name(), s.period, s.policy))
            .collect();
        assert_eq!(registered, slice, "approach enabled: {enabled}");
        assert_eq!(registered.len(), if enabled { 3 } else { 2 });
        assert_eq!(registered[0].2, OverrunPolicy::Limit(10));
        // The offsets: the logic's first release is the plan's, 50 ms after the tick's.
        let first: Vec<_> = exec.report().map(|(n, _)| n).collect();
        assert_eq!(first[0], "robot-control");
        assert_eq!(exec.next_release(), Some(Time::ZERO));
    }
}

#[test]
fn a_plan_that_does_not_fit_the_robot_is_refused_by_name() {
    let mock = MockHal::new();
    let node = RefCell::new(mock_node(&mock, 0, 2));
    let logic = RefCell::new(|_: Time| {});
    let bind = |plan: &TaskPlan, index: usize, cfg: &ApproachTaskConfig| {
        bind_robot(
            plan,
            RobotParts {
                index,
                node: &node,
                hooks: NoHooks,
                logic: &logic,
                inbox: &node,
                approach: cfg,
                live: always_live as fn() -> bool,
            },
        )
        .map(|_| ())
    };
    let no_mpc = TaskPlan::new(2, Duration::from_millis(400), None);
    let mpc = TaskPlan::new(
        2,
        Duration::from_millis(400),
        Some(Duration::from_millis(100)),
    );
    let e = bind(&no_mpc, 0, &approach(true)).unwrap_err();
    assert!(
        matches!(
            e,
            BindError::Approach {
                robot: 0,
                configured: true
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string()
            .contains("enabled but the team plan has no approach task"),
        "{e}"
    );
    let e = bind(&mpc, 0, &approach(false)).unwrap_err();
    assert!(
        e.to_string()
            .contains("disabled but the team plan has an approach task"),
        "{e}"
    );
    let e = bind(&no_mpc, 2, &approach(false)).unwrap_err();
    assert!(
        matches!(
            e,
            BindError::Missing {
                robot: 2,
                role: "robot-control"
            }
        ),
        "{e}"
    );
    bind(&no_mpc, 1, &approach(false)).unwrap();
}

/// The robot's latched standstill and commanded wrench after stepping `exec` to `t`.
fn state(node: &RobotNode<MockHalParts>) -> (Option<&'static str>, f64) {
    let st = node.ctrl.status();
    (
        st.standstill.map(|r| r.name()),
        node.ctrl.wrench().map_or(0.0, |w| w.0.x),
    )
}

#[test]
fn the_logic_reaches_its_robot_alike_on_one_thread_and_across_the_queue() {
    let plan = TaskPlan::new(1, Duration::from_millis(400), None);
    let w = Vec3::new(3.0, 0.5, 0.0);
    let cfg = approach(false);

    // One thread: the logic hands the node its wrench and verdict directly.
    let mock = MockHal::new();
    let node = RefCell::new(mock_node(&mock, 0, 1));
    let ticks = Rc::new(Cell::new(0));
    let logic = RefCell::new(Scripted {
        ticks: ticks.clone(),
        wrench: w,
        verdict_at: 3,
    });
    let mut exec = Executor::new(Time::ZERO);
    bind_robot(
        &plan,
        RobotParts {
            index: 0,
            node: &node,
            hooks: NoHooks,
            logic: &logic,
            inbox: &node,
            approach: &cfg,
            live: always_live as fn() -> bool,
        },
    )
    .unwrap()
    .register_all(&mut exec)
    .unwrap();
    exec.step_until(Time::from_millis(60)).unwrap();
    assert_eq!(ticks.get(), 1, "logic at 50 ms");
    assert_eq!(state(&node.borrow()), (None, w.x));
    let detectable = {
        let c = RobotConfig::default().contact;
        c.shift_sigmas * c.noise_std_n
    };
    assert_eq!(
        node.borrow().ctrl.preload(),
        detectable,
        "scaled to the light object"
    );
    exec.step_until(Time::from_millis(260)).unwrap();
    assert_eq!(ticks.get(), 3);
    assert_eq!(state(&node.borrow()).0, Some("ObjectTooHeavy"));

    // Across the queue, as the real-time loop takes it: nothing until the loop applies it.
    let mock = MockHal::new();
    let mut node = mock_node(&mock, 0, 1);
    let queue = LogicQueue::new();
    let logic = RefCell::new(Scripted {
        ticks: Rc::new(Cell::new(0)),
        wrench: w,
        verdict_at: 1,
    });
    {
        let mut side = Executor::new(Time::ZERO);
        let bound = bind_robot(
            &plan,
            RobotParts {
                index: 0,
                node: &mut node,
                hooks: NoHooks,
                logic: &logic,
                inbox: &queue,
                approach: &cfg,
                live: always_live as fn() -> bool,
            },
        )
        .unwrap();
        let (spec, _control) = bound.control.unwrap();
        assert_eq!(spec.role.name(), "robot-control");
        for (spec, task) in bound.background {
            runtime::nodes::robot_task::register_background(&mut side, &spec, task).unwrap();
        }
        side.step_until(Time::from_millis(60)).unwrap();
    }
    assert_eq!(state(&node), (None, 0.0), "not applied yet");
    assert_eq!(node.ctrl.preload(), RobotConfig::default().modes.preload);
    queue.apply(&mut node);
    node.tick(Time::from_millis(70));
    assert_eq!(state(&node), (Some("ObjectTooHeavy"), w.x));
    assert_eq!(node.ctrl.preload(), detectable);
}

#[test]
fn a_lost_robot_runs_none_of_its_tasks_and_every_end_zeroes_its_wheels() {
    let plan = TaskPlan::new(1, Duration::from_millis(400), None);
    let mock = MockHal::new();
    let node = RefCell::new(mock_node(&mock, 0, 1));
    let ticks = Rc::new(Cell::new(0));
    let logic = RefCell::new(Scripted {
        ticks: ticks.clone(),
        wrench: Vec3::new(1.0, 0.0, 0.0),
        verdict_at: u32::MAX,
    });
    let alive = Rc::new(Cell::new(true));
    let a = alive.clone();
    let reports = Rc::new(Cell::new(0u32));
    let r = reports.clone();
    let cfg = approach(false);
    let mut exec = Executor::new(Time::ZERO);
    bind_robot(
        &plan,
        RobotParts {
            index: 0,
            node: &node,
            hooks: move |_: &mut RobotNode<MockHalParts>, _: &_| r.set(r.get() + 1),
            logic: &logic,
            inbox: &node,
            approach: &cfg,
            live: move || a.get(),
        },
    )
    .unwrap()
    .register_all(&mut exec)
    .unwrap();
    exec.step_until(Time::from_millis(195)).unwrap();
    assert_eq!((reports.get(), ticks.get()), (20, 2));
    alive.set(false);
    exec.step_until(Time::from_millis(995)).unwrap();
    assert_eq!(
        (reports.get(), ticks.get()),
        (20, 2),
        "a lost robot's tasks stop"
    );
    let stops = mock.motors.stop_count();
    exec.stop(Time::from_millis(995));
    assert_eq!(mock.motors.stop_count(), stops + 1, "the safe state ran");
    assert!(mock.motors.is_stopped());
}
