//! The team planner against independent truth: a brute-force checker samples every pair of
//! trajectories every 2 ms and the raw geometry (not `Obstacles`) along every trajectory; lone
//! shortest paths from the single-robot planner bound each robot's path from below; the U cavity
//! (a robot 0–1 mm from the inner edge, another one waiting to get in).

use geometry::boxes::{BoxPlacement, outline};
use geometry::{Polygon, Pose2, Vec2};
use organization::navigation::{NavConfig, Obstacles, OccupancyGrid, plan_on_grid};
use organization::team_plan::{
    Blocked, TeamMember, TeamPlan, TeamPlanConfig, TeamPlanError, plan_team,
};
use proptest::prelude::*;

/// Sampling step of the brute-force checker, s.
const SAMPLE: f64 = 0.002;
/// Allowed shortfall of a sampled separation or clearance, m (rounding only: samples can
/// only over-estimate a minimum).
const TOLERANCE: f64 = 1e-6;

fn lab(w: f64, h: f64) -> NavConfig {
    NavConfig {
        lab_max: [w, h],
        ..NavConfig::default()
    }
}

fn world(shape: &Polygon, pose: Pose2) -> Polygon {
    Polygon::new(
        shape
            .vertices()
            .iter()
            .map(|v| pose.transform_point(*v))
            .collect(),
    )
    .unwrap()
}

/// Clearance beyond the margins from the raw geometry.
fn raw_clearance(nav: &NavConfig, object: Option<&Polygon>, parked: &[Vec2], p: Vec2) -> f64 {
    let r = nav.robot_radius;
    let mut c = f64::INFINITY;
    if let Some(o) = object {
        c = c.min(o.signed_distance(p) - r - nav.object_margin);
    }
    for q in parked {
        c = c.min((p - q).norm() - 2.0 * r - nav.robot_margin);
    }
    let wall = (p.x - nav.lab_min[0])
        .min(nav.lab_max[0] - p.x)
        .min(p.y - nav.lab_min[1])
        .min(nav.lab_max[1] - p.y);
    c.min(wall - r - nav.wall_margin)
}

/// Every check that does not need the planner: separations of every pair at every sample (the
/// margin's, or the pair's start or goal distance if smaller, as documented), clearance along
/// every trajectory (a robot starting inside the margin may only climb out: until it first has
/// clearance ≥ 0 it never loses more than 1 mm against where it started, and keeps ≥ 0 after),
/// speed limit, start and goal.
fn check(
    nav: &NavConfig,
    cfg: &TeamPlanConfig,
    object: Option<&Polygon>,
    parked: &[Vec2],
    members: &[TeamMember],
    plan: &TeamPlan,
) {
    let n = members.len();
    assert_eq!(plan.trajectories.len(), n);
    let d = 2.0 * nav.robot_radius + nav.robot_margin;
    let end = plan.end_time() + 1.0;
    let steps = (end / SAMPLE).ceil() as usize;
    for (i, m) in members.iter().enumerate() {
        let tr = &plan.trajectories[i];
        assert_eq!(tr.start(), m.start, "robot {i} start");
        assert_eq!(tr.goal(), m.goal, "robot {i} goal");
        assert_eq!(tr.start_time(), 0.0);
        for w in tr.points().windows(2) {
            let v = (w[1].0 - w[0].0).norm() / (w[1].1 - w[0].1);
            assert!(v <= cfg.speed + 1e-9, "robot {i} drives {v} m/s");
        }
        let c0 = raw_clearance(nav, object, parked, m.start);
        let mut out = c0 >= 0.0;
        for k in 0..=steps {
            let p = tr.sample(k as f64 * SAMPLE);
            let c = raw_clearance(nav, object, parked, p);
            out |= c >= 0.0;
            let floor = if out { 0.0 } else { c0 - 0.001 };
            assert!(
                c >= floor - TOLERANCE,
                "robot {i} at t = {} ({p:?}) has clearance {c}",
                k as f64 * SAMPLE
            );
        }
    }
    for a in 0..n {
        for b in a + 1..n {
            let sep = d
                .min((members[a].start - members[b].start).norm())
                .min((members[a].goal - members[b].goal).norm());
            for k in 0..=steps {
                let t = k as f64 * SAMPLE;
                let dist = (plan.trajectories[a].sample(t) - plan.trajectories[b].sample(t)).norm();
                assert!(
                    dist >= sep - TOLERANCE,
                    "robots {a} and {b} {dist} m apart at t = {t} (need {sep})"
                );
            }
        }
    }
}

