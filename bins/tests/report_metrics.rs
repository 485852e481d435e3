//! Metrics against closed forms: ramps with known medians, sinusoids with known RMS after the
//! moving average (Dirichlet kernel), nearest-rank percentiles by brute force.

mod report_support;

use control::robot::TransitionReason;
use proptest::prelude::*;
use report_support::{APPROACH, CONTACT, DT, PUSH, REORGANIZE, blank_log, square_run};
use runlog::metrics::{
    Metrics, MetricsError, centred_moving_average, median, moving_average_window,
    percentile_nearest_rank,
};
use std::f64::consts::PI;

fn close(a: f64, b: f64, tol: f64) {
    assert!((a - b).abs() <= tol, "{a} vs {b} (tolerance {tol})");
}

#[test]
fn path_error_ramp_median_and_max_from_first_push() {
    // path_error = i mm; robot 1 starts pushing at sample k, the others never.
    let (n, k) = (1001, 301);
    let mut log = blank_log(n, 4);
    for (i, s) in log.samples.iter_mut().enumerate() {
        s.path_error = i as f64 * 1e-3;
        if i >= k {
            s.robots[1].mode = PUSH;
        }
    }
    let m = Metrics::from_log(&log).unwrap();
    // Samples k..n-1 are a ramp: the median is the mean of its ends.
    close(
        m.path_error_median_m,
        0.5 * (k + n - 1) as f64 * 1e-3,
        1e-12,
    );
    close(m.path_error_max_m, (n - 1) as f64 * 1e-3, 1e-12);
    close(
        m.path_error_median_all_m,
        0.5 * (n - 1) as f64 * 1e-3,
        1e-12,
    );
    close(m.path_error_max_all_m, (n - 1) as f64 * 1e-3, 1e-12);
    close(m.push_start_s.unwrap(), k as f64 * DT, 1e-12);
    close(m.robots[1].push_time_s, (n - k) as f64 * DT, 1e-9);
    assert_eq!(m.robots[0].push_time_s, 0.0);
}

#[test]
fn without_push_the_path_figures_fall_back_to_all_samples() {
    let mut log = blank_log(10, 3);
    for (i, s) in log.samples.iter_mut().enumerate() {
        s.path_error = (10 - i) as f64; // descending: the max is at the start
    }
    let m = Metrics::from_log(&log).unwrap();
    assert_eq!(m.push_start_s, None);
    assert_eq!(m.path_error_max_m, 10.0);
    assert_eq!(m.path_error_median_m, 5.5);
    assert!(
        m.robots
            .iter()
            .all(|r| r.force_rms_n == 0.0 && r.push_time_s == 0.0)
    );
}

/// Log where robot 0 has f_des = 2 N and f_meas = 2 + a·sin(2π t / period), pushing over
/// `push` samples starting at 300, with 300 samples of the same signal either side so the
/// moving average never reaches the ends of the series.
fn sine_force_log(a: f64, period: f64, push: usize) -> runlog::RunLog {
    let n = 600 + push;
    let mut log = blank_log(n, 4);
    for (i, s) in log.samples.iter_mut().enumerate() {
        let r = &mut s.robots[0];
        r.f_des = 2.0;
        r.f_meas = 2.0 + a * (2.0 * PI * s.t / period).sin();
        r.mode = if (300..300 + push).contains(&i) {
            PUSH
        } else {
            CONTACT
        };
    }
    log
}

#[test]
fn force_rms_of_a_slow_sine_is_its_rms_times_the_window_gain() {
    assert_eq!(moving_average_window(DT), 25);
    let (a, period) = (0.8, 2.0);
    // 400 push samples = two whole periods: the sampled mean of sin² is exactly 1/2.
    let m = Metrics::from_log(&sine_force_log(a, period, 400)).unwrap();
    // A centred average of w samples scales a sampled sine of step φ by the Dirichlet kernel.
    let (w, phi) = (25.0, 2.0 * PI * DT / period);
    let gain = (w * phi / 2.0).sin() / (w * (phi / 2.0).sin());
    close(m.robots[0].force_rms_n, a * gain / 2f64.sqrt(), 1e-9);
    assert!(gain < 1.0 && gain > 0.97);
}

#[test]
fn force_rms_of_a_sine_with_the_window_as_period_vanishes() {
    // 25 samples = 250 ms = one period: the moving average cancels it completely.
    let m = Metrics::from_log(&sine_force_log(1.5, 0.25, 500)).unwrap();
    close(m.robots[0].force_rms_n, 0.0, 1e-12);
}

