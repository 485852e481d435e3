//! LCM event logs (the file format of `lcm-logger`) and the [`RunLog`] rebuilt from one: what
//! `cotransport launch` records and `cotransport report LOGFILE` reads. Pure Rust, so reading a
//! recording needs no liblcm.
//!
//! File format (big-endian, as liblcm's `lcm_eventlog`): per event the sync word `0xEDA1DA01`
//! (u32), the event number (i64), the receive time in µs since the epoch (i64), the channel's
//! length (i32), the data's length (i32), the channel bytes, the data bytes.
//!
//! A recording carries the run's static description on channel `[prefix]RUN_HEADER` (JSON of
//! [`RecordedHeader`], published by the launcher once a second): a log without it cannot be
//! turned into a report. Samples come from the world's ground truth (`WORLD_TRUTH`, a
//! `tracking_poses` at the sample period), with each robot's newest `ROBOT_STATUS` and the
//! newest `DESIRED_WRENCH` at that moment. Undecodable events are skipped; duplicated and stale
//! ones are dropped as the bus drops them ([`comms::sequence`]).

use crate::runlog::{Event, RobotSample, RunHeader, RunLog, RunOutcome, Sample};
use crate::sim_run::robot_node::channels;
use comms::Message;
use comms::wire::decode_message;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use std::path::Path;
use thiserror::Error;

/// Sync word at the start of every event.
pub const SYNC: u32 = 0xEDA1_DA01;
/// Channel carrying the run header (JSON of [`RecordedHeader`]), after the prefix.
pub const RUN_HEADER: &str = "RUN_HEADER";
/// Channel carrying the world's true poses (a `tracking_poses`), after the prefix.
pub const WORLD_TRUTH: &str = "WORLD_TRUTH";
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

/// Why a recording could not be read or used.
#[derive(Debug, Error)]
pub enum RecordingError {
    /// The file could not be read.
    #[error("cannot read the LCM log {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The bytes are not an LCM event log.
    #[error("{path} is not an LCM event log: {what} at byte {offset}")]
    Format {
        /// The file.
        path: String,
        /// What was wrong.
        what: String,
        /// Where.
        offset: u64,
    },
    /// No run header in the log.
    #[error(
        "{path} holds no {RUN_HEADER} event: record the channels of a `cotransport launch` run (e.g. `lcm-logger -c 'PREFIX.*'`)"
    )]
    NoHeader {
        /// The file.
        path: String,
    },
    /// The run header does not parse.
    #[error("{path}: the {RUN_HEADER} event is not a run header: {reason}")]
    BadHeader {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
    /// The run header's path does not make a path.
    #[error("{path}: the run header's path is unusable: {reason}")]
    BadPath {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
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

/// Parses a whole LCM log. A truncated last event (the logger was killed while writing) is
/// dropped with a warning; anything else malformed is an error naming the offset.
pub fn parse_events(bytes: &[u8], path: &str) -> Result<Vec<LogEvent>, RecordingError> {
    let mut out = Vec::new();
    let mut at = 0usize;
    let bad = |what: String, offset: usize| RecordingError::Format {
        path: path.to_owned(),
        what,
        offset: offset as u64,
    };
    while at < bytes.len() {
        let start = at;
        let Some(head) = bytes.get(at..at + 28) else {
            tracing::warn!(path, offset = start, "truncated last event dropped");
            break;
        };
        let sync = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
        if sync != SYNC {
            return Err(bad(format!("sync word {sync:#010x}"), start));
        }
        let be64 = |b: &[u8]| i64::from_be_bytes(b.try_into().unwrap_or([0; 8]));
        let number = be64(&head[4..12]);
        let utime = be64(&head[12..20]);
        let cl = i32::from_be_bytes([head[20], head[21], head[22], head[23]]);
        let dl = i32::from_be_bytes([head[24], head[25], head[26], head[27]]);
        let cl = usize::try_from(cl)
            .ok()
            .filter(|&n| n <= MAX_CHANNEL)
            .ok_or_else(|| bad(format!("channel length {cl}"), start))?;
        let dl = usize::try_from(dl)
            .ok()
            .filter(|&n| n <= MAX_DATA)
            .ok_or_else(|| bad(format!("data length {dl}"), start))?;
        at += 28;
        let Some(body) = bytes.get(at..at + cl + dl) else {
            tracing::warn!(path, offset = start, "truncated last event dropped");
            break;
        };
        let channel = std::str::from_utf8(&body[..cl])
            .map_err(|_| bad("channel name not UTF-8".into(), start))?
            .to_owned();
        out.push(LogEvent {
            number,
            utime,
            channel,
            data: body[cl..].to_vec(),
        });
        at += cl + dl;
    }
    Ok(out)
}

/// Reads an LCM log file.
pub fn read_events(path: &Path) -> Result<Vec<LogEvent>, RecordingError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| RecordingError::Io {
        path: name.clone(),
        source,
    })?;
    parse_events(&bytes, &name)
}

