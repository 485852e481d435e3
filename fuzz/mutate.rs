//! Byte-level mutations of fuzz corpus entries for the proptest fuzz tests (included by the
//! crates' `tests/fuzz_corpus.rs`): bit flips, overwritten, inserted and removed bytes, cuts and
//! splices of two entries, as a mutation-based fuzzer makes them.

use proptest::prelude::*;

/// One mutation of a corpus entry.
#[derive(Debug, Clone)]
pub enum Mutation {
    /// Flip bit `.1` of the byte at `.0`.
    Flip(prop::sample::Index, u8),
    /// Overwrite the byte at `.0`.
    Set(prop::sample::Index, u8),
    /// Insert bytes at `.0`.
    Insert(prop::sample::Index, Vec<u8>),
    /// Remove up to `.1` bytes at `.0`.
    Remove(prop::sample::Index, usize),
    /// Cut the entry at `.0`.
    Cut(prop::sample::Index),
    /// Keep the entry up to `.0`, then another entry from `.1` on.
    Splice(prop::sample::Index, prop::sample::Index),
}

/// Any one mutation.
pub fn mutation() -> impl Strategy<Value = Mutation> {
    use prop::sample::Index;
    prop_oneof![
        (any::<Index>(), 0u8..8).prop_map(|(i, b)| Mutation::Flip(i, b)),
        (any::<Index>(), any::<u8>()).prop_map(|(i, v)| Mutation::Set(i, v)),
        (any::<Index>(), prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(i, v)| Mutation::Insert(i, v)),
        (any::<Index>(), 1usize..16).prop_map(|(i, n)| Mutation::Remove(i, n)),
        any::<Index>().prop_map(Mutation::Cut),
        (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::Splice(a, b)),
    ]
}

/// Applies `m` to `bytes`; `other` is a second corpus entry for splices.
pub fn mutate(bytes: &mut Vec<u8>, m: &Mutation, other: &[u8]) {
    let at = |i: &prop::sample::Index, len: usize| if len == 0 { 0 } else { i.index(len) };
    match m {
        Mutation::Flip(i, bit) if !bytes.is_empty() => {
            let k = at(i, bytes.len());
            bytes[k] ^= 1 << bit;
        }
        Mutation::Set(i, v) if !bytes.is_empty() => {
            let k = at(i, bytes.len());
            bytes[k] = *v;
        }
        Mutation::Insert(i, v) => {
            let k = at(i, bytes.len() + 1);
            bytes.splice(k..k, v.iter().copied());
        }
        Mutation::Remove(i, n) if !bytes.is_empty() => {
            let k = at(i, bytes.len());
            bytes.drain(k..(k + n).min(bytes.len()));
        }
        Mutation::Cut(i) => bytes.truncate(at(i, bytes.len() + 1)),
        Mutation::Splice(a, b) => {
            let k = at(a, bytes.len() + 1);
            let j = at(b, other.len() + 1);
            bytes.truncate(k);
            bytes.extend_from_slice(&other[j..]);
        }
        _ => {}
    }
}
