//! The guard against driving into a teammate that stands still acts within the obstacle
//! clearance, but never keeps a robot from its own goal when that goal is closer to the teammate
//! than the clearance (pre-contact poses round a concave corner are): there the planner lets the
//! pair come that close, and so does the guard. It still keeps a robot whose way runs through
//! the teammate from driving into it.

#[path = "support/robot_world.rs"]
mod world;

use control::robot::{Assignment, Mode, RobotConfig};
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

/// Slot 0's robot from `from` m short of its pre-contact pose straight at it, a teammate
/// standing `beyond` m past the goal (negative: short of it) on the same line.
fn drive(from: f64, beyond: f64) -> (f64, bool) {
    let cfg = RobotConfig::default();
    let probe = World::new(Pose2::identity());
    let five = Formation::five(&probe);
    let goal = five.pre_contact_w(&OBJECT_START, cfg.modes.standoff);
    let g = goal.position();
    // Along the contact normal's tangent, so the line to the goal and past it runs beside the
    // object, not into it.
    let along = Vec2::new(-goal.theta.sin(), goal.theta.cos());
    let start = g - along * from;
    let teammate = g + along * beyond;
    let mut world = World::new(Pose2::new(start.x, start.y, goal.theta));
    let mut ctrl = world.controller(cfg);
    let a = Assignment::new(
        1,
        0,
        &five.columns(),
        &five.f_max,
        five.places[0],
        &[start, g],
    )
    .unwrap();
    ctrl.assign(a);
    let (mut closest, mut approached) = (f64::INFINITY, false);
    for _ in 0..1500 {
        ctrl.set_standing_teammates(&[teammate]);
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
    assert!(closest > clearance - 0.01, "came {closest:.3} m close");
}
