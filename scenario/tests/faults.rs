//! `[[faults]]`: the example files load, docs/faults.md's robot-loss entry parses, every bad
//! entry is refused naming `faults[i].field`, and the plan does in the simulator what the file
//! says — a stuck load cell stops its robot with `LoadCellFault { Stuck }`, a healthy one never
//! does.

use hal::Time;
use scenario::faults::{DropoutBodies, LoadCellMode, RobotPartition};
use scenario::{FaultSpec, LossTime, Scenario};

const SQUARE: &str = include_str!("../../scenarios/rect-square.toml");
const FAULT_FILES: [(&str, &str); 5] = [
    (
        "robot-loss",
        include_str!("../../scenarios/faults/robot-loss.toml"),
    ),
    (
        "tracking-dropout",
        include_str!("../../scenarios/faults/tracking-dropout.toml"),
    ),
    (
        "load-cell-fault",
        include_str!("../../scenarios/faults/load-cell-fault.toml"),
    ),
    (
        "network-partition",
        include_str!("../../scenarios/faults/network-partition.toml"),
    ),
    (
        "loss-burst",
        include_str!("../../scenarios/faults/loss-burst.toml"),
    ),
];

fn with_faults(faults: &str) -> String {
    format!("{SQUARE}\n{faults}\n")
}

fn load(text: &str) -> Result<Scenario, String> {
    Scenario::from_toml_str(text, "test").map_err(|e| e.to_string())
}

fn refused(faults: &str, words: &[&str]) {
    let e = match load(&with_faults(faults)) {
        Ok(_) => panic!("accepted {faults:?}, expected an error naming {words:?}"),
        Err(e) => e,
    };
    for w in words {
        assert!(e.contains(w), "message lacks {w:?}: {e}");
    }
}

#[test]
fn the_issues_exact_form_parses_into_a_robot_loss_at_push() {
    let s = load(&with_faults(
        r#"
[[faults]]
kind = "robot-loss"   # the whole robot: its controller and its organizer
robot = 1
at = "push"           # 0.2 s after every robot is in Push, or a number of seconds
"#,
    ))
    .unwrap();
    let plan = s.fault_plan().unwrap();
    assert_eq!(plan.robot_losses.len(), 1);
    assert_eq!(
        (plan.robot_losses[0].robot, plan.robot_losses[0].at),
        (1, LossTime::Push)
    );
    assert!(plan.sensors.tracking_dropouts.is_empty() && plan.partitions.is_empty());
    let timed = load(&with_faults(
        "[[faults]]\nkind = \"robot-loss\"\nrobot = 3\nat = 12\n",
    ))
    .unwrap();
    assert_eq!(timed.faults[0].to_string(), "robot-loss: robot 3 at 12 s");
}

#[test]
fn a_loss_between_two_times_is_drawn_by_the_seed_within_them() {
    let text = with_faults(
        "[[faults]]\nkind = \"robot-loss\"\nrobot = 2\nat = { between = [5.0, 100.0] }\n",
    );
    let mut s = load(&text).unwrap();
    assert_eq!(
        s.faults[0].to_string(),
        "robot-loss: robot 2 at a time drawn from [5, 100] s by the seed"
    );
    let mut drawn = Vec::new();
    for seed in 1..=40 {
        s.seed = seed;
        let plan = s.fault_plan().unwrap();
        let LossTime::Seconds(t) = plan.robot_losses[0].at else {
            panic!("seed {seed}: not a time: {:?}", plan.robot_losses[0].at);
        };
        assert!((5.0..=100.0).contains(&t), "seed {seed}: {t}");
        // The same seed draws the same time.
        assert_eq!(
            s.fault_plan().unwrap().robot_losses[0].at,
            LossTime::Seconds(t)
        );
        drawn.push(t);
    }
    // Forty seeds spread over the window: some in each quarter.
    for q in 0..4 {
        let (lo, hi) = (5.0 + 23.75 * q as f64, 5.0 + 23.75 * (q + 1) as f64);
        assert!(
            drawn.iter().any(|t| (lo..hi).contains(t)),
            "none in [{lo}, {hi}): {drawn:?}"
        );
    }
    // Written back, it reads the same.
    let back = load(&toml::to_string(&s).unwrap()).unwrap();
    assert_eq!(back.faults, s.faults);
    // A window of one instant is that instant.
    let one = load(&with_faults(
        "[[faults]]\nkind = \"robot-loss\"\nrobot = 0\nat = { between = [7, 7] }\n",
    ))
    .unwrap();
    assert_eq!(
        one.fault_plan().unwrap().robot_losses[0].at,
        LossTime::Seconds(7.0)
    );
    for (at, words) in [
        (
            "{ between = [50.0, 10.0] }",
            &["faults[0].at", "after the second"][..],
        ),
        (
            "{ between = [10.0, 500.0] }",
            &["faults[0].at", "never happen"][..],
        ),
        ("{ between = [-1.0, 10.0] }", &["faults[0].at", "≥ 0"][..]),
        ("{ between = [1.0, nan] }", &["faults[0].at"][..]),
        ("{ between = [1.0] }", &["two times"][..]),
        ("{ within = [1.0, 2.0] }", &["within"][..]),
        ("{}", &["between"][..]),
    ] {
        refused(
            &format!("[[faults]]\nkind = \"robot-loss\"\nrobot = 0\nat = {at}\n"),
            words,
        );
    }
}

