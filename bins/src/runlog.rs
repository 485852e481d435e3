//! The record of one run: what every robot and the object did, sample by sample. `run` writes it,
//! `report` rebuilds the HTML report and the metrics from it, and `launch` gathers it from the
//! per-robot processes.

use serde::{Deserialize, Serialize};

/// Version of the log format; bumped on incompatible changes.
pub const RUNLOG_VERSION: u32 = 1;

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
        }
    }
}

/// One robot at one sample time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotSample {
    /// True pose `[x, y, θ]` in the world (from the simulator, or tracking on hardware).
    pub pose: [f64; 3],
    /// Mode code (`control::robot::Mode::code`).
    pub mode: u8,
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
}

/// Something that happened once.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Time since the start, s.
    pub t: f64,
    /// Robot id, or `None` for team-level events.
    pub robot: Option<usize>,
    /// Kind: `mode`, `formation`, `safety`, `info`.
    pub kind: String,
    /// Human-readable text (for `mode`: "from → to: reason").
    pub text: String,
}

/// How the run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunOutcome {
    /// The object reached the end of the path within the time limit without a standstill.
    pub success: bool,
    /// Time at which the path was completed, s.
    pub completion_time: Option<f64>,
    /// Why the run stopped (completed, time limit, standstill reason …).
    pub reason: String,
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
