//! Scheduled sensor faults against the same world without them (same seed): outside its effect a
//! fault changes nothing, inside it does exactly what it says.

use geometry::{Polygon, Pose2};
use hal::{LoadCell, SampleStatus, Time};
use rand::SeedableRng;
use sim::load_cell::SimRng;
use sim::{
    LoadCellFault, LoadCellFaultMode, SensorFaults, SimParams, SimRobot, SimWorld, TimeWindow,
    TrackedBodies, TrackingDropout,
};
use std::sync::{Arc, Mutex};

const ROBOTS: usize = 3;

fn world(seed: u64) -> SimWorld {
    let p = SimParams {
        // Random dropouts off: every missing pose below is the scheduled one.
        tracking_dropout_prob: 0.0,
        ..SimParams::default()
    };
    let robots = [
        Pose2::new(-0.6, 0.0, 0.0),
        Pose2::new(0.6, 0.0, std::f64::consts::PI),
        Pose2::new(0.0, -0.6, std::f64::consts::FRAC_PI_2),
    ];
    SimWorld::new(
        &p,
        &Polygon::rectangle(0.5, 0.4).unwrap(),
        Pose2::identity(),
        &robots[..ROBOTS],
        SimRng::seed_from_u64(seed),
    )
    .unwrap()
}

#[test]
fn a_tracking_dropout_removes_its_bodies_from_exactly_the_frames_captured_in_its_window() {
    let object_window = TimeWindow::from_secs(1.0, 0.5);
    let robot_window = TimeWindow::from_secs(2.0, 0.2);
    let mut clean = world(4);
    let mut faulty = world(4);
    faulty
        .set_sensor_faults(SensorFaults {
            tracking_dropouts: vec![
                TrackingDropout {
                    window: object_window,
                    bodies: TrackedBodies::Object,
                },
                TrackingDropout {
                    window: robot_window,
                    bodies: TrackedBodies::Robots(vec![1]),
                },
            ],
            ..Default::default()
        })
        .unwrap();
    let (mut frames, mut object_missing, mut robot_missing) = (0, 0, 0);
    let mut last_seq = 0;
    while clean.now() < Time::from_millis(3000) {
        clean.step();
        faulty.step();
        let (c, f) = (clean.tracking_frame(), faulty.tracking_frame());
        if c.seq == last_seq {
            continue;
        }
        last_seq = c.seq;
        frames += 1;
        assert_eq!((c.seq, c.stamp, c.delivered), (f.seq, f.stamp, f.delivered));
        let in_object = object_window.contains(c.stamp);
        let in_robot = robot_window.contains(c.stamp);
        assert_eq!(f.object, if in_object { None } else { c.object });
        assert!(c.object.is_some());
        object_missing += usize::from(in_object);
        for i in 0..ROBOTS {
            let gone = in_robot && i == 1;
            assert_eq!(f.robots[i], if gone { None } else { c.robots[i] });
            robot_missing += usize::from(gone);
        }
    }
    assert!(frames > 140, "{frames} frames in 3 s at 50 Hz");
    // 50 Hz captures at 0, 20, 40 … ms: 25 in [1.0, 1.5) s and 10 in [2.0, 2.2) s.
    assert_eq!((object_missing, robot_missing), (25, 10));
}

#[test]
fn all_bodies_drop_out_together() {
    let window = TimeWindow::from_secs(0.5, 0.1);
    let mut w = world(1);
    w.set_sensor_faults(SensorFaults {
        tracking_dropouts: vec![TrackingDropout {
            window,
            bodies: TrackedBodies::All,
        }],
        ..Default::default()
    })
    .unwrap();
    let mut empty = 0;
    let mut last_seq = 0;
    while w.now() < Time::from_millis(1000) {
        w.step();
        let f = w.tracking_frame();
        if f.seq != last_seq {
            last_seq = f.seq;
            let none = f.object.is_none() && f.robots.iter().all(Option::is_none);
            let some = f.object.is_some() && f.robots.iter().all(Option::is_some);
            assert!(if window.contains(f.stamp) { none } else { some });
            empty += usize::from(none);
        }
    }
    assert_eq!(empty, 5);
}

