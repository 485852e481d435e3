//! Scenario names become folder names (`out/NAME-force-seed1/`, `batch --out DIR/NAME-…`), so a
//! name must be a plain file name that cannot leave the folder it is put in.

use crate::ScenarioError;

/// Longest name accepted, bytes: the run folder adds at most ~45 bytes
/// (`-geometric-seed18446744073709551615-lcm`) and file systems allow 255.
pub const MAX_NAME_LEN: usize = 128;

/// `Ok(())` when `name` is a plain file name: not empty, at most [`MAX_NAME_LEN`] bytes, no path
/// separator (`/`, `\`), no drive colon, no `..`, no control character, no surrounding blanks.
pub fn check_name(name: &str) -> Result<(), ScenarioError> {
    let bad = |why: &str| Err(ScenarioError::invalid("name", format!("{name:?} {why}")));
    if name.trim().is_empty() {
        return bad("must not be empty");
    }
    if name.trim() != name {
        return bad("must not begin or end with a blank");
    }
    if name.len() > MAX_NAME_LEN {
        return bad(&format!("is longer than {MAX_NAME_LEN} bytes"));
    }
    if let Some(c) = name.chars().find(|c| matches!(c, '/' | '\\' | ':')) {
        return bad(&format!(
            "contains {c:?}: a name is a plain file name, not a path"
        ));
    }
    if name.contains("..") {
        return bad("contains \"..\": a name is a plain file name, not a path");
    }
    if name.chars().any(char::is_control) {
        return bad("contains a control character");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn paths_and_odd_names_are_refused() {
        for name in [
            "",
            "  ",
            "../../escape",
            "..",
            "/tmp/abs",
            "a/b",
            "a\\b",
            "C:x",
            "tab\there",
            "nul\0",
            " padded",
            &"x".repeat(MAX_NAME_LEN + 1),
        ] {
            let e = check_name(name).expect_err(name);
            assert!(e.to_string().contains("name"), "{e}");
        }
    }

    #[test]
    fn ordinary_names_pass() {
        for name in ["rect-square", "l-circle", "run 2", "ü-form.v2", "a.b"] {
            check_name(name).unwrap();
        }
    }

    proptest! {
        /// Whatever is accepted stays one component inside its parent folder.
        #[test]
        fn accepted_names_never_leave_the_folder(name in "\\PC{0,40}") {
            if check_name(&name).is_ok() {
                let p = std::path::Path::new("out").join(format!("{name}-force-seed1"));
                let comps: Vec<_> = p.components().collect();
                prop_assert_eq!(comps.len(), 2);
                prop_assert!(matches!(comps[1], std::path::Component::Normal(_)));
            }
        }
    }
}
