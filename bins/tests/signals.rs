//! SIGINT and SIGTERM to `run` and `batch` (docs/cli.md, *Exit status*): the run under way ends
//! at its step, its outputs are written and complete (a log that `report` accepts, with the
//! reason `interrupted`), and the command exits 130. (`launch`: launch_all_or_nothing.rs.)

mod cli_support;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Six times round rect-square's square: minutes of simulated time, seconds of wall time.
const LONG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/scenarios/long-square.toml"
);

const SIGNALS: [(&str, libc::c_int); 2] = [("SIGINT", libc::SIGINT), ("SIGTERM", libc::SIGTERM)];

/// Starts `cotransport ARGS…`, sends `signal` after `after`, and returns its output and how long
/// it took to exit after the signal.
fn interrupted(
    args: &[&str],
    signal: libc::c_int,
    after: Duration,
) -> (std::process::Output, Duration) {
    let child = Command::new(env!("CARGO_BIN_EXE_cotransport"))
        .args(args)
        .env("RUST_LOG", "error")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(after);
    let sent = Instant::now();
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(child.id() as libc::pid_t, signal) };
    let o = child.wait_with_output().unwrap();
    (o, sent.elapsed())
}

/// A run folder holds complete outputs of an interrupted run: `report` rebuilds them from the
/// log (its consistency checks included).
fn assert_complete_and_interrupted(dir: &Path, what: &str) {
    for f in ["metrics.json", "log.json", "report.html"] {
        assert!(
            dir.join(f).is_file(),
            "{what}: {f} missing in {}",
            dir.display()
        );
    }
    let log: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("log.json")).unwrap()).unwrap();
    assert_eq!(log["outcome"]["reason"], "interrupted", "{what}");
    assert_eq!(log["outcome"]["success"], false, "{what}");
    let end = log["outcome"]["end_time"].as_f64().unwrap();
    assert!(end > 0.0 && end < 3000.0, "{what}: ended at {end} s");
    let again = dir.join("again");
    let r = Command::new(env!("CARGO_BIN_EXE_cotransport"))
        .arg("report")
        .arg(dir.join("log.json"))
        .arg("--out")
        .arg(&again)
        .env("RUST_LOG", "error")
        .output()
        .unwrap();
    assert!(
        r.status.success(),
        "{what}: the written log is refused: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert_eq!(
        std::fs::read(again.join("metrics.json")).unwrap(),
        std::fs::read(dir.join("metrics.json")).unwrap(),
        "{what}: the metrics are not those of the written log"
    );
}

#[test]
fn an_interrupted_run_ends_its_step_writes_its_outputs_and_exits_130() {
    for (name, signal) in SIGNALS {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        let (o, took) = interrupted(
            &["run", LONG, "--out", out.to_str().unwrap()],
            signal,
            Duration::from_millis(1500),
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(130), "{name}: {err}");
        assert!(err.contains("interrupted"), "{name}: {err}");
        assert!(
            took < Duration::from_secs(20),
            "{name}: took {took:?} to stop"
        );
        assert_complete_and_interrupted(&out, name);
    }
}

#[test]
fn an_interrupted_batch_writes_the_runs_under_way_and_the_summary_and_exits_130() {
    for (name, signal) in SIGNALS {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("batch");
        let (o, took) = interrupted(
            &[
                "batch",
                LONG,
                "--seeds",
                "3",
                "--jobs",
                "1",
                "--out",
                out.to_str().unwrap(),
            ],
            signal,
            Duration::from_millis(1500),
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(130), "{name}: {err}");
        assert!(err.contains("interrupted"), "{name}: {err}");
        assert!(
            took < Duration::from_secs(20),
            "{name}: took {took:?} to stop"
        );
        // The run under way (seed 1) is complete; the others were never started and are
        // listed as such in the summary.
        assert_complete_and_interrupted(&out.join("long-square-force-seed1"), name);
        assert!(
            !out.join("long-square-force-seed3").exists(),
            "{name}: seed 3 ran"
        );
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        let text = summary.to_string();
        assert!(
            text.contains("not run: the batch was interrupted"),
            "{name}: {text:.400}"
        );
        assert!(out.join("summary.html").is_file(), "{name}");
    }
}
