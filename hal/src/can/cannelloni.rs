//! The cannelloni frame format: CAN frames in UDP datagrams, as the `cannelloni` SocketCAN
//! tunnel (github.com/mguentner/cannelloni, its doc/udp_format.md "cannelloni UDP/SCTP Format
//! version 2", cannelloni.h and parser.cpp) and the CAN–Ethernet gateways that speak it send
//! them. Everything is big-endian (network byte order).
//!
//! A datagram is a 5-byte header and `count` frames:
//!
//! | bytes | field | value |
//! |---|---|---|
//! | 1 | version | 2 |
//! | 1 | op code | 0 = DATA (1 = ACK, 2 = NACK: not data) |
//! | 1 | sequence number | the sender's counter, wrapping |
//! | 2 | count | frames that follow |
//!
//! Each frame, like Linux's `canfd_frame`:
//!
//! | bytes | field | value |
//! |---|---|---|
//! | 4 | can_id | the id with `<linux/can.h>`'s flags: `0x8000_0000` extended id, `0x4000_0000` remote (RTR), `0x2000_0000` error frame |
//! | 1 | len | payload length; its high bit `0x80` marks a CAN FD frame |
//! | 1 | flags | CAN FD frames only |
//! | len | data | none for a remote frame (it carries a length but no data) |
//!
//! Only classic data frames with 11-bit ids ([`CanFrame`]) are this project's; extended-id,
//! remote, error and CAN FD frames are well-formed but not ours, and are skipped (counted). A
//! datagram that breaks the format — short, another version or op code, a frame running past
//! its end, a classic frame longer than 8 bytes, bytes left over after `count` frames — is
//! dropped whole: none of its frames is delivered ([`DecodeError`] says why).

use super::CanFrame;

/// Bytes of the datagram header.
pub const HEADER_LEN: usize = 5;
/// The format's version.
pub const VERSION: u8 = 2;
/// The op code of a data datagram.
pub const OP_DATA: u8 = 0;
/// Extended-id flag of `can_id`.
pub const EFF_FLAG: u32 = 0x8000_0000;
/// Remote-request flag of `can_id`.
pub const RTR_FLAG: u32 = 0x4000_0000;
/// Error-frame flag of `can_id`.
pub const ERR_FLAG: u32 = 0x2000_0000;
/// CAN FD mark in `len`.
pub const FD_FLAG: u8 = 0x80;
/// Bytes of one classic frame of `n` data bytes.
pub const fn frame_len(n: usize) -> usize {
    5 + n
}
/// The largest datagram the receiver reads (cannelloni's receive buffer).
pub const MAX_DATAGRAM: usize = 1600;

/// Why a datagram was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Shorter than the header.
    #[error("datagram of {len} bytes, shorter than the 5-byte header")]
    ShortHeader {
        /// Its length.
        len: usize,
    },
    /// Another version of the format.
    #[error("format version {0}, not 2")]
    Version(u8),
    /// Not a data datagram.
    #[error("op code {0}, not DATA (0)")]
    OpCode(u8),
    /// A frame runs past the datagram's end.
    #[error("frame {index} of {count} runs past the datagram's end")]
    Truncated {
        /// The frame (0-based).
        index: u16,
        /// Frames the header announced.
        count: u16,
    },
    /// A classic frame longer than 8 bytes.
    #[error("frame {index}: classic frame of {len} bytes (at most 8)")]
    Length {
        /// The frame (0-based).
        index: u16,
        /// Its length.
        len: u8,
    },
    /// A CAN FD frame longer than 64 bytes.
    #[error("frame {index}: CAN FD frame of {len} bytes (at most 64)")]
    FdLength {
        /// The frame (0-based).
        index: u16,
        /// Its length.
        len: u8,
    },
    /// Bytes after the announced frames.
    #[error("{extra} bytes after the {count} frames the header announced")]
    Trailing {
        /// Frames the header announced.
        count: u16,
        /// Bytes left over.
        extra: usize,
    },
}

/// What a decoded datagram held.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Decoded {
    /// The sender's sequence number.
    pub seq: u8,
    /// Frames delivered.
    pub frames: u16,
    /// Well-formed frames that are not this project's (extended id, remote, error, CAN FD).
    pub skipped: u16,
}

/// One frame's place in a datagram, as the format reads it.
enum Item {
    Ours(CanFrame),
    NotOurs,
}

