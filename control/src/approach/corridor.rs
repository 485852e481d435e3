//! The approach MPC's safety constraints: per horizon step, a box in the contact frame (x along
//! the contact normal, towards the object) that holds the robot's position
//!
//! * in the corridor the planner checked: the bounding box of the stretch of the remaining path
//!   between the robot's closest point and a little beyond that step's reference point, grown by
//!   `half_width`, and never excluding where the robot can brake to from where it is (so a robot
//!   a little off its path can start: the box does not push it out of where it is);
//! * behind the stand-off: never closer to the line of the contact edge than the pre-contact
//!   pose (where the object carries it by that step) — or than where the robot is now plus its
//!   braking distance, when it is already closer. For a convex object the whole object lies
//!   beyond that line, so the robot cannot touch it however it curves towards its goal (on a long
//!   bar, the curved path from the last waypoint had reached the bar's end and turned it);
//! * clear of teammates standing still, within the corridor's slack: where a step's box comes
//!   within a teammate's keep-out distance, one of its sides is moved to a line that keeps the
//!   whole box that far from the teammate along one axis (then it is that far in the plane too)
//!   — the side that keeps the most of the box among those whose line leaves the stretch of path
//!   itself, where the robot can brake to and the goal inside. Only the slack round the path is
//!   trimmed, never the path: the planner checked the path against the teammates, and a box that
//!   excluded it would send the robot off the plan the others count on. Where no side will do
//!   (the path, the robot or its goal within the keep-out along both axes), the box is left as
//!   it is and the controller's standing-teammate guard acts alone. A navigating teammate is
//!   no obstacle here: its trajectory and this robot's were planned clear of each other in time,
//!   and the MPC tracks this robot's in time;
//! * clear of the object's side walls, within the corridor's slack, the same way: an edge of the
//!   object's outline parallel to an axis of the frame (beside a concave corner or in a cavity,
//!   where the stand-off line does not hold the robot off the object) is kept
//!   `object_clearance` away, or less where the goal itself is closer to it. Measured: an
//!   approach inside u-eight's cavity swung 1.9 cm past its goal towards the cavity's wall and
//!   came 0.96 cm from it, inside a box that allowed it. Slanted edges are not trimmed by: a
//!   box round them would be far larger than the edge's reach (convex objects need none: the
//!   stand-off line holds the robot off them).
//!
//! Allocation-free; the boxes go to [`super::ApproachMpc::track_in`].

use super::{ApproachError, ApproachPath};
use geometry::Vec2;
use serde::{Deserialize, Serialize};

/// How wide the approach MPC's corridor is (`[robot.approach.corridor]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CorridorConfig {
    /// Half-width of the corridor round the planner's path, m (the planner's object and robot
    /// margins are 2 cm: within them the checked clearance holds).
    pub half_width: f64,
    /// How far beyond a step's reference point its box reaches along the path, m.
    pub lead: f64,
    /// How far past the pre-contact pose along the normal a step may be, m (well inside
    /// `modes.pre_contact_tolerance`).
    pub standoff_tolerance: f64,
    /// Least distance from the robot's centre to the object's edges that the boxes' slack keeps,
    /// m: the robot's radius and the planner's object margin. Not a field of the scenario file:
    /// a scenario sets it from `[robots] radius` and `[navigation] object_margin`; 0 (the
    /// default of a configuration built in code) trims nothing.
    #[serde(skip)]
    pub object_clearance: f64,
}

impl Default for CorridorConfig {
    fn default() -> Self {
        Self {
            half_width: 0.02,
            lead: 0.03,
            standoff_tolerance: 0.002,
            object_clearance: 0.0,
        }
    }
}

impl CorridorConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ApproachError> {
        for (name, value) in [
            ("corridor.half_width", self.half_width),
            ("corridor.lead", self.lead),
            ("corridor.standoff_tolerance", self.standoff_tolerance),
            ("corridor.object_clearance", self.object_clearance),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ApproachError::InvalidConfig {
                    name,
                    value,
                    expected: "≥ 0",
                });
            }
        }
        Ok(())
    }
}

/// A teammate the robot must keep clear of: where it stands and how close the robot's centre
/// may come to its centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// Its centre, world frame, m.
    pub position_w: Vec2,
    /// Least distance between the two centres, m.
    pub keep_out: f64,
}

