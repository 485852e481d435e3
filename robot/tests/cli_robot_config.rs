//! `cotransport-robot --config robot.toml`: the robot's own file is what the process runs by
//! (its backend, interface and loop options reach the hardware path), a bad file is an error
//! naming the file and the field, and an option the file also says is refused, not merged.
#![cfg(feature = "lcm")]

use std::path::Path;
use std::process::{Command, Output};

const CAN_FILE: &str = r#"
index = 0
scenario = "rect-square"
[hal]
backend = "can"
iface = "udp:127.0.0.1:9"
[mecanum]
wheel_radius = 0.03
lx = 0.07
ly = 0.09
max_wheel_speed = 20.0
[network]
prefix = "PREFIX/"
[realtime]
priority = 0
lock_memory = false
"#;

fn write(dir: &Path, text: &str) -> String {
    let file = dir.join("robot.toml");
    let prefix = format!("CLICFG{}/", std::process::id());
    std::fs::write(&file, text.replace("PREFIX/", &prefix)).unwrap();
    file.to_str().unwrap().to_string()
}

fn robot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cotransport-robot"))
        .args(args)
        .env("RUST_LOG", "off")
        .output()
        .unwrap()
}

fn fails_with(args: &[&str], needle: &str) {
    let out = robot(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert!(err.contains(needle), "{args:?}: no {needle:?} in: {err}");
}

#[test]
fn the_file_is_what_the_robot_runs_by() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), CAN_FILE);
    // The CAN backend over UDP from the file, the real-time loop for the run's --seconds, its
    // jitter report asked for on the command line: all three reach the hardware path.
    let out = robot(&["--config", &file, "--seconds", "0.5", "--rt-report"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("p99"), "the loop's jitter report: {err}");
}

#[test]
fn an_option_the_file_says_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), CAN_FILE);
    fails_with(
        &["--config", &file, "--hal", "rpi"],
        "--hal cannot be combined with --config",
    );
    fails_with(
        &["--config", &file, "--index", "1"],
        "--index cannot be combined",
    );
    fails_with(
        &["--config", &file, "--scenario", "plus-sine"],
        "--scenario cannot be combined",
    );
    // Without --config, the command line still needs its scenario and index.
    fails_with(&["--hal", "can"], "--scenario");
}

#[test]
fn a_bad_file_names_the_file_and_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nowhere.toml");
    fails_with(
        &["--config", missing.to_str().unwrap()],
        "reading the robot file",
    );
    let file = write(dir.path(), &CAN_FILE.replace("lx = 0.07\n", ""));
    fails_with(&["--config", &file], "missing field `lx`");
    let file = write(
        dir.path(),
        &CAN_FILE.replace("iface = \"udp:127.0.0.1:9\"\n", ""),
    );
    fails_with(&["--config", &file], "hal.iface");
    let file = write(dir.path(), &format!("{CAN_FILE}\n[extra]\nx = 1\n"));
    fails_with(&["--config", &file], "unknown field `extra`");
}