#[test]
fn force_rms_of_a_constant_offset_is_the_offset() {
    let mut log = blank_log(200, 4);
    for s in &mut log.samples {
        for r in &mut s.robots {
            r.mode = PUSH;
            r.f_des = 3.0;
            r.f_meas = 3.3;
        }
    }
    let m = Metrics::from_log(&log).unwrap();
    for r in &m.robots {
        close(r.force_rms_n, 0.3, 1e-12);
        close(r.max_desired_force_n, 3.0, 0.0);
        close(r.max_measured_force_n, 3.3, 0.0);
    }
}

#[test]
fn orientation_and_lateral_percentiles_use_only_push_samples() {
    // 100 Push samples with |errors| 1..=100 (mrad, mm) in shuffled order and alternating sign,
    // 50 non-Push samples with large errors that must not count.
    let mut log = blank_log(150, 3);
    for (i, s) in log.samples.iter_mut().enumerate() {
        let r = &mut s.robots[2];
        if i < 100 {
            let k = ((i * 37) % 100 + 1) as f64; // 37 is coprime to 100: a permutation of 1..=100
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            r.mode = PUSH;
            r.orientation_error = sign * k * 1e-3;
            r.lateral_error = -sign * k * 1e-3;
            r.f_des = 1.0;
        } else {
            r.mode = REORGANIZE;
            r.orientation_error = 1.0;
            r.lateral_error = 1.0;
            r.f_des = 4.5;
        }
    }
    let m = Metrics::from_log(&log).unwrap();
    let r = &m.robots[2];
    // Nearest rank: ⌈0.95 · 100⌉ = 95th smallest = 95 mrad.
    close(r.orientation_error_p95_deg, 0.095_f64.to_degrees(), 1e-12);
    close(r.orientation_error_max_deg, 0.1_f64.to_degrees(), 1e-12);
    close(r.lateral_error_p95_m, 0.095, 1e-12);
    // The desired force maximum is over the whole run, Push or not.
    close(r.max_desired_force_n, 4.5, 0.0);
    close(r.push_time_s, 1.0, 1e-12);
}

#[test]
fn event_counts_outcome_and_robot_list() {
    let log = square_run(500);
    let m = Metrics::from_log(&log).unwrap();
    assert_eq!(m.reorganizations, 2);
    assert_eq!(m.safety_events, 1);
    assert!(m.success);
    assert_eq!(m.completion_time_s, log.outcome.completion_time);
    assert_eq!(
        m.robots.iter().map(|r| r.id).collect::<Vec<_>>(),
        vec![0, 1, 2, 3]
    );
    // The wobble is 1 cm·√2 at most.
    assert!(m.path_error_max_m <= 0.01 * 2f64.sqrt() + 1e-12);
}

#[test]
fn bad_logs_are_errors_not_panics() {
    let empty = blank_log(0, 3);
    assert_eq!(Metrics::from_log(&empty), Err(MetricsError::NoSamples));
    let mut short = blank_log(5, 3);
    short.samples[3].robots.pop();
    assert!(matches!(
        Metrics::from_log(&short),
        Err(MetricsError::RobotCount {
            index: 3,
            found: 2,
            expected: 3,
            ..
        })
    ));
    let mut zero = blank_log(5, 3);
    zero.header.sample_period = 0.0;
    assert_eq!(
        Metrics::from_log(&zero),
        Err(MetricsError::BadSamplePeriod(0.0))
    );
}

#[test]
fn nearest_rank_textbook_examples() {
    // The classic nearest-rank example: 15, 20, 35, 40, 50.
    let v = [40.0, 15.0, 50.0, 35.0, 20.0];
    assert_eq!(percentile_nearest_rank(&v, 5.0), 15.0);
    assert_eq!(percentile_nearest_rank(&v, 30.0), 20.0);
    assert_eq!(percentile_nearest_rank(&v, 40.0), 20.0);
    assert_eq!(percentile_nearest_rank(&v, 50.0), 35.0);
    assert_eq!(percentile_nearest_rank(&v, 100.0), 50.0);
    assert_eq!(percentile_nearest_rank(&[], 95.0), 0.0);
    assert_eq!(median(&v), 35.0);
    assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
}

#[test]
fn moving_average_of_a_line_is_the_line_away_from_the_ends() {
    let v: Vec<f64> = (0..100).map(|i| 3.0 * i as f64 - 7.0).collect();
    let avg = centred_moving_average(&v, 25);
    for i in 12..88 {
        close(avg[i], v[i], 1e-9);
    }
    // At the ends the window is cut: the first value averages samples 0..=12.
    close(avg[0], 3.0 * 6.0 - 7.0, 1e-9);
}

