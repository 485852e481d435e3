//! The reference path: poses linearly interpolated, with an arc parameter that also advances on
//! pure rotations.
//!
//! # Arc parameter
//!
//! A segment from pose `a` to pose `b` has generalized length
//! `ℓ = ‖p_b − p_a‖ + r_c · |wrap(θ_b − θ_a)|`, with `r_c` the *characteristic radius* (m): a
//! rotation by 1 rad counts like `r_c` metres of travel — roughly how far the object's boundary
//! moves when it turns, so choose about its half-size (default 0.15 m). The arc parameter `s` is the
//! running sum of `ℓ`, so it advances on translations, rotations and mixes alike, and a tracker can
//! never get stuck on a pure-rotation segment. Within a segment, position and angle are linear in
//! `s`; the rotation is the short way (`wrap`), so turns larger than π need intermediate poses.
//!
//! Closeness for *progress* is measured in the pose metric `√(Δx² + Δy² + (r_c Δθ)²)`, for the
//! paper's *path error* in position only ([`Path::distance_to_point`]).

use geometry::{Pose2, Vec2, wrap_angle};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use thiserror::Error;

/// Default characteristic radius, m.
pub const DEFAULT_CHARACTERISTIC_RADIUS_M: f64 = 0.15;

/// What was wrong with a path.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PathError {
    /// Fewer than two poses.
    #[error("a path needs at least 2 poses, got {count}")]
    TooFewPoses {
        /// Number of poses given.
        count: usize,
    },
    /// A pose has a NaN or infinite component.
    #[error("path pose {index} is not finite: {pose:?}")]
    NonFinite {
        /// Index of the pose.
        index: usize,
        /// The pose.
        pose: Pose2,
    },
    /// The characteristic radius is not a positive finite length.
    #[error("characteristic radius {value} m must be finite and > 0")]
    BadRadius {
        /// The radius given, m.
        value: f64,
    },
    /// All poses are the same.
    #[error("the path has zero length (all {count} poses coincide)")]
    ZeroLength {
        /// Number of poses.
        count: usize,
    },
}

/// The serialised form of a [`Path`]: validated into one on load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PathSpec {
    /// Poses in the world frame (x m, y m, θ rad).
    pub poses: Vec<Pose2>,
    /// Characteristic radius for the arc parameter, m.
    pub characteristic_radius_m: f64,
}

impl Default for PathSpec {
    fn default() -> Self {
        Self {
            poses: Vec::new(),
            characteristic_radius_m: DEFAULT_CHARACTERISTIC_RADIUS_M,
        }
    }
}

/// A point on the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// Arc parameter, m (generalized).
    pub s: f64,
    /// The pose there.
    pub pose: Pose2,
    /// Distance from the query, m (pose metric for [`Path::closest_pose`], position only for
    /// [`Path::closest_point`]).
    pub distance: f64,
}

/// A validated path of poses. Queries do not allocate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PathSpec", into = "PathSpec")]
pub struct Path {
    poses: Vec<Pose2>,
    /// `s[i]` = arc parameter at pose `i`; `s[0] = 0`.
    s: Vec<f64>,
    radius: f64,
    /// Bounding box of each run of [`CHUNK`] segments, so that a closest-point query skips runs
    /// that cannot hold a closer point.
    chunk_bounds: Vec<(Vec2, Vec2)>,
}

/// Segments per bounding box of [`Path::closest_point`]'s pruning: the query tests every box and
/// only the segments of boxes nearer than the best point so far.
const CHUNK: usize = 8;

impl PathSpec {
    /// Checks that the spec makes a valid [`Path`].
    pub fn validate(&self) -> Result<(), PathError> {
        Path::new(self.poses.clone(), self.characteristic_radius_m).map(|_| ())
    }
}

impl TryFrom<PathSpec> for Path {
    type Error = PathError;
    fn try_from(spec: PathSpec) -> Result<Self, PathError> {
        Path::new(spec.poses, spec.characteristic_radius_m)
    }
}

impl From<Path> for PathSpec {
    fn from(p: Path) -> Self {
        PathSpec {
            poses: p.poses,
            characteristic_radius_m: p.radius,
        }
    }
}

