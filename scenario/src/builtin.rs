//! The paper's four experiments (docs/architecture.md §7), compiled in from `scenarios/*.toml` so
//! that the default run needs no file and the files in the repository are the ones tested.

use crate::{Scenario, ScenarioError};

/// `(name, TOML text)` of every built-in scenario.
pub const BUILTIN: [(&str, &str); 4] = [
    (
        "rect-square",
        include_str!("../../scenarios/rect-square.toml"),
    ),
    ("plus-sine", include_str!("../../scenarios/plus-sine.toml")),
    ("t-edgy", include_str!("../../scenarios/t-edgy.toml")),
    ("l-circle", include_str!("../../scenarios/l-circle.toml")),
];

/// The scenario the default run uses.
pub const DEFAULT: &str = "rect-square";

/// A built-in scenario by name.
pub fn builtin(name: &str) -> Result<Scenario, ScenarioError> {
    let (_, text) = BUILTIN.iter().find(|(n, _)| *n == name).ok_or_else(|| {
        let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
        ScenarioError::invalid(
            "scenario",
            format!("no built-in scenario {name:?}; known: {names:?}"),
        )
    })?;
    Scenario::from_toml_str(text, &format!("built-in {name}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_builtin_scenarios_validate() {
        for (name, _) in BUILTIN {
            let s = builtin(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(s.name, name);
        }
    }
}
