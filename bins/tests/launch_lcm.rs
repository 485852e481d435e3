//! `cotransport launch` over LCM multicast on this machine: one process per robot and organizer
//! plus the world, in real time (feature `lcm`; CI runs
//! `cargo test -p cotransport --features lcm --test launch_lcm`). The scenario is short (0.25 m)
//! so that a two-core machine runs it in well under a minute.
//!
//! Checks: the run produces the outputs of `run` and a recording from which `report` rebuilds the
//! same metrics; no process outlives the launcher; a killed robot process makes the others stand
//! still within 200 ms; forged packets change no outcome, with pair MACs (the default) as with a
//! shared key; `--live` serves the run to a Foxglove client as it goes on. The path error is
//! compared with the in-process run of the same scenario.
#![cfg(feature = "lcm")]

mod foxglove_client;

use control::robot::Mode;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const SCENARIO: &str = "tests/scenarios/lcm-short.toml";
/// Largest path error from the first push, m (as tests/tests/paper_experiments.rs).
const MAX_PATH_ERROR: f64 = 0.04;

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
    launch_scenario(SCENARIO, out, prefix, extra)
}

fn launch_scenario(
    scenario: &str,
    out: &Path,
    prefix: &str,
    extra: &[&str],
) -> std::process::Output {
    let out = Command::new(bin())
        .current_dir(manifest())
        .args(["launch", scenario, "--out"])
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
    // Debian's lcm-logger records the run beside the launcher's own recording.
    let logged = tmp.path().join("logger.lcmlog");
    let logger = Command::new("lcm-logger")
        .arg(format!("--channel={prefix}.*"))
        .arg(format!("--lcm-url={}", comms::lcm::LOCAL_URL))
        .arg("--force")
        .arg(&logged)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn();
    if logger.is_err() {
        assert!(
            std::env::var_os("CI").is_none(),
            "lcm-logger missing under CI"
        );
        eprintln!("lcm-logger not installed: its part is skipped");
    }
    let logger_ran = logger.is_ok();
    // A keyless device forges packets all along (as in `with_a_key_forged_packets_change_no_outcome`):
    // with pair MACs, launch's default, they change nothing either.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let forger = {
        let (stop, prefix) = (stop.clone(), prefix.clone());
        std::thread::spawn(move || forge(&prefix, &stop))
    };
    let o = launch(&out, &prefix, &[]);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let forged = forger.join().unwrap();
    assert!(forged > 100, "the forger sent {forged} packets");
    if let Ok(mut l) = logger {
        // SIGINT makes lcm-logger flush and close its file.
        unsafe { libc::kill(l.id() as libc::pid_t, libc::SIGINT) };
        let _ = l.wait();
    }
    assert!(o.status.success(), "launch failed");
    for f in ["metrics.json", "log.json", "report.html", "run.lcmlog"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("packets from sender 1000 (robot-0) failed authentication"),
        "the forged wrenches are named"
    );
    assert!(
        stderr.contains("verified with the launcher's pair keys"),
        "{stderr}"
    );
    // The run's keys: the roster and the launcher's key (it reads the recording), no other.
    let mut kept: Vec<_> = std::fs::read_dir(out.join("keys"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    kept.sort();
    assert_eq!(kept, ["launcher.key", "roster.json"]);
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
    // The team set up by one plan, over LCM as in process:
    // every organizer made it from the adopted formation, and every robot took its timed
    // trajectory from the assignment message and followed it in time.
    for i in 0..4 {
        let org = std::fs::read_to_string(out.join(format!("logs/organizer-{i}.log"))).unwrap();
        assert!(
            org.contains("set-up: team plan with priority order"),
            "organizer {i} made no team plan:\n{org}"
        );
        let rob = std::fs::read_to_string(out.join(format!("logs/robot-{i}.log"))).unwrap();
        assert!(
            rob.contains("timed trajectory of the team plan taken"),
            "robot {i} took no timed trajectory:\n{rob}"
        );
    }
    // The bounds the in-process acceptance tests hold the paper's experiments to
    // (tests/tests/paper_experiments.rs: max 4 cm), and the in-process run meets here too.
    let got = m["path_error_max_m"].as_f64().unwrap();
    let inp = mi["path_error_max_m"].as_f64().unwrap();
    assert!(inp <= MAX_PATH_ERROR, "in-process path error max {inp} m");
    assert!(
        got <= MAX_PATH_ERROR,
        "path error max {got} m over LCM (in-process {inp} m)"
    );

    // `report` rebuilds the same metrics from the recording and the launcher's key; without
    // the key it refuses, naming what to give.
    let again = tmp.path().join("again");
    let report = |log: &Path, dir: &Path, keys: bool| {
        let mut c = Command::new(bin());
        c.args(["report"]).arg(log).arg("--out").arg(dir);
        if keys {
            c.arg("--keys").arg(out.join("keys"));
        }
        c.output().unwrap()
    };
    let r = report(&out.join("run.lcmlog"), &tmp.path().join("nokeys"), false);
    assert!(
        !r.status.success(),
        "a pair-MAC recording read without the launcher's key"
    );
    assert!(String::from_utf8_lossy(&r.stderr).contains("--keys"));
    let r = report(&out.join("run.lcmlog"), &again, true);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(metrics(&again), m);

    // And from lcm-logger's recording of the same run: it may have started a little later and
    // ended a little earlier, so compare the outcome and the path error.
    if logger_ran {
        assert!(logged.is_file(), "lcm-logger wrote no file");
        let from_logger = tmp.path().join("from-logger");
        let r = report(&logged, &from_logger, true);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let ml = metrics(&from_logger);
        eprintln!("from lcm-logger's recording: {ml}");
        assert_eq!(ml["success"], m["success"]);
        let d = (ml["path_error_max_m"].as_f64().unwrap() - got).abs();
        assert!(d < 1e-3, "lcm-logger's recording gives path error max {ml}");
    }
}

#[test]
fn a_killed_robot_makes_the_others_stop_pushing_within_200_ms_and_the_rest_finish() {
    if !lcm_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let prefix = format!("LK{}/", std::process::id());
    let out = tmp.path().join("kill");
    // Foreign and malformed packets on every channel of the run, and duplicated, reordered real
    // ones, all along: every process must drop them, neither crash nor act on them.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flood = {
        let (stop, prefix) = (stop.clone(), prefix.clone());
        std::thread::spawn(move || flood(&prefix, &stop))
    };
    let o = launch(
        &out,
        &prefix,
        &["--kill-robot", "1@push", "--time-limit", "80"],
    );
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let sent = flood.join().unwrap();
    assert!(sent > 100, "the flood sent {sent} packets");
    assert!(o.status.success(), "launch failed");
    assert!(
        processes_with(&prefix).is_empty(),
        "processes outlived the launcher"
    );
    let events = runlog::recording::read_events(&out.join("run.lcmlog")).unwrap();
    let status_ch = format!("{prefix}ROBOT_STATUS");
    let statuses: Vec<(i64, u64, comms::RobotStatusMsg)> = events
        .iter()
        .filter(|e| e.channel == status_ch)
        .filter_map(|e| match decode_recorded(&e.data) {
            Some((h, comms::Message::RobotStatus(s))) => Some((e.utime, h.seq, s)),
            _ => None,
        })
        .collect();
    // The newest status's first arrival (the flood repeats packets later).
    let mut last_of_1: Option<(u64, i64)> = None;
    for (utime, seq, s) in &statuses {
        if s.robot == 1 && last_of_1.is_none_or(|(newest, _)| *seq > newest) {
            last_of_1 = Some((*seq, *utime));
        }
    }
    let dead = last_of_1
        .expect("robot 1 sent statuses before it was killed")
        .1;
    // Robot 1 leaves the others' view once silent past the peer timeout: they stop pushing
    // (Push → Contact, holding) until the team re-forms without it (or stand still for good
    // when the rest of the path needs more robots than are left).
    for r in [0u32, 2, 3] {
        let stop = statuses
            .iter()
            .find(|(utime, _, s)| s.robot == r && *utime > dead && s.mode != Mode::Push)
            .map(|(utime, _, _)| *utime)
            .unwrap_or_else(|| panic!("robot {r} never stopped pushing"));
        let ms = (stop - dead) as f64 / 1000.0;
        eprintln!("robot {r}: stopped pushing {ms:.0} ms after robot 1's last status");
        assert!(
            (0.0..=200.0).contains(&ms),
            "robot {r} stopped pushing {ms} ms after robot 1 fell silent"
        );
    }
    // Three robots can exert lcm-short's push (the too-few check judges reach, not the
    // organizer's robustness margin: bins/src/team_size.rs): they re-form without robot 1 and
    // finish — in process on every seed of 6, about 25 s in, against the 80 s limit here.
    let log: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("log.json")).unwrap()).unwrap();
    assert_eq!(
        log["outcome"]["success"], true,
        "{}",
        log["outcome"]["reason"]
    );
}

