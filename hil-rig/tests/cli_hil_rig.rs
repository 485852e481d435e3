//! `cotransport-hil-rig` from the command line: loopback mode runs, a missing interface is a
//! clear error.

use std::process::Command;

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

/// A duration the loop cannot run for (`--seconds nan` once exited 0 after one step) is a usage
/// error (status 2) naming the option, for every such value.
#[test]
fn seconds_that_are_no_duration_are_a_usage_error() {
    let rig = env!("CARGO_BIN_EXE_cotransport-hil-rig");
    for bad in [
        "nan", "NaN", "0", "-0", "-1", "inf", "-inf", "1e-400", "soon",
    ] {
        let out = Command::new(rig)
            .args(["--loopback", "--priority", "0"])
            .arg(format!("--seconds={bad}"))
            .env("RUST_LOG", "off")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--seconds {bad}: {err}");
        assert!(err.contains("--seconds"), "--seconds {bad}: {err}");
        assert!(out.stdout.is_empty(), "--seconds {bad} ran");
    }
    let out = Command::new(rig)
        .args(["--loopback", "--priority", "0", "--start", "0,nan,0"])
        .env("RUST_LOG", "off")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}
