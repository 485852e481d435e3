//! Dynamic team membership (docs/runtime.md, "The team's view"): a robot lost while the team
//! pushes leaves the others' view; they re-form for the robots left and finish the path, or,
//! when the rest of the path needs more robots than are left, stop with that reason.

use cotransport_tests::{full, organizer, simulate_run};
use runlog::EventKind;
use runlog::metrics::Metrics;
use scenario::Scenario;
use std::path::Path;

/// `scenarios/faults/robot-loss.toml` (rect-square, robot 1 lost 0.2 s after the team pushes)
/// with the lost robot replaced by `robot`.
fn rect_square_losing(robot: usize) -> Scenario {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/faults/robot-loss.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    let text = text.replace("\nrobot = 1\n", &format!("\nrobot = {robot}\n"));
    let mut s = Scenario::from_toml_str(&text, &file.display().to_string()).unwrap();
    s.validate().unwrap();
    s.name = format!("rect-square losing robot {robot}");
    s
}

/// The case of `scenarios/faults/robot-loss.toml`: robot 1 lost 0.2 s after the team pushes.
/// (Robot 0, lost the same way, is the left edge's only pusher from the real starts: its body
/// keeps the room the +x push needs and the three left find no formation — that run stops with
/// `CannotPush`, below.)
#[test]
fn rect_square_finishes_with_three_robots_after_robot_1_is_lost() {
    let s = rect_square_losing(1);
    let log = simulate_run(&s, 1, organizer("force")).unwrap();
    let m = Metrics::from_log(&log).unwrap();
    let lost = log
        .events
        .iter()
        .any(|e| matches!(e.kind, EventKind::RobotLost { id: 1 }));
    let line = format!(
        "{}: {} at {:.1} s, path error max {:.2} cm",
        s.name,
        log.outcome.reason,
        log.outcome.end_time,
        100.0 * m.path_error_max_m
    );
    eprintln!("{line}");
    assert!(lost, "the fault never fired: {line}");
    assert!(m.success, "{line}");
    assert!(m.path_error_max_m < 0.04, "{line}");
    // The formations after the loss have three slots (robot 1's place is nobody's).
    let after: Vec<_> = log
        .events
        .iter()
        .filter_map(|e| match &e.kind {
            EventKind::Formation { positions, .. } => Some(positions.len()),
            _ => None,
        })
        .collect();
    assert!(after.len() >= 2 && after[0] == 4, "{after:?}");
    assert!(after[1..].iter().all(|&k| k == 3), "{after:?}");
}

#[test]
fn l_circle_stops_when_one_of_its_three_robots_is_lost() {
    let loss = rect_square_losing(1);
    let mut s = full("l-circle");
    s.faults = loss.faults.clone();
    s.validate().unwrap();
    let log = simulate_run(&s, 1, organizer("force")).unwrap();
    eprintln!("l-circle, robot 1 lost: {}", log.outcome.reason);
    assert!(!log.outcome.success);
    assert!(
        log.outcome
            .reason
            .contains("too few robots: need 3, have 2"),
        "{}",
        log.outcome.reason
    );
}

/// `scenarios/faults/network-partition.toml` (rect-square, a 2 s partition at 40 s) with
/// `side` cut off from the other robots.
fn rect_square_partitioned(side: &[usize]) -> Scenario {
    let file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/faults/network-partition.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    let text = text.replace("robots = [0, 1]", &format!("robots = {side:?}"));
    let s = Scenario::from_toml_str(&text, &file.display().to_string()).unwrap();
    s.validate().unwrap();
    s
}

/// The view changes robot `i` saw, in order (not its waits for a robot in the object's way).
fn views_of(log: &runlog::RunLog, i: usize) -> Vec<String> {
    log.events
        .iter()
        .filter(|e| e.robot == Some(i))
        .filter_map(|e| match &e.kind {
            EventKind::View { change } => Some(change.to_string()),
            _ => None,
        })
        .collect()
}

#[test]
fn under_a_partition_only_the_majority_goes_on_and_the_cut_off_robot_rejoins() {
    let s = rect_square_partitioned(&[1]);
    let log = simulate_run(&s, 1, organizer("force")).unwrap();
    let m = Metrics::from_log(&log).unwrap();
    // Robot 1 alone holds no majority of the view of four: it holds, then resumes.
    assert_eq!(
        views_of(&log, 1),
        [
            "no majority of the view heard: holding; members [0, 1, 2, 3]",
            "a majority heard again: resuming; members [0, 1, 2, 3]"
        ]
    );
    // The three on the other side go on without it and take it back once it is heard.
    for i in [0, 2, 3] {
        assert_eq!(
            views_of(&log, i),
            [
                "robots [1] left; members [0, 2, 3]",
                "robots [1] rejoined; members [0, 1, 2, 3]"
            ],
            "robot {i}"
        );
    }
    // While robot 1 was away the three either re-formed (a formation of three) or, with robot
    // 1 held where the object must pass, waited for it; after it rejoined, four again.
    let rejoined = log
        .events
        .iter()
        .find(|e| matches!(&e.kind, EventKind::View { change } if !change.joined.is_empty()))
        .map(|e| e.t)
        .unwrap();
    let slots = |from: f64, to: f64| -> Vec<usize> {
        log.events
            .iter()
            .filter(|e| e.t > from && e.t <= to)
            .filter_map(|e| match &e.kind {
                EventKind::Formation { positions, .. } => Some(positions.len()),
                _ => None,
            })
            .collect()
    };
    let away = slots(40.0, rejoined);
    let waited = log
        .events
        .iter()
        .any(|e| matches!(e.kind, EventKind::Obstruction { .. }));
    assert!(away.iter().all(|&k| k == 3), "{away:?}");
    assert!(waited || !away.is_empty(), "neither re-formed nor waited");
    assert_eq!(slots(rejoined, f64::INFINITY).first(), Some(&4));
    assert!(m.success, "{}", log.outcome.reason);
}

