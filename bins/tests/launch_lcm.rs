//! `cotransport launch` over LCM multicast on this machine: one process per robot and organizer
//! plus the world, in real time (feature `lcm`; CI runs
//! `cargo test -p cotransport --features lcm --test launch_lcm`). The scenario is short (0.25 m)
//! so that a two-core machine runs it in well under a minute.
//!
//! Checks: the run produces the outputs of `run` and a recording from which `report` rebuilds the
//! same metrics; no process outlives the launcher; a killed robot process makes the others stand
//! still within 200 ms. The path error is compared with the in-process run of the same scenario.
#![cfg(feature = "lcm")]

use std::path::{Path, PathBuf};
use std::process::Command;

const SCENARIO: &str = "tests/scenarios/lcm-short.toml";

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_cotransport")
}

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Whether LCM multicast works here (liblcm needs a multicast route); under CI it must.
fn lcm_available() -> bool {
    let ok = comms::lcm::LcmBus::new(4242, &comms::lcm::LcmConfig::default()).is_ok();
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "LCM multicast does not work on this CI machine"
        );
        eprintln!("SKIPPED: LCM multicast does not work here");
    }
    ok
}

fn launch(out: &Path, prefix: &str, extra: &[&str]) -> std::process::Output {
    let out = Command::new(bin())
        .current_dir(manifest())
        .args(["launch", SCENARIO, "--out"])
        .arg(out)
        .args(["--prefix", prefix])
        .args(extra)
        .env("RUST_LOG", "info")
        .output()
        .expect("cotransport runs");
    eprintln!(
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn metrics(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap()
}

/// Processes whose command line holds `needle` (our run's unique channel prefix).
fn processes_with(needle: &str) -> Vec<String> {
    let mut found = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        if let Ok(c) = std::fs::read(e.path().join("cmdline")) {
            let c = String::from_utf8_lossy(&c).replace('\0', " ");
            if c.contains(needle) && !c.contains("launch_lcm") {
                found.push(c);
            }
        }
    }
    found
}

#[test]
fn launch_matches_the_in_process_run_and_report_rebuilds_it() {
    if !lcm_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let prefix = format!("LT{}/", std::process::id());
    let out = tmp.path().join("lcm");
    let o = launch(&out, &prefix, &[]);
    assert!(o.status.success(), "launch failed");
    for f in ["metrics.json", "log.json", "report.html", "run.lcmlog"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let logs: Vec<_> = std::fs::read_dir(out.join("logs")).unwrap().collect();
    assert_eq!(logs.len(), 1 + 4 + 4, "one log per process");
    assert!(
        processes_with(&prefix).is_empty(),
        "processes outlived the launcher: {:?}",
        processes_with(&prefix)
    );

    // The in-process run of the same scenario, for the bounds.
    let inproc = tmp.path().join("inproc");
    let r = Command::new(bin())
        .current_dir(manifest())
        .args(["run", SCENARIO, "--out"])
        .arg(&inproc)
        .output()
        .unwrap();
    assert!(r.status.success());
    let (m, mi) = (metrics(&out), metrics(&inproc));
    eprintln!("lcm: {m}\nin-process: {mi}");
    let pushed: Vec<f64> = m["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["push_time_s"].as_f64().unwrap())
        .collect();
    assert!(
        pushed.iter().all(|t| *t > 0.0),
        "every robot pushed: {pushed:?}"
    );
    assert_eq!(m["success"], true, "the transport over LCM completed");
    let bound = mi["path_error_max_m"].as_f64().unwrap().max(0.02) * 2.0;
    let got = m["path_error_max_m"].as_f64().unwrap();
    assert!(
        got <= bound,
        "path error max {got} m over LCM, in-process {} m",
        mi["path_error_max_m"]
    );

    // `report` rebuilds the same metrics from the recording alone.
    let again = tmp.path().join("again");
    let r = Command::new(bin())
        .args(["report"])
        .arg(out.join("run.lcmlog"))
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(metrics(&again), m);
}

#[test]
fn a_killed_robot_makes_the_others_stand_still_within_200_ms() {
    if !lcm_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let prefix = format!("LK{}/", std::process::id());
    let out = tmp.path().join("kill");
    let o = launch(&out, &prefix, &["--kill-robot", "1@push", "--time-limit", "80"]);
    assert!(o.status.success(), "launch failed");
    assert!(processes_with(&prefix).is_empty(), "processes outlived the launcher");
    let events = cotransport::recording::read_events(&out.join("run.lcmlog")).unwrap();
    let status_ch = format!("{prefix}ROBOT_STATUS");
    let mut last_of_1 = None;
    let mut first_stop = [None::<i64>; 4];
    for e in &events {
        if e.channel != status_ch {
            continue;
        }
        let Ok((_, comms::Message::RobotStatus(s))) = comms::wire::decode_message(&e.data) else {
            continue;
        };
        let r = s.robot as usize;
        if r == 1 {
            last_of_1 = Some(e.utime);
        } else if s.mode == 6 && first_stop[r].is_none() {
            first_stop[r] = Some(e.utime);
        }
    }
    let dead = last_of_1.expect("robot 1 sent statuses before it was killed");
    for r in [0, 2, 3] {
        let stop = first_stop[r].unwrap_or_else(|| panic!("robot {r} never stood still"));
        let ms = (stop - dead) as f64 / 1000.0;
        eprintln!("robot {r}: standstill {ms:.0} ms after robot 1's last status");
        assert!(
            (0.0..=200.0).contains(&ms),
            "robot {r} stood still {ms} ms after robot 1 fell silent"
        );
    }
    let log: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("log.json")).unwrap()).unwrap();
    assert_eq!(log["outcome"]["success"], false);
}
