//! The README stays readable in two minutes: its status table's cells short (the figure and the
//! command), no commit hashes or issue numbers anywhere in it, and the first screen's two
//! commands the ones a newcomer types (CI runs the second one). The code and docs/ cite no issue
//! numbers and no audit either: a reader of the repository has neither the tracker nor the audit,
//! so a comment says why in plain words and cites files that are here.

use std::path::{Path, PathBuf};

const README: &str = include_str!("../../README.md");

/// Longest cell of the status table, characters.
const MAX_CELL: usize = 160;

/// Lines shown on a first screen.
const FIRST_SCREEN: usize = 30;

/// The cells of the *Status* section's table, header and separator left out.
fn status_cells() -> Vec<Vec<String>> {
    let section = README
        .split("\n## ")
        .find(|s| s.starts_with("Status\n"))
        .expect("the README has a Status section");
    let rows: Vec<&str> = section.lines().filter(|l| l.starts_with('|')).collect();
    assert!(rows.len() > 2, "the Status section has no table");
    rows[2..]
        .iter()
        .map(|row| {
            row.trim()
                .trim_matches('|')
                .split(" | ")
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect()
}

/// Words of `text` that look like commit hashes: 7 to 40 lower-case hex digits, with a digit and a
/// letter.
fn hashes(text: &str) -> Vec<&str> {
    text.split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|w| {
            (7..=40).contains(&w.len())
                && w.chars().all(|c| matches!(c, '0'..='9' | 'a'..='f'))
                && w.chars().any(|c| c.is_ascii_digit())
                && w.chars().any(|c| c.is_ascii_alphabetic())
        })
        .collect()
}

/// References to issues: `issue 12`, `issues 3`, `#12`.
fn issue_references(text: &str) -> Vec<String> {
    let mut found = issue_words(text);
    found.extend(hash_numbers(text));
    found
}

/// `issue 12`, `issues 3`, `Issue #4`: the word followed by a number.
fn issue_words(text: &str) -> Vec<String> {
    let lower = text.to_lowercase();
    lower
        .match_indices("issue")
        .filter(|(i, _)| {
            let rest = lower[i + 5..].trim_start_matches('s').trim_start();
            rest.trim_start_matches('#')
                .starts_with(|c: char| c.is_ascii_digit())
        })
        .map(|(i, _)| lower[i..].chars().take(20).collect())
        .collect()
}

/// `#12`: a hash followed by a digit.
fn hash_numbers(text: &str) -> Vec<String> {
    text.match_indices('#')
        .filter(|(i, _)| text[i + 1..].starts_with(|c: char| c.is_ascii_digit()))
        .map(|(i, _)| text[i..].chars().take(8).collect())
        .collect()
}

/// The workspace's root (this crate's parent).
fn workspace_root() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).to_path_buf()
}

/// Every `*.rs` file under `dir`, build output (`target/`, also `fuzz/target/`) and hidden
/// folders (`.git/`) left out.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    for entry in entries {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy();
        if path.is_dir() {
            if name != "target" && !name.starts_with('.') {
                rust_files(&path, out);
            }
        } else if name.ends_with(".rs") {
            out.push(path);
        }
    }
}

/// `file:line: text` for each line of `text` that cites an issue number or "the audit". In code,
/// `#` and a digit is an issue only in a comment: string literals hold `{id:#05x}`, `&#39;`
/// and colours such as `#222`.
fn provenance_lines(file: &str, text: &str, code: bool) -> Vec<String> {
    text.lines()
        .enumerate()
        .filter(|(_, line)| {
            let hashes = !code || line.trim_start().starts_with("//");
            !issue_words(line).is_empty()
                || (hashes && !hash_numbers(line).is_empty())
                || line.to_lowercase().contains("the audit")
        })
        .map(|(i, line)| format!("{file}:{}: {}", i + 1, line.trim()))
        .collect()
}