#[test]
fn a_tied_partition_holds_both_halves_until_it_heals() {
    let s = rect_square_partitioned(&[0, 1]);
    let log = simulate_run(&s, 1, organizer("force")).unwrap();
    let m = Metrics::from_log(&log).unwrap();
    for i in 0..4 {
        assert_eq!(
            views_of(&log, i),
            [
                "no majority of the view heard: holding; members [0, 1, 2, 3]",
                "a majority heard again: resuming; members [0, 1, 2, 3]"
            ],
            "robot {i}"
        );
    }
    assert!(m.success, "{}", log.outcome.reason);
}

/// Robot 3 dies on the object's top edge, braked where it stopped; the object's climb of the
/// square's second leg would run into it. The team waits for it to rejoin, then says so —
/// instead of pushing into its body until "no progress" (60 s) or the time limit.
#[test]
fn a_lost_robot_in_the_objects_way_stops_the_team_with_that_reason() {
    let s = rect_square_losing(3);
    let log = simulate_run(&s, 1, organizer("force")).unwrap();
    let reason = &log.outcome.reason;
    eprintln!(
        "rect-square, robot 3 lost: {reason} at {:.1} s",
        log.outcome.end_time
    );
    assert!(!log.outcome.success);
    assert!(
        reason.contains("path obstructed: lost robot 3 stands where the object must pass"),
        "{reason}"
    );
    let lost = log
        .events
        .iter()
        .find(|e| matches!(e.kind, EventKind::RobotLost { id: 3 }))
        .map(|e| e.t)
        .unwrap();
    let wait = runtime::nodes::organizer::REJOIN_WINDOW_S;
    assert!(
        log.outcome.end_time < lost + wait + 1.0,
        "stopped {:.1} s after the loss",
        log.outcome.end_time - lost
    );
}

/// Robot 0 dies on the left edge, the only edge whose pushes point along the first leg (+x):
/// its body keeps every place on that edge within `d_min` of it, so no formation of the three
/// left can exert any of the leg's wrench (checked below on the feasible set, independently of
/// the search). Their searches find nothing along the back-off's whole ramp, and the team stops
/// with `CannotPush`, naming robot 0 — well within a minute of the loss, never at the time limit.
#[test]
fn three_robots_that_cannot_push_the_leg_stop_named_within_a_minute() {
    let s = rect_square_losing(0);
    let log = simulate_run(&s, 1, organizer("force")).unwrap();
    let reason = &log.outcome.reason;
    let lost = log
        .events
        .iter()
        .find(|e| matches!(e.kind, EventKind::RobotLost { id: 0 }))
        .map(|e| e.t)
        .expect("robot 0 was lost");
    eprintln!(
        "rect-square, robot 0 lost at {lost:.1} s: {reason} at {:.1} s",
        log.outcome.end_time
    );
    assert!(!log.outcome.success);
    assert!(
        reason.contains("robot")
            && reason.contains("standstill: safety: cannot push: no formation of the 3 robots"),
        "{reason}"
    );
    assert!(
        reason.contains("lost robot 0 stands where the robots would have to push from"),
        "{reason}"
    );
    let (searches, window) = runtime::search_backoff::whole_ramp();
    assert!(searches >= 2);
    let after = log.outcome.end_time - lost;
    assert!(
        after >= window && after <= 60.0,
        "stopped {after:.1} s after the loss"
    );
    // Independent truth: where robot 0 stopped, in the object's frame, every place on the
    // feasible set that pushes along +x is within d_min of it.
    let at = log
        .samples
        .iter()
        .find(|x| x.t > lost + 1.0)
        .expect("samples after the loss");
    let object = geometry::Pose2::new(at.object[0], at.object[1], at.object[2]);
    let r0 = at.robots[0].pose;
    let c0 = object.inverse_transform_point(geometry::Vec2::new(r0[0], r0[1]));
    let set = s.feasible_set().unwrap();
    let steps = 20_000;
    let mut pushing_x = 0;
    for k in 0..steps {
        let w = set.total_length() * k as f64 / steps as f64;
        let p = set.point(w);
        if set.generator(w).x > 1e-6 {
            pushing_x += 1;
            let d = (p.robot_center - c0).norm();
            assert!(
                d < s.robots.min_distance,
                "a place at w = {w:.3} pushes +x {d:.3} m from robot 0"
            );
        }
    }
    assert!(pushing_x > 0, "the left edge has places");
}
