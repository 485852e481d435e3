//! A* navigation: collision-free paths to pre-contact poses, clear errors when cut off.

use geometry::boxes::{PaperObject, outline};
use geometry::{ContactParams, FeasibleSet, Pose2, Vec2};
use organization::navigation::{NavConfig, NavError, Obstacles, pre_contact_pose};
use support::{Navigator, plan_path};

/// A path follower that re-plans when its path is blocked, built on the crate's planner: the
/// tests' harness, not the robots' (their organizer plans the team's set-up,
/// `organization::team_plan`).
mod support {
    use geometry::Vec2;
    use organization::navigation::{NavConfig, NavError, Obstacles, OccupancyGrid, plan_on_grid};

    /// A collision-free polyline from `start` to `goal` (both included), shortened by line of
    /// sight, on a grid built for `obstacles`.
    pub fn plan_path(
        config: &NavConfig,
        obstacles: &Obstacles,
        start: Vec2,
        goal: Vec2,
    ) -> Result<Vec<Vec2>, NavError> {
        let grid = OccupancyGrid::build(config, obstacles)?;
        plan_on_grid(config, &grid, obstacles, start, goal)
    }

    /// Whether any segment of `path` (from the robot's position on) is blocked by `obstacles`.
    ///
    /// A path that starts inside the margin (an escape) or ends inside it (a goal there) cannot
    /// be clear on those stretches by definition. Such a stretch runs up to the first vertex
    /// with the grid's clearance (half a cell diagonal; beyond it the escape's steps are
    /// provably clear) and is judged by whether its vertices still climb out, as an escape
    /// does; the rest by sampling.
    pub fn path_blocked(config: &NavConfig, obstacles: &Obstacles, path: &[Vec2]) -> bool {
        let Some((&start, &end)) = path.first().zip(path.last()) else {
            return false;
        };
        let c = |p: Vec2| obstacles.clearance(config, p);
        let out = config.resolution * std::f64::consts::FRAC_1_SQRT_2;
        let first = if c(start) >= 0.0 {
            Some(0)
        } else {
            path.iter().position(|p| c(*p) >= out)
        };
        let last = if c(end) >= 0.0 {
            Some(path.len() - 1)
        } else {
            path.iter().rposition(|p| c(*p) >= out)
        };
        let (Some(first), Some(last)) = (first, last) else {
            return true;
        };
        let climbs = |stretch: Vec<f64>| stretch.windows(2).all(|w| w[1] > w[0]);
        first > last
            || !climbs(path[..=first].iter().map(|p| c(*p)).collect())
            || !climbs(path[last..].iter().rev().map(|p| c(*p)).collect())
            || path[first..=last]
                .windows(2)
                .any(|s| !obstacles.segment_clear(config, s[0], s[1]))
    }

    /// Follows one goal: keeps a path and re-plans it when the obstacles block it.
    #[derive(Debug, Clone)]
    pub struct Navigator {
        config: NavConfig,
        goal: Vec2,
        path: Vec<Vec2>,
        replans: usize,
    }

    impl Navigator {
        /// A navigator towards `goal` (W, m).
        pub fn new(config: NavConfig, goal: Vec2) -> Result<Self, NavError> {
            config.validate()?;
            Ok(Self {
                config,
                goal,
                path: Vec::new(),
                replans: 0,
            })
        }

        /// The path from `position` given the current obstacles: the old one while it is clear,
        /// otherwise a new one.
        pub fn update(
            &mut self,
            obstacles: &Obstacles,
            position: Vec2,
        ) -> Result<&[Vec2], NavError> {
            let mut current = Vec::with_capacity(self.path.len() + 1);
            current.push(position);
            if self.path.len() >= 2 {
                current.extend_from_slice(&self.path[1..]);
            }
            if self.path.is_empty() || path_blocked(&self.config, obstacles, &current) {
                if !self.path.is_empty() {
                    self.replans += 1;
                    tracing::info!(replans = self.replans, "path blocked; re-planning");
                }
                self.path = plan_path(&self.config, obstacles, position, self.goal)?;
            } else {
                self.path = current;
            }
            Ok(&self.path)
        }

