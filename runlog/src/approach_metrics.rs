//! How the robots got to their pre-contact poses: how far and how long the approach MPC drove
//! each approach (from the `approach` events the run writes when a robot switches to the
//! cautious approach), how often it handed back to the fallback follower, and how close a
//! navigating robot came to the object and to its teammates (from the true poses of the
//! samples). `docs/report.md` defines each figure.

use crate::RunLog;
use control::robot::mpc_switch::ApproachEvent;
use geometry::{Polygon, Pose2, Vec2};
use serde::{Deserialize, Serialize};

/// The last stretch of every approach the MPC is to drive, m (or all of a shorter approach):
/// what `mpc_missed_max_m` is measured against.
pub const MPC_LAST_STRETCH_M: f64 = 0.3;

/// The approach figures of one run (`metrics.json`, `approach`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ApproachMetrics {
    /// Switches to the cautious approach that report the MPC's stretch, all robots.
    pub approaches: usize,
    /// Per robot, the shortest stretch the MPC drove up to a switch to the cautious approach
    /// (its worst approach); the median over the robots that approached, m.
    pub mpc_distance_median_m: Option<f64>,
    /// The same, the least over the robots, m.
    pub mpc_distance_min_m: Option<f64>,
    /// As `mpc_distance_median_m`, for the time the MPC drove, s.
    pub mpc_time_median_s: Option<f64>,
    /// As `mpc_distance_min_m`, for the time, s.
    pub mpc_time_min_s: Option<f64>,
    /// Over every approach that reports the path it navigated: the most of its last
    /// [`MPC_LAST_STRETCH_M`] (all of it when shorter) that the MPC did not drive, m — the
    /// fallback follower drove it (the MPC's first command on a path comes with the task's next
    /// run, so up to one MPC step of travel).
    #[serde(default)]
    pub mpc_missed_max_m: Option<f64>,
    /// Hand-backs from the MPC to the fallback follower, all robots.
    pub fallback_switches: usize,
    /// Least distance between a navigating robot's disc and the object's outline over all
    /// samples, m (negative: overlapping); `None` if no robot navigated.
    pub min_object_clearance_m: Option<f64>,
    /// Least gap between a navigating robot's disc and any teammate's disc, m.
    pub min_teammate_clearance_m: Option<f64>,
}

/// `(distance m, time s, navigated m)` of a switch to the cautious approach: the MPC's stretch
/// and the path navigated in all; `None` for another change or a stretch that is not a number.
fn stretch(change: &ApproachEvent) -> Option<(f64, f64, Option<f64>)> {
    let ApproachEvent::SwitchedToCautious {
        mpc_distance,
        mpc_time,
        navigated,
        ..
    } = *change
    else {
        return None;
    };
    (mpc_distance.is_finite() && mpc_time.is_finite()).then_some((
        mpc_distance,
        mpc_time,
        navigated.is_finite().then_some(navigated),
    ))
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

impl ApproachMetrics {
    /// The figures of `log`.
    pub fn from_log(log: &RunLog) -> ApproachMetrics {
        let n = log.header.robots;
        let mut worst: Vec<Option<(f64, f64)>> = vec![None; n];
        let mut out = ApproachMetrics::default();
        for (robot, change) in log.events.iter().filter_map(|e| match &e.kind {
            crate::EventKind::Approach { change } => Some((e.robot, change)),
            _ => None,
        }) {
            if matches!(change, ApproachEvent::MpcStale { .. }) {
                out.fallback_switches += 1;
            }
            let (Some(id), Some((d, t, navigated))) = (robot, stretch(change)) else {
                continue;
            };
            out.approaches += 1;
            if let Some(n) = navigated {
                let missed = (n.min(MPC_LAST_STRETCH_M) - d).max(0.0);
                out.mpc_missed_max_m = Some(out.mpc_missed_max_m.map_or(missed, |m| m.max(missed)));
            }
            if let Some(w) = worst.get_mut(id) {
                *w = Some(w.map_or((d, t), |(wd, wt)| (wd.min(d), wt.min(t))));
            }
        }
        let mut d: Vec<f64> = worst.iter().flatten().map(|w| w.0).collect();
        let mut t: Vec<f64> = worst.iter().flatten().map(|w| w.1).collect();
        out.mpc_distance_min_m = d.iter().copied().reduce(f64::min);
        out.mpc_time_min_s = t.iter().copied().reduce(f64::min);
        out.mpc_distance_median_m = median(&mut d);
        out.mpc_time_median_s = median(&mut t);

        let shape: Vec<Vec2> = log
            .header
            .object_shape
            .iter()
            .map(|p| Vec2::new(p[0], p[1]))
            .collect();
        let outline = Polygon::new(shape).ok();
        let r = log.header.robot_radius;
        for s in &log.samples {
            let object = Pose2::new(s.object[0], s.object[1], s.object[2]);
            for (i, a) in s.robots.iter().enumerate() {
                if a.mode != crate::RobotMode::Mode(control::robot::Mode::Navigate) {
                    continue;
                }
                let p = Vec2::new(a.pose[0], a.pose[1]);
                if let Some(o) = &outline {
                    let gap = o.signed_distance(object.inverse_transform_point(p)) - r;
                    out.min_object_clearance_m =
                        Some(out.min_object_clearance_m.map_or(gap, |m| m.min(gap)));
                }
                for (j, b) in s.robots.iter().enumerate() {
                    if j == i || b.mode.is_lost() {
                        continue;
                    }
                    let gap = (Vec2::new(b.pose[0], b.pose[1]) - p).norm() - 2.0 * r;
                    out.min_teammate_clearance_m =
                        Some(out.min_teammate_clearance_m.map_or(gap, |m| m.min(gap)));
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stretch_is_read_from_the_switch_to_the_cautious_approach() {
        let switch = |mpc_distance: f64, navigated: f64| ApproachEvent::SwitchedToCautious {
            distance: 0.004,
            heading: 0.002,
            mpc_distance,
            mpc_time: 2.1,
            navigated,
        };
        assert_eq!(
            stretch(&switch(0.352, 0.805)),
            Some((0.352, 2.1, Some(0.805)))
        );
        assert_eq!(stretch(&switch(0.352, f64::NAN)), Some((0.352, 2.1, None)));
        assert_eq!(stretch(&switch(f64::NAN, 0.805)), None);
        assert_eq!(stretch(&ApproachEvent::MpcEngaged), None);
    }

    #[test]
    fn median_of_even_and_odd() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&mut []), None);
    }
}