/// Each robot's path is at least its lone shortest path (the single-robot planner's, shortened
/// greedily, so 1 % + one cell of slack), and the first robot of the order drives exactly it.
fn check_against_lone_paths(
    nav: &NavConfig,
    obstacles: &Obstacles,
    members: &[TeamMember],
    plan: &TeamPlan,
) {
    let grid = OccupancyGrid::build(nav, obstacles).unwrap();
    for (i, m) in members.iter().enumerate() {
        let lone = plan_on_grid(nav, &grid, obstacles, m.start, m.goal).unwrap();
        let lone_len: f64 = lone.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        let len = plan.trajectories[i].length();
        assert!(
            len >= 0.99 * lone_len - nav.resolution,
            "robot {i}: {len} m, alone {lone_len} m"
        );
        if plan.order[0] == i {
            let driven: Vec<Vec2> = plan.trajectories[i].points().iter().map(|p| p.0).collect();
            assert_eq!(driven, lone, "the first robot drives its lone path");
        }
    }
}

/// The U of u-eight (five boxes): base along x at y = 0 (x ∈ ±0.42, y ∈ ±0.08), arms at
/// x = ±0.34 up to y = 0.36; the cavity is x ∈ ±0.26, y ∈ [0.08, 0.36].
fn u_shape() -> Polygon {
    outline(&[
        BoxPlacement::new(-0.28, 0.0),
        BoxPlacement::new(0.0, 0.0),
        BoxPlacement::new(0.28, 0.0),
        BoxPlacement::turned(-0.34, 0.22),
        BoxPlacement::turned(0.34, 0.22),
    ])
    .unwrap()
}

/// A robot inside the U's cavity, 0–1 mm from the arm's inner edge, must get out to the far side
/// while another, at the cavity's mouth, wants the cavity's pre-contact place (so close to the
/// first robot's start that they cannot both be there): the plan gets the first out before the
/// second goes in, and a third robot crosses below.
#[test]
fn u_cavity_robot_touching_the_inner_edge_gets_out_and_the_other_gets_in() {
    let nav = lab(4.0, 3.0);
    let cfg = TeamPlanConfig::default();
    let shape = u_shape();
    let pose = Pose2::new(2.0, 1.2, 0.0);
    let object = world(&shape, pose);
    let obstacles = Obstacles::new(Some(&shape), pose, &[]).unwrap();
    for gap in [0.0, 0.0005, 0.001] {
        let inside = pose.transform_point(Vec2::new(-0.26 + nav.robot_radius + gap, 0.24));
        let members = [
            TeamMember {
                start: inside,
                goal: pose.transform_point(Vec2::new(0.0, -0.08 - 0.185)),
            },
            TeamMember {
                start: pose.transform_point(Vec2::new(0.0, 0.36 + 0.3)),
                goal: pose.transform_point(Vec2::new(0.0, 0.08 + 0.185)),
            },
            TeamMember {
                start: Vec2::new(0.5, 0.4),
                goal: pose.transform_point(Vec2::new(0.42 + 0.185, 0.1)),
            },
        ];
        assert!(raw_clearance(&nav, Some(&object), &[], inside) < -0.015);
        let plan = plan_team(&nav, &cfg, &obstacles, &members, 0)
            .unwrap_or_else(|e| panic!("gap {gap}: {e}"));
        check(&nav, &cfg, Some(&object), &[], &members, &plan);
        check_against_lone_paths(&nav, &obstacles, &members, &plan);
        // The same problem gives the same plan (every organizer solves it on its own).
        assert_eq!(
            plan_team(&nav, &cfg, &obstacles, &members, 0).unwrap(),
            plan
        );
    }
}

