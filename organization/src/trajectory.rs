//! A time-parameterised path: positions at increasing times, straight and at constant velocity
//! in between, standing at its first point before its start and at its last point after its end
//! (a robot that has arrived keeps its place).

use geometry::Vec2;
use thiserror::Error;

/// Why points do not make a trajectory.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TrajectoryError {
    /// No points at all.
    #[error("a trajectory needs at least one point")]
    Empty,
    /// A coordinate or a time is not finite.
    #[error("trajectory point {index} is not finite")]
    NonFinite {
        /// Index of the point.
        index: usize,
    },
    /// Times must increase strictly from point to point.
    #[error("trajectory time at point {index} ({t}) does not come after the one before")]
    NotIncreasing {
        /// Index of the point.
        index: usize,
        /// Its time, s.
        t: f64,
    },
}

/// Positions in W (m) at strictly increasing times (s, from the plan's time zero).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    points: Vec<(Vec2, f64)>,
}

impl Trajectory {
    /// Checks the points: finite, at least one, times strictly increasing.
    pub fn new(points: Vec<(Vec2, f64)>) -> Result<Self, TrajectoryError> {
        if points.is_empty() {
            return Err(TrajectoryError::Empty);
        }
        for (index, (p, t)) in points.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite() && t.is_finite()) {
                return Err(TrajectoryError::NonFinite { index });
            }
            if index > 0 && *t <= points[index - 1].1 {
                return Err(TrajectoryError::NotIncreasing { index, t: *t });
            }
        }
        Ok(Self { points })
    }

    /// A polyline driven at constant `speed` from time `t0` (m/s, > 0; the caller checks).
    pub(crate) fn at_speed(path: &[Vec2], t0: f64, speed: f64) -> Result<Self, TrajectoryError> {
        let mut points: Vec<(Vec2, f64)> = Vec::with_capacity(path.len());
        for &p in path {
            match points.last() {
                None => points.push((p, t0)),
                Some(&(q, t)) => {
                    let d = (p - q).norm();
                    if d > 0.0 {
                        points.push((p, t + d / speed));
                    }
                }
            }
        }
        Self::new(points)
    }

    /// The points (position, time).
    pub fn points(&self) -> &[(Vec2, f64)] {
        &self.points
    }

    /// Where the robot is to be at time `t` (s): before the start at the first point, after the
    /// end at the last.
    pub fn sample(&self, t: f64) -> Vec2 {
        let k = self.points.partition_point(|(_, ti)| *ti <= t);
        match k {
            0 => self.points[0].0,
            k if k == self.points.len() => self.points[k - 1].0,
            k => {
                let (a, ta) = self.points[k - 1];
                let (b, tb) = self.points[k];
                a + (b - a) * ((t - ta) / (tb - ta))
            }
        }
    }

    /// The velocity the trajectory asks for at time `t`, m/s (zero outside it; at a vertex,
    /// the velocity of the piece that starts there).
    pub fn velocity(&self, t: f64) -> Vec2 {
        let k = self.points.partition_point(|(_, ti)| *ti <= t);
        if k == 0 || k == self.points.len() {
            return Vec2::zeros();
        }
        let (a, ta) = self.points[k - 1];
        let (b, tb) = self.points[k];
        (b - a) / (tb - ta)
    }

    /// Time of the first point, s.
    pub fn start_time(&self) -> f64 {
        self.points[0].1
    }

    /// Time of the last point (arrival), s.
    pub fn end_time(&self) -> f64 {
        self.points[self.points.len() - 1].1
    }

    /// The first position.
    pub fn start(&self) -> Vec2 {
        self.points[0].0
    }

    /// The last position (the goal).
    pub fn goal(&self) -> Vec2 {
        self.points[self.points.len() - 1].0
    }

    /// Length of the path, m.
    pub fn length(&self) -> f64 {
        self.points
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).norm())
            .sum()
    }

    /// Path length driven by time `t`, m.
    pub fn length_at(&self, t: f64) -> f64 {
        let k = self.points.partition_point(|(_, ti)| *ti <= t);
        let whole: f64 = self.points[..k.max(1)]
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).norm())
            .sum();
        if k == 0 || k == self.points.len() {
            return whole;
        }
        whole + (self.sample(t) - self.points[k - 1].0).norm()
    }

    /// Least distance between this trajectory and a point moving straight from `p0` at `t0` to
    /// `p1` at `t1` (`t1 ≥ t0`), over `[t0, t1]`: exact, piece by piece, since both move at
    /// constant velocity between this trajectory's vertices.
    pub fn closest_approach(&self, p0: Vec2, t0: f64, p1: Vec2, t1: f64) -> f64 {
        let span = t1 - t0;
        let other = |t: f64| {
            if span > 0.0 {
                p0 + (p1 - p0) * ((t - t0) / span)
            } else {
                p0
            }
        };
        let mut k = self.points.partition_point(|(_, ti)| *ti <= t0);
        let mut best = f64::INFINITY;
        let mut a = t0;
        loop {
            let b = match self.points.get(k) {
                Some(&(_, tk)) if tk < t1 => tk,
                _ => t1,
            };
            best = best.min(closest_on_interval(
                self.sample(a) - other(a),
                self.sample(b) - other(b),
            ));
            if b >= t1 {
                return best;
            }
            a = b;
            k += 1;
        }
    }

    /// The last time this trajectory comes closer than `distance` to the fixed point `p`:
    /// `None` if never, `Some(f64::INFINITY)` if it ends there (it stays for ever).
    pub fn last_time_within(&self, p: Vec2, distance: f64) -> Option<f64> {
        if (self.goal() - p).norm() < distance {
            return Some(f64::INFINITY);
        }
        self.points
            .windows(2)
            .rev()
            .find(|w| closest_on_interval(w[0].0 - p, w[1].0 - p) < distance)
            .map(|w| w[1].1)
    }
}

