//! What organization hands one robot: its place in a formation and how to get there. Fixed
//! capacity and `Copy`, so handing it over in the loop allocates nothing.

use crate::allocation::MAX_ROBOTS;
pub use crate::capacity::MAX_WAYPOINTS;
use geometry::{ContactPoint, Vec2, Vec3};
use hal::Time;

/// One robot's slot in an agreed formation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Assignment {
    /// Identifies the formation (all robots of one formation share it).
    pub formation_id: u64,
    /// This robot's slot (column of the grasp map).
    pub slot: usize,
    /// Number of robots in the formation.
    pub n: usize,
    /// Grasp-map columns of all slots, object frame S.
    pub columns: [Vec3; MAX_ROBOTS],
    /// Force limits of all slots, N.
    pub f_max: [f64; MAX_ROBOTS],
    /// This robot's contact point (object frame S).
    pub target: ContactPoint,
    /// Navigation waypoints in the world frame, ending near the pre-contact pose.
    pub waypoints: [Vec2; MAX_WAYPOINTS],
    /// Number of valid waypoints.
    pub n_waypoints: usize,
    /// When the waypoints are a timed trajectory (a team plan's): when each is to be reached,
    /// s from `Schedule::start`. `None`: a path, followed as fast as the robot may.
    pub schedule: Option<Schedule>,
}

/// The times of a timed trajectory: waypoint k is to be reached at `start + times[k]`, and the
/// robot is to move straight and at constant velocity in between (the team plan's promise to
/// the other robots).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    /// The plan's time zero on the robot's clock.
    pub start: Time,
    /// Per waypoint, s from `start`, strictly increasing.
    pub times: [f64; MAX_WAYPOINTS],
}

impl Schedule {
    /// The times of the first `n` waypoints.
    pub fn times(&self, n: usize) -> &[f64] {
        &self.times[..n.min(MAX_WAYPOINTS)]
    }
}