/// The single-robot planner from the same start: a path (it used to refuse the start).
#[test]
fn u_cavity_start_touching_the_edge_is_not_a_dead_end_alone() {
    let nav = lab(4.0, 3.0);
    let shape = u_shape();
    let pose = Pose2::new(2.0, 1.2, 0.3);
    let obstacles = Obstacles::new(Some(&shape), pose, &[]).unwrap();
    let grid = OccupancyGrid::build(&nav, &obstacles).unwrap();
    let object = world(&shape, pose);
    for gap in [0.0, 0.001] {
        let start = pose.transform_point(Vec2::new(0.26 - nav.robot_radius - gap, 0.30));
        let goal = Vec2::new(0.5, 2.5);
        let path = plan_on_grid(&nav, &grid, &obstacles, start, goal).unwrap();
        assert_eq!(path[0], start);
        assert_eq!(*path.last().unwrap(), goal);
        // Clearance climbs until the robot is out, and never drops below zero after that.
        let mut out = false;
        let mut last = raw_clearance(&nav, Some(&object), &[], start);
        for w in path.windows(2) {
            for k in 0..=200 {
                let p = w[0] + (w[1] - w[0]) * (k as f64 / 200.0);
                let c = raw_clearance(&nav, Some(&object), &[], p);
                out |= c >= 0.0;
                if out {
                    assert!(c >= -TOLERANCE, "{p:?}: {c}");
                } else {
                    assert!(c >= last - 0.001, "{p:?}: {c} after {last}");
                    last = last.max(c);
                }
            }
        }
    }
}

/// Robots in contact and waiting are obstacles: a plan routes the others round them; a goal on
/// top of one is the named error of that robot; two goals on top of each other are named too.
#[test]
fn parked_robots_are_obstacles_and_errors_name_the_robot() {
    let nav = lab(4.0, 3.0);
    let cfg = TeamPlanConfig::default();
    let parked = [Vec2::new(2.0, 1.5)];
    let obstacles = Obstacles::new(None, Pose2::identity(), &parked).unwrap();
    let members = [
        TeamMember {
            start: Vec2::new(0.5, 1.5),
            goal: Vec2::new(3.5, 1.5),
        },
        TeamMember {
            start: Vec2::new(3.5, 1.0),
            goal: Vec2::new(0.5, 1.6),
        },
    ];
    let plan = plan_team(&nav, &cfg, &obstacles, &members, 0).unwrap();
    check(&nav, &cfg, None, &parked, &members, &plan);
    check_against_lone_paths(&nav, &obstacles, &members, &plan);
    let mut on_parked = members;
    on_parked[1].goal = Vec2::new(2.05, 1.5);
    match plan_team(&nav, &cfg, &obstacles, &on_parked, 0) {
        Err(TeamPlanError::Alone { robot: 1, .. }) => {}
        other => panic!("{other:?}"),
    }
    let mut same_goal = members;
    same_goal[1].goal = members[0].goal + Vec2::new(0.1, 0.0);
    match plan_team(&nav, &cfg, &obstacles, &same_goal, 0) {
        Err(TeamPlanError::GoalsOverlap { a: 0, b: 1, .. }) => {}
        other => panic!("{other:?}"),
    }
}

