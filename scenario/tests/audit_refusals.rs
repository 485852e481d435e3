//! Values `check` once accepted while `run` or `launch` then panicked, idled or mis-ran: each
//! is now refused on load (the one validation every command runs), naming the
//! field.

use scenario::Scenario;

const CIRCLE: &str = include_str!("../../scenarios/l-circle.toml");
const SQUARE: &str = include_str!("../../scenarios/rect-square.toml");

/// `base` with `line` added at the top level (before the first section).
fn top(base: &str, line: &str) -> String {
    base.replacen("\n[object]", &format!("\n{line}\n[object]"), 1)
}

/// `base` with a whole section appended.
fn section(base: &str, text: &str) -> String {
    format!("{base}\n{text}\n")
}

fn refused(text: &str, words: &[&str]) {
    let e = match Scenario::from_toml_str(text, "test") {
        Ok(_) => panic!("accepted, expected an error naming {words:?}"),
        Err(e) => e.to_string(),
    };
    for w in words {
        assert!(e.contains(w), "message lacks {w:?}: {e}");
    }
}

#[test]
fn the_bases_load() {
    Scenario::from_toml_str(CIRCLE, "test").unwrap();
    Scenario::from_toml_str(SQUARE, "test").unwrap();
}

#[test]
fn organizer_period_out_of_range_is_refused_not_a_panic_later() {
    for v in ["-1.0", "nan", "1e300", "0.0", "inf"] {
        refused(
            &top(CIRCLE, &format!("organizer_period = {v}")),
            &["organizer_period"],
        );
    }
    // Longer than the run: no planning at all.
    refused(
        &top(
            &CIRCLE.replace("time_limit = 600.0", "time_limit = 5.0"),
            "organizer_period = 6.0",
        ),
        &["organizer_period", "time_limit"],
    );
}

#[test]
fn nan_never_switches_a_limit_off() {
    refused(
        &top(CIRCLE, "formation_min_hold = nan"),
        &["formation_min_hold"],
    );
    refused(
        &top(CIRCLE, "path_error_limit = nan"),
        &["path_error_limit"],
    );
    refused(
        &top(CIRCLE, "time_limit = nan").replace("time_limit = 600.0\n", ""),
        &["time_limit"],
    );
    refused(
        &CIRCLE.replace("count = 3", "count = 3\nmax_force = nan"),
        &["robots.max_force"],
    );
}

#[test]
fn network_sim_and_robot_sections_are_checked() {
    refused(
        &section(CIRCLE, "[network]\nloss = -0.1"),
        &["network", "loss"],
    );
    refused(
        &section(CIRCLE, "[network]\nloss = nan"),
        &["network", "loss"],
    );
    refused(&section(CIRCLE, "[sim]\ndt_s = nan"), &["sim", "dt_s"]);
    refused(
        &section(CIRCLE, "[sim]\npgs_sliding_rel_tol = nan"),
        &["sim", "pgs_sliding_rel_tol"],
    );
    refused(
        &section(CIRCLE, "[robot.modes]\nstandoff = nan"),
        &["robot", "standoff"],
    );
    refused(
        &section(CIRCLE, "[robot.safety]\nforce_limit_n = nan"),
        &["robot", "force_limit_n"],
    );
}

#[test]
fn an_infinite_lab_is_refused() {
    refused(
        &section(CIRCLE, "[lab]\nmin = [-inf, -1.5]\nmax = [2.0, 1.5]"),
        &["lab", "finite"],
    );
    refused(
        &section(CIRCLE, "[lab]\nmin = [-2.0, -1.5]\nmax = [nan, 1.5]"),
        &["lab"],
    );
}

#[test]
fn a_nan_heading_in_a_generated_path_is_refused() {
    refused(
        &CIRCLE.replace(
            "follow_tangent = false",
            "follow_tangent = false\nheading = nan",
        ),
        &["path.circle.heading"],
    );
}

