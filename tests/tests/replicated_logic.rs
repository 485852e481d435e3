//! Every robot runs its own replica of the control logic: in process the replicas see the same
//! tracking frames, so their wrenches must agree at every tick (tolerance 1e-12 N, float
//! round-off only), and a lossy network cannot take a robot's wrench away (it never crosses the
//! network). The replicas identify the object's load from the same statuses, so the estimate
//! (and the wrench made from it) agrees too.

use control::logic::ControlLogic;
use estimation::PoseFilter;
use hal::{Time, TrackingFrame};
use runtime::nodes::logic::LogicNode;
use std::cell::RefCell;
use std::rc::Rc;

#[test]
fn replicas_fed_the_same_frames_agree_at_every_tick() {
    let s = scenario::builtin::builtin("rect-square").unwrap();
    let path = s.path_poses().unwrap();
    let net = comms::InProcessNetwork::new(comms::FaultConfig::default(), 3).unwrap();
    // The object creeps along the path's first pose with a little wobble; 50 Hz frames.
    let frame = Rc::new(RefCell::new(TrackingFrame {
        stamp: Time::ZERO,
        delivered: Time::ZERO,
        seq: 0,
        object: None,
        robots: vec![None; 4],
    }));
    let mut replicas: Vec<LogicNode> = (0..4)
        .map(|i| {
            let f = frame.clone();
            LogicNode::new(
                ControlLogic::new(
                    s.logic.clone(),
                    path.clone(),
                    &s.object().unwrap().shape,
                    None,
                )
                .unwrap(),
                PoseFilter::new(s.robot.object_filter.clone()).unwrap(),
                Box::new(move |_now: Time| f.borrow().clone()),
                Box::new(net.endpoint(runtime::channels::logic_id(i))),
                runtime::nodes::logic::TeamForces {
                    robots: 4,
                    offset: s.robots.contact_params().offset(),
                    max_force: s.robots.max_force,
                },
            )
            .unwrap()
        })
        .collect();
    // Two robots behind the object push it, their statuses broadcast at 100 Hz.
    let mut pushers: Vec<comms::InProcessBus> = (0..2)
        .map(|i| net.endpoint(runtime::channels::robot_node_id(i)))
        .collect();
    let start = path[0];
    let mut compared = 0;
    for k in 0..600u64 {
        let t = Time::from_millis(20 * k);
        {
            let mut f = frame.borrow_mut();
            let x = t.as_secs_f64();
            f.stamp = t;
            f.delivered = t;
            f.seq = k + 1;
            f.object = Some(geometry::Pose2::new(
                start.x + 0.01 * x,
                start.y + 0.003 * (1.3 * x).sin(),
                start.theta + 0.02 * (0.7 * x).sin(),
            ));
        }
        for (i, bus) in pushers.iter_mut().enumerate() {
            use comms::Bus;
            let x = t.as_secs_f64();
            let status = comms::RobotStatusMsg {
                robot: i as u32,
                stamp: x,
                mode: comms::Mode::Push,
                formation: Some(1),
                in_contact: x > 2.0,
                near_target: true,
                f_des: 1.0,
                f_meas: 0.8 + 0.3 * (0.9 * x + i as f64).sin(),
                pose: [start.x - 0.4, start.y + 0.1 * (i as f64 - 0.5), start.theta],
                lateral_error: 0.0,
                orientation_error: 0.0,
                allocation_infeasible: false,
                standstill: None,
            };
            for _ in 0..2 {
                bus.publish(
                    runtime::channels::STATUS,
                    comms::Message::RobotStatus(status.clone()),
                )
                .unwrap();
            }
        }
        net.set_time(t.as_secs_f64());
        if k % 5 == 2 {
            let w: Vec<_> = replicas
                .iter_mut()
                .map(|r| {
                    r.tick(t);
                    r.wrench()
                })
                .collect();
            if let Some(w0) = w[0] {
                for wi in &w[1..] {
                    let wi = wi.expect("every replica has seen the object");
                    assert!((wi - w0).norm() <= 1e-12, "{wi} vs {w0} at {t:?}");
                }
                compared += 1;
            }
        }
    }
    assert!(compared > 100, "compared {compared} ticks");
    let loads: Vec<_> = replicas.iter().map(|r| *r.logic().load()).collect();
    assert!(
        loads[0].friction_force > 0.0,
        "the pushes taught something: {loads:?}"
    );
    assert!(loads.iter().all(|l| *l == loads[0]), "{loads:?}");
}
