//! The occupancy grid navigation plans on, and what it is built from: the parameters, the
//! obstacles (the object, the other robots, the lab walls) with their exact clearance, and the
//! errors. It is its own module because both the planner ([`crate::navigation`]) and the way out
//! of an obstacle's margin ([`crate::escape`]) stand on it, and the planner uses the way out:
//! with the grid in either of them, each would need the other.
//!
//! Safety does not rest on the grid: a cell is free only if its centre has clearance ≥ required +
//! half a cell diagonal (so every 8-connected step between free cells is clear).

use geometry::{Polygon, PolygonError, Pose2, Vec2};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Navigation parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NavConfig {
    /// Lab lower-left corner in W, m.
    pub lab_min: [f64; 2],
    /// Lab upper-right corner in W, m (the paper's lab: 4 m × 3 m).
    pub lab_max: [f64; 2],
    /// Grid cell size, m.
    pub resolution: f64,
    /// Robot radius, m.
    pub robot_radius: f64,
    /// Extra clearance to the object beyond the robot radius, m.
    pub object_margin: f64,
    /// Extra clearance between two robot discs, m.
    pub robot_margin: f64,
    /// Extra clearance to the lab walls beyond the robot radius, m.
    pub wall_margin: f64,
    /// Pre-contact stand-off: the robot centre waits this far outside its dilated edge, m.
    pub standoff: f64,
    /// Largest number of A* node expansions before giving up.
    pub max_expansions: usize,
}

impl Default for NavConfig {
    fn default() -> Self {
        Self {
            lab_min: [0.0, 0.0],
            lab_max: [4.0, 3.0],
            resolution: 0.02,
            robot_radius: 0.135,
            object_margin: 0.02,
            robot_margin: 0.02,
            wall_margin: 0.0,
            standoff: 0.05,
            max_expansions: 400_000,
        }
    }
}

/// Why no path could be given.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum NavError {
    /// A parameter is out of range.
    #[error("navigation parameter `{field}` = {value} is invalid ({expected})")]
    BadParameter {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A start or goal coordinate is not a finite number.
    #[error("{what} ({x}, {y}) is not a finite point")]
    NonFinite {
        /// Which point ("start" or "goal").
        what: &'static str,
        /// x, m.
        x: f64,
        /// y, m.
        y: f64,
    },
    /// No grid cell in the lab is free: there is nowhere to leave a start for.
    #[error("no free grid cell in the lab to leave ({x:.3}, {y:.3}) for")]
    NoFreeCell {
        /// x, m.
        x: f64,
        /// y, m.
        y: f64,
    },
    /// A robot standing at the goal would overlap an obstacle or leave the lab (its body, not
    /// merely the margin: a goal inside the margin is reached by the reverse of its escape).
    #[error("goal ({x:.3}, {y:.3}) is inside an obstacle (body clearance {clearance:.3} m)")]
    GoalBlocked {
        /// x, m.
        x: f64,
        /// y, m.
        y: f64,
        /// The robot body's clearance there, margins not counted, m (negative).
        clearance: f64,
    },
    /// Every reachable cell was searched: the goal is cut off.
    #[error("goal ({x:.3}, {y:.3}) is unreachable: all {expanded} reachable cells searched")]
    Unreachable {
        /// Goal x, m.
        x: f64,
        /// Goal y, m.
        y: f64,
        /// Cells expanded.
        expanded: usize,
    },
    /// The search hit `max_expansions`.
    #[error("search gave up after {0} expansions (max_expansions)")]
    SearchLimit(usize),
    /// The object polygon could not be placed in the world.
    #[error("object polygon: {0}")]
    Polygon(#[from] PolygonError),
}

impl NavConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), NavError> {
        let bad = |field, value: f64, expected| {
            Err(NavError::BadParameter {
                field,
                value,
                expected,
            })
        };
        for (field, v) in [
            ("resolution", self.resolution),
            ("robot_radius", self.robot_radius),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v, "finite, > 0");
            }
        }
        for (field, v) in [
            ("object_margin", self.object_margin),
            ("robot_margin", self.robot_margin),
            ("wall_margin", self.wall_margin),
            ("standoff", self.standoff),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v, "finite, ≥ 0");
            }
        }
        for k in 0..2 {
            if !(self.lab_min[k].is_finite()
                && self.lab_max[k].is_finite()
                && self.lab_max[k] > self.lab_min[k])
            {
                return bad("lab_max", self.lab_max[k], "finite and > lab_min");
            }
        }
        let cells = ((self.lab_max[0] - self.lab_min[0]) / self.resolution)
            * ((self.lab_max[1] - self.lab_min[1]) / self.resolution);
        if cells > 1e8 {
            return bad("resolution", self.resolution, "at most 1e8 grid cells");
        }
        if self.max_expansions == 0 {
            return bad("max_expansions", 0.0, "≥ 1");
        }
        Ok(())
    }
}

