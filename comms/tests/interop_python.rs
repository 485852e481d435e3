//! Interop with types that Debian's `lcm-gen --python` generates from `comms/lcm/*.lcm`: their
//! fingerprints equal ours, Python decodes what Rust encodes (and re-encodes it to the same
//! bytes), and Rust decodes what Python builds field by field. Bytes go through files, so no
//! network and no Python `lcm` module are needed — only `lcm-gen` (liblcm-bin) and `python3`.
//! Without them the tests print why and pass, except under CI (`CI` set), where they fail.

use comms::wire::schema::{self, Schema, Ty};
use comms::wire::{Header, decode_message, encode_message};
use comms::*;
use std::path::{Path, PathBuf};
use std::process::Command;

struct Gen {
    dir: PathBuf,
}

impl Drop for Gen {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn unavailable(why: String) -> Option<Gen> {
    assert!(
        std::env::var_os("CI").is_none(),
        "interop tests must run in CI: {why}"
    );
    eprintln!("SKIPPED: {why}");
    None
}

/// Generates the Python types into a fresh temporary directory.
fn generate(test: &str) -> Option<Gen> {
    let dir = std::env::temp_dir().join(format!("comms-interop-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("work")).unwrap();
    let lcm_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("lcm");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&lcm_dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "lcm"))
        .collect();
    files.sort();
    match Command::new("lcm-gen")
        .arg("--python")
        .arg("--ppath")
        .arg(&dir)
        .args(&files)
        .output()
    {
        Ok(o) if o.status.success() => {}
        Ok(o) => panic!("lcm-gen failed: {}", String::from_utf8_lossy(&o.stderr)),
        Err(e) => return unavailable(format!("lcm-gen not runnable ({e}); install liblcm-bin")),
    }
    if Command::new("python3").arg("--version").output().is_err() {
        return unavailable("python3 not found".into());
    }
    Some(Gen { dir })
}

fn python(g: &Gen, args: &[&str]) -> String {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/interop.py");
    let o = Command::new("python3")
        .arg(script)
        .arg(&g.dir)
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "interop.py {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn fingerprints_and_members_match_lcm_gen() {
    let Some(g) = generate("fp") else { return };
    let out = python(&g, &["fingerprints"]);
    let mut seen = 0;
    for line in out.lines() {
        let mut it = line.split(' ');
        let (name, hex, members) = (
            it.next().unwrap(),
            it.next().unwrap(),
            it.next().unwrap_or(""),
        );
        let s: &Schema = schema::ALL
            .iter()
            .find(|s| s.name == format!("cotransport.{name}"))
            .unwrap_or_else(|| panic!("no schema for {name}"));
        assert_eq!(format!("{:016x}", s.fingerprint()), hex, "{name}");
        let ours: Vec<&str> = s.members.iter().map(|m| m.name).collect();
        assert_eq!(ours.join(","), members, "{name}");
        seen += 1;
    }
    assert_eq!(seen, schema::ALL.len());
    // The nested-type rule is exercised: tracking_poses holds header and tracked_robot.
    assert!(
        schema::TRACKING_POSES
            .members
            .iter()
            .filter(|m| matches!(m.ty, Ty::Struct(_)))
            .count()
            == 2
    );
}

fn h(seq: u64) -> Header {
    Header {
        sender: 7,
        session: u64::MAX - 1,
        seq,
        sent_at: 123.25,
    }
}

/// What interop.py builds, as Rust values.
fn python_samples() -> Vec<(&'static str, Header, Message)> {
    vec![
        (
            "robot_status",
            h(1),
            Message::RobotStatus(RobotStatusMsg {
                robot: 7,
                stamp: 0.5,
                mode: Mode::Contact,
                formation: Some(u64::MAX),
                in_contact: true,
                near_target: false,
                f_des: 2.5,
                f_meas: 2.25,
                pose: [1.0, -2.0, 0.5],
                lateral_error: 0.125,
                orientation_error: -0.0625,
                allocation_infeasible: true,
                standstill: Some(StandstillKind::ForceLimit),
            }),
        ),
        (
            "tracking_poses",
            h(2),
            Message::Tracking(TrackingMsg {
                stamp: 1.5,
                object: Some([0.1, 0.2, 0.3]),
                robots: vec![
                    TrackedRobot {
                        robot: 1,
                        pose: [0.0, 0.0, -0.5],
                    },
                    TrackedRobot {
                        robot: 2,
                        pose: [1.0, 2.0, -0.5],
                    },
                ],
            }),
        ),
        (
            "desired_wrench",
            h(3),
            Message::DesiredWrench(DesiredWrenchMsg {
                stamp: 2.0,
                f_d: [1.0, 0.0, -0.25],
                lookahead: vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]],
                progress: 0.75,
                finished: false,
            }),
        ),
        (
            "formation_proposal",
            h(4),
            Message::FormationProposal(FormationProposal {
                round: 9,
                positions: vec![0.1, 0.2, 0.3],
                targets: vec![[1.0, 2.0], [3.0, 4.0]],
                cost: f64::INFINITY,
                feasible: false,
                margin: f64::NEG_INFINITY,
                robot_position: [0.5, -0.5],
                have: vec![1, 3],
            }),
        ),
        (
            "agreement",
            h(5),
            Message::Agreement(Agreement {
                round: 9,
                chosen: 3,
                digest: (-81985529216486896i64) as u64,
                assignment: vec![2, 0, 1],
                have: vec![4],
                decided_at: 12.5,
            }),
        ),
        (
            "position_claim",
            h(6),
            Message::PositionClaim(PositionClaim {
                round: 9,
                slot: 2,
                position: 1.125,
            }),
        ),
        (
            "wheel_command",
            h(7),
            Message::WheelCommand(WheelCommandMsg {
                robot: 7,
                stamp: 3.0,
                rad_s: [1.0, -1.0, 2.0, -2.0],
            }),
        ),
        (
            "robot_sensors",
            h(8),
            Message::RobotSensors(RobotSensorsMsg {
                robot: 7,
                wheel_stamp: 3.5,
                wheel_rad_s: [0.5, 0.25, -0.5, 0.0],
                force_stamp: 3.25,
                force_n: 4.5,
                force_status: ForceStatus::Stale,
            }),
        ),
        (
            "standstill",
            h(9),
            Message::Standstill(StandstillMsg {
                source: 7,
                reason: StandstillReason::External(ExternalSource::Peer { robot: 3 }),
            }),
        ),
        (
            "assignment",
            h(10),
            Message::Assignment(AssignmentMsg {
                robot: 7,
                formation: (-3i64) as u64,
                slot: 1,
                positions: vec![0.25, 0.5, 1.75],
                f_max: vec![5.0, 5.0, 4.0],
                waypoints: vec![[0.0, -1.0], [0.5, -0.75]],
                time_zero: 41.25,
                times: vec![0.0, 1.5],
            }),
        ),
    ]
}

