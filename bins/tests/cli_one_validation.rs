//! `check`, `run` and `launch` run one validation: a value `check` once accepted and `run` then
//! panicked on, idled with or mis-ran is refused by all three with the same message, and none
//! of them writes anything.

mod cli_support;

use cli_support::{builtin_text, cotransport, stderr, write};

/// `(file name, text, words the message must contain)`.
fn hostile_input_files() -> Vec<(&'static str, String, Vec<&'static str>)> {
    let circle = builtin_text("l-circle");
    let square = builtin_text("rect-square");
    let top = |line: &str| circle.replacen("\n[object]", &format!("\n{line}\n[object]"), 1);
    vec![
        ("period-neg.toml", top("organizer_period = -1.0"), vec!["organizer_period"]),
        ("period-nan.toml", top("organizer_period = nan"), vec!["organizer_period"]),
        ("period-huge.toml", top("organizer_period = 1e300"), vec!["organizer_period"]),
        ("hold-nan.toml", top("formation_min_hold = nan"), vec!["formation_min_hold"]),
        ("path-limit-nan.toml", top("path_error_limit = nan"), vec!["path_error_limit"]),
        ("loss.toml", format!("{circle}\n[network]\nloss = -0.5\n"), vec!["network", "loss"]),
        ("dt.toml", format!("{circle}\n[sim]\ndt_s = nan\n"), vec!["sim", "dt_s"]),
        (
            "force.toml",
            circle.replace("count = 3", "count = 3\nmax_force = nan"),
            vec!["robots.max_force"],
        ),
        (
            "lab-inf.toml",
            format!("{circle}\n[lab]\nmin = [-inf, -1.5]\nmax = [2.0, 1.5]\n"),
            vec!["lab"],
        ),
        (
            "heading.toml",
            circle.replace("follow_tangent = false", "follow_tangent = false\nheading = nan"),
            vec!["path.circle.heading"],
        ),
        (
            "big-object.toml",
            square.replace(
                "shape = { preset = \"rectangle\" }",
                "shape = { vertices = [[-2.5, -0.1], [2.5, -0.1], [2.5, 0.1], [-2.5, 0.1]] }\nmass = 1.0",
            ),
            vec!["path", "leaves the lab"],
        ),
        (
            "crowded.toml",
            square
                .replace("count = 4", "count = 5")
                .replace("min_distance = 0.30", "min_distance = 0.9")
                .replace("[0.9, -1.0, 1.5708]]", "[0.9, -1.0, 1.5708], [1.5, -1.0, 1.5708]]"),
            vec!["robots.count", "do not fit"],
        ),
        (
            "huge-lab.toml",
            format!("{circle}\n[lab]\nmin = [-200.0, -200.0]\nmax = [200.0, 200.0]\n"),
            vec!["navigation", "grid cells"],
        ),
        (
            "escape.toml",
            circle.replace("name = \"l-circle\"", "name = \"../../escape\""),
            vec!["name", "not a path"],
        ),
    ]
}

#[test]
fn the_edits_apply() {
    for (name, text, _) in hostile_input_files() {
        assert!(
            text != builtin_text("l-circle") && text != builtin_text("rect-square"),
            "{name}: edit did not apply"
        );
    }
}

#[test]
fn check_and_run_refuse_the_same_with_the_same_message() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, words) in hostile_input_files() {
        let path = write(dir.path(), name, &text);
        let path = path.to_str().unwrap();
        let check = cotransport(dir.path(), &["check", path]);
        let out = dir.path().join(format!("out-{name}"));
        let run = cotransport(dir.path(), &["run", path, "--out", out.to_str().unwrap()]);
        for (cmd, o) in [("check", &check), ("run", &run)] {
            assert_eq!(o.status.code(), Some(1), "{name}: {cmd}: {}", stderr(o));
            for w in &words {
                assert!(
                    stderr(o).contains(w),
                    "{name}: {cmd} lacks {w:?}: {}",
                    stderr(o)
                );
            }
        }
        assert_eq!(
            stderr(&check),
            stderr(&run),
            "{name}: check and run disagree"
        );
        assert!(!out.exists(), "{name}: run left {} behind", out.display());
    }
    // Nothing in the default output folder either, nor above the temporary folder.
    assert!(!dir.path().join("out").exists());
    assert!(!dir.path().join("../escape-force-seed1").exists());
}

#[cfg(feature = "lcm")]
#[test]
fn launch_refuses_the_same_before_starting_anything() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, _) in hostile_input_files() {
        let path = write(dir.path(), name, &text);
        let path = path.to_str().unwrap();
        let check = cotransport(dir.path(), &["check", path]);
        let out = dir.path().join(format!("lcm-{name}"));
        let launch = cotransport(
            dir.path(),
            &["launch", path, "--out", out.to_str().unwrap()],
        );
        assert_eq!(launch.status.code(), Some(1), "{name}: {}", stderr(&launch));
        assert_eq!(
            stderr(&check),
            stderr(&launch),
            "{name}: check and launch disagree"
        );
        assert!(
            !out.exists(),
            "{name}: launch left {} behind",
            out.display()
        );
    }
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.ends_with(".toml"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}
