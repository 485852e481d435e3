//! The guard against driving into a teammate that stands still acts within the obstacle
//! clearance, but never keeps a robot from its own goal when that goal is closer to the teammate
//! than the clearance (pre-contact poses round a concave corner are): there the planner lets the
//! pair come that close, and so does the guard. It still keeps a robot whose way runs through
//! the teammate from driving into it — a barrier that slows the robot before the clearance, so
//! its wheels' lag does not carry it past — and a navigating teammate, even one passing through
//! the robot's goal, is never touched.

#[path = "support/robot_world.rs"]
mod world;

use control::robot::{Assignment, Mode, RobotConfig, RobotController};
use geometry::{Pose2, Vec2};
use world::{Formation, OBJECT_START, World};

/// Drives slot 0's robot straight at its pre-contact pose from 0.4 m out, with a teammate
/// standing `beyond` m past the goal on the same line; the closest it came to the teammate and
/// whether it reached the approach.
fn drive_towards_teammate(beyond: f64) -> (f64, bool) {
    drive(0.4, beyond)
}

/// As [`drive_towards_teammate`], from `short + 0.4` m out, with the teammate on the way,
/// `short` m short of the goal.
fn drive_past_teammate(short: f64) -> (f64, bool) {
    drive(short + 0.4, -short)
}

/// Slot 0's pre-contact pose in the five-robot formation, and the unit vector along the
/// contact normal's tangent there: the line to the goal and past it runs beside the object, not
/// into it.
fn slot_0_goal(cfg: &RobotConfig) -> (Formation, Pose2, Vec2) {
    let five = Formation::five(&World::new(Pose2::identity()));
    let goal = five.pre_contact_w(&OBJECT_START, cfg.modes.standoff);
    let along = Vec2::new(-goal.theta.sin(), goal.theta.cos());
    (five, goal, along)
}

/// A world with the robot at `start`, heading as `goal`, and its controller assigned slot 0
/// with the straight path from `start` to `goal`.
fn assigned(
    cfg: &RobotConfig,
    five: &Formation,
    start: Vec2,
    goal: &Pose2,
) -> (World, RobotController) {
    let world = World::new(Pose2::new(start.x, start.y, goal.theta));
    let mut ctrl = world.controller(cfg.clone());
    let path = [start, goal.position()];
    let a = Assignment::new(1, 0, &five.columns(), &five.f_max, five.places[0], &path).unwrap();
    ctrl.assign(a);
    (world, ctrl)
}

/// Slot 0's robot from `from` m short of its pre-contact pose straight at it, a teammate
/// standing `beyond` m past the goal (negative: short of it) on the same line.
fn drive(from: f64, beyond: f64) -> (f64, bool) {
    drive_beside(from, beyond, Teammate::Standing)
}

/// What the teammate in [`drive_beside`] is doing, as the robot is told.
#[derive(Clone, Copy)]
enum Teammate {
    Standing,
    Navigating,
}

/// As [`drive`], the teammate standing or navigating (it keeps its place either way).
fn drive_beside(from: f64, beyond: f64, kind: Teammate) -> (f64, bool) {
    let cfg = RobotConfig::default();
    let (five, goal, along) = slot_0_goal(&cfg);
    let g = goal.position();
    let teammate = g + along * beyond;
    let (mut world, mut ctrl) = assigned(&cfg, &five, g - along * from, &goal);
    let (mut closest, mut approached) = (f64::INFINITY, false);
    for _ in 0..1500 {
        match kind {
            Teammate::Standing => ctrl.set_standing_teammates(&[teammate]),
            Teammate::Navigating => ctrl.set_navigating_teammates(&[teammate]),
        }
        world.step(&mut ctrl);
        closest = closest.min((world.robot.position() - teammate).norm());
        approached |= matches!(ctrl.mode(), Mode::Approach | Mode::Contact | Mode::Push);
    }
    (closest, approached)
}

#[test]
fn a_goal_closer_to_a_standing_teammate_than_the_clearance_is_reached() {
    let clearance = RobotConfig::default().modes.obstacle_clearance;
    // The goal 0.27 m from the teammate, inside the 0.29 m clearance.
    let (closest, approached) = drive_towards_teammate(clearance - 0.02);
    assert!(approached, "kept from its goal (closest {closest:.3} m)");
    assert!(
        closest > clearance - 0.02 - 0.01,
        "came {closest:.3} m close"
    );
}

#[test]
fn a_standing_teammate_in_the_way_is_not_driven_into() {
    let clearance = RobotConfig::default().modes.obstacle_clearance;
    // The teammate stands on the straight way, 0.1 m farther from the goal than the clearance:
    // the guard holds the robot off it (without the guard it drives through).
    let (closest, approached) = drive_past_teammate(clearance + 0.1);
    assert!(!approached, "reached its goal through the teammate");
    assert!(closest > clearance - 0.002, "came {closest:.4} m close");
}

#[test]
fn a_navigating_teammate_on_the_goal_is_not_driven_into() {
    let clearance = RobotConfig::default().modes.obstacle_clearance;
    // A teammate navigating through the goal itself: the goal's own distance (none) is no
    // licence to touch it. The robot waits short of it (this teammate never moves on).
    let (closest, approached) = drive_beside(0.4, 0.0, Teammate::Navigating);
    assert!(!approached, "reached its goal through the teammate");
    assert!(
        closest > clearance - 0.005 - 0.002,
        "came {closest:.4} m close"
    );
}

/// The approach MPC is told of a standing teammate with the guard's own distance: its boxes
/// keep clear of it (approach/corridor.rs), so the MPC plans round it instead of the guard
/// cutting its command.
#[test]
fn the_approach_mpc_is_told_of_standing_teammates_with_the_guards_distance() {
    let cfg = RobotConfig::default();
    let clearance = cfg.modes.obstacle_clearance;
    let (five, goal, along) = slot_0_goal(&cfg);
    let g = goal.position();
    let normal = Vec2::new(goal.theta.cos(), goal.theta.sin());
    // One teammate well away from the goal, one closer to it than the clearance.
    let far = g - along * 0.15 - normal * 0.35;
    let near = g + along * (clearance - 0.03);
    let (mut world, mut ctrl) = assigned(&cfg, &five, g - along * 0.3, &goal);
    let task_end = ctrl.approach_link();
    let mut seen = None;
    for _ in 0..20 {
        ctrl.set_standing_teammates(&[far, near]);
        world.step(&mut ctrl);
        if let Some(s) = task_end.snapshot().filter(|s| s.wanted) {
            seen = Some(s);
        }
    }
    let s = seen.expect("the controller never asked the MPC for a command");
    let obstacles = s.obstacles();
    assert_eq!(obstacles.len(), 2);
    assert_eq!(obstacles[0].position_w, far);
    assert_eq!(obstacles[0].keep_out, clearance);
    assert_eq!(obstacles[1].position_w, near);
    // The goal is 0.26 m from it: the MPC may come as close as the guard lets the robot.
    let goal_gap = (s.pre_contact_w.position() - near).norm();
    assert!((obstacles[1].keep_out - (goal_gap - 0.005)).abs() < 1e-3);
    assert!(obstacles[1].keep_out < clearance);
}
