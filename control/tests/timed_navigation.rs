//! A timed trajectory (a team plan's) is tracked in time: the robot waits where the plan waits —
//! which a path of its own would not — keeps to the planned position over time, and hands over to
//! the final leg at the trajectory's end; the ticks allocate nothing.

#[path = "support/robot_world.rs"]
mod world;

use control::approach::ApproachTask;
use control::robot::{
    ApproachEvent, Assignment, Mode, RobotConfig, RobotController, sample_trajectory,
};
use geometry::{Pose2, Vec2};
use world::{Formation, OBJECT_START, World};

testalloc::install!();

/// A wait of 2 s where the robot stands, then two legs at 0.15 m/s to slot 0's pre-contact pose.
fn schedule(goal: Vec2) -> (Vec<Vec2>, Vec<f64>) {
    let start = goal + Vec2::new(-0.5, -0.3);
    let corner = goal + Vec2::new(-0.5, 0.0);
    let points = vec![start, start, corner, goal];
    let times = vec![0.0, 2.0, 2.0 + 0.3 / 0.15, 4.0 + 0.5 / 0.15];
    (points, times)
}

/// A robot at the start of [`schedule`]'s trajectory to slot 0's pre-contact pose, assigned it
/// with the plan's time zero now: the world, the controller, the points, their times, time zero.
fn on_schedule(cfg: &RobotConfig) -> (World, RobotController, Vec<Vec2>, Vec<f64>, hal::Time) {
    let probe = World::new(Pose2::identity());
    let five = Formation::five(&probe);
    let goal = five.pre_contact_w(&OBJECT_START, cfg.modes.standoff);
    let (points, times) = schedule(goal.position());
    let world = World::new(Pose2::new(points[0].x, points[0].y, goal.theta));
    let mut ctrl = world.controller(cfg.clone());
    let t0 = world.now();
    let a = Assignment::timed(
        1,
        0,
        &five.columns(),
        &five.f_max,
        five.places[0],
        &points,
        &times,
        t0,
    )
    .unwrap();
    ctrl.assign(a);
    (world, ctrl, points, times, t0)
}

#[test]
fn the_robot_waits_where_the_plan_waits_and_keeps_to_its_schedule() {
    let cfg = RobotConfig::default();
    let (mut world, mut ctrl, points, times, t0) = on_schedule(&cfg);
    world.mock.motors.set_recording(false);
    let (mut worst_wait, mut worst_track, mut allocations, mut navigating) = (0.0, 0.0, 0, 0);
    let mut reached_approach = None;
    for _ in 0..1200 {
        world.advance(&mut ctrl);
        let (_, n) = testalloc::count(|| ctrl.tick(&mut world.hal));
        let t = world.now().secs_since(t0);
        let p = world.robot.position();
        if ctrl.mode() == Mode::Navigate {
            allocations += n;
            navigating += 1;
        }
        if (0.3..1.9).contains(&t) {
            worst_wait = f64::max(worst_wait, (p - points[0]).norm());
        }
        if (2.5..times[3]).contains(&t) {
            let (want, _) = sample_trajectory(&points, &times, t);
            worst_track = f64::max(worst_track, (p - want).norm());
        }
        if ctrl.mode() == Mode::Approach && reached_approach.is_none() {
            reached_approach = Some(t);
        }
    }
    assert!(worst_wait < 0.01, "moved {worst_wait:.3} m during the wait");
    assert!(worst_track < 0.05, "{worst_track:.3} m off the schedule");
    let at = reached_approach.expect("the final leg takes over at the trajectory's end");
    assert!(
        at > times[3] - 0.5,
        "at the pre-contact pose at {at:.2} s, before its time"
    );
    assert!(navigating > 500);
    assert_eq!(
        allocations, 0,
        "{allocations} allocations in {navigating} Navigate ticks"
    );
}

/// The same points as a path: the robot drives at once (why a team plan needs the times).
#[test]
fn the_same_points_without_times_are_driven_at_once() {
    let cfg = RobotConfig::default();
    let probe = World::new(Pose2::identity());
    let five = Formation::five(&probe);
    let goal = five.pre_contact_w(&OBJECT_START, cfg.modes.standoff);
    let (points, _) = schedule(goal.position());
    let mut world = World::new(Pose2::new(points[0].x, points[0].y, goal.theta));
    let mut ctrl = world.controller(cfg);
    let a = Assignment::new(1, 0, &five.columns(), &five.f_max, five.places[0], &points).unwrap();
    ctrl.assign(a);
    for _ in 0..190 {
        world.step(&mut ctrl);
    }
    assert!((world.robot.position() - points[0]).norm() > 0.1);
}

/// With the approach MPC driving the last stretch, the plan is still kept in time: the MPC's
/// reference is the plan's own timing (a waiting teammate's plan relies on it), and the MPC
/// drives the whole hand-over stretch without handing back.
#[test]
fn the_approach_mpc_keeps_to_the_schedule_too() {
    let mut cfg = RobotConfig::default();
    cfg.approach.enabled = true;
    let (mut world, mut ctrl, points, times, t0) = on_schedule(&cfg);
    let mut task = ApproachTask::new(&cfg.approach, ctrl.approach_link()).unwrap();
    let (mut worst_track, mut reached_approach, mut events) = (0.0, None, Vec::new());
    for k in 0..1200u64 {
        let report = world.step(&mut ctrl);
        if let Some(e) = report.approach {
            events.push(e);
        }
        let t = world.now().secs_since(t0);
        // The MPC drives the last 0.4 m: from about 1.6 s before the plan's end.
        if ctrl.status().mpc.driving && t < times[3] {
            let (want, _) = sample_trajectory(&points, &times, t);
            worst_track = f64::max(worst_track, (world.robot.position() - want).norm());
        }
        if ctrl.mode() == Mode::Approach && reached_approach.is_none() {
            reached_approach = Some(t);
        }
        if k.is_multiple_of(10) {
            let _ = task.run(world.now());
        }
    }
    assert!(ctrl.status().mpc.mpc_ticks > 100, "{:?}", ctrl.status().mpc);
    assert!(
        worst_track < 0.05,
        "{worst_track:.3} m off the schedule while the MPC drove"
    );
    let at = reached_approach.expect("the pre-contact pose is reached");
    assert!(
        at > times[3] - 0.5,
        "at the pre-contact pose at {at:.2} s, before its time ({:.2} s)",
        times[3]
    );
    assert!(
        !events
            .iter()
            .any(|e| matches!(e, ApproachEvent::MpcStale { .. })),
        "{events:?}"
    );
    let stretch = events.iter().find_map(|e| match e {
        ApproachEvent::SwitchedToCautious { mpc_distance, .. } => Some(*mpc_distance),
        _ => None,
    });
    assert!(
        stretch.is_some_and(|d| d >= cfg.approach.handover_distance - 0.03),
        "the MPC drove {stretch:?} m"
    );
}
