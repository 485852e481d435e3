//! The hardware robot's real-time release ([`NodeRtBody`] in the team plan's `Control(0)` task
//! as `robot::add_robot_task` registers it, what `run_node_rt` runs on the driver) allocates
//! nothing with its traffic going through the bridge: team statuses and the desired wrench in,
//! its status out, an assignment handed over mid-way — while the bridge's pump forwards on its
//! own thread (and allocates there, which is its job). Counted with a global allocator that
//! counts only on the thread under test, only inside the release (feature `lcm`, where the
//! robot binary's code is).
#![cfg(feature = "lcm")]

use comms::bridge::{BridgeConfig, bridge};
use comms::{Bus, DesiredWrenchMsg, InProcessNetwork, Message, RobotStatusMsg};
use control::robot::{Assignment, RobotConfig, RobotController, TickReport};
use crossbeam::queue::ArrayQueue;
use geometry::{Polygon, Vec2};
use hal::Clock;
use robot::{ExitCause, ExitRecord, NodeRtBody, RobotTaskIo, ThreadWatch, add_robot_task};
use runtime::channels;
use runtime::channels::{LOGIC_ID, robot_node_id};
use runtime::executor::Executor;
use runtime::nodes::robot::{PeerOptions, RobotNode};
use runtime::plan::{Role, TaskPlan};
use runtime::rt::bench::{OBJECT, ROBOT, object_path, one_frame_per_tick};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

testalloc::install!();

fn status(robot: u32, stamp: f64) -> Message {
    Message::RobotStatus(RobotStatusMsg {
        robot,
        stamp,
        mode: comms::Mode::Idle,
        formation: None,
        in_contact: false,
        near_target: false,
        f_des: 0.0,
        f_meas: 0.0,
        pose: [3.0 + f64::from(robot), 3.0, 0.0],
        lateral_error: 0.0,
        orientation_error: 0.0,
        allocation_infeasible: false,
        standstill: None,
    })
}

#[test]
fn the_robots_release_does_not_allocate_with_its_traffic_on_the_bridge() {
    let shape = Polygon::rectangle(0.6, 0.4).unwrap();
    let set = geometry::FeasibleSet::new(&shape, &geometry::ContactParams::default()).unwrap();
    let mock = hal::mock::MockHal::new();
    mock.motors.set_recording(false);
    mock.load_cell.set_constant(Some(0.3));
    let clock = mock.clock.clone();
    one_frame_per_tick(&mock, ROBOT, OBJECT);
    let ctrl = RobotController::new(0, RobotConfig::default(), &shape, 0.2, object_path()).unwrap();
    let net = InProcessNetwork::perfect();
    // Robot nodes, the logic: their ids as in a run (statuses and the wrench are filed by sender).
    let (rt_bus, pump) = bridge(
        Box::new(net.endpoint(robot_node_id(0))),
        BridgeConfig::default(),
    )
    .unwrap();
    let mut node = RobotNode::new(0, 3, ctrl, mock.hal(), Box::new(rt_bus)).unwrap();
    node.set_peer_options(PeerOptions {
        restamp_on_receipt: true,
        silent_peer_timeout: Some(0.15),
    });
    let mut peers = [
        net.endpoint(robot_node_id(1)),
        net.endpoint(robot_node_id(2)),
    ];
    let mut logic = net.endpoint(LOGIC_ID);
    let mut rx_status = logic.subscribe(channels::STATUS).unwrap();

    let target = set.closest(Vec2::new(-10.0, 0.0)).unwrap();
    let assignment = |formation| {
        Assignment::new(formation, 0, &[target.generator()], &[5.0], target, &[]).unwrap()
    };
    let assignments = ArrayQueue::new(8);
    assignments.push(assignment(1)).unwrap();
    let events = ArrayQueue::<TickReport>::new(64);
    let events_dropped = AtomicU64::new(0);
    let stop = AtomicBool::new(false);
    let pump_stop = AtomicBool::new(false);
    let exit = ExitRecord::new();
    let threads = ThreadWatch::default();
    let (counted, statuses) = std::thread::scope(|s| {
        s.spawn(|| {
            let pump = pump;
            pump.run(&pump_stop, Duration::from_millis(1));
        });
        let body = NodeRtBody {
            node: &mut node,
            assignments: &assignments,
            logic: None,
            events: &events,
            events_dropped: &events_dropped,
            clock: &clock,
            ticks: None,
            stop: &stop,
        };
        // The release as the real-time driver runs it: the team plan's Control(0) task with
        // its overrun policy and safe state (robot::add_robot_task), one release per step.
        let team = TaskPlan::new(3, Duration::from_millis(500), None);
        let mut plan = Executor::new(clock.now() + Duration::from_millis(10));
        add_robot_task(
            &mut plan,
            team.spec(Role::Control(0)).unwrap(),
            body,
            RobotTaskIo {
                exit: &exit,
                threads: &threads,
                fault: None,
            },
        )
        .unwrap();
        let mut statuses = 0;
        let mut counted = 0;
        for k in 0..400u64 {
            // The rest of the team and the control logic, outside the counted window.
            clock.advance(Duration::from_millis(10));
            let t = clock.now().as_secs_f64();
            for (i, p) in peers.iter_mut().enumerate() {
                p.publish(channels::STATUS, status(i as u32 + 1, t))
                    .unwrap();
            }
            if k % 10 == 0 {
                logic
                    .publish(
                        channels::WRENCH,
                        Message::DesiredWrench(DesiredWrenchMsg {
                            stamp: t,
                            f_d: [1.0, 0.0, 0.0],
                            lookahead: vec![[0.1, 0.0, 0.0]; 4],
                            progress: 0.0,
                            finished: false,
                        }),
                    )
                    .unwrap();
            }
            if k == 250 {
                assignments.push(assignment(2)).unwrap();
            }
            net.advance(0.01);
            // Give the pump its turn, as the loop's period would.
            std::thread::sleep(Duration::from_millis(2));
            // Warm-up first: the first publish on a channel keeps its name.
            let measure = k >= 50;
            if measure {
                testalloc::start();
            }
            let runs = plan.step_until(clock.now());
            if measure {
                counted += testalloc::stop();
            }
            assert_eq!(runs.unwrap(), 1, "one release per period");
            statuses += rx_status.drain().len();
        }
        pump_stop.store(true, Ordering::SeqCst);
        // Its end runs the safe state (outside the counted window: logging it allocates).
        plan.stop(clock.now());
        (counted, statuses)
    });
    assert_eq!(counted, 0, "allocations in 350 releases");
    assert!(
        statuses > 300,
        "{statuses} of the robot's statuses crossed the bridge"
    );
    let st = node.ctrl.status();
    assert_eq!(
        st.formation_id,
        Some(2),
        "the assignment handed over mid-way"
    );
    assert_eq!(st.standstill, None, "the robot stayed out of standstill");
    assert_eq!(events_dropped.load(Ordering::Relaxed), 0);
    // The plan's end was the safe state's: wheels zeroed.
    assert!(mock.motors.is_stopped());
    assert_eq!(exit.get().map(|e| e.cause), Some(ExitCause::Driver));
}