        /// Times the path had to be re-planned.
        pub fn replans(&self) -> usize {
            self.replans
        }
    }
}

fn plus_set() -> FeasibleSet {
    let (poly, _) = outline(&PaperObject::Plus.layout()).unwrap().centered();
    FeasibleSet::new(&poly, &ContactParams::default()).unwrap()
}

/// Independent check: dense samples (1 mm) of every segment against the grown obstacles, computed
/// here from the raw geometry rather than through `Obstacles`.
fn assert_collision_free(
    path: &[Vec2],
    object_w: &geometry::Polygon,
    robots: &[Vec2],
    cfg: &NavConfig,
) {
    for s in path.windows(2) {
        let n = ((s[1] - s[0]).norm() / 0.001).ceil().max(1.0) as usize;
        for k in 0..=n {
            let p = s[0] + (s[1] - s[0]) * (k as f64 / n as f64);
            let d_obj = object_w.signed_distance(p);
            assert!(
                d_obj >= cfg.robot_radius + cfg.object_margin - 1e-9,
                "{p:?} hits the object ({d_obj})"
            );
            for q in robots {
                assert!(
                    (p - q).norm() >= 2.0 * cfg.robot_radius + cfg.robot_margin - 1e-9,
                    "{p:?} hits robot {q:?}"
                );
            }
            assert!(p.x >= cfg.robot_radius - 1e-9 && p.x <= 4.0 - cfg.robot_radius + 1e-9);
            assert!(p.y >= cfg.robot_radius - 1e-9 && p.y <= 3.0 - cfg.robot_radius + 1e-9);
        }
    }
}

/// Clearance beyond the margins from the raw geometry (not through `Obstacles`).
fn raw_clearance(p: Vec2, object_w: &geometry::Polygon, robots: &[Vec2], cfg: &NavConfig) -> f64 {
    let r = cfg.robot_radius;
    let mut c = object_w.signed_distance(p) - r - cfg.object_margin;
    for q in robots {
        c = c.min((p - q).norm() - 2.0 * r - cfg.robot_margin);
    }
    let wall = p.x.min(4.0 - p.x).min(p.y).min(3.0 - p.y);
    c.min(wall - r - cfg.wall_margin)
}

/// A path from a start (or to a goal) inside the margins: its first stretch climbs out (each
/// vertex clearer than the one before, up to the first vertex with the clearance of a free grid
/// cell's centre, half a cell diagonal: where the escape ends, at the attachable clearance or,
/// from a ridge inside the margin, at the nearest free cell), its last stretch mirrors that, and
/// everything between passes the dense check. (A threshold of a whole diagonal took the grid
/// path after a ridge's jump for part of the climb: CI's random case with clearances −0.046,
/// 0.025 at the free cell, 0.023 on the grid path.)
fn assert_safe_out_of_margins(
    path: &[Vec2],
    object_w: &geometry::Polygon,
    robots: &[Vec2],
    cfg: &NavConfig,
) {
    let out = cfg.resolution * std::f64::consts::FRAC_1_SQRT_2 - 1e-9;
    let c: Vec<f64> = path
        .iter()
        .map(|p| raw_clearance(*p, object_w, robots, cfg))
        .collect();
    let first = c.iter().position(|&x| x >= 0.0).unwrap_or(0);
    let first = if first == 0 {
        0
    } else {
        c.iter()
            .position(|&x| x >= out)
            .expect("the escape ends clear")
    };
    let last = c.len() - 1;
    let last = if c[last] >= 0.0 {
        last
    } else {
        c.iter()
            .rposition(|&x| x >= out)
            .expect("the goal's escape ends clear")
    };
    for w in c[..=first].windows(2) {
        assert!(w[1] > w[0], "escape loses clearance: {c:?}");
    }
    for w in c[last..].windows(2) {
        assert!(w[1] < w[0], "the way into the goal gains clearance: {c:?}");
    }
    assert!(first <= last, "{c:?}");
    assert_collision_free(&path[first..=last], object_w, robots, cfg);
}

