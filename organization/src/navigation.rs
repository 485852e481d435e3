//! Grid navigation to the pre-contact poses: A* on an occupancy grid over the lab, with the object
//! grown by the robot radius + a margin and the other robots as discs; the path is shortened by
//! line-of-sight shortcutting and re-planned when something moves onto it.
//!
//! Safety of the result does not rest on the grid: a cell is free only if its centre has clearance
//! ≥ required + half a cell diagonal (so every 8-connected step is clear), and every shortcut is
//! checked by sampling the exact clearance, which is 1-Lipschitz, with the sample spacing added
//! to the requirement. Search is bounded by `max_expansions`: an unreachable goal is an error,
//! never a hang.

use crate::escape::escape_path;
pub(crate) use crate::grid::cell_centre;
pub use crate::grid::{NavConfig, NavError, Obstacles, OccupancyGrid};
use geometry::{FeasibleSet, Pose2, Vec2};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// The pre-contact pose in W for position `w`: the robot centre on the dilated edge moved outward
/// by `standoff`, sensor axis along the pushing normal (towards the object).
pub fn pre_contact_pose(set: &FeasibleSet, w: f64, object_pose_w: Pose2, standoff: f64) -> Pose2 {
    let p = set.point(w);
    let centre_s = p.robot_center - p.normal * standoff;
    let c = object_pose_w.transform_point(centre_s);
    Pose2::new(c.x, c.y, object_pose_w.theta + p.heading)
}

#[derive(PartialEq)]
struct Node {
    f: f64,
    g: f64,
    idx: usize,
}
impl Eq for Node {}
impl Ord for Node {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on f; ties by larger g (deeper first), then index for determinism.
        other
            .f
            .total_cmp(&self.f)
            .then(self.g.total_cmp(&other.g))
            .then(other.idx.cmp(&self.idx))
    }
}
impl PartialOrd for Node {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// A collision-free polyline from `start` to `goal` (both included) on `grid`, built once for
/// `obstacles` ([`OccupancyGrid::build`]; re-use it for several robots with the same obstacles).
///
/// A start inside an obstacle or its grown margin is left first along the direction of
/// increasing clearance ([`escape_path`]); a goal inside the margin (but with the robot's body
/// clear) is reached by the reverse of its own escape. Only the part between the two is
/// shortened by line of sight: inside the margin no shortcut could be verified.
pub fn plan_on_grid(
    config: &NavConfig,
    grid: &OccupancyGrid,
    obstacles: &Obstacles,
    start: Vec2,
    goal: Vec2,
) -> Result<Vec<Vec2>, NavError> {
    let ends = GridEnds::find(config, grid, obstacles, start, goal)?;
    if ends.lead.len() == 1 && ends.tail.len() == 1 && obstacles.segment_clear(config, start, goal)
    {
        return Ok(vec![start, goal]);
    }
    let cells = grid_astar(config, grid, ends.start_cell, ends.goal_cell).map_err(|e| match e {
        NavError::Unreachable { expanded, .. } => NavError::Unreachable {
            x: goal.x,
            y: goal.y,
            expanded,
        },
        e => e,
    })?;
    let (nx, _) = grid.size();
    let mut middle = Vec::with_capacity(cells.len() + 2);
    middle.push(*ends.lead.last().unwrap_or(&start));
    middle.extend(cells.iter().map(|&i| cell_centre(config, i % nx, i / nx)));
    middle.push(*ends.tail.first().unwrap_or(&goal));
    let mut path = ends.lead[..ends.lead.len() - 1].to_vec();
    path.extend(shortcut(config, obstacles, &middle));
    path.extend_from_slice(&ends.tail[1..]);
    Ok(path)
}

/// Where a plan enters and leaves the grid: the escape from the start (`lead`, from the start
/// to a point the grid can attach, both included), its cell, the goal's cell and the way from
/// it to the goal (`tail`, from an attachable point to the goal, both included).
#[derive(Debug, Clone)]
pub(crate) struct GridEnds {
    pub(crate) lead: Vec<Vec2>,
    pub(crate) start_cell: usize,
    pub(crate) goal_cell: usize,
    pub(crate) tail: Vec<Vec2>,
}

impl GridEnds {
    pub(crate) fn find(
        config: &NavConfig,
        grid: &OccupancyGrid,
        obstacles: &Obstacles,
        start: Vec2,
        goal: Vec2,
    ) -> Result<Self, NavError> {
        for (what, p) in [("start", start), ("goal", goal)] {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(NavError::NonFinite {
                    what,
                    x: p.x,
                    y: p.y,
                });
            }
        }
        let body = obstacles.body_clearance(config, goal);
        if body.is_nan() || body < 0.0 {
            return Err(NavError::GoalBlocked {
                x: goal.x,
                y: goal.y,
                clearance: body,
            });
        }
        let enter = |p: Vec2| -> Result<(Vec<Vec2>, usize), NavError> {
            if let Some(cell) = attach(config, grid, obstacles, p) {
                return Ok((vec![p], cell));
            }
            let way = escape_path(config, obstacles, grid, p)?;
            let last = *way.last().unwrap_or(&p);
            let cell = attach(config, grid, obstacles, last)
                .ok_or(NavError::NoFreeCell { x: p.x, y: p.y })?;
            Ok((way, cell))
        };
        let (lead, start_cell) = enter(start)?;
        let (mut tail, goal_cell) = enter(goal)?;
        tail.reverse();
        Ok(Self {
            lead,
            start_cell,
            goal_cell,
            tail,
        })
    }
}

