//! Dynamic team membership (docs/runtime.md, "The team's view"): a robot lost while the team
//! pushes leaves the others' view; they re-form for the robots left and finish the path, or,
//! when the rest of the path needs more robots than are left, stop with that reason.

use cotransport_tests::{full, organizer, simulate_run};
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

#[test]
fn rect_square_finishes_with_three_robots_after_robot_0_is_lost() {
    let mut s = rect_square_losing(0);
    // From the first start robot 0 is assigned the one place on the left edge (the nearest), and
    // its body left there takes the room the +x push needs: the three left cannot finish. (This
    // passed while the assignment met robots that had not proposed at the origin.) Robot 0 starts
    // where robot 1 does instead, so the robot lost — the one that logged the formations — is
    // one the team can do without.
    s.robots.start.swap(0, 1);
    let log = simulate_run(&s, 1, organizer("force")).unwrap();
    let m = Metrics::from_log(&log).unwrap();
    let lost = log
        .events
        .iter()
        .any(|e| e.kind == "fault" && e.text.contains("robot 0 lost"));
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
    // The formations after the loss have three slots (robot 0's place is nobody's).
    let after: Vec<_> = log
        .events
        .iter()
        .filter(|e| e.kind == "formation")
        .map(|e| e.text.matches(',').count() + 1)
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
