//! `run.mcap`: a run as robotics tools read it. Foxglove (and any MCAP reader) opens it without
//! set-up; `docs/foxglove-layout.json` arranges the panels (3D scene, forces, path error, events).
//!
//! Written from the [`RunLog`] once the run is over, so the 100 Hz loop is untouched and every
//! way of running (`run`, `batch`, `launch`, `report`) writes the same file. Log time is the
//! run's time since its start (the samples' `t`), in nanoseconds; publish time equals it.
//!
//! Channels (topic, schema, encoding), one message per sample unless said otherwise:
//!
//! | topic | schema | encoding |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransforms`: world → `object`, `reference`, `robot_<i>` | protobuf |
//! | `/scene` | `foxglove.SceneUpdate`: lab, path, covered path, object, robots with numbers; at the first sample and at every sample that starts a new [`SCENE_PERIOD_S`] | protobuf |
//! | `/forces` | `foxglove.SceneUpdate`: measured and desired force arrows, desired wrench; at the first sample and at every sample that starts a new [`FORCES_PERIOD_S`] | protobuf |
//! | `/object` | `cotransport.ObjectState` | json |
//! | `/wrench` | `cotransport.Wrench` | json |
//! | `/robot/<i>` | `cotransport.RobotState` (one channel per robot) | json |
//! | `/events` | `foxglove.Log`: every event of the log | protobuf |
//! | `/formation` | `cotransport.Event`: the `formation` events | json |
//! | `/standstill` | `cotransport.Event`: the `safety` events | json |
//! | `/run` | `cotransport.Run`: once, at the first sample | json |
//! | `/outcome` | `cotransport.Outcome`: once, at the end time (or the last sample or event, if later) | json |
//!
//! A metadata record `cotransport.run` holds the scenario, seed, organizer, where the poses come
//! from and the outcome as text.
//!
//! A hardware recording's log (`report REC --scenario S`, `crate::hardware`) has the poses the
//! tracker saw: a robot it did not see in a frame has no transform in that `/tf` message and no
//! pose in its `/robot/<i>` message, and `/run` says the poses are the tracker's and what the
//! recording lacks.

pub mod messages;
pub mod scene;
pub mod stream;

use crate::{Event, EventKind, RunLog};
use foxglove::messages::log::Level;
use mcap::records::{MessageHeader, Metadata};
use std::collections::BTreeMap;
use std::io::{Cursor, Seek, Write};
pub use stream::{COVERED_SPACING_S, ChannelIndex, ChannelSpec, Stream};
use thiserror::Error;

/// Name of the recording in a run folder.
pub const MCAP_FILE: &str = "run.mcap";
/// How often the (frame-locked) scene is sent again, so a viewer that seeks finds it, s.
pub const SCENE_PERIOD_S: f64 = 1.0;
/// How often the force arrows are sent, s: a viewer's eye needs no more, and at every sample
/// they would be the bulk of the file (the forces' values are on `/robot/<i>` at every sample).
pub const FORCES_PERIOD_S: f64 = 0.1;
/// Latest time a recording can hold: Foxglove's timestamps count seconds in a u32.
const MAX_TIME_S: f64 = u32::MAX as f64;

/// Topics of the recording.
pub mod topics {
    /// Frame transforms.
    pub const TF: &str = "/tf";
    /// The scene (bodies, lab, path).
    pub const SCENE: &str = "/scene";
    /// Force arrows.
    pub const FORCES: &str = "/forces";
    /// The object's state.
    pub const OBJECT: &str = "/object";
    /// The desired wrench.
    pub const WRENCH: &str = "/wrench";
    /// Every event.
    pub const EVENTS: &str = "/events";
    /// Formation events.
    pub const FORMATION: &str = "/formation";
    /// Safety (standstill) events.
    pub const STANDSTILL: &str = "/standstill";
    /// The run's description.
    pub const RUN: &str = "/run";
    /// The run's outcome.
    pub const OUTCOME: &str = "/outcome";

    /// Robot `i`'s state.
    pub fn robot(i: usize) -> String {
        format!("/robot/{i}")
    }
}

