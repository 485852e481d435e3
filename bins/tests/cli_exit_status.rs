//! One rule for exit statuses (docs/cli.md, *Exit status*): 0 success, 1 an error of input or
//! of the run, 2 a usage error (clap), 130 a run ended by SIGINT/SIGTERM; and options that
//! cannot work are refused before anything runs.

mod cli_support;

use cli_support::{cotransport, stderr};
use std::time::{Duration, Instant};

#[test]
fn usage_errors_exit_2_and_input_errors_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["check"][..],
        &["run", "--seed", "abc"],
        &["no-such-command"],
        &["rt-report", "--rate"],
    ] {
        let o = cotransport(dir.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
    let o = cotransport(dir.path(), &["check", "no-such-file.toml"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let o = cotransport(dir.path(), &["check", "rect-square"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn rt_report_refuses_unbounded_durations_and_rates_at_once() {
    let dir = tempfile::tempdir().unwrap();
    for (args, word) in [
        (&["rt-report", "--seconds", "1e7"][..], "--seconds"),
        (&["rt-report", "--seconds", "inf"], "--seconds"),
        (&["rt-report", "--seconds", "0"], "--seconds"),
        (&["rt-report", "--rate", "1e9", "--seconds", "1"], "rate"),
        (&["rt-report", "--rate", "nan", "--seconds", "1"], "rate"),
    ] {
        let t0 = Instant::now();
        let o = cotransport(dir.path(), args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(word), "{args:?}: {}", stderr(&o));
        // Refused before measuring (the probe alone would take 2 s).
        assert!(t0.elapsed() < Duration::from_secs(2), "{args:?} ran");
    }
}