#[test]
fn status_cells_are_short_and_carry_a_command() {
    let rows = status_cells();
    for row in &rows {
        assert_eq!(row.len(), 3, "a status row has three cells: {row:?}");
        for cell in row {
            let n = cell.chars().count();
            assert!(
                n <= MAX_CELL,
                "a status cell has {n} characters (at most {MAX_CELL}): {cell}"
            );
        }
        let command = &row[2];
        assert!(
            command.starts_with("`cargo ") || command.starts_with("`scripts/"),
            "the last cell is the command that measures the row: {command}"
        );
    }
}

#[test]
fn no_commit_hashes_or_issue_numbers() {
    assert_eq!(
        hashes(README),
        Vec::<&str>::new(),
        "commit hashes in the README"
    );
    assert_eq!(
        issue_references(README),
        Vec::<String>::new(),
        "issue numbers in the README"
    );
}

#[test]
fn the_checks_find_what_they_look_for() {
    // The detectors themselves, on text that has what the README must not.
    assert_eq!(
        hashes("against main (e70dea6) and 9eee0fb."),
        ["e70dea6", "9eee0fb"]
    );
    assert!(hashes("a decade, 1234567 runs, facade, Ed25519").is_empty());
    assert_eq!(issue_references("as in issue 17 and #23").len(), 2);
    assert!(issue_references("the issues of a robot; # heading").is_empty());
    let code =
        "// as in issue 17\n// see #23\nlet c = \"#222\";\n/// The audit's failure: x\nfn f() {}";
    assert_eq!(
        provenance_lines("f.rs", code, true),
        [
            "f.rs:1: // as in issue 17",
            "f.rs:2: // see #23",
            "f.rs:4: /// The audit's failure: x"
        ]
    );
    assert_eq!(provenance_lines("f.md", "colour #222", false).len(), 1);
    assert!(provenance_lines("f.rs", "fn the_audit_cases() {}", true).is_empty());
}

/// The code and docs/ say why in plain words: no `issue N`, `#N` or "the audit" (this file holds
/// the detectors' examples and is left out).
#[test]
fn no_issue_numbers_or_audit_in_code_or_docs() {
    let root = workspace_root();
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    assert!(files.len() > 100, "only {} .rs files found", files.len());
    let docs = std::fs::read_dir(root.join("docs")).unwrap();
    let mut md: Vec<PathBuf> = docs
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    assert!(md.len() > 10, "only {} docs/*.md found", md.len());
    files.append(&mut md);
    files.sort();
    let this = Path::new("tests/tests/readme.rs");
    let mut found = Vec::new();
    for path in &files {
        let rel = path.strip_prefix(&root).unwrap();
        if rel == this {
            continue;
        }
        let text = std::fs::read_to_string(path).unwrap();
        let code = rel.extension().is_some_and(|x| x == "rs");
        found.extend(provenance_lines(&rel.display().to_string(), &text, code));
    }
    assert!(
        found.is_empty(),
        "issue numbers or the audit cited (say why instead):\n{}",
        found.join("\n")
    );
}

#[test]
fn the_first_screen_keeps_the_newcomer_commands() {
    let first: Vec<&str> = README.lines().take(FIRST_SCREEN).collect();
    for command in [
        "cargo run --release -p cotransport -- run",
        "cargo test --workspace",
    ] {
        assert!(
            first.iter().any(|l| l.trim_start().starts_with(command)),
            "the first {FIRST_SCREEN} lines of the README do not start a line with `{command}`"
        );
    }
    // CI runs the README's test command: keep the two in step.
    let ci = include_str!("../../.ci/run");
    assert!(
        ci.lines()
            .any(|l| l.trim_start().starts_with("cargo test --workspace")),
        ".ci/run does not run the README's test command"
    );
}

#[test]
fn a_what_next_section_names_the_three_next_steps() {
    let section = README
        .split("\n## ")
        .find(|s| s.starts_with("What next\n"))
        .expect("the README has a What next section");
    for step in ["scenario", "organizer", "robot"] {
        assert!(section.contains(step), "What next does not mention {step}");
    }
}
