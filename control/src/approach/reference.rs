//! Reference poses for the approach MPC's horizon: a path sampled at the MPC's step at a set
//! speed, from the point of the path closest to the robot.

use super::ApproachError;
use geometry::{Pose2, Vec2, wrap_angle};

/// What the robot still has to drive: the remaining waypoints (world frame) and, at their end,
/// the pre-contact pose, which moves with the object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApproachPath<'a> {
    /// Waypoints still ahead, in order; the first may be the start of the segment the robot is
    /// on, so that the reference begins on that segment.
    pub waypoints: &'a [Vec2],
    /// The pre-contact pose now.
    pub goal: Pose2,
    /// Velocity of the pre-contact point (the object's velocity at that point), m/s.
    pub goal_velocity: Vec2,
    /// Angular velocity of the goal heading (the object's), rad/s.
    pub goal_omega: f64,
}

impl ApproachPath<'_> {
    /// Vertex `i` of the path whose last vertex is `goal` (the pre-contact point at some step).
    pub(crate) fn vertex(&self, i: usize, goal: Vec2) -> Vec2 {
        self.waypoints.get(i).copied().unwrap_or(goal)
    }

    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        self.goal.is_finite()
            && self.goal_velocity.iter().all(|v| v.is_finite())
            && self.goal_omega.is_finite()
            && self
                .waypoints
                .iter()
                .all(|w| w.iter().all(|v| v.is_finite()))
    }
}

/// Fills `out` (one pose per horizon step 1..=H) along `path`: starting at the point of the path
/// closest to `from`, advancing per step by `speed·dt` — or, near the goal, by what a
/// proportional approach at `arrival_gain` (1/s) covers (the remaining distance shrinks by
/// `e^(−arrival_gain·dt)` per step), so the robot arrives slowly, as the fallback law's final leg
/// does, instead of braking hard at its acceleration limit just before the object. Towards each
/// waypoint it slows the same way but passes it at `corner_speed`. The goal at
/// step k is where the object will have carried it by then (`goal + goal_velocity·t_k`); the
/// heading of every reference pose is the goal's heading at that step, so the robot turns towards
/// its contact heading all along, as the fallback law does. Allocation-free.
pub fn reference_along_path(
    path: &ApproachPath<'_>,
    from: Vec2,
    speed: f64,
    arrival_gain: f64,
    corner_speed: f64,
    dt: f64,
    out: &mut [Pose2],
) -> Result<(), ApproachError> {
    reference_with_arcs(
        path,
        from,
        speed,
        arrival_gain,
        corner_speed,
        dt,
        out,
        |_, _| {},
    )
    .map(|_| ())
}