/// Walks the frames of `d` (after the header), calling `each` per frame; fails on the first
/// break of the format.
fn walk(d: &[u8], count: u16, mut each: impl FnMut(Item)) -> Result<(), DecodeError> {
    let mut at = HEADER_LEN;
    for index in 0..count {
        let truncated = DecodeError::Truncated { index, count };
        let head = d.get(at..at + 5).ok_or(truncated)?;
        let can_id = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
        let len_byte = head[4];
        at += 5;
        let fd = len_byte & FD_FLAG != 0;
        let len = len_byte & !FD_FLAG;
        if fd {
            // The flags byte; its bits (bit-rate switch, error state) mean nothing here.
            d.get(at).ok_or(truncated)?;
            at += 1;
            if len > 64 {
                return Err(DecodeError::FdLength { index, len });
            }
        } else if len > 8 && can_id & RTR_FLAG == 0 {
            return Err(DecodeError::Length { index, len });
        }
        let data: &[u8] = if can_id & RTR_FLAG != 0 {
            &[]
        } else {
            let data = d.get(at..at + usize::from(len)).ok_or(truncated)?;
            at += usize::from(len);
            data
        };
        let ours = !fd && can_id & (EFF_FLAG | RTR_FLAG | ERR_FLAG) == 0 && can_id <= 0x7FF;
        each(
            match ours.then(|| CanFrame::new(can_id as u16, data)).flatten() {
                Some(f) => Item::Ours(f),
                None => Item::NotOurs,
            },
        );
    }
    if at != d.len() {
        return Err(DecodeError::Trailing {
            count,
            extra: d.len() - at,
        });
    }
    Ok(())
}

/// Decodes datagram `d`: checks it whole first, then hands each of its classic 11-bit data
/// frames to `deliver`, in order. A broken datagram delivers nothing. Allocates nothing.
pub fn decode(d: &[u8], mut deliver: impl FnMut(CanFrame)) -> Result<Decoded, DecodeError> {
    if d.len() < HEADER_LEN {
        return Err(DecodeError::ShortHeader { len: d.len() });
    }
    if d[0] != VERSION {
        return Err(DecodeError::Version(d[0]));
    }
    if d[1] != OP_DATA {
        return Err(DecodeError::OpCode(d[1]));
    }
    let count = u16::from_be_bytes([d[3], d[4]]);
    walk(d, count, |_| {})?;
    let mut out = Decoded {
        seq: d[2],
        ..Decoded::default()
    };
    walk(d, count, |item| match item {
        Item::Ours(f) => {
            out.frames += 1;
            deliver(f);
        }
        Item::NotOurs => out.skipped += 1,
    })?;
    Ok(out)
}

