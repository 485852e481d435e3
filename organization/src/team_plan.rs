//! The team's set-up as one problem: every robot's way from where it stands to its goal, in
//! space and time, so that no two robots' discs ever come closer than the navigation margin
//! allows. Prioritized planning (Silver, "Cooperative Pathfinding", 2005): robots are planned one
//! after another in a priority order; each plans against the trajectories of those before it
//! (the reservation table) with space-time A* over (grid cell, time step), waiting allowed; a
//! robot that has arrived keeps its goal for ever. If an order fails, other orders are tried
//! (deterministically), and only when all fail is the failure reported, naming robots and causes.
//!
//! The reservation table holds each planned robot's disc along its piecewise-linear trajectory,
//! and a move is tested against it exactly (the closest approach of two points moving at
//! constant velocity, [`Trajectory::closest_approach`]): this covers vertex, edge, swap and
//! crossing conflicts at once, and costs one test per planned robot instead of one look-up per
//! cell a disc covers.
//!
//! The result is a pure function of its inputs (no clocks, no hash-order dependence, seeded
//! permutations), so every organizer that solves the same problem from the same adopted
//! formation obtains the same team plan and drives its own trajectory from it.
//!
//! Each robot first tries its lone shortest path ([`plan_on_grid`]) at full speed; only if that
//! conflicts with the robots before it does it search in space and time. The grid part of a
//! searched trajectory is then shortened by line of sight wherever the shortcut is clear of the
//! obstacles and of every reservation over the same times, so vertex times (and arrival) stay.

mod space_time;

use crate::navigation::{
    GridEnds, NavConfig, NavError, Obstacles, OccupancyGrid, attach_where, cell_centre,
    plan_on_grid,
};
use crate::trajectory::{Trajectory, TrajectoryError};
use geometry::Vec2;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use space_time::{Field, Search, distance_field};
use thiserror::Error;

/// Slack of the separation tests for rounding, m.
const SEPARATION_SLACK: f64 = 1e-9;

/// Team planning parameters (the grid, robot size and margins come from [`NavConfig`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TeamPlanConfig {
    /// Top speed the trajectories are timed at (diagonal grid steps run at it, straight ones at
    /// 1/√2 of it), m/s.
    pub speed: f64,
    /// The search minimises arrival time (in time steps) plus this weight times the cells
    /// driven: among equally early ways, the shorter and the one that waits rather than
    /// wanders (0: time only).
    pub length_weight: f64,
    /// Weight on the search's heuristic (weighted A*: ≥ 1; each robot's cost is within this
    /// factor of the best against the same reservations, and the search expands far fewer
    /// states than at 1).
    pub heuristic_weight: f64,
    /// Space-time A* expansions per robot and order before that order is given up.
    pub max_expansions: usize,
    /// Distinct priority orders tried before the plan fails.
    pub max_orders: usize,
    /// Space-time A* expansions over the whole plan — every robot of every order tried —
    /// before it fails: without it a team whose every order fails spends `max_orders × robots ×
    /// max_expansions`, minutes of CPU at 64 robots. Counted in expansions, not seconds, so
    /// every organizer solving the same problem gives up at the same point.
    pub max_plan_expansions: usize,
}

impl Default for TeamPlanConfig {
    fn default() -> Self {
        Self {
            speed: 0.2,
            length_weight: 0.1,
            heuristic_weight: 1.5,
            max_expansions: 200_000,
            max_orders: 6,
            max_plan_expansions: 2_000_000,
        }
    }
}

impl TeamPlanConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), TeamPlanError> {
        let bad = |field, value: f64, expected| {
            Err(TeamPlanError::BadParameter {
                field,
                value,
                expected,
            })
        };
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return bad("speed", self.speed, "finite, > 0");
        }
        if !(self.length_weight.is_finite() && self.length_weight >= 0.0) {
            return bad("length_weight", self.length_weight, "finite, ≥ 0");
        }
        if !(self.heuristic_weight.is_finite() && self.heuristic_weight >= 1.0) {
            return bad("heuristic_weight", self.heuristic_weight, "finite, ≥ 1");
        }
        if self.max_expansions == 0 {
            return bad("max_expansions", 0.0, "≥ 1");
        }
        if self.max_orders == 0 {
            return bad("max_orders", 0.0, "≥ 1");
        }
        if self.max_plan_expansions == 0 {
            return bad("max_plan_expansions", 0.0, "≥ 1");
        }
        Ok(())
    }
}

