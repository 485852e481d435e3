//! OptiTrack NatNet frames (`NAT_FRAMEOFDATA`) as Motive streams them over UDP, NatNet 3.0 and
//! later (Motive 2.0 on). Only what the bridge needs is kept — each rigid body's id, position,
//! orientation and tracking flag, the frame number and the timestamps — but every section is
//! walked with its lengths checked against the bytes left, so a damaged or truncated datagram is
//! a typed [`NatNetError`], never a panic, and nothing is allocated from a count before the
//! bytes it promises are known to be there.
//!
//! Layout (little-endian; docs/tracking.md has the table): a 4-byte header (message id `u16`,
//! payload length `u16`), then the frame number, marker sets, legacy unlabeled markers, rigid
//! bodies, skeletons, assets (4.1+), labeled markers, force plates, devices, and the suffix
//! (timecode, timestamp, the three high-resolution clock stamps, precision time (4.1+), flags,
//! end-of-data tag). From 4.1 every section's count is followed by the section's size in bytes.

use thiserror::Error;

/// `NAT_FRAMEOFDATA`: a frame of motion-capture data.
pub const NAT_FRAMEOFDATA: u16 = 7;
/// Bytes of one rigid body from NatNet 3.0 on: id, position, quaternion, mean error, flags.
pub const RIGID_BODY_BYTES: usize = 4 + 12 + 16 + 4 + 2;
/// Bytes of one labeled marker from NatNet 3.0 on: id, position, size, flags, residual.
pub const LABELED_MARKER_BYTES: usize = 4 + 12 + 4 + 2 + 4;

/// The NatNet stream version (Motive's streaming settings show it); the frame layout depends
/// on it and a frame does not say which it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Version {
    /// Major version, ≥ 3.
    pub major: u8,
    /// Minor version.
    pub minor: u8,
}

impl Version {
    /// NatNet 3.0, the oldest layout read here.
    pub const V3_0: Version = Version { major: 3, minor: 0 };
    /// NatNet 4.1: section sizes, assets and the precision timestamp.
    pub const V4_1: Version = Version { major: 4, minor: 1 };

    /// Parses `"MAJOR.MINOR"`; refused below 3.0 (the older layouts carry no camera clock
    /// stamps and another rigid-body layout).
    pub fn parse(s: &str) -> Result<Self, String> {
        let (a, b) = s
            .split_once('.')
            .ok_or_else(|| format!("{s:?} is not MAJOR.MINOR (e.g. \"4.1\")"))?;
        let major: u8 = a
            .parse()
            .map_err(|_| format!("{s:?}: major version {a:?} is not a number"))?;
        let minor: u8 = b
            .parse()
            .map_err(|_| format!("{s:?}: minor version {b:?} is not a number"))?;
        let v = Version { major, minor };
        if v < Self::V3_0 {
            return Err(format!(
                "NatNet {s} is older than 3.0 (Motive 2.0), whose frames carry no camera clock \
                 stamps: not supported"
            ));
        }
        Ok(v)
    }

    /// True when every section's count is followed by its size in bytes (4.1 and later).
    pub fn has_section_sizes(self) -> bool {
        self >= Self::V4_1
    }
}

impl std::fmt::Display for Version {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}", self.major, self.minor)
    }
}

/// One rigid body of a frame, in Motive's coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBody {
    /// The rigid body's streaming id (Motive's "Streaming ID").
    pub id: i32,
    /// Position `[x, y, z]`, m.
    pub position: [f32; 3],
    /// Orientation quaternion `[qx, qy, qz, qw]`.
    pub orientation: [f32; 4],
    /// Mean marker error, m.
    pub mean_error: f32,
    /// Whether Motive tracked the body in this frame (flag bit 0); an untracked body repeats
    /// an old pose or zeros.
    pub tracked: bool,
}

/// The timestamps of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameStamps {
    /// Motive's frame time, s (frame number over frame rate).
    pub timestamp: f64,
    /// Middle of the cameras' exposure, Motive's high-resolution clock ticks; 0 when the
    /// cameras do not report it (USB cameras, playback).
    pub mid_exposure: u64,
    /// When Motive received the cameras' data, ticks; 0 when unknown.
    pub data_received: u64,
    /// When Motive sent the frame, ticks; 0 when unknown.
    pub transmit: u64,
}

/// A parsed frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Motive's frame number.
    pub number: i32,
    /// Rigid bodies (not those inside skeletons or assets).
    pub rigid_bodies: Vec<RigidBody>,
    /// The frame's timestamps.
    pub stamps: FrameStamps,
}

