//! The record of one run: what every robot and the object did, sample by sample. `run` writes it,
//! `report` rebuilds the HTML report and the metrics from it, and `launch` gathers it from the
//! per-robot processes. [`metrics`] turns it into the paper's figures; [`mcap_recording`] writes it
//! as an MCAP recording for Foxglove (`run.mcap`); [`recording`] reads and writes the LCM
//! recording of a multi-process run (`run.lcmlog`) it is rebuilt from.

#![warn(missing_docs)]

pub mod approach_metrics;
pub mod consistency;
pub mod event;
pub mod follow;
pub mod hardware;
#[cfg(feature = "live")]
pub mod live;
pub mod mcap_recording;
pub mod metrics;
pub mod recorder;
pub mod recording;
pub mod robot_mode;
pub mod run_end;

pub use event::{Event, EventKind, InfoSource, ModeCause};
pub use robot_mode::RobotMode;
pub use run_end::RunEnd;

use serde::{Deserialize, Serialize};

/// Version of the log format; bumped on incompatible changes. 2: the events' causes and
/// approach changes typed ([`event`]). A log.json of another version is refused, naming both.
pub const RUNLOG_VERSION: u32 = 2;

/// The versions of [`RunHeader`] an LCM recording's run header may carry
/// ([`recording::RecordedHeader`]): the header's fields are the same since version 1, and a log
/// rebuilt from a recording is written in this program's version.
pub const RECORDED_HEADER_VERSIONS: std::ops::RangeInclusive<u32> = 1..=RUNLOG_VERSION;

/// Static description of the run: enough to draw it without the scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunHeader {
    /// Format version ([`RUNLOG_VERSION`]).
    pub version: u32,
    /// Scenario name.
    pub scenario: String,
    /// Seed of the run.
    pub seed: u64,
    /// Organizer used (`force` or `geometric`).
    pub organizer: String,
    /// Object outline in its own frame S (centroid at the origin), counter-clockwise, m.
    pub object_shape: Vec<[f64; 2]>,
    /// Desired path poses `[x, y, θ]` in the world.
    pub path: Vec<[f64; 3]>,
    /// Lab rectangle `[[xmin, ymin], [xmax, ymax]]`, m.
    pub lab: [[f64; 2]; 2],
    /// Robot disc radius, m.
    pub robot_radius: f64,
    /// Sensor protrusion beyond the disc, m.
    pub sensor_length: f64,
    /// Pushing limit f̄, N.
    pub max_force: f64,
    /// Number of robots.
    pub robots: usize,
    /// Sampling period of [`RunLog::samples`], s.
    pub sample_period: f64,
    /// The force that truly slides the object, `μ m g` of `[object]`, N: the simulator's
    /// truth, which the robots are not told (the report draws their estimate beside it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object_friction_force: Option<f64>,
    /// Where the samples' poses come from when not from the simulator's truth (a hardware
    /// run's recording), and what such a record lacks; absent: the simulator's truth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
}

/// Where a run log's poses come from when there was no simulator to tell the truth, and what
/// the record lacks (`report` shows both; docs/report.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The channel the samples' object and robot poses come from: `TRACKING`, the motion
    /// capture as the robots saw it (its noise, latency and dropouts included), so every
    /// pose-based figure (path error, trajectories, snapshots) is the tracker's word.
    pub poses_from: String,
    /// What the recording does not hold, in words, each with what it costs the report.
    pub lacks: Vec<String>,
}

impl RunHeader {
    /// The header of a run of scenario `s` (object outline `shape`, desired `path`), however it
    /// is run (in process or over LCM).
    pub fn for_run(
        s: &scenario::Scenario,
        shape: &geometry::Polygon,
        path: &[geometry::Pose2],
        seed: u64,
        organizer: &str,
        sample_period: f64,
    ) -> Self {
        Self {
            version: RUNLOG_VERSION,
            scenario: s.name.clone(),
            seed,
            organizer: organizer.to_string(),
            object_shape: shape.vertices().iter().map(|v| [v.x, v.y]).collect(),
            path: path.iter().map(|p| [p.x, p.y, p.theta]).collect(),
            lab: [s.lab.min, s.lab.max],
            robot_radius: s.robots.radius,
            sensor_length: s.robots.sensor_length,
            max_force: s.robots.max_force,
            robots: s.robots.count,
            sample_period,
            object_friction_force: s.object_load().ok().map(|l| l.friction_force),
            provenance: None,
        }
    }
}

/// A pose as log.json holds it: JSON has no NaN, so a pose the recording lacks (a robot the
/// tracker did not see) is written `null` and read back as NaN.
fn pose_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let p: [Option<f64>; 3] = Deserialize::deserialize(d)?;
    Ok(p.map(|v| v.unwrap_or(f64::NAN)))
}

