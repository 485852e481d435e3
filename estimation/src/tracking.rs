//! Robot and object estimates from one robot's tracking feed.

use crate::error::ConfigError;
use crate::pose_filter::{PoseEstimate, PoseFilter, PoseFilterConfig, PoseRejection};
use geometry::Pose2;
use hal::{Time, TrackingSample};

/// What happened to one body's part of a tracking frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PoseIngest {
    /// Applied to the filter.
    Updated,
    /// The body's markers were not seen in this frame; the filter predicts through.
    Dropout,
    /// The measurement was unusable.
    Rejected(PoseRejection),
}

/// Outcome of one tracking frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingIngest {
    /// The robot's own pose.
    pub robot: PoseIngest,
    /// The object's pose.
    pub object: PoseIngest,
}

/// Filters for the robot's own pose and the object's pose. Allocation-free.
#[derive(Debug, Clone)]
pub struct TrackingEstimator {
    robot: PoseFilter,
    object: PoseFilter,
    last_frame: Option<Time>,
}

impl TrackingEstimator {
    /// Two filters, one config each (the object moves more slowly than the robot).
    pub fn new(robot: PoseFilterConfig, object: PoseFilterConfig) -> Result<Self, ConfigError> {
        Ok(Self {
            robot: PoseFilter::new(robot)?,
            object: PoseFilter::new(object)?,
            last_frame: None,
        })
    }

    fn apply(f: &mut PoseFilter, stamp: Time, p: &Option<Pose2>) -> PoseIngest {
        match p {
            None => PoseIngest::Dropout,
            Some(p) => match f.update(stamp, p) {
                Ok(()) => PoseIngest::Updated,
                Err(r) => {
                    tracing::debug!(%r, "tracking measurement rejected");
                    PoseIngest::Rejected(r)
                }
            },
        }
    }

    /// Feeds one frame.
    pub fn ingest(&mut self, s: &TrackingSample) -> TrackingIngest {
        self.last_frame = Some(self.last_frame.map_or(s.stamp, |t| t.max(s.stamp)));
        TrackingIngest {
            robot: Self::apply(&mut self.robot, s.stamp, &s.robot),
            object: Self::apply(&mut self.object, s.stamp, &s.object),
        }
    }

    /// The robot's estimate predicted to `now`.
    pub fn robot(&self, now: Time) -> Option<PoseEstimate> {
        self.robot.estimate(now)
    }

    /// The object's estimate predicted to `now`.
    pub fn object(&self, now: Time) -> Option<PoseEstimate> {
        self.object.estimate(now)
    }

    /// Measurement stamp of the newest frame received (even one with both bodies dropped out).
    pub fn last_frame(&self) -> Option<Time> {
        self.last_frame
    }

    /// Measurement stamp of the newest applied robot pose.
    pub fn robot_measured_at(&self) -> Option<Time> {
        self.robot.last_measurement()
    }

    /// Measurement stamp of the newest applied object pose.
    pub fn object_measured_at(&self) -> Option<Time> {
        self.object.last_measurement()
    }

    /// Resets both filters.
    pub fn reset(&mut self) {
        self.robot.reset();
        self.object.reset();
        self.last_frame = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hal::Tracking;
    use hal::mock::MockTracking;
    use std::time::Duration;

    #[test]
    fn dropouts_of_one_body_leave_the_other_updating() {
        let clock = hal::ManualClock::default();
        let mut feed = MockTracking::new(clock.clone());
        feed.set_latency(Duration::from_millis(15));
        let mut est = TrackingEstimator::new(Default::default(), Default::default()).unwrap();
        for k in 0..20u64 {
            let t = Time::from_millis(20 * k);
            let x = 0.01 * k as f64;
            if (8..12).contains(&k) {
                feed.push(TrackingSample {
                    stamp: t,
                    robot: Some(Pose2::new(x, 0.0, 0.0)),
                    object: None,
                });
            } else {
                feed.push_poses(t, Pose2::new(x, 0.0, 0.0), Pose2::new(1.0 + x, 0.0, 0.0));
            }
        }
        let mut dropouts = 0;
        for k in 0..40u64 {
            clock.set(Time::from_millis(10 * k));
            if let Some(s) = feed.poll().unwrap() {
                let r = est.ingest(&s);
                assert_eq!(r.robot, PoseIngest::Updated);
                dropouts += usize::from(r.object == PoseIngest::Dropout);
            }
        }
        assert_eq!(dropouts, 4);
        let now = hal::Clock::now(&clock);
        let o = est.object(now).unwrap();
        assert_eq!(o.measured_at, est.object_measured_at().unwrap());
        assert!((o.velocity.vx - 0.5).abs() < 0.02, "{}", o.velocity.vx);
        assert!(est.last_frame().unwrap() <= now);
    }
}