/// As [`reference_along_path`], also handing `arc(k, s_k)` the arc length along the path of
/// step k's reference point; returns the arc length of the point of the path closest to `from`
/// (the approach task boxes each step's position around these, [`super::corridor`]).
#[allow(clippy::too_many_arguments)]
pub fn reference_with_arcs(
    path: &ApproachPath<'_>,
    from: Vec2,
    speed: f64,
    arrival_gain: f64,
    corner_speed: f64,
    dt: f64,
    out: &mut [Pose2],
    mut arc: impl FnMut(usize, f64),
) -> Result<f64, ApproachError> {
    if !(path.is_finite() && from.iter().all(|v| v.is_finite())) {
        return Err(ApproachError::NonFiniteInput("approach path"));
    }
    if !(speed.is_finite()
        && speed >= 0.0
        && arrival_gain.is_finite()
        && arrival_gain > 0.0
        && corner_speed.is_finite()
        && corner_speed >= 0.0
        && dt.is_finite()
        && dt > 0.0)
    {
        return Err(ApproachError::NonFiniteInput(
            "reference speed, arrival gain or step",
        ));
    }
    let n = path.waypoints.len() + 1;
    let goal0 = path.goal.position();
    // Arc length of the closest point, measured on the path as it is now.
    let mut best = (f64::INFINITY, 0.0);
    let mut s_acc = 0.0;
    for i in 0..n.saturating_sub(1) {
        let (a, b) = (path.vertex(i, goal0), path.vertex(i + 1, goal0));
        let closest = geometry::polygon::closest_point_on_segment(from, a, b);
        let d = (closest - from).norm();
        if d < best.0 {
            best = (d, s_acc + (closest - a).norm());
        }
        s_acc += (b - a).norm();
    }
    // Length of the fixed part (all segments but the last, which ends at the moving goal).
    let fixed: f64 = (0..n.saturating_sub(2))
        .map(|i| (path.vertex(i + 1, goal0) - path.vertex(i, goal0)).norm())
        .sum();
    let shrink = 1.0 - (-arrival_gain * dt).exp();
    let mut s = best.1;
    for (k, o) in out.iter_mut().enumerate() {
        let t = dt * (k + 1) as f64;
        let goal = goal0 + path.goal_velocity * t;
        let last = if n >= 2 {
            (goal - path.vertex(n - 2, goal)).norm()
        } else {
            0.0
        };
        let remaining = (fixed + last - s).max(0.0);
        // The next corner ahead (a waypoint, not the goal): the reference slows towards it as
        // towards the goal, but passes it at `corner_speed` — as the fallback law turns corners —
        // so the robot does not cut it (the planner checked the corridor along the segments).
        let mut corner_step = f64::INFINITY;
        let mut acc = 0.0;
        for i in 1..n.saturating_sub(1) {
            acc += (path.vertex(i, goal0) - path.vertex(i - 1, goal0)).norm();
            if acc > s {
                corner_step = (acc - s) * shrink + corner_speed * dt;
                break;
            }
        }
        s += (speed * dt).min(remaining * shrink).min(corner_step);
        arc(k, s);
        let mut p = goal;
        let mut acc = 0.0;
        for i in 0..n - 1 {
            let (a, b) = (path.vertex(i, goal), path.vertex(i + 1, goal));
            let len = (b - a).norm();
            if s <= acc + len && len > 0.0 {
                p = a + (b - a) * ((s - acc) / len);
                break;
            }
            acc += len;
        }
        *o = Pose2::new(p.x, p.y, path.goal.theta + path.goal_omega * t);
    }
    Ok(best.1)
}

