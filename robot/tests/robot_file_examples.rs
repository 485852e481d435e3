//! The robot files shown in docs/examples pass validation as deployed (copied beside the team's
//! scenario) and map onto the options they say.
#![cfg(feature = "lcm")]

use robot::{HalKind, RobotFile, TrackingKind};
use std::path::Path;

fn deployed(example: &str) -> robot::RobotSetup {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/examples");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join(example);
    std::fs::copy(docs.join(example), &file).unwrap();
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/rect-square.toml"),
        dir.path().join("team.toml"),
    )
    .unwrap();
    let s = RobotFile::load(&file).unwrap_or_else(|e| panic!("{example}: {e}"));
    assert_eq!(
        Path::new(&s.process.scenario),
        dir.path().join("team.toml"),
        "the scenario is found beside the file"
    );
    assert_eq!(
        s.process.keys.as_deref(),
        Some(dir.path().join("keys").as_path())
    );
    assert_eq!(s.process.prefix, "LAB/");
    s
}

#[test]
fn the_documented_can_robot_file_is_valid() {
    let s = deployed("robot-can.toml");
    assert_eq!(s.index, 1);
    assert_eq!(s.hw.hal, HalKind::Can);
    assert_eq!(s.hw.iface.as_deref(), Some("can0"));
    assert_eq!(s.hw.node, Some(1));
    assert_eq!(s.hw.tracking, TrackingKind::Lcm);
    assert_eq!(s.hw.rt_priority, Some(80));
    assert_eq!(s.own.mecanum.as_ref().map(|m| m.wheel_radius), Some(0.03));
}

#[test]
fn the_documented_rpi_robot_file_is_valid() {
    let s = deployed("robot-rpi.toml");
    assert_eq!(s.hw.hal, HalKind::Rpi);
    let map = s.own.pin_map.expect("the pin map is in the file");
    assert_eq!(map.fx29.zero_counts, 1000);
    assert_eq!(map, hal::rpi::RpiConfig::default());
}
