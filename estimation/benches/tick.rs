//! One 100 Hz estimation tick: load-cell sample (tare done) → moving average → contact detection,
//! a tracking frame into both pose filters, prediction to now, and path progress on a 64-pose
//! path. Run: `cargo bench -p estimation --bench tick`.

use criterion::{Criterion, black_box, criterion_group, criterion_main};
use estimation::*;
use geometry::Pose2;
use hal::{ForceSample, Time, TrackingSample};

fn tick(c: &mut Criterion) {
    let mut force = ForceEstimator::new(ForceFilterConfig::default()).unwrap();
    force.set_tare_offset(0.3);
    let mut contact = ContactDetector::new(ContactConfig::default()).unwrap();
    let mut tracking = TrackingEstimator::new(Default::default(), Default::default()).unwrap();
    let poses = (0..64)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 63.0;
            Pose2::new(2.0 + 0.4 * a.cos(), 1.5 + 0.4 * a.sin(), 0.0)
        })
        .collect();
    let path = Path::new(poses, 0.15).unwrap();
    let mut tracker = PathTracker::new(PathTrackerConfig::default()).unwrap();
    let mut k = 0u64;
    c.bench_function(
        "estimation tick (force, contact, 2 pose filters, path progress)",
        |b| {
            b.iter(|| {
                k += 1;
                let now = Time::from_millis(10 * k);
                let mut out = 0.0;
                if let ForceUpdate::Estimate(e) = force.update(&ForceSample::valid(now, 1.3)) {
                    contact.update(e.tared_n);
                    out += e.filtered_n;
                }
                let s = (k as f64 * 1e-4) % 2.0;
                let p = path.pose_at(s);
                tracking.ingest(&TrackingSample {
                    stamp: now,
                    robot: Some(p),
                    object: Some(p),
                });
                if let Some(o) = tracking.object(now) {
                    out += tracker.update(&path, &o.pose).reference.x;
                }
                black_box(out)
            })
        },
    );
}

criterion_group!(benches, tick);
criterion_main!(benches);
