//! The team-level "no progress" watch: a transport in which the whole team pushes, yet the
//! object does not advance along its path, is stuck — ended with that cause, not left to idle
//! until the time limit and reported as "time limit".
//!
//! Only time with every robot in Push counts (set-up and reorganization are expected to make no
//! progress); the count restarts whenever the progress has grown by `min_advance_m` since the
//! last restart.

use thiserror::Error;

/// A team stops with [`crate::StandstillReason::NoProgress`] after this much time with every
/// robot in Push without [`NO_PROGRESS_MIN_ADVANCE_M`] of progress, s: at the logic's 2 cm/s
/// reference speed a pushed object covers a centimetre in half a second, so a minute of pushing
/// without one is no slow progress but a team that cannot move the object (too heavy, jammed,
/// pushing against itself, re-forming between formations that each exert only part of it).
pub const NO_PROGRESS_LIMIT_S: f64 = 60.0;

/// The advance along the path that restarts the no-progress count, m.
pub const NO_PROGRESS_MIN_ADVANCE_M: f64 = 0.01;

/// What the watch reports when it trips (the shared vocabulary's, whose words the standstill
/// reason reuses).
pub use vocabulary::NoProgress;

/// A watch setting is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("progress watch {field} = {value} must be finite and > 0")]
pub struct ProgressWatchError {
    /// Which setting.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
}

/// Watches the path progress while the whole team pushes.
#[derive(Debug, Clone)]
pub struct ProgressWatch {
    limit_s: f64,
    min_advance_m: f64,
    anchor_m: Option<f64>,
    pushed_s: f64,
    last_t: Option<f64>,
}

impl ProgressWatch {
    /// Trips after `limit_s` of whole-team pushing without `min_advance_m` of progress.
    pub fn new(limit_s: f64, min_advance_m: f64) -> Result<Self, ProgressWatchError> {
        for (field, value) in [("limit_s", limit_s), ("min_advance_m", min_advance_m)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ProgressWatchError { field, value });
            }
        }
        Ok(Self {
            limit_s,
            min_advance_m,
            anchor_m: None,
            pushed_s: 0.0,
            last_t: None,
        })
    }

    /// One observation at time `t_s`: the progress along the path (m of arc parameter; NaN is
    /// "unknown" and counts as no advance) and whether every robot is in Push.
    pub fn update(&mut self, t_s: f64, progress_m: f64, team_pushing: bool) -> Option<NoProgress> {
        let dt = self.last_t.map_or(0.0, |last| (t_s - last).max(0.0));
        self.last_t = Some(t_s);
        if self.anchor_m.is_none() && progress_m.is_finite() {
            self.anchor_m = Some(progress_m);
            self.pushed_s = 0.0;
            return None;
        }
        let anchor = self.anchor_m.unwrap_or(f64::NAN);
        // NaN compares false: an unknown progress never restarts the count.
        if progress_m - anchor >= self.min_advance_m {
            self.anchor_m = Some(progress_m);
            self.pushed_s = 0.0;
            return None;
        }
        if team_pushing {
            self.pushed_s += dt;
        }
        (self.pushed_s >= self.limit_s).then(|| NoProgress {
            pushed_s: self.pushed_s,
            advanced_m: if (progress_m - anchor).is_finite() {
                progress_m - anchor
            } else {
                0.0
            },
            min_advance_m: self.min_advance_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trips_only_after_the_limit_of_whole_team_pushing_without_advance() {
        let mut w = ProgressWatch::new(30.0, 0.01).unwrap();
        // 100 s of set-up (not pushing) never trips.
        for k in 0..1000 {
            assert_eq!(w.update(k as f64 * 0.1, 0.0, false), None);
        }
        // Pushing with creeping progress (5 mm in 29 s): trips at 30 s of pushing.
        let mut tripped = None;
        for k in 0..400 {
            let t = 100.0 + k as f64 * 0.1;
            if let Some(e) = w.update(t, 0.005 * (k as f64 / 290.0).min(1.0), true) {
                tripped = Some((t, e));
                break;
            }
        }
        let (t, e) = tripped.expect("the watch trips");
        assert!((t - 130.0).abs() < 0.15, "{t}");
        assert!(e.advanced_m <= 0.005 + 1e-12 && e.pushed_s >= 30.0);
        assert!(e.to_string().contains("no progress"), "{e}");
    }

    #[test]
    fn progress_restarts_the_count_and_nan_never_does() {
        let mut w = ProgressWatch::new(10.0, 0.01).unwrap();
        // 2 cm every 5 s of pushing: never trips.
        for k in 0..1000 {
            let t = k as f64 * 0.1;
            assert_eq!(w.update(t, 0.004 * t, true), None, "t = {t}");
        }
        // Unknown progress while pushing trips like no progress.
        let trips = (0..200).any(|k| w.update(100.0 + k as f64 * 0.1, f64::NAN, true).is_some());
        assert!(trips);
        assert!(ProgressWatch::new(f64::NAN, 0.01).is_err());
        assert!(ProgressWatch::new(10.0, 0.0).is_err());
    }
}