impl Obstacle {
    /// None (an empty slot).
    pub const NONE: Obstacle = Obstacle {
        position_w: Vec2::new(0.0, 0.0),
        keep_out: 0.0,
    };
}

/// The robot's state as the boxes need it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// Position, world frame, m.
    pub position_w: Vec2,
    /// Velocity, world frame, m/s.
    pub velocity_w: Vec2,
    /// Arc length of the path's point closest to the robot, m.
    pub arc: f64,
}

/// Fills `lower` / `upper` (one box per step 1..=H, in the frame turned by the goal's heading,
/// which this returns) for `path`, given each step's reference arc length `arcs`, clear of the
/// standing teammates `obstacles` and of the side walls of the object's outline `outline_w`
/// (world frame, where the object is now; it moves with the goal over the horizon). `max_accel` (m/s²) gives the braking distance, `dt` the
/// step. Errors on non-finite input or mismatched lengths.
#[allow(clippy::too_many_arguments)]
pub fn corridor_boxes(
    config: &CorridorConfig,
    path: &ApproachPath<'_>,
    start: &Start,
    arcs: &[f64],
    obstacles: &[Obstacle],
    outline_w: &[Vec2],
    max_accel: f64,
    dt: f64,
    lower: &mut [Vec2],
    upper: &mut [Vec2],
) -> Result<f64, ApproachError> {
    if arcs.len() != lower.len() || arcs.len() != upper.len() {
        return Err(ApproachError::ReferenceLength {
            got: lower.len().min(upper.len()),
            expected: arcs.len(),
        });
    }
    let finite = |v: Vec2| v.iter().all(|x| x.is_finite());
    if !(path.is_finite()
        && finite(start.position_w)
        && finite(start.velocity_w)
        && start.arc.is_finite()
        && arcs.iter().all(|a| a.is_finite())
        && obstacles
            .iter()
            .all(|o| finite(o.position_w) && o.keep_out.is_finite())
        && outline_w.iter().all(|v| finite(*v))
        && max_accel.is_finite()
        && max_accel > 0.0
        && dt.is_finite()
        && dt > 0.0)
    {
        return Err(ApproachError::NonFiniteInput("corridor"));
    }
    let angle = path.goal.theta;
    let (sin, cos) = angle.sin_cos();
    let to_frame = |p: Vec2| Vec2::new(cos * p.x + sin * p.y, -sin * p.x + cos * p.y);
    let n = path.waypoints.len() + 1;
    let goal0 = path.goal.position();
    let half = config.half_width;
    let p0 = to_frame(start.position_w);
    let v0 = to_frame(start.velocity_w);
    // Where braking at ā along each axis takes the robot (one step's delay included): a box
    // never excludes it, or a robot that is where it is could not stop there.
    let reach = |v: f64| v * v / (2.0 * max_accel) + v.abs() * dt;
    let braking = reach(v0.x.max(0.0));
    let reach_lo = Vec2::new(reach(v0.x.min(0.0)), reach(v0.y.min(0.0)));
    let reach_hi = Vec2::new(reach(v0.x.max(0.0)), reach(v0.y.max(0.0)));
    for (k, &s_k) in arcs.iter().enumerate() {
        let t = dt * (k + 1) as f64;
        let goal = goal0 + path.goal_velocity * t;
        let (from, to) = (start.arc.min(s_k), s_k + config.lead);
        let mut lo = Vec2::repeat(f64::INFINITY);
        let mut hi = Vec2::repeat(f64::NEG_INFINITY);
        let mut any = false;
        let mut acc = 0.0;
        for i in 0..n.saturating_sub(1) {
            let (a, b) = (path.vertex(i, goal), path.vertex(i + 1, goal));
            let len = (b - a).norm();
            let (s0, s1) = (acc, acc + len);
            acc = s1;
            if s1 < from || s0 > to || len <= 0.0 {
                continue;
            }
            let at = |s: f64| to_frame(a + (b - a) * ((s - s0) / len).clamp(0.0, 1.0));
            for q in [at(from.max(s0)), at(to.min(s1))] {
                lo = lo.inf(&q);
                hi = hi.sup(&q);
            }
            any = true;
        }
        // Past the path's end (or a path of the goal alone): the goal.
        if from >= acc || !any {
            let q = to_frame(goal);
            lo = lo.inf(&q);
            hi = hi.sup(&q);
        }
        let (path_lo, path_hi) = (lo, hi);
        lo -= Vec2::repeat(half);
        hi += Vec2::repeat(half);
        let (brake_lo, brake_hi) = (p0 - reach_lo, p0 + reach_hi);
        lo = lo.inf(&brake_lo);
        hi = hi.sup(&brake_hi);
        let keep = [brake_lo, brake_hi, to_frame(goal), path_lo, path_hi];
        for o in obstacles {
            keep_clear(&mut lo, &mut hi, to_frame(o.position_w), o.keep_out, &keep);
        }
        if config.object_clearance > 0.0 {
            let shift = path.goal_velocity * t;
            let goal_f = to_frame(goal);
            for i in 0..outline_w.len() {
                let a = to_frame(outline_w[i] + shift);
                let b = to_frame(outline_w[(i + 1) % outline_w.len()] + shift);
                let Some((wall_lo, wall_hi)) = axis_parallel_edge(a, b) else {
                    continue;
                };
                // As a teammate's: no farther than the goal itself is, less a little.
                let gap = distance_to_segment(goal_f, a, b) - GOAL_SLACK;
                let keep_out = config.object_clearance.min(gap);
                keep_clear_of_box(&mut lo, &mut hi, wall_lo, wall_hi, keep_out, &keep);
            }
        }
        let cap = (to_frame(goal).x + config.standoff_tolerance).max(p0.x + braking);
        hi.x = hi.x.min(cap);
        // A box the cap empties (the path runs beyond the stand-off line) is left empty: the
        // solver refuses it and the fallback follower drives.
        lower[k] = lo;
        upper[k] = hi;
    }
    Ok(angle)
}