/// The nearest free cell that `p` reaches in a straight line with clearance (within 3 cells).
pub(crate) fn attach(
    config: &NavConfig,
    grid: &OccupancyGrid,
    obstacles: &Obstacles,
    p: Vec2,
) -> Option<usize> {
    attach_where(config, grid, obstacles, p, |_| true)
}

/// As [`attach`], among the cells whose centre `keep` accepts.
pub(crate) fn attach_where(
    config: &NavConfig,
    grid: &OccupancyGrid,
    obstacles: &Obstacles,
    p: Vec2,
    keep: impl Fn(Vec2) -> bool,
) -> Option<usize> {
    let (nx, _) = grid.size();
    let res = config.resolution;
    let cx = ((p.x - config.lab_min[0]) / res).floor() as isize;
    let cy = ((p.y - config.lab_min[1]) / res).floor() as isize;
    let mut best: Option<(f64, usize)> = None;
    for dy in -3..=3 {
        for dx in -3..=3 {
            let (ix, iy) = (cx + dx, cy + dy);
            if ix < 0 || iy < 0 || grid.is_blocked(ix as usize, iy as usize) {
                continue;
            }
            let c = cell_centre(config, ix as usize, iy as usize);
            let d = (c - p).norm();
            if best.is_none_or(|(bd, _)| d < bd) && keep(c) && obstacles.segment_clear(config, p, c)
            {
                best = Some((d, iy as usize * nx + ix as usize));
            }
        }
    }
    best.map(|(_, i)| i)
}

/// The 8-connected moves on the grid: cell offset and length in cells.
pub(crate) const MOVES: [(isize, isize, f64); 8] = [
    (1, 0, 1.0),
    (-1, 0, 1.0),
    (0, 1, 1.0),
    (0, -1, 1.0),
    (1, 1, std::f64::consts::SQRT_2),
    (1, -1, std::f64::consts::SQRT_2),
    (-1, 1, std::f64::consts::SQRT_2),
    (-1, -1, std::f64::consts::SQRT_2),
];

/// The free neighbour of cell `idx` one move `(dx, dy)` away, if any.
pub(crate) fn neighbour(grid: &OccupancyGrid, idx: usize, dx: isize, dy: isize) -> Option<usize> {
    let (nx, _) = grid.size();
    let (jx, jy) = ((idx % nx) as isize + dx, (idx / nx) as isize + dy);
    if jx < 0 || jy < 0 || grid.is_blocked(jx as usize, jy as usize) {
        return None;
    }
    Some(jy as usize * nx + jx as usize)
}

/// Shortest 8-connected cell sequence from `s` to `g` (both included), A* with the octile
/// heuristic, bounded by `max_expansions`.
fn grid_astar(
    config: &NavConfig,
    grid: &OccupancyGrid,
    s: usize,
    g: usize,
) -> Result<Vec<usize>, NavError> {
    let (nx, ny) = grid.size();
    let goal = cell_centre(config, g % nx, g / nx);
    let h = |i: usize| {
        let c = cell_centre(config, i % nx, i / nx);
        let (dx, dy) = ((c.x - goal.x).abs(), (c.y - goal.y).abs());
        dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy)
    };
    let mut cost = vec![f64::INFINITY; nx * ny];
    let mut parent = vec![usize::MAX; nx * ny];
    let mut closed = vec![false; nx * ny];
    let mut open = BinaryHeap::new();
    cost[s] = 0.0;
    open.push(Node {
        f: h(s),
        g: 0.0,
        idx: s,
    });
    let mut expanded = 0usize;
    let res = config.resolution;
    let mut found = false;
    while let Some(Node { g: gi, idx, .. }) = open.pop() {
        if closed[idx] {
            continue;
        }
        closed[idx] = true;
        if idx == g {
            found = true;
            break;
        }
        expanded += 1;
        if expanded >= config.max_expansions {
            return Err(NavError::SearchLimit(expanded));
        }
        for (dx, dy, len) in MOVES {
            let Some(j) = neighbour(grid, idx, dx, dy) else {
                continue;
            };
            let gj = gi + len * res;
            if gj < cost[j] {
                cost[j] = gj;
                parent[j] = idx;
                open.push(Node {
                    f: gj + h(j),
                    g: gj,
                    idx: j,
                });
            }
        }
    }
    if !found {
        return Err(NavError::Unreachable {
            x: goal.x,
            y: goal.y,
            expanded,
        });
    }
    let mut cells = vec![g];
    while let Some(&last) = cells.last() {
        if last == s {
            break;
        }
        cells.push(parent[last]);
    }
    cells.reverse();
    Ok(cells)
}

/// Line-of-sight shortcutting: from each kept point jump to the farthest point still visible.
pub fn shortcut(config: &NavConfig, obstacles: &Obstacles, path: &[Vec2]) -> Vec<Vec2> {
    if path.len() <= 2 {
        return path.to_vec();
    }
    let mut out = vec![path[0]];
    let mut i = 0;
    while i < path.len() - 1 {
        let mut j = path.len() - 1;
        while j > i + 1 && !obstacles.segment_clear(config, path[i], path[j]) {
            j -= 1;
        }
        out.push(path[j]);
        i = j;
    }
    out
}
