//! The LCM event log as a file: the format `lcm-logger` writes, read and written in pure Rust
//! (the layout is in the parent module's documentation), damaged stretches skipped and reported.

use super::RecordingError;
use std::io::{Read, Write};
use std::path::Path;

/// Sync word at the start of every event.
pub const SYNC: u32 = 0xEDA1_DA01;

/// Longest channel name accepted when reading, bytes.
const MAX_CHANNEL: usize = 4096;
/// Largest event payload accepted when reading, bytes.
const MAX_DATA: usize = 64 << 20;

/// One event of an LCM log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogEvent {
    /// Event number (counts from 0 in files we write).
    pub number: i64,
    /// Receive time, µs since the Unix epoch.
    pub utime: i64,
    /// Channel name as on the wire (prefix included).
    pub channel: String,
    /// The payload.
    pub data: Vec<u8>,
}

/// True when the file starts with the LCM log sync word (tells a recording from a `log.json`).
pub fn is_event_log(path: &Path) -> bool {
    let mut b = [0u8; 4];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut b))
        .is_ok_and(|()| u32::from_be_bytes(b) == SYNC)
}

/// Writes events in the LCM log format.
pub struct LogWriter<W: Write> {
    out: W,
    next: i64,
}

impl<W: Write> LogWriter<W> {
    /// A writer numbering events from 0.
    pub fn new(out: W) -> Self {
        Self { out, next: 0 }
    }

    /// Appends one event.
    pub fn write(&mut self, utime: i64, channel: &str, data: &[u8]) -> std::io::Result<()> {
        let too_long = |what: &str| std::io::Error::other(format!("{what} too long for the log"));
        let cl = i32::try_from(channel.len()).map_err(|_| too_long("channel"))?;
        let dl = i32::try_from(data.len()).map_err(|_| too_long("data"))?;
        self.out.write_all(&SYNC.to_be_bytes())?;
        self.out.write_all(&self.next.to_be_bytes())?;
        self.out.write_all(&utime.to_be_bytes())?;
        self.out.write_all(&cl.to_be_bytes())?;
        self.out.write_all(&dl.to_be_bytes())?;
        self.out.write_all(channel.as_bytes())?;
        self.out.write_all(data)?;
        self.next += 1;
        Ok(())
    }

    /// Flushes and returns the sink.
    pub fn finish(mut self) -> std::io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// A log as read: its events and what was wrong with the bytes around them.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LogRead {
    /// The events, in file order.
    pub events: Vec<LogEvent>,
    /// Byte ranges `(offset, length)` that held no event (damage, or garbage at the end);
    /// reading went on at the next sync word.
    pub skipped: Vec<(u64, u64)>,
    /// The last event was cut short (the logger was killed while writing): dropped.
    pub truncated_tail: bool,
}

impl LogRead {
    /// What a reader should be told about the file, one line each (empty for a clean file).
    pub fn notes(&self) -> Vec<String> {
        let mut out = Vec::new();
        if !self.skipped.is_empty() {
            let bytes: u64 = self.skipped.iter().map(|s| s.1).sum();
            let (at, _) = self.skipped[0];
            out.push(format!(
                "{bytes} bytes in {} stretch(es) hold no event (first at byte {at}): skipped, read on at the next event",
                self.skipped.len()
            ));
        }
        if self.truncated_tail {
            out.push(
                "the last event is cut short (the logger was stopped while writing): dropped"
                    .into(),
            );
        }
        out
    }
}

/// One event's frame at `at`, or why there is none.
fn event_at(bytes: &[u8], at: usize) -> Result<(LogEvent, usize), Option<String>> {
    let Some(head) = bytes.get(at..at.saturating_add(28)) else {
        return Err(None);
    };
    let sync = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
    if sync != SYNC {
        return Err(Some(format!("sync word {sync:#010x}")));
    }
    let be64 = |b: &[u8]| i64::from_be_bytes(b.try_into().unwrap_or([0; 8]));
    let number = be64(&head[4..12]);
    let utime = be64(&head[12..20]);
    let cl = i32::from_be_bytes([head[20], head[21], head[22], head[23]]);
    let dl = i32::from_be_bytes([head[24], head[25], head[26], head[27]]);
    let cl = usize::try_from(cl)
        .ok()
        .filter(|&n| n <= MAX_CHANNEL)
        .ok_or_else(|| Some(format!("channel length {cl}")))?;
    let dl = usize::try_from(dl)
        .ok()
        .filter(|&n| n <= MAX_DATA)
        .ok_or_else(|| Some(format!("data length {dl}")))?;
    let body_at = at + 28;
    let Some(body) = bytes.get(body_at..body_at + cl + dl) else {
        return Err(None);
    };
    let channel = std::str::from_utf8(&body[..cl])
        .map_err(|_| Some("channel name not UTF-8".to_string()))?
        .to_owned();
    let event = LogEvent {
        number,
        utime,
        channel,
        data: body[cl..].to_vec(),
    };
    Ok((event, body_at + cl + dl))
}

/// The next sync word at or after `from`.
fn next_sync(bytes: &[u8], from: usize) -> Option<usize> {
    let sync = SYNC.to_be_bytes();
    bytes
        .get(from..)?
        .windows(4)
        .position(|w| w == sync)
        .map(|p| from + p)
}