proptest! {
    #[test]
    fn nearest_rank_matches_its_definition(
        v in prop::collection::vec(-1e3f64..1e3, 1..60),
        p in 0.5f64..100.0,
    ) {
        let x = percentile_nearest_rank(&v, p);
        let rank = (p / 100.0 * v.len() as f64).ceil() as usize;
        let at_most = v.iter().filter(|y| **y <= x).count();
        let below = v.iter().filter(|y| **y < x).count();
        prop_assert!(v.contains(&x));
        prop_assert!(at_most >= rank, "{at_most} values ≤ {x}, rank {rank}");
        prop_assert!(below < rank, "{below} values < {x}, rank {rank}");
    }

    #[test]
    fn moving_average_matches_brute_force(
        v in prop::collection::vec(-10f64..10.0, 1..80),
        half in 0usize..15,
    ) {
        let w = 2 * half + 1;
        let avg = centred_moving_average(&v, w);
        for (i, a) in avg.iter().enumerate() {
            let lo = i.saturating_sub(half);
            let hi = (i + half).min(v.len() - 1);
            let brute = v[lo..=hi].iter().sum::<f64>() / (hi - lo + 1) as f64;
            prop_assert!((a - brute).abs() < 1e-9);
        }
    }
}

#[test]
fn set_up_figures_from_the_first_sample_with_the_whole_team_in_push() {
    // Robots 0..3 enter Push at samples 100, 200, 300; from 300 on all push except during
    // samples 500..550 (robot 2 re-approaches): 50 of the 701 samples 300..=1000 are outside.
    let n = 1001;
    let mut log = blank_log(n, 3);
    for (i, s) in log.samples.iter_mut().enumerate() {
        for (id, r) in s.robots.iter_mut().enumerate() {
            r.mode = if i >= 100 * (id + 1) { PUSH } else { APPROACH };
        }
        if (500..550).contains(&i) {
            s.robots[2].mode = APPROACH;
        }
    }
    let m = Metrics::from_log(&log).unwrap();
    close(m.push_start_s.unwrap(), 100.0 * DT, 1e-12);
    close(m.all_push_start_s.unwrap(), 300.0 * DT, 1e-12);
    close(m.outside_push_share.unwrap(), 50.0 / 701.0, 1e-12);
    // Without the whole team ever in Push there is no set-up end.
    let mut never = blank_log(10, 3);
    never.samples[5].robots[0].mode = PUSH;
    let m = Metrics::from_log(&never).unwrap();
    assert_eq!(m.all_push_start_s, None);
    assert_eq!(m.outside_push_share, None);
}

#[test]
fn contact_losses_and_formation_changes_are_counted_from_the_events() {
    use control::robot::Mode;
    use runlog::{Event, EventKind, InfoSource, RobotMode};
    let mut log = blank_log(10, 3);
    let ev = |t: f64, robot, kind| Event { t, robot, kind };
    let formation = |digest, w: f64| EventKind::Formation {
        digest,
        positions: vec![w],
        reported_by: None,
    };
    let mode = |from, to, reason| EventKind::Mode {
        from: Some(RobotMode::Mode(from)),
        to: RobotMode::Mode(to),
        reason: Some(runlog::ModeCause::Transition(reason)),
    };
    log.events = vec![
        ev(0.1, None, formation(0xaa, 0.1)),
        ev(
            0.2,
            Some(0),
            mode(Mode::Contact, Mode::Push, TransitionReason::TeamReady),
        ),
        ev(
            0.3,
            Some(0),
            mode(Mode::Push, Mode::Approach, TransitionReason::ContactLost),
        ),
        ev(0.4, None, formation(0xcc, 0.1)),
        ev(
            0.5,
            Some(1),
            mode(Mode::Contact, Mode::Approach, TransitionReason::ContactLost),
        ),
        ev(0.6, None, formation(0xbb, 0.2)),
        ev(0.7, None, formation(0xaa, 0.1)),
        ev(
            0.8,
            None,
            EventKind::Info {
                about: InfoSource::Organizer,
                error: "contact lost somewhere else".into(),
            },
        ),
    ];
    let m = Metrics::from_log(&log).unwrap();
    assert_eq!(m.contact_losses, 2);
    assert_eq!(m.reorganizations, 4);
    assert_eq!(m.formation_changes, 3);
}
