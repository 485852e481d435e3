//! The sim HAL backend in lockstep: a controller written against the hal traits only, the load
//! cell's rate/offset/noise, the tracking system's rate/latency/noise/dropouts, determinism.

use geometry::{Polygon, Pose2};
use hal::{Clock, LoadCell, Motors, SampleStatus, Time, Tracking};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim::{MecanumGeometry, SharedWorld, SimParams, SimRobot, SimWorld, hal_backend::lock};
use std::sync::{Arc, Mutex};

fn heavy_world(p: &SimParams, robot: Pose2, seed: u64) -> SharedWorld {
    let heavy = SimParams {
        areal_density_kg_m2: 1000.0,
        grid_spacing_m: 0.1,
        ..p.clone()
    };
    let w = SimWorld::new(
        &heavy,
        &Polygon::rectangle(1.0, 1.0).unwrap(),
        Pose2::identity(),
        &[robot],
        ChaCha8Rng::seed_from_u64(seed),
    )
    .unwrap();
    Arc::new(Mutex::new(w))
}

fn geometry(p: &SimParams) -> MecanumGeometry {
    MecanumGeometry {
        wheel_radius: p.wheel_radius_m,
        half_wheelbase: p.half_wheelbase_m,
        half_track: p.half_track_m,
    }
}

/// Steps the world at 1 kHz and calls `control` every 10 ms, like the in-process runtime.
fn lockstep(world: &SharedWorld, seconds: f64, mut control: impl FnMut(Time)) {
    let end = lock(world).now() + std::time::Duration::from_secs_f64(seconds);
    let mut next = lock(world).now();
    while lock(world).now() < end {
        let now = lock(world).now();
        if now >= next {
            control(now);
            next += std::time::Duration::from_millis(10);
        }
        lock(world).step();
    }
}

#[test]
fn a_p_force_loop_through_the_hal_reads_back_its_setpoint_within_noise() {
    let p = SimParams::default(); // with offset and noise
    let start = Pose2::new(-0.5 - p.sensor_reach_m() - 0.01, 0.0, 0.0);
    let world = heavy_world(&p, start, 7);
    let mut hal = SimRobot::new(&world, 0).unwrap();
    let g = geometry(&p);
    // Tare: average the unloaded readings first (the robot is not in contact yet).
    let mut tare = Vec::new();
    lockstep(&world, 0.5, |_| {
        let s = hal.read().unwrap();
        if s.status == SampleStatus::Valid {
            tare.push(s.force_n);
        }
    });
    let offset = tare.iter().sum::<f64>() / tare.len() as f64;
    assert!(
        (offset - p.sensor_offset_n).abs()
            < 4.0 * p.sensor_noise_std_n / (tare.len() as f64).sqrt()
    );
    let f_des = 2.5;
    let mut readings = Vec::new();
    lockstep(&world, 4.0, |now| {
        let s = hal.read().unwrap();
        assert!(s.is_usable());
        let f = s.force_n - offset;
        let v = (0.03 * (f_des - f)).clamp(-0.1, 0.1);
        hal.set_wheel_speeds(g.inverse([v, 0.0, 0.0])).unwrap();
        if now > Time::from_secs_f64(3.0) {
            readings.push(f);
        }
    });
    let n = readings.len() as f64;
    let mean = readings.iter().sum::<f64>() / n;
    let std = (readings.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(
        (mean - f_des).abs() < 3.0 * p.sensor_noise_std_n,
        "mean reading {mean}"
    );
    assert!(std < 3.0 * p.sensor_noise_std_n, "reading spread {std}");
    let true_force = lock(&world).plant().robot(0).unwrap().sensor_force_n;
    assert!((true_force - f_des).abs() < 0.1, "true force {true_force}");
    hal.stop().unwrap();
    assert!(hal.set_wheel_speeds([f64::NAN, 0.0, 0.0, 0.0]).is_err());
}

#[test]
fn load_cell_converts_at_100_hz_with_offset_and_noise() {
    let p = SimParams::default();
    let world = heavy_world(&p, Pose2::new(-2.0, 0.0, 0.0), 1);
    let mut hal = SimRobot::new(&world, 0).unwrap();
    let mut values = Vec::new();
    let mut stamps = Vec::new();
    for _ in 0..5000 {
        lock(&world).step();
        let s = hal.read().unwrap();
        if s.status == SampleStatus::Valid {
            values.push(s.force_n);
            stamps.push(s.stamp);
        }
    }
    assert_eq!(values.len(), 501, "t = 0, 10 ms, …, 5 s");
    assert!(
        stamps
            .windows(2)
            .all(|w| w[1] - w[0] == std::time::Duration::from_millis(10))
    );
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let std = (values.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!((mean - p.sensor_offset_n).abs() < 4.0 * p.sensor_noise_std_n / n.sqrt());
    assert!(
        (std / p.sensor_noise_std_n - 1.0).abs() < 0.15,
        "noise std {std}"
    );
}

#[test]
fn tracking_delivers_50_hz_frames_with_latency_noise_and_dropouts() {
    let p = SimParams {
        tracking_dropout_prob: 0.05,
        ..SimParams::default()
    };
    let robot = Pose2::new(-2.0, 0.3, 0.4);
    let world = heavy_world(&p, robot, 3);
    let mut hal = SimRobot::new(&world, 0).unwrap();
    let (mut frames, mut dropped) = (0usize, 0usize);
    let mut last_stamp = None;
    let (mut ex, mut eth) = (Vec::new(), Vec::new());
    for _ in 0..20_000 {
        lock(&world).step();
        if let Some(f) = hal.poll().unwrap() {
            frames += 1;
            let latency = hal.now() - f.stamp;
            assert!(
                latency >= std::time::Duration::from_millis(10)
                    && latency <= std::time::Duration::from_millis(21),
                "latency {latency:?}"
            );
            if let Some(prev) = last_stamp {
                assert!(f.stamp > prev, "frames arrive in capture order");
            }
            last_stamp = Some(f.stamp);
            match f.robot {
                Some(r) => {
                    ex.push(r.x - robot.x);
                    eth.push(r.theta - robot.theta);
                }
                None => dropped += 1,
            }
        }
    }
    // 20 s at 50 Hz; a frame may be superseded before it is polled only if polling were slower.
    assert!((995..=1000).contains(&frames), "{frames} frames");
    let rate = dropped as f64 / frames as f64;
    assert!((rate - 0.05).abs() < 0.02, "dropout rate {rate}");
    let std = |v: &[f64]| (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt();
    assert!((std(&ex) / p.tracking_pos_noise_m - 1.0).abs() < 0.15);
    assert!((std(&eth) / p.tracking_angle_noise_rad - 1.0).abs() < 0.15);
    assert!(hal.poll().unwrap().is_none(), "no new frame without a step");
}

#[test]
fn same_seed_same_run_different_seed_different_noise() {
    let p = SimParams::default();
    let run = |seed: u64| {
        let start = Pose2::new(-0.5 - p.sensor_reach_m() - 0.01, 0.0, 0.0);
        let world = heavy_world(&p, start, seed);
        let mut hal = SimRobot::new(&world, 0).unwrap();
        let g = geometry(&p);
        let mut trace = Vec::new();
        lockstep(&world, 1.0, |_| {
            let f = hal.read().unwrap().force_n;
            hal.set_wheel_speeds(g.inverse([0.02 * (2.0 - f), 0.0, 0.0]))
                .unwrap();
            if let Some(s) = hal.poll().unwrap() {
                trace.push(s.robot.map(|r| r.x));
            }
            trace.push(Some(f));
        });
        trace
    };
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12));
}
