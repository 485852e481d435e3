//! `cotransport check` reports where the robot's own configuration (`[robot.mecanum]`, what a
//! robot on hardware drives by) differs from the robot `[sim]` models (docs/cli.md), and says
//! nothing when they agree; either way the scenario is valid (exit 0).

mod cli_support;

use cli_support::{builtin_text, cotransport, stderr, stdout, write};

#[test]
fn check_reports_a_mecanum_section_that_differs_from_the_simulator() {
    let dir = tempfile::tempdir().unwrap();
    let base = builtin_text("rect-square");
    let differs = write(
        dir.path(),
        "differs.toml",
        &format!(
            "{base}\n[robot.mecanum]\nwheel_radius = 0.04\nlx = 0.07\nly = 0.09\nmax_wheel_speed = 20.0\n"
        ),
    );
    let o = cotransport(dir.path(), &["check", differs.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("warning:"), "{out}");
    assert!(
        out.contains("[robot.mecanum] wheel_radius = 0.04 but [sim] wheel_radius_m = 0.03"),
        "{out}"
    );
    assert_eq!(
        out.matches("[robot.mecanum]").count(),
        2,
        "one line, and the heading: {out}"
    );

    let agrees = write(
        dir.path(),
        "agrees.toml",
        &format!(
            "{base}\n[robot.mecanum]\nwheel_radius = 0.03\nlx = 0.07\nly = 0.09\nmax_wheel_speed = 20.0\n"
        ),
    );
    let o = cotransport(dir.path(), &["check", agrees.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stdout(&o).contains("warning"), "{}", stdout(&o));
}
