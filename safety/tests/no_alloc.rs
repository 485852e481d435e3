//! The safety check allocates nothing, healthy or tripping.

use geometry::Vec2;
use hal::Time;
use safety::*;

testalloc::install!();

#[test]
fn checks_and_trips_do_not_allocate() {
    let mut m = SafetyMonitor::new(SafetyConfig::default()).unwrap();
    let obj = [Vec2::new(1.0, 1.0), Vec2::new(1.2, 1.1)];
    testalloc::start();
    for k in 0..1000u64 {
        let now = Time::from_millis(10 * k);
        let inp = SafetyInputs {
            robot_tracking: Stamp::At(now),
            object_tracking: Stamp::At(now),
            force_n: Some(if k == 500 { 9.0 } else { 1.0 }),
            robot_position: Some(Vec2::new(2.0, 1.5)),
            object_points: &obj,
            path_error_m: Some(0.01),
            ..SafetyInputs::at(now)
        };
        m.check(&inp);
        if k == 700 {
            m.clear();
        }
    }
    assert_eq!(testalloc::stop(), 0);
    assert!(!m.is_latched());
}
