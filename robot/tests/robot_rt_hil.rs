//! The hardware robot's real-time path against the HIL rig, on the wall clock: the robot node
//! (the `RobotNode` of `cotransport-robot --hal can --tracking can`) on CAN motors, load cell and
//! pose frames over an in-memory CAN bus, ticked by `run_node_rt` at 100 Hz; the rig plays the
//! plant at its own rate on another thread; the desired wrench arrives on the node's bus and its
//! status goes out there. It must reach Push (feature `lcm`, where the robot binary's code is).
#![cfg(feature = "lcm")]

use comms::bridge::{BridgeConfig, bridge};
use comms::{Bus, DesiredWrenchMsg, InProcessNetwork, Message};
use control::approach::ApproachTaskConfig;
use control::robot::{Assignment, Mode, RobotController};
use geometry::{Pose2, Vec2};
use hal::can::{CanBus, CanNode, CanNodeConfig, InMemoryBus, UdpCanBus};
use hal::{Hal, MonotonicClock};
use hil_rig::{HilRig, RigConfig, run_wall_clock};
use rand::SeedableRng;
use robot::{NodeRtIo, NodeRtOptions, NodeRtReport, run_node_rt};
use runtime::channels;
use runtime::nodes::robot::RobotNode;
use runtime::rt::RtConfig;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

#[test]
fn robot_rt_loop_over_can_reaches_push_against_the_rig() {
    let (robot_can, rig_can) = InMemoryBus::pair(256);
    reaches_push_against_the_rig(robot_can, rig_can);
}

/// The same over UDP in the cannelloni format on the loopback interface, as
/// `cotransport-robot --hal can --iface udp:HOST:PORT` talks to `cotransport-hil-rig --iface
/// udp:HOST:PORT`.
#[test]
fn robot_rt_loop_over_can_on_udp_reaches_push_against_the_rig() {
    let rig_can = UdpCanBus::serve("127.0.0.1:0", hal::Device::Motors).unwrap();
    let at = rig_can.local_addr().unwrap().to_string();
    let robot_can = UdpCanBus::connect(&at, hal::Device::Motors).unwrap();
    reaches_push_against_the_rig(robot_can, rig_can);
}