/// What the robot must avoid, in W.
#[derive(Debug, Clone)]
pub struct Obstacles {
    object_w: Option<Polygon>,
    robots_w: Vec<Vec2>,
}

impl Obstacles {
    /// The object (polygon in S placed at `object_pose_w`) and the other robots' centres.
    pub fn new(
        object_s: Option<&Polygon>,
        object_pose_w: Pose2,
        robots_w: &[Vec2],
    ) -> Result<Self, NavError> {
        let object_w = match object_s {
            Some(p) => Some(Polygon::new(
                p.vertices()
                    .iter()
                    .map(|v| object_pose_w.transform_point(*v))
                    .collect(),
            )?),
            None => None,
        };
        Ok(Self {
            object_w,
            robots_w: robots_w.to_vec(),
        })
    }

    /// Clearance of a robot centred at `p` beyond what `config` requires, m (≥ 0 ⇔ allowed).
    pub fn clearance(&self, config: &NavConfig, p: Vec2) -> f64 {
        let r = config.robot_radius;
        let mut c = f64::INFINITY;
        if let Some(o) = &self.object_w {
            c = c.min(o.signed_distance(p) - r - config.object_margin);
        }
        for q in &self.robots_w {
            c = c.min((p - q).norm() - 2.0 * r - config.robot_margin);
        }
        let wall = (p.x - config.lab_min[0])
            .min(config.lab_max[0] - p.x)
            .min(p.y - config.lab_min[1])
            .min(config.lab_max[1] - p.y);
        c.min(wall - r - config.wall_margin)
    }

    /// Clearance of the robot's body at `p`, margins not counted, m (< 0: it overlaps the
    /// object or a teammate, or leaves the lab).
    pub fn body_clearance(&self, config: &NavConfig, p: Vec2) -> f64 {
        let bare = NavConfig {
            object_margin: 0.0,
            robot_margin: 0.0,
            wall_margin: 0.0,
            ..config.clone()
        };
        self.clearance(&bare, p)
    }

    /// Exactly `self.clearance(config, p) < threshold` (the grid's test), but cheaper: the
    /// robots and walls are checked first, and the object's signed distance, by far the
    /// dearest term, is computed only when they do not already block `p` and `p` lies inside
    /// `reach` (the object's bounding box grown by what could still block).
    ///
    /// `clearance` is a `min` of its terms, and `f64::min` skips NaN, so it is below
    /// `threshold` exactly when one of its terms is (a NaN term never is): the terms can be
    /// tested one by one in any order.
    fn blocks(
        &self,
        config: &NavConfig,
        p: Vec2,
        threshold: f64,
        reach: Option<&ObjectReach>,
    ) -> bool {
        let r = config.robot_radius;
        let wall = (p.x - config.lab_min[0])
            .min(config.lab_max[0] - p.x)
            .min(p.y - config.lab_min[1])
            .min(config.lab_max[1] - p.y);
        if wall - r - config.wall_margin < threshold {
            return true;
        }
        if self
            .robots_w
            .iter()
            .any(|q| (p - q).norm() - 2.0 * r - config.robot_margin < threshold)
        {
            return true;
        }
        match &self.object_w {
            Some(o) if reach.is_none_or(|b| b.may_block(p)) => {
                o.signed_distance(p) - r - config.object_margin < threshold
            }
            _ => false,
        }
    }

    /// Whether the straight segment `a`–`b` keeps clearance ≥ 0 everywhere (sampled with the
    /// Lipschitz bound, so no violation can hide between samples).
    pub fn segment_clear(&self, config: &NavConfig, a: Vec2, b: Vec2) -> bool {
        let len = (b - a).norm();
        let step = config.resolution * 0.25;
        let k = (len / step).ceil().max(1.0) as usize;
        let spacing = len / k as f64;
        (0..=k).all(|i| {
            let p = a + (b - a) * (i as f64 / k as f64);
            self.clearance(config, p) >= 0.5 * spacing
        })
    }
}

/// Occupancy grid over the lab (true = blocked), built conservatively from [`Obstacles`].
#[derive(Debug, Clone)]
pub struct OccupancyGrid {
    nx: usize,
    ny: usize,
    blocked: Vec<bool>,
}

