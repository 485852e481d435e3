//! Fuzzing the LCM log reader and the recording rebuild from the corpus kept in the repo
//! (`fuzz/corpus/lcmlog/`: a small recording, the same signed with `keyed.key`, one with
//! trailing garbage): every entry is replayed, then mutated at the byte level and read again —
//! events or a typed error, a run log or a typed error, never a panic. Bounded, so it runs in
//! CI as a normal test; `fuzz/` holds cargo-fuzz targets for longer runs.

#[path = "../../fuzz/mutate.rs"]
mod mutate;

use comms::auth::RunKey;
use mutate::{mutate, mutation};
use proptest::prelude::*;
use runlog::recording::{RebuildOptions, parse_log, run_log_from_events};
use std::path::PathBuf;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/lcmlog")
}

fn corpus() -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "lcmlog"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    out.sort();
    out
}

fn key() -> RunKey {
    RunKey::from_file(&dir().join("keyed.key")).unwrap()
}

/// Reads and rebuilds `bytes` with and without the key; returns whether the run completed.
fn read(bytes: &[u8], key: &RunKey) -> Option<bool> {
    let read = parse_log(bytes, "fuzz").ok()?;
    let mut completed = None;
    for k in [None, Some(key)] {
        let opts = RebuildOptions {
            key: k,
            run_id: None,
            roster: None,
            ..Default::default()
        };
        if let Ok(r) = run_log_from_events(&read.events, "fuzz", opts) {
            completed = Some(r.log.outcome.success);
        }
    }
    completed
}

#[test]
fn the_corpus_replays() {
    let key = key();
    let corpus = corpus();
    assert_eq!(
        corpus.len(),
        3,
        "{:?}",
        corpus.iter().map(|c| &c.0).collect::<Vec<_>>()
    );
    for (name, bytes) in &corpus {
        let read = parse_log(bytes, name).unwrap();
        let k = name.starts_with("keyed").then_some(&key);
        let r = run_log_from_events(
            &read.events,
            name,
            RebuildOptions {
                key: k,
                run_id: None,
                roster: None,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(r.log.outcome.success, "{name}: {:?}", r.log.outcome);
        assert_eq!(r.log.samples.len(), 20, "{name}");
        assert_eq!(read.skipped.is_empty(), !name.contains("garbage"), "{name}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Mutated recordings read and rebuild, or fail with a typed error.
    #[test]
    fn mutated_recordings_never_panic(
        pick in any::<prop::sample::Index>(),
        other in any::<prop::sample::Index>(),
        mutations in prop::collection::vec(mutation(), 1..6),
    ) {
        let corpus = corpus();
        let mut bytes = corpus[pick.index(corpus.len())].1.clone();
        let other = &corpus[other.index(corpus.len())].1;
        for m in &mutations {
            mutate(&mut bytes, m, other);
        }
        let _ = read(&bytes, &key());
    }

    /// A byte changed in a signed recording never makes a forged completion: read with the
    /// key, the run completes only as the genuine one did (or the change made it unreadable
    /// or lost events).
    #[test]
    fn a_changed_signed_event_never_counts(at in any::<prop::sample::Index>(), bit in 0u8..8) {
        let corpus = corpus();
        let (_, genuine) = corpus.iter().find(|c| c.0.starts_with("keyed")).unwrap();
        let mut bytes = genuine.clone();
        let i = at.index(bytes.len());
        bytes[i] ^= 1 << bit;
        let Ok(read) = parse_log(&bytes, "fuzz") else { return Ok(()) };
        let k = key();
        if let Ok(r) = run_log_from_events(&read.events, "fuzz", RebuildOptions { key: Some(&k), ..Default::default() }) {
            prop_assert!(r.log.samples.len() <= 20);
            prop_assert!(r.log.samples.iter().all(|s| s.object[0] >= 0.0 && s.object[0] <= 0.2 + 1e-12));
        }
    }
}
