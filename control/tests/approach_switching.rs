//! The robot controller and the approach task stepped together on the closed-loop fake world
//! (tests/support): in Navigate the MPC drives (its commands within the navigation speed and
//! the MPC's acceleration limit), near the pre-contact pose it switches off and the cautious
//! approach runs until the load cell reports contact; a task that stops publishing leaves the
//! fallback law driving; NaN never reaches the wheels.

#[path = "support/robot_world.rs"]
mod world;

use control::approach::{ApproachTask, PublishedCommand, TaskOutcome};
use control::robot::{ApproachEvent, Assignment, Mode, RobotConfig, TransitionReason, Unusable};
use geometry::{Pose2, Vec2, wrap_angle};
use world::{DT, Formation, World};

/// Ticks per MPC step (the task runs every 10th tick, after the controller, as the plan does).
const TICKS_PER_STEP: u64 = 10;

struct Run {
    events: Vec<(f64, ApproachEvent)>,
    switch_error: Option<(f64, f64)>,
    contact_at: Option<f64>,
    max_speed: f64,
    max_mpc_accel: f64,
    /// Straight distance from the start to the pre-contact pose, m.
    start_distance: f64,
}

/// The robot's commanded world velocity this tick (from the wheels it was sent).
fn commanded_velocity(world: &World) -> Vec2 {
    let w = world.mock.motors.last_command().unwrap_or([0.0; 4]);
    let t = world.mecanum.forward(&w);
    world.robot.rotate(Vec2::new(t.vx, t.vy))
}

fn drive(start: Pose2, waypoints: &[Vec2], task_until_s: f64, max_s: f64) -> Run {
    drive_with_object(start, waypoints, Vec2::zeros(), task_until_s, max_s)
}

fn drive_with_object(
    start: Pose2,
    waypoints: &[Vec2],
    object_velocity: Vec2,
    task_until_s: f64,
    max_s: f64,
) -> Run {
    let cfg = RobotConfig::default();
    let mut world = World::new(start);
    world.object_velocity = object_velocity;
    let formation = Formation::five(&world);
    let mut ctrl = world.controller(cfg.clone());
    let mut task = ApproachTask::new(&cfg.approach, ctrl.approach_link()).unwrap();
    let a = Assignment::new(
        1,
        0,
        &formation.columns(),
        &formation.f_max,
        formation.places[0],
        waypoints,
    )
    .unwrap();
    ctrl.assign(a);
    let mut run = Run {
        events: Vec::new(),
        switch_error: None,
        contact_at: None,
        max_speed: 0.0,
        max_mpc_accel: 0.0,
        start_distance: (world.robot.position()
            - formation
                .pre_contact_w(&world.object, cfg.modes.standoff)
                .position())
        .norm(),
    };
    let mut prev: Option<Vec2> = None;
    let mut k = 0u64;
    while (k as f64) * DT < max_s {
        let report = world.step(&mut ctrl);
        let t = k as f64 * DT;
        if let Some(e) = report.approach {
            run.events.push((t, e));
        }
        if let Some(tr) = report.transition {
            if tr.reason == TransitionReason::PreContactReached {
                // Against the world's true poses, not the controller's estimates.
                let goal = formation.pre_contact_w(&world.object, cfg.modes.standoff);
                run.switch_error = Some((
                    (world.robot.position() - goal.position()).norm(),
                    wrap_angle(world.robot.theta - goal.theta).abs(),
                ));
            }
            if tr.reason == TransitionReason::ContactDetected {
                run.contact_at = Some(t);
                break;
            }
        }
        let v = commanded_velocity(&world);
        let status = ctrl.status();
        if status.mode == Mode::Navigate {
            run.max_speed = run.max_speed.max(v.norm());
            if status.mpc.driving
                && let Some(p) = prev
            {
                run.max_mpc_accel = run.max_mpc_accel.max((v - p).norm() / DT);
            }
        }
        prev = status.mpc.driving.then_some(v);
        if k.is_multiple_of(TICKS_PER_STEP) && t < task_until_s {
            let _ = task.run(world.now());
        }
        k += 1;
    }
    let usage = ctrl.status().mpc;
    assert!(usage.mpc_ticks > 0, "the MPC never drove: {usage:?}");
    run
}

