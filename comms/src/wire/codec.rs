//! LCM's primitive encoding (big-endian, `int32` length before strings and variable arrays) with
//! typed errors, so every decoder refuses bad input instead of panicking or allocating blindly.

use std::io::Read;
use thiserror::Error;

/// Why bytes could not be decoded as a cotransport message.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DecodeError {
    /// The packet ended inside a field.
    #[error("truncated: field `{field}` needs {needed} more bytes, {remaining} left")]
    Truncated {
        /// Field being read (`type.member`).
        field: &'static str,
        /// Bytes the field needs.
        needed: usize,
        /// Bytes left in the packet (0 when reading from a stream that ended).
        remaining: usize,
    },
    /// The fingerprint belongs to no cotransport type (a foreign packet).
    #[error("unknown fingerprint {0:#018x}: not a cotransport message")]
    UnknownFingerprint(u64),
    /// The fingerprint is not the one of the type asked for.
    #[error("wrong fingerprint {found:#018x} for `{type_name}`, expected {expected:#018x}")]
    WrongFingerprint {
        /// The LCM type asked for.
        type_name: &'static str,
        /// Its fingerprint.
        expected: u64,
        /// What the packet carried.
        found: u64,
    },
    /// A length prefix is negative.
    #[error("field `{field}` has negative length {len}")]
    NegativeLength {
        /// Field.
        field: &'static str,
        /// The length read.
        len: i32,
    },
    /// A length exceeds the documented maximum (or the bytes left in the packet).
    #[error("field `{field}` has length {len}, more than the {max} allowed")]
    TooLong {
        /// Field.
        field: &'static str,
        /// The length read.
        len: usize,
        /// The most allowed here.
        max: usize,
    },
    /// A number is NaN (or infinite where only finite values are allowed).
    #[error("field `{field}` = {value} is not allowed (must be {rule})")]
    NotFinite {
        /// Field.
        field: &'static str,
        /// The value read.
        value: f64,
        /// "finite" or "not NaN".
        rule: &'static str,
    },
    /// A boolean byte other than 0 or 1.
    #[error("field `{field}` = {value} is not a boolean (0 or 1)")]
    BadBool {
        /// Field.
        field: &'static str,
        /// The byte read.
        value: i8,
    },
    /// An integer outside the range its Rust field can hold or its meaning allows.
    #[error("field `{field}` = {value} is out of range {min}..={max}")]
    OutOfRange {
        /// Field.
        field: &'static str,
        /// The value read.
        value: i64,
        /// Smallest allowed.
        min: i64,
        /// Largest allowed.
        max: i64,
    },
    /// A string names nothing its field may hold (a kind of standstill no robot has).
    #[error("field `{field}` = {value:?} names nothing known")]
    UnknownName {
        /// Field.
        field: &'static str,
        /// The string read.
        value: String,
    },
    /// A string is not UTF-8 or lacks its terminating NUL.
    #[error("field `{field}` is not a NUL-terminated UTF-8 string")]
    BadString {
        /// Field.
        field: &'static str,
    },
    /// Bytes are left after the message.
    #[error("{0} bytes left after the end of `{1}`")]
    TrailingBytes(usize, &'static str),
    /// An optional array is neither empty nor as long as the array it goes with.
    #[error("field `{field}` has length {len}, but must be 0 or {expected}")]
    LengthMismatch {
        /// Field.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The length of the array it goes with.
        expected: usize,
    },
    /// A sequence of times does not increase strictly.
    #[error("field `{field}` does not increase strictly at index {index}")]
    NotIncreasing {
        /// Field.
        field: &'static str,
        /// The first element not after the one before.
        index: usize,
    },
}

