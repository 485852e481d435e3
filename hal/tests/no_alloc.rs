//! Reading the mock HAL (pre-scripted, recording off) allocates nothing, so control tests that
//! count allocations can run on it.

use geometry::Pose2;
use hal::mock::MockHal;
use hal::{Clock, LoadCell, Motors, Time, Tracking};
use std::time::Duration;

testalloc::install!();

#[test]
fn mock_reads_and_commands_do_not_allocate() {
    let mock = MockHal::new();
    let mut hal = mock.hal();
    mock.load_cell.set_generator(|t| t.as_secs_f64());
    for k in 0..500u64 {
        mock.tracking.push_poses(
            Time::from_millis(20 * k),
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(1.0, 0.0, 0.0),
        );
    }
    mock.motors.set_recording(false);
    testalloc::start();
    for _ in 0..1000 {
        mock.clock.advance(Duration::from_millis(10));
        let f = hal.load_cell.read().unwrap();
        let _ = hal.tracking.poll().unwrap();
        hal.motors.set_wheel_speeds([f.force_n; 4]).unwrap();
        let _ = hal.motors.wheel_speeds().unwrap();
        let _ = hal.clock.now();
    }
    assert_eq!(testalloc::stop(), 0);
}