impl OccupancyGrid {
    /// Rasterizes the obstacles.
    pub fn build(config: &NavConfig, obstacles: &Obstacles) -> Result<Self, NavError> {
        config.validate()?;
        let res = config.resolution;
        let nx = ((config.lab_max[0] - config.lab_min[0]) / res).floor() as usize;
        let ny = ((config.lab_max[1] - config.lab_min[1]) / res).floor() as usize;
        let inflate = res * std::f64::consts::FRAC_1_SQRT_2;
        let reach = obstacles
            .object_w
            .as_ref()
            .map(|o| ObjectReach::new(o, config, inflate));
        let mut blocked = vec![false; nx * ny];
        for iy in 0..ny {
            for ix in 0..nx {
                let p = cell_centre(config, ix, iy);
                blocked[iy * nx + ix] = obstacles.blocks(config, p, inflate, reach.as_ref());
            }
        }
        Ok(Self { nx, ny, blocked })
    }

    /// The grid cell by cell from [`Obstacles::clearance`], without the pruning of [`build`]:
    /// the reference the fast path is tested against.
    ///
    /// [`build`]: OccupancyGrid::build
    #[cfg(test)]
    fn build_reference(config: &NavConfig, obstacles: &Obstacles) -> Result<Self, NavError> {
        config.validate()?;
        let res = config.resolution;
        let nx = ((config.lab_max[0] - config.lab_min[0]) / res).floor() as usize;
        let ny = ((config.lab_max[1] - config.lab_min[1]) / res).floor() as usize;
        let inflate = res * std::f64::consts::FRAC_1_SQRT_2;
        let mut blocked = vec![false; nx * ny];
        for iy in 0..ny {
            for ix in 0..nx {
                let p = cell_centre(config, ix, iy);
                blocked[iy * nx + ix] = obstacles.clearance(config, p) < inflate;
            }
        }
        Ok(Self { nx, ny, blocked })
    }

    /// Cells along x and y.
    pub fn size(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// Whether cell `(ix, iy)` is blocked (outside counts as blocked).
    pub fn is_blocked(&self, ix: usize, iy: usize) -> bool {
        ix >= self.nx || iy >= self.ny || self.blocked[iy * self.nx + ix]
    }
}

/// Where the object can block a grid cell: outside its bounding box grown by `need` (robot
/// radius + object margin + the grid's inflation) the object's term cannot be below the grid's
/// threshold, because the distance to the box is a lower bound on the distance to the polygon.
///
/// `need` carries a guard far above the rounding of `signed_distance` (relative 1e-9 of the
/// coordinates' size, against errors of a few 1e-16), so a pruned cell is one whose exact test
/// would have said "free" too: the grid is bit for bit the one built without pruning. Outside
/// the box the polygon's inside test is false as well: no edge straddles `p`'s row, or all
/// crossings of its row lie on one side of `p`, farther than the rounding of the crossing.
#[derive(Debug, Clone, Copy)]
struct ObjectReach {
    lo: Vec2,
    hi: Vec2,
    need2: f64,
}

impl ObjectReach {
    fn new(object_w: &Polygon, config: &NavConfig, threshold: f64) -> Self {
        let (lo, hi) = object_w.bounds();
        let scale = [lo.x, lo.y, hi.x, hi.y]
            .into_iter()
            .chain(config.lab_min)
            .chain(config.lab_max)
            .fold(1.0_f64, |m, v| m.max(v.abs()));
        let need = config.robot_radius + config.object_margin + threshold;
        let need = need + 1e-9 * (need + scale);
        // An overflowing square is +inf: nothing is pruned, every cell gets the exact test.
        Self {
            lo,
            hi,
            need2: need * need,
        }
    }