/// Why a message could not be encoded (it would not decode on the other side).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EncodeError {
    /// An array or string is longer than its documented maximum.
    #[error("field `{field}` has length {len}, more than the {max} allowed")]
    TooLong {
        /// Field.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The most allowed.
        max: usize,
    },
    /// A number is NaN (or infinite where only finite values are allowed).
    #[error("field `{field}` = {value} is not allowed (must be {rule})")]
    NotFinite {
        /// Field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// "finite" or "not NaN".
        rule: &'static str,
    },
    /// An integer does not fit the wire type.
    #[error("field `{field}` = {value} does not fit its wire type (at most {max})")]
    OutOfRange {
        /// Field.
        field: &'static str,
        /// Its value.
        value: u64,
        /// The largest that fits.
        max: u64,
    },
    /// A string holds a NUL byte, which LCM uses as the terminator.
    #[error("field `{field}` contains a NUL byte")]
    NulInString {
        /// Field.
        field: &'static str,
    },
    /// The message kind has no LCM type.
    #[error("message kind `{0}` has no LCM type")]
    Unsupported(&'static str),
    /// Two arrays that share one count member have different lengths.
    #[error("field `{field}` has length {len}, but its count member says {expected}")]
    Mismatch {
        /// Field.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The length of the array whose count it shares.
        expected: usize,
    },
    /// A sequence of times does not increase strictly.
    #[error("field `{field}` does not increase strictly at index {index}")]
    NotIncreasing {
        /// Field.
        field: &'static str,
        /// The first element not after the one before.
        index: usize,
    },
}

/// The first index of `v` not strictly after the one before it.
pub fn first_not_increasing(v: &[f64]) -> Option<usize> {
    v.windows(2).position(|w| w[1] <= w[0]).map(|k| k + 1)
}

/// Longest string accepted, bytes (status texts and standstill reasons are short).
pub const MAX_STRING: usize = 1024;

/// Appends LCM-encoded values to a byte vector.
#[derive(Debug, Default)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    /// An empty writer.
    pub fn new() -> Self {
        Self::default()
    }

    /// The bytes written.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }

    /// `int8_t`/`byte`.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    /// `boolean`: one byte, 0 or 1.
    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    /// `int32_t`.
    pub fn i32(&mut self, v: i32) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }

    /// `int64_t`.
    pub fn i64(&mut self, v: i64) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }

    /// `int64_t` carrying a `u64` bit for bit (digests, fingerprints).
    pub fn u64_bits(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }

    /// `int64_t` from an unsigned value that must be ≤ `i64::MAX`.
    pub fn u64_checked(&mut self, field: &'static str, v: u64) -> Result<(), EncodeError> {
        let v = i64::try_from(v).map_err(|_| EncodeError::OutOfRange {
            field,
            value: v,
            max: i64::MAX as u64,
        })?;
        self.i64(v);
        Ok(())
    }

    /// `int32_t` from an index that must be ≤ `i32::MAX`.
    pub fn index(&mut self, field: &'static str, v: usize) -> Result<(), EncodeError> {
        let v = i32::try_from(v).map_err(|_| EncodeError::OutOfRange {
            field,
            value: v as u64,
            max: i32::MAX as u64,
        })?;
        self.i32(v);
        Ok(())
    }

    /// `double` that must be finite.
    pub fn finite(&mut self, field: &'static str, v: f64) -> Result<(), EncodeError> {
        if !v.is_finite() {
            return Err(EncodeError::NotFinite {
                field,
                value: v,
                rule: "finite",
            });
        }
        self.f64_raw(v);
        Ok(())
    }

    /// `double` that may be infinite but not NaN.
    pub fn not_nan(&mut self, field: &'static str, v: f64) -> Result<(), EncodeError> {
        if v.is_nan() {
            return Err(EncodeError::NotFinite {
                field,
                value: v,
                rule: "not NaN",
            });
        }
        self.f64_raw(v);
        Ok(())
    }

    /// `double`, any value.
    pub fn f64_raw(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }

    /// Finite `double`s of a fixed-size array.
    pub fn finite_array(&mut self, field: &'static str, v: &[f64]) -> Result<(), EncodeError> {
        v.iter().try_for_each(|&x| self.finite(field, x))
    }

    /// The `int32_t` count member of a variable array, checked against `max`.
    pub fn count(
        &mut self,
        field: &'static str,
        len: usize,
        max: usize,
    ) -> Result<(), EncodeError> {
        if len > max {
            return Err(EncodeError::TooLong { field, len, max });
        }
        // len ≤ max ≤ MAX_ARRAY fits an i32.
        self.i32(len as i32);
        Ok(())
    }

    /// `string`: `int32` length including the NUL, the bytes, the NUL.
    pub fn string(&mut self, field: &'static str, s: &str) -> Result<(), EncodeError> {
        if s.len() > MAX_STRING {
            return Err(EncodeError::TooLong {
                field,
                len: s.len(),
                max: MAX_STRING,
            });
        }
        if s.as_bytes().contains(&0) {
            return Err(EncodeError::NulInString { field });
        }
        self.i32(s.len() as i32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        Ok(())
    }
}