/// What the launcher publishes on `RUN_HEADER`: the log header plus what rebuilding the path
/// error needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedHeader {
    /// The run log's header (sample period = the world's truth period).
    pub header: RunHeader,
    /// The control logic's characteristic radius (path metric), m.
    pub characteristic_radius: f64,
    /// Time limit of the run, s.
    pub time_limit: f64,
}

/// Rebuilds a [`RunLog`] from a recording's events (see the module documentation).
pub fn run_log_from_events(events: &[LogEvent], path: &str) -> Result<RunLog, RecordingError> {
    let (prefix, rec) = events
        .iter()
        .find_map(|e| {
            let prefix = e.channel.strip_suffix(RUN_HEADER)?;
            Some((
                prefix.to_owned(),
                serde_json::from_slice::<RecordedHeader>(&e.data),
            ))
        })
        .ok_or_else(|| RecordingError::NoHeader {
            path: path.to_owned(),
        })?;
    let rec = rec.map_err(|e| RecordingError::BadHeader {
        path: path.to_owned(),
        reason: e.to_string(),
    })?;
    let poses: Vec<geometry::Pose2> = rec
        .header
        .path
        .iter()
        .map(|p| geometry::Pose2::new(p[0], p[1], p[2]))
        .collect();
    let eval_path = estimation::Path::new(poses, rec.characteristic_radius).map_err(|e| {
        RecordingError::BadPath {
            path: path.to_owned(),
            reason: e.to_string(),
        }
    })?;
    let n = rec.header.robots;
    let mut b = Builder {
        status: vec![None; n],
        formations: Vec::new(),
        wrench: None,
        samples: Vec::new(),
        events: Vec::new(),
        finished_at: None,
        standstill: None,
        last_truth: 0.0,
    };
    let mut next_sample = f64::NEG_INFINITY;
    let mut bad = 0u64;
    // Duplicated and reordered packets are judged as the bus judges them.
    let mut filter = comms::sequence::SequenceFilter::new();
    for e in events {
        let Some(ch) = e.channel.strip_prefix(prefix.as_str()) else {
            continue;
        };
        if ch == RUN_HEADER {
            continue;
        }
        let msg = match decode_message(&e.data) {
            Ok((h, m)) => {
                let v = filter.check(h.sender, h.session, ch, h.seq, m.is_state());
                if v != comms::sequence::Verdict::Deliver {
                    continue;
                }
                m
            }
            Err(_) => {
                bad += 1;
                continue;
            }
        };
        match (ch, msg) {
            (WORLD_TRUTH, Message::Tracking(truth)) => {
                b.last_truth = truth.stamp;
                // Thin to the header's period (the world may publish faster).
                if truth.stamp + 1e-9 < next_sample {
                    continue;
                }
                next_sample = truth.stamp + rec.header.sample_period;
                b.sample(&truth, &eval_path, n);
            }
            (channels::STATUS, Message::RobotStatus(s)) => b.status(s),
            (channels::WRENCH, Message::DesiredWrench(w)) => {
                if w.finished && b.finished_at.is_none() {
                    b.finished_at = Some(b.last_truth);
                }
                b.wrench = Some(w);
            }
            (channels::STANDSTILL, Message::Standstill(s)) => {
                b.events.push(Event {
                    t: b.last_truth,
                    robot: (s.source < n as u32).then_some(s.source as usize),
                    kind: "safety".into(),
                    text: format!("standstill from {}: {}", s.source, s.reason),
                });
                if b.standstill.is_none() {
                    b.standstill = Some(format!("standstill from {}: {}", s.source, s.reason));
                }
            }
            _ => {}
        }
    }
    if bad > 0 {
        tracing::info!(path, bad, "undecodable events skipped");
    }
    let end_time = b.samples.last().map_or(0.0, |s| s.t);
    let wall_time = match (events.first(), events.last()) {
        (Some(a), Some(z)) => (z.utime - a.utime) as f64 * 1e-6,
        _ => 0.0,
    };
    let (success, reason) = match (&b.finished_at, &b.standstill) {
        (Some(_), _) => (true, "path completed".to_string()),
        (None, Some(r)) => (false, r.clone()),
        (None, None) if end_time >= rec.time_limit => {
            (false, format!("time limit of {} s reached", rec.time_limit))
        }
        (None, None) => (
            false,
            "recording ended before the path was completed".into(),
        ),
    };
    Ok(RunLog {
        header: rec.header,
        samples: b.samples,
        events: b.events,
        outcome: RunOutcome {
            success,
            completion_time: b.finished_at,
            reason,
            end_time,
            wall_time,
        },
    })
}