/// One robot at one sample time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotSample {
    /// True pose `[x, y, θ]` in the world (from the simulator, or tracking on hardware; NaN
    /// where the tracker did not see the robot, written `null` in log.json).
    #[serde(deserialize_with = "pose_or_nan")]
    pub pose: [f64; 3],
    /// What the robot was doing, or lost (log.json writes the number [`RobotMode::code`]).
    pub mode: RobotMode,
    /// Desired contact force from the allocation QP, N (0 when not pushing).
    pub f_des: f64,
    /// Measured (tared) contact force, N.
    pub f_meas: f64,
    /// Orientation error against the desired contact frame, rad (0 when no target).
    pub orientation_error: f64,
    /// Lateral position error along the edge, m (0 when no target).
    pub lateral_error: f64,
}

/// The whole team and the object at one sample time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time since the start, s.
    pub t: f64,
    /// Object's true pose `[x, y, θ]`.
    pub object: [f64; 3],
    /// Reference pose the control logic steers to `[x, y, θ]`.
    pub reference: [f64; 3],
    /// Distance of the object's centre of mass to the closest point of the path, m.
    pub path_error: f64,
    /// Path progress in [0, 1].
    pub progress: f64,
    /// Desired wrench `[f_x, f_y, τ]` in the object frame S (N, N, N·m).
    pub wrench: [f64; 3],
    /// One entry per robot, in robot id order.
    pub robots: Vec<RobotSample>,
    /// What the control logic believes the object needs to slide, `[F (N), T (N·m), σ_F (N)]`
    /// (its identified load, control::load_estimate), when the run recorded it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load_estimate: Option<[f64; 3]>,
}

/// How the run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunOutcome {
    /// The object reached the end of the path within the time limit without a standstill.
    pub success: bool,
    /// Time at which the path was completed, s.
    pub completion_time: Option<f64>,
    /// Why the run stopped (completed, time limit, standstill reason …), in words.
    pub reason: String,
    /// How the run ended, typed: what code matches on.
    pub end: RunEnd,
    /// Simulated time at the end, s.
    pub end_time: f64,
    /// Wall-clock time the run took, s.
    pub wall_time: f64,
}

/// A run: header, samples, events, outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunLog {
    /// Static description.
    pub header: RunHeader,
    /// Samples at `header.sample_period`.
    pub samples: Vec<Sample>,
    /// Events in time order.
    pub events: Vec<Event>,
    /// Outcome.
    pub outcome: RunOutcome,
}

/// Most robots a log may describe (the allocation's limit, `control::allocation::MAX_ROBOTS`).
pub const MAX_LOG_ROBOTS: usize = control::allocation::MAX_ROBOTS;
/// Most path poses a log may hold.
pub const MAX_LOG_POINTS: usize = 1 << 20;
/// Most outline vertices a log may hold: the outline is checked for self-intersection, pair by
/// pair of edges.
pub const MAX_LOG_OUTLINE: usize = 4096;
/// Shortest and longest sample period a log may have, s.
pub const SAMPLE_PERIOD_RANGE_S: (f64, f64) = (1e-4, 10.0);

/// What makes a log unusable, found before anything is computed or allocated from it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LogError {
    /// The format version is not the one this program reads.
    #[error("run-log version {found}, this program reads version {RUNLOG_VERSION}")]
    Version {
        /// Version in the log.
        found: u32,
    },
    /// A header field is out of its range.
    #[error("header field `{field}` = {value}: {expected}")]
    Field {
        /// The field.
        field: &'static str,
        /// Its value, as written.
        value: String,
        /// What it must be.
        expected: String,
    },
    /// A sample lists another number of robots than the header.
    #[error("sample {index} (t = {t} s) has {found} robots, the header says {expected}")]
    RobotCount {
        /// Index of the sample.
        index: usize,
        /// Its time, s.
        t: f64,
        /// Robots in the sample.
        found: usize,
        /// Robots in the header.
        expected: usize,
    },
    /// Sample times are not finite and strictly increasing.
    #[error("sample {index} at t = {t} s does not come after the previous one at {previous} s")]
    SampleOrder {
        /// Index of the sample.
        index: usize,
        /// Its time, s.
        t: f64,
        /// The previous sample's time, s.
        previous: f64,
    },
    /// A sample holds a value no run records.
    #[error("sample {index} (t = {t} s): {problem}")]
    Sample {
        /// Index of the sample.
        index: usize,
        /// Its time, s.
        t: f64,
        /// What is wrong.
        problem: String,
    },
    /// An event is out of order, out of the run or about a robot the run does not have.
    #[error("event {index} ({kind} at t = {t} s): {problem}")]
    Event {
        /// Index of the event.
        index: usize,
        /// Its kind.
        kind: String,
        /// Its time, s.
        t: f64,
        /// What is wrong.
        problem: String,
    },
    /// The outcome contradicts itself or the samples.
    #[error("outcome: {0}")]
    Outcome(String),
}