/// Least norm of the relative position moving straight from `r0` to `r1`.
fn closest_on_interval(r0: Vec2, r1: Vec2) -> f64 {
    let w = r1 - r0;
    let ww = w.norm_squared();
    let s = if ww > 0.0 {
        (-r0.dot(&w) / ww).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (r0 + w * s).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn traj(points: &[(f64, f64, f64)]) -> Trajectory {
        Trajectory::new(
            points
                .iter()
                .map(|&(x, y, t)| (Vec2::new(x, y), t))
                .collect(),
        )
        .unwrap()
    }

    #[test]
    fn rejects_bad_points() {
        assert_eq!(Trajectory::new(vec![]), Err(TrajectoryError::Empty));
        let p = Vec2::new(0.0, 0.0);
        assert_eq!(
            Trajectory::new(vec![(p, 0.0), (p, 0.0)]),
            Err(TrajectoryError::NotIncreasing { index: 1, t: 0.0 })
        );
        assert_eq!(
            Trajectory::new(vec![(p, 0.0), (Vec2::new(f64::NAN, 0.0), 1.0)]),
            Err(TrajectoryError::NonFinite { index: 1 })
        );
    }

    #[test]
    fn samples_hold_before_and_after() {
        let t = traj(&[(0.0, 0.0, 1.0), (1.0, 0.0, 2.0), (1.0, 2.0, 4.0)]);
        assert_eq!(t.sample(0.0), Vec2::new(0.0, 0.0));
        assert_eq!(t.sample(1.5), Vec2::new(0.5, 0.0));
        assert_eq!(t.sample(3.0), Vec2::new(1.0, 1.0));
        assert_eq!(t.sample(9.0), Vec2::new(1.0, 2.0));
        assert_eq!(t.velocity(3.0), Vec2::new(0.0, 1.0));
        assert_eq!(t.velocity(9.0), Vec2::zeros());
        assert!((t.length() - 3.0).abs() < 1e-12);
        assert!((t.length_at(3.0) - 2.0).abs() < 1e-12);
        assert_eq!(t.last_time_within(Vec2::new(0.5, -0.1), 0.2), Some(2.0));
        assert_eq!(t.last_time_within(Vec2::new(5.0, 5.0), 0.2), None);
        assert_eq!(
            t.last_time_within(Vec2::new(1.0, 2.1), 0.2),
            Some(f64::INFINITY)
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The exact closest approach is the minimum of dense samples (within what the samples
        /// can miss: relative speed × half the sample spacing), and never above it.
        #[test]
        fn closest_approach_matches_dense_sampling(
            pts in proptest::collection::vec((-1.0..1.0f64, -1.0..1.0f64, 0.05..1.0f64), 1..6),
            a in (-1.0..1.0f64, -1.0..1.0f64), b in (-1.0..1.0f64, -1.0..1.0f64),
            t0 in -0.5..3.0f64, dt in 0.0..3.0f64,
        ) {
            let mut t = 0.0;
            let points: Vec<(Vec2, f64)> = pts.iter().map(|&(x, y, d)| { t += d; (Vec2::new(x, y), t) }).collect();
            let tr = Trajectory::new(points).unwrap();
            let (p0, p1, t1) = (Vec2::new(a.0, a.1), Vec2::new(b.0, b.1), t0 + dt);
            let exact = tr.closest_approach(p0, t0, p1, t1);
            let n = 20_000;
            let mut sampled = f64::INFINITY;
            for i in 0..=n {
                let s = t0 + dt * i as f64 / n as f64;
                let q = if dt > 0.0 { p0 + (p1 - p0) * ((s - t0) / dt) } else { p0 };
                sampled = sampled.min((tr.sample(s) - q).norm());
            }
            // Relative speed is below 2√2 m / 0.05 s + |p1 - p0| / dt: between two samples the
            // distance can dip by at most that times half the spacing.
            let miss = (60.0 * dt + 3.0) / n as f64;
            prop_assert!(exact <= sampled + 1e-12, "exact {exact} > sampled {sampled}");
            prop_assert!(exact >= sampled - miss, "exact {exact} ≪ sampled {sampled}");
        }
    }
}
