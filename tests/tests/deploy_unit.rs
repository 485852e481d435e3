//! The robot's systemd unit in the repository (`deploy/cotransport-robot@.service`, docs/deploy.md)
//! parses: `systemd-analyze verify` of an instance reports nothing about it. Skipped, saying
//! so, where `systemd-analyze` is not installed. The unit's binary path is replaced by one that
//! exists (`verify` refuses a missing executable); nothing else is changed.

use std::path::Path;
use std::process::Command;

#[test]
fn the_robot_unit_file_verifies() {
    let unit = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/cotransport-robot@.service");
    let text = std::fs::read_to_string(&unit).unwrap();
    let exec = "ExecStart=/usr/local/bin/cotransport-robot ";
    assert!(text.contains(exec), "the unit starts {exec:?}");
    let Ok(v) = Command::new("systemd-analyze").arg("--version").output() else {
        eprintln!("SKIPPED: systemd-analyze is not installed");
        return;
    };
    assert!(v.status.success());
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("cotransport-robot@.service");
    let true_bin = ["/usr/bin/true", "/bin/true"]
        .into_iter()
        .find(|p| Path::new(p).exists())
        .expect("a `true` binary");
    std::fs::write(&copy, text.replace(exec, &format!("ExecStart={true_bin} "))).unwrap();
    let out = Command::new("systemd-analyze")
        .arg("verify")
        .arg(dir.path().join("cotransport-robot@r0.service"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // `verify` exits 0 on unknown keys and bad values, with a line naming the file.
    let about: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains("cotransport-robot@"))
        .collect();
    assert!(about.is_empty(), "{about:#?}");
}

#[test]
fn a_damaged_unit_file_is_reported() {
    let Ok(_) = Command::new("systemd-analyze").arg("--version").output() else {
        eprintln!("SKIPPED: systemd-analyze is not installed");
        return;
    };
    // The check above can fail: an unknown key in a copy is named.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("cotransport-robot@.service"),
        "[Service]\nExecStart=/bin/true\nLimitRTPRIOO=99\n",
    )
    .unwrap();
    let out = Command::new("systemd-analyze")
        .arg("verify")
        .arg(dir.path().join("cotransport-robot@r0.service"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr
            .lines()
            .any(|l| l.contains("cotransport-robot@") && l.contains("LimitRTPRIOO")),
        "{stderr}"
    );
}