/// How much closer than the goal's own gap to an object edge the boxes' slack may come to it, m
/// (tracking noise and the last millimetres of convergence, as the teammate guard's).
const GOAL_SLACK: f64 = 0.005;

/// The edge `a`–`b` as a box (its bounding box), when it runs along an axis of the frame (within
/// about a tenth of a degree); `None` for a slanted or degenerate edge.
fn axis_parallel_edge(a: Vec2, b: Vec2) -> Option<(Vec2, Vec2)> {
    let d = b - a;
    let len = d.norm();
    if len <= 1e-9 || d.x.abs().min(d.y.abs()) > 2e-3 * len {
        return None;
    }
    Some((a.inf(&b), a.sup(&b)))
}

/// The distance from `p` to the segment `a`–`b`.
fn distance_to_segment(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let d = b - a;
    let t = ((p - a).dot(&d) / d.norm_squared().max(1e-18)).clamp(0.0, 1.0);
    (a + d * t - p).norm()
}

/// Moves one side of the box `[lo, hi]` so that every point of it is at least `keep_out` from
/// `q` along one axis, if it comes closer: of the four sides, the one that keeps the most area
/// among those whose line leaves every point of `keep` inside. Otherwise the box is unchanged.
fn keep_clear(lo: &mut Vec2, hi: &mut Vec2, q: Vec2, keep_out: f64, keep: &[Vec2]) {
    keep_clear_of_box(lo, hi, q, q, keep_out, keep);
}

