//! `[object]` is the object as it is, `[object.prior]` what the robots are told, `[[floor.zones]]`
//! the floor's patches: parsed, handed to the simulator and refused, field named, when wrong.

use scenario::Scenario;

const SQUARE: &str = include_str!("../../scenarios/rect-square.toml");

/// rect-square with `lines` added to its `[object]` section and `tail` appended.
fn square_with(object_lines: &str, tail: &str) -> String {
    let text = SQUARE.replacen(
        "friction = 0.3\n",
        &format!("friction = 0.3\n{object_lines}\n"),
        1,
    );
    format!("{text}\n{tail}\n")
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

const ZONES: &str = "
[[floor.zones]]
vertices = [[0.0, -0.7], [0.6, -0.7], [0.6, 0.0], [0.0, 0.0]]
friction = 0.6

[[floor.zones]]
vertices = [[-0.7, 0.0], [0.0, 0.0], [0.0, 0.7], [-0.7, 0.7]]
friction = 0.15
";

#[test]
fn truth_prior_and_floor_reach_the_simulator_and_the_robots_apart() {
    let text = square_with(
        "center_of_mass = [0.03, 0.02]\n\n[object.prior]\nmass = 0.24\nfriction = 0.15",
        ZONES,
    );
    let s = Scenario::from_toml_str(&text, "test").unwrap();
    let object = s.object().unwrap();
    assert_eq!(object.mass, 0.48);
    assert_eq!(object.friction, 0.3);
    assert_eq!(
        [object.center_of_mass.x, object.center_of_mass.y],
        [0.03, 0.02]
    );
    // The truth is unchanged by the prior; the prior is its own load.
    let truth = s.object_load().unwrap();
    assert!((truth.friction_force - 0.3 * 0.48 * 9.81).abs() < 1e-12);
    let prior = s.prior_load().unwrap().expect("a prior was given");
    assert!((prior.friction_force - 0.15 * 0.24 * 9.81).abs() < 1e-12);
    assert!(
        (prior.friction_torque / prior.friction_force
            - truth.friction_torque / truth.friction_force)
            .abs()
            < 1e-12,
        "the same footprint"
    );
    // The simulator gets the truth: friction, centre of mass, patches.
    let p = s.sim_params().unwrap();
    assert_eq!(p.mu, 0.3);
    assert_eq!(p.center_of_mass_m, [0.03, 0.02]);
    assert_eq!(p.floor_zones.len(), 2);
    assert_eq!(p.floor_zones[1].friction, 0.15);
    assert_eq!(p.floor_zones, s.floor_zones());
    // Written back out and read again, nothing is lost.
    let again = Scenario::from_toml_str(&toml::to_string(&s).unwrap(), "again").unwrap();
    assert_eq!(again, s);
}

#[test]
fn without_a_prior_the_robots_know_only_the_shape() {
    let s = Scenario::from_toml_str(SQUARE, "test").unwrap();
    assert!(s.prior_load().unwrap().is_none());
    let p = s.sim_params().unwrap();
    assert!(p.uniform_object_and_floor(), "no patches, no offset");
    // Serialized without the new sections when they are absent.
    let text = toml::to_string(&s).unwrap();
    assert!(
        !text.contains("[floor") && !text.contains("[object.prior]") && !text.contains("center_of"),
        "{text}"
    );
}

#[test]
fn bad_patches_are_refused_with_the_zone_named() {
    let zone = |vertices: &str, friction: &str| {
        square_with(
            "",
            &format!("[[floor.zones]]\nvertices = {vertices}\nfriction = {friction}"),
        )
    };
    let square = "[[0.0, 0.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]]";
    Scenario::from_toml_str(&zone(square, "0.0"), "test").expect("ice is a floor");
    refused(
        &zone("[[1.5, 0.0], [2.5, 0.0], [2.5, 0.5], [1.5, 0.5]]", "0.4"),
        &["floor.zones[0].vertices", "vertex 1", "outside the lab"],
    );
    refused(
        &zone("[[0.0, 0.0], [0.5, 0.5], [0.5, 0.0], [0.0, 0.5]]", "0.4"),
        &["floor.zones[0].vertices", "not simple"],
    );
    refused(
        &zone("[[0.0, 0.0], [0.5, 0.0]]", "0.4"),
        &["floor.zones[0].vertices", "at least 3"],
    );
    refused(
        &zone("[[0.0, 0.0], [nan, 0.0], [0.5, 0.5]]", "0.4"),
        &["floor.zones[0].vertices", "non-finite"],
    );
    for mu in ["-0.1", "nan", "inf", "2.5"] {
        refused(&zone(square, mu), &["floor.zones[0].friction"]);
    }
    // The second of two, named by its index.
    let two = square_with(
        "",
        &format!(
            "[[floor.zones]]\nvertices = {square}\nfriction = 0.3\n\n[[floor.zones]]\nvertices = {square}\nfriction = -1.0"
        ),
    );
    refused(&two, &["floor.zones[1].friction"]);
    refused(
        &square_with(
            "",
            &format!("[[floor.zones]]\nvertices = {square}\nfriction = 0.3\nmu = 0.2"),
        ),
        &["mu"],
    );
}

#[test]
fn a_centre_of_mass_outside_the_footprint_or_beyond_what_the_floor_carries_is_refused() {
    // The 560 × 320 mm rectangle: inside it, a linear pressure carries offsets up to a sixth of
    // each side (about 9 cm along x, 5 cm along y).
    let com = |c: &str| square_with(&format!("center_of_mass = {c}"), "");
    Scenario::from_toml_str(&com("[0.08, 0.0]"), "test").unwrap();
    Scenario::from_toml_str(&com("[0.0304, 0.0304]"), "test").unwrap();
    refused(
        &com("[0.3, 0.0]"),
        &["object.center_of_mass", "strictly inside the footprint"],
    );
    refused(
        &com("[0.28, 0.0]"),
        &["object.center_of_mass", "strictly inside the footprint"],
    );
    refused(
        &com("[0.0, 0.1]"),
        &["object.center_of_mass", "negative", "at most"],
    );
    refused(&com("[nan, 0.0]"), &["object.center_of_mass", "finite"]);
    refused(&com("[0.0, inf]"), &["object.center_of_mass", "finite"]);
}

#[test]
fn arrays_of_the_wrong_length_are_refused_not_cut() {
    refused(
        &square_with("center_of_mass = [0.01, 0.0, 0.0]", ""),
        &["center_of_mass", "2 numbers", "got 3"],
    );
    refused(
        &square_with("center_of_mass = [0.01]", ""),
        &["center_of_mass", "2 numbers", "got 1"],
    );
    refused(
        &square_with(
            "",
            "[[floor.zones]]\nvertices = [[0.0, 0.0, 0.0], [0.5, 0.0], [0.5, 0.5]]\nfriction = 0.3",
        ),
        &["vertices", "vertex 0", "2 numbers", "got 3"],
    );
}

#[test]
fn a_bad_prior_is_refused_with_its_field_named() {
    let prior = |mass: &str, friction: &str| {
        square_with(
            &format!("\n[object.prior]\nmass = {mass}\nfriction = {friction}"),
            "",
        )
    };
    Scenario::from_toml_str(&prior("0.96", "0.0"), "test").expect("a frictionless belief");
    for m in ["0.0", "-0.5", "nan", "inf"] {
        refused(&prior(m, "0.3"), &["object.prior.mass"]);
    }
    for mu in ["-0.1", "nan", "inf"] {
        refused(&prior("0.48", mu), &["object.prior.friction"]);
    }
    refused(
        &square_with("\n[object.prior]\nmass = 0.48", ""),
        &["friction"],
    );
    refused(
        &square_with(
            "\n[object.prior]\nmass = 0.48\nfriction = 0.3\ncom = 1.0",
            "",
        ),
        &["com"],
    );
}

/// Dotted paths of every float under `v`.
fn floats(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
    match v {
        toml::Value::Float(_) => out.push(prefix.to_string()),
        toml::Value::Table(t) => {
            for (k, x) in t {
                floats(x, &format!("{prefix}.{k}"), out);
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                floats(x, &format!("{prefix}[{i}]"), out);
            }
        }
        _ => {}
    }
}

fn at<'a>(mut v: &'a mut toml::Value, path: &str) -> &'a mut toml::Value {
    for part in path.trim_start_matches('.').split('.') {
        let mut pieces = part.split('[');
        v = v.get_mut(pieces.next().unwrap()).unwrap();
        for i in pieces {
            v = v
                .get_mut(i.trim_end_matches(']').parse::<usize>().unwrap())
                .unwrap();
        }
    }
    v
}

