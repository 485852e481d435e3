//! The paper's figures of merit (Section 5) computed from a [`RunLog`]; `docs/report.md` defines
//! each one.

pub use crate::robot_mode::RobotMode;
use crate::{EventKind, ModeCause, RunLog};
use control::robot::TransitionReason;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Width of the moving window the measured force is smoothed with before it is compared with the
/// desired force (the paper's Fig. 6, black curves), s.
pub const FORCE_AVERAGE_WINDOW_S: f64 = 0.25;

/// What is wrong with a log that metrics cannot be computed from.
#[derive(Debug, Error, PartialEq)]
pub enum MetricsError {
    /// The log has no samples.
    #[error("the run log has no samples")]
    NoSamples,
    /// The sample period in the header is not a positive finite number.
    #[error("the run log's sample period {0} s is not positive")]
    BadSamplePeriod(f64),
    /// A sample lists a different number of robots than the header.
    #[error("sample {index} (t = {t} s) has {found} robots, the header says {expected}")]
    RobotCount {
        /// Index of the offending sample.
        index: usize,
        /// Its time, s.
        t: f64,
        /// Robots in the sample.
        found: usize,
        /// Robots in the header.
        expected: usize,
    },
}

/// Per-robot figures. Those "in Push" are 0 for a robot that never pushed (`push_time_s` = 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotMetrics {
    /// Robot id (index in the samples).
    pub id: usize,
    /// RMS over Push samples of (centred 250 ms moving average of f_meas) − f_des, N.
    pub force_rms_n: f64,
    /// 95th percentile (nearest rank) of |orientation error| over Push samples, degrees.
    pub orientation_error_p95_deg: f64,
    /// Largest |orientation error| over Push samples, degrees.
    pub orientation_error_max_deg: f64,
    /// 95th percentile (nearest rank) of |lateral error| over Push samples, m.
    pub lateral_error_p95_m: f64,
    /// Largest desired force over the whole run, N.
    pub max_desired_force_n: f64,
    /// Largest measured force over the whole run, N.
    pub max_measured_force_n: f64,
    /// Time spent in Push (Push samples × sample period), s.
    pub push_time_s: f64,
}

/// Figures of one run (`metrics.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Largest path error from the first Push sample on, m.
    pub path_error_max_m: f64,
    /// Median path error from the first Push sample on, m.
    pub path_error_median_m: f64,
    /// Largest path error over every sample, m.
    pub path_error_max_all_m: f64,
    /// Median path error over every sample, m.
    pub path_error_median_all_m: f64,
    /// Time of the first sample in which some robot is in Push, s; `None` if none ever was, and
    /// then the "from Push on" figures fall back to every sample.
    pub push_start_s: Option<f64>,
    /// The run's outcome flag.
    pub success: bool,
    /// Time at which the path was completed, s.
    pub completion_time_s: Option<f64>,
    /// Simulated time at the end, s.
    pub end_time_s: f64,
    /// Number of `formation` events: formation adoptions, a re-adoption of the formation in
    /// force counted again (the figure earlier versions called reorganizations).
    pub reorganizations: usize,
    /// Number of adoptions that changed the formation (its digest differs from the one before).
    #[serde(default)]
    pub formation_changes: usize,
    /// Number of times a robot lost contact (a `mode` event for Contact/Push → Approach with the
    /// reason "contact lost"), all robots together.
    #[serde(default)]
    pub contact_losses: usize,
    /// Time of the first sample in which every robot is in Push, s (the end of the set-up);
    /// `None` if the whole team never pushed together.
    #[serde(default)]
    pub all_push_start_s: Option<f64>,
    /// From the first all-Push sample to the end of the run (its completion, or its end), the
    /// share of samples in which at least one robot is out of Push (re-forming, re-approaching,
    /// re-contacting), in [0, 1]; `None` without an all-Push sample.
    #[serde(default)]
    pub outside_push_share: Option<f64>,
    /// Number of `safety` events.
    pub safety_events: usize,
    /// One entry per robot, in id order.
    pub robots: Vec<RobotMetrics>,
    /// Where the poses behind the pose-based figures (path errors, completion at the path's
    /// end) come from when not from the simulator's truth, and what the record lacks (the
    /// run header's [`crate::Provenance`]); absent: the simulator's truth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<crate::Provenance>,
    /// How the robots reached their pre-contact poses: the approach MPC's stretches, its
    /// hand-backs to the fallback, the least clearances while navigating.
    #[serde(default)]
    pub approach: crate::approach_metrics::ApproachMetrics,
}