struct Builder {
    status: Vec<Option<comms::RobotStatusMsg>>,
    formations: Vec<u64>,
    wrench: Option<comms::DesiredWrenchMsg>,
    samples: Vec<Sample>,
    events: Vec<Event>,
    finished_at: Option<f64>,
    standstill: Option<String>,
    last_truth: f64,
}

fn mode_name(code: u8) -> String {
    control::robot::Mode::from_code(code).map_or_else(|| format!("mode {code}"), |m| m.to_string())
}

impl Builder {
    fn status(&mut self, s: comms::RobotStatusMsg) {
        let Some(slot) = self.status.get_mut(s.robot as usize) else {
            return;
        };
        let t = self.last_truth;
        let robot = s.robot as usize;
        let old_mode = slot.as_ref().map(|o| o.mode);
        if old_mode != Some(s.mode) {
            self.events.push(Event {
                t,
                robot: Some(robot),
                kind: "mode".into(),
                text: format!(
                    "{} → {}",
                    old_mode.map_or_else(|| "start".to_string(), mode_name),
                    mode_name(s.mode)
                ),
            });
        }
        if s.formation != 0 && !self.formations.contains(&s.formation) {
            self.formations.push(s.formation);
            self.events.push(Event {
                t,
                robot: None,
                kind: "formation".into(),
                text: format!("formation {:016x} adopted (robot {robot})", s.formation),
            });
        }
        *slot = Some(s);
    }

    fn sample(&mut self, truth: &comms::TrackingMsg, eval_path: &estimation::Path, n: usize) {
        let Some(o) = truth.object else { return };
        let robots = (0..n)
            .map(|i| {
                let pose = truth
                    .robots
                    .iter()
                    .find(|r| r.robot as usize == i)
                    .map_or([f64::NAN; 3], |r| r.pose);
                let st = self.status[i].as_ref();
                RobotSample {
                    pose,
                    mode: st.map_or(0, |s| s.mode),
                    f_des: st.map_or(0.0, |s| s.f_des),
                    f_meas: st.map_or(0.0, |s| s.f_meas),
                    orientation_error: st.map_or(0.0, |s| s.orientation_error),
                    lateral_error: st.map_or(0.0, |s| s.lateral_error),
                }
            })
            .collect();
        let (wrench, progress) = self
            .wrench
            .as_ref()
            .map_or(([0.0; 3], 0.0), |w| (w.f_d, w.progress));
        self.samples.push(Sample {
            t: truth.stamp,
            object: o,
            reference: o,
            path_error: eval_path
                .closest_point(geometry::Vec2::new(o[0], o[1]))
                .distance,
            progress,
            wrench,
            robots,
        });
    }
}

/// Reads a recording and rebuilds its run log.
pub fn read_recording(path: &Path) -> Result<RunLog, RecordingError> {
    let events = read_events(path)?;
    run_log_from_events(&events, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_round_trip_and_truncation_is_tolerated() {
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
        let cut = parse_events(&bytes[..bytes.len() - 1], "t").unwrap();
        assert_eq!(cut.len(), 1);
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
            let _ = run_log_from_events(&ev, "fuzz");
        }
    }

    #[test]
    fn no_header_is_named() {
        let mut w = LogWriter::new(Vec::new());
        w.write(5, "X/ROBOT_STATUS", b"junk").unwrap();
        let ev = parse_events(&w.finish().unwrap(), "f.lcmlog").unwrap();
        let e = run_log_from_events(&ev, "f.lcmlog").unwrap_err();
        assert!(e.to_string().contains("RUN_HEADER"), "{e}");
    }
}
