//! The robots' own no-progress watch (runtime's logic node): a team whose robots are all in Push
//! while the object does not advance along its path stops with `NoProgress` after
//! `safety::NO_PROGRESS_LIMIT_S` of such pushing — in the robots, so a run over LCM or on the
//! hardware ends with that standstill instead of its time limit — and a team that moves its
//! object, however slowly, or that is not all pushing, is never stopped by it.

use control::logic::ControlLogic;
use estimation::PoseFilter;
use hal::{Time, TrackingFrame};
use runtime::nodes::logic::LogicNode;
use safety::{NO_PROGRESS_LIMIT_S, StandstillReason};
use std::cell::RefCell;
use std::rc::Rc;

/// When (s) one replica of rect-square's logic says `NoProgress`, over `seconds` of two robots
/// in `mode` pushing an object that moves along the path's first leg at `speed` (m/s).
fn stopped_at(speed: f64, mode: comms::Mode, seconds: f64) -> Option<f64> {
    let s = scenario::builtin::builtin("rect-square").unwrap();
    let path = s.path_poses().unwrap();
    let net = comms::InProcessNetwork::new(comms::FaultConfig::default(), 3).unwrap();
    let frame = Rc::new(RefCell::new(TrackingFrame {
        stamp: Time::ZERO,
        delivered: Time::ZERO,
        seq: 0,
        object: None,
        robots: vec![None; 4],
    }));
    let f = frame.clone();
    let mut node = LogicNode::new(
        ControlLogic::new(
            s.logic.clone(),
            path.clone(),
            &s.object().unwrap().shape,
            None,
        )
        .unwrap(),
        PoseFilter::new(s.robot.object_filter.clone()).unwrap(),
        Box::new(move |_now: Time| f.borrow().clone()),
        Box::new(net.endpoint(runtime::channels::logic_id(0))),
        runtime::nodes::logic::TeamForces {
            robots: 4,
            offset: s.robots.contact_params().offset(),
            max_force: s.robots.max_force,
        },
    )
    .unwrap();
    let mut pushers: Vec<comms::InProcessBus> = (0..2)
        .map(|i| net.endpoint(runtime::channels::robot_node_id(i)))
        .collect();
    let start = path[0];
    for k in 0..(seconds * 50.0) as u64 {
        let t = Time::from_millis(20 * k);
        let x = t.as_secs_f64();
        {
            let mut f = frame.borrow_mut();
            f.stamp = t;
            f.delivered = t;
            f.seq = k + 1;
            f.object = Some(geometry::Pose2::new(
                start.x + speed * x,
                start.y,
                start.theta,
            ));
        }
        for (i, bus) in pushers.iter_mut().enumerate() {
            use comms::Bus;
            let status = comms::RobotStatusMsg {
                robot: i as u32,
                stamp: x,
                mode,
                formation: Some(1),
                in_contact: true,
                near_target: true,
                f_des: 1.0,
                f_meas: 0.7,
                pose: [start.x - 0.4, start.y + 0.1 * (i as f64 - 0.5), start.theta],
                lateral_error: 0.0,
                orientation_error: 0.0,
                // Inside the formation's reach: the too-heavy verdict stays out of it.
                allocation_infeasible: false,
                standstill: None,
            };
            bus.publish(
                runtime::channels::STATUS,
                comms::Message::RobotStatus(status),
            )
            .unwrap();
        }
        net.set_time(x);
        if k % 5 == 2 {
            node.tick(t);
            if let Some(reason) = node.verdict() {
                let StandstillReason::NoProgress {
                    pushed_s,
                    advanced_m,
                    min_advance_m,
                } = reason
                else {
                    panic!("{reason}");
                };
                assert!(pushed_s >= NO_PROGRESS_LIMIT_S && advanced_m < min_advance_m);
                assert!(reason.to_string().contains("no progress"), "{reason}");
                return Some(x);
            }
        }
    }
    None
}

#[test]
fn a_team_that_pushes_an_object_that_stands_stops_after_the_limit() {
    let t = stopped_at(0.0, comms::Mode::Push, NO_PROGRESS_LIMIT_S + 10.0).expect("stopped");
    // The count starts with the first tick that hears the whole team push (within a period).
    assert!(
        (NO_PROGRESS_LIMIT_S..=NO_PROGRESS_LIMIT_S + 0.5).contains(&t),
        "{t}"
    );
}

#[test]
fn a_creeping_object_or_a_team_not_all_pushing_is_never_stopped_by_it() {
    // 1 mm/s: a centimetre every 10 s restarts the count.
    assert_eq!(
        stopped_at(0.001, comms::Mode::Push, 2.5 * NO_PROGRESS_LIMIT_S),
        None
    );
    // Robots navigating (mode 1), the object standing: set-up makes no progress by design.
    assert_eq!(
        stopped_at(0.0, comms::Mode::Navigate, 2.5 * NO_PROGRESS_LIMIT_S),
        None
    );
}
