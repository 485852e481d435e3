//! The robot stack over CAN with the HIL rig on the other end of an in-memory bus:
//! `RobotController` on `CanMotors` + `CanLoadCell` + `CanTracking`, the rig answering wheel
//! commands with encoder, load-cell and pose frames from `SimWorld`. On simulated time, so the
//! run is deterministic.
//!
//! Independent truth: the plant's own state (object pose, true sensor force, wheel commands
//! applied in the plant), not what the robot believes.

use control::robot::{Mode, TransitionReason};
use hil_rig::loopback::{Loopback, LoopbackSetup};

fn setup() -> LoopbackSetup {
    LoopbackSetup::new(scenario::builtin::builtin(scenario::builtin::DEFAULT).unwrap())
}

/// Steps until `mode` or `max_s` of simulated time; returns the transitions seen.
fn run_until(lb: &mut Loopback, mode: Mode, max_s: f64, log: &mut Vec<(Mode, Mode, String)>) {
    let steps = (max_s * 1000.0) as usize;
    for _ in 0..steps {
        if let Some(r) = lb.step().unwrap()
            && let Some(t) = r.transition
        {
            log.push((t.from, t.to, t.reason.to_string()));
            if t.to == mode {
                return;
            }
        }
    }
    panic!("no {mode} within {max_s} s: {log:?}");
}

#[test]
fn approach_contact_and_push_over_can_against_the_simulated_object() {
    let mut lb = Loopback::new(&setup()).unwrap();
    let start = lb.object_pose();
    let mut log = Vec::new();
    run_until(&mut lb, Mode::Approach, 15.0, &mut log);
    assert!(lb.sensor_force_n().abs() < 1e-9, "not touching yet");
    run_until(&mut lb, Mode::Contact, 10.0, &mut log);
    assert!(
        lb.sensor_force_n() > 0.0,
        "contact detected only once the sensor feels it"
    );
    run_until(&mut lb, Mode::Push, 1.0, &mut log);
    let got: Vec<_> = log.iter().map(|(a, b, _)| (*a, *b)).collect();
    assert_eq!(
        got,
        vec![
            (Mode::Idle, Mode::Navigate),
            (Mode::Navigate, Mode::Approach),
            (Mode::Approach, Mode::Contact),
            (Mode::Contact, Mode::Push),
        ]
    );
    assert_eq!(log[3].2, TransitionReason::TeamReady.to_string());

    // Push for 3 s: the object moves along the contact normal, the sensor carries about the
    // commanded force.
    let push_start = lb.object_pose();
    let mut force_sum = 0.0;
    let mut samples = 0.0;
    for k in 0..3000 {
        if let Some(r) = lb.step().unwrap() {
            assert_eq!(r.transition, None, "stays in Push: {:?}", r.transition);
        }
        if k >= 1000 {
            force_sum += lb.sensor_force_n();
            samples += 1.0;
        }
    }
    assert_eq!(lb.ctrl.mode(), Mode::Push);
    let end = lb.object_pose();
    let normal_w = start.rotate(lb.target.normal);
    let moved = (end.position() - push_start.position()).dot(&normal_w);
    assert!(moved > 0.02, "object pushed along the normal: {moved} m");
    let f_des = lb.ctrl.status().f_des;
    let f_mean = force_sum / samples;
    assert!(
        (f_mean - f_des).abs() < 0.5 * f_des,
        "mean sensor force {f_mean} N vs f_des {f_des} N"
    );
    let stats = lb.rig.stats();
    assert!(
        stats.commands > 500 && stats.feedback_sent > 500,
        "{stats:?}"
    );
    assert_eq!(
        (stats.timeouts, stats.ignored_frames, stats.send_errors),
        (0, 0, 0)
    );
    assert_eq!(
        lb.hal.motors.foreign_or_bad_frames(),
        0,
        "the robot understood every frame"
    );
}

#[test]
fn the_loopback_is_deterministic() {
    let run = || {
        let mut lb = Loopback::new(&setup()).unwrap();
        for _ in 0..8000 {
            lb.step().unwrap();
        }
        (lb.object_pose(), lb.ctrl.mode(), lb.rig.stats())
    };
    assert_eq!(run(), run());
}