/// The time in `[from, to]` (s) at which a timed trajectory (`points` reached at `times`) passes
/// closest to `p` (the earliest of equally close ones). Allocation-free.
pub fn closest_time(points: &[Vec2], times: &[f64], p: Vec2, from: f64, to: f64) -> f64 {
    let n = points.len().min(times.len());
    let mut best = (sample_trajectory(points, times, from).0 - p).norm();
    let mut at = from;
    for k in 1..n {
        let (ta, tb) = (times[k - 1].max(from), times[k].min(to));
        if tb <= ta {
            continue;
        }
        let a = sample_trajectory(points, times, ta).0;
        let b = sample_trajectory(points, times, tb).0;
        let ab = b - a;
        let len2 = ab.norm_squared();
        let u = if len2 > 1e-18 {
            ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = (a + ab * u - p).norm();
        if d < best - 1e-9 {
            best = d;
            at = ta + (tb - ta) * u;
        }
    }
    at
}

/// Where a timed trajectory (`points` reached at `times`, s) asks the robot to be at `t` and with
/// what velocity: before the first time at the first point, after the last at the last, standing.
/// Allocation-free (the 100 Hz loop calls it).
pub fn sample_trajectory(points: &[Vec2], times: &[f64], t: f64) -> (Vec2, Vec2) {
    let n = points.len().min(times.len());
    if n == 0 {
        return (Vec2::zeros(), Vec2::zeros());
    }
    let k = times[..n].partition_point(|ti| *ti <= t);
    if k == 0 {
        return (points[0], Vec2::zeros());
    }
    if k == n {
        return (points[n - 1], Vec2::zeros());
    }
    let (a, ta, b, tb) = (points[k - 1], times[k - 1], points[k], times[k]);
    let v = (b - a) / (tb - ta);
    (a + v * (t - ta), v)
}

impl Assignment {
    /// An assignment from slices. Errors (as text) when sizes exceed the fixed capacity or the
    /// slot is out of range.
    pub fn new(
        formation_id: u64,
        slot: usize,
        columns: &[Vec3],
        f_max: &[f64],
        target: ContactPoint,
        waypoints: &[Vec2],
    ) -> Result<Self, String> {
        let n = columns.len();
        if n == 0 || n > MAX_ROBOTS || f_max.len() != n {
            return Err(format!(
                "formation of {n} columns and {} force limits (at most {MAX_ROBOTS})",
                f_max.len()
            ));
        }
        if slot >= n {
            return Err(format!("slot {slot} outside a formation of {n}"));
        }
        // Keep the last waypoints when a path is longer than the capacity: the tail leads to
        // the pre-contact pose; the follower heads straight for the first kept one.
        let skip = waypoints.len().saturating_sub(MAX_WAYPOINTS);
        let kept = &waypoints[skip..];
        let mut a = Assignment {
            formation_id,
            slot,
            n,
            columns: [Vec3::zeros(); MAX_ROBOTS],
            f_max: [0.0; MAX_ROBOTS],
            target,
            waypoints: [Vec2::zeros(); MAX_WAYPOINTS],
            n_waypoints: kept.len(),
            schedule: None,
        };
        a.columns[..n].copy_from_slice(columns);
        a.f_max[..n].copy_from_slice(f_max);
        a.waypoints[..kept.len()].copy_from_slice(kept);
        Ok(a)
    }

    /// An assignment whose way there is a timed trajectory: `points[k]` (W) to be reached at
    /// `start + times[k]` s. Errors (as text) as [`Assignment::new`], and when the trajectory
    /// does not fit the capacity (a timed trajectory cannot be cut short) or its times are not
    /// finite and strictly increasing.
    #[allow(clippy::too_many_arguments)]
    pub fn timed(
        formation_id: u64,
        slot: usize,
        columns: &[Vec3],
        f_max: &[f64],
        target: ContactPoint,
        points: &[Vec2],
        times: &[f64],
        start: Time,
    ) -> Result<Self, String> {
        if points.is_empty() || points.len() != times.len() || points.len() > MAX_WAYPOINTS {
            return Err(format!(
                "a timed trajectory of {} points and {} times (1 to {MAX_WAYPOINTS} of each)",
                points.len(),
                times.len()
            ));
        }
        let increasing =
            times.iter().all(|t| t.is_finite()) && times.windows(2).all(|w| w[1] > w[0]);
        if !increasing {
            return Err("trajectory times must be finite and strictly increasing".into());
        }
        let mut a = Self::new(formation_id, slot, columns, f_max, target, points)?;
        let mut schedule = Schedule {
            start,
            times: [0.0; MAX_WAYPOINTS],
        };
        schedule.times[..times.len()].copy_from_slice(times);
        a.schedule = Some(schedule);
        Ok(a)
    }

    /// Grasp-map columns of the formation.
    pub fn columns(&self) -> &[Vec3] {
        &self.columns[..self.n]
    }

    /// Force limits of the formation.
    pub fn f_max(&self) -> &[f64] {
        &self.f_max[..self.n]
    }

    /// Navigation waypoints.
    pub fn waypoints(&self) -> &[Vec2] {
        &self.waypoints[..self.n_waypoints]
    }

    /// The waypoint times of a timed trajectory, s from its schedule's start.
    pub fn times(&self) -> Option<&[f64]> {
        self.schedule.as_ref().map(|s| s.times(self.n_waypoints))
    }

    /// Where the segment leading to waypoint `waypoint` starts: the waypoint before it, or the
    /// robot's own position `p` for the first (the robot joins its path where it stands).
    pub(crate) fn segment_start(&self, waypoint: usize, p: Vec2) -> Vec2 {
        if waypoint > 0 {
            self.waypoints[waypoint - 1]
        } else {
            p
        }
    }
}

/// Whether a robot pushing at `from` takes a new place `to` by sliding along its edge (no
/// release, no path): the same edge direction and within `slide_tolerance` (m) — what the lateral
/// position loop reaches. The robot's controller and its organizer judge by this one rule.
pub fn reached_by_sliding(from: &ContactPoint, to: &ContactPoint, slide_tolerance: f64) -> bool {
    (from.robot_center - to.robot_center).norm() < slide_tolerance
        && from.normal.dot(&to.normal) > 0.9999
}

#[cfg(test)]
mod tests {
    use super::*;

    fn legs() -> (Vec<Vec2>, Vec<f64>) {
        // 1 m along x in 2 s, a 1 s wait, 1 m along y in 4 s.
        let points = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
        ];
        (points, vec![0.0, 2.0, 3.0, 7.0])
    }

    #[test]
    fn samples_positions_and_velocities_by_hand() {
        let (p, t) = legs();
        let at = |s| sample_trajectory(&p, &t, s);
        assert_eq!(at(-1.0), (Vec2::new(0.0, 0.0), Vec2::zeros()));
        assert_eq!(at(1.0), (Vec2::new(0.5, 0.0), Vec2::new(0.5, 0.0)));
        assert_eq!(at(2.5), (Vec2::new(1.0, 0.0), Vec2::zeros()));
        assert_eq!(at(5.0), (Vec2::new(1.0, 0.5), Vec2::new(0.0, 0.25)));
        assert_eq!(at(9.0), (Vec2::new(1.0, 1.0), Vec2::zeros()));
        assert_eq!(sample_trajectory(&[], &[], 1.0).0, Vec2::zeros());
    }

    #[test]
    fn the_closest_time_is_searched_within_its_window_only() {
        let (p, t) = legs();
        // Beside the first leg at x = 0.25: 0.5 s; on the second leg's line at y = 0.5: 5 s.
        let near = closest_time(&p, &t, Vec2::new(0.25, -0.1), 0.0, 7.0);
        assert!((near - 0.5).abs() < 1e-9, "{near}");
        let up = closest_time(&p, &t, Vec2::new(1.1, 0.5), 0.0, 7.0);
        assert!((up - 5.0).abs() < 1e-9, "{up}");
        // At the wait's place: its first moment, not a later one.
        assert!((closest_time(&p, &t, Vec2::new(1.0, 0.0), 0.0, 7.0) - 2.0).abs() < 1e-9);
        // A window that ends before the second leg: the window's end is as far as it goes.
        assert!((closest_time(&p, &t, Vec2::new(1.0, 0.9), 0.0, 1.0) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_timed_assignment_refuses_what_it_cannot_keep() {
        let columns = [Vec3::new(1.0, 0.0, 0.0)];
        let target = ContactPoint {
            w: 0.0,
            edge: 0,
            s: 0.0,
            robot_center: Vec2::new(-0.1, 0.0),
            contact: Vec2::zeros(),
            normal: Vec2::new(1.0, 0.0),
            lever: 0.0,
            heading: 0.0,
        };
        let timed = |points: &[Vec2], times: &[f64]| {
            Assignment::timed(1, 0, &columns, &[5.0], target, points, times, Time::ZERO)
        };
        let (p, t) = legs();
        let a = timed(&p, &t).unwrap();
        assert_eq!(a.times(), Some(&t[..]));
        assert_eq!(a.waypoints(), &p[..]);
        assert!(
            timed(&p, &[0.0, 2.0, 2.0, 7.0]).is_err(),
            "times must increase"
        );
        assert!(timed(&p, &t[..3]).is_err(), "a time per point");
        let many = vec![Vec2::zeros(); MAX_WAYPOINTS + 1];
        let times: Vec<f64> = (0..=MAX_WAYPOINTS).map(|k| k as f64).collect();
        assert!(
            timed(&many, &times).is_err(),
            "a timed trajectory is never cut short"
        );
        assert_eq!(
            Assignment::new(1, 0, &columns, &[5.0], target, &p)
                .unwrap()
                .times(),
            None
        );
    }
}
