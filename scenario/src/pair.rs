//! `[x, y]` points read strictly: a list of any other length is refused with its length named,
//! not cut or padded.

use serde::{Deserialize, Deserializer};

fn exact<E: serde::de::Error>(v: Vec<f64>, what: &str) -> Result<[f64; 2], E> {
    match v[..] {
        [x, y] => Ok([x, y]),
        _ => Err(E::custom(format!(
            "{what} must be [x, y] (2 numbers), got {} number(s)",
            v.len()
        ))),
    }
}

/// One point `[x, y]`.
pub(crate) fn optional_point<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<Option<[f64; 2]>, D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    exact(v, "the point").map(Some)
}

/// A list of points `[[x, y], …]`.
pub(crate) fn points<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
    let v = Vec::<Vec<f64>>::deserialize(d)?;
    v.into_iter()
        .enumerate()
        .map(|(i, p)| exact::<D::Error>(p, &format!("vertex {i}")))
        .collect()
}