/// Why the recording could not be written.
#[derive(Debug, Error)]
pub enum McapWriteError {
    /// The MCAP writer failed (I/O, or a record it refused).
    #[error("cannot write the MCAP recording: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A time in the log cannot be a recording's timestamp.
    #[error("{what} at t = {t} s: a recording's times must be finite, ≥ 0 and below 2^32 s")]
    Time {
        /// Which record.
        what: String,
        /// Its time, s.
        t: f64,
    },
    /// A message could not be encoded.
    #[error("cannot encode a {what} message: {reason}")]
    Encode {
        /// The message type.
        what: &'static str,
        /// Why.
        reason: String,
    },
}

/// Nanoseconds since the start of a time `t` in seconds, or why it cannot be one.
pub fn nanos(t: f64, what: impl FnOnce() -> String) -> Result<u64, McapWriteError> {
    if t.is_finite() && (0.0..MAX_TIME_S).contains(&t) {
        Ok((t * 1e9).round() as u64)
    } else {
        Err(McapWriteError::Time { what: what(), t })
    }
}

/// Where a run's poses come from: the simulator's truth, or a hardware recording's channel.
pub fn poses_from(h: &crate::RunHeader) -> &str {
    h.provenance
        .as_ref()
        .map_or("simulator", |p| p.poses_from.as_str())
}

/// Level of an event's log line: safety stops are errors, faults warnings, chatter debug.
pub fn event_level(kind: &EventKind) -> Level {
    match kind {
        EventKind::Safety { .. } => Level::Error,
        EventKind::Fault { .. } | EventKind::RobotLost { .. } | EventKind::ProcessEnded { .. } => {
            Level::Warning
        }
        EventKind::Approach { .. } | EventKind::View { .. } | EventKind::Obstruction { .. } => {
            Level::Debug
        }
        _ => Level::Info,
    }
}

/// Who an event is about, as the log line's name.
pub fn event_source(e: &Event) -> String {
    match e.robot {
        Some(i) => format!("robot {i}"),
        None => "team".into(),
    }
}

/// Writes `log` as an MCAP recording into `out` (see the module documentation) and returns the
/// sink. Checks every time first: nothing is written for a log with a time that cannot be a
/// timestamp.
pub fn write_mcap<W: Write + Seek>(log: &RunLog, out: W) -> Result<W, McapWriteError> {
    let h = &log.header;
    let sample_ns = log
        .samples
        .iter()
        .enumerate()
        .map(|(i, s)| nanos(s.t, || format!("sample {i}")))
        .collect::<Result<Vec<_>, _>>()?;
    let event_ns = log
        .events
        .iter()
        .enumerate()
        .map(|(i, e)| nanos(e.t, || format!("event {i} ({})", e.kind)))
        .collect::<Result<Vec<_>, _>>()?;
    let end_ns = nanos(log.outcome.end_time, || "the end time".into())?;
    // The run starts at its first sample or, if earlier, its first event (the robots' first
    // statuses come at t = 0, before the first sample).
    let start_ns = sample_ns
        .first()
        .copied()
        .map_or(0, |s| event_ns.iter().copied().fold(s, u64::min));
    // The outcome comes last: at the end time, or at the last sample or event if one is later.
    let end_ns = end_ns
        .max(sample_ns.last().copied().unwrap_or(0))
        .max(event_ns.iter().copied().max().unwrap_or(0));

    let opts = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(1)
        .compression_threads(0)
        .profile("")
        .library(format!("cotransport runlog {}", env!("CARGO_PKG_VERSION")));
    let mut w = opts.create(out)?;
    let mut stream = Stream::new(h)?;
    let mut ids = Vec::with_capacity(stream.channels().len());
    for c in stream.channels() {
        let schema = w.add_schema(&c.schema_name, &c.schema_encoding, &c.schema_data)?;
        ids.push(w.add_channel(schema, &c.topic, &c.message_encoding, &BTreeMap::new())?);
    }
    w.write_metadata(&Metadata {
        name: "cotransport.run".into(),
        metadata: BTreeMap::from([
            ("scenario".into(), h.scenario.clone()),
            ("seed".into(), h.seed.to_string()),
            ("organizer".into(), h.organizer.clone()),
            ("robots".into(), h.robots.to_string()),
            ("poses_from".into(), poses_from(h).into()),
            ("success".into(), log.outcome.success.to_string()),
            ("reason".into(), log.outcome.reason.clone()),
        ]),
    })?;
    let mut seq = vec![0u32; ids.len()];
    let mut put = |ch: ChannelIndex, ns: u64, data: &[u8]| -> Result<(), McapWriteError> {
        let header = MessageHeader {
            channel_id: ids[ch],
            sequence: seq[ch],
            log_time: ns,
            publish_time: ns,
        };
        seq[ch] = seq[ch].wrapping_add(1);
        w.write_to_known_channel(&header, data)?;
        Ok(())
    };
    stream.start(start_ns, &mut put)?;

    // Events go in between the samples, in time order (the log keeps them in time order; a
    // stable sort keeps ties as logged).
    let mut order: Vec<usize> = (0..log.events.len()).collect();
    order.sort_by_key(|&i| event_ns[i]);
    let mut next_event = order.iter().peekable();
    for (k, s) in log.samples.iter().enumerate() {
        let ns = sample_ns[k];
        while let Some(&&i) = next_event.peek()
            && event_ns[i] <= ns
        {
            stream.event(&log.events[i], event_ns[i], &mut put)?;
            next_event.next();
        }
        stream.sample(s, ns, &mut put)?;
    }
    for &i in next_event {
        stream.event(&log.events[i], event_ns[i], &mut put)?;
    }
    stream.outcome(&log.outcome, end_ns, &mut put)?;
    w.finish()?;
    Ok(w.into_inner())
}