impl Path {
    /// Validates and builds a path. Angles are wrapped.
    pub fn new(poses: Vec<Pose2>, characteristic_radius_m: f64) -> Result<Self, PathError> {
        if poses.len() < 2 {
            return Err(PathError::TooFewPoses { count: poses.len() });
        }
        if !(characteristic_radius_m.is_finite() && characteristic_radius_m > 0.0) {
            return Err(PathError::BadRadius {
                value: characteristic_radius_m,
            });
        }
        if let Some((index, pose)) = poses.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(PathError::NonFinite { index, pose: *pose });
        }
        let poses: Vec<Pose2> = poses
            .iter()
            .map(|p| Pose2::new(p.x, p.y, p.theta))
            .collect();
        let mut s = Vec::with_capacity(poses.len());
        s.push(0.0);
        for w in poses.windows(2) {
            let l = (w[1].position() - w[0].position()).norm()
                + characteristic_radius_m * wrap_angle(w[1].theta - w[0].theta).abs();
            s.push(s[s.len() - 1] + l);
        }
        if s[s.len() - 1] <= 0.0 {
            return Err(PathError::ZeroLength { count: poses.len() });
        }
        let chunk_bounds = poses
            .windows(2)
            .collect::<Vec<_>>()
            .chunks(CHUNK)
            .map(|run| {
                let mut lo = Vec2::repeat(f64::INFINITY);
                let mut hi = Vec2::repeat(f64::NEG_INFINITY);
                for w in run {
                    for q in [w[0].position(), w[1].position()] {
                        lo = lo.inf(&q);
                        hi = hi.sup(&q);
                    }
                }
                (lo, hi)
            })
            .collect();
        Ok(Self {
            poses,
            s,
            radius: characteristic_radius_m,
            chunk_bounds,
        })
    }

    /// The poses.
    pub fn poses(&self) -> &[Pose2] {
        &self.poses
    }

    /// Arc parameter at each pose, m.
    pub fn arc_parameters(&self) -> &[f64] {
        &self.s
    }

    /// Characteristic radius, m.
    pub fn characteristic_radius(&self) -> f64 {
        self.radius
    }

    /// Total generalized length, m.
    pub fn length(&self) -> f64 {
        self.s[self.s.len() - 1]
    }

    /// Total translational length, m.
    pub fn translational_length(&self) -> f64 {
        self.poses
            .windows(2)
            .map(|w| (w[1].position() - w[0].position()).norm())
            .sum()
    }

    /// The last pose.
    pub fn end(&self) -> Pose2 {
        self.poses[self.poses.len() - 1]
    }

    /// Index of the segment containing `s` (clamped to the path); zero-length segments are never
    /// returned unless the path starts with them.
    fn segment_of(&self, s: f64) -> usize {
        let n = self.poses.len() - 1;
        let i = self.s.partition_point(|&si| si <= s);
        i.saturating_sub(1).min(n - 1)
    }

    fn interpolate(&self, i: usize, u: f64) -> Pose2 {
        let (a, b) = (self.poses[i], self.poses[i + 1]);
        let d = b.position() - a.position();
        Pose2::new(
            a.x + u * d.x,
            a.y + u * d.y,
            a.theta + u * wrap_angle(b.theta - a.theta),
        )
    }

    /// The pose at arc parameter `s` (clamped to `[0, length]`).
    pub fn pose_at(&self, s: f64) -> Pose2 {
        let s = if s.is_nan() {
            0.0
        } else {
            s.clamp(0.0, self.length())
        };
        let i = self.segment_of(s);
        let l = self.s[i + 1] - self.s[i];
        let u = if l > 0.0 { (s - self.s[i]) / l } else { 0.0 };
        self.interpolate(i, u)
    }

    /// Closest point in the pose metric with `s ∈ [s_min, s_max]` (clamped to the path). Ties go to
    /// the smaller `s`.
    pub fn closest_pose(&self, q: &Pose2, s_min: f64, s_max: f64) -> PathPoint {
        let s_min = s_min.clamp(0.0, self.length());
        let s_max = s_max.clamp(s_min, self.length());
        let r = self.radius;
        let mut best = PathPoint {
            s: s_min,
            pose: self.pose_at(s_min),
            distance: f64::INFINITY,
        };
        let mut i = self.segment_of(s_min);
        while i + 1 < self.poses.len() && self.s[i] <= s_max {
            let (s0, s1) = (self.s[i], self.s[i + 1]);
            let l = s1 - s0;
            if l > 0.0 {
                let a = self.poses[i];
                let b = self.poses[i + 1];
                let dth = wrap_angle(b.theta - a.theta);
                // The wrapped angle error δ(u) = wrap(θ_q − θ(u)) jumps by 2π at most once along
                // a segment (|Δθ| ≤ π). On each side of the jump the pose metric is a quadratic
                // in u: project on each piece, clamped to the piece and the window.
                let d = Vec2::new(b.x - a.x, b.y - a.y);
                let w = Vec2::new(q.x - a.x, q.y - a.y);
                let dd = d.norm_squared() + r * r * dth * dth;
                let d0 = wrap_angle(q.theta - a.theta);
                let (u_jump, shift) = if dth > 0.0 {
                    ((d0 + PI) / dth, 2.0 * PI)
                } else if dth < 0.0 {
                    ((d0 - PI) / dth, -2.0 * PI)
                } else {
                    (f64::INFINITY, 0.0)
                };
                let u_lo = ((s_min - s0) / l).max(0.0);
                let u_hi = ((s_max - s0) / l).min(1.0).max(u_lo);
                let pieces = [
                    (u_lo, u_hi.min(u_jump), d0),
                    (u_lo.max(u_jump), u_hi, d0 + shift),
                ];
                for (lo, hi, delta0) in pieces {
                    if lo > hi {
                        continue;
                    }
                    let u_free = (w.dot(&d) + r * r * dth * delta0) / dd;
                    let u = u_free.clamp(lo, hi);
                    let p = self.interpolate(i, u);
                    let e = Vec2::new(q.x - p.x, q.y - p.y);
                    let eth = r * wrap_angle(q.theta - p.theta);
                    let dist = (e.norm_squared() + eth * eth).sqrt();
                    if dist < best.distance {
                        best = PathPoint {
                            s: s0 + u * l,
                            pose: p,
                            distance: dist,
                        };
                    }
                }
            }
            i += 1;
        }
        if !best.distance.is_finite() {
            // Only zero-length segments in the window: the distance to the window's start pose.
            let p = best.pose;
            let e = Vec2::new(q.x - p.x, q.y - p.y);
            let eth = r * wrap_angle(q.theta - p.theta);
            best.distance = (e.norm_squared() + eth * eth).sqrt();
        }
        best
    }

    /// Closest point of the whole path to a position (orientation ignored).
    ///
    /// Exact: the segments are visited in runs of [`CHUNK`], and a run whose bounding box is
    /// farther than the best point found so far cannot hold a closer one.
    pub fn closest_point(&self, p: Vec2) -> PathPoint {
        let mut best = (f64::INFINITY, 0, 0.0);
        for (k, (lo, hi)) in self.chunk_bounds.iter().enumerate() {
            let outside = (lo - p).sup(&(p - hi)).sup(&Vec2::zeros());
            if outside.norm_squared() < best.0 {
                self.closest_in_chunk(k, p, &mut best);
            }
        }
        let (d2, i, u) = best;
        if d2.is_finite() {
            PathPoint {
                s: self.s[i] + u * (self.s[i + 1] - self.s[i]),
                pose: self.interpolate(i, u),
                distance: d2.sqrt(),
            }
        } else {
            PathPoint {
                s: 0.0,
                pose: self.poses[0],
                // A NaN query is infinitely far: the path-error check trips, never passes.
                distance: f64::INFINITY,
            }
        }
    }

    /// Updates `best = (squared distance, segment, fraction)` with the segments of run `k`.
    fn closest_in_chunk(&self, k: usize, p: Vec2, best: &mut (f64, usize, f64)) {
        let segments = self.poses.len() - 1;
        for i in k * CHUNK..((k + 1) * CHUNK).min(segments) {
            let a = self.poses[i].position();
            let d = self.poses[i + 1].position() - a;
            let dd = d.norm_squared();
            let u = if dd > 0.0 {
                ((p - a).dot(&d) / dd).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let dist2 = (p - (a + d * u)).norm_squared();
            if dist2 < best.0 {
                *best = (dist2, i, u);
            }
        }
    }

    /// Distance of a position to the path (the paper's path error for the object's centre of
    /// mass), m.
    pub fn distance_to_point(&self, p: Vec2) -> f64 {
        self.closest_point(p).distance
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    /// The rect-square path: a square of side 0.375 m (1.5 m in total), no rotation.
    pub(crate) fn square() -> Path {
        let a = 0.375;
        let p = |x, y| Pose2::new(x, y, 0.0);
        Path::new(
            vec![p(0.0, 0.0), p(a, 0.0), p(a, a), p(0.0, a), p(0.0, 0.0)],
            0.15,
        )
        .unwrap()
    }

    #[test]
    fn distance_to_a_square_path_closed_form() {
        let path = square();
        assert!((path.length() - 1.5).abs() < 1e-12);
        assert!((path.translational_length() - 1.5).abs() < 1e-12);
        let a = 0.375;
        // Centre: half a side from every edge.
        assert!((path.distance_to_point(Vec2::new(a / 2.0, a / 2.0)) - a / 2.0).abs() < 1e-12);
        // Outside beyond a corner: Euclidean distance to the corner.
        let d = path.distance_to_point(Vec2::new(a + 0.3, a + 0.4));
        assert!((d - 0.5).abs() < 1e-12);
        // On an edge and near an edge inside.
        assert!(path.distance_to_point(Vec2::new(a, 0.2)).abs() < 1e-12);
        assert!((path.distance_to_point(Vec2::new(0.3, 0.1)) - 0.075).abs() < 1e-12);
        let c = path.closest_point(Vec2::new(0.3, 0.1));
        assert!((c.s - (0.375 + 0.1)).abs() < 1e-12);
    }

    #[test]
    fn arc_parameter_counts_rotation_times_radius() {
        let r = 0.2;
        let path = Path::new(
            vec![
                Pose2::new(0.0, 0.0, 0.0),
                Pose2::new(0.0, 0.0, FRAC_PI_2),
                Pose2::new(1.0, 0.0, FRAC_PI_2),
            ],
            r,
        )
        .unwrap();
        let l_rot = r * FRAC_PI_2;
        assert!((path.length() - (l_rot + 1.0)).abs() < 1e-12);
        let mid = path.pose_at(l_rot / 2.0);
        assert!((mid.theta - FRAC_PI_2 / 2.0).abs() < 1e-12 && mid.x == 0.0);
        let p = path.pose_at(l_rot + 0.25);
        assert!((p.x - 0.25).abs() < 1e-12 && (p.theta - FRAC_PI_2).abs() < 1e-12);
        assert_eq!(path.pose_at(-1.0), path.poses()[0]);
        assert_eq!(path.pose_at(99.0), path.end());
        // Closest in the pose metric on the rotation segment picks the matching angle.
        let c = path.closest_pose(&Pose2::new(0.0, 0.0, 0.5), 0.0, path.length());
        assert!((c.s - r * 0.5).abs() < 1e-12 && c.distance < 1e-12);
    }

    #[test]
    fn rotation_takes_the_short_way_across_pi() {
        let path = Path::new(
            vec![Pose2::new(0.0, 0.0, 3.0), Pose2::new(0.0, 0.0, -3.0)],
            1.0,
        )
        .unwrap();
        let l = 2.0 * std::f64::consts::PI - 6.0;
        assert!((path.length() - l).abs() < 1e-12);
        let m = path.pose_at(l / 2.0);
        assert!((m.theta.abs() - std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn invalid_paths_are_named() {
        let p0 = Pose2::new(0.0, 0.0, 0.0);
        assert_eq!(
            Path::new(vec![p0], 0.1),
            Err(PathError::TooFewPoses { count: 1 })
        );
        assert_eq!(
            Path::new(vec![p0, p0], 0.1),
            Err(PathError::ZeroLength { count: 2 })
        );
        assert!(matches!(
            Path::new(vec![p0, p0], 0.0),
            Err(PathError::BadRadius { .. })
        ));
        let bad = Pose2 {
            x: f64::NAN,
            y: 0.0,
            theta: 0.0,
        };
        assert!(matches!(
            Path::new(vec![p0, bad], 0.1),
            Err(PathError::NonFinite { index: 1, .. })
        ));
    }

    #[test]
    fn duplicate_poses_are_harmless() {
        let p = |x| Pose2::new(x, 0.0, 0.0);
        let path = Path::new(vec![p(0.0), p(1.0), p(1.0), p(2.0)], 0.1).unwrap();
        assert_eq!(path.pose_at(1.5).x, 1.5);
        let c = path.closest_pose(&p(1.0), 1.0, 1.0);
        assert!(c.distance < 1e-12);
    }

    #[test]
    fn serde_validates() {
        let ok: Path = toml::from_str(
            "characteristic_radius_m = 0.1\n[[poses]]\nx = 0.0\ny = 0.0\ntheta = 0.0\n[[poses]]\nx = 1.0\ny = 0.0\ntheta = 0.0\n",
        )
        .unwrap();
        assert_eq!(ok.length(), 1.0);
        let back: Path = toml::from_str(&toml::to_string(&ok).unwrap()).unwrap();
        assert_eq!(back, ok);
        assert!(toml::from_str::<Path>("[[poses]]\nx = 0.0\ny = 0.0\ntheta = 0.0\n").is_err());
        let spec: PathSpec = toml::from_str("[[poses]]\nx = 0.0\ny = 0.0\ntheta = 0.0\n").unwrap();
        assert_eq!(spec.validate(), Err(PathError::TooFewPoses { count: 1 }));
        assert!(PathSpec::from(ok).validate().is_ok());
    }

    fn random_path(seed: u64) -> Path {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = rng.random_range(2..8);
        let poses = (0..n)
            .map(|_| {
                Pose2::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-3.0..3.0),
                )
            })
            .collect();
        Path::new(poses, 0.15).unwrap()
    }

    /// Brute force: the path sampled every 0.1 mm of arc parameter.
    fn samples(path: &Path) -> Vec<(f64, Pose2)> {
        let n = (path.length() / 1e-4).ceil() as usize;
        (0..=n)
            .map(|k| {
                let s = path.length() * k as f64 / n as f64;
                (s, path.pose_at(s))
            })
            .collect()
    }

    proptest::proptest! {
        #[test]
        fn distances_match_brute_force(seed in 0u64..10_000, qx in -1.5..1.5f64, qy in -1.5..1.5f64,
                                       qt in -3.2..3.2f64, a in 0.0..1.0f64, b in 0.0..1.0f64) {
            let path = random_path(seed);
            let pts = samples(&path);
            let q = Pose2::new(qx, qy, qt);
            let brute_pos = pts
                .iter()
                .map(|(_, p)| (p.position() - q.position()).norm())
                .fold(f64::INFINITY, f64::min);
            let d = path.distance_to_point(q.position());
            // Sampling overestimates by at most half a sample spacing.
            proptest::prop_assert!(d <= brute_pos + 1e-12 && brute_pos - d < 1e-4);
            let (lo, hi) = (a.min(b) * path.length(), a.max(b) * path.length());
            let r = path.characteristic_radius();
            let brute_pose = pts
                .iter()
                .filter(|(s, _)| *s >= lo && *s <= hi)
                .map(|(_, p)| {
                    let e = p.position() - q.position();
                    let et = r * wrap_angle(p.theta - q.theta);
                    (e.norm_squared() + et * et).sqrt()
                })
                .fold(f64::INFINITY, f64::min);
            let c = path.closest_pose(&q, lo, hi);
            proptest::prop_assert!(c.s >= lo - 1e-12 && c.s <= hi + 1e-12);
            if brute_pose.is_finite() {
                proptest::prop_assert!(c.distance <= brute_pose + 1e-12, "{} vs {}", c.distance, brute_pose);
            }
        }
    }

    proptest::proptest! {
        /// The pruned search finds the same point as a scan of every segment, on paths long
        /// enough for many runs, with queries near, on and far from the path.
        #[test]
        fn closest_point_equals_a_scan_of_every_segment(seed in 0u64..10_000, count in 2usize..300,
                                                        qx in -3.0..3.0f64, qy in -3.0..3.0f64) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut at = Pose2::new(0.0, 0.0, 0.0);
            let poses: Vec<Pose2> = (0..count)
                .map(|_| {
                    at = Pose2::new(
                        at.x + rng.random_range(-0.1..0.1),
                        at.y + rng.random_range(-0.1..0.1),
                        at.theta + rng.random_range(-0.2..0.2),
                    );
                    at
                })
                .collect();
            let path = Path::new(poses, 0.15).unwrap();
            let q = Vec2::new(qx, qy);
            let scan = (0..path.poses().len() - 1)
                .map(|i| {
                    let a = path.poses()[i].position();
                    let b = path.poses()[i + 1].position();
                    (q - geometry::polygon::closest_point_on_segment(q, a, b)).norm()
                })
                .fold(f64::INFINITY, f64::min);
            let c = path.closest_point(q);
            proptest::prop_assert!((c.distance - scan).abs() < 1e-12, "{} vs {}", c.distance, scan);
            proptest::prop_assert!((c.pose.position() - q).norm() - c.distance < 1e-9);
        }
    }

    #[test]
    fn a_nan_query_is_infinitely_far() {
        let path = random_path(3);
        assert_eq!(
            path.distance_to_point(Vec2::new(f64::NAN, 0.0)),
            f64::INFINITY
        );
    }
}