    /// False only when the object's term certainly does not block `p`.
    fn may_block(&self, p: Vec2) -> bool {
        let dx = (self.lo.x - p.x).max(p.x - self.hi.x).max(0.0);
        let dy = (self.lo.y - p.y).max(p.y - self.hi.y).max(0.0);
        let d2 = dx * dx + dy * dy;
        // A NaN keeps the exact test.
        d2.is_nan() || d2 <= self.need2
    }
}

/// The centre of grid cell `(ix, iy)` in W, m.
pub(crate) fn cell_centre(config: &NavConfig, ix: usize, iy: usize) -> Vec2 {
    Vec2::new(
        config.lab_min[0] + (ix as f64 + 0.5) * config.resolution,
        config.lab_min[1] + (iy as f64 + 0.5) * config.resolution,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A simple polygon: star-shaped about `c`, one vertex per angular sector (so the angles
    /// increase strictly and no edges cross).
    fn star(c: (f64, f64), radii: &[f64], jitter: &[f64]) -> Option<Polygon> {
        let n = radii.len();
        let vertices = radii
            .iter()
            .zip(jitter)
            .enumerate()
            .map(|(k, (r, u))| {
                let a = std::f64::consts::TAU * (k as f64 + 0.8 * u) / n as f64;
                Vec2::new(c.0 + r * a.cos(), c.1 + r * a.sin())
            })
            .collect();
        Polygon::new(vertices).ok()
    }

    fn config(offset: (f64, f64), res: f64, radius: f64, margins: (f64, f64, f64)) -> NavConfig {
        NavConfig {
            lab_min: [offset.0, offset.1],
            lab_max: [offset.0 + 2.0, offset.1 + 1.5],
            resolution: res,
            robot_radius: radius,
            object_margin: margins.0,
            robot_margin: margins.1,
            wall_margin: margins.2,
            ..NavConfig::default()
        }
    }

    fn assert_same(config: &NavConfig, obstacles: &Obstacles) {
        let fast = OccupancyGrid::build(config, obstacles).unwrap();
        let slow = OccupancyGrid::build_reference(config, obstacles).unwrap();
        assert_eq!(fast.size(), slow.size());
        let (nx, _) = fast.size();
        if let Some(i) = (0..fast.blocked.len()).find(|&i| fast.blocked[i] != slow.blocked[i]) {
            panic!(
                "cell ({}, {}): pruned grid says blocked = {}, cell-by-cell grid {}",
                i % nx,
                i / nx,
                fast.blocked[i],
                slow.blocked[i]
            );
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// The pruned grid is the cell-by-cell grid, for random non-convex objects anywhere in
        /// (or partly out of) the lab, with and without teammates, at several resolutions.
        #[test]
        fn pruned_grid_equals_cell_by_cell(
            offset in (-50.0..50.0f64, -50.0..50.0f64),
            centre in (-0.5..2.5f64, -0.5..2.0f64),
            radii in proptest::collection::vec(0.02..0.8f64, 3..12),
            jitter in proptest::collection::vec(0.0..1.0f64, 12),
            theta in -4.0..4.0f64,
            robots in proptest::collection::vec((-0.2..2.2f64, -0.2..1.7f64), 0..5),
            res in 0.015..0.1f64,
            radius in 0.01..0.25f64,
            margins in (0.0..0.05f64, 0.0..0.05f64, 0.0..0.05f64),
        ) {
            let cfg = config(offset, res, radius, margins);
            let Some(shape) = star((0.0, 0.0), &radii, &jitter[..radii.len()]) else {
                return Ok(());
            };
            let pose = Pose2::new(offset.0 + centre.0, offset.1 + centre.1, theta);
            let robots: Vec<Vec2> = robots
                .iter()
                .map(|&(x, y)| Vec2::new(offset.0 + x, offset.1 + y))
                .collect();
            for k in [0, robots.len()] {
                let obstacles = Obstacles::new(Some(&shape), pose, &robots[..k]).unwrap();
                assert_same(&cfg, &obstacles);
            }
        }
    }

    /// A teammate at NaN is skipped by `clearance` (`f64::min` drops NaN); the pruned grid
    /// skips it the same way, and an object far outside the lab prunes every cell.
    #[test]
    fn pruned_grid_equals_cell_by_cell_edge_cases() {
        let cfg = NavConfig::default();
        let shape = Polygon::rectangle(0.6, 0.4).unwrap();
        let nan = [Vec2::new(f64::NAN, 1.0), Vec2::new(1.0, 1.0)];
        for pose in [
            Pose2::new(2.0, 1.5, 0.3),
            Pose2::new(0.1, 0.1, 0.0),
            Pose2::new(100.0, -40.0, 1.0),
        ] {
            for robots in [&nan[..], &nan[..1], &[]] {
                let obstacles = Obstacles::new(Some(&shape), pose, robots).unwrap();
                assert_same(&cfg, &obstacles);
            }
        }
        let none = Obstacles::new(None, Pose2::identity(), &nan).unwrap();
        assert_same(&cfg, &none);
    }

    /// The reach is the bounding box grown by the whole requirement: cells just inside it are
    /// tested exactly, cells beyond it are not.
    #[test]
    fn object_reach_bounds() {
        let cfg = NavConfig::default();
        let square = Polygon::rectangle(1.0, 1.0).unwrap();
        let inflate = cfg.resolution * std::f64::consts::FRAC_1_SQRT_2;
        let reach = ObjectReach::new(&square, &cfg, inflate);
        let need = cfg.robot_radius + cfg.object_margin + inflate;
        assert!(reach.may_block(Vec2::new(0.0, 0.0)));
        assert!(reach.may_block(Vec2::new(0.5 + need, 0.0)));
        assert!(!reach.may_block(Vec2::new(0.5 + need + 1e-6, 0.0)));
        // Diagonally the reach is round: the box corner grown by a disc.
        let d = need * std::f64::consts::FRAC_1_SQRT_2;
        assert!(reach.may_block(Vec2::new(0.5 + d, 0.5 + d)));
        assert!(!reach.may_block(Vec2::new(0.5 + need, 0.5 + need)));
    }
}
