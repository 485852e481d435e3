//! A scenario and a seed determine the run: the same metrics and the same log (up to the
//! wall-clock time it took) every time, through the simulation and through the files written.

use cotransport::report::{LOG_FILE, METRICS_FILE, write_run_outputs};
use cotransport_tests::{builtin_names, organizer, short, simulate_run, without_wall_time};
use runlog::metrics::Metrics;
use std::fs;
use std::path::Path;

/// Simulated seconds per run: the organizer has planned and the robots are on their way, a point
/// where every node (noise, network, organizer search, controllers) has been exercised.
const SHORT: f64 = 8.0;

#[test]
fn same_scenario_and_seed_give_the_same_run() {
    for name in builtin_names() {
        let s = short(name, SHORT);
        let a = simulate_run(&s, 3, organizer("force")).unwrap();
        let b = simulate_run(&s, 3, organizer("force")).unwrap();
        assert!(!a.samples.is_empty(), "{name}: no samples");
        assert_eq!(
            Metrics::from_log(&a).unwrap(),
            Metrics::from_log(&b).unwrap(),
            "{name}: metrics differ"
        );
        let (a, b) = (without_wall_time(a), without_wall_time(b));
        // Compared as text too: equal values could still print differently (−0 against 0).
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            serde_json::to_string(&b).unwrap(),
            "{name}: logs differ"
        );
    }
}

#[test]
fn geometric_baseline_is_deterministic_too() {
    let s = short("plus-sine", SHORT);
    let a = simulate_run(&s, 5, organizer("geometric")).unwrap();
    let b = simulate_run(&s, 5, organizer("geometric")).unwrap();
    assert_eq!(without_wall_time(a), without_wall_time(b));
}

#[test]
fn the_seed_matters() {
    // Guards the test above against a seed that is ignored (then every run would agree).
    let s = short("rect-square", SHORT);
    let a = simulate_run(&s, 1, organizer("force")).unwrap();
    let b = simulate_run(&s, 2, organizer("force")).unwrap();
    assert_ne!(without_wall_time(a).samples, without_wall_time(b).samples);
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&fs::read(p).unwrap()).unwrap()
}

#[test]
fn written_outputs_are_identical_twice() {
    let dir = tempfile::tempdir().unwrap();
    let s = short("l-circle", SHORT);
    let mut written = Vec::new();
    for k in 0..2 {
        let out = dir.path().join(format!("run{k}"));
        let log = simulate_run(&s, 7, organizer("force")).unwrap();
        write_run_outputs(&out, &log).unwrap();
        written.push(out);
    }
    assert_eq!(
        fs::read(written[0].join(METRICS_FILE)).unwrap(),
        fs::read(written[1].join(METRICS_FILE)).unwrap(),
        "metrics.json differs"
    );
    let mut logs: Vec<serde_json::Value> =
        written.iter().map(|d| json(&d.join(LOG_FILE))).collect();
    for l in &mut logs {
        l["outcome"]["wall_time"] = serde_json::json!(0.0);
    }
    assert_eq!(logs[0], logs[1], "log.json differs beyond the wall time");
}