#[test]
fn every_example_file_loads_with_one_fault_of_its_kind() {
    for (kind, text) in FAULT_FILES {
        let s = load(text).unwrap_or_else(|e| panic!("{kind}: {e}"));
        assert_eq!(s.faults.len(), 1, "{kind}");
        assert_eq!(s.faults[0].kind(), kind);
        assert_eq!(s.name, format!("rect-square-{kind}"));
        let plan = s.fault_plan().unwrap();
        let parts = [
            plan.robot_losses.len(),
            plan.sensors.tracking_dropouts.len(),
            plan.sensors.load_cell_faults.len(),
            plan.partitions.len(),
            plan.loss_bursts.len(),
        ];
        assert_eq!(parts.iter().sum::<usize>(), 1, "{kind}: {parts:?}");
    }
}

#[test]
fn every_kind_becomes_its_typed_part() {
    let s = load(&with_faults(
        r#"
[[faults]]
kind = "tracking-dropout"
from = 10
duration = 0.5
bodies = [0, 2]

[[faults]]
kind = "load-cell-fault"
robot = 3
from = 20.0
mode = "offset"
offset = -0.75

[[faults]]
kind = "network-partition"
robots = [1]
from = 30.0
duration = 2.0

[[faults]]
kind = "loss-burst"
from = 40.0
duration = 5.0
loss = 0.3
"#,
    ))
    .unwrap();
    assert_eq!(
        s.faults[0],
        FaultSpec::TrackingDropout {
            from: 10.0,
            duration: 0.5,
            bodies: DropoutBodies::Robots(vec![0, 2])
        }
    );
    assert!(matches!(
        s.faults[1],
        FaultSpec::LoadCellFault {
            mode: LoadCellMode::Offset,
            offset: Some(-0.75),
            ..
        }
    ));
    let plan = s.fault_plan().unwrap();
    let d = &plan.sensors.tracking_dropouts[0];
    assert_eq!(
        (d.window.from, d.window.until),
        (Time::from_millis(10_000), Time::from_millis(10_500))
    );
    assert_eq!(
        d.bodies,
        sim_params::faults::TrackedBodies::Robots(vec![0, 2])
    );
    assert_eq!(
        plan.sensors.load_cell_faults[0],
        sim_params::faults::LoadCellFault {
            robot: 3,
            from: Time::from_millis(20_000),
            mode: sim_params::faults::LoadCellFaultMode::Offset { offset_n: -0.75 }
        }
    );
    assert_eq!(
        plan.partitions,
        vec![RobotPartition {
            robots: vec![1],
            window: comms::NetworkWindow {
                from_s: 30.0,
                until_s: 32.0
            }
        }]
    );
    assert_eq!(
        plan.loss_bursts,
        vec![comms::LossBurst {
            loss: 0.3,
            window: comms::NetworkWindow {
                from_s: 40.0,
                until_s: 45.0
            }
        }]
    );
}