/// Encodes `frames` as one data datagram with sequence number `seq` into `buf`; returns its
/// length, or `None` when `buf` is too small (at most [`HEADER_LEN`] + 13 bytes per frame).
pub fn encode(seq: u8, frames: &[CanFrame], buf: &mut [u8]) -> Option<usize> {
    let count = u16::try_from(frames.len()).ok()?;
    let header = buf.get_mut(..HEADER_LEN)?;
    header[0] = VERSION;
    header[1] = OP_DATA;
    header[2] = seq;
    header[3..5].copy_from_slice(&count.to_be_bytes());
    let mut at = HEADER_LEN;
    for f in frames {
        let payload = f.payload();
        let out = buf.get_mut(at..at + frame_len(payload.len()))?;
        out[..4].copy_from_slice(&u32::from(f.id).to_be_bytes());
        out[4] = payload.len() as u8;
        out[5..].copy_from_slice(payload);
        at += frame_len(payload.len());
    }
    Some(at)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn frames(d: &[u8]) -> Result<(Decoded, Vec<CanFrame>), DecodeError> {
        let mut v = Vec::new();
        let r = decode(d, |f| v.push(f))?;
        Ok((r, v))
    }

    /// Written by hand from doc/udp_format.md: version 2, DATA, seq 7, two frames — id 0x123
    /// with `de ad be ef`, id 0x7ff with no data.
    #[test]
    fn a_hand_written_datagram_decodes_and_encodes_back() {
        let d = [
            0x02, 0x00, 0x07, 0x00, 0x02, // header
            0x00, 0x00, 0x01, 0x23, 0x04, 0xde, 0xad, 0xbe, 0xef, // frame 0
            0x00, 0x00, 0x07, 0xff, 0x00, // frame 1
        ];
        let (r, v) = frames(&d).unwrap();
        assert_eq!(
            r,
            Decoded {
                seq: 7,
                frames: 2,
                skipped: 0
            }
        );
        assert_eq!(
            v[0],
            CanFrame::new(0x123, &[0xde, 0xad, 0xbe, 0xef]).unwrap()
        );
        assert_eq!(v[1], CanFrame::new(0x7ff, &[]).unwrap());
        let mut buf = [0u8; 64];
        let n = encode(7, &v, &mut buf).unwrap();
        assert_eq!(&buf[..n], &d[..]);
    }

    /// Frames that are well-formed but not ours are skipped, and the walk stays aligned: an
    /// extended id with 2 bytes, a remote frame of dlc 8 (no data), a CAN FD frame of 12 bytes
    /// with its flags byte, an error frame, then one of ours.
    #[test]
    fn frames_not_ours_are_skipped_without_losing_the_ones_after() {
        let mut d = vec![0x02, 0x00, 0xff, 0x00, 0x05];
        d.extend([0x80, 0x01, 0x23, 0x45, 0x02, 0xaa, 0xbb]); // extended id
        d.extend([0x40, 0x00, 0x01, 0x00, 0x08]); // remote, dlc 8, no data
        d.extend([0x00, 0x00, 0x01, 0x11, 0x8c, 0x01]); // CAN FD, 12 bytes, flags 1
        d.extend([0x5a; 12]);
        d.extend([0x20, 0x00, 0x00, 0x04, 0x00]); // error frame
        d.extend([0x00, 0x00, 0x00, 0x42, 0x01, 0x99]); // ours
        let (r, v) = frames(&d).unwrap();
        assert_eq!((r.seq, r.frames, r.skipped), (0xff, 1, 4));
        assert_eq!(v, [CanFrame::new(0x42, &[0x99]).unwrap()]);
    }

    #[test]
    fn empty_data_datagrams_are_valid() {
        assert_eq!(
            frames(&[2, 0, 1, 0, 0]).unwrap().0,
            Decoded {
                seq: 1,
                frames: 0,
                skipped: 0
            }
        );
    }

    #[test]
    fn broken_datagrams_deliver_nothing_and_say_why() {
        let good = [
            2, 0, 1, 0, 2, 0, 0, 1, 0x23, 1, 0xaa, 0, 0, 1, 0x24, 2, 0xbb, 0xcc,
        ];
        assert!(frames(&good).is_ok());
        let cases: Vec<(Vec<u8>, DecodeError)> = vec![
            (vec![], DecodeError::ShortHeader { len: 0 }),
            (vec![2, 0, 1, 0], DecodeError::ShortHeader { len: 4 }),
            (vec![1, 0, 1, 0, 0], DecodeError::Version(1)),
            (vec![2, 1, 1, 0, 0], DecodeError::OpCode(1)),
            // The second frame's last data byte missing.
            (
                good[..good.len() - 1].to_vec(),
                DecodeError::Truncated { index: 1, count: 2 },
            ),
            // The header announces a third frame.
            (
                [&[2, 0, 1, 0, 3][..], &good[5..]].concat(),
                DecodeError::Truncated { index: 2, count: 3 },
            ),
            // A classic frame of 9 bytes.
            (
                [&[2, 0, 1, 0, 1, 0, 0, 1, 0x23, 9][..], &[0; 9]].concat(),
                DecodeError::Length { index: 0, len: 9 },
            ),
            // A CAN FD frame of 65 bytes.
            (
                [&[2, 0, 1, 0, 1, 0, 0, 1, 0x23, 0x80 | 65, 0][..], &[0; 65]].concat(),
                DecodeError::FdLength { index: 0, len: 65 },
            ),
            // A byte after the announced frames.
            (
                [&good[..], &[0]].concat(),
                DecodeError::Trailing { count: 2, extra: 1 },
            ),
        ];
        for (d, why) in cases {
            let mut delivered = 0;
            assert_eq!(decode(&d, |_| delivered += 1), Err(why), "{d:?}");
            assert_eq!(delivered, 0, "a broken datagram delivers nothing: {d:?}");
        }
    }

    #[test]
    fn encode_refuses_a_buffer_too_small() {
        let f = CanFrame::new(1, &[1, 2, 3]).unwrap();
        let mut buf = [0u8; 12];
        assert_eq!(encode(0, &[f], &mut buf[..12]), None);
        assert_eq!(encode(0, &[f], &mut buf[..4]), None);
        let mut buf = [0u8; 13];
        assert_eq!(encode(0, &[f], &mut buf), Some(13));
    }

    fn frame() -> impl Strategy<Value = CanFrame> {
        (0u16..=0x7FF, proptest::collection::vec(any::<u8>(), 0..=8))
            .prop_map(|(id, p)| CanFrame::new(id, &p).unwrap())
    }

    proptest! {
        /// Any frames encode and decode back, in order.
        #[test]
        fn frames_round_trip(seq in any::<u8>(), fs in proptest::collection::vec(frame(), 0..40)) {
            let mut buf = [0u8; MAX_DATAGRAM];
            let n = encode(seq, &fs, &mut buf).unwrap();
            let (r, v) = frames(&buf[..n]).unwrap();
            prop_assert_eq!(r.seq, seq);
            prop_assert_eq!(v, fs);
        }

        /// Any bytes at all: a clean verdict, never a panic; what is delivered is valid.
        #[test]
        fn arbitrary_bytes_never_panic(d in proptest::collection::vec(any::<u8>(), 0..200)) {
            let mut v = Vec::new();
            match decode(&d, |f| v.push(f)) {
                Ok(r) => prop_assert_eq!(usize::from(r.frames), v.len()),
                Err(_) => prop_assert!(v.is_empty()),
            }
            for f in v {
                prop_assert!(f.id <= 0x7FF && f.len <= 8);
            }
        }

        /// Every cut of a valid datagram short of its end is refused whole.
        #[test]
        fn every_truncation_is_refused(fs in proptest::collection::vec(frame(), 1..10), cut in any::<prop::sample::Index>()) {
            let mut buf = [0u8; MAX_DATAGRAM];
            let n = encode(3, &fs, &mut buf).unwrap();
            let k = cut.index(n);
            let refused = decode(&buf[..k], |_| {}).is_err();
            prop_assert!(refused, "a cut at {} of {} bytes was taken", k, n);
        }
    }
}