impl Metrics {
    /// Computes the figures of a run.
    pub fn from_log(log: &RunLog) -> Result<Metrics, MetricsError> {
        let dt = log.header.sample_period;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(MetricsError::BadSamplePeriod(dt));
        }
        if log.samples.is_empty() {
            return Err(MetricsError::NoSamples);
        }
        let n_robots = log.header.robots;
        for (index, s) in log.samples.iter().enumerate() {
            if s.robots.len() != n_robots {
                return Err(MetricsError::RobotCount {
                    index,
                    t: s.t,
                    found: s.robots.len(),
                    expected: n_robots,
                });
            }
        }

        let first_push = log
            .samples
            .iter()
            .position(|s| s.robots.iter().any(|r| r.mode.is_push()));
        let all_errors: Vec<f64> = log.samples.iter().map(|s| s.path_error).collect();
        let from_push = &all_errors[first_push.unwrap_or(0)..];

        let window = moving_average_window(dt);
        let robots = (0..n_robots)
            .map(|id| robot_metrics(log, id, window))
            .collect();

        let count_kind = |kind: &str| log.events.iter().filter(|e| e.kind.name() == kind).count();
        let all_push = log.samples.iter().position(team_pushing);
        let end_t = log.outcome.completion_time.unwrap_or(f64::INFINITY);
        let outside_push_share = all_push.map(|i| {
            let (mut all, mut outside) = (0usize, 0usize);
            for s in log.samples[i..].iter().filter(|s| s.t <= end_t) {
                all += 1;
                outside += usize::from(!team_pushing(s));
            }
            outside as f64 / all.max(1) as f64
        });
        Ok(Metrics {
            path_error_max_m: max(from_push),
            path_error_median_m: median(from_push),
            path_error_max_all_m: max(&all_errors),
            path_error_median_all_m: median(&all_errors),
            push_start_s: first_push.map(|i| log.samples[i].t),
            success: log.outcome.success,
            completion_time_s: log.outcome.completion_time,
            end_time_s: log.outcome.end_time,
            reorganizations: count_kind("formation"),
            formation_changes: formation_changes(log),
            contact_losses: log
                .events
                .iter()
                .filter(|e| {
                    matches!(
                        e.kind,
                        EventKind::Mode {
                            reason: Some(ModeCause::Transition(TransitionReason::ContactLost)),
                            ..
                        }
                    )
                })
                .count(),
            all_push_start_s: all_push.map(|i| log.samples[i].t),
            outside_push_share,
            safety_events: count_kind("safety"),
            robots,
            provenance: log.header.provenance.clone(),
            approach: crate::approach_metrics::ApproachMetrics::from_log(log),
        })
    }
}

/// Every robot that is not lost is in Push, and some robot is.
fn team_pushing(s: &crate::Sample) -> bool {
    let mut live = s.robots.iter().filter(|r| !r.mode.is_lost()).peekable();
    live.peek().is_some() && live.all(|r| r.mode.is_push())
}

/// Adoptions that changed the formation: `formation` events whose places (to the millimetre,
/// [`EventKind::formation_places`]) differ from the previous event's. The digest alone
/// cannot tell: every negotiation round gives a new one, also when it re-adopts the same places.
/// An event without places counts as a change (it cannot be shown to repeat the one before).
fn formation_changes(log: &RunLog) -> usize {
    let mut previous: Option<Vec<f64>> = None;
    let mut changes = 0;
    for e in log
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::Formation { .. }))
    {
        let places = e.kind.formation_places();
        if places.is_none() || places != previous {
            changes += 1;
        }
        previous = places;
    }
    changes
}