/// Parses an LCM log. A file that does not start with an event is an error naming what is
/// there; after that, damaged stretches (and garbage at the end) are skipped to the next sync
/// word and listed in [`LogRead::skipped`], and a cut-short last event is dropped
/// ([`LogRead::truncated_tail`]) — as lcm-logger's own reader does.
pub fn parse_log(bytes: &[u8], path: &str) -> Result<LogRead, RecordingError> {
    let mut out = LogRead::default();
    let mut at = 0usize;
    while at < bytes.len() {
        match event_at(bytes, at) {
            Ok((e, next)) => {
                out.events.push(e);
                at = next;
            }
            Err(why) if out.events.is_empty() && out.skipped.is_empty() => {
                return Err(RecordingError::Format {
                    path: path.to_owned(),
                    what: why.unwrap_or_else(|| "a cut-short first event".into()),
                    offset: at as u64,
                });
            }
            Err(why) => {
                // A frame that runs past the end, with nothing after it to resync on, is a
                // cut-short last event; anything else is damage to skip.
                match next_sync(bytes, at + 1) {
                    None if why.is_none() => {
                        out.truncated_tail = true;
                        break;
                    }
                    None => {
                        out.skipped.push((at as u64, (bytes.len() - at) as u64));
                        break;
                    }
                    Some(next) => {
                        out.skipped.push((at as u64, (next - at) as u64));
                        at = next;
                    }
                }
            }
        }
    }
    for note in out.notes() {
        tracing::warn!(path, "{note}");
    }
    Ok(out)
}

/// Parses a whole LCM log into its events ([`parse_log`], notes logged as warnings).
pub fn parse_events(bytes: &[u8], path: &str) -> Result<Vec<LogEvent>, RecordingError> {
    parse_log(bytes, path).map(|r| r.events)
}

/// Reads an LCM log file ([`parse_log`]).
pub fn read_log(path: &Path) -> Result<LogRead, RecordingError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| RecordingError::Io {
        path: name.clone(),
        source,
    })?;
    parse_log(&bytes, &name)
}

/// Reads an LCM log file's events.
pub fn read_events(path: &Path) -> Result<Vec<LogEvent>, RecordingError> {
    read_log(path).map(|r| r.events)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::{RebuildOptions, run_log_from_events};

    #[test]
    fn events_round_trip_and_truncation_is_tolerated_and_garbage_skipped() {
        let mut w = LogWriter::new(Vec::new());
        w.write(5, "A", b"xyz").unwrap();
        w.write(7, "BB", b"").unwrap();
        let bytes = w.finish().unwrap();
        let ev = parse_events(&bytes, "t").unwrap();
        assert_eq!(ev.len(), 2);
        assert_eq!(
            ev[0],
            LogEvent {
                number: 0,
                utime: 5,
                channel: "A".into(),
                data: b"xyz".to_vec()
            }
        );
        assert_eq!(ev[1].number, 1);
        let cut = parse_log(&bytes[..bytes.len() - 1], "t").unwrap();
        assert_eq!(cut.events.len(), 1);
        assert!(cut.truncated_tail && cut.skipped.is_empty());
        // Trailing garbage once made the whole log unreadable: it is skipped and counted.
        let mut tail = bytes.clone();
        let garbage = b"garbage after the last event, long enough to be no frame";
        tail.extend_from_slice(garbage);
        let read = parse_log(&tail, "t").unwrap();
        assert_eq!(read.events, ev);
        assert_eq!(
            read.skipped,
            vec![(bytes.len() as u64, garbage.len() as u64)]
        );
        assert!(
            read.notes()[0].contains(&format!("{} bytes", garbage.len())),
            "{:?}",
            read.notes()
        );
        // Damage between events: read on at the next one.
        let mut mid = bytes.clone();
        let second = bytes.len() - (28 + 2);
        mid.splice(second..second, b"JUNK".iter().copied());
        let read = parse_log(&mid, "t").unwrap();
        assert_eq!(read.events, ev);
        assert_eq!(read.skipped, vec![(second as u64, 4)]);
        let mut broken = bytes.clone();
        broken[0] = 0;
        assert!(matches!(
            parse_events(&broken, "t"),
            Err(RecordingError::Format { offset: 0, .. })
        ));
    }

    proptest::proptest! {
        /// Any bytes: events or a typed error, never a panic; a log of valid events parses back.
        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..400)) {
            let _ = parse_events(&bytes, "fuzz");
            let mut w = LogWriter::new(Vec::new());
            w.write(1, "X", &bytes).unwrap();
            let ev = parse_events(&w.finish().unwrap(), "fuzz").unwrap();
            proptest::prop_assert_eq!(&ev[0].data, &bytes);
            let _ = run_log_from_events(&ev, "fuzz", RebuildOptions::default());
        }
    }

    #[test]
    fn no_header_is_named() {
        let mut w = LogWriter::new(Vec::new());
        w.write(5, "X/ROBOT_STATUS", b"junk").unwrap();
        let ev = parse_events(&w.finish().unwrap(), "f.lcmlog").unwrap();
        let e = run_log_from_events(&ev, "f.lcmlog", RebuildOptions::default()).unwrap_err();
        assert!(e.to_string().contains("RUN_HEADER"), "{e}");
    }
}