/// The recording of `log` as bytes ([`write_mcap`] into memory), for writing beside log.json in
/// one transaction.
pub fn mcap_bytes(log: &RunLog) -> Result<Vec<u8>, McapWriteError> {
    Ok(write_mcap(log, Cursor::new(Vec::new()))?.into_inner())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::{RobotSample, RunHeader, RunOutcome, Sample};
    use mcap::MessageStream;

    /// A run of two robots with samples at `times` and these events (the live view's tests too).
    pub(crate) fn log(times: &[f64], events: Vec<Event>) -> RunLog {
        let robot = RobotSample {
            pose: [0.5, 0.0, 3.0],
            mode: crate::RobotMode::Mode(control::robot::Mode::Push),
            f_des: 1.5,
            f_meas: 1.25,
            orientation_error: 0.0,
            lateral_error: 0.0,
        };
        RunLog {
            header: RunHeader {
                version: crate::RUNLOG_VERSION,
                scenario: "t".into(),
                seed: 3,
                organizer: "force".into(),
                object_shape: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
                path: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
                lab: [[-1.0, -1.0], [2.0, 1.0]],
                robot_radius: 0.1,
                sensor_length: 0.05,
                max_force: 5.0,
                robots: 2,
                sample_period: 0.02,
                object_friction_force: None,
                provenance: None,
            },
            samples: times
                .iter()
                .map(|&t| Sample {
                    t,
                    object: [t, 0.01, 0.1],
                    reference: [t, 0.0, 0.0],
                    path_error: 0.01,
                    progress: t,
                    wrench: [1.0, 0.0, 0.0],
                    robots: vec![robot; 2],
                    load_estimate: None,
                })
                .collect(),
            events,
            outcome: RunOutcome {
                success: true,
                completion_time: Some(1.0),
                reason: "path completed".into(),
                end: crate::RunEnd::Completed,
                end_time: times.last().copied().unwrap_or(0.0),
                wall_time: 0.1,
            },
        }
    }

    fn event(t: f64, kind: &str) -> Event {
        let kind = match kind {
            "formation" => EventKind::Formation {
                digest: 1,
                positions: vec![0.5],
                reported_by: None,
            },
            "safety" => EventKind::Safety {
                source: 1,
                reason: vocabulary::StandstillReason::External(
                    vocabulary::ExternalSource::Operator,
                ),
            },
            _ => EventKind::Mode {
                from: None,
                to: crate::RobotMode::Lost,
                reason: None,
            },
        };
        Event {
            t,
            robot: Some(1),
            kind,
        }
    }

    /// (topic, log time) of every message, in file order.
    fn messages(bytes: &[u8]) -> Vec<(String, u64)> {
        MessageStream::new(bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (m.channel.topic.clone(), m.log_time)
            })
            .collect()
    }

    #[test]
    fn one_message_per_sample_and_events_in_time_order() {
        let times: Vec<f64> = (0..150).map(|k| f64::from(k) * 0.02).collect();
        let l = log(
            &times,
            vec![
                event(0.5, "formation"),
                event(1.0, "safety"),
                event(2.99, "mode"),
            ],
        );
        let bytes = mcap_bytes(&l).unwrap();
        let msgs = messages(&bytes);
        let count = |topic: &str| msgs.iter().filter(|(t, _)| t == topic).count();
        assert_eq!(count(topics::TF), 150);
        assert_eq!(count(&topics::robot(1)), 150);
        // Scene at 0, 1 and 2 s; forces every 0.1 s (0.02 s samples: every fifth).
        assert_eq!(count(topics::SCENE), 3);
        assert_eq!(count(topics::FORCES), 30);
        assert_eq!(count(topics::EVENTS), 3);
        assert_eq!(count(topics::FORMATION), 1);
        assert_eq!(count(topics::STANDSTILL), 1);
        assert_eq!(count(topics::RUN), 1);
        assert_eq!(count(topics::OUTCOME), 1);
        let times: Vec<u64> = msgs.iter().map(|m| m.1).collect();
        assert!(times.windows(2).all(|w| w[0] <= w[1]), "out of order");
        let formation = msgs.iter().find(|m| m.0 == topics::FORMATION).unwrap();
        assert_eq!(formation.1, 500_000_000);
    }

    #[test]
    fn a_time_that_cannot_be_a_timestamp_is_refused_by_name() {
        for bad in [f64::NAN, -0.5, f64::INFINITY] {
            let l = log(&[0.0, 0.02], vec![event(bad, "mode")]);
            match mcap_bytes(&l) {
                Err(McapWriteError::Time { what, .. }) => {
                    assert!(what.contains("event 0"), "{what}")
                }
                other => panic!("{bad}: {other:?}"),
            }
        }
    }

    #[test]
    fn heading_error_is_measured_against_the_closest_path_point() {
        // Object at heading 0.1 rad over a straight path at heading 0: 0.1 everywhere.
        let l = log(&[0.0, 0.5, 1.0], Vec::new());
        for e in crate::metrics::object_heading_errors(&l) {
            assert!((e - 0.1).abs() < 1e-12, "{e}");
        }
    }

    /// docs/foxglove-layout.json plots and shows only topics the recording has.
    #[test]
    fn the_checked_in_layout_names_only_recorded_topics() {
        let text = include_str!("../../../docs/foxglove-layout.json");
        let layout: serde_json::Value = serde_json::from_str(text).unwrap();
        let mut known: Vec<String> = [
            topics::TF,
            topics::SCENE,
            topics::FORCES,
            topics::OBJECT,
            topics::WRENCH,
            topics::EVENTS,
            topics::FORMATION,
            topics::STANDSTILL,
            topics::RUN,
            topics::OUTCOME,
        ]
        .map(String::from)
        .to_vec();
        known.extend((0..4).map(topics::robot));
        let mut named = Vec::new();
        fn walk(v: &serde_json::Value, key: Option<&str>, out: &mut Vec<String>) {
            match v {
                serde_json::Value::Object(m) => {
                    for (k, v) in m {
                        if k.starts_with('/') {
                            out.push(k.clone());
                        }
                        walk(v, Some(k), out);
                    }
                }
                serde_json::Value::Array(a) => a.iter().for_each(|v| walk(v, key, out)),
                serde_json::Value::String(s) if matches!(key, Some("value" | "topicToRender")) => {
                    out.push(s.split('.').next().unwrap_or(s).to_string())
                }
                _ => {}
            }
        }
        walk(&layout, None, &mut named);
        assert!(named.len() > 10, "{named:?}");
        for t in named {
            assert!(
                known.contains(&t),
                "the layout names {t}, which run.mcap does not have"
            );
        }
    }
}