fn robot_metrics(log: &RunLog, id: usize, window: usize) -> RobotMetrics {
    let f_meas: Vec<f64> = log.samples.iter().map(|s| s.robots[id].f_meas).collect();
    let averaged = centred_moving_average(&f_meas, window);
    let mut sq_sum = 0.0;
    let mut orientation = Vec::new();
    let mut lateral = Vec::new();
    for (s, avg) in log.samples.iter().zip(&averaged) {
        let r = &s.robots[id];
        if r.mode.is_push() {
            sq_sum += (avg - r.f_des).powi(2);
            orientation.push(r.orientation_error.abs().to_degrees());
            lateral.push(r.lateral_error.abs());
        }
    }
    let n_push = orientation.len();
    let all = |f: fn(&crate::RobotSample) -> f64| -> Vec<f64> {
        log.samples.iter().map(|s| f(&s.robots[id])).collect()
    };
    RobotMetrics {
        id,
        force_rms_n: if n_push == 0 {
            0.0
        } else {
            (sq_sum / n_push as f64).sqrt()
        },
        orientation_error_p95_deg: percentile_nearest_rank(&orientation, 95.0),
        orientation_error_max_deg: max(&orientation),
        lateral_error_p95_m: percentile_nearest_rank(&lateral, 95.0),
        max_desired_force_n: max(&all(|r| r.f_des)),
        max_measured_force_n: max(&all(|r| r.f_meas)),
        push_time_s: n_push as f64 * log.header.sample_period,
    }
}

/// The object's heading error at every sample: its heading minus the path's heading at the
/// point of the path closest to its centre of mass (the point the path error is measured to),
/// wrapped to (−π, π], rad — the orientation companion of the path error. NaN at every sample
/// of a log whose path is unusable (it cannot be measured, and NaN is never taken for 0).
pub fn object_heading_errors(log: &RunLog) -> Vec<f64> {
    let poses = log
        .header
        .path
        .iter()
        .map(|p| geometry::Pose2::new(p[0], p[1], p[2]))
        .collect();
    // The characteristic radius weighs heading in the pose metric only; the closest point by
    // position does not use it.
    let Ok(path) = estimation::Path::new(poses, 1.0) else {
        return vec![f64::NAN; log.samples.len()];
    };
    log.samples
        .iter()
        .map(|s| {
            let p = path.closest_point(geometry::Vec2::new(s.object[0], s.object[1]));
            geometry::wrap_angle(s.object[2] - p.pose.theta)
        })
        .collect()
}

/// Number of samples in the centred moving-average window for a sample period `dt` (s):
/// `2·⌊250 ms / (2·dt)⌋ + 1`, the odd count nearest to 250 ms / dt (25 at 10 ms), so the window
/// is symmetric and adds no lag.
pub fn moving_average_window(dt: f64) -> usize {
    // The tiny slack keeps 0.25 / 0.01 = 24.999… from losing a sample to rounding.
    let half = (FORCE_AVERAGE_WINDOW_S / (2.0 * dt) + 1e-9).floor();
    // `half` is finite and ≥ 0 for dt > 0; clamp so an absurdly small period cannot overflow.
    2 * (half.clamp(0.0, 1e6) as usize) + 1
}

/// Centred moving average with an odd window of `window` samples; at the ends the window is cut
/// to the samples that exist (so the ends are averages of fewer samples, not zero-padded).
pub fn centred_moving_average(values: &[f64], window: usize) -> Vec<f64> {
    let half = window / 2;
    let mut prefix = Vec::with_capacity(values.len() + 1);
    prefix.push(0.0);
    let mut acc = 0.0;
    for v in values {
        acc += v;
        prefix.push(acc);
    }
    (0..values.len())
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(values.len());
            (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        })
        .collect()
}

/// The `p`-th percentile (0 < p ≤ 100) by the nearest-rank rule: the smallest value such that at
/// least p % of the values are ≤ it, i.e. the value of rank ⌈p/100 · n⌉ in ascending order.
/// 0 for an empty slice.
pub fn percentile_nearest_rank(values: &[f64], p: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let rank = (p / 100.0 * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Median: the middle value, or the mean of the two middle values for an even count (as
/// `numpy.median`). 0 for an empty slice.
pub fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

/// Largest value; 0 for an empty slice (a robot that never pushed has no error to report).
fn max(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}
