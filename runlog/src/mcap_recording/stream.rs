//! The messages of a run's channels, as encoded bytes, one sample or event at a time: what
//! `run.mcap` holds ([`super::write_mcap`], after the run) and what the live view serves
//! (`crate::live`, while it runs) — one encoder, so the two cannot differ.

use super::messages::{self, ObjectState, Outcome, RobotState, Run, Wrench};
use super::{FORCES_PERIOD_S, McapWriteError, SCENE_PERIOD_S, scene, topics};
use crate::{Event, EventKind, RunHeader, RunOutcome, Sample};
use foxglove::Encode;
use foxglove::messages::Log;
use serde::Serialize;

/// Spacing of the covered path's points in the scene, s of run time.
pub const COVERED_SPACING_S: f64 = 0.25;

/// One channel: its topic, its schema and its messages' encoding.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSpec {
    /// Topic (`/tf`, `/robot/0`, …).
    pub topic: String,
    /// Schema name (`foxglove.FrameTransforms`, `cotransport.RobotState`, …).
    pub schema_name: String,
    /// Schema encoding (`protobuf` or `jsonschema`).
    pub schema_encoding: String,
    /// The schema itself.
    pub schema_data: Vec<u8>,
    /// Message encoding (`protobuf` or `json`).
    pub message_encoding: String,
}

/// Index of a channel in [`Stream::channels`].
pub type ChannelIndex = usize;

/// Where a [`Stream`] hands each message: its channel, its log time (ns) and its bytes.
pub type Put<'a> = dyn FnMut(ChannelIndex, u64, &[u8]) -> Result<(), McapWriteError> + 'a;

// Fixed places of the channels; the robots' follow the last.
const TF: usize = 0;
const SCENE: usize = 1;
const FORCES: usize = 2;
const OBJECT: usize = 3;
const WRENCH: usize = 4;
const EVENTS: usize = 5;
const FORMATION: usize = 6;
const STANDSTILL: usize = 7;
const RUN: usize = 8;
const OUTCOME: usize = 9;
const FIRST_ROBOT: usize = 10;

fn proto_spec<T: Encode>(topic: &str) -> Result<ChannelSpec, McapWriteError> {
    let schema = T::get_schema().ok_or(McapWriteError::Encode {
        what: "well-known",
        reason: format!("no schema for the messages of {topic}"),
    })?;
    Ok(ChannelSpec {
        topic: topic.into(),
        schema_name: schema.name,
        schema_encoding: schema.encoding,
        schema_data: schema.data.into_owned(),
        message_encoding: T::get_message_encoding(),
    })
}

fn json_spec<T: schemars::JsonSchema>(topic: &str) -> ChannelSpec {
    let (name, data) = messages::schema_of::<T>();
    ChannelSpec {
        topic: topic.into(),
        schema_name: name,
        schema_encoding: "jsonschema".into(),
        schema_data: data,
        message_encoding: "json".into(),
    }
}

/// The run's channels and the state between samples (the covered path, when the scene and the
/// force arrows were last sent).
pub struct Stream {
    header: RunHeader,
    channels: Vec<ChannelSpec>,
    path: Option<estimation::Path>,
    covered: Vec<[f64; 2]>,
    next_covered: f64,
    last_scene_slot: Option<f64>,
    last_forces_slot: Option<f64>,
    buf: Vec<u8>,
}

impl Stream {
    /// The channels of a run with this header.
    pub fn new(header: &RunHeader) -> Result<Self, McapWriteError> {
        let mut channels = vec![
            proto_spec::<foxglove::messages::FrameTransforms>(topics::TF)?,
            proto_spec::<foxglove::messages::SceneUpdate>(topics::SCENE)?,
            proto_spec::<foxglove::messages::SceneUpdate>(topics::FORCES)?,
            json_spec::<ObjectState>(topics::OBJECT),
            json_spec::<Wrench>(topics::WRENCH),
            proto_spec::<Log>(topics::EVENTS)?,
            json_spec::<messages::Event>(topics::FORMATION),
            json_spec::<messages::Event>(topics::STANDSTILL),
            json_spec::<Run>(topics::RUN),
            json_spec::<Outcome>(topics::OUTCOME),
        ];
        channels.extend((0..header.robots).map(|i| json_spec::<RobotState>(&topics::robot(i))));
        let poses = header
            .path
            .iter()
            .map(|p| geometry::Pose2::new(p[0], p[1], p[2]))
            .collect();
        // The characteristic radius weighs heading in the pose metric only; the closest point by
        // position does not use it.
        let path = estimation::Path::new(poses, 1.0).ok();
        Ok(Self {
            header: header.clone(),
            channels,
            path,
            covered: Vec::new(),
            next_covered: f64::NEG_INFINITY,
            last_scene_slot: None,
            last_forces_slot: None,
            buf: Vec::with_capacity(4096),
        })
    }

    /// Every channel, in the order of their indices.
    pub fn channels(&self) -> &[ChannelSpec] {
        &self.channels
    }

