//! The paper's four experiments (docs/architecture.md §7) as acceptance tests, each on the
//! scenario file exactly as it is in `scenarios/`: the transport completes with the object's
//! path error below 4 cm at most and 1.5 cm in the median, no robot is ever asked for more than
//! f̄, and on the L-shape along the circle every one of ten seeds succeeds with the robots'
//! orientation error below 1° 95 % of the time in Push.
//!
//! The bounds are the worst of the paper's figures (it reports 2.9–4.0 cm max and 0.8–1.5 cm
//! median). Each test prints its figures:
//! `cargo test -p cotransport-tests --test paper_experiments -- --nocapture`.

use cotransport_tests::{full, organizer, simulate_run};
use runlog::RunLog;
use runlog::metrics::Metrics;

/// Path error bounds, m.
const MAX_PATH_ERROR: f64 = 0.04;
const MEDIAN_PATH_ERROR: f64 = 0.015;
/// Orientation error bound on the 95th percentile in Push, degrees.
const ORIENTATION_P95_DEG: f64 = 1.0;

/// One line of figures for the test output and failure messages.
fn figures(name: &str, seed: u64, log: &RunLog, m: &Metrics) -> String {
    let f_des = m
        .robots
        .iter()
        .map(|r| r.max_desired_force_n)
        .fold(0.0, f64::max);
    let p95 = m
        .robots
        .iter()
        .map(|r| r.orientation_error_p95_deg)
        .fold(0.0, f64::max);
    format!(
        "{name} seed {seed}: {} ({}) at {:.1} s; path error max {:.2} cm, median {:.2} cm; \
         max f_des {f_des:.2} N of f̄ = {} N; orientation p95 (worst robot) {p95:.3}°; \
         {} reorganizations, {} safety events",
        if m.success { "success" } else { "FAILURE" },
        log.outcome.reason,
        log.outcome.end_time,
        100.0 * m.path_error_max_m,
        100.0 * m.path_error_median_m,
        log.header.max_force,
        m.reorganizations,
        m.safety_events,
    )
}

/// The failed criteria of a run, empty when it meets the transport criteria.
fn transport_failures(log: &RunLog, m: &Metrics) -> Vec<String> {
    let mut failed = Vec::new();
    if !m.success {
        failed.push(format!("did not complete: {}", log.outcome.reason));
    }
    if m.path_error_max_m >= MAX_PATH_ERROR {
        failed.push(format!(
            "path error max {:.2} cm ≥ {:.1} cm",
            100.0 * m.path_error_max_m,
            100.0 * MAX_PATH_ERROR
        ));
    }
    if m.path_error_median_m >= MEDIAN_PATH_ERROR {
        failed.push(format!(
            "path error median {:.2} cm ≥ {:.1} cm",
            100.0 * m.path_error_median_m,
            100.0 * MEDIAN_PATH_ERROR
        ));
    }
    // Every sample, not only the metric's maximum, so a bad metric cannot hide a violation.
    let f_bar = log.header.max_force;
    if let Some((t, id, f)) = log
        .samples
        .iter()
        .flat_map(|s| {
            s.robots
                .iter()
                .enumerate()
                .map(move |(i, r)| (s.t, i, r.f_des))
        })
        .find(|&(_, _, f)| f > f_bar)
    {
        failed.push(format!(
            "robot {id} asked for {f:.3} N > f̄ = {f_bar} N at t = {t:.2} s"
        ));
    }
    failed
}

fn orientation_failures(m: &Metrics) -> Vec<String> {
    m.robots
        .iter()
        .filter(|r| r.orientation_error_p95_deg >= ORIENTATION_P95_DEG)
        .map(|r| {
            format!(
                "robot {} orientation error p95 {:.3}° ≥ {ORIENTATION_P95_DEG}°",
                r.id, r.orientation_error_p95_deg
            )
        })
        .collect()
}

/// Runs a scenario with its own seed and the force-based organizer and checks the transport.
fn experiment(name: &str) {
    let s = full(name);
    let log = simulate_run(&s, s.seed, organizer("force")).unwrap();
    let m = Metrics::from_log(&log).unwrap();
    let line = figures(name, s.seed, &log, &m);
    eprintln!("{line}");
    let failed = transport_failures(&log, &m);
    assert!(failed.is_empty(), "{line}\n  {}", failed.join("\n  "));
}

#[test]
fn rect_square() {
    experiment("rect-square");
}

#[test]
fn plus_sine() {
    experiment("plus-sine");
}

#[test]
fn t_edgy() {
    experiment("t-edgy");
}

/// The paper ran the L-shape ten times; all ten succeeded, orientation error p95 < 0.75°. (The
/// scenario's own seed, 1, is one of the ten.)
#[test]
fn l_circle_ten_seeds() {
    let s = full("l-circle");
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let seeds: Vec<u64> = (1..=10).collect();
    // Each run is single-threaded; spread the seeds over the cores.
    let results: Vec<(u64, RunLog)> = std::thread::scope(|scope| {
        let handles: Vec<_> = seeds
            .chunks(seeds.len().div_ceil(threads))
            .map(|chunk| {
                let s = &s;
                scope.spawn(move || {
                    chunk
                        .iter()
                        .map(|&seed| (seed, simulate_run(s, seed, organizer("force")).unwrap()))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a run panicked"))
            .collect()
    });
    assert_eq!(results.len(), 10);
    let mut report = Vec::new();
    let mut successes = 0;
    for (seed, log) in &results {
        let m = Metrics::from_log(log).unwrap();
        let line = figures("l-circle", *seed, log, &m);
        eprintln!("{line}");
        let mut failed = transport_failures(log, &m);
        failed.extend(orientation_failures(&m));
        if m.success {
            successes += 1;
        }
        if !failed.is_empty() {
            report.push(format!("{line}\n    {}", failed.join("\n    ")));
        }
    }
    assert!(
        report.is_empty(),
        "{successes} of 10 seeds succeeded; failing:\n  {}",
        report.join("\n  ")
    );
}