/// Where decoders take bytes from: a slice (packets) or a stream (the `lcm` crate's trait).
pub trait Source {
    /// Fills `out` completely or reports how much was missing.
    fn take(&mut self, field: &'static str, out: &mut [u8]) -> Result<(), DecodeError>;
    /// Bytes left, when known; lets arrays be checked before anything is allocated.
    fn remaining(&self) -> Option<usize>;
}

/// A packet being decoded.
#[derive(Debug)]
pub struct SliceSource<'a> {
    buf: &'a [u8],
}

impl<'a> SliceSource<'a> {
    /// Decodes from `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf }
    }
}

impl Source for SliceSource<'_> {
    fn take(&mut self, field: &'static str, out: &mut [u8]) -> Result<(), DecodeError> {
        if self.buf.len() < out.len() {
            return Err(DecodeError::Truncated {
                field,
                needed: out.len(),
                remaining: self.buf.len(),
            });
        }
        let (head, tail) = self.buf.split_at(out.len());
        out.copy_from_slice(head);
        self.buf = tail;
        Ok(())
    }

    fn remaining(&self) -> Option<usize> {
        Some(self.buf.len())
    }
}

/// A byte stream being decoded (its length is unknown, so only the maxima bound arrays).
pub struct ReadSource<'a> {
    read: &'a mut dyn Read,
}

impl<'a> ReadSource<'a> {
    /// Decodes from `read`.
    pub fn new(read: &'a mut dyn Read) -> Self {
        Self { read }
    }
}

impl Source for ReadSource<'_> {
    fn take(&mut self, field: &'static str, out: &mut [u8]) -> Result<(), DecodeError> {
        self.read
            .read_exact(out)
            .map_err(|_| DecodeError::Truncated {
                field,
                needed: out.len(),
                remaining: 0,
            })
    }

    fn remaining(&self) -> Option<usize> {
        None
    }
}

/// Typed reads on top of a [`Source`].
pub struct Reader<'s, S: Source + ?Sized> {
    src: &'s mut S,
}

impl<'s, S: Source + ?Sized> Reader<'s, S> {
    /// Reads from `src`.
    pub fn new(src: &'s mut S) -> Self {
        Self { src }
    }