/// A corridor one robot wide between two rows of parked robots, two robots meeting head-on in
/// it (each starts where the other's way runs): one gets out of the other's way and goes
/// through afterwards — no swap, no overlap.
#[test]
fn head_on_in_a_corridor_one_gives_way() {
    let nav = lab(4.0, 3.0);
    let cfg = TeamPlanConfig::default();
    // Rows at y = 1.5 ± 0.40, discs 0.25 m apart: the free band |y − 1.5| ≤ 0.11 is narrower
    // than two robots need to pass (0.29 m).
    let parked: Vec<Vec2> = (0..7)
        .flat_map(|k| {
            let x = 1.25 + 0.25 * k as f64;
            [Vec2::new(x, 1.1), Vec2::new(x, 1.9)]
        })
        .collect();
    let obstacles = Obstacles::new(None, Pose2::identity(), &parked).unwrap();
    let members = [
        TeamMember {
            start: Vec2::new(0.5, 1.5),
            goal: Vec2::new(3.5, 1.5),
        },
        TeamMember {
            start: Vec2::new(3.2, 1.5),
            goal: Vec2::new(0.8, 1.5),
        },
    ];
    let plan = plan_team(&nav, &cfg, &obstacles, &members, 0).unwrap();
    check(&nav, &cfg, None, &parked, &members, &plan);
    check_against_lone_paths(&nav, &obstacles, &members, &plan);
    // Whoever goes second arrives later than it would alone.
    let second = plan.order[1];
    let alone = plan.trajectories[second].length() / cfg.speed;
    assert!(plan.trajectories[second].end_time() > alone);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]
    /// Random rooms (a rectangle of random size and pose, some parked robots), random starts
    /// and goals for 2–6 robots: a plan that passes the brute-force checker, or a named error.
    #[test]
    fn random_rooms_give_safe_plans_or_named_errors(
        size in (0.3..1.0f64, 0.3..0.8f64), centre in (1.5..2.5f64, 1.0..2.0f64), th in -1.6..1.6f64,
        parked in proptest::collection::vec((0.3..3.7f64, 0.3..2.7f64), 0..2),
        ends in proptest::collection::vec(((0.3..3.7f64, 0.3..2.7f64), (0.3..3.7f64, 0.3..2.7f64)), 2..7),
    ) {
        let nav = lab(4.0, 3.0);
        let cfg = TeamPlanConfig::default();
        let shape = Polygon::rectangle(size.0, size.1).unwrap();
        let pose = Pose2::new(centre.0, centre.1, th);
        let object = world(&shape, pose);
        let parked: Vec<Vec2> = parked.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
        let obstacles = Obstacles::new(Some(&shape), pose, &parked).unwrap();
        let members: Vec<TeamMember> = ends
            .iter()
            .map(|&((sx, sy), (gx, gy))| TeamMember { start: Vec2::new(sx, sy), goal: Vec2::new(gx, gy) })
            .collect();
        // Starts must not overlap each other's bodies (the robots exist), goals must be free.
        let d = 2.0 * nav.robot_radius + nav.robot_margin;
        for (i, a) in members.iter().enumerate() {
            prop_assume!(raw_clearance(&nav, Some(&object), &parked, a.goal) >= 0.0);
            prop_assume!(raw_clearance(&nav, Some(&object), &parked, a.start) >= -0.05);
            for b in &members[i + 1..] {
                prop_assume!((a.start - b.start).norm() >= d);
                prop_assume!((a.goal - b.goal).norm() >= d);
            }
        }
        match plan_team(&nav, &cfg, &obstacles, &members, 0) {
            Ok(plan) => {
                check(&nav, &cfg, Some(&object), &parked, &members, &plan);
                check_against_lone_paths(&nav, &obstacles, &members, &plan);
            }
            Err(TeamPlanError::Alone { .. } | TeamPlanError::NoOrder { .. }) => {}
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}

/// Orders are tried in a fixed sequence: starting later in it gives another order (what a
/// caller does when its plan stalls), and every order skipped on the way is named with the
/// robot it stopped at.
#[test]
fn a_later_order_is_another_order_and_failed_ones_are_named() {
    let nav = lab(4.0, 3.0);
    let cfg = TeamPlanConfig::default();
    let shape = u_shape();
    let pose = Pose2::new(2.0, 1.2, 0.0);
    let object = world(&shape, pose);
    let obstacles = Obstacles::new(Some(&shape), pose, &[]).unwrap();
    let members = [
        TeamMember {
            start: pose.transform_point(Vec2::new(-0.26 + nav.robot_radius, 0.24)),
            goal: pose.transform_point(Vec2::new(0.0, -0.08 - 0.185)),
        },
        TeamMember {
            start: pose.transform_point(Vec2::new(0.0, 0.36 + 0.3)),
            goal: pose.transform_point(Vec2::new(0.0, 0.08 + 0.185)),
        },
        TeamMember {
            start: Vec2::new(0.5, 0.4),
            goal: pose.transform_point(Vec2::new(0.42 + 0.185, 0.1)),
        },
    ];
    let first = plan_team(&nav, &cfg, &obstacles, &members, 0).unwrap();
    let later = plan_team(&nav, &cfg, &obstacles, &members, first.order_index + 1).unwrap();
    assert!(later.order_index > first.order_index);
    assert_ne!(later.order, first.order);
    check(&nav, &cfg, Some(&object), &[], &members, &later);
    for f in &later.rejected {
        assert!(f.robot < members.len());
        assert!(f.order.contains(&f.robot));
        assert!(f.order_index > first.order_index && f.order_index < later.order_index);
    }
}

/// A dead-end corridor one robot wide (parked robots for walls, in a 4 × 3 m lab) and two robots
/// in it that must swap places: the deep one to the mouth, the one at the mouth to the deep end.
fn dead_end_swap() -> (Obstacles, [TeamMember; 2]) {
    let mut parked: Vec<Vec2> = (0..7)
        .flat_map(|k| {
            let x = 1.25 + 0.25 * k as f64;
            [Vec2::new(x, 1.1), Vec2::new(x, 1.9)]
        })
        .collect();
    parked.extend([Vec2::new(2.95, 1.3), Vec2::new(2.95, 1.7)]);
    let obstacles = Obstacles::new(None, Pose2::identity(), &parked).unwrap();
    let (deep, mouth) = (Vec2::new(2.5, 1.5), Vec2::new(1.6, 1.5));
    let members = [
        TeamMember {
            start: deep,
            goal: mouth,
        },
        TeamMember {
            start: mouth,
            goal: deep,
        },
    ];
    (obstacles, members)
}

/// Two robots in a dead-end corridor one robot wide that must swap places: no order can do
/// it, and the error names each order's stuck robot and the cause.
#[test]
fn a_swap_in_a_dead_end_is_reported_not_hidden() {
    let nav = lab(4.0, 3.0);
    let cfg = TeamPlanConfig {
        max_expansions: 20_000,
        ..TeamPlanConfig::default()
    };
    let (obstacles, members) = dead_end_swap();
    match plan_team(&nav, &cfg, &obstacles, &members, 0) {
        Err(TeamPlanError::NoOrder {
            tried,
            failures,
            expansions,
        }) => {
            assert_eq!(tried, 2, "two robots have two orders");
            assert_eq!(failures.len(), 2);
            // Whoever goes second cannot get past the first.
            for f in &failures {
                assert_eq!(f.robot, f.order[1]);
            }
            let text = TeamPlanError::NoOrder {
                tried,
                failures,
                expansions,
            }
            .to_string();
            assert!(
                text.contains("robot 0") && text.contains("robot 1"),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
}

/// The dead-end swap again, searched without a per-robot bound that ends it early: the whole
/// plan's budget ends it, at that budget (within one expansion per order), with the cause named;
/// and the same budget gives up at the same point every time (every organizer solves the same
/// problem to the same outcome).
#[test]
fn the_whole_plan_stops_at_its_budget_of_expansions() {
    let nav = lab(4.0, 3.0);
    let (obstacles, members) = dead_end_swap();
    let spent_with = |budget: usize| {
        let cfg = TeamPlanConfig {
            max_expansions: 1_000_000,
            max_plan_expansions: budget,
            ..TeamPlanConfig::default()
        };
        match plan_team(&nav, &cfg, &obstacles, &members, 0) {
            Err(TeamPlanError::NoOrder {
                failures,
                expansions,
                ..
            }) => (expansions, failures),
            other => panic!("{other:?}"),
        }
    };
    let (unbounded, _) = spent_with(usize::MAX);
    let budget = unbounded / 3;
    assert!(budget > 100, "the swap takes a real search: {unbounded}");
    let (spent, failures) = spent_with(budget);
    assert!(
        spent >= budget && spent <= budget + 2,
        "{spent} of {budget}"
    );
    let last = failures.last().expect("an order was tried");
    assert!(
        matches!(last.cause, Blocked::PlanBudget(_)),
        "{:?}",
        last.cause
    );
    assert!(last.cause.to_string().contains("max_plan_expansions"));
    assert_eq!(
        spent_with(budget).0,
        spent,
        "the same budget, the same point"
    );
    // A budget of zero is a bad setting, not an empty search.
    let zero = TeamPlanConfig {
        max_plan_expansions: 0,
        ..TeamPlanConfig::default()
    };
    assert!(matches!(
        plan_team(&nav, &zero, &obstacles, &members, 0),
        Err(TeamPlanError::BadParameter {
            field: "max_plan_expansions",
            ..
        })
    ));
}

/// The C of c-cavity (cavity 0.45 m × 0.2 m, opening to +x): a robot whose centre stands in the
/// cavity's mouth overlaps both arms (the cavity is narrower than a robot). Along the cavity the
/// clearance is flat, so the way out is the straight run to the nearest free cell, out of the
/// mouth, never through an arm; the team plan goes on from there.
#[test]
fn c_cavity_start_overlapping_both_arms_leaves_through_the_mouth() {
    let nav = lab(4.0, 3.0);
    let shape = Polygon::new(
        [
            (-0.3, -0.25),
            (0.3, -0.25),
            (0.3, -0.1),
            (-0.15, -0.1),
            (-0.15, 0.1),
            (0.3, 0.1),
            (0.3, 0.25),
            (-0.3, 0.25),
        ]
        .iter()
        .map(|&(x, y)| Vec2::new(x, y))
        .collect(),
    )
    .unwrap();
    let pose = Pose2::new(1.8, 1.5, 0.4);
    let object = world(&shape, pose);
    let obstacles = Obstacles::new(Some(&shape), pose, &[]).unwrap();
    let start = pose.transform_point(Vec2::new(0.25, 0.0));
    assert!(raw_clearance(&nav, Some(&object), &[], start) < -0.05);
    let members = [
        TeamMember {
            start,
            goal: Vec2::new(0.5, 0.5),
        },
        TeamMember {
            start: Vec2::new(3.5, 2.5),
            goal: pose.transform_point(Vec2::new(0.3 + 0.4, 0.0)),
        },
    ];
    let cfg = TeamPlanConfig::default();
    let plan = plan_team(&nav, &cfg, &obstacles, &members, 0).unwrap();
    check(&nav, &cfg, Some(&object), &[], &members, &plan);
    // Out of the mouth: the first way-point after the start lies beyond the arms' ends (+x in
    // the object's frame) and the run there stays inside the cavity's band (|y| < 0.1).
    let exit = pose
        .inverse()
        .transform_point(plan.trajectories[0].points()[1].0);
    assert!(exit.x > 0.3 && exit.y.abs() < 0.1, "{exit:?}");
}

/// u-eight's set-up: five robots in a row 1.2 m below the U to five pre-contact places spread
/// round the whole outline (the cavity's edges included), on a lab centred on the object.
#[test]
fn u_eight_set_up_from_the_row_to_places_round_the_u() {
    use geometry::{ContactParams, FeasibleSet};
    use organization::navigation::pre_contact_pose;
    let nav = NavConfig {
        lab_min: [-2.0, -1.5],
        lab_max: [2.0, 1.5],
        ..NavConfig::default()
    };
    let cfg = TeamPlanConfig::default();
    let (shape, _) = u_shape().centered();
    let set = FeasibleSet::new(&shape, &ContactParams::default()).unwrap();
    let pose = Pose2::identity();
    let object = world(&shape, pose);
    let obstacles = Obstacles::new(Some(&shape), pose, &[]).unwrap();
    let l = set.total_length();
    for phase in [0.1, 0.3, 0.5, 0.7] {
        let members: Vec<TeamMember> = (0..5)
            .map(|k| TeamMember {
                start: Vec2::new(-1.4 + 0.7 * k as f64, -1.2),
                goal: pre_contact_pose(&set, l * (k as f64 + phase) / 5.0, pose, nav.standoff)
                    .position(),
            })
            .collect();
        let plan = plan_team(&nav, &cfg, &obstacles, &members, 0)
            .unwrap_or_else(|e| panic!("phase {phase}: {e}"));
        check(&nav, &cfg, Some(&object), &[], &members, &plan);
        check_against_lone_paths(&nav, &obstacles, &members, &plan);
    }
}
