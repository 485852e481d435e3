//! Metrics tell the truth about a lost robot (after `--kill-robot 1@push` at 12.5 s, robot 1
//! once had 146.8 s of push time). In-process, the run records a lost robot as lost from the
//! loss on (`runlog::RobotMode::Lost`): its push time ends at its loss, and the team's
//! figures count the robots left. Over LCM the recording does the same from the silence of its
//! statuses (runlog/src/recording.rs, `a_silent_robot_is_recorded_lost_and_its_push_time_stops`).

use std::process::Command;

#[test]
fn a_lost_robots_push_time_ends_at_its_loss() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/faults/robot-loss.toml"
    );
    let o = Command::new(env!("CARGO_BIN_EXE_cotransport"))
        .args(["run", scenario, "--out", out.to_str().unwrap()])
        .env("RUST_LOG", "off")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let log: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("log.json")).unwrap()).unwrap();
    let metrics: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    let dt = log["header"]["sample_period"].as_f64().unwrap();
    let n = log["header"]["robots"].as_u64().unwrap() as usize;
    let lost_at = |robot: usize| {
        log["events"].as_array().unwrap().iter().find_map(|e| {
            (e["kind"] == "robot_lost" && e["robot"].as_u64() == Some(robot as u64))
                .then(|| e["t"].as_f64().unwrap())
        })
    };
    let samples = log["samples"].as_array().unwrap();
    let mut lost_robots = 0;
    for robot in 0..n {
        let mode = |s: &serde_json::Value| s["robots"][robot]["mode"].as_u64().unwrap();
        let pushing = samples.iter().filter(|s| mode(s) == 4).count();
        let push_time = metrics["robots"][robot]["push_time_s"].as_f64().unwrap();
        assert!(
            (push_time - pushing as f64 * dt).abs() < 1e-9,
            "robot {robot}"
        );
        let Some(at) = lost_at(robot) else { continue };
        lost_robots += 1;
        // From the loss on: lost in every sample, pushing in none.
        let after: Vec<u64> = samples
            .iter()
            .filter(|s| s["t"].as_f64().unwrap() > at + dt)
            .map(mode)
            .collect();
        assert!(!after.is_empty());
        assert!(
            after
                .iter()
                .all(|&m| m == u64::from(runlog::RobotMode::Lost.code())),
            "robot {robot} after its loss at {at} s: {after:?}"
        );
        let before = samples
            .iter()
            .filter(|s| s["t"].as_f64().unwrap() <= at && mode(s) == 4)
            .count();
        assert!(
            (push_time - before as f64 * dt).abs() < 1e-9,
            "robot {robot}: {push_time} s of push time, {before} Push samples before its loss"
        );
    }
    assert_eq!(lost_robots, 1, "the scenario loses one robot");
}
