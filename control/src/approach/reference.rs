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

/// When a path's waypoints are a team plan's timed trajectory: when each is to be reached, and
/// where on that time axis the robot is now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanTiming<'a> {
    /// Per waypoint of the path (`ApproachPath::waypoints`), s on the plan's time axis,
    /// non-decreasing.
    pub times: &'a [f64],
    /// The robot's plan clock now, s on the same axis.
    pub clock: f64,
}

impl PlanTiming<'_> {
    /// Whether it fits `path` and every number is finite and in order.
    fn fits(&self, path: &ApproachPath<'_>) -> bool {
        self.times.len() == path.waypoints.len()
            && self.clock.is_finite()
            && self.times.iter().all(|t| t.is_finite())
            && self.times.windows(2).all(|w| w[0] <= w[1])
    }

    /// The arc length along the waypoints (from the first) at which the plan has the robot at
    /// plan time `t`, or `None` once the plan's last waypoint is due.
    fn arc_at(&self, path: &ApproachPath<'_>, t: f64) -> Option<f64> {
        let last = *self.times.last()?;
        if t >= last {
            return None;
        }
        let w = path.waypoints;
        let mut acc = 0.0;
        for i in 1..w.len() {
            let len = (w[i] - w[i - 1]).norm();
            let (ta, tb) = (self.times[i - 1], self.times[i]);
            if t < tb {
                let u = if tb > ta {
                    ((t - ta) / (tb - ta)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                return Some(acc + len * u);
            }
            acc += len;
        }
        Some(acc)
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
        None,
        from,
        speed,
        arrival_gain,
        0.0,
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
///
/// With `timing` (a team plan's timed trajectory), step k's point is where the plan has the
/// robot at `clock + k·dt` — the plan's speeds and waits, which keep it clear of its teammates
/// in time as well as in space — and only after the plan's last waypoint is due does the
/// reference close on the goal as above.
///
/// Closing on the goal, the reference never moves slower than `arrival_speed` (m/s) until it is
/// there: it arrives in finite time, at the speed the cautious approach goes on with, rather than
/// creeping up on the stand-off for ever (the robot then switches to the cautious approach
/// centimetres short of the stand-off, and creeps them at the cautious approach's speed).
#[allow(clippy::too_many_arguments)]
pub fn reference_with_arcs(
    path: &ApproachPath<'_>,
    timing: Option<PlanTiming<'_>>,
    from: Vec2,
    speed: f64,
    arrival_gain: f64,
    arrival_speed: f64,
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
        && arrival_speed.is_finite()
        && arrival_speed >= 0.0
        && corner_speed.is_finite()
        && corner_speed >= 0.0
        && dt.is_finite()
        && dt > 0.0)
    {
        return Err(ApproachError::NonFiniteInput(
            "reference speed, arrival gain or step",
        ));
    }
    if timing.is_some_and(|tm| !tm.fits(path)) {
        return Err(ApproachError::NonFiniteInput("plan timing"));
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
    let closing = |remaining: f64| (remaining * shrink).max(arrival_speed * dt).min(remaining);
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
        match timing.and_then(|tm| tm.arc_at(path, tm.clock + t)) {
            // The plan's point, never behind the previous step's (the robot ahead of its
            // plan clock is not pulled back).
            Some(planned) => s = s.max(planned),
            // The plan's last waypoint is due: close on the goal from there.
            None if timing.is_some() => {
                s = s.max(fixed);
                s += (speed * dt).min(closing((fixed + last - s).max(0.0)));
            }
            None => s += (speed * dt).min(closing(remaining)).min(corner_step),
        }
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

    /// The reference of a timed plan, step by step, with its arcs.
    fn timed(
        path: &ApproachPath<'_>,
        times: &[f64],
        clock: f64,
        from: Vec2,
        n: usize,
    ) -> Vec<(Vec2, f64)> {
        let mut out = vec![Pose2::identity(); n];
        let mut arcs = vec![0.0; n];
        let timing = PlanTiming { times, clock };
        reference_with_arcs(
            path,
            Some(timing),
            from,
            0.25,
            4.0,
            0.015,
            0.05,
            0.1,
            &mut out,
            |k, s| arcs[k] = s,
        )
        .unwrap();
        out.iter().map(Pose2::position).zip(arcs).collect()
    }

    #[test]
    fn a_timed_plan_is_tracked_in_time_with_its_waits() {
        // (0,0) at 0 s, (0.2,0) at 2 s (0.1 m/s), waits there until 3 s, then (0.2,0.1) at 4 s.
        let wps = [
            Vec2::new(0.0, 0.0),
            Vec2::new(0.2, 0.0),
            Vec2::new(0.2, 0.0),
            Vec2::new(0.2, 0.1),
        ];
        let times = [0.0, 2.0, 3.0, 4.0];
        let path = ApproachPath {
            waypoints: &wps,
            goal: Pose2::new(0.2, 0.15, 0.0),
            goal_velocity: Vec2::zeros(),
            goal_omega: 0.0,
        };
        let r = timed(&path, &times, 1.0, Vec2::new(0.1, 0.0), 40);
        // Step k is where the plan has the robot at 1 + 0.1 k s, not 2.5 cm further per step.
        for (k, (p, s)) in r.iter().enumerate() {
            let t = 1.0 + 0.1 * (k + 1) as f64;
            let (want, _) = crate::robot::assignment::sample_trajectory(&wps, &times, t);
            if t < 4.0 - 1e-9 {
                assert!(
                    (p - want).norm() < 1e-9,
                    "step {k} at {t} s: {p:?} vs {want:?}"
                );
                let arc = if t <= 3.0 { want.x } else { 0.2 + want.y };
                assert!((s - arc).abs() < 1e-9, "arc of step {k}");
            }
        }
        // After the plan's end the reference closes on the goal from the last waypoint, no
        // slower than the arrival speed, and gets there.
        let after: Vec<f64> = r[30..].iter().map(|(p, _)| p.y).collect();
        assert!(after.windows(2).all(|w| w[1] >= w[0] - 1e-12));
        assert!((r.last().unwrap().0 - Vec2::new(0.2, 0.15)).norm() < 1e-9);
    }

    #[test]
    fn a_robot_ahead_of_its_plan_is_not_pulled_back_step_to_step() {
        let wps = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0)];
        let path = ApproachPath {
            waypoints: &wps,
            goal: Pose2::new(1.0, 0.0, 0.0),
            goal_velocity: Vec2::zeros(),
            goal_omega: 0.0,
        };
        let r = timed(&path, &[0.0, 10.0], 2.0, Vec2::new(0.5, 0.0), 15);
        assert!(r.windows(2).all(|w| w[1].1 >= w[0].1));
    }

    #[test]
    fn the_arrival_ends_at_the_goal_no_slower_than_the_arrival_speed() {
        let path = ApproachPath {
            waypoints: &[Vec2::new(0.0, 0.0)],
            goal: Pose2::new(0.05, 0.0, 0.0),
            goal_velocity: Vec2::zeros(),
            goal_omega: 0.0,
        };
        let mut out = [Pose2::identity(); 30];
        reference_with_arcs(
            &path,
            None,
            Vec2::zeros(),
            0.25,
            4.0,
            0.015,
            0.05,
            0.1,
            &mut out,
            |_, _| {},
        )
        .unwrap();
        let xs: Vec<f64> = std::iter::once(0.0)
            .chain(out.iter().map(|p| p.x))
            .collect();
        for w in xs.windows(2) {
            let step = w[1] - w[0];
            assert!(
                step >= 0.0015 - 1e-12 || (w[1] - 0.05).abs() < 1e-12,
                "{step}"
            );
        }
        assert!((xs[xs.len() - 1] - 0.05).abs() < 1e-12, "arrived: {xs:?}");
        // Purely proportional (0), it never gets there.
        reference_with_arcs(
            &path,
            None,
            Vec2::zeros(),
            0.25,
            4.0,
            0.0,
            0.05,
            0.1,
            &mut out,
            |_, _| {},
        )
        .unwrap();
        assert!(out[29].x < 0.05);
    }

    #[test]
    fn refuses_timing_that_does_not_fit_the_path() {
        let wps = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0)];
        let path = ApproachPath {
            waypoints: &wps,
            goal: Pose2::identity(),
            goal_velocity: Vec2::zeros(),
            goal_omega: 0.0,
        };
        let mut out = [Pose2::identity(); 2];
        for (times, clock) in [
            (&[0.0][..], 0.0),
            (&[1.0, 0.0][..], 0.0),
            (&[0.0, 1.0][..], f64::NAN),
            (&[0.0, f64::NAN][..], 0.0),
        ] {
            let timing = Some(PlanTiming { times, clock });
            assert!(
                reference_with_arcs(
                    &path,
                    timing,
                    Vec2::zeros(),
                    0.2,
                    4.0,
                    0.0,
                    0.05,
                    0.1,
                    &mut out,
                    |_, _| {}
                )
                .is_err(),
                "{times:?} at {clock}"
            );
        }
    }
}
