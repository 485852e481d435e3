//! The workspace as the architecture tests read it: its root and the members of its manifest
//! (shared by crate_layers.rs and module_graph.rs).

use std::path::{Path, PathBuf};

/// The workspace root: the parent of this crate's directory.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate lives in the workspace")
        .to_path_buf()
}

/// The `members` of a root manifest's `[workspace]` (its text).
pub fn members(manifest: &str) -> Vec<String> {
    let value: toml::Value = manifest.parse().expect("the root Cargo.toml parses");
    value["workspace"]["members"]
        .as_array()
        .expect("the workspace lists its members")
        .iter()
        .map(|m| m.as_str().expect("a member is a path").to_string())
        .collect()
}
