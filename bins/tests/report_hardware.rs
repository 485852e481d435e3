//! `cotransport report` on a hardware run's recording — what `lcm-logger` records of a team
//! with the motion-capture bridge: no run header, no world truth, no sensor or wheel channels;
//! the tracking stream (stamped on the bridge's clock), the robots' statuses and wrenches. The
//! recording is synthesized: the object follows rect-square's path 5 mm to its left, so the
//! path error the report finds is known.

mod cli_support;

use comms::wire::{Header, encode_message};
use comms::{DesiredWrenchMsg, Message, RobotStatusMsg, TrackedRobot, TrackingMsg};
use runlog::recording::LogWriter;
use std::path::Path;
use std::process::Command;

const SCENARIO: &str = "rect-square";
const PREFIX: &str = "LAB/";

struct Rec {
    w: LogWriter<Vec<u8>>,
    seq: u64,
    utime: i64,
}

impl Rec {
    fn send(&mut self, sender: u32, ch: &str, msg: &Message) {
        let h = Header {
            sender,
            session: 7,
            seq: self.seq,
            sent_at: 0.0,
        };
        self.seq += 1;
        self.utime += 500;
        self.w
            .write(
                self.utime,
                &format!("{PREFIX}{ch}"),
                &encode_message(&h, msg).unwrap(),
            )
            .unwrap();
    }
}

fn status(robot: u32, mode: comms::Mode) -> Message {
    Message::RobotStatus(RobotStatusMsg {
        robot,
        stamp: 0.0,
        mode,
        formation: None,
        in_contact: mode == comms::Mode::Push,
        near_target: false,
        f_des: 1.0,
        f_meas: 0.9,
        pose: [0.0; 3],
        lateral_error: 0.0,
        orientation_error: 0.0,
        allocation_infeasible: false,
        standstill: None,
    })
}

/// 10 s of the team pushing along the path's first stretch, tracked at 50 Hz from the
/// bridge's clock at 3600 s; the object 5 mm left of the path, unseen in every tenth frame.
fn hardware_recording(path: &Path) {
    let s = scenario::Scenario::from_arg(SCENARIO).unwrap();
    let poses = s.path_poses().unwrap();
    let n = s.robots.count as u32;
    let mut r = Rec {
        w: LogWriter::new(Vec::new()),
        seq: 0,
        utime: 1_700_000_000_000_000,
    };
    let (a, b) = (poses[0], poses[1]);
    let len = (b.x - a.x).hypot(b.y - a.y);
    let (ux, uy) = ((b.x - a.x) / len, (b.y - a.y) / len);
    for k in 0..500 {
        let t = 3600.0 + 0.02 * f64::from(k);
        for i in 0..n {
            r.send(100 + i, "ROBOT_STATUS", &status(i, comms::Mode::Push));
        }
        // Along the first segment, never past its end.
        let d = (0.002 * f64::from(k)).min(0.9 * len);
        let o = [
            a.x + ux * d - uy * 0.005,
            a.y + uy * d + ux * 0.005,
            a.theta,
        ];
        let m = Message::Tracking(TrackingMsg {
            stamp: t,
            object: (k % 10 != 9).then_some(o),
            // Robot 2 unseen in every seventh frame: no pose for it in that sample.
            robots: (0..n)
                .filter(|&robot| !(robot == 2 && k % 7 == 3))
                .map(|robot| TrackedRobot {
                    robot,
                    pose: [o[0] - 0.4, o[1] + f64::from(robot) * 0.1, 0.0],
                })
                .collect(),
        });
        r.send(2000, "TRACKING", &m);
        if k % 5 == 0 {
            let w = Message::DesiredWrench(DesiredWrenchMsg {
                stamp: 0.0,
                f_d: [1.0, 0.0, 0.0],
                lookahead: Vec::new(),
                progress: 0.1,
                finished: false,
            });
            r.send(1000, "DESIRED_WRENCH", &w);
        }
    }
    std::fs::write(path, r.w.finish().unwrap()).unwrap();
}

#[test]
fn a_hardware_recording_reports_from_tracking_and_says_what_it_lacks() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("lab.lcmlog");
    hardware_recording(&log);
    let out = dir.path().join("report");

    // Without the scenario: refused, saying what to give.
    let o = Command::new(env!("CARGO_BIN_EXE_cotransport"))
        .args([
            "report",
            log.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("report --scenario"), "{err}");

    let o = Command::new(env!("CARGO_BIN_EXE_cotransport"))
        .args([
            "report",
            log.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--scenario", SCENARIO])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("no RUN_HEADER"), "{err}");

    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["provenance"]["poses_from"], "TRACKING", "{m}");
    let lacks = m["provenance"]["lacks"].as_array().unwrap();
    assert!(
        lacks
            .iter()
            .any(|l| l.as_str().unwrap().contains("50 of 500 tracking frames"))
    );
    // The tracked object is 5 mm off the path all along.
    for k in ["path_error_max_m", "path_error_median_m"] {
        let e = m[k].as_f64().unwrap();
        assert!((e - 0.005).abs() < 1e-6, "{k} = {e}");
    }
    assert_eq!(m["success"], false);
    // 450 samples at the tracking's 50 Hz, from 0 s (the first frame) to 9.96 s (the last
    // frame, at 9.98 s, did not see the object).
    let end = m["end_time_s"].as_f64().unwrap();
    assert!((end - 9.96).abs() < 1e-9, "{end}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Where the figures come from"));
    assert!(html.contains("<b>TRACKING</b>"));
    let run: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("log.json")).unwrap()).unwrap();
    assert_eq!(run["samples"].as_array().unwrap().len(), 450);
    assert_eq!(run["header"]["provenance"]["poses_from"], "TRACKING");
    let unseen = run["samples"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["robots"][2]["pose"][0].is_null())
        .count();
    assert!(unseen > 50, "{unseen} samples without robot 2");

    // run.mcap, read back by Python's mcap: its channels and values are log.json's, a robot
    // the tracker did not see has no pose, and /run says whose poses they are.
    if let Some(check) = cli_support::python_check(&out) {
        assert!(
            check.status.success(),
            "{}{}",
            String::from_utf8_lossy(&check.stdout),
            String::from_utf8_lossy(&check.stderr)
        );
    }
    // The run folder's log.json, unseen poses and all, rebuilds the same outputs.
    let metrics = std::fs::read(out.join("metrics.json")).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_cotransport"))
        .args(["report", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(out.join("metrics.json")).unwrap(), metrics);
}