#[test]
fn bad_entries_are_refused_naming_the_entry_and_field() {
    let loss = |extra: &str| format!("[[faults]]\nkind = \"robot-loss\"\n{extra}\n");
    refused(
        &loss("robot = 4\nat = \"push\""),
        &["faults[0].robot", "4 robots"],
    );
    refused(&loss("robot = 0\nat = -1.0"), &["faults[0].at", "≥ 0"]);
    refused(&loss("robot = 0\nat = nan"), &["faults[0].at"]);
    refused(
        &loss("robot = 0\nat = 500.0"),
        &["faults[0].at", "time_limit"],
    );
    refused(
        &loss("robot = 0\nat = \"later\""),
        &["push", "number of seconds"],
    );
    refused(&loss("robot = 0"), &["missing field `at`"]);
    refused(
        &loss("robot = 0\nat = 1.0\nwhen = 2.0"),
        &["unknown field `when`"],
    );
    refused(
        "[[faults]]\nkind = \"meteor-strike\"\nrobot = 0",
        &["unknown variant `meteor-strike`", "robot-loss"],
    );
    let second = |text: &str| {
        format!(
            "[[faults]]\nkind = \"loss-burst\"\nfrom = 1.0\nduration = 1.0\nloss = 0.1\n\n{text}"
        )
    };
    refused(
        &second("[[faults]]\nkind = \"loss-burst\"\nfrom = 1.0\nduration = 0.0\nloss = 0.1"),
        &["faults[1].duration", "> 0"],
    );
    refused(
        &second("[[faults]]\nkind = \"loss-burst\"\nfrom = 1.0\nduration = 1.0\nloss = 1.5"),
        &["faults[1].loss", "[0, 1]"],
    );
    let dropout = |bodies: &str| {
        format!(
            "[[faults]]\nkind = \"tracking-dropout\"\nfrom = 1.0\nduration = 1.0\nbodies = {bodies}"
        )
    };
    refused(&dropout("\"robots\""), &["\"all\", \"object\" or a list"]);
    refused(&dropout("[]"), &["faults[0].bodies", "names no robot"]);
    refused(&dropout("[1, 1]"), &["faults[0].bodies", "twice"]);
    refused(&dropout("[0, 9]"), &["faults[0].bodies", "robot 9"]);
    let cell = |extra: &str| {
        format!("[[faults]]\nkind = \"load-cell-fault\"\nrobot = 1\nfrom = 5.0\n{extra}")
    };
    refused(&cell("mode = \"offset\""), &["faults[0].offset", "needs"]);
    refused(
        &cell("mode = \"offset\"\noffset = inf"),
        &["faults[0].offset", "finite"],
    );
    refused(
        &cell("mode = \"stuck\"\noffset = 1.0"),
        &["faults[0].offset", "only for"],
    );
    refused(&cell("mode = \"frozen\""), &["unknown variant `frozen`"]);
    refused(
        &format!("{}\n\n{}", cell("mode = \"nan\""), cell("mode = \"stuck\"")),
        &["faults[1].robot", "faults[0]"],
    );
    let cut = |robots: &str| {
        format!(
            "[[faults]]\nkind = \"network-partition\"\nrobots = {robots}\nfrom = 1.0\nduration = 1.0"
        )
    };
    refused(&cut("[0, 1, 2, 3]"), &["faults[0].robots", "both sides"]);
    refused(&cut("[]"), &["faults[0].robots"]);
    refused(&cut("[4]"), &["faults[0].robots", "robot 4"]);
}

#[test]
fn every_number_of_the_example_files_set_to_nan_or_infinity_is_refused() {
    for (kind, text) in FAULT_FILES {
        let base: toml::Value = toml::from_str(text).unwrap();
        let faults = base["faults"][0].as_table().unwrap();
        for (key, value) in faults {
            if !value.is_float() {
                continue;
            }
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut v = base.clone();
                v["faults"][0][key.as_str()] = toml::Value::Float(bad);
                let e = load(&toml::to_string(&v).unwrap()).err();
                assert!(
                    e.as_ref()
                        .is_some_and(|e| e.contains(&format!("faults[0].{key}"))),
                    "{kind}.{key} = {bad}: {e:?}"
                );
            }
        }
    }
}