fn world_polygon(set: &FeasibleSet, pose: Pose2) -> geometry::Polygon {
    geometry::Polygon::new(
        set.polygon()
            .vertices()
            .iter()
            .map(|v| pose.transform_point(*v))
            .collect(),
    )
    .unwrap()
}

#[test]
fn paths_to_every_side_of_the_plus_are_collision_free() {
    let set = plus_set();
    let cfg = NavConfig::default();
    let pose = Pose2::new(2.0, 1.5, 0.3);
    let robots = [Vec2::new(0.9, 0.6), Vec2::new(3.2, 2.5)];
    let obstacles = Obstacles::new(Some(set.polygon()), pose, &robots).unwrap();
    let object_w = world_polygon(&set, pose);
    let start = Vec2::new(0.3, 2.7);
    let mut count = 0;
    for k in 0..16 {
        let w = set.total_length() * (k as f64 + 0.5) / 16.0;
        let goal = pre_contact_pose(&set, w, pose, cfg.standoff).position();
        match plan_path(&cfg, &obstacles, start, goal) {
            Ok(path) => {
                assert_eq!(path[0], start);
                assert_eq!(*path.last().unwrap(), goal);
                assert_collision_free(&path, &object_w, &robots, &cfg);
                count += 1;
            }
            // Goals next to a parked robot may be legitimately blocked; nothing else is acceptable.
            Err(NavError::GoalBlocked { .. }) => {}
            Err(e) => panic!("w = {w}: {e}"),
        }
    }
    assert!(count >= 14, "{count}");
}

#[test]
fn pre_contact_pose_faces_the_object_at_the_standoff() {
    let set = plus_set();
    let pose = Pose2::new(1.0, 1.0, 0.5);
    let w = 0.37;
    let p = pre_contact_pose(&set, w, pose, 0.05);
    let cp = set.point(w);
    let edge_dist = world_polygon(&set, pose).distance_to_boundary(p.position());
    assert!(edge_dist >= set.params().offset() + 0.05 - 1e-9);
    // Sensor axis points along the inner normal, in W.
    let n_w = pose.rotate(cp.normal);
    assert!((Vec2::new(p.theta.cos(), p.theta.sin()) - n_w).norm() < 1e-9);
}

#[test]
fn unreachable_goal_is_an_error_not_a_hang() {
    let cfg = NavConfig::default();
    // Goal walled in by a ring of robots.
    let centre = Vec2::new(3.0, 1.5);
    let ring: Vec<Vec2> = (0..10)
        .map(|k| {
            let a = k as f64 / 10.0 * std::f64::consts::TAU;
            centre + Vec2::new(a.cos(), a.sin()) * 0.45
        })
        .collect();
    let obstacles = Obstacles::new(None, Pose2::identity(), &ring).unwrap();
    let err = plan_path(&cfg, &obstacles, Vec2::new(0.5, 0.5), centre).unwrap_err();
    assert!(matches!(err, NavError::Unreachable { .. }), "{err}");
    assert!(err.to_string().contains("unreachable"));
    // A goal inside the object, and a goal outside the lab.
    let set = plus_set();
    let obstacles = Obstacles::new(Some(set.polygon()), Pose2::new(2.0, 1.5, 0.0), &[]).unwrap();
    assert!(matches!(
        plan_path(&cfg, &obstacles, Vec2::new(0.5, 0.5), Vec2::new(2.0, 1.5)),
        Err(NavError::GoalBlocked { .. })
    ));
    assert!(matches!(
        plan_path(&cfg, &obstacles, Vec2::new(0.5, 0.5), Vec2::new(5.0, 1.5)),
        Err(NavError::GoalBlocked { .. })
    ));
    // A tiny search budget gives up cleanly.
    let tight = NavConfig {
        max_expansions: 10,
        ..NavConfig::default()
    };
    assert!(matches!(
        plan_path(&tight, &obstacles, Vec2::new(0.5, 0.5), Vec2::new(3.6, 2.6)),
        Err(NavError::SearchLimit(10))
    ));
}

