//! Running the built `cotransport` binary, and scenario files derived from the built-in ones.

#![allow(dead_code)] // Each test file uses a different part of this helper.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `cotransport ARGS…` in `cwd` and waits for it.
pub fn cotransport(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cotransport"))
        .args(args)
        .current_dir(cwd)
        // Only errors on stderr, so the messages the tests look for are not drowned in warnings.
        .env("RUST_LOG", "error")
        .output()
        .expect("the cotransport binary was built by cargo for this test")
}

/// Standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The TOML text of a built-in scenario.
pub fn builtin_text(name: &str) -> &'static str {
    scenario::builtin::BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .unwrap_or_else(|| panic!("no built-in scenario {name}"))
}

/// A built-in scenario's text with its `time_limit` line replaced, so a test can afford it.
pub fn short_variant(name: &str, time_limit: f64) -> String {
    let text = builtin_text(name);
    assert!(
        text.lines().any(|l| l.starts_with("time_limit")),
        "{name} has no top-level time_limit line to shorten"
    );
    text.lines()
        .map(|l| {
            if l.starts_with("time_limit") {
                format!("time_limit = {time_limit:?}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Writes `text` to `dir/file` and returns the path.
pub fn write(dir: &Path, file: &str, text: &str) -> PathBuf {
    let p = dir.join(file);
    std::fs::write(&p, text).expect("the temporary folder is writable");
    p
}

/// The four built-in scenarios' names.
pub fn builtin_names() -> Vec<&'static str> {
    scenario::builtin::BUILTIN.iter().map(|(n, _)| *n).collect()
}

/// Runs bins/tests/check_mcap.py (Python's `mcap`, a reader independent of the writer) on a
/// run folder: its output, or `None` with the skip printed when python or its `mcap` is missing.
pub fn python_check(run: &Path) -> Option<Output> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/check_mcap.py");
    let o = Command::new("python3")
        .arg(script)
        .arg(run)
        .output()
        .map_err(|e| eprintln!("SKIPPED: python3 cannot be started ({e})"))
        .ok()?;
    if o.status.code() == Some(77) {
        eprintln!("SKIPPED: {}", String::from_utf8_lossy(&o.stderr).trim());
        return None;
    }
    Some(o)
}