#[test]
fn rust_decodes_what_python_encodes() {
    let Some(g) = generate("py2rs") else { return };
    let work = g.dir.join("work");
    python(&g, &["encode", work.to_str().unwrap()]);
    let samples = python_samples();
    for (name, header, msg) in &samples {
        let bytes = std::fs::read(work.join(format!("{name}.bin"))).unwrap();
        let (h2, m2) = decode_message(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((&h2, &m2), (header, msg), "{name}");
        // And we encode it to exactly Python's bytes.
        assert_eq!(encode_message(header, msg).unwrap(), bytes, "{name}");
    }
}

#[test]
fn python_decodes_what_rust_encodes() {
    let Some(g) = generate("rs2py") else { return };
    let work = g.dir.join("work");
    let samples = python_samples();
    for (name, header, msg) in &samples {
        let b = encode_message(header, msg).unwrap();
        std::fs::write(work.join(format!("{name}.rs.bin")), b).unwrap();
    }
    python(&g, &["roundtrip", work.to_str().unwrap()]);
    for (name, header, msg) in &samples {
        let ours = std::fs::read(work.join(format!("{name}.rs.bin"))).unwrap();
        let theirs = std::fs::read(work.join(format!("{name}.py.bin"))).unwrap();
        assert_eq!(ours, theirs, "{name}: Python re-encoded different bytes");
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(work.join(format!("{name}.json"))).unwrap(),
        )
        .unwrap();
        // Field-level spot checks: Python sees the values under the `.lcm` member names.
        assert_eq!(json["hdr"]["sender"], 7, "{name}");
        assert_eq!(json["hdr"]["seq"], header.seq, "{name}");
        assert_eq!(json["hdr"]["session"], -2, "{name}");
        assert_eq!(json["hdr"]["sent_at"], 123.25, "{name}");
        match msg {
            Message::RobotStatus(m) => {
                assert_eq!(json["f_meas"], m.f_meas);
                assert_eq!(json["standstill"], "ForceLimit");
                assert_eq!(json["formation"], -1);
                assert_eq!(json["in_contact"], true);
            }
            Message::Tracking(_) => assert_eq!(json["robots"][1]["pose"][1], 2.0),
            Message::DesiredWrench(_) => assert_eq!(json["lookahead"][1][2], 6.0),
            Message::FormationProposal(_) => {
                assert_eq!(json["cost"], "inf");
                assert_eq!(json["targets"][1][0], 3.0);
            }
            Message::Agreement(_) => assert_eq!(json["assignment"][0], 2),
            Message::Standstill(_) => {
                assert_eq!(json["kind"], 12);
                assert_eq!(json["counts"][0], 3);
            }
            Message::RobotSensors(_) => assert_eq!(json["force_status"], 1),
            Message::Assignment(_) => {
                assert_eq!(json["formation"], -3);
                assert_eq!(json["waypoints"][1][1], -0.75);
            }
            _ => {}
        }
    }
}