/// Reference poses for the horizon along a waypoint polyline: starting at the point of the
/// polyline closest to `from`, advancing `speed·dt` per step, clamped at the last waypoint.
/// Orientation is interpolated linearly (short way) along each segment.
pub fn reference_along_waypoints(
    waypoints: &[Pose2],
    from: &Pose2,
    speed: f64,
    dt: f64,
    out: &mut [Pose2],
) -> Result<(), ApproachError> {
    if waypoints.is_empty() {
        return Err(ApproachError::NoWaypoints);
    }
    // Arc length of each vertex; closest point's arc length.
    let mut best = (f64::INFINITY, 0.0);
    let mut s_acc = 0.0;
    for w in waypoints.windows(2) {
        let (a, bp) = (w[0].position(), w[1].position());
        let len = (bp - a).norm();
        let t = if len > 0.0 {
            ((from.position() - a).dot(&(bp - a)) / (len * len)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = (a + (bp - a) * t - from.position()).norm();
        if d < best.0 {
            best = (d, s_acc + t * len);
        }
        s_acc += len;
    }
    if waypoints.len() == 1 {
        best.1 = 0.0;
    }
    let total = s_acc;
    for (k, o) in out.iter_mut().enumerate() {
        let s = (best.1 + speed * dt * (k + 1) as f64).min(total);
        *o = pose_at(waypoints, s);
    }
    Ok(())
}

fn pose_at(waypoints: &[Pose2], s: f64) -> Pose2 {
    let mut acc = 0.0;
    for w in waypoints.windows(2) {
        let len = (w[1].position() - w[0].position()).norm();
        if s <= acc + len && len > 0.0 {
            let t = (s - acc) / len;
            let p = w[0].position() + (w[1].position() - w[0].position()) * t;
            return Pose2::new(
                p.x,
                p.y,
                w[0].theta + t * wrap_angle(w[1].theta - w[0].theta),
            );
        }
        acc += len;
    }
    // Past the end (or a single waypoint).
    *waypoints.last().unwrap_or(&Pose2::identity())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_at_the_set_speed_and_stops_at_the_goal() {
        let wps = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0)];
        let path = ApproachPath {
            waypoints: &wps,
            goal: Pose2::new(1.0, 0.5, 0.3),
            goal_velocity: Vec2::zeros(),
            goal_omega: 0.0,
        };
        let mut out = [Pose2::identity(); 20];
        reference_along_path(&path, Vec2::new(0.2, 0.05), 0.1, 2.0, 0.05, 0.1, &mut out).unwrap();
        // Closest point (0.2, 0); 1 cm per step along +x.
        assert!((out[0].position() - Vec2::new(0.21, 0.0)).norm() < 1e-12);
        assert!((out[9].position() - Vec2::new(0.3, 0.0)).norm() < 1e-12);
        assert!(out.iter().all(|p| p.theta == 0.3));
        let mut far = [Pose2::identity(); 3];
        reference_along_path(&path, Vec2::new(0.9, 0.0), 10.0, 1e6, 0.05, 0.1, &mut far).unwrap();
        assert!((far[2].position() - Vec2::new(1.0, 0.5)).norm() < 1e-12);
    }

    #[test]
    fn near_the_goal_the_reference_slows_down_proportionally() {
        let wps = [Vec2::new(0.0, 0.0)];
        let path = ApproachPath {
            waypoints: &wps,
            goal: Pose2::new(0.1, 0.0, 0.0),
            goal_velocity: Vec2::zeros(),
            goal_omega: 0.0,
        };
        let mut out = [Pose2::identity(); 10];
        reference_along_path(&path, Vec2::zeros(), 0.2, 2.0, 0.05, 0.1, &mut out).unwrap();
        // 10 cm to go: 2 cm per step is faster than the 10 cm · (1 − e^−0.2) ≈ 1.8 cm of the
        // proportional approach, which then takes over: the remaining distance shrinks by
        // e^−0.2 per step.
        let mut remaining = 0.1;
        for o in &out {
            remaining *= (-0.2f64).exp();
            assert!((0.1 - o.x - remaining).abs() < 1e-12, "{o:?}");
        }
    }

    #[test]
    fn the_reference_passes_corners_at_the_corner_speed() {
        let wps = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0)];
        let path = ApproachPath {
            waypoints: &wps,
            goal: Pose2::new(1.0, 1.0, 0.0),
            goal_velocity: Vec2::zeros(),
            goal_omega: 0.0,
        };
        let mut out = [Pose2::identity(); 40];
        reference_along_path(&path, Vec2::new(0.95, 0.0), 0.2, 2.0, 0.05, 0.1, &mut out).unwrap();
        let steps: Vec<f64> = std::iter::once(Vec2::new(0.95, 0.0))
            .chain(out.iter().map(Pose2::position))
            .collect::<Vec<_>>()
            .windows(2)
            .map(|w| (w[1] - w[0]).norm())
            .collect();
        // Slower than 2 cm per step towards the corner, never below 5 mm per step before it.
        assert!(steps[0] < 0.02 && steps[0] > 0.005);
        let at_corner = out.iter().position(|p| p.y > 0.0).unwrap();
        assert!(steps[..at_corner].iter().all(|d| *d >= 0.005 - 1e-12));
        // Past the corner it speeds up again.
        assert!(steps[at_corner + 3] > steps[at_corner]);
    }

    #[test]
    fn the_goal_moves_with_the_object() {
        let path = ApproachPath {
            waypoints: &[],
            goal: Pose2::new(1.0, 0.0, 0.0),
            goal_velocity: Vec2::new(0.0, 0.02),
            goal_omega: 0.1,
        };
        let mut out = [Pose2::identity(); 5];
        reference_along_path(&path, Vec2::new(1.0, 0.0), 0.2, 2.0, 0.05, 0.1, &mut out).unwrap();
        let t = 0.5;
        assert!((out[4].position() - Vec2::new(1.0, 0.02 * t)).norm() < 1e-12);
        assert!((out[4].theta - 0.1 * t).abs() < 1e-12);
    }

    #[test]
    fn refuses_non_finite_paths() {
        let wps = [Vec2::new(f64::NAN, 0.0)];
        let path = ApproachPath {
            waypoints: &wps,
            goal: Pose2::identity(),
            goal_velocity: Vec2::zeros(),
            goal_omega: 0.0,
        };
        let mut out = [Pose2::identity(); 2];
        assert!(reference_along_path(&path, Vec2::zeros(), 0.1, 2.0, 0.05, 0.1, &mut out).is_err());
        let fine = ApproachPath {
            waypoints: &[],
            ..path
        };
        assert!(
            reference_along_path(&fine, Vec2::zeros(), 0.1, f64::NAN, 0.05, 0.1, &mut out).is_err()
        );
    }
}