/// As [`keep_clear`], for the box `[q_lo, q_hi]` (a point, or an edge parallel to an axis).
fn keep_clear_of_box(
    lo: &mut Vec2,
    hi: &mut Vec2,
    q_lo: Vec2,
    q_hi: Vec2,
    keep_out: f64,
    keep: &[Vec2],
) {
    // The distance between the two boxes (0 when they overlap).
    let gap = Vec2::new(
        (lo.x - q_hi.x).max(q_lo.x - hi.x).max(0.0),
        (lo.y - q_hi.y).max(q_lo.y - hi.y).max(0.0),
    )
    .norm();
    if keep_out <= 0.0 || gap >= keep_out {
        return;
    }
    let (keep_lo, keep_hi) = keep.iter().fold(
        (Vec2::repeat(f64::INFINITY), Vec2::repeat(f64::NEG_INFINITY)),
        |(a, b), p| (a.inf(p), b.sup(p)),
    );
    let area = |l: Vec2, h: Vec2| (h.x - l.x).max(0.0) * (h.y - l.y).max(0.0);
    let mut best: Option<(f64, Vec2, Vec2)> = None;
    for axis in 0..2 {
        // The box below the obstacle along this axis, then above it.
        let below = q_lo[axis] - keep_out;
        if keep_hi[axis] <= below {
            let mut h = *hi;
            h[axis] = h[axis].min(below);
            let a = area(*lo, h);
            if best.is_none_or(|(b, _, _)| a > b) {
                best = Some((a, *lo, h));
            }
        }
        let above = q_hi[axis] + keep_out;
        if keep_lo[axis] >= above {
            let mut l = *lo;
            l[axis] = l[axis].max(above);
            let a = area(l, *hi);
            if best.is_none_or(|(b, _, _)| a > b) {
                best = Some((a, l, *hi));
            }
        }
    }
    if let Some((_, l, h)) = best {
        (*lo, *hi) = (l, h);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::Pose2;

    /// The boxes `corridor_boxes` gives with `config`, the teammates `obstacles` and the object's
    /// `outline` (brake 0.5 m/s², step 0.1 s): the frame angle, the lower and upper corners.
    fn boxes_with(
        config: &CorridorConfig,
        path: &ApproachPath<'_>,
        start: Start,
        arcs: &[f64],
        obstacles: &[Obstacle],
        outline: &[Vec2],
    ) -> (f64, Vec<Vec2>, Vec<Vec2>) {
        let mut lo = vec![Vec2::zeros(); arcs.len()];
        let mut hi = vec![Vec2::zeros(); arcs.len()];
        let a = corridor_boxes(
            config, path, &start, arcs, obstacles, outline, 0.5, 0.1, &mut lo, &mut hi,
        )
        .unwrap();
        (a, lo, hi)
    }

    fn boxes(path: &ApproachPath<'_>, start: Start, arcs: &[f64]) -> (f64, Vec<Vec2>, Vec<Vec2>) {
        boxes_with(&CorridorConfig::default(), path, start, arcs, &[], &[])
    }

    /// The path from the waypoints `wps` to a goal at (1, 0) facing +x (the object beyond
    /// x = 1).
    fn to_goal_on_x(wps: &[Vec2]) -> ApproachPath<'_> {
        ApproachPath {
            waypoints: wps,
            goal: Pose2::new(1.0, 0.0, 0.0),
            goal_velocity: Vec2::zeros(),
            goal_omega: 0.0,
        }
    }

    /// A start on the x-axis at `x` (its arc too), moving along it at `speed`.
    fn start_on_x(x: f64, speed: f64) -> Start {
        Start {
            position_w: Vec2::new(x, 0.0),
            velocity_w: Vec2::new(speed, 0.0),
            arc: x,
        }
    }

    #[test]
    fn straight_final_leg_gives_a_lateral_band_capped_at_the_standoff() {
        // Goal at (1, 0) facing +x (the object beyond x = 1); the path comes along the x-axis.
        let wps = [Vec2::new(0.0, 0.0)];
        let path = to_goal_on_x(&wps);
        let start = start_on_x(0.5, 0.1);
        let (angle, lo, hi) = boxes(&path, start, &[0.52, 0.9, 1.0]);
        assert_eq!(angle, 0.0);
        for k in 0..3 {
            assert!((lo[k].y + 0.02).abs() < 1e-12 && (hi[k].y - 0.02).abs() < 1e-12);
            assert!((lo[k].x - 0.48).abs() < 1e-12, "{:?}", lo[k]);
            assert!(hi[k].x <= 1.002 + 1e-12);
        }
        assert!((hi[0].x - 0.57).abs() < 1e-12);
        assert!((hi[2].x - 1.002).abs() < 1e-12);
    }

    #[test]
    fn the_frame_turns_with_the_contact_heading() {
        // Goal facing +y at (0, 1), path along the y-axis: in the frame, x is world y.
        let wps = [Vec2::new(0.0, 0.0)];
        let path = ApproachPath {
            waypoints: &wps,
            goal: Pose2::new(0.0, 1.0, std::f64::consts::FRAC_PI_2),
            goal_velocity: Vec2::zeros(),
            goal_omega: 0.0,
        };
        let start = Start {
            position_w: Vec2::new(0.03, 0.2),
            velocity_w: Vec2::zeros(),
            arc: 0.2,
        };
        let (_, lo, hi) = boxes(&path, start, &[1.0]);
        // Lateral (frame y = −world x): the robot is 3 cm off, beyond the 2 cm band on its side,
        // which reaches out to it.
        assert!((lo[0].y + 0.03).abs() < 1e-9 && (hi[0].y - 0.02).abs() < 1e-9);
        assert!((hi[0].x - 1.002).abs() < 1e-9);
        assert!((lo[0].x - 0.18).abs() < 1e-9);
    }

    #[test]
    fn a_robot_past_the_line_may_brake_but_not_go_further() {
        let wps: [Vec2; 0] = [];
        let path = to_goal_on_x(&wps);
        let start = Start {
            position_w: Vec2::new(1.01, 0.0),
            velocity_w: Vec2::new(0.1, 0.0),
            arc: 0.0,
        };
        let (_, _, hi) = boxes(&path, start, &[0.0]);
        // 1.01 + 0.1²/(2·0.5) + 0.1·0.1 = 1.03
        assert!((hi[0].x - 1.03).abs() < 1e-12);
    }

    fn boxes_around(
        path: &ApproachPath<'_>,
        start: Start,
        arcs: &[f64],
        obstacles: &[Obstacle],
    ) -> (Vec<Vec2>, Vec<Vec2>) {
        let (_, lo, hi) = boxes_with(
            &CorridorConfig::default(),
            path,
            start,
            arcs,
            obstacles,
            &[],
        );
        (lo, hi)
    }

    /// The distance from `q` to the nearest point of the box.
    fn gap(lo: Vec2, hi: Vec2, q: Vec2) -> f64 {
        (Vec2::new(q.x.clamp(lo.x, hi.x), q.y.clamp(lo.y, hi.y)) - q).norm()
    }

    #[test]
    fn a_standing_teammate_beside_the_corridor_is_kept_clear_of() {
        // The path runs along the x-axis to a goal at (1, 0); a teammate stands at (0.7, 0.3),
        // keep-out 0.29 m: the corridor's 2 cm band comes within 0.28 m of it.
        let wps = [Vec2::new(0.0, 0.0)];
        let path = to_goal_on_x(&wps);
        let start = start_on_x(0.5, 0.1);
        let arcs = [0.55, 0.7, 0.85, 1.0];
        let q = Vec2::new(0.7, 0.3);
        let mate = Obstacle {
            position_w: q,
            keep_out: 0.29,
        };
        let (lo0, hi0) = boxes_around(&path, start, &arcs, &[]);
        let (lo, hi) = boxes_around(&path, start, &arcs, &[mate]);
        for k in 0..arcs.len() {
            assert!(
                gap(lo[k], hi[k], q) >= 0.29 - 1e-12,
                "step {k}: {:?} {:?}",
                lo[k],
                hi[k]
            );
            // The cut is the lateral side towards the teammate (it keeps the most of the box),
            // and nothing else changed.
            assert_eq!(lo[k], lo0[k]);
            assert_eq!(hi[k].x, hi0[k].x);
            assert!(hi[k].y == hi0[k].y || (hi[k].y - (0.3 - 0.29)).abs() < 1e-12);
        }
        // Without the teammate the band comes within its keep-out: the test means something.
        assert!((0..arcs.len()).any(|k| gap(lo0[k], hi0[k], q) < 0.29));
    }

    #[test]
    fn a_teammate_the_goal_or_the_brake_lies_diagonally_close_to_leaves_the_box_as_it_is() {
        // The teammate stands diagonally 0.2 m from the goal in both axes (0.28 m away, its
        // keep-out 0.25 m): no axis line keeps it away from the goal, so no side moves (the
        // controller's guard acts alone).
        let wps = [Vec2::new(0.0, 0.0)];
        let path = to_goal_on_x(&wps);
        let start = start_on_x(0.9, 0.0);
        let mate = Obstacle {
            position_w: Vec2::new(1.2, 0.2),
            keep_out: 0.25,
        };
        let arcs = [0.95, 1.0];
        assert_eq!(
            boxes_around(&path, start, &arcs, &[mate]),
            boxes_around(&path, start, &arcs, &[])
        );
    }

    /// The boxes for a path along the x-axis to a goal at (1, 0) facing +x, with the object's
    /// outline `outline` and `object_clearance` `clearance`.
    fn boxes_beside(outline: &[Vec2], clearance: f64) -> (Vec<Vec2>, Vec<Vec2>) {
        let wps = [Vec2::new(0.0, 0.0)];
        let config = CorridorConfig {
            object_clearance: clearance,
            ..CorridorConfig::default()
        };
        let arcs = [0.55, 0.7, 0.85, 1.0];
        let (_, lo, hi) = boxes_with(
            &config,
            &to_goal_on_x(&wps),
            start_on_x(0.5, 0.1),
            &arcs,
            &[],
            outline,
        );
        (lo, hi)
    }

    /// Distance between the box `[lo, hi]` and the segment from `a` to `b` (sampled finely).
    fn gap_to_segment(lo: Vec2, hi: Vec2, a: Vec2, b: Vec2) -> f64 {
        (0..=1000)
            .map(|i| gap(lo, hi, a + (b - a) * (i as f64 / 1000.0)))
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn a_side_wall_beside_the_corridor_is_kept_clear_of_as_far_as_the_goal_allows() {
        // A cavity's wall 0.2 m beside the approach (y = 0.2, x from 0.6 to 1.2), the goal 0.2 m
        // from it: the slack on that side is trimmed to 0.19 m from the wall, the asked clearance.
        let wall = [Vec2::new(1.2, 0.2), Vec2::new(0.6, 0.2)];
        let (lo0, hi0) = boxes_beside(&wall, 0.0);
        let (lo, hi) = boxes_beside(&wall, 0.19);
        for k in 0..lo.len() {
            let g = gap_to_segment(lo[k], hi[k], wall[0], wall[1]);
            assert!(g >= 0.19 - 1e-3, "step {k}: {g} m from the wall");
            assert_eq!(lo[k], lo0[k]);
            assert_eq!(hi[k].x, hi0[k].x);
            assert!(hi[k].y >= 0.0, "the path itself is never cut");
        }
        assert!((0..lo.len()).any(|k| gap_to_segment(lo0[k], hi0[k], wall[0], wall[1]) < 0.19));
        // Asked for more than the goal's own 0.2 m, the boxes keep what the goal has, less
        // 5 mm: the robot may still reach its goal.
        let (lo, hi) = boxes_beside(&wall, 0.3);
        for k in 0..lo.len() {
            let g = gap_to_segment(lo[k], hi[k], wall[0], wall[1]);
            assert!(g >= 0.195 - 1e-3 && hi[k].y >= 0.0, "step {k}: {g}");
        }
    }

    #[test]
    fn slanted_edges_and_a_clearance_of_zero_trim_nothing() {
        let slanted = [Vec2::new(1.2, 0.25), Vec2::new(0.6, 0.15)];
        let wall = [Vec2::new(1.2, 0.2), Vec2::new(0.6, 0.2)];
        let none = boxes_beside(&[], 0.19);
        assert_eq!(boxes_beside(&slanted, 0.19), none);
        assert_eq!(boxes_beside(&wall, 0.0), none);
    }

    #[test]
    fn nan_is_refused() {
        let wps = [Vec2::new(f64::NAN, 0.0)];
        let path = to_goal_on_x(&wps);
        let start = Start {
            position_w: Vec2::zeros(),
            velocity_w: Vec2::zeros(),
            arc: 0.0,
        };
        let mut lo = [Vec2::zeros(); 1];
        let mut hi = [Vec2::zeros(); 1];
        let r = corridor_boxes(
            &CorridorConfig::default(),
            &path,
            &start,
            &[0.0],
            &[],
            &[],
            0.5,
            0.1,
            &mut lo,
            &mut hi,
        );
        assert!(matches!(r, Err(ApproachError::NonFiniteInput(_))));
    }
}
