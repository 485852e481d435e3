//! Bad scenario files give errors that name the offending field.

use scenario::Scenario;

const GOOD: &str = include_str!("../../scenarios/l-circle.toml");

fn err(text: &str) -> String {
    Scenario::from_toml_str(text, "test")
        .unwrap_err()
        .to_string()
}

#[test]
fn good_file_loads() {
    Scenario::from_toml_str(GOOD, "test").unwrap();
}

#[test]
fn unknown_field_is_named() {
    let text = GOOD.replace("friction = 0.3", "friction = 0.3\nfricton = 0.2");
    let e = err(&text);
    assert!(e.contains("fricton"), "{e}");
}

#[test]
fn too_few_robots() {
    let text = GOOD.replace("count = 3", "count = 2").replace(
        "start = [[-1.0, -1.2, 1.5708], [0.0, -1.25, 1.5708], [1.0, -1.2, 1.5708]]",
        "start = [[-1.0, -1.2, 1.5708], [0.0, -1.25, 1.5708]]",
    );
    let e = err(&text);
    assert!(
        e.contains("robots.count") && e.contains("at least 3"),
        "{e}"
    );
}

/// The team's capacity (64, the force allocation's and the wire's) loads; one more is refused
/// with the limit named.
#[test]
fn the_team_capacity_and_one_more() {
    let team = include_str!("../../scenarios/scale/team-64.toml");
    let s = Scenario::from_toml_str(team, "test").unwrap();
    assert_eq!(s.robots.count, 64);
    let one_more = team
        .replace("count = 64", "count = 65")
        .replace("start = [\n", "start = [\n  [0.0, -4.7, 1.5708],\n");
    let e = err(&one_more);
    assert!(
        e.contains("robots.count") && e.contains("at most 64") && e.contains("got 65"),
        "{e}"
    );
}

#[test]
fn negative_force_limit() {
    let text = GOOD.replace("count = 3", "count = 3\nmax_force = -5.0");
    let e = err(&text);
    assert!(e.contains("robots.max_force"), "{e}");
}

#[test]
fn self_intersecting_polygon_names_edges() {
    let text = GOOD.replace(
        "shape = { preset = \"l\" }",
        "shape = { vertices = [[0.0, 0.0], [0.3, 0.3], [0.3, 0.0], [0.0, 0.3]] }\nmass = 0.3",
    );
    let e = err(&text);
    assert!(
        e.contains("object.shape.vertices") && e.contains("edge 0"),
        "{e}"
    );
}

#[test]
fn vertex_shape_needs_mass() {
    let text = GOOD.replace(
        "shape = { preset = \"l\" }",
        "shape = { vertices = [[0.0, 0.0], [0.3, 0.0], [0.3, 0.3], [0.0, 0.3]] }",
    );
    assert!(err(&text).contains("object.mass"));
}

#[test]
fn robot_inside_object_is_rejected() {
    let text = GOOD.replace("[0.0, -1.25, 1.5708]", "[0.0, -0.4, 1.5708]");
    let e = err(&text);
    assert!(
        e.contains("robots.start[1]") && e.contains("overlaps the object"),
        "{e}"
    );
}

#[test]
fn path_outside_lab() {
    let text = GOOD.replace("radius = 0.4", "radius = 2.5");
    let e = err(&text);
    assert!(e.contains("leaves the lab"), "{e}");
}

#[test]
fn syntax_error_has_location() {
    let e = err("name = \"x\"\n[object\n");
    assert!(e.contains("line"), "{e}");
}
