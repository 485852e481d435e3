//! `run --live`: a Foxglove WebSocket client (tests/foxglove_client: the protocol's own framing,
//! written from its specification) connects to a running simulation, subscribes and receives
//! the robots' poses and the object's state, at real-time pace; then SIGTERM ends the run with
//! its outputs written. (`launch --live` is tested in tests/launch_lcm.rs.)

mod foxglove_client;

use foxglove_client::{
    Killed, advertised, connect, find, next_message, printed_address, subscribe,
};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn start_run(out: &std::path::Path) -> (Killed, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_cotransport"))
        .args(["run", "rect-square", "--live", "--live-port", "0", "--out"])
        .arg(out)
        .env("RUST_LOG", "error")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let stderr = child.stderr.take().unwrap();
    let addr = printed_address(stderr, Duration::from_secs(120));
    (Killed(child), addr)
}

#[test]
fn a_client_subscribes_and_receives_the_run_as_it_happens() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let (mut child, addr) = start_run(&out);
    assert!(
        addr.starts_with("127.0.0.1:"),
        "localhost by default: {addr}"
    );
    let mut ws = connect(&addr);
    let channels = advertised(&mut ws);
    let find = |topic: &str| find(&channels, topic);
    // The channels of run.mcap, with their schemas.
    assert_eq!(find("/tf").2, "foxglove.FrameTransforms");
    assert_eq!(find("/scene").2, "foxglove.SceneUpdate");
    assert_eq!(find("/events").2, "foxglove.Log");
    assert_eq!(find("/object").2, "cotransport.ObjectState");
    for i in 0..4 {
        assert_eq!(find(&format!("/robot/{i}")).2, "cotransport.RobotState");
    }
    subscribe(&mut ws, &[(7, find("/robot/0").1), (8, find("/object").1)]);

    let started = Instant::now();
    let (mut poses, mut objects) = (Vec::new(), 0);
    while poses.len() < 100 {
        let m = next_message(&mut ws).expect("messages keep coming");
        let (ns, msg) = (m.log_time, m.json);
        match m.subscription {
            7 => {
                assert_eq!(msg["robot"], 0);
                let (x, y) = (
                    msg["pose"]["x"].as_f64().unwrap(),
                    msg["pose"]["y"].as_f64().unwrap(),
                );
                // rect-square's lab is 4 m × 3 m around the origin.
                assert!(x.abs() < 2.0 && y.abs() < 1.5, "pose ({x}, {y})");
                assert!(msg["mode"].is_string(), "{msg}");
                poses.push((ns, x, y));
            }
            8 => {
                assert!(msg["path_error"].as_f64().unwrap() >= 0.0, "{msg}");
                objects += 1;
            }
            other => panic!("a message for subscription {other}"),
        }
    }
    let wall = started.elapsed().as_secs_f64();
    assert!(objects > 50, "only {objects} object states");
    assert!(
        poses.windows(2).all(|w| w[0].0 < w[1].0),
        "log times increase"
    );
    // 100 samples at 50 Hz are 2 s of run time: at real-time pace they take about as long (the
    // server sends each logic step's samples at once, every 0.1 s).
    // (A message the server could not send at once may be dropped: at least, not exactly, 2 s.)
    let span = (poses[99].0 - poses[0].0) as f64 * 1e-9;
    assert!(span >= 1.9, "span {span} s");
    assert!(
        wall > 0.5 * span,
        "2 s of run time arrived in {wall:.2} s: not real time"
    );
    // The robot drives towards the object: its pose changes.
    let moved = ((poses[99].1 - poses[0].1).powi(2) + (poses[99].2 - poses[0].2).powi(2)).sqrt();
    assert!(moved > 0.0, "the pose does not change");

    // SIGTERM ends the run at its step; its outputs are written and the status is 130.
    unsafe { libc::kill(child.0.id() as i32, libc::SIGTERM) };
    let status = child.0.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    assert!(out.join("run.mcap").exists() && out.join("log.json").exists());
}

#[test]
fn live_options_are_checked_before_anything_runs() {
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_cotransport"))
            .args(args)
            .env("RUST_LOG", "error")
            .output()
            .unwrap()
    };
    // The address options without --live, or malformed: usage errors.
    for args in [
        &["run", "--live-port", "9000"][..],
        &["run", "--live", "--live-bind", "not-an-address"],
        &["run", "--live", "--live-port", "70000"],
    ] {
        let o = run(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {o:?}");
    }
    // An address of no interface of this machine: an error naming it, exit 1.
    let o = run(&[
        "run",
        "--live",
        "--live-bind",
        "192.0.2.1",
        "--out",
        "/nonexistent/x",
    ]);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("192.0.2.1"), "{err}");
}
