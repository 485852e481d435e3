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
