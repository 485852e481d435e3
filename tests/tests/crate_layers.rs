//! The crate map of docs/architecture.md (§2, *Layout*) is the workspace as it is: every member
//! of the root `Cargo.toml` has its row, every row of a folder with a manifest is a member, and
//! "arrows only point down this table" — a crate's normal dependencies on other members are all
//! in rows above its own. Dev-dependencies may point anywhere (a crate's tests may use the
//! binaries' layers), so they are left out. A newcomer reads the layering from the table; this
//! keeps the table from drifting away from the manifests.

use std::collections::BTreeMap;
use std::fs;

#[path = "support/workspace.rs"]
mod workspace;
use workspace::{members, workspace_root};

/// The folders of the §2 table's rows, top to bottom: the first cell's `` `folder/` ``.
fn table_folders(doc: &str) -> Vec<String> {
    let section = doc
        .split("\n## ")
        .find(|s| s.starts_with("2. Layout"))
        .expect("docs/architecture.md has a section 2. Layout");
    section
        .lines()
        .filter_map(|line| {
            let cell = line.strip_prefix("| `")?;
            let folder = cell.split('`').next()?;
            folder.strip_suffix('/').map(str::to_string)
        })
        .collect()
}

/// The members `manifest` depends on in `[dependencies]` and in every
/// `[target.….dependencies]`, not in dev- or build-dependencies.
fn member_dependencies(manifest: &str, members: &[String]) -> Vec<String> {
    let value: toml::Value = manifest.parse().expect("a member's Cargo.toml parses");
    let mut tables: Vec<&toml::value::Table> = Vec::new();
    if let Some(t) = value.get("dependencies").and_then(|d| d.as_table()) {
        tables.push(t);
    }
    if let Some(targets) = value.get("target").and_then(|t| t.as_table()) {
        for target in targets.values() {
            if let Some(t) = target.get("dependencies").and_then(|d| d.as_table()) {
                tables.push(t);
            }
        }
    }
    let mut deps: Vec<String> = tables
        .iter()
        .flat_map(|t| t.keys())
        .filter(|name| members.contains(name))
        .cloned()
        .collect();
    deps.sort();
    deps.dedup();
    deps
}

/// What is wrong with the table against the members and their manifests (`manifests`: member →
/// its Cargo.toml text), one line each.
fn layering_errors(
    folders: &[String],
    members: &[String],
    manifests: &BTreeMap<String, String>,
) -> Vec<String> {
    let mut errors = Vec::new();
    let row: BTreeMap<&str, usize> = folders
        .iter()
        .enumerate()
        .map(|(i, f)| (f.as_str(), i))
        .collect();
    for m in members {
        if !row.contains_key(m.as_str()) {
            errors.push(format!("member `{m}` has no row in the table"));
        }
    }
    for f in folders {
        if manifests.contains_key(f) && !members.contains(f) {
            errors.push(format!("row `{f}/` has a manifest but is not a member"));
        }
    }
    for (m, manifest) in manifests {
        let Some(&own) = row.get(m.as_str()) else {
            continue;
        };
        for dep in member_dependencies(manifest, members) {
            match row.get(dep.as_str()) {
                Some(&at) if at < own => {}
                _ => errors.push(format!(
                    "`{m}` depends on `{dep}`, which is not above it in the table"
                )),
            }
        }
    }
    errors
}

#[test]
fn the_crate_map_is_the_workspace_and_its_arrows_point_down() {
    let root = workspace_root();
    let doc = fs::read_to_string(root.join("docs/architecture.md")).expect("docs/architecture.md");
    let manifest = fs::read_to_string(root.join("Cargo.toml")).expect("the root Cargo.toml");
    let members = members(&manifest);
    let manifests: BTreeMap<String, String> = members
        .iter()
        .map(|m| {
            let text = fs::read_to_string(root.join(m).join("Cargo.toml"))
                .unwrap_or_else(|e| panic!("{m}/Cargo.toml: {e}"));
            (m.clone(), text)
        })
        .collect();
    let folders = table_folders(&doc);
    assert!(
        folders.len() >= members.len(),
        "the table has {} rows for {} members",
        folders.len(),
        members.len()
    );
    let errors = layering_errors(&folders, &members, &manifests);
    assert!(
        errors.is_empty(),
        "docs/architecture.md §2 and the manifests disagree:\n{}",
        errors.join("\n")
    );
}

#[test]
fn an_arrow_pointing_up_and_a_missing_row_are_found() {
    let members: Vec<String> = ["low", "high", "new"].map(String::from).to_vec();
    let folders: Vec<String> = ["low", "high"].map(String::from).to_vec();
    let manifests = BTreeMap::from([
        (
            "low".to_string(),
            "[package]\nname = \"low\"\n[dependencies]\nhigh.workspace = true\n".to_string(),
        ),
        (
            "high".to_string(),
            "[package]\nname = \"high\"\n[dependencies]\nlow = { path = \"../low\" }\n\
             [dev-dependencies]\nnew.workspace = true\n"
                .to_string(),
        ),
        ("new".to_string(), "[package]\nname = \"new\"\n".to_string()),
    ]);
    let errors = layering_errors(&folders, &members, &manifests);
    assert_eq!(
        errors,
        vec![
            "member `new` has no row in the table".to_string(),
            "`low` depends on `high`, which is not above it in the table".to_string(),
        ]
    );
}

#[test]
fn target_dependencies_count_and_the_table_is_read_from_section_2() {
    let members: Vec<String> = ["a", "b"].map(String::from).to_vec();
    let manifest =
        "[package]\nname = \"b\"\n[target.'cfg(unix)'.dependencies]\na.workspace = true\n";
    assert_eq!(
        member_dependencies(manifest, &members),
        vec!["a".to_string()]
    );
    let doc = "# T\n\n## 1. Other\n\n| `x/` | no |\n\n## 2. Layout (crates)\n\n| folder | holds |\n|---|---|\n| `a/` | A |\n| `b/` (binary) | B |\n\n## 3. Next\n\n| `y/` | no |\n";
    assert_eq!(table_folders(doc), vec!["a".to_string(), "b".to_string()]);
}
