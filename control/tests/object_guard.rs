//! A navigating robot keeps the planner's object clearance off the object's outline, whatever
//! drives it: a path (or an MPC command) that cuts closer is bent round the outline by the same
//! barrier that keeps robots off their teammates (`RobotController::give_way`).

#[path = "support/robot_world.rs"]
mod world;

use control::robot::{Assignment, Mode, RobotConfig};
use geometry::{Pose2, Vec2};
use world::{Formation, OBJECT_START, World};

/// The planner's object margin of the scenarios, m.
const OBJECT_MARGIN: f64 = 0.02;

/// Slot 0's robot sent along a path that runs beside its contact edge with its disc `gap` m
/// off the edge (from 0.5 m along the edge to right in front of its goal), then out to the
/// pre-contact pose; the least gap between the robot's disc and the object's outline while it
/// navigated, and whether it reached the approach.
fn along_the_edge(cfg: RobotConfig, gap: f64) -> (f64, bool) {
    let radius = geometry::ContactParams::default().robot_radius;
    let probe = World::new(Pose2::identity());
    let five = Formation::five(&probe);
    let goal = five.pre_contact_w(&OBJECT_START, cfg.modes.standoff);
    let g = goal.position();
    let gap_at = |p: Vec2| {
        probe
            .shape
            .signed_distance(OBJECT_START.inverse_transform_point(p))
            - radius
    };
    let inward = Vec2::new(goal.theta.cos(), goal.theta.sin());
    let along = Vec2::new(-inward.y, inward.x);
    let in_front = g + inward * (gap_at(g) - gap);
    let start = in_front - along * 0.5;
    let mut world = World::new(Pose2::new(start.x, start.y, goal.theta));
    let mut ctrl = world.controller(cfg);
    let path = [start, in_front, g];
    let a = Assignment::new(1, 0, &five.columns(), &five.f_max, five.places[0], &path).unwrap();
    ctrl.assign(a);
    let (mut least, mut approached) = (f64::INFINITY, false);
    for _ in 0..2000 {
        world.step(&mut ctrl);
        if ctrl.mode() == Mode::Navigate {
            least = least.min(gap_at(world.robot.position()));
        }
        approached |= matches!(ctrl.mode(), Mode::Approach | Mode::Contact | Mode::Push);
    }
    (least, approached)
}

/// The scenarios' configuration: the object clearance is the robot's radius and the margin.
fn scenario_config() -> RobotConfig {
    let mut cfg = RobotConfig::default();
    cfg.approach.corridor.object_clearance = 0.135 + OBJECT_MARGIN;
    cfg
}

#[test]
fn a_path_inside_the_margin_is_kept_outside_it() {
    // The path 8 mm off the edge, inside the 2 cm margin: the robot slides along outside the
    // margin, passes the waypoint and reaches its goal.
    let (least, approached) = along_the_edge(scenario_config(), 0.008);
    assert!(least > OBJECT_MARGIN, "came {:.4} m close", least);
    assert!(
        approached,
        "never reached its goal (least gap {least:.4} m)"
    );
}

#[test]
fn without_an_object_clearance_nothing_is_kept() {
    // A configuration built in code (clearance 0) keeps nothing: the robot follows the path
    // inside the margin — the case above is the barrier's doing.
    let (least, _) = along_the_edge(RobotConfig::default(), 0.008);
    assert!(
        least < OBJECT_MARGIN,
        "kept {least:.4} m off without a clearance"
    );
}
