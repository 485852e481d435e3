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