fn field(
    field: &'static str,
    value: impl std::fmt::Display,
    expected: impl Into<String>,
) -> LogError {
    LogError::Field {
        field,
        value: value.to_string(),
        expected: expected.into(),
    }
}

impl RunHeader {
    /// Checks every field against its range (a log is input: it may be damaged or forged).
    pub fn validate(&self) -> Result<(), LogError> {
        if self.version != RUNLOG_VERSION {
            return Err(LogError::Version {
                found: self.version,
            });
        }
        self.validate_fields()
    }

    /// [`Self::validate`] but for the version (a recording's header may carry an older one,
    /// [`RECORDED_HEADER_VERSIONS`]).
    pub(crate) fn validate_fields(&self) -> Result<(), LogError> {
        if !(1..=MAX_LOG_ROBOTS).contains(&self.robots) {
            return Err(field(
                "robots",
                self.robots,
                format!("a count in 1 ..= {MAX_LOG_ROBOTS}"),
            ));
        }
        let (lo, hi) = SAMPLE_PERIOD_RANGE_S;
        if !(self.sample_period >= lo && self.sample_period <= hi) {
            return Err(field(
                "sample_period",
                self.sample_period,
                "a period in 1e-4 ..= 10 s",
            ));
        }
        for (name, v) in [
            ("robot_radius", self.robot_radius),
            ("sensor_length", self.sensor_length),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(field(name, v, "a finite length ≥ 0 m"));
            }
        }
        if !(self.max_force.is_finite() && self.max_force > 0.0) {
            return Err(field("max_force", self.max_force, "a finite force > 0 N"));
        }
        let [lmin, lmax] = self.lab;
        if !(lmin.iter().chain(&lmax).all(|v| v.is_finite())
            && lmin[0] < lmax[0]
            && lmin[1] < lmax[1])
        {
            return Err(field(
                "lab",
                format!("{:?}", self.lab),
                "a finite rectangle [min, max]",
            ));
        }
        if self.path.is_empty() || self.path.len() > MAX_LOG_POINTS {
            return Err(field("path", self.path.len(), "1 ..= 2^20 poses"));
        }
        if !self.path.iter().flatten().all(|v| v.is_finite()) {
            return Err(field("path", "a non-finite pose", "finite poses"));
        }
        if self.object_shape.len() < 3 || self.object_shape.len() > MAX_LOG_OUTLINE {
            return Err(field(
                "object_shape",
                self.object_shape.len(),
                format!("3 ..= {MAX_LOG_OUTLINE} vertices"),
            ));
        }
        if !self.object_shape.iter().flatten().all(|v| v.is_finite()) {
            return Err(field(
                "object_shape",
                "a non-finite vertex",
                "finite vertices",
            ));
        }
        // The scenario's rule for an outline: a simple polygon (no self-intersection, no
        // repeated vertex, an area).
        geometry::Polygon::new(
            self.object_shape
                .iter()
                .map(|&[x, y]| geometry::Vec2::new(x, y))
                .collect(),
        )
        .map_err(|e| {
            field(
                "object_shape",
                "the outline",
                format!("a simple polygon ({e})"),
            )
        })?;
        Ok(())
    }
}

