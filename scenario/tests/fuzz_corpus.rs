//! Fuzzing the scenario parser from the corpus kept in the repo (`fuzz/corpus/scenario/`: the
//! built-in scenarios and the short LCM one): every entry is replayed, then mutated — a number
//! replaced by an extreme or non-finite value, a line dropped or doubled, bytes changed — and
//! parsing, validating and building the object and the path must give a scenario or a typed
//! error, never a panic. Bounded, so it runs in CI as a normal test.

#[path = "../../fuzz/mutate.rs"]
mod mutate;

use mutate::{mutate, mutation};
use proptest::prelude::*;
use scenario::Scenario;
use std::path::PathBuf;

fn corpus() -> Vec<(String, String)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/scenario");
    let mut out: Vec<(String, String)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read_to_string(&p).unwrap())
        })
        .collect();
    out.sort();
    out
}

/// Values a user (or an intruder) may write where a number goes.
const EXTREMES: [&str; 12] = [
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "-0.0",
    "1e300",
    "-1e300",
    "1e-320",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
];

/// Parses, validates and builds what every command builds first; panics only on a bug.
fn exercise(text: &str) -> Result<(), scenario::ScenarioError> {
    let s = Scenario::from_toml_str(text, "fuzz")?;
    s.object()?;
    s.path_poses()?;
    Ok(())
}

/// The `k`-th number-looking token of `text` replaced by `value`.
fn replace_number(text: &str, k: usize, value: &str) -> String {
    let is_num = |c: char| c.is_ascii_digit() || c == '.' || c == '-' || c == 'e' || c == '+';
    let mut spans = Vec::new();
    let mut start = None;
    for (i, c) in text.char_indices() {
        match (start, is_num(c)) {
            (None, true) if c.is_ascii_digit() || c == '-' => start = Some(i),
            (Some(s), false) => {
                spans.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        spans.push((s, text.len()));
    }
    if spans.is_empty() {
        return text.to_owned();
    }
    let (a, b) = spans[k % spans.len()];
    format!("{}{value}{}", &text[..a], &text[b..])
}

#[test]
fn the_corpus_replays() {
    let corpus = corpus();
    assert!(corpus.len() >= 5);
    for (name, text) in &corpus {
        exercise(text).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// Numbers replaced by extremes, lines dropped or doubled: a scenario or a typed error.
    #[test]
    fn mutated_scenarios_never_panic(
        pick in any::<prop::sample::Index>(),
        edits in prop::collection::vec((any::<usize>(), 0..EXTREMES.len(), 0u8..4), 1..4),
    ) {
        let corpus = corpus();
        let mut text = corpus[pick.index(corpus.len())].1.clone();
        for (k, v, kind) in edits {
            text = match kind {
                0 | 1 => replace_number(&text, k, EXTREMES[v]),
                2 => {
                    let lines: Vec<&str> = text.lines().collect();
                    let drop = k % lines.len().max(1);
                    lines.iter().enumerate().filter(|(i, _)| *i != drop).map(|(_, l)| *l).collect::<Vec<_>>().join("\n")
                }
                _ => {
                    let lines: Vec<&str> = text.lines().collect();
                    let twice = k % lines.len().max(1);
                    let mut out: Vec<&str> = lines.clone();
                    if let Some(l) = lines.get(twice) {
                        out.insert(twice, l);
                    }
                    out.join("\n")
                }
            };
        }
        let _ = exercise(&text);
    }

    /// Byte-level mutations (the text need not stay UTF-8 or TOML).
    #[test]
    fn mutated_bytes_never_panic(
        pick in any::<prop::sample::Index>(),
        other in any::<prop::sample::Index>(),
        mutations in prop::collection::vec(mutation(), 1..5),
    ) {
        let corpus = corpus();
        let mut bytes = corpus[pick.index(corpus.len())].1.clone().into_bytes();
        let other = corpus[other.index(corpus.len())].1.as_bytes();
        for m in &mutations {
            mutate(&mut bytes, m, other);
        }
        let _ = exercise(&String::from_utf8_lossy(&bytes));
    }
}

#[test]
fn numbers_are_found_and_replaced() {
    assert_eq!(
        replace_number("a = 1.5\nb = -2", 0, "nan"),
        "a = nan\nb = -2"
    );
    assert_eq!(
        replace_number("a = 1.5\nb = -2", 1, "inf"),
        "a = 1.5\nb = inf"
    );
}
