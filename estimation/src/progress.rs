//! Progress along the path: the reference pose for the desired wrench (docs/architecture.md §4,
//! "Desired wrench from the path").
//!
//! Each update searches the closest point (pose metric, see [`crate::path`]) in
//! `[progress, progress + search_window_m]`; progress becomes the larger of the old progress and
//! that point, so it never goes backwards and never jumps to a later part of the path that
//! happens to pass nearby (a self-crossing path, or a circle's start and end). The reference is
//! `look_ahead_m` further along.

use crate::error::{ConfigError, check};
use crate::path::Path;
use geometry::Pose2;
use serde::{Deserialize, Serialize};

/// Progress-tracking parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PathTrackerConfig {
    /// How far ahead of the current progress the closest point is searched, m (generalized arc).
    pub search_window_m: f64,
    /// Distance of the reference ahead of the progress, m (generalized arc).
    pub look_ahead_m: f64,
    /// The path counts as finished when the progress is within this of its end, m.
    pub finish_tolerance_m: f64,
}

impl Default for PathTrackerConfig {
    fn default() -> Self {
        Self {
            search_window_m: 0.3,
            look_ahead_m: 0.05,
            finish_tolerance_m: 0.005,
        }
    }
}

impl PathTrackerConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        const C: &str = "PathTrackerConfig";
        check(
            self.search_window_m.is_finite() && self.search_window_m > 0.0,
            C,
            "search_window_m",
            self.search_window_m,
            "finite and > 0 m",
        )?;
        check(
            self.look_ahead_m.is_finite() && self.look_ahead_m >= 0.0,
            C,
            "look_ahead_m",
            self.look_ahead_m,
            "finite and ≥ 0 m",
        )?;
        check(
            self.finish_tolerance_m.is_finite() && self.finish_tolerance_m >= 0.0,
            C,
            "finish_tolerance_m",
            self.finish_tolerance_m,
            "finite and ≥ 0 m",
        )
    }
}

/// Result of one progress update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathReference {
    /// Progress (arc parameter of the closest point, never decreasing), m.
    pub progress_s: f64,
    /// The path pose at the progress.
    pub closest: Pose2,
    /// Pose-metric distance of the query to `closest`, m.
    pub distance: f64,
    /// Arc parameter of the reference, m.
    pub reference_s: f64,
    /// The reference pose (progress + look-ahead), what the object should move towards.
    pub reference: Pose2,
    /// True when the progress has reached the end of the path (within the tolerance).
    pub finished: bool,
}

/// Monotone progress along one path.
#[derive(Debug, Clone)]
pub struct PathTracker {
    cfg: PathTrackerConfig,
    progress_s: f64,
}