#[test]
fn load_cell_faults_stick_read_nan_or_add_their_offset_from_their_start() {
    let stuck_from = Time::from_millis(1000);
    let nan_from = Time::from_millis(500);
    let offset_from = Time::from_millis(300);
    let mut clean = world(9);
    let mut faulty = world(9);
    faulty
        .set_sensor_faults(SensorFaults {
            load_cell_faults: vec![
                LoadCellFault {
                    robot: 0,
                    from: stuck_from,
                    mode: LoadCellFaultMode::Stuck,
                },
                LoadCellFault {
                    robot: 1,
                    from: nan_from,
                    mode: LoadCellFaultMode::NotANumber,
                },
                LoadCellFault {
                    robot: 2,
                    from: offset_from,
                    mode: LoadCellFaultMode::Offset { offset_n: 1.5 },
                },
            ],
            ..Default::default()
        })
        .unwrap();
    let mut last_healthy_0 = None;
    let mut stuck_conversions = 0;
    let mut last_stamp = None;
    while clean.now() < Time::from_millis(2000) {
        clean.step();
        faulty.step();
        let c: Vec<_> = (0..ROBOTS)
            .map(|i| clean.load_cell(i).unwrap().unwrap())
            .collect();
        let f: Vec<_> = (0..ROBOTS)
            .map(|i| faulty.load_cell(i).unwrap().unwrap())
            .collect();
        let t = c[0].stamp;
        assert!(f.iter().zip(&c).all(|(f, c)| f.stamp == c.stamp));
        if last_stamp == Some(t) {
            continue; // between conversions the last one holds
        }
        last_stamp = Some(t);
        if t < stuck_from {
            assert_eq!(f[0].force_n, c[0].force_n);
            last_healthy_0 = Some(c[0].force_n);
        } else {
            assert_eq!(Some(f[0].force_n), last_healthy_0, "stuck at {t}");
            assert_ne!(c[0].force_n, f[0].force_n, "a healthy cell moved on at {t}");
            stuck_conversions += 1;
        }
        if t < nan_from {
            assert_eq!(f[1].force_n, c[1].force_n);
        } else {
            assert!(f[1].force_n.is_nan());
        }
        let added = f[2].force_n - c[2].force_n;
        let expected = if t < offset_from { 0.0 } else { 1.5 };
        assert!((added - expected).abs() < 1e-12, "offset {added} at {t}");
    }
    // 100 Hz conversions at 1.00, 1.01 … 2.00 s.
    assert_eq!(stuck_conversions, 101);
}

#[test]
fn a_stuck_cell_still_delivers_fresh_samples_through_the_hal() {
    let mut w = world(2);
    w.set_sensor_faults(SensorFaults {
        load_cell_faults: vec![LoadCellFault {
            robot: 0,
            from: Time::ZERO,
            mode: LoadCellFaultMode::Stuck,
        }],
        ..Default::default()
    })
    .unwrap();
    let shared = Arc::new(Mutex::new(w));
    let mut robot = SimRobot::new(&shared, 0).unwrap();
    let mut readings = Vec::new();
    for _ in 0..50 {
        for _ in 0..10 {
            sim::hal_backend::lock(&shared).step();
        }
        readings.push(robot.read().unwrap());
    }
    // Valid and advancing, so the robot's estimator sees one reading repeated, not one sample.
    assert!(readings.iter().all(|s| s.status == SampleStatus::Valid));
    assert!(readings.windows(2).all(|w| w[0].stamp < w[1].stamp));
    assert!(readings.iter().all(|s| s.force_n == readings[0].force_n));
}

#[test]
fn a_healthy_default_cell_never_repeats_a_reading() {
    assert!(SimParams::default().sensor_noise_std_n > 0.0);
    let mut w = world(5);
    let mut previous = [None; ROBOTS];
    let mut conversions = 0;
    while w.now() < Time::from_millis(10_000) {
        w.step();
        for (i, prev) in previous.iter_mut().enumerate() {
            let s = w.load_cell(i).unwrap().unwrap();
            match *prev {
                Some((stamp, force)) if stamp != s.stamp => {
                    assert_ne!(force, s.force_n, "robot {i} repeated at {}", s.stamp);
                    conversions += 1;
                }
                _ => {}
            }
            *prev = Some((s.stamp, s.force_n));
        }
    }
    assert!(conversions >= ROBOTS * 999);
}

#[test]
fn faults_for_robots_the_world_lacks_are_refused() {
    let mut w = world(1);
    let err = w
        .set_sensor_faults(SensorFaults {
            load_cell_faults: vec![LoadCellFault {
                robot: ROBOTS,
                from: Time::ZERO,
                mode: LoadCellFaultMode::Stuck,
            }],
            ..Default::default()
        })
        .unwrap_err();
    assert!(err.to_string().contains("out of range"), "{err}");
}
