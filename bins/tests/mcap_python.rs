//! `run.mcap` read back by an independent reader: Python's `mcap` library (bins/tests/check_mcap.py)
//! checks a run folder's recording against its log.json — channels, schemas, message counts, log
//! times and the JSON channels' values. Skipped, with the reason printed, only when python's
//! `mcap` cannot be imported (`.ci/run` installs it). A hardware recording's run.mcap is checked
//! the same way in tests/report_hardware.rs.

mod cli_support;

use cli_support::{cotransport, python_check, short_variant, stderr, write};

/// Simulated seconds: long enough for formations, contact and pushing.
const SHORT: f64 = 30.0;

#[test]
fn run_mcap_matches_log_json_for_python_mcap() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "short.toml", &short_variant("t-edgy", SHORT));
    let out = dir.path().join("run");
    let o = cotransport(
        dir.path(),
        &[
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let Some(check) = python_check(&out) else {
        return;
    };
    assert!(
        check.status.success(),
        "{}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
}

#[test]
fn report_rebuilds_run_mcap_and_the_checker_catches_a_mismatch() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "short.toml", &short_variant("rect-square", 8.0));
    let out = dir.path().join("run");
    let o = cotransport(
        dir.path(),
        &[
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // `report` writes the recording again from log.json alone.
    std::fs::remove_file(out.join("run.mcap")).unwrap();
    let o = cotransport(dir.path(), &["report", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let Some(check) = python_check(&out) else {
        return;
    };
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    // A log.json with one sample fewer than the recording: the reader must say so.
    let mut log: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("log.json")).unwrap()).unwrap();
    log["samples"].as_array_mut().unwrap().pop();
    std::fs::write(out.join("log.json"), serde_json::to_vec(&log).unwrap()).unwrap();
    let check = python_check(&out).expect("python's mcap was importable a moment ago");
    assert!(!check.status.success(), "a shortened log.json passed");
    assert!(
        String::from_utf8_lossy(&check.stderr).contains("/tf:"),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
}