impl PathTracker {
    /// A tracker at the start of the path. Errors when the config is invalid.
    pub fn new(cfg: PathTrackerConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            progress_s: 0.0,
        })
    }

    /// Current progress, m.
    pub fn progress(&self) -> f64 {
        self.progress_s
    }

    /// Sets how far ahead of the progress the reference lies, m (finite and ≥ 0; anything else is
    /// ignored): the control logic's carrot lead follows its estimate of the object's load.
    pub fn set_look_ahead(&mut self, look_ahead_m: f64) {
        if look_ahead_m.is_finite() && look_ahead_m >= 0.0 {
            self.cfg.look_ahead_m = look_ahead_m;
        }
    }

    /// Back to the start.
    pub fn reset(&mut self) {
        self.progress_s = 0.0;
    }

    /// Updates the progress with the object's current pose and returns the reference.
    pub fn update(&mut self, path: &Path, pose: &Pose2) -> PathReference {
        let from = self.progress_s.min(path.length());
        let c = path.closest_pose(pose, from, from + self.cfg.search_window_m);
        if c.s > self.progress_s {
            self.progress_s = c.s;
        }
        let closest = path.pose_at(self.progress_s);
        let reference_s = (self.progress_s + self.cfg.look_ahead_m).min(path.length());
        PathReference {
            progress_s: self.progress_s,
            closest,
            distance: c.distance,
            reference_s,
            reference: path.pose_at(reference_s),
            finished: self.progress_s >= path.length() - self.cfg.finish_tolerance_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn tracker() -> PathTracker {
        PathTracker::new(PathTrackerConfig::default()).unwrap()
    }

    fn circle(n: usize, radius: f64) -> Path {
        let poses = (0..=n)
            .map(|k| {
                let a = 2.0 * PI * k as f64 / n as f64;
                Pose2::new(radius * a.cos(), radius * a.sin(), 0.0)
            })
            .collect();
        Path::new(poses, 0.15).unwrap()
    }

    #[test]
    fn advances_on_pure_rotation() {
        let path = Path::new(
            vec![
                Pose2::new(0.0, 0.0, 0.0),
                Pose2::new(0.0, 0.0, FRAC_PI_2),
                Pose2::new(0.5, 0.0, FRAC_PI_2),
            ],
            0.15,
        )
        .unwrap();
        let mut t = tracker();
        let mut last = 0.0;
        for k in 0..=20 {
            let th = FRAC_PI_2 * k as f64 / 20.0;
            let r = t.update(&path, &Pose2::new(0.001, -0.001, th));
            assert!(r.progress_s >= last);
            last = r.progress_s;
        }
        assert!((last - 0.15 * FRAC_PI_2).abs() < 2e-3, "progress {last}");
        let r = t.update(&path, &Pose2::new(0.1, 0.0, FRAC_PI_2));
        assert!(
            (r.reference.x - 0.15).abs() < 1e-9 && (r.reference.theta - FRAC_PI_2).abs() < 1e-12
        );
    }

    #[test]
    fn closed_circle_does_not_jump_to_the_end() {
        let path = circle(64, 0.4);
        let mut t = tracker();
        let r = t.update(&path, &Pose2::new(0.4, 0.0, 0.0));
        assert!(r.progress_s < 1e-9 && !r.finished);
        // Walk around; near the end the tracker finishes.
        let mut last = 0.0;
        for k in 1..=400 {
            let a = 2.0 * PI * k as f64 / 400.0;
            let r = t.update(&path, &Pose2::new(0.4 * a.cos(), 0.4 * a.sin(), 0.0));
            assert!(r.progress_s >= last);
            last = r.progress_s;
        }
        assert!(t.update(&path, &Pose2::new(0.4, 0.0, 0.0)).finished);
    }

    #[test]
    fn going_back_does_not_reduce_progress_and_lookahead_is_clamped() {
        let path = crate::path::tests::square();
        let mut t = tracker();
        t.update(&path, &Pose2::new(0.2, 0.0, 0.0));
        let r = t.update(&path, &Pose2::new(0.05, 0.0, 0.0));
        assert!((r.progress_s - 0.2).abs() < 1e-12);
        assert!((r.reference_s - 0.25).abs() < 1e-12);
        assert!((r.distance - 0.15).abs() < 1e-12);
        // The start/end corner is far ahead in arc length: not inside the window, no jump.
        let r = t.update(&path, &Pose2::new(0.0, 0.01, 0.0));
        assert!((r.progress_s - 0.2).abs() < 1e-12);
        for k in 0..=100 {
            t.update(&path, &path.pose_at(path.length() * k as f64 / 100.0));
        }
        let r = t.update(&path, &Pose2::new(0.0, 0.0, 0.0));
        assert!(r.finished && (r.reference_s - path.length()).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn progress_is_monotone_under_noise(seed in 0u64..1000, noise in 0.0..0.05f64) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let path = circle(32, 0.4);
            let mut t = tracker();
            let mut last = 0.0;
            for k in 0..300 {
                let s = path.length() * k as f64 / 299.0;
                let p = path.pose_at(s);
                let q = Pose2::new(
                    p.x + rng.random_range(-noise..=noise),
                    p.y + rng.random_range(-noise..=noise),
                    p.theta + rng.random_range(-1.0..1.0) * noise,
                );
                let r = t.update(&path, &q);
                prop_assert!(r.progress_s >= last);
                prop_assert!(r.reference_s >= r.progress_s && r.reference_s <= path.length());
                last = r.progress_s;
            }
            // It follows the walk: at the end the progress is within noise + window of the end.
            prop_assert!(path.length() - last < 0.2);
        }
    }
}