#[test]
fn the_mpc_drives_to_the_pre_contact_pose_then_the_cautious_approach_to_contact() {
    let cfg = RobotConfig::default();
    let starts = [
        (Pose2::new(0.9, 1.2, 0.3), vec![]),
        (Pose2::new(1.0, 2.3, -1.0), vec![Vec2::new(1.3, 2.0)]),
        (
            Pose2::new(2.0, 0.6, 2.0),
            vec![Vec2::new(1.3, 0.9), Vec2::new(1.3, 1.5)],
        ),
        (Pose2::new(1.5, 1.6, 3.0), vec![]),
    ];
    for (start, wps) in starts {
        let run = drive(start, &wps, f64::INFINITY, 40.0);
        let (d, h) = run
            .switch_error
            .unwrap_or_else(|| panic!("from {start:?}: never reached the pre-contact pose"));
        // The switch is judged on the estimate; the world's truth is within rounding of it.
        assert!(
            d < cfg.modes.pre_contact_tolerance + 1e-3,
            "{start:?}: {d} m off"
        );
        assert!(
            h < cfg.modes.pre_contact_heading_tolerance + 1e-3,
            "{start:?}: {h} rad off"
        );
        assert!(run.contact_at.is_some(), "{start:?}: no contact");
        assert!(
            matches!(run.events.first(), Some((_, ApproachEvent::MpcEngaged))),
            "{start:?}: {:?}",
            run.events
        );
        let switched = run
            .events
            .iter()
            .filter(|(_, e)| matches!(e, ApproachEvent::SwitchedToCautious { .. }))
            .count();
        assert_eq!(switched, 1, "{start:?}: {:?}", run.events);
        // The MPC drives the last `approach.handover_distance` of the path without a break (at
        // least the straight distance, when the start is nearer than that).
        let stretch = run.events.iter().find_map(|(_, e)| match e {
            ApproachEvent::SwitchedToCautious { mpc_distance, .. } => Some(*mpc_distance),
            _ => None,
        });
        let wanted = cfg.approach.handover_distance.min(run.start_distance) - 0.02;
        assert!(
            stretch.is_some_and(|d| d >= wanted),
            "{start:?}: the MPC drove {stretch:?} m of the last stretch, wanted {wanted} m"
        );
        assert!(
            !run.events
                .iter()
                .any(|(_, e)| matches!(e, ApproachEvent::MpcStale { .. })),
            "{start:?}: the task ran every step, yet {:?}",
            run.events
        );
        assert!(
            run.max_speed <= cfg.modes.navigate_max_speed + 1e-9,
            "{start:?}: {} m/s",
            run.max_speed
        );
        // One tick's rounding of the ramp's start on top of the MPC's limit.
        assert!(
            run.max_mpc_accel <= cfg.approach.mpc.max_accel * 1.1 + 1e-9,
            "{start:?}: {} m/s²",
            run.max_mpc_accel
        );
    }
}

#[test]
fn the_mpc_follows_a_creeping_object_to_its_pre_contact_pose() {
    let cfg = RobotConfig::default();
    for v in [Vec2::new(0.01, 0.0), Vec2::new(0.0, -0.01)] {
        let run = drive_with_object(Pose2::new(0.9, 1.2, 0.3), &[], v, f64::INFINITY, 40.0);
        let (d, h) = run.switch_error.expect("the pre-contact pose is reached");
        // The object moves 0.1 mm per tick: the estimate the switch is judged on lags a little.
        assert!(
            d < cfg.modes.pre_contact_tolerance + 2e-3,
            "{v:?}: {d} m off"
        );
        assert!(h < cfg.modes.pre_contact_heading_tolerance + 1e-3);
        assert!(run.contact_at.is_some(), "{v:?}: no contact");
        assert!(run.max_speed <= cfg.modes.navigate_max_speed + 1e-9);
    }
}

#[test]
fn a_task_that_stops_leaves_the_fallback_law_driving() {
    let run = drive(Pose2::new(0.9, 1.2, 0.3), &[], 2.0, 40.0);
    let stale = run
        .events
        .iter()
        .find(|(_, e)| matches!(e, ApproachEvent::MpcStale { .. }))
        .copied()
        .expect("a stale event");
    // The last run is at 1.9 s (snapshot of that tick): stale once more than two steps old.
    assert!(stale.0 > 2.0 && stale.0 <= 2.15, "stale at {} s", stale.0);
    assert!(matches!(
        stale.1,
        ApproachEvent::MpcStale {
            reason: Unusable::Stale { .. }
        }
    ));
    assert!(run.switch_error.is_some() && run.contact_at.is_some());
}