/// A datagram that is not a valid frame.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum NatNetError {
    /// Shorter than the 4-byte header.
    #[error("datagram of {0} bytes is shorter than the 4-byte NatNet header")]
    NoHeader(usize),
    /// Another NatNet message (server info, data descriptions, …): not an error, not a frame.
    #[error("NatNet message {0} is not a frame of data")]
    NotAFrame(u16),
    /// The header's payload length disagrees with the datagram's.
    #[error("header says {said} payload bytes, the datagram has {has}")]
    LengthMismatch {
        /// Payload length in the header.
        said: usize,
        /// Bytes after the header.
        has: usize,
    },
    /// A field runs past the end of the payload.
    #[error("{what} at byte {at} needs {need} bytes, {left} left")]
    Truncated {
        /// The field.
        what: &'static str,
        /// Its offset in the payload.
        at: usize,
        /// Bytes it needs.
        need: usize,
        /// Bytes left.
        left: usize,
    },
    /// A negative count.
    #[error("{what} count {count} is negative")]
    NegativeCount {
        /// The section.
        what: &'static str,
        /// The count read.
        count: i32,
    },
    /// A 4.1 section whose stated size disagrees with what its contents took.
    #[error("{what} section says {said} bytes, its contents took {took}")]
    SectionSize {
        /// The section.
        what: &'static str,
        /// Its stated size.
        said: usize,
        /// Bytes its contents took.
        took: usize,
    },
    /// A marker-set name without its terminating NUL.
    #[error("marker-set name at byte {0} has no terminating NUL")]
    UnterminatedName(usize),
    /// Bytes after the end-of-data tag.
    #[error("{0} bytes after the end of the frame")]
    Trailing(usize),
}