#[test]
fn navigator_replans_when_a_robot_steps_onto_the_path() {
    let cfg = NavConfig::default();
    let set = plus_set();
    let pose = Pose2::new(2.0, 1.5, 0.0);
    let start = Vec2::new(0.4, 1.5);
    let goal = Vec2::new(3.6, 1.5);
    let mut nav = Navigator::new(cfg.clone(), goal).unwrap();
    let free = Obstacles::new(Some(set.polygon()), pose, &[]).unwrap();
    let first = nav.update(&free, start).unwrap().to_vec();
    assert_eq!(nav.replans(), 0);
    // Put a robot on the first corner of the path.
    let blocker = first[1];
    let robots = [blocker];
    let blocked = Obstacles::new(Some(set.polygon()), pose, &robots).unwrap();
    let second = nav.update(&blocked, start).unwrap().to_vec();
    assert_eq!(nav.replans(), 1);
    assert_collision_free(&second, &world_polygon(&set, pose), &robots, &cfg);
    // Unchanged obstacles: path kept.
    nav.update(&blocked, start).unwrap();
    assert_eq!(nav.replans(), 1);
}

mod random {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Random object pose, parked robots, start and goal: either a path that passes the dense
        /// independent check, or one of the documented errors — never anything else.
        #[test]
        fn any_result_is_a_safe_path_or_a_named_error(
            ox in 1.2..2.8f64, oy in 1.0..2.0f64, th in -3.1..3.1f64,
            rs in proptest::collection::vec((0.2..3.8f64, 0.2..2.8f64), 0..4),
            sx in 0.15..3.85f64, sy in 0.15..2.85f64, w in 0.0..1.0f64,
        ) {
            let set = plus_set();
            let cfg = NavConfig::default();
            let pose = Pose2::new(ox, oy, th);
            let robots: Vec<Vec2> = rs.iter().map(|(x, y)| Vec2::new(*x, *y)).collect();
            let obstacles = Obstacles::new(Some(set.polygon()), pose, &robots).unwrap();
            let goal = pre_contact_pose(&set, w * set.total_length(), pose, cfg.standoff).position();
            match plan_path(&cfg, &obstacles, Vec2::new(sx, sy), goal) {
                Ok(path) => assert_safe_out_of_margins(&path, &world_polygon(&set, pose), &robots, &cfg),
                Err(NavError::GoalBlocked { .. } | NavError::Unreachable { .. }) => {}
                Err(e) => prop_assert!(false, "unexpected error {e}"),
            }
        }
    }
}

/// A robot touching the object gets a path that first backs off it, and keeps that path while
/// nothing changes (the escape inside the margin is not mistaken for a blocked path).
#[test]
fn navigator_from_a_start_touching_the_object_keeps_its_escape() {
    let cfg = NavConfig::default();
    let square = geometry::Polygon::rectangle(0.6, 0.6).unwrap();
    let pose = Pose2::new(2.0, 1.5, 0.0);
    let obstacles = Obstacles::new(Some(&square), pose, &[]).unwrap();
    let start = Vec2::new(2.3 + cfg.robot_radius + 0.0005, 1.5);
    assert!(obstacles.clearance(&cfg, start) < 0.0);
    let goal = Vec2::new(1.2, 2.7);
    let mut nav = Navigator::new(cfg.clone(), goal).unwrap();
    let first = nav.update(&obstacles, start).unwrap().to_vec();
    assert_eq!(first[0], start);
    assert!(obstacles.clearance(&cfg, first[1]) > obstacles.clearance(&cfg, start));
    assert_eq!(*first.last().unwrap(), goal);
    nav.update(&obstacles, start).unwrap();
    assert_eq!(nav.replans(), 0);
    // A teammate on the way beyond the escape still makes it re-plan.
    let blocker =
        first[first.len() / 2] + (first[first.len() / 2 + 1] - first[first.len() / 2]) * 0.5;
    let robots = [blocker];
    let blocked = Obstacles::new(Some(&square), pose, &robots).unwrap();
    nav.update(&blocked, start).unwrap();
    assert_eq!(nav.replans(), 1);
}
