//! Fuzzing the wire decoder from the corpus kept in the repo (`fuzz/corpus/wire/`: one encoded
//! message of every type, plus damaged ones): every entry is replayed, then mutated — bit flips,
//! overwritten, inserted and removed bytes, cuts, splices of two entries — and the decoder must
//! return a message or a typed error, never panic. A bounded number of cases, so it runs in CI
//! as a normal test; `fuzz/` holds cargo-fuzz targets for longer runs on the same corpus.

#[path = "../../fuzz/mutate.rs"]
mod mutate;

use comms::wire::{DecodeError, decode_message};
use mutate::{mutate, mutation};
use proptest::prelude::*;
use std::path::PathBuf;

fn corpus() -> Vec<(String, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/wire");
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let p = e.unwrap().path();
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

#[test]
fn the_corpus_replays_and_covers_every_message_type() {
    let corpus = corpus();
    let mut kinds = std::collections::BTreeSet::new();
    for (name, bytes) in &corpus {
        match decode_message(bytes) {
            Ok((_, m)) => {
                // Valid entries are named after their type.
                assert_eq!(name.trim_end_matches(".bin"), m.kind(), "{name}");
                kinds.insert(m.kind());
            }
            Err(e) => assert!(
                matches!(
                    e,
                    DecodeError::Truncated { .. } | DecodeError::TrailingBytes(..)
                ) || bytes.is_empty(),
                "{name}: {e}"
            ),
        }
    }
    assert_eq!(
        kinds.len(),
        10,
        "one valid entry per message type: {kinds:?}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Mutated corpus entries (up to four mutations each) decode or fail with a typed error.
    #[test]
    fn mutated_corpus_entries_never_panic(
        pick in any::<prop::sample::Index>(),
        other in any::<prop::sample::Index>(),
        mutations in prop::collection::vec(mutation(), 1..5),
    ) {
        let corpus = corpus();
        let mut bytes = corpus[pick.index(corpus.len())].1.clone();
        let other = &corpus[other.index(corpus.len())].1;
        for m in &mutations {
            mutate(&mut bytes, m, other);
        }
        if let Ok((h, m)) = decode_message(&bytes) {
            // Whatever decodes is a valid message: it encodes, and that encoding is canonical
            // (it decodes and encodes back to itself).
            let again = comms::wire::encode_message(&h, &m).unwrap();
            let (h2, m2) = decode_message(&again).unwrap();
            prop_assert_eq!(&comms::wire::encode_message(&h2, &m2).unwrap(), &again);
            // It is these very bytes, but where the format leaves a field free: the pose of an
            // object the frame does not see (other senders leave NaN or anything there).
            if again != bytes {
                prop_assert!(
                    matches!(&m, comms::Message::Tracking(t) if t.object.is_none()),
                    "{m:?} encodes to other bytes"
                );
            }
        }
    }
}