/// One robot of the problem: where it stands and where it must go, W, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeamMember {
    /// Where it stands now (may be inside an obstacle's margin: it leaves first).
    pub start: Vec2,
    /// Its goal (its pre-contact pose's position).
    pub goal: Vec2,
}

/// Why one robot could not be planned in one priority order.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Blocked {
    /// A robot before it in the order ends its trajectory too close to this robot's goal.
    #[error("robot {by} ends within reach of its goal")]
    GoalTaken {
        /// The robot parked there.
        by: usize,
    },
    /// Every reachable (cell, time) state was searched without a conflict-free way.
    #[error("no conflict-free way after {expanded} (cell, time) expansions")]
    NoPath {
        /// States expanded.
        expanded: usize,
    },
    /// The search hit `max_expansions`.
    #[error("search gave up after {0} expansions (max_expansions)")]
    SearchLimit(usize),
    /// The whole plan's expansions reached `max_plan_expansions`.
    #[error("the plan's search budget is spent ({0} expansions, max_plan_expansions)")]
    PlanBudget(usize),
}

/// One failed priority order: which robot could not be planned, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderFailure {
    /// Index of the order in the planner's sequence of orders.
    pub order_index: usize,
    /// The order (robot indices, highest priority first).
    pub order: Vec<usize>,
    /// The robot that could not be planned.
    pub robot: usize,
    /// Why.
    pub cause: Blocked,
}