#[test]
fn the_whole_object_must_stay_in_the_lab_along_the_whole_path() {
    // A 5 m bar in the 4 m lab, centroid well inside.
    let bar = SQUARE.replace(
        "shape = { preset = \"rectangle\" }",
        "shape = { vertices = [[-2.5, -0.1], [2.5, -0.1], [2.5, 0.1], [-2.5, 0.1]] }\nmass = 1.0",
    );
    refused(&bar, &["path", "leaves the lab"]);
    // Every centroid of the square path inside, but the object's far edge beyond x = 2 m.
    let wide = SQUARE.replace(
        "[0.175, -0.2, 0.0],\n  [0.175, 0.175, 0.0]",
        "[1.9, -0.2, 0.0],\n  [1.9, 0.175, 0.0]",
    );
    assert_ne!(wide, SQUARE);
    refused(&wide, &["path", "leaves the lab", "vertex"]);
}

#[test]
fn robots_that_do_not_fit_at_their_spacing_are_refused() {
    // Robots 0.9 m apart around a 560 × 320 mm box: every piece of its feasible set (one per
    // side) is shorter than 0.9 m and takes one robot, so there are 4 places for 5 robots.
    let text = SQUARE
        .replace("count = 4", "count = 5")
        .replace("min_distance = 0.30", "min_distance = 0.9")
        .replace(
            "[0.9, -1.0, 1.5708]]",
            "[0.9, -1.0, 1.5708], [1.5, -1.0, 1.5708]]",
        );
    refused(&text, &["robots.count", "do not fit", "at most 4"]);
}

#[test]
fn a_lab_too_large_for_the_navigation_grid_is_refused() {
    let text = section(
        CIRCLE,
        "[lab]\nmin = [-200.0, -200.0]\nmax = [200.0, 200.0]",
    );
    refused(&text, &["navigation", "grid cells"]);
}

#[test]
fn a_name_that_is_a_path_is_refused() {
    for name in ["../../escape", "/tmp/abs", "a/b", "..", "", "a\\\\b"] {
        let text = CIRCLE.replace("name = \"l-circle\"", &format!("name = \"{name}\""));
        refused(&text, &["name"]);
    }
}

#[test]
fn a_bad_negotiation_channel_is_refused() {
    refused(
        &section(CIRCLE, "[negotiation]\nchannel = \"\""),
        &["negotiation.channel"],
    );
    refused(
        &section(CIRCLE, "[negotiation]\nchannel = \"has space\""),
        &["negotiation.channel"],
    );
}

#[test]
fn a_standing_clearance_beyond_the_least_spacing_is_refused() {
    // Robots could never take places d_min apart when each keeps standing teammates farther.
    refused(
        &section(CIRCLE, "[robot.modes]\nobstacle_clearance = 0.35"),
        &["robot.modes.obstacle_clearance", "robots.min_distance"],
    );
    refused(
        &section(CIRCLE, "[robot.modes]\nobstacle_clearance = nan"),
        &["obstacle_clearance"],
    );
}

/// A star of `spikes` spikes (outer radius `outer`, inner `inner`) as a `vertices` shape line.
fn star(spikes: usize, outer: f64, inner: f64) -> String {
    let v: Vec<String> = (0..2 * spikes)
        .map(|i| {
            let r = if i % 2 == 0 { outer } else { inner };
            let a = std::f64::consts::PI * i as f64 / spikes as f64;
            format!("[{:.4}, {:.4}]", r * a.cos(), r * a.sin())
        })
        .collect();
    format!("shape = {{ vertices = [{}] }}\nmass = 0.5", v.join(", "))
}

#[test]
fn a_spiky_polygon_that_cannot_be_pushed_is_refused_with_the_cause() {
    let on_square = |shape: String| {
        SQUARE
            .replace("shape = { preset = \"rectangle\" }", &shape)
            .replace(
                "start = [[-0.9, -1.0, 1.5708], [-0.3, -1.0, 1.5708], [0.3, -1.0, 1.5708], [0.9, -1.0, 1.5708]]",
                "start = [[-1.7, -1.3, 1.5708], [-1.2, -1.3, 1.5708], [1.2, -1.3, 1.5708], [1.7, -1.3, 1.5708]]",
            )
    };
    // Notches narrower than a robot everywhere: no place to push from.
    refused(
        &on_square(star(12, 0.55, 0.3)),
        &["no feasible contact set"],
    );
    // Forty spikes: more vertices than a robot's controller takes.
    refused(
        &on_square(star(40, 0.7, 0.55)),
        &["robot", "80 vertices", "at most 64"],
    );
}