    fn bytes<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], DecodeError> {
        let mut b = [0u8; N];
        self.src.take(field, &mut b)?;
        Ok(b)
    }

    /// Bytes left, when known.
    pub fn remaining(&self) -> Option<usize> {
        self.src.remaining()
    }

    /// `byte`.
    pub fn u8(&mut self, field: &'static str) -> Result<u8, DecodeError> {
        Ok(self.bytes::<1>(field)?[0])
    }

    /// `boolean`: exactly 0 or 1.
    pub fn bool(&mut self, field: &'static str) -> Result<bool, DecodeError> {
        match self.bytes::<1>(field)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(DecodeError::BadBool {
                field,
                value: b as i8,
            }),
        }
    }

    /// `int32_t`.
    pub fn i32(&mut self, field: &'static str) -> Result<i32, DecodeError> {
        Ok(i32::from_be_bytes(self.bytes(field)?))
    }

    /// `int64_t`.
    pub fn i64(&mut self, field: &'static str) -> Result<i64, DecodeError> {
        Ok(i64::from_be_bytes(self.bytes(field)?))
    }

    /// `int64_t` as a `u64`, bit for bit.
    pub fn u64_bits(&mut self, field: &'static str) -> Result<u64, DecodeError> {
        Ok(u64::from_be_bytes(self.bytes(field)?))
    }

    /// `int64_t` that must lie in `min..=max`.
    pub fn i64_in(&mut self, field: &'static str, min: i64, max: i64) -> Result<i64, DecodeError> {
        let value = self.i64(field)?;
        if !(min..=max).contains(&value) {
            return Err(DecodeError::OutOfRange {
                field,
                value,
                min,
                max,
            });
        }
        Ok(value)
    }

    /// `int64_t` holding a `u32` (robot ids, rounds).
    pub fn u32(&mut self, field: &'static str) -> Result<u32, DecodeError> {
        // The range check makes the conversion exact.
        Ok(self.i64_in(field, 0, i64::from(u32::MAX))? as u32)
    }

    /// `int64_t` holding a non-negative `u64`.
    pub fn u63(&mut self, field: &'static str) -> Result<u64, DecodeError> {
        Ok(self.i64_in(field, 0, i64::MAX)? as u64)
    }

    /// `int32_t` holding an index (≥ 0).
    pub fn index(&mut self, field: &'static str) -> Result<usize, DecodeError> {
        let value = self.i32(field)?;
        usize::try_from(value).map_err(|_| DecodeError::OutOfRange {
            field,
            value: i64::from(value),
            min: 0,
            max: i64::from(i32::MAX),
        })
    }

    /// `double`, any value.
    pub fn f64_raw(&mut self, field: &'static str) -> Result<f64, DecodeError> {
        Ok(f64::from_be_bytes(self.bytes(field)?))
    }

    /// `double` that must be finite.
    pub fn finite(&mut self, field: &'static str) -> Result<f64, DecodeError> {
        let value = self.f64_raw(field)?;
        if !value.is_finite() {
            return Err(DecodeError::NotFinite {
                field,
                value,
                rule: "finite",
            });
        }
        Ok(value)
    }

    /// `double` that may be infinite but not NaN.
    pub fn not_nan(&mut self, field: &'static str) -> Result<f64, DecodeError> {
        let value = self.f64_raw(field)?;
        if value.is_nan() {
            return Err(DecodeError::NotFinite {
                field,
                value,
                rule: "not NaN",
            });
        }
        Ok(value)
    }

    /// A fixed-size array of finite `double`s.
    pub fn finite_array<const N: usize>(
        &mut self,
        field: &'static str,
    ) -> Result<[f64; N], DecodeError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.finite(field)?;
        }
        Ok(out)
    }

    /// The `int32_t` count of a variable array whose elements take at least `elem_bytes` each:
    /// refused when negative, above `max`, or more than the bytes left could hold.
    pub fn count(
        &mut self,
        field: &'static str,
        max: usize,
        elem_bytes: usize,
    ) -> Result<usize, DecodeError> {
        let len = self.i32(field)?;
        let n = usize::try_from(len).map_err(|_| DecodeError::NegativeLength { field, len })?;
        if n > max {
            return Err(DecodeError::TooLong { field, len: n, max });
        }
        if let Some(rem) = self.remaining() {
            let need = n.saturating_mul(elem_bytes);
            if need > rem {
                return Err(DecodeError::Truncated {
                    field,
                    needed: need,
                    remaining: rem,
                });
            }
        }
        Ok(n)
    }

    /// `string`: length (with NUL) ≤ [`MAX_STRING`] + 1, UTF-8, NUL-terminated, no inner NUL.
    pub fn string(&mut self, field: &'static str) -> Result<String, DecodeError> {
        let len = self.count(field, MAX_STRING + 1, 1)?;
        if len == 0 {
            return Err(DecodeError::BadString { field });
        }
        let mut bytes = vec![0u8; len];
        self.src.take(field, &mut bytes)?;
        if bytes.pop() != Some(0) || bytes.contains(&0) {
            return Err(DecodeError::BadString { field });
        }
        String::from_utf8(bytes).map_err(|_| DecodeError::BadString { field })
    }
}
