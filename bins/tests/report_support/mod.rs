//! Synthetic run logs for the report and metrics tests: a rectangle pushed along a square by four
//! robots, with every quantity chosen so the expected figures are known in closed form.

#![allow(dead_code)] // Each test file uses a different part of this helper.

use control::robot::Mode;
use runlog::{
    Event, EventKind, RUNLOG_VERSION, RobotMode, RobotSample, RunHeader, RunLog, RunOutcome, Sample,
};

/// Sample period of the synthetic logs, s.
pub const DT: f64 = 0.01;

/// A header for `robots` robots: a 0.6 m × 0.4 m rectangle, a square path of side 0.375 m
/// (1.5 m total, like rect-square).
pub fn header(robots: usize) -> RunHeader {
    let side = 0.375;
    let corners = [
        [1.0, 1.0],
        [1.0 + side, 1.0],
        [1.0 + side, 1.0 + side],
        [1.0, 1.0 + side],
        [1.0, 1.0],
    ];
    let mut path = Vec::new();
    for w in corners.windows(2) {
        for k in 0..50 {
            let a = k as f64 / 50.0;
            path.push([
                w[0][0] + a * (w[1][0] - w[0][0]),
                w[0][1] + a * (w[1][1] - w[0][1]),
                0.0,
            ]);
        }
    }
    path.push([1.0, 1.0, 0.0]);
    RunHeader {
        version: RUNLOG_VERSION,
        scenario: "rect-square".into(),
        seed: 7,
        organizer: "force".into(),
        object_shape: vec![[-0.3, -0.2], [0.3, -0.2], [0.3, 0.2], [-0.3, 0.2]],
        path,
        lab: [[0.0, 0.0], [4.0, 3.0]],
        robot_radius: 0.135,
        sensor_length: 0.05,
        max_force: 5.0,
        robots,
        sample_period: DT,
        object_friction_force: None,
        provenance: None,
    }
}

/// The robots' modes the fixtures use, written short.
pub const IDLE: RobotMode = RobotMode::Mode(Mode::Idle);
/// See [`IDLE`].
pub const APPROACH: RobotMode = RobotMode::Mode(Mode::Approach);
/// See [`IDLE`].
pub const CONTACT: RobotMode = RobotMode::Mode(Mode::Contact);
/// See [`IDLE`].
pub const PUSH: RobotMode = RobotMode::Mode(Mode::Push);
/// See [`IDLE`].
pub const REORGANIZE: RobotMode = RobotMode::Mode(Mode::Reorganize);

/// A robot sample with everything zero but the pose and mode.
pub fn robot(pose: [f64; 3], mode: RobotMode) -> RobotSample {
    RobotSample {
        pose,
        mode,
        f_des: 0.0,
        f_meas: 0.0,
        orientation_error: 0.0,
        lateral_error: 0.0,
    }
}

/// A log of `n` samples with `robots` robots idle at fixed places and the object at rest at the
/// path's start; tests then overwrite the fields they examine.
pub fn blank_log(n: usize, robots: usize) -> RunLog {
    let samples = (0..n)
        .map(|i| Sample {
            t: i as f64 * DT,
            object: [1.0, 1.0, 0.0],
            reference: [1.0, 1.0, 0.0],
            path_error: 0.0,
            progress: 0.0,
            wrench: [0.0; 3],
            robots: (0..robots)
                .map(|r| robot([0.4, 0.4 + 0.4 * r as f64, 0.0], IDLE))
                .collect(),
            load_estimate: None,
        })
        .collect();
    RunLog {
        header: header(robots),
        samples,
        events: Vec::new(),
        outcome: RunOutcome {
            success: true,
            completion_time: Some((n.max(1) - 1) as f64 * DT),
            reason: "completed".into(),
            end: runlog::RunEnd::Completed,
            end_time: (n.max(1) - 1) as f64 * DT,
            wall_time: 0.5,
        },
    }
}

/// A whole plausible run: the object goes once around the square in `n` samples, the four robots
/// approach for the first 10 % and push behind it afterwards, with a sinusoidal force and a small
/// path error; two reorganizations and one safety event.
pub fn square_run(n: usize) -> RunLog {
    let mut log = blank_log(n, 4);
    let path = log.header.path.clone();
    for (i, s) in log.samples.iter_mut().enumerate() {
        let a = i as f64 / (n - 1) as f64;
        let p = path[((a * (path.len() - 1) as f64).round() as usize).min(path.len() - 1)];
        let wobble = 0.01 * (6.0 * std::f64::consts::PI * a).sin();
        s.object = [p[0] + wobble, p[1] - wobble, 0.02 * wobble];
        s.reference = p;
        s.path_error = wobble.abs() * std::f64::consts::SQRT_2;
        s.progress = a;
        let pushing = a > 0.1;
        for (r, rs) in s.robots.iter_mut().enumerate() {
            let angle = std::f64::consts::FRAC_PI_2 * r as f64;
            let (sn, c) = angle.sin_cos();
            let d = 0.45;
            rs.pose = [s.object[0] - c * d, s.object[1] - sn * d, angle];
            rs.mode = if pushing { PUSH } else { APPROACH };
            rs.f_des = if pushing { 2.0 + 0.5 * r as f64 } else { 0.0 };
            rs.f_meas = rs.f_des
                + if pushing {
                    0.4 * (s.t * 40.0).sin()
                } else {
                    -0.05
                };
            rs.orientation_error = if pushing {
                0.002 * (s.t * 3.0).sin()
            } else {
                0.0
            };
            rs.lateral_error = if pushing {
                0.003 * (s.t * 2.0).cos()
            } else {
                0.0
            };
        }
    }
    let end = log.outcome.end_time;
    log.events = vec![
        Event {
            t: 0.3 * end,
            robot: None,
            kind: EventKind::Formation {
                digest: 1,
                positions: vec![0.1, 0.35, 0.6, 0.85],
                reported_by: None,
            },
        },
        Event {
            t: 0.6 * end,
            robot: None,
            kind: EventKind::Formation {
                digest: 2,
                positions: vec![0.15, 0.4, 0.65, 0.9],
                reported_by: None,
            },
        },
        Event {
            t: 0.7 * end,
            robot: Some(2),
            kind: EventKind::Safety {
                source: 2,
                reason: safety::StandstillReason::External(safety::ExternalSource::Operator),
            },
        },
    ];
    // In time order, as every run writes them (a log out of order is refused).
    log.events.insert(
        0,
        Event {
            t: 0.1 * end,
            robot: Some(1),
            // Free words in an event are escaped, so a "</script>" in them cannot break the page.
            kind: EventKind::Info {
                about: runlog::InfoSource::Organizer,
                error: "touched </script><b>x</b>".into(),
            },
        },
    );
    log
}
