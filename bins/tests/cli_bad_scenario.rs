//! A bad scenario file is refused by `check` and by `run` with a message naming what is wrong,
//! exit status ≠ 0, and `run` leaves no output behind.

mod cli_support;

use cli_support::{builtin_text, cotransport, stderr, write};

/// `(file name, text, words the error message must contain)`.
fn bad_files() -> Vec<(&'static str, String, Vec<&'static str>)> {
    let base = builtin_text("rect-square");
    vec![
        (
            "unknown-field.toml",
            base.replace("[object]\n", "[object]\ncolour = \"red\"\n"),
            vec!["unknown field", "colour"],
        ),
        (
            "bad-polygon.toml",
            base.replace(
                "shape = { preset = \"rectangle\" }",
                // A bow tie: its edges cross.
                "shape = { vertices = [[0.0, 0.0], [0.5, 0.4], [0.5, 0.0], [0.0, 0.4]] }\nmass = 0.5",
            ),
            vec!["object.shape.vertices"],
        ),
        (
            "too-few-robots.toml",
            base.replace("count = 4", "count = 2").replace(
                "start = [[-0.9, -1.0, 1.5708], [-0.3, -1.0, 1.5708], [0.3, -1.0, 1.5708], [0.9, -1.0, 1.5708]]",
                "start = [[-0.9, -1.0, 1.5708], [0.9, -1.0, 1.5708]]",
            ),
            vec!["robots.count", "at least 3"],
        ),
        (
            "syntax.toml",
            base.replace("[object]\n", "[object\n"),
            vec!["syntax.toml"],
        ),
    ]
}

#[test]
fn the_edits_apply() {
    // Guards the tests below against a scenario file change that makes a replace a no-op.
    for (name, text, _) in bad_files() {
        assert_ne!(
            text,
            builtin_text("rect-square"),
            "{name}: edit did not apply"
        );
    }
}

#[test]
fn check_refuses_bad_files_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, words) in bad_files() {
        let path = write(dir.path(), name, &text);
        let o = cotransport(dir.path(), &["check", path.to_str().unwrap()]);
        let err = stderr(&o);
        assert!(!o.status.success(), "{name}: check succeeded");
        assert!(err.starts_with("error:"), "{name}: {err}");
        for w in words {
            assert!(err.contains(w), "{name}: message lacks {w:?}: {err}");
        }
    }
}

#[test]
fn run_refuses_bad_files_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, words) in bad_files() {
        let path = write(dir.path(), name, &text);
        let out = dir.path().join(format!("out-{name}"));
        let o = cotransport(
            dir.path(),
            &[
                "run",
                path.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        );
        let err = stderr(&o);
        assert!(!o.status.success(), "{name}: run succeeded");
        for w in words {
            assert!(err.contains(w), "{name}: message lacks {w:?}: {err}");
        }
        assert!(!out.exists(), "{name}: run left {} behind", out.display());
    }
    // Nor did anything land in the default output folder.
    assert!(!dir.path().join("out").exists());
}

#[test]
fn missing_file_and_unknown_name_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let o = cotransport(dir.path(), &["check", "no-such-file.toml"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no-such-file.toml"), "{}", stderr(&o));
    let o = cotransport(dir.path(), &["run", "no-such-scenario"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("no built-in scenario"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.path().join("out").exists());
}

#[test]
fn check_accepts_the_builtin_scenarios_and_their_files() {
    let dir = tempfile::tempdir().unwrap();
    for name in cli_support::builtin_names() {
        let o = cotransport(dir.path(), &["check", name]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/");
        let o = cotransport(dir.path(), &["check", &format!("{file}{name}.toml")]);
        assert!(o.status.success(), "{name}.toml: {}", stderr(&o));
        assert!(cli_support::stdout(&o).starts_with(&format!("scenario {name}: ok")));
    }
}
