//! The estimation steps used in the 100 Hz loop allocate nothing after construction.

use estimation::*;
use geometry::Pose2;
use hal::{ForceSample, SampleStatus, Time, TrackingSample};

testalloc::install!();

#[test]
fn steady_state_ticks_do_not_allocate() {
    let mut force = ForceEstimator::new(ForceFilterConfig::default()).unwrap();
    let mut contact = ContactDetector::new(ContactConfig::default()).unwrap();
    let mut tracking = TrackingEstimator::new(Default::default(), Default::default()).unwrap();
    let poses = (0..=40)
        .map(|k| Pose2::new(0.02 * k as f64, 0.01 * k as f64, 0.01 * k as f64))
        .collect();
    let path = Path::new(poses, 0.15).unwrap();
    let mut tracker = PathTracker::new(PathTrackerConfig::default()).unwrap();

    testalloc::start();
    let mut sink = 0.0;
    for k in 0..2000u64 {
        let now = Time::from_millis(10 * k);
        let status = if k % 97 == 0 {
            SampleStatus::Fault
        } else {
            SampleStatus::Valid
        };
        let f = if k % 89 == 0 {
            f64::NAN
        } else {
            0.4 + 0.001 * (k % 7) as f64
        };
        if let ForceUpdate::Estimate(e) = force.update(&ForceSample {
            stamp: now,
            force_n: f,
            status,
        }) {
            contact.update(e.tared_n);
            sink += e.filtered_n;
        }
        if k % 2 == 0 {
            let x = 0.0001 * k as f64;
            let seen = k % 50 != 0;
            let p = Pose2::new(x, 0.5 * x, 0.5 * x);
            tracking.ingest(&TrackingSample {
                stamp: now,
                robot: seen.then_some(p),
                object: seen.then_some(p),
            });
        }
        if let Some(o) = tracking.object(now) {
            let r = tracker.update(&path, &o.pose);
            sink += r.reference.x + path.distance_to_point(o.pose.position());
        }
    }
    let allocated = testalloc::stop();
    assert!(sink.is_finite());
    assert_eq!(allocated, 0, "allocations in the steady-state loop");
}