#[test]
fn scenario_robots_watch_for_a_stuck_load_cell_and_a_noiseless_cell_is_refused() {
    let s = load(SQUARE).unwrap();
    assert_eq!(
        s.robot_config_for_sim()
            .unwrap()
            .safety
            .load_cell_stuck_after_s,
        Some(safety::LOAD_CELL_STUCK_AFTER_S)
    );
    let own = load(&format!(
        "{SQUARE}\n[robot.safety]\nload_cell_stuck_after_s = 1.5\n"
    ))
    .unwrap();
    assert_eq!(
        own.robot_config_for_sim()
            .unwrap()
            .safety
            .load_cell_stuck_after_s,
        Some(1.5)
    );
    let e = load(&format!(
        "{SQUARE}\n[robot.safety]\nload_cell_stuck_after_s = nan\n"
    ))
    .unwrap_err();
    assert!(e.contains("load_cell_stuck_after_s"), "{e}");
    let noiseless = format!("{SQUARE}\n[sim]\nsensor_noise_std_n = 0.0\n");
    let e = load(&noiseless).unwrap_err();
    assert!(
        e.contains("sim.sensor_noise_std_n") && e.contains("stuck"),
        "{e}"
    );
    load(&format!(
        "{noiseless}\n[robot.safety]\nload_cell_stuck_after_s = 1000.0\n"
    ))
    .unwrap();
}

/// A robot of the scenario on the simulated world the scenario's plan faults.
#[cfg(feature = "sim")]
mod on_the_simulator {
    use super::{SQUARE, load, with_faults};
    use hal::Time;
    use rand::SeedableRng;
    use safety::{LoadCellFaultKind, StandstillReason};
    use std::sync::{Arc, Mutex};

    /// Runs robot `robot` of `text` alone (no assignment, so it stays idle by the start) for
    /// `seconds` in the scenario's simulated world with the scenario's faults: its latched
    /// standstill, if any, and when.
    fn idle_robot(text: &str, robot: usize, seconds: u64) -> Option<(StandstillReason, Time)> {
        let s = load(text).unwrap();
        let object = s.object().unwrap();
        let mut world = sim::SimWorld::new(
            &s.sim_params().unwrap(),
            &object.shape,
            s.path_poses().unwrap()[0],
            &s.robots.start_poses(),
            sim::load_cell::SimRng::seed_from_u64(s.seed),
        )
        .unwrap();
        world
            .set_sensor_faults(s.fault_plan().unwrap().sensors)
            .unwrap();
        let world = Arc::new(Mutex::new(world));
        let mut hal = sim::SimRobot::new(&world, robot).unwrap();
        let mut ctrl = control::robot::RobotController::new(
            robot as u32,
            s.robot_config_for_sim().unwrap(),
            &object.shape,
            s.robots.contact_params().offset(),
            s.logic_path().unwrap(),
        )
        .unwrap();
        for _ in 0..seconds * 100 {
            for _ in 0..10 {
                sim::hal_backend::lock(&world).step();
            }
            if let Some(e) = ctrl.tick(&mut hal).standstill {
                return Some((e.reason, e.at));
            }
        }
        None
    }

    fn cell_fault(mode: &str) -> String {
        with_faults(&format!(
            "[[faults]]\nkind = \"load-cell-fault\"\nrobot = 2\nfrom = 3.0\nmode = \"{mode}\"\n"
        ))
    }

    #[test]
    fn a_healthy_simulated_load_cell_never_trips_the_stuck_watch() {
        assert_eq!(idle_robot(SQUARE, 2, 20), None);
    }

    #[test]
    fn a_stuck_load_cell_stops_its_robot_half_a_second_after_its_last_change() {
        let (reason, at) = idle_robot(&cell_fault("stuck"), 2, 10).expect("a standstill");
        // The first stuck conversion (3.00 s) repeats the one at 2.99 s; the watch trips on the tick
        // that reads a conversion 0.5 s after that one.
        assert!(
            matches!(
                reason,
                StandstillReason::LoadCellFault {
                    kind: LoadCellFaultKind::Stuck { unchanged_for }
                } if unchanged_for >= std::time::Duration::from_millis(500)
                    && unchanged_for < std::time::Duration::from_millis(520)
            ),
            "{reason:?}"
        );
        assert!(
            at >= Time::from_millis(3490) && at <= Time::from_millis(3520),
            "at {at}"
        );
    }

    #[test]
    fn a_nan_load_cell_trips_the_rejection_watch() {
        let (reason, at) = idle_robot(&cell_fault("nan"), 2, 10).expect("a standstill");
        assert!(
            matches!(
                reason,
                StandstillReason::LoadCellFault {
                    kind: LoadCellFaultKind::Rejections { .. }
                }
            ),
            "{reason:?}"
        );
        assert!(
            at >= Time::from_millis(3000) && at <= Time::from_millis(3100),
            "at {at}"
        );
    }
}
