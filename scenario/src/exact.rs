//! Arrays are taken at the length they are written or refused.
//!
//! The `toml` crate (0.8) deserializes a fixed-size array (`[f64; 2]`, `[f64; 3]`, …) from the
//! first elements of a longer TOML array and drops the rest without a word (its array
//! deserializer serves a tuple from `deserialize_any` and never checks that the sequence ended),
//! while a shorter array is refused. So `lab.min = [0, 0, 5]` loaded as `[0, 0]`, and a start
//! pose written `[x, y, z, θ]` took `z` as θ.
//!
//! The check here does not rely on knowing which fields are arrays: the parsed value is
//! serialized again, and every array of the file is compared, path by path, with the array the
//! value holds there. An element that did not survive the parse is named with its dotted path
//! (`robots.start[2]`), so every field of every section — including ones added later — is held
//! to the length the schema gives it.

use serde::Serialize;
use serde::de::DeserializeOwned;
use toml::Value;

/// An array of the input that the parsed value holds shorter (or longer) than it was written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LengthMismatch {
    /// Dotted path of the array (`lab.min`, `robots.start[2]`, `object.shape.vertices[0]`).
    pub field: String,
    /// Elements written.
    pub written: usize,
    /// Elements the field holds.
    pub held: usize,
}

impl std::fmt::Display for LengthMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} values written where the field holds {}",
            self.field, self.written, self.held
        )
    }
}

/// The first array of `written` (the file as TOML) whose counterpart in `held` (the parsed
/// value, serialized again) has another length. Keys of `written` missing from `held` (a
/// section kept in another form) are not compared.
pub fn first_length_mismatch(written: &Value, held: &Value) -> Option<LengthMismatch> {
    let mut path = String::new();
    walk(written, held, &mut path)
}

fn walk(written: &Value, held: &Value, path: &mut String) -> Option<LengthMismatch> {
    match (written, held) {
        (Value::Table(w), Value::Table(h)) => {
            for (k, wv) in w {
                let Some(hv) = h.get(k) else { continue };
                let len = path.len();
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(k);
                let found = walk(wv, hv, path);
                path.truncate(len);
                if found.is_some() {
                    return found;
                }
            }
            None
        }
        (Value::Array(w), Value::Array(h)) => {
            if w.len() != h.len() {
                return Some(LengthMismatch {
                    field: path.clone(),
                    written: w.len(),
                    held: h.len(),
                });
            }
            for (i, (wv, hv)) in w.iter().zip(h).enumerate() {
                let len = path.len();
                path.push_str(&format!("[{i}]"));
                let found = walk(wv, hv, path);
                path.truncate(len);
                if found.is_some() {
                    return found;
                }
            }
            None
        }
        _ => None,
    }
}

/// Why [`from_toml_exact`] refused a text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExactError {
    /// Not TOML, or not of the type's schema (the parser's message, with line and column).
    #[error("{0}")]
    Parse(String),
    /// An array of another length than its field's.
    #[error("{0}")]
    Length(LengthMismatch),
}

/// Parses `text` as `T` like `toml::from_str`, and refuses it when an array is longer (or
/// shorter) than the field it fills (see the module docs).
pub fn from_toml_exact<T: DeserializeOwned + Serialize>(text: &str) -> Result<T, ExactError> {
    let value: T = toml::from_str(text).map_err(|e| ExactError::Parse(e.to_string()))?;
    let written: Value = toml::from_str(text).map_err(|e| ExactError::Parse(e.to_string()))?;
    let held = Value::try_from(&value).map_err(|e| ExactError::Parse(e.to_string()))?;
    match first_length_mismatch(&written, &held) {
        Some(m) => Err(ExactError::Length(m)),
        None => Ok(value),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        q: [f64; 3],
        list: Vec<[f64; 2]>,
    }

    #[derive(Debug, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Outer {
        min: [f64; 2],
        inner: Inner,
    }

    const GOOD: &str = "min = [0.0, 1.0]\n[inner]\nq = [1.0, 2.0, 3.0]\nlist = [[1.0, 2.0]]\n";

    #[test]
    fn the_parser_alone_cuts_a_long_array() {
        // The mechanism this module exists for: if `toml` ever refuses by itself, this fails
        // and the module can go.
        let cut: Outer = toml::from_str(&GOOD.replace("[0.0, 1.0]", "[0.0, 1.0, 9.0]")).unwrap();
        assert_eq!(cut.min, [0.0, 1.0]);
    }

    #[test]
    fn every_long_array_is_named() {
        from_toml_exact::<Outer>(GOOD).unwrap();
        for (from, to, field) in [
            ("[0.0, 1.0]", "[0.0, 1.0, 9.0]", "min"),
            ("[1.0, 2.0, 3.0]", "[1.0, 2.0, 3.0, 4.0]", "inner.q"),
            ("[[1.0, 2.0]]", "[[1.0, 2.0, 5.0]]", "inner.list[0]"),
        ] {
            match from_toml_exact::<Outer>(&GOOD.replace(from, to)) {
                Err(ExactError::Length(m)) => {
                    assert_eq!(m.field, field);
                    assert_eq!(m.written, m.held + 1);
                }
                other => panic!("{field}: {other:?}"),
            }
        }
        // A variable-length list is taken whole.
        from_toml_exact::<Outer>(&GOOD.replace("[[1.0, 2.0]]", "[[1.0, 2.0], [3.0, 4.0]]"))
            .unwrap();
        // Shorter arrays stay the parser's refusal.
        assert!(matches!(
            from_toml_exact::<Outer>(&GOOD.replace("[0.0, 1.0]", "[0.0]")),
            Err(ExactError::Parse(_))
        ));
    }
}
