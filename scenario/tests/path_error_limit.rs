//! The scenario's `path_error_limit` is the one path-error limit: validated at load (NaN never
//! switches the watch off) and handed to every robot's safety monitor.

use scenario::Scenario;

const GOOD: &str = include_str!("../../scenarios/rect-square.toml");

fn with_limit(value: &str) -> Result<Scenario, scenario::ScenarioError> {
    Scenario::from_toml_str(&format!("path_error_limit = {value}\n{GOOD}"), "test")
}

#[test]
fn non_positive_or_nan_limits_are_refused_at_load() {
    for bad in ["nan", "inf", "0.0", "-0.1"] {
        let e = with_limit(bad).expect_err(bad).to_string();
        assert!(e.contains("path_error_limit"), "{bad}: {e}");
    }
}

#[test]
fn the_limit_reaches_every_robots_safety_config() {
    let s = with_limit("0.07").unwrap();
    assert_eq!(
        s.robot_config_for_sim().unwrap().safety.path_error_limit_m,
        0.07
    );
    // Not given: the documented default, the same in both places.
    let s = Scenario::from_toml_str(GOOD, "test").unwrap();
    assert_eq!(s.path_error_limit, 0.15);
    assert_eq!(
        s.robot_config_for_sim().unwrap().safety.path_error_limit_m,
        0.15
    );
}

#[test]
fn a_second_limit_in_the_robots_safety_table_is_refused() {
    let text = format!("{GOOD}\n[robot.safety]\npath_error_limit_m = 0.1\n");
    let e = Scenario::from_toml_str(&text, "test")
        .unwrap_err()
        .to_string();
    assert!(e.contains("path_error_limit_m"), "{e}");
}