/// `launch --live`: a Foxglove client connects while the launch runs, subscribes and receives
/// robot 0's poses and the object's state as the run goes on; every pose it got is the one
/// the report's log holds for that time (the view replays the recording's packets with the
/// recording's own rebuild), and the launch's outcome closes the stream: the client leaves on
/// it, and the view, which waits for that, stops with no client connected. Cut short by
/// `--time-limit`.
#[test]
fn launch_live_serves_the_run_as_it_goes_on() {
    use foxglove_client::{Killed, advertised, connect, find, next_message, subscribe};
    if !lcm_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let prefix = format!("LV{}/", std::process::id());
    let out = tmp.path().join("live");
    let mut child = Command::new(bin())
        .current_dir(manifest())
        .args(["launch", SCENARIO, "--out"])
        .arg(&out)
        .args(["--prefix", &prefix, "--time-limit", "8"])
        .args(["--live", "--live-port", "0"])
        .env("RUST_LOG", "warn")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("cotransport runs");
    let stderr = child.stderr.take().unwrap();
    let mut child = Killed(child);
    let (addr, stderr) = foxglove_client::printed_address_and_rest(stderr, Duration::from_secs(30));
    assert!(
        addr.starts_with("127.0.0.1:"),
        "localhost by default: {addr}"
    );
    let mut ws = connect(&addr);
    let channels = advertised(&mut ws);
    assert_eq!(find(&channels, "/tf").2, "foxglove.FrameTransforms");
    assert_eq!(find(&channels, "/scene").2, "foxglove.SceneUpdate");
    for i in 0..4 {
        assert_eq!(
            find(&channels, &format!("/robot/{i}")).2,
            "cotransport.RobotState"
        );
    }
    subscribe(
        &mut ws,
        &[
            (1, find(&channels, "/robot/0").1),
            (2, find(&channels, "/object").1),
            (3, find(&channels, "/outcome").1),
        ],
    );
    let (mut poses, mut objects, mut outcome) = (Vec::new(), 0, None);
    let mut outcome_at = Instant::now();
    while let Some(m) = next_message(&mut ws) {
        match m.subscription {
            1 => {
                assert_eq!(m.json["robot"], 0);
                let p = &m.json["pose"];
                poses.push((
                    m.log_time,
                    Instant::now(),
                    [p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap()],
                ));
            }
            2 => objects += 1,
            3 => {
                assert!(outcome.is_none(), "a second outcome: {}", m.json);
                outcome = Some(m.json);
                outcome_at = Instant::now();
                // The whole run is here: the client leaves (the handshake ends in the reads
                // that follow), and the view may stop.
                ws.close(None).unwrap();
            }
            other => panic!("a message for subscription {other}"),
        }
    }
    let status = child.0.wait().unwrap();
    let stderr = stderr.join().unwrap();
    assert!(status.success(), "launch failed: {status}");
    let outcome = outcome.expect("the outcome closes the stream");
    assert!(
        !stderr.iter().any(|l| l.contains("live view")),
        "the view stopped with the client still there, or failed: {stderr:?}"
    );
    let log: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("log.json")).unwrap()).unwrap();
    assert_eq!(outcome["reason"], log["outcome"]["reason"]);
    assert_eq!(outcome["success"], false);
    // At most 8 s of world time at 50 Hz, less the samples before the client subscribed (on a
    // loaded machine a robot's load-cell watchdog may stand the team still earlier).
    eprintln!(
        "{} poses and {objects} object states received; outcome {outcome}, {:.1} s after the last pose",
        poses.len(),
        poses
            .last()
            .map_or(0.0, |p| (outcome_at - p.1).as_secs_f64())
    );
    assert!(poses.len() >= 25, "only {} poses", poses.len());
    assert!(objects >= 25, "only {objects} object states");
    assert!(
        poses.windows(2).all(|w| w[0].0 < w[1].0),
        "log times increase"
    );
    // They came as the run went on, not at its end.
    let span = (poses.last().unwrap().0 - poses[0].0) as f64 * 1e-9;
    let wall = (poses.last().unwrap().1 - poses[0].1).as_secs_f64();
    assert!(
        wall > 0.5 * span,
        "{span:.1} s of the run came in {wall:.2} s"
    );
    // Each pose is the report's, at the same time.
    let by_time: std::collections::BTreeMap<u64, [f64; 2]> = log["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let t = s["t"].as_f64().unwrap();
            let p = &s["robots"][0]["pose"];
            (
                (t * 1e9).round() as u64,
                [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()],
            )
        })
        .collect();
    for (ns, _, xy) in &poses {
        assert_eq!(by_time.get(ns), Some(xy), "the pose at {ns} ns");
    }
    assert!(
        processes_with(&prefix).is_empty(),
        "processes outlived the launcher"
    );
}