#[test]
fn nan_or_infinity_in_any_new_field_is_refused_with_its_section_named() {
    let text = square_with(
        "center_of_mass = [0.03, 0.02]\n\n[object.prior]\nmass = 0.24\nfriction = 0.15",
        ZONES,
    );
    let s = Scenario::from_toml_str(&text, "test").unwrap();
    let v = toml::Value::try_from(&s).unwrap();
    let mut paths = Vec::new();
    floats(v.get("object").unwrap(), ".object", &mut paths);
    floats(v.get("floor").unwrap(), ".floor", &mut paths);
    // center_of_mass, friction, the prior's two; two patches of four vertices and a friction.
    assert_eq!(paths.len(), 2 + 1 + 2 + 2 * (4 * 2 + 1), "{paths:?}");
    for path in &paths {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut w = v.clone();
            *at(&mut w, path) = toml::Value::Float(bad);
            let section = if path.starts_with(".floor") {
                "floor.zones["
            } else {
                "object"
            };
            match Scenario::from_toml_str(&toml::to_string(&w).unwrap(), "test") {
                Ok(_) => panic!("{path} = {bad} accepted"),
                Err(e) => assert!(e.to_string().contains(section), "{path} = {bad}: {e}"),
            }
        }
    }
}

#[test]
fn the_belief_scenarios_load_under_their_own_names() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/belief");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(
                Some(s.name.as_str()),
                path.file_stem().and_then(|x| x.to_str())
            );
            n += 1;
        }
    }
    assert!(n >= 20, "{n} scenarios");
}