fn reaches_push_against_the_rig<R, G>(robot_can: R, rig_can: G)
where
    R: CanBus + Send + 'static,
    G: CanBus + Send,
{
    let s = scenario::builtin::builtin(scenario::builtin::DEFAULT).unwrap();
    let object = s.object().unwrap();
    let set = s.feasible_set().unwrap();
    let params = s.sim_params().unwrap();
    let cfg = s.robot_config_for_sim().unwrap();
    let object_pose = s.path_poses().unwrap()[0];
    // As the rig's loopback: behind the middle of the left edge, 0.25 m back from pre-contact.
    let target = set.closest(Vec2::new(-10.0, 0.0)).unwrap();
    let normal_w = object_pose.rotate(target.normal);
    let pre =
        object_pose.transform_point(target.robot_center) - normal_w * (cfg.modes.standoff + 0.25);
    let start = Pose2::new(pre.x, pre.y, object_pose.theta + target.heading);
    let world = sim::SimWorld::new(
        &params,
        &object.shape,
        object_pose,
        &[start],
        sim::load_cell::SimRng::seed_from_u64(1),
    )
    .unwrap();
    let mut rig = HilRig::new(
        Arc::new(Mutex::new(world)),
        0,
        rig_can,
        RigConfig::default(),
    )
    .unwrap();

    let clock = MonotonicClock::new();
    let (m, l, t) =
        CanNode::split_with_tracking(robot_can, clock, CanNodeConfig::default()).unwrap();
    let mut ctrl = RobotController::new(
        0,
        cfg,
        &object.shape,
        s.robots.contact_params().offset(),
        s.logic_path().unwrap(),
    )
    .unwrap();
    ctrl.assign(
        Assignment::new(
            1,
            0,
            &[target.generator()],
            &[s.robots.max_force],
            target,
            &[],
        )
        .unwrap(),
    );
    let net = InProcessNetwork::perfect();
    // As the robot binary: the node on the real-time side of a bridge, its pump in the loop.
    let (rt_bus, pump) = bridge(Box::new(net.endpoint(100)), BridgeConfig::default()).unwrap();
    let mut node = RobotNode::new(0, 1, ctrl, Hal::new(m, l, t, clock), Box::new(rt_bus)).unwrap();
    let rx_assign = net.endpoint(100).subscribe("ASSIGNMENT_0").unwrap();
    // The wrench counts only from the control logic's id (runtime::channels).
    let mut logic = net.endpoint(runtime::channels::LOGIC_ID);
    let mut rx_status = logic.subscribe(channels::STATUS).unwrap();
    let f = target.generator() * 2.0;

    let approach = ApproachTaskConfig::default();
    assert!(approach.enabled, "the default runs the approach MPC");
    let stop = AtomicBool::new(false);
    let exit = robot::ExitRecord::new();
    let mut best_mode = Mode::Navigate;
    let mut statuses = 0u64;
    let seconds = 20.0;
    let robot_rt = RtConfig {
        rate_hz: 100.0,
        priority: None,
        cpu: None,
        lock_memory: false,
        spin_us: 0,
    };
    let rig_rt = RtConfig {
        rate_hz: 1.0 / params.dt_s,
        ..robot_rt.clone()
    };
    let report = std::thread::scope(|sc| {
        let rig_thread = sc.spawn(|| run_wall_clock(&mut rig, rig_rt, Some(seconds), &stop));
        let slow = |now: hal::Time| {
            // The control logic's part: the desired wrench, 10 Hz.
            let _ = logic.publish(
                channels::WRENCH,
                Message::DesiredWrench(DesiredWrenchMsg {
                    stamp: now.as_secs_f64(),
                    f_d: [f.x, f.y, f.z],
                    lookahead: vec![],
                    progress: 0.0,
                    finished: false,
                }),
            );
            while let Some(env) = rx_status.try_recv() {
                if let Message::RobotStatus(st) = env.msg {
                    statuses += 1;
                    if st.mode == Mode::Push {
                        best_mode = st.mode;
                        stop.store(true, Ordering::Relaxed);
                    } else if st.mode == Mode::Contact && best_mode != Mode::Push {
                        best_mode = st.mode;
                    }
                }
            }
        };
        let report = run_node_rt(
            &mut node,
            NodeRtIo {
                pump,
                assignments: rx_assign,
                set: &set,
                // The control logic's part, scripted: its wrench goes over the bus.
                logic: &std::cell::RefCell::new(slow),
                // The default: the approach MPC on the side thread, in the plan's slot.
                approach: &approach,
            },
            robot_rt.clone(),
            NodeRtOptions {
                plan: &runtime::plan::TaskPlan::new(
                    1,
                    std::time::Duration::from_millis(500),
                    Some(std::time::Duration::from_secs_f64(approach.mpc.dt)),
                ),
                ticks: Some((seconds * 100.0) as u64),
                stop: &stop,
                exit: &exit,
                fault: None,
            },
            clock,
        );
        stop.store(true, Ordering::Relaxed);
        rig_thread.join().unwrap().unwrap();
        report.unwrap()
    });
    let NodeRtReport {
        rt: report,
        bridge,
        exit: loop_exit,
        ..
    } = report;
    // It stopped on request, in its safe state.
    let loop_exit = loop_exit.expect("the safe state ran");
    assert_eq!(loop_exit.cause, robot::ExitCause::Requested);
    assert!(loop_exit.motors_stopped);
    assert!(report.ticks > 10, "{report}");
    assert!(bridge.published > 10 && bridge.received > 0, "{bridge:?}");
    assert_eq!(
        (bridge.outbound_dropped, bridge.inbound_dropped),
        (0, 0),
        "{bridge:?}"
    );
    assert!(statuses > 10, "{statuses} statuses");
    let mpc = node.ctrl.status().mpc;
    assert!(mpc.mpc_ticks > 0, "the approach MPC never drove: {mpc:?}");
    assert_eq!(
        best_mode,
        Mode::Push,
        "robot ended in {}: {report}",
        node.ctrl.mode()
    );
}
