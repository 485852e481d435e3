//! The robot's configuration as deployed ([`Scenario::robot_config_deployed`]: `[robot.mecanum]`
//! as written) against the simulated robot's ([`Scenario::robot_config_for_sim`]: `[sim]`'s
//! geometry), and the mismatches between them that `cotransport check` reports.

use scenario::Scenario;

fn with(extra: &str) -> Scenario {
    let base = include_str!("../../scenarios/rect-square.toml");
    Scenario::from_toml_str(&format!("{base}\n{extra}"), "test").unwrap()
}

#[test]
fn a_deployed_robot_drives_by_its_own_mecanum_section() {
    let s =
        with("[robot.mecanum]\nwheel_radius = 0.05\nlx = 0.1\nly = 0.12\nmax_wheel_speed = 15.0\n");
    let deployed = s.robot_config_deployed().unwrap();
    assert_eq!(
        (
            deployed.mecanum.wheel_radius,
            deployed.mecanum.lx,
            deployed.mecanum.ly,
            deployed.mecanum.max_wheel_speed
        ),
        (0.05, 0.1, 0.12, 15.0)
    );
    // The simulated robot knows its plant.
    let sim = s.sim_params().unwrap();
    let simulated = s.robot_config_for_sim().unwrap();
    assert_eq!(simulated.mecanum.wheel_radius, sim.wheel_radius_m);
    assert_eq!(simulated.mecanum.lx, sim.half_wheelbase_m);
    assert_eq!(simulated.mecanum.ly, sim.half_track_m);
    assert_eq!(simulated.mecanum.max_wheel_speed, sim.wheel_speed_max_rad_s);
    // Everything else is the same configuration: the lab, the path-error limit.
    let mut same = simulated.clone();
    same.mecanum = deployed.mecanum.clone();
    assert_eq!(same, deployed);
    assert_eq!(deployed.safety.path_error_limit_m, s.path_error_limit);
    assert_eq!(deployed.safety.workspace.x_max_m, s.lab.max[0]);
    // And every difference is reported, each naming both fields.
    let m = s.model_mismatches().unwrap();
    let names: Vec<_> = m.iter().map(|m| (m.robot_field, m.sim_field)).collect();
    assert_eq!(
        names,
        [
            ("wheel_radius", "wheel_radius_m"),
            ("lx", "half_wheelbase_m"),
            ("ly", "half_track_m"),
            ("max_wheel_speed", "wheel_speed_max_rad_s")
        ]
    );
    assert_eq!(
        m[1].to_string(),
        format!(
            "[robot.mecanum] lx = 0.1 but [sim] half_wheelbase_m = {}",
            sim.half_wheelbase_m
        )
    );
}

#[test]
fn a_robot_section_that_matches_the_simulator_has_no_mismatch() {
    let p = with("").sim_params().unwrap();
    let s = with(&format!(
        "[robot.mecanum]\nwheel_radius = {}\nlx = {}\nly = {}\nmax_wheel_speed = {}\n",
        p.wheel_radius_m, p.half_wheelbase_m, p.half_track_m, p.wheel_speed_max_rad_s
    ));
    assert_eq!(s.model_mismatches().unwrap(), []);
    assert_eq!(
        s.robot_config_deployed().unwrap(),
        s.robot_config_for_sim().unwrap()
    );
}

#[test]
fn the_default_robot_section_is_the_default_simulated_robot() {
    // `control::kinematics::MecanumConfig::default` and `[sim]`'s defaults describe one robot:
    // a scenario that sets neither gets no report, and one that changes a side gets one line.
    assert_eq!(with("").model_mismatches().unwrap(), []);
    let m = with("[robot.mecanum]\nlx = 0.075\n")
        .model_mismatches()
        .unwrap();
    assert_eq!(m.len(), 1, "{m:?}");
    assert_eq!(m[0].robot_field, "lx");
}

#[test]
fn a_bad_mecanum_section_is_an_error_naming_it() {
    let base = include_str!("../../scenarios/rect-square.toml");
    let e = Scenario::from_toml_str(
        &format!("{base}\n[robot.mecanum]\nwheel_radius = -1.0\n"),
        "t",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("mecanum") || e.contains("wheel_radius"), "{e}");
}

/// The approach MPC's boxes keep the planner's object clearance (the robots' radius and the
/// navigation's object margin), taken from the scenario, and a scenario file cannot set it
/// apart from them.
#[test]
fn the_approach_corridor_keeps_the_scenarios_object_clearance() {
    let s = with("[navigation]\nobject_margin = 0.03\n");
    let c = s.robot_config_deployed().unwrap();
    assert!((c.approach.corridor.object_clearance - (s.robots.radius + 0.03)).abs() < 1e-12);
    let e = Scenario::from_toml_str(
        &format!(
            "{}\n[robot.approach.corridor]\nobject_clearance = 0.5\n",
            include_str!("../../scenarios/rect-square.toml")
        ),
        "test",
    );
    assert!(e.is_err(), "object_clearance is not a field of the file");
}
