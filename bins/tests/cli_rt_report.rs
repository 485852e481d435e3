//! `cotransport rt-report` and `cotransport-hil-rig` from the command line (no timing
//! assertions: the figures belong to the report, not to tests).

use std::process::Command;

#[test]
fn rt_report_prints_the_quantiles_and_overruns() {
    let out = Command::new(env!("CARGO_BIN_EXE_cotransport"))
        .args(["rt-report", "--rate", "500", "--seconds", "0.2", "--load"])
        .args(["--probe-seconds", "0.1"])
        .env("RUST_LOG", "off")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "100 ticks",
        "overruns",
        "p50",
        "p99 ",
        "p99.9",
        "max",
        "SCHED_FIFO",
        "host steal",
        "host probe: a thread spinning 0.1 s",
        "lost its CPU",
    ] {
        assert!(text.contains(needle), "{needle} missing:\n{text}");
    }
    let bad = Command::new(env!("CARGO_BIN_EXE_cotransport"))
        .args(["rt-report", "--rate", "0"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("rate_hz"));
    let bad = Command::new(env!("CARGO_BIN_EXE_cotransport"))
        .args(["rt-report", "--probe-seconds=-1"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--probe-seconds"));
}

#[test]
fn hil_rig_loopback_runs_and_a_missing_interface_is_a_clear_error() {
    let rig = env!("CARGO_BIN_EXE_cotransport-hil-rig");
    let out = Command::new(rig)
        .args(["--loopback", "--seconds", "0.5", "--priority", "0"])
        .env("RUST_LOG", "off")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("loopback: robot in"));
    let out = Command::new(rig)
        .args(["--iface", "nocan-xyz0", "--seconds", "0.1"])
        .env("RUST_LOG", "off")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    // Without feature `can`: rebuild hint; with it: the interface cannot be opened.
    assert!(
        err.contains("feature `can`") || err.contains("nocan-xyz0"),
        "{err}"
    );
    let out = Command::new(rig).output().unwrap();
    assert!(!out.status.success());
}