impl RunLog {
    /// Checks the header ([`RunHeader::validate`]), the samples (one entry per robot of the
    /// header, times finite and strictly increasing, known mode codes), the events and the
    /// outcome ([`consistency`]).
    pub fn validate(&self) -> Result<(), LogError> {
        self.header.validate()?;
        let mut previous = f64::NEG_INFINITY;
        for (index, s) in self.samples.iter().enumerate() {
            if s.robots.len() != self.header.robots {
                return Err(LogError::RobotCount {
                    index,
                    t: s.t,
                    found: s.robots.len(),
                    expected: self.header.robots,
                });
            }
            if !(s.t.is_finite() && s.t > previous) {
                return Err(LogError::SampleOrder {
                    index,
                    t: s.t,
                    previous,
                });
            }
            previous = s.t;
        }
        self.check_sample_values()?;
        self.check_events()?;
        self.check_outcome()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> RunHeader {
        RunHeader {
            version: RUNLOG_VERSION,
            scenario: "t".into(),
            seed: 1,
            organizer: "force".into(),
            object_shape: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            path: vec![[0.0, 0.0, 0.0]],
            lab: [[-1.0, -1.0], [1.0, 1.0]],
            robot_radius: 0.1,
            sensor_length: 0.05,
            max_force: 5.0,
            robots: 2,
            sample_period: 0.01,
            object_friction_force: None,
            provenance: None,
        }
    }

    fn sample(t: f64, n: usize) -> Sample {
        let r = RobotSample {
            pose: [0.0; 3],
            mode: RobotMode::Mode(control::robot::Mode::Idle),
            f_des: 0.0,
            f_meas: 0.0,
            orientation_error: 0.0,
            lateral_error: 0.0,
        };
        Sample {
            t,
            object: [0.0; 3],
            reference: [0.0; 3],
            path_error: 0.0,
            progress: 0.0,
            wrench: [0.0; 3],
            robots: vec![r; n],
            load_estimate: None,
        }
    }

    fn log(samples: Vec<Sample>) -> RunLog {
        let end_time = samples.iter().map(|s| s.t).fold(0.0, f64::max);
        RunLog {
            header: header(),
            samples,
            events: Vec::new(),
            outcome: RunOutcome {
                success: false,
                completion_time: None,
                reason: String::new(),
                end: RunEnd::Other,
                end_time,
                wall_time: 0.0,
            },
        }
    }

    #[test]
    fn header_fields_out_of_range_are_named() {
        assert_eq!(header().validate(), Ok(()));
        type Change = Box<dyn Fn(&mut RunHeader)>;
        let cases: Vec<(&str, Change)> = vec![
            ("robots", Box::new(|h| h.robots = 1_000_000_000_000_000_000)),
            ("robots", Box::new(|h| h.robots = 0)),
            ("sample_period", Box::new(|h| h.sample_period = f64::NAN)),
            ("sample_period", Box::new(|h| h.sample_period = 0.0)),
            ("max_force", Box::new(|h| h.max_force = f64::INFINITY)),
            ("lab", Box::new(|h| h.lab = [[1.0, 0.0], [0.0, 1.0]])),
            ("path", Box::new(|h| h.path.clear())),
            ("path", Box::new(|h| h.path[0][2] = f64::NAN)),
            ("object_shape", Box::new(|h| h.object_shape.truncate(2))),
            ("robot_radius", Box::new(|h| h.robot_radius = -1.0)),
        ];
        for (name, change) in cases {
            let mut h = header();
            change(&mut h);
            match h.validate() {
                Err(LogError::Field { field, .. }) => assert_eq!(field, name),
                other => panic!("{name}: {other:?}"),
            }
        }
        let mut h = header();
        h.version = 7;
        assert_eq!(h.validate(), Err(LogError::Version { found: 7 }));
    }

    /// A log.json with samples out of order was accepted once: it is refused, naming the sample.
    #[test]
    fn samples_must_be_in_order_and_complete() {
        assert_eq!(
            log(vec![sample(0.0, 2), sample(0.01, 2)]).validate(),
            Ok(())
        );
        assert!(matches!(
            log(vec![sample(0.02, 2), sample(0.01, 2)]).validate(),
            Err(LogError::SampleOrder { index: 1, .. })
        ));
        assert!(matches!(
            log(vec![sample(0.0, 2), sample(0.0, 2)]).validate(),
            Err(LogError::SampleOrder { index: 1, .. })
        ));
        assert!(matches!(
            log(vec![sample(f64::NAN, 2)]).validate(),
            Err(LogError::SampleOrder { index: 0, .. })
        ));
        assert!(matches!(
            log(vec![sample(0.0, 2), sample(0.01, 3)]).validate(),
            Err(LogError::RobotCount {
                index: 1,
                found: 3,
                ..
            })
        ));
    }

    /// A sample's mode is read as a typed value: a number no mode has (a damaged or forged
    /// log.json) fails the reading, naming the number, and a lost robot's 255 reads as lost.
    #[test]
    fn a_mode_code_no_mode_has_fails_the_reading() {
        let good = log(vec![sample(0.0, 2)]);
        let mut json = serde_json::to_value(&good).unwrap();
        json["samples"][0]["robots"][1]["mode"] = 255.into();
        let read: RunLog = serde_json::from_value(json.clone()).unwrap();
        assert_eq!(read.samples[0].robots[1].mode, RobotMode::Lost);
        json["samples"][0]["robots"][1]["mode"] = 9.into();
        let e = serde_json::from_value::<RunLog>(json)
            .unwrap_err()
            .to_string();
        assert!(e.contains("robot mode code 9 is no mode"), "{e}");
    }
}
