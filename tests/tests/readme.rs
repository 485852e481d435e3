//! The README stays readable in two minutes: its status table's cells short (the figure and the
//! command), no commit hashes or issue numbers anywhere in it, and the first screen's two
//! commands the ones a newcomer types (CI runs the second one).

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
    let mut found = Vec::new();
    let lower = text.to_lowercase();
    for (i, _) in lower.match_indices("issue") {
        let rest = lower[i + 5..].trim_start_matches('s').trim_start();
        if rest.starts_with(|c: char| c.is_ascii_digit()) {
            found.push(lower[i..(i + 20).min(lower.len())].to_string());
        }
    }
    for (i, _) in text.match_indices('#') {
        if text[i + 1..].starts_with(|c: char| c.is_ascii_digit()) {
            found.push(text[i..(i + 8).min(text.len())].to_string());
        }
    }
    found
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
