//! `cotransport-robot --hal can|rpi` from the command line without hardware (feature `lcm`):
//! every missing piece — feature, interface, peripheral, pin map — is a clear error naming it,
//! never a panic. Passes in every feature combination (without `can`/`rpi` the error is the
//! rebuild hint, with them the missing interface or peripheral).
#![cfg(feature = "lcm")]

use std::process::{Command, Output};

fn robot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cotransport-robot"))
        .args(["--scenario", "rect-square", "--index", "0"])
        .args(["--prefix", &format!("CLIHW{}/", std::process::id())])
        .args(args)
        .env("RUST_LOG", "off")
        .output()
        .unwrap()
}

/// Fails cleanly with a message containing one of `needles`.
fn fails_with(args: &[&str], needles: &[&str]) {
    let out = robot(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert!(
        needles.iter().any(|n| err.contains(n)),
        "{args:?}: none of {needles:?} in: {err}"
    );
}

#[test]
fn can_without_interface_or_feature_is_a_clear_error() {
    fails_with(&["--hal", "can"], &["--hal can needs --iface"]);
    fails_with(
        &["--hal", "can", "--iface", "nocan-xyz0", "--rt-report"],
        &["feature `can`", "nocan-xyz0"],
    );
    fails_with(
        &["--hal", "can", "--iface", "nocan-xyz0", "--tracking", "can"],
        &["feature `can`", "nocan-xyz0"],
    );
}

#[test]
fn rpi_off_a_pi_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let pins = dir.path().join("pins.toml");
    // Every field has a default: an empty map is the map of docs/hal.md.
    std::fs::write(&pins, "").unwrap();
    let pins = pins.to_str().unwrap();
    let on_pi = std::fs::read_to_string("/proc/device-tree/model")
        .is_ok_and(|m| m.contains("Raspberry Pi"));
    if !on_pi {
        fails_with(
            &["--hal", "rpi", "--pins", pins, "--rt-report"],
            &["feature `rpi`", "Raspberry Pi peripherals"],
        );
    }
    let missing = dir.path().join("no-such-pins.toml");
    fails_with(
        &["--hal", "rpi", "--pins", missing.to_str().unwrap()],
        &["feature `rpi`", "no-such-pins.toml"],
    );
    let bad = dir.path().join("bad-pins.toml");
    std::fs::write(&bad, "dir_gpio = [2, 6, 23, 24]\n").unwrap();
    fails_with(
        &["--hal", "rpi", "--pins", bad.to_str().unwrap()],
        &["feature `rpi`", "dir_gpio"],
    );
}

#[test]
fn options_that_do_not_fit_the_hal_are_refused() {
    fails_with(&["--rt-report"], &["--rt-report"]);
    // The event-driven loop of --hal lcm-sim has no priority to set: not silently ignored.
    fails_with(&["--rt-priority", "90"], &["--rt-priority"]);
    fails_with(
        &["--hal", "can", "--iface", "can0", "--rt-priority", "100"],
        &["--rt-priority 100"],
    );
    fails_with(&["--iface", "can0"], &["--iface"]);
    fails_with(&["--hal", "rpi", "--tracking", "can"], &["--tracking can"]);
    fails_with(&["--hal", "nope"], &["nope"]);
    fails_with(
        &["--hal", "can", "--iface", "can0", "--seconds=-1"],
        &["--seconds"],
    );
}