#[test]
fn without_a_task_the_fallback_law_drives_and_counts() {
    let cfg = RobotConfig::default();
    let mut world = World::new(Pose2::new(0.9, 1.2, 0.3));
    let formation = Formation::five(&world);
    let mut ctrl = world.controller(cfg);
    ctrl.assign(formation.assignment(1));
    for _ in 0..4000 {
        let r = world.step(&mut ctrl);
        assert!(!matches!(r.approach, Some(ApproachEvent::MpcEngaged)));
        if ctrl.mode() == Mode::Approach {
            break;
        }
    }
    assert_eq!(ctrl.mode(), Mode::Approach);
    let usage = ctrl.status().mpc;
    assert_eq!(usage.mpc_ticks, 0);
    assert!(usage.fallback_ticks > 100, "{usage:?}");
}

#[test]
fn a_nan_command_never_reaches_the_wheels_and_a_nan_snapshot_publishes_nothing() {
    let cfg = RobotConfig::default();
    let mut world = World::new(Pose2::new(0.9, 1.2, 0.3));
    let formation = Formation::five(&world);
    let mut ctrl = world.controller(cfg.clone());
    let link = ctrl.approach_link();
    ctrl.assign(formation.assignment(1));
    for _ in 0..150 {
        world.step(&mut ctrl);
    }
    assert_eq!(ctrl.mode(), Mode::Navigate);
    let snap = link
        .snapshot()
        .expect("the controller publishes every tick");
    assert!(snap.wanted);
    link.publish(&PublishedCommand {
        stamp: snap.stamp,
        generation: snap.generation,
        dt: 0.1,
        start_velocity_w: Vec2::zeros(),
        start_omega: 0.0,
        velocity_w: Vec2::new(f64::NAN, 0.0),
        omega: 0.0,
    });
    for _ in 0..5 {
        world.step(&mut ctrl);
        let w = world.mock.motors.last_command().expect("a command");
        assert!(w.iter().all(|x| x.is_finite()), "{w:?}");
        assert!(!ctrl.status().mpc.driving);
    }

    // The task refuses a snapshot with NaN in it and publishes nothing.
    let (controller_end, task_end) = control::approach::approach_link();
    let mut bad = snap;
    bad.pose_w.x = f64::NAN;
    controller_end.publish(&bad);
    let mut task = ApproachTask::new(&cfg.approach, task_end).unwrap();
    assert!(matches!(task.run(bad.stamp), TaskOutcome::Skipped(_)));
    let mut controller_end = controller_end;
    assert_eq!(controller_end.latest(), None);
    assert_eq!(task.counters().published, 0);
}

/// The robot binary runs the controller and the task on different threads.
#[test]
fn the_controller_and_the_task_can_move_to_other_threads() {
    fn send<T: Send>() {}
    send::<ApproachTask>();
    send::<control::robot::RobotController>();
    send::<control::approach::ApproachLink>();
}

/// A re-plan while the MPC drives is a new path, not a failure of the MPC: the fallback law
/// bridges the one task period until the first command for the new path, with no hand-back
/// event and without the re-engagement hysteresis.
#[test]
fn a_new_path_while_the_mpc_drives_is_taken_up_without_a_hand_back() {
    let cfg = RobotConfig::default();
    let mut world = World::new(Pose2::new(0.9, 1.2, 0.3));
    let formation = Formation::five(&world);
    let mut ctrl = world.controller(cfg.clone());
    let mut task = ApproachTask::new(&cfg.approach, ctrl.approach_link()).unwrap();
    let assignment = |wps: &[Vec2]| {
        Assignment::new(
            1,
            0,
            &formation.columns(),
            &formation.f_max,
            formation.places[0],
            wps,
        )
        .unwrap()
    };
    ctrl.assign(assignment(&[]));
    let mut events = Vec::new();
    let mut replanned = false;
    let mut contact = false;
    for k in 0..4000u64 {
        let report = world.step(&mut ctrl);
        if let Some(e) = report.approach {
            events.push(e);
        }
        if report
            .transition
            .is_some_and(|tr| tr.reason == TransitionReason::ContactDetected)
        {
            contact = true;
            break;
        }
        if !replanned && ctrl.status().mpc.driving && k % TICKS_PER_STEP == 5 {
            // Mid-period: the task's next run is five ticks away.
            let p = world.robot.position();
            ctrl.assign(assignment(&[p + Vec2::new(0.05, 0.05)]));
            replanned = true;
        }
        if k.is_multiple_of(TICKS_PER_STEP) {
            let _ = task.run(world.now());
        }
    }
    assert!(replanned && contact, "{events:?}");
    let engaged = events
        .iter()
        .filter(|e| matches!(e, ApproachEvent::MpcEngaged))
        .count();
    assert_eq!(engaged, 2, "{events:?}");
    assert!(
        !events
            .iter()
            .any(|e| matches!(e, ApproachEvent::MpcStale { .. })),
        "{events:?}"
    );
}