/// tests/scenarios/lcm-partition.toml cuts robots 0, 1 off from 2, 3 for 1.5 s: over LCM each
/// robot's endpoints drop what crosses the cut (on the world's clock). Neither half holds a
/// majority of the view of four, so every robot holds until the cut heals, then all go on.
#[test]
fn a_tied_partition_over_lcm_holds_every_robot_until_it_heals() {
    if !lcm_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let prefix = format!("LP{}/", std::process::id());
    let out = tmp.path().join("partition");
    let o = launch_scenario("tests/scenarios/lcm-partition.toml", &out, &prefix, &[]);
    assert!(o.status.success(), "launch failed");
    for r in 0..4 {
        let log = std::fs::read_to_string(out.join(format!("logs/robot-{r}.log"))).unwrap();
        let held = log.find("no majority of the view heard: holding");
        let resumed = log.find("majority of the view heard again: resuming");
        assert!(
            held.is_some() && resumed > held,
            "robot {r} did not hold and resume:\n{log}"
        );
    }
    let m = metrics(&out);
    assert_eq!(m["success"], true, "{m}");
}

/// Publishes junk on every channel of the run until `stop` (random bytes, a truncated message,
/// an empty packet, text), and every fifth real packet again 50 ms later (a duplicate, out of
/// order). Returns the number sent.
fn flood(prefix: &str, stop: &std::sync::atomic::AtomicBool) -> u64 {
    use comms::Bus;
    let cfg = comms::lcm::LcmConfig {
        channel_prefix: prefix.to_owned(),
        ..comms::lcm::LcmConfig::default()
    };
    let mut bus = comms::lcm::LcmBus::new(4343, &cfg).unwrap();
    let status = comms::wire::encode_message(
        &comms::wire::Header {
            sender: 7,
            session: 1,
            seq: 0,
            sent_at: 0.0,
        },
        &comms::Message::Standstill(comms::StandstillMsg {
            source: 7,
            reason: comms::StandstillReason::External(comms::ExternalSource::Operator),
        }),
    )
    .unwrap();
    let mut channels: Vec<String> = [
        "ROBOT_STATUS",
        "DESIRED_WRENCH",
        "STANDSTILL",
        "ORG_NEGOTIATION",
        "TRACKING",
        "WORLD_TRUTH",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for i in 0..4 {
        channels.extend([
            format!("WHEEL_CMD_{i}"),
            format!("SENSORS_{i}"),
            format!("ASSIGNMENT_{i}"),
        ]);
    }
    let mut sent = 0u64;
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    // Real packets of the run, sent again one round later: duplicated and reordered.
    let mut tap = bus.tap();
    let mut replayed = std::collections::HashSet::new();
    let mut held: Vec<(String, Vec<u8>)> = Vec::new();
    let mut k = 0u64;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        for (ch, data) in held.drain(..) {
            if bus.publish_raw(&ch, &data).is_ok() {
                sent += 1;
            }
        }
        while let Some(p) = tap.try_recv() {
            let Some((h, _)) = decode_recorded(&p.data) else {
                continue;
            };
            k += 1;
            let ch = p
                .channel
                .strip_prefix(prefix)
                .unwrap_or(&p.channel)
                .to_owned();
            if k.is_multiple_of(5) && replayed.insert((ch.clone(), h.sender, h.session, h.seq)) {
                held.push((ch, p.data));
            }
        }
        for ch in &channels {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let random: Vec<u8> = x.to_be_bytes().repeat(3);
            // A standstill cut short: a known fingerprint that must not decode (and so must
            // not stop anyone).
            let cut = &status[..status.len() - 3];
            for junk in [&random[..], cut, &[][..], b"\x00\x01 not lcm"] {
                if bus.publish_raw(ch, junk).is_ok() {
                    sent += 1;
                }
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let _ = bus.id();
    sent
}

/// The organizer's hand-over sent as a message gives the robot exactly the assignment the
/// in-process run hands over directly.
#[test]
fn an_assignment_message_rebuilds_the_in_process_assignment() {
    let s = scenario::builtin::builtin("rect-square").unwrap();
    let set = s.feasible_set().unwrap();
    let positions = [0.1, 0.5, 1.2, 1.6];
    let columns: Vec<geometry::Vec3> = positions.iter().map(|w| set.generator(*w)).collect();
    let f_max = vec![5.0; 4];
    let path = [
        geometry::Vec2::new(-0.9, -1.0),
        geometry::Vec2::new(-0.3, -0.5),
    ];
    let direct =
        control::robot::Assignment::new(77, 2, &columns, &f_max, set.point(positions[2]), &path)
            .unwrap();
    let msg = comms::AssignmentMsg {
        robot: 2,
        formation: 77,
        slot: 2,
        positions: positions.to_vec(),
        f_max: f_max.clone(),
        waypoints: path.iter().map(|p| [p.x, p.y]).collect(),
        time_zero: 0.0,
        times: Vec::new(),
    };
    let through_the_wire = |msg: comms::AssignmentMsg| {
        let bytes = comms::wire::encode_message(
            &comms::wire::Header {
                sender: 2,
                session: 1,
                seq: 0,
                sent_at: 0.0,
            },
            &comms::Message::Assignment(msg),
        )
        .unwrap();
        let Ok((_, comms::Message::Assignment(back))) = comms::wire::decode_message(&bytes) else {
            panic!("decodes");
        };
        back
    };
    let at = hal::Time::from_secs_f64(3.0);
    let back = through_the_wire(msg.clone());
    let rebuilt = runtime::nodes::io::assignment_from(&set, &back, at).unwrap();
    assert_eq!(rebuilt, direct);
    let bad = comms::AssignmentMsg {
        slot: 9,
        ..back.clone()
    };
    assert!(runtime::nodes::io::assignment_from(&set, &bad, at).is_err());
    // A team plan's trajectory keeps its times, from the start the receiver gives it.
    let times = [0.0, 2.5];
    let timed = control::robot::Assignment::timed(
        77,
        2,
        &columns,
        &f_max,
        set.point(positions[2]),
        &path,
        &times,
        at,
    )
    .unwrap();
    let back = through_the_wire(comms::AssignmentMsg {
        time_zero: 41.0,
        times: times.to_vec(),
        ..msg
    });
    let rebuilt = runtime::nodes::io::assignment_from(&set, &back, at).unwrap();
    assert_eq!(rebuilt, timed);
    assert_eq!(rebuilt.times(), Some(&times[..]));
}

/// With a run key (`--key-file`, passed on to every process) forged packets change nothing: a
/// keyless device publishes, all along, `finished` as the control logic, a standstill, a status for
/// a robot from another robot's id, and world frames with a new session and sequence number 2^62.
/// The run still completes the path; the launcher names the forgeries as authentication failures;
/// `report` needs the key to read the recording and rebuilds the same metrics with it.
#[test]
fn with_a_key_forged_packets_change_no_outcome() {
    if !lcm_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let key = tmp.path().join("run.key");
    std::fs::write(&key, "a run key of thirty-two bytes!!!\n").unwrap();
    let prefix = format!("LA{}/", std::process::id());
    let out = tmp.path().join("keyed");
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let forger = {
        let (stop, prefix) = (stop.clone(), prefix.clone());
        std::thread::spawn(move || forge(&prefix, &stop))
    };
    let key_arg = key.display().to_string();
    let o = launch(&out, &prefix, &["--key-file", &key_arg]);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let sent = forger.join().unwrap();
    assert!(sent > 100, "the forger sent {sent} packets");
    assert!(o.status.success(), "launch failed");
    let m = metrics(&out);
    assert_eq!(
        m["success"], true,
        "forged packets stopped or ended the run: {m}"
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("packets from sender 1000 failed authentication"),
        "the forged wrenches are named"
    );
    let report = |extra: &[&str], dir: &str| {
        Command::new(bin())
            .args(["report"])
            .arg(out.join("run.lcmlog"))
            .arg("--out")
            .arg(tmp.path().join(dir))
            .args(extra)
            .env_remove(comms::auth::KEY_FILE_ENV)
            .output()
            .unwrap()
    };
    let r = report(&[], "nokey");
    assert!(
        !r.status.success(),
        "a keyed recording read without the key"
    );
    assert!(String::from_utf8_lossy(&r.stderr).contains("--key-file"));
    let r = report(&["--key-file", &key_arg], "withkey");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let again = metrics(&tmp.path().join("withkey"));
    assert_eq!(again["path_error_max_m"], m["path_error_max_m"]);
    assert_eq!(again["completion_time_s"], m["completion_time_s"]);
}

/// Publishes forged packets (no key) on the run's channels until `stop`; returns how many.
fn forge(prefix: &str, stop: &std::sync::atomic::AtomicBool) -> u64 {
    use comms::wire::{Header, encode_message};
    let cfg = comms::lcm::LcmConfig {
        channel_prefix: prefix.to_owned(),
        ..comms::lcm::LcmConfig::default()
    };
    let mut bus = comms::lcm::LcmBus::new(4444, &cfg).unwrap();
    let (mut sent, mut seq) = (0u64, 0u64);
    let mut send = |bus: &mut comms::lcm::LcmBus, ch: &str, sender, session, seq, m| {
        let h = Header {
            sender,
            session,
            seq,
            sent_at: 0.0,
        };
        if bus
            .publish_raw(ch, &encode_message(&h, &m).unwrap())
            .is_ok()
        {
            sent += 1;
        }
    };
    let status = |robot, mode| {
        comms::Message::RobotStatus(comms::RobotStatusMsg {
            robot,
            stamp: 0.0,
            mode,
            formation: None,
            in_contact: false,
            near_target: false,
            f_des: 0.0,
            f_meas: 0.0,
            pose: [0.0; 3],
            lateral_error: 0.0,
            orientation_error: 0.0,
            allocation_infeasible: false,
            standstill: None,
        })
    };
    let frame = comms::Message::Tracking(comms::TrackingMsg {
        stamp: 1.0,
        object: Some([9.0, 9.0, 0.0]),
        robots: Vec::new(),
    });
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        seq += 1;
        let finished = comms::Message::DesiredWrench(comms::DesiredWrenchMsg {
            stamp: 0.0,
            f_d: [0.0; 3],
            lookahead: Vec::new(),
            progress: 1.0,
            finished: true,
        });
        send(&mut bus, "DESIRED_WRENCH", 1000, 1, seq, finished);
        let halt = comms::Message::Standstill(comms::StandstillMsg {
            source: 7,
            reason: comms::StandstillReason::External(comms::ExternalSource::Operator),
        });
        send(&mut bus, "STANDSTILL", 7, 1, seq, halt);
        send(
            &mut bus,
            "ROBOT_STATUS",
            100,
            1,
            seq,
            status(1, comms::Mode::Standstill),
        );
        for ch in ["WORLD_TRUTH", "TRACKING"] {
            send(&mut bus, ch, 2000, seq, 0, frame.clone());
            send(&mut bus, ch, 2000, 1, 1 << 62, frame.clone());
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    sent
}

/// A recorded packet's message: unauthenticated, or followed by an authentication trailer
/// (launch's default: one 8-byte pair MAC per participant, docs/comms.md; or a signature).
/// Trailers are cut by whole tags until the message decodes.
fn decode_recorded(data: &[u8]) -> Option<(comms::wire::Header, comms::Message)> {
    (0..=data.len())
        .step_by(comms::pairmac::MAC_LEN)
        .find_map(|cut| comms::wire::decode_message(&data[..data.len() - cut]).ok())
}

/// The hardware-in-the-loop team (`--hil`): every robot on its CAN backend in its real-time
/// loop against its own rig process over CAN-over-UDP, and one robot's loop failing on
/// purpose once the team pushes (`--fault 1:error@push`). The run's outputs hold each robot's loop timing, the faulted
/// robot's cause, and the rig's observation of its zeroed wheels with the delay; the others'
/// loops ran to the end. (Needs the rig: CI's LCM step builds `-p hil-rig --features lcm`.)
#[test]
fn a_hil_team_records_each_loop_and_a_faulted_robots_zeroed_wheels() {
    if !lcm_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let prefix = format!("LH{}/", std::process::id());
    let out = tmp.path().join("hil");
    let _ = launch(
        &out,
        &prefix,
        &["--hil", "--fault", "1:error@push", "--time-limit", "20"],
    );
    assert!(
        processes_with(&prefix).is_empty(),
        "processes outlived the launcher: {:?}",
        processes_with(&prefix)
    );
    let logs: Vec<_> = std::fs::read_dir(out.join("logs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    for i in 0..4 {
        assert!(logs.contains(&format!("rig-{i}.log")), "{logs:?}");
    }
    let hil: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("hil.json")).unwrap()).unwrap();
    eprintln!("hil.json: {hil:#}");
    for i in 0..4 {
        let r = &hil["robots"][i];
        assert_eq!(r["robot"], i, "robot {i} wrote its record");
        let cause = r["exit"]["cause"].as_str().unwrap();
        if i == 1 {
            assert_eq!(cause, "task error");
            assert!(
                r["exit"]["reason"].as_str().unwrap().contains("TaskError"),
                "{r}"
            );
        } else {
            assert_eq!(cause, "SIGINT/SIGTERM", "robot {i} ran to the end: {r}");
            // Eight seconds and more of the 100 Hz loop, timed.
            let t = &r["timing"];
            assert!(t["ticks"].as_u64().unwrap() > 800, "{t}");
            assert!(t["jitter_p99_us"].as_f64().is_some(), "{t}");
        }
        assert_eq!(r["exit"]["motors_stopped"], true, "{r}");
    }
    let f = &hil["fault"];
    assert_eq!(f["robot"], 1);
    let zero = &f["zero"];
    // The zero command goes out in the safe state at once; the rig sees it within its next
    // steps (a loaded machine delays a process by tens of ms now and then: the bound is loose,
    // the figure is measured by scripts and docs/runtime.md).
    let after_cause = zero["after_cause_ms"].as_f64().unwrap();
    assert!((0.0..100.0).contains(&after_cause), "{f}");
    assert!(
        f["robot_zeroed_after_cause_ms"].as_f64().unwrap() < 10.0,
        "{f}"
    );
    let log: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("log.json")).unwrap()).unwrap();
    let events: Vec<&serde_json::Value> = log["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["robot"] == 1 && (e["kind"] == "fault" || e["kind"] == "hil"))
        .collect();
    assert!(
        events.iter().any(|e| e["text"]
            .as_str()
            .unwrap()
            .contains("robot loop exit: task error")),
        "{events:?}"
    );
    assert!(
        events.iter().any(|e| e["text"]
            .as_str()
            .unwrap()
            .starts_with("wheels commanded to zero")),
        "{events:?}"
    );
}