    fn proto<T: Encode>(
        &mut self,
        ch: ChannelIndex,
        ns: u64,
        msg: &T,
        put: &mut Put<'_>,
    ) -> Result<(), McapWriteError> {
        self.buf.clear();
        msg.encode(&mut self.buf)
            .map_err(|e| McapWriteError::Encode {
                what: "protobuf",
                reason: e.to_string(),
            })?;
        put(ch, ns, &self.buf)
    }

    fn json<T: Serialize>(
        &mut self,
        ch: ChannelIndex,
        ns: u64,
        msg: &T,
        put: &mut Put<'_>,
    ) -> Result<(), McapWriteError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, msg).map_err(|e| McapWriteError::Encode {
            what: "JSON",
            reason: e.to_string(),
        })?;
        put(ch, ns, &self.buf)
    }

    /// `/run`: the run's description, once at its start.
    pub fn start(&mut self, ns: u64, put: &mut Put<'_>) -> Result<(), McapWriteError> {
        let h = &self.header;
        let run = Run {
            scenario: h.scenario.clone(),
            seed: h.seed,
            organizer: h.organizer.clone(),
            robots: h.robots,
            robot_radius: h.robot_radius,
            sensor_length: h.sensor_length,
            max_force: h.max_force,
            sample_period: h.sample_period,
            lab: h.lab,
            poses_from: super::poses_from(h).into(),
            lacks: h
                .provenance
                .as_ref()
                .map_or_else(Vec::new, |p| p.lacks.clone()),
        };
        self.json(RUN, ns, &run, put)
    }

    /// Heading of the object at `s` minus the path's at the closest point, rad (NaN without a
    /// path).
    pub fn heading_error(&self, s: &Sample) -> f64 {
        self.path.as_ref().map_or(f64::NAN, |path| {
            let p = path.closest_point(geometry::Vec2::new(s.object[0], s.object[1]));
            geometry::wrap_angle(s.object[2] - p.pose.theta)
        })
    }

    /// One sample's messages at `ns`: the frames, the scene and the force arrows when their
    /// period starts anew, the object, the wrench and every robot.
    pub fn sample(&mut self, s: &Sample, ns: u64, put: &mut Put<'_>) -> Result<(), McapWriteError> {
        let at = scene::stamp(ns);
        self.proto(TF, ns, &scene::transforms(s, at), put)?;
        if s.t >= self.next_covered {
            self.covered.push([s.object[0], s.object[1]]);
            self.next_covered = s.t + COVERED_SPACING_S;
        }
        let slot = (s.t / SCENE_PERIOD_S).floor();
        if self.last_scene_slot != Some(slot) {
            self.last_scene_slot = Some(slot);
            let update = scene::scene(&self.header, &self.covered, at);
            self.proto(SCENE, ns, &update, put)?;
        }
        let slot = (s.t / FORCES_PERIOD_S).floor();
        if self.last_forces_slot != Some(slot) {
            self.last_forces_slot = Some(slot);
            self.proto(FORCES, ns, &scene::forces(&self.header, s, at), put)?;
        }
        let object = ObjectState {
            pose: s.object.into(),
            reference: s.reference.into(),
            path_error: s.path_error,
            heading_error: self.heading_error(s),
            progress: s.progress,
        };
        self.json(OBJECT, ns, &object, put)?;
        let wrench = Wrench {
            fx: s.wrench[0],
            fy: s.wrench[1],
            tau: s.wrench[2],
        };
        self.json(WRENCH, ns, &wrench, put)?;
        for (i, r) in s.robots.iter().enumerate().take(self.header.robots) {
            let state = RobotState {
                robot: i,
                pose: r.pose.iter().all(|v| v.is_finite()).then(|| r.pose.into()),
                mode: r.mode.name().into(),
                mode_code: r.mode.code(),
                f_des: r.f_des,
                f_meas: r.f_meas,
                orientation_error: r.orientation_error,
                lateral_error: r.lateral_error,
            };
            self.json(FIRST_ROBOT + i, ns, &state, put)?;
        }
        Ok(())
    }

    /// One event at `ns`: a `/events` line, and `/formation` or `/standstill` for those kinds.
    pub fn event(&mut self, e: &Event, ns: u64, put: &mut Put<'_>) -> Result<(), McapWriteError> {
        let line = Log {
            timestamp: Some(scene::stamp(ns)),
            level: super::event_level(&e.kind) as i32,
            message: format!("{}: {}", e.kind.name(), e.kind),
            name: super::event_source(e),
            file: String::new(),
            line: 0,
        };
        self.proto(EVENTS, ns, &line, put)?;
        let own = messages::Event {
            robot: e.robot,
            kind: e.kind.name().to_string(),
            text: e.kind.to_string(),
        };
        match e.kind {
            EventKind::Formation { .. } => self.json(FORMATION, ns, &own, put),
            EventKind::Safety { .. } => self.json(STANDSTILL, ns, &own, put),
            _ => Ok(()),
        }
    }

    /// `/outcome`, once at the end.
    pub fn outcome(
        &mut self,
        o: &RunOutcome,
        ns: u64,
        put: &mut Put<'_>,
    ) -> Result<(), McapWriteError> {
        let outcome = Outcome {
            success: o.success,
            completion_time: o.completion_time,
            reason: o.reason.clone(),
            end_time: o.end_time,
        };
        self.json(OUTCOME, ns, &outcome, put)
    }
}