/// Why no team plan could be given.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TeamPlanError {
    /// A parameter is out of range.
    #[error("team planning parameter `{field}` = {value} is invalid ({expected})")]
    BadParameter {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// The navigation settings or the grid are unusable.
    #[error("navigation: {0}")]
    Navigation(NavError),
    /// A robot cannot reach its goal even with the others away: no order can help.
    #[error("robot {robot} cannot reach its goal even alone: {source}")]
    Alone {
        /// The robot.
        robot: usize,
        /// Why.
        source: NavError,
    },
    /// Two goals are so close that the robots' bodies would overlap there.
    #[error("goals of robots {a} and {b} are {distance:.3} m apart: their bodies would overlap")]
    GoalsOverlap {
        /// One robot.
        a: usize,
        /// The other.
        b: usize,
        /// Distance between the goals, m.
        distance: f64,
    },
    /// Every priority order tried failed.
    #[error("no priority order of the {tried} tried works: {}", describe(failures))]
    NoOrder {
        /// Orders tried.
        tried: usize,
        /// Each order's failure, in the order tried.
        failures: Vec<OrderFailure>,
        /// Space-time expansions the orders spent together.
        expansions: usize,
    },
    /// A trajectory could not be formed (a bug, reported rather than hidden).
    #[error("trajectory: {0}")]
    Trajectory(#[from] TrajectoryError),
}

fn describe(failures: &[OrderFailure]) -> String {
    failures
        .iter()
        .map(|f| {
            format!(
                "order {} stops at robot {}: {}",
                f.order_index, f.robot, f.cause
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Every robot's trajectory, from the plan's time zero.
#[derive(Debug, Clone, PartialEq)]
pub struct TeamPlan {
    /// Per robot (the members' indices), its trajectory.
    pub trajectories: Vec<Trajectory>,
    /// The priority order that worked (robot indices, highest first).
    pub order: Vec<usize>,
    /// Its index in the planner's sequence of orders (re-plan from `order_index + 1` for a
    /// different one).
    pub order_index: usize,
    /// The orders tried before it, and why each failed.
    pub rejected: Vec<OrderFailure>,
    /// Space-time expansions spent finding it (every order tried).
    pub expansions: usize,
}

impl TeamPlan {
    /// Where `robot` is to be at time `t` (s from the plan's time zero); `None` for no such robot.
    pub fn sample(&self, robot: usize, t: f64) -> Option<Vec2> {
        self.trajectories.get(robot).map(|tr| tr.sample(t))
    }

    /// When the last robot arrives, s.
    pub fn end_time(&self) -> f64 {
        self.trajectories
            .iter()
            .map(Trajectory::end_time)
            .fold(0.0, f64::max)
    }
}

/// Plans the whole team. `obstacles` holds the object and the robots that stand still (in
/// contact and waiting: they are obstacles, not members); `members` the robots that move.
/// Priority orders are tried from `first_order` on (0 for a new problem; `order_index + 1` of a
/// plan that deadlocked, for a different one).
pub fn plan_team(
    nav: &NavConfig,
    config: &TeamPlanConfig,
    obstacles: &Obstacles,
    members: &[TeamMember],
    first_order: usize,
) -> Result<TeamPlan, TeamPlanError> {
    let grid = OccupancyGrid::build(nav, obstacles).map_err(TeamPlanError::Navigation)?;
    plan_team_on_grid(nav, config, &grid, obstacles, members, first_order)
}

/// As [`plan_team`] with the grid already built from `obstacles`.
pub fn plan_team_on_grid(
    nav: &NavConfig,
    config: &TeamPlanConfig,
    grid: &OccupancyGrid,
    obstacles: &Obstacles,
    members: &[TeamMember],
    first_order: usize,
) -> Result<TeamPlan, TeamPlanError> {
    nav.validate().map_err(TeamPlanError::Navigation)?;
    config.validate()?;
    let n = members.len();
    for a in 0..n {
        for b in a + 1..n {
            let distance = (members[a].goal - members[b].goal).norm();
            if distance.is_nan() || distance < 2.0 * nav.robot_radius {
                return Err(TeamPlanError::GoalsOverlap { a, b, distance });
            }
        }
    }
    let mut singles = Vec::with_capacity(n);
    for (robot, m) in members.iter().enumerate() {
        let alone = |source| TeamPlanError::Alone { robot, source };
        let lone = plan_on_grid(nav, grid, obstacles, m.start, m.goal).map_err(alone)?;
        let mut ends = GridEnds::find(nav, grid, obstacles, m.start, m.goal).map_err(alone)?;
        join_clear_of_teammates(nav, grid, obstacles, members, robot, &mut ends);
        singles.push(Single { lone, ends });
    }
    let problem = Problem {
        nav,
        config,
        grid,
        obstacles,
        members,
        singles,
        distance: vec![None; n],
        spent: 0,
    };
    problem.solve(first_order)
}

/// Least distance the pair (a, b) must keep: the margin's, unless they start or end closer
/// (then they may not come closer than that).
fn pair_separation(nav: &NavConfig, members: &[TeamMember], a: usize, b: usize) -> f64 {
    let (ma, mb) = (members[a], members[b]);
    (2.0 * nav.robot_radius + nav.robot_margin)
        .min((ma.start - mb.start).norm())
        .min((ma.goal - mb.goal).norm())
}

/// Re-attaches robot `k`'s ends to the grid where the join (the straight segment between its
/// grid cell and the way to its place) would pass a teammate's start or goal closer than their
/// separation: a formation's places can be as close as that separation, and the nearest cell
/// may lie on the neighbour's side, which would make the place unreachable once the neighbour
/// stands there (and a start impossible to leave while the neighbour still stands at its own).
/// The nearest cell whose join keeps every separation is taken instead, if there is one.
fn join_clear_of_teammates(
    nav: &NavConfig,
    grid: &OccupancyGrid,
    obstacles: &Obstacles,
    members: &[TeamMember],
    k: usize,
    ends: &mut GridEnds,
) {
    let clear = |end: Vec2, place: fn(&TeamMember) -> Vec2| {
        move |centre: Vec2| {
            members.iter().enumerate().all(|(j, m)| {
                j == k || {
                    let q = place(m);
                    let nearest = geometry::polygon::closest_point_on_segment(q, centre, end);
                    (nearest - q).norm() >= pair_separation(nav, members, k, j) - SEPARATION_SLACK
                }
            })
        }
    };
    let centre = |cell: usize| {
        let (nx, _) = grid.size();
        cell_centre(nav, cell % nx, cell / nx)
    };
    if let Some(&end) = ends.tail.first() {
        let keep = clear(end, |m| m.goal);
        if !keep(centre(ends.goal_cell))
            && let Some(cell) = attach_where(nav, grid, obstacles, end, keep)
        {
            ends.goal_cell = cell;
        }
    }
    if let Some(&end) = ends.lead.last() {
        let keep = clear(end, |m| m.start);
        if !keep(centre(ends.start_cell))
            && let Some(cell) = attach_where(nav, grid, obstacles, end, keep)
        {
            ends.start_cell = cell;
        }
    }
}

/// What one robot needs whatever the order: its lone path and where it enters the grid.
struct Single {
    lone: Vec<Vec2>,
    ends: GridEnds,
}

struct Problem<'a> {
    nav: &'a NavConfig,
    config: &'a TeamPlanConfig,
    grid: &'a OccupancyGrid,
    obstacles: &'a Obstacles,
    members: &'a [TeamMember],
    singles: Vec<Single>,
    /// Per robot, the static distances to its goal cell from every cell (the search's
    /// heuristic), computed when first needed.
    distance: Vec<Option<Field>>,
    /// Space-time expansions spent so far, every order's searches together.
    spent: usize,
}

/// A planned robot's trajectory as the later ones must respect it.
struct Reservation<'t> {
    robot: usize,
    trajectory: &'t Trajectory,
    /// Least allowed centre distance to the robot being planned, m.
    separation: f64,
}

fn conflict_free(reservations: &[Reservation<'_>], a: Vec2, ta: f64, b: Vec2, tb: f64) -> bool {
    reservations
        .iter()
        .all(|r| r.trajectory.closest_approach(a, ta, b, tb) >= r.separation - SEPARATION_SLACK)
}

fn trajectory_conflict_free(reservations: &[Reservation<'_>], points: &[(Vec2, f64)]) -> bool {
    points
        .windows(2)
        .all(|w| conflict_free(reservations, w[0].0, w[0].1, w[1].0, w[1].1))
}

impl Problem<'_> {
    /// Orders from `first` on, duplicates skipped, until `max_orders` distinct ones have failed.
    fn solve(mut self, first: usize) -> Result<TeamPlan, TeamPlanError> {
        let mut tried: Vec<Vec<usize>> = Vec::new();
        let mut failures = Vec::new();
        let lengths: Vec<f64> = self.singles.iter().map(|s| path_length(&s.lone)).collect();
        // Permutations can repeat for small teams: bound the indices looked at, not just the
        // distinct orders.
        let last = first.saturating_add(self.config.max_orders.saturating_mul(4));
        for order_index in first..last {
            if tried.len() >= self.config.max_orders
                || self.spent >= self.config.max_plan_expansions
            {
                break;
            }
            let order = priority_order(&lengths, order_index);
            if tried.contains(&order) {
                continue;
            }
            tried.push(order.clone());
            match self.plan_order(&order)? {
                Ok(trajectories) => {
                    tracing::debug!(spent = self.spent, order_index, "team plan found");
                    return Ok(TeamPlan {
                        trajectories,
                        order,
                        order_index,
                        rejected: failures,
                        expansions: self.spent,
                    });
                }
                Err((robot, cause)) => failures.push(OrderFailure {
                    order_index,
                    order,
                    robot,
                    cause,
                }),
            }
        }
        tracing::debug!(spent = self.spent, tried = tried.len(), "no team plan");
        Err(TeamPlanError::NoOrder {
            tried: tried.len(),
            failures,
            expansions: self.spent,
        })
    }

    /// Separation the pair (a, b) must keep: the margin's, unless they start or end closer
    /// (then they may not come closer than that).
    fn separation(&self, a: usize, b: usize) -> f64 {
        pair_separation(self.nav, self.members, a, b)
    }

    /// Plans the robots in `order`; the first that cannot be planned and why.
    #[allow(clippy::type_complexity)]
    fn plan_order(
        &mut self,
        order: &[usize],
    ) -> Result<Result<Vec<Trajectory>, (usize, Blocked)>, TeamPlanError> {
        let n = self.members.len();
        let mut planned: Vec<Option<Trajectory>> = vec![None; n];
        for (rank, &k) in order.iter().enumerate() {
            let trajectory = {
                let reservations: Vec<Reservation<'_>> = order[..rank]
                    .iter()
                    .filter_map(|&j| {
                        planned[j].as_ref().map(|trajectory| Reservation {
                            robot: j,
                            trajectory,
                            separation: self.separation(k, j),
                        })
                    })
                    .collect();
                match self.plan_one(k, &reservations)? {
                    Ok(t) => t,
                    Err(cause) => return Ok(Err((k, cause))),
                }
            };
            planned[k] = Some(trajectory);
        }
        Ok(Ok(planned.into_iter().flatten().collect()))
    }

    fn plan_one(
        &mut self,
        k: usize,
        reservations: &[Reservation<'_>],
    ) -> Result<Result<Trajectory, Blocked>, TeamPlanError> {
        let goal = self.members[k].goal;
        let mut free_after = 0.0_f64;
        for r in reservations {
            match r.trajectory.last_time_within(goal, r.separation) {
                Some(t) if t.is_infinite() => return Ok(Err(Blocked::GoalTaken { by: r.robot })),
                Some(t) => free_after = free_after.max(t),
                None => {}
            }
        }
        let lone = Trajectory::at_speed(&self.singles[k].lone, 0.0, self.config.speed)?;
        if lone.end_time() >= free_after && trajectory_conflict_free(reservations, lone.points()) {
            return Ok(Ok(lone));
        }
        if self.distance[k].is_none() {
            self.distance[k] = Some(distance_field(
                self.nav,
                self.grid,
                self.singles[k].ends.goal_cell,
            ));
        }
        let search = Search {
            nav: self.nav,
            config: self.config,
            grid: self.grid,
            ends: &self.singles[k].ends,
            distance: match &self.distance[k] {
                Some(f) => f,
                None => return Ok(Err(Blocked::NoPath { expanded: 0 })),
            },
            reservations,
            free_after,
            limit: self
                .config
                .max_expansions
                .min(self.config.max_plan_expansions.saturating_sub(self.spent)),
        };
        let (found, expanded) = search.run();
        self.spent = self.spent.saturating_add(expanded);
        let points = match found {
            Ok(p) => p,
            Err(Blocked::SearchLimit(e)) if self.spent >= self.config.max_plan_expansions => {
                return Ok(Err(Blocked::PlanBudget(e)));
            }
            Err(cause) => return Ok(Err(cause)),
        };
        let points = smooth(self.nav, self.obstacles, reservations, points);
        Ok(Ok(Trajectory::new(points)?))
    }
}

/// Priority order number `index`: 0 farthest (lone path) first, 1 nearest first, then seeded
/// permutations. Ties by robot index.
fn priority_order(lengths: &[f64], index: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..lengths.len()).collect();
    match index {
        0 => order.sort_by(|&a, &b| lengths[b].total_cmp(&lengths[a]).then(a.cmp(&b))),
        1 => order.sort_by(|&a, &b| lengths[a].total_cmp(&lengths[b]).then(a.cmp(&b))),
        k => order.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(k as u64)),
    }
    order
}

fn path_length(path: &[Vec2]) -> f64 {
    path.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// A polyline driven from `t0` to `t1` at constant speed along its length (a zero-length one
/// stands still); repeated points are dropped.
fn timed_leg(leg: &[Vec2], t0: f64, t1: f64) -> Vec<(Vec2, f64)> {
    let total = path_length(leg);
    let mut out = vec![(leg[0], t0)];
    let mut run = 0.0;
    for w in leg.windows(2) {
        let d = (w[1] - w[0]).norm();
        if d == 0.0 {
            continue;
        }
        run += d;
        out.push((w[1], t0 + (t1 - t0) * (run / total)));
    }
    if out.len() > 1 {
        let last = out.len() - 1;
        out[last].1 = t1;
    } else {
        out.push((leg[leg.len() - 1], t1));
    }
    out
}

/// Drops vertices where the velocity does not change, then shortens the rest by line of sight
/// wherever the straight run (same start and end times) is clear of the obstacles and of the
/// reservations. The runs inside the margin (the start's escape, the goal's reverse escape) are
/// kept: no shortcut there could be checked against the grid's clearance.
fn smooth(
    nav: &NavConfig,
    obstacles: &Obstacles,
    reservations: &[Reservation<'_>],
    points: Vec<(Vec2, f64)>,
) -> Vec<(Vec2, f64)> {
    let mut kept: Vec<(Vec2, f64)> = Vec::with_capacity(points.len());
    for p in points {
        if kept.len() >= 2 {
            let (a, ta) = kept[kept.len() - 2];
            let (b, tb) = kept[kept.len() - 1];
            let v1 = (b - a) / (tb - ta);
            let v2 = (p.0 - b) / (p.1 - tb);
            if (v1 - v2).norm() < 1e-9 {
                kept.pop();
            }
        }
        kept.push(p);
    }
    let clear = |i: usize| obstacles.clearance(nav, kept[i].0) >= 0.0;
    let mut out = vec![kept[0]];
    let mut i = 0;
    while i + 1 < kept.len() {
        let mut j = i + 1;
        if clear(i) {
            let mut k = kept.len() - 1;
            while k > i + 1 {
                let ((a, ta), (b, tb)) = (kept[i], kept[k]);
                if clear(k)
                    && conflict_free(reservations, a, ta, b, tb)
                    && obstacles.segment_clear(nav, a, b)
                {
                    break;
                }
                k -= 1;
            }
            j = k;
        }
        out.push(kept[j]);
        i = j;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A place 1.3 mm farther than the separation from its neighbour's, 9.5 mm to the right of
    /// a cell centre: the nearest cell is on the neighbour's side, and its join to the place
    /// passes the neighbour's place closer than the separation (once the neighbour stands
    /// there, the place cannot be reached). The join is moved to a cell clear of it.
    #[test]
    fn the_join_to_the_grid_keeps_clear_of_a_neighbours_place() {
        let nav = NavConfig {
            lab_max: [4.0, 3.0],
            ..NavConfig::default()
        };
        let res = nav.resolution;
        let d = 2.0 * nav.robot_radius + nav.robot_margin;
        let obstacles = Obstacles::new(None, geometry::Pose2::identity(), &[]).unwrap();
        let grid = OccupancyGrid::build(&nav, &obstacles).unwrap();
        let goal = Vec2::new(100.5 * res + 0.0095, 100.5 * res);
        let members = [
            TeamMember {
                start: Vec2::new(0.5, 0.5),
                goal: goal - Vec2::new(d + 0.0013, 0.0),
            },
            TeamMember {
                start: Vec2::new(3.5, 0.5),
                goal,
            },
        ];
        let sep = pair_separation(&nav, &members, 0, 1);
        let join_gap = |ends: &GridEnds| {
            let (nx, _) = grid.size();
            let c = cell_centre(&nav, ends.goal_cell % nx, ends.goal_cell / nx);
            let q = members[0].goal;
            (geometry::polygon::closest_point_on_segment(q, c, ends.tail[0]) - q).norm()
        };
        let mut ends = GridEnds::find(&nav, &grid, &obstacles, members[1].start, goal).unwrap();
        assert!(
            join_gap(&ends) < sep - 1e-3,
            "the nearest cell's join passes the neighbour"
        );
        join_clear_of_teammates(&nav, &grid, &obstacles, &members, 1, &mut ends);
        assert!(
            join_gap(&ends) >= sep - SEPARATION_SLACK,
            "{} < {sep}",
            join_gap(&ends)
        );
        let (nx, _) = grid.size();
        let c = cell_centre(&nav, ends.goal_cell % nx, ends.goal_cell / nx);
        assert!((c - goal).norm() <= 3.0 * res * std::f64::consts::SQRT_2);
        assert!(obstacles.segment_clear(&nav, goal, c));
    }
}