/// A bounds-checked little-endian reader over a payload.
struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, what: &'static str, n: usize) -> Result<&'a [u8], NatNetError> {
        let left = self.buf.len() - self.at;
        if n > left {
            return Err(NatNetError::Truncated {
                what,
                at: self.at,
                need: n,
                left,
            });
        }
        let s = &self.buf[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], NatNetError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(what, N)?);
        Ok(a)
    }

    fn i32(&mut self, what: &'static str) -> Result<i32, NatNetError> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }

    fn u64(&mut self, what: &'static str) -> Result<u64, NatNetError> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }

    fn f32(&mut self, what: &'static str) -> Result<f32, NatNetError> {
        Ok(f32::from_le_bytes(self.array(what)?))
    }

    fn f64(&mut self, what: &'static str) -> Result<f64, NatNetError> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }

    fn i16(&mut self, what: &'static str) -> Result<i16, NatNetError> {
        Ok(i16::from_le_bytes(self.array(what)?))
    }

    /// A count that is not negative and whose `min_bytes`-sized elements fit in what is left.
    fn count(&mut self, what: &'static str, min_bytes: usize) -> Result<usize, NatNetError> {
        let count = self.i32(what)?;
        let n = usize::try_from(count).map_err(|_| NatNetError::NegativeCount { what, count })?;
        let left = self.buf.len() - self.at;
        if n.saturating_mul(min_bytes) > left {
            return Err(NatNetError::Truncated {
                what,
                at: self.at,
                need: n.saturating_mul(min_bytes),
                left,
            });
        }
        Ok(n)
    }

    fn skip(&mut self, what: &'static str, n: usize) -> Result<(), NatNetError> {
        self.take(what, n).map(|_| ())
    }

    fn cstring(&mut self) -> Result<(), NatNetError> {
        let at = self.at;
        let rest = &self.buf[at..];
        let nul = rest
            .iter()
            .position(|&b| b == 0)
            .ok_or(NatNetError::UnterminatedName(at))?;
        self.at += nul + 1;
        Ok(())
    }
}

/// Reads one section: its count (elements of at least `min_bytes`), from 4.1 its size, then
/// `body` once per element; a 4.1 size must match what the elements took.
fn section(
    r: &mut Reader<'_>,
    v: Version,
    what: &'static str,
    min_bytes: usize,
    mut body: impl FnMut(&mut Reader<'_>) -> Result<(), NatNetError>,
) -> Result<(), NatNetError> {
    let n = r.count(what, min_bytes)?;
    let size = if v.has_section_sizes() {
        Some(r.count(what, 1)?)
    } else {
        None
    };
    let start = r.at;
    for _ in 0..n {
        body(r)?;
    }
    if let Some(said) = size {
        let took = r.at - start;
        if said != took {
            return Err(NatNetError::SectionSize { what, said, took });
        }
    }
    Ok(())
}

fn rigid_body(r: &mut Reader<'_>) -> Result<RigidBody, NatNetError> {
    let id = r.i32("rigid body id")?;
    let position = [
        r.f32("rigid body x")?,
        r.f32("rigid body y")?,
        r.f32("rigid body z")?,
    ];
    let orientation = [
        r.f32("rigid body qx")?,
        r.f32("rigid body qy")?,
        r.f32("rigid body qz")?,
        r.f32("rigid body qw")?,
    ];
    let mean_error = r.f32("rigid body mean error")?;
    let flags = r.i16("rigid body flags")?;
    Ok(RigidBody {
        id,
        position,
        orientation,
        mean_error,
        tracked: flags & 1 != 0,
    })
}

/// Channels of a force plate or device: per channel a frame count and that many floats.
fn channels(r: &mut Reader<'_>) -> Result<(), NatNetError> {
    r.i32("device id")?;
    let n = r.count("device channels", 4)?;
    for _ in 0..n {
        let frames = r.count("channel frames", 4)?;
        r.skip("channel values", frames * 4)?;
    }
    Ok(())
}

/// Parses one UDP datagram as a NatNet frame of stream version `v`.
pub fn parse_frame(datagram: &[u8], v: Version) -> Result<Frame, NatNetError> {
    if datagram.len() < 4 {
        return Err(NatNetError::NoHeader(datagram.len()));
    }
    let id = u16::from_le_bytes([datagram[0], datagram[1]]);
    let said = usize::from(u16::from_le_bytes([datagram[2], datagram[3]]));
    if id != NAT_FRAMEOFDATA {
        return Err(NatNetError::NotAFrame(id));
    }
    let payload = &datagram[4..];
    if said != payload.len() {
        return Err(NatNetError::LengthMismatch {
            said,
            has: payload.len(),
        });
    }
    let r = &mut Reader {
        buf: payload,
        at: 0,
    };
    let number = r.i32("frame number")?;
    section(r, v, "marker sets", 5, |r| {
        r.cstring()?;
        let n = r.count("markers", 12)?;
        r.skip("marker positions", n * 12)
    })?;
    section(r, v, "unlabeled markers", 12, |r| {
        r.skip("unlabeled marker", 12)
    })?;
    let mut rigid_bodies = Vec::new();
    section(r, v, "rigid bodies", RIGID_BODY_BYTES, |r| {
        rigid_bodies.push(rigid_body(r)?);
        Ok(())
    })?;
    section(r, v, "skeletons", 8, |r| {
        r.i32("skeleton id")?;
        let n = r.count("skeleton bones", RIGID_BODY_BYTES)?;
        r.skip("skeleton bones", n * RIGID_BODY_BYTES)
    })?;
    if v.has_section_sizes() {
        // Assets (trained markersets): their layout is not needed here, the size skips them.
        r.count("assets", 0)?;
        let size = r.count("assets size", 1)?;
        r.skip("assets", size)?;
    }
    section(r, v, "labeled markers", LABELED_MARKER_BYTES, |r| {
        r.skip("labeled marker", LABELED_MARKER_BYTES)
    })?;
    section(r, v, "force plates", 8, channels)?;
    section(r, v, "devices", 8, channels)?;
    r.skip("timecode", 8)?;
    let timestamp = r.f64("timestamp")?;
    let mid_exposure = r.u64("mid-exposure stamp")?;
    let data_received = r.u64("data-received stamp")?;
    let transmit = r.u64("transmit stamp")?;
    if v.has_section_sizes() {
        r.skip("precision timestamp", 8)?;
    }
    r.i16("frame flags")?;
    r.i32("end-of-data tag")?;
    let left = payload.len() - r.at;
    if left != 0 {
        return Err(NatNetError::Trailing(left));
    }
    Ok(Frame {
        number,
        rigid_bodies,
        stamps: FrameStamps {
            timestamp,
            mid_exposure,
            data_received,
            transmit,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn versions_parse_and_old_ones_are_refused() {
        assert_eq!(Version::parse("4.1"), Ok(Version::V4_1));
        assert_eq!(Version::parse("3.0"), Ok(Version::V3_0));
        assert!(
            Version::parse("2.10")
                .unwrap_err()
                .contains("older than 3.0")
        );
        assert!(Version::parse("4").unwrap_err().contains("MAJOR.MINOR"));
        assert!(Version::parse("x.1").unwrap_err().contains("major"));
        assert!(Version::V4_1.has_section_sizes());
        assert!(!Version { major: 4, minor: 0 }.has_section_sizes());
    }

    #[test]
    fn short_and_foreign_datagrams() {
        assert_eq!(
            parse_frame(&[7, 0], Version::V4_1),
            Err(NatNetError::NoHeader(2))
        );
        assert_eq!(
            parse_frame(&[1, 0, 0, 0], Version::V4_1),
            Err(NatNetError::NotAFrame(1))
        );
        assert_eq!(
            parse_frame(&[7, 0, 9, 0, 1], Version::V4_1),
            Err(NatNetError::LengthMismatch { said: 9, has: 1 })
        );
    }

    #[test]
    fn a_huge_count_is_refused_before_anything_is_allocated() {
        // Frame number, then 2^31 - 1 marker sets in a 12-byte payload.
        let mut d = vec![7, 0, 8, 0];
        d.extend(1i32.to_le_bytes());
        d.extend(i32::MAX.to_le_bytes());
        assert!(matches!(
            parse_frame(&d, Version::V3_0),
            Err(NatNetError::Truncated {
                what: "marker sets",
                ..
            })
        ));
        let mut d = vec![7, 0, 8, 0];
        d.extend(1i32.to_le_bytes());
        d.extend((-3i32).to_le_bytes());
        assert_eq!(
            parse_frame(&d, Version::V3_0),
            Err(NatNetError::NegativeCount {
                what: "marker sets",
                count: -3
            })
        );
    }
}
