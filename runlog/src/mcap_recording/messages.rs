//! The project's own messages in `run.mcap`, JSON-encoded, each with the JSON schema derived from
//! its type (so the schema cannot drift from what is written). Foxglove's Plot and Raw Message
//! panels read them without set-up: `/robot/0.f_meas`, `/object.path_error`.

use schemars::JsonSchema;
use serde::Serialize;

/// A planar pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, JsonSchema)]
pub struct Pose2 {
    /// x in the world, m.
    pub x: f64,
    /// y in the world, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
}

impl From<[f64; 3]> for Pose2 {
    fn from(p: [f64; 3]) -> Self {
        Self {
            x: p[0],
            y: p[1],
            theta: p[2],
        }
    }
}

/// The object at one sample (`/object`).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[schemars(rename = "cotransport.ObjectState")]
pub struct ObjectState {
    /// True pose of the object.
    pub pose: Pose2,
    /// Reference pose the control logic steers to.
    pub reference: Pose2,
    /// Distance of the centre of mass to the closest point of the path, m.
    pub path_error: f64,
    /// Heading of the object minus the path's heading at that closest point, rad.
    pub heading_error: f64,
    /// Path progress as the control logic sees it, in [0, 1].
    pub progress: f64,
}

/// The desired wrench on the object, in its own frame (`/wrench`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, JsonSchema)]
#[schemars(rename = "cotransport.Wrench")]
pub struct Wrench {
    /// Force along the object's x axis, N.
    pub fx: f64,
    /// Force along the object's y axis, N.
    pub fy: f64,
    /// Torque about the centroid, N·m.
    pub tau: f64,
}

/// One robot at one sample (`/robot/<id>`).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[schemars(rename = "cotransport.RobotState")]
pub struct RobotState {
    /// Robot id.
    pub robot: usize,
    /// True pose; none when the recording has no pose of it at this time (a hardware run's
    /// tracker did not see it in this frame).
    pub pose: Option<Pose2>,
    /// Mode name (`idle`, `navigate`, `approach`, `contact`, `push`, `reorganize`, `standstill`).
    pub mode: String,
    /// Mode code as in log.json (`runlog::RobotMode::code`: the mode's code, 255 for lost).
    pub mode_code: u8,
    /// Desired contact force, N.
    pub f_des: f64,
    /// Measured contact force, N.
    pub f_meas: f64,
    /// Orientation error against the desired contact frame, rad.
    pub orientation_error: f64,
    /// Lateral position error along the edge, m.
    pub lateral_error: f64,
}

/// Something that happened once (`/formation`, `/standstill`).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[schemars(rename = "cotransport.Event")]
pub struct Event {
    /// Robot id, or none for the team.
    pub robot: Option<usize>,
    /// Kind as in log.json (`formation`, `safety`, `mode` …).
    pub kind: String,
    /// What happened, in words.
    pub text: String,
}

/// The run's static description (`/run`, once at the start).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[schemars(rename = "cotransport.Run")]
pub struct Run {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Organizer.
    pub organizer: String,
    /// Number of robots.
    pub robots: usize,
    /// Robot disc radius, m.
    pub robot_radius: f64,
    /// Sensor protrusion beyond the disc, m.
    pub sensor_length: f64,
    /// Pushing limit, N.
    pub max_force: f64,
    /// Sampling period of the recording, s.
    pub sample_period: f64,
    /// Lab rectangle `[[xmin, ymin], [xmax, ymax]]`, m.
    pub lab: [[f64; 2]; 2],
    /// Where the poses come from: `simulator` (its truth), or on hardware the recording's
    /// tracking channel (`TRACKING`: the motion capture's word, noise and dropouts included).
    pub poses_from: String,
    /// What a hardware recording lacks that a simulated run has, in words (empty for a
    /// simulated run).
    pub lacks: Vec<String>,
}

/// How the run ended (`/outcome`, once at the end).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[schemars(rename = "cotransport.Outcome")]
pub struct Outcome {
    /// The object reached the end of the path in time without a standstill.
    pub success: bool,
    /// Time the path was completed, s.
    pub completion_time: Option<f64>,
    /// Why the run stopped.
    pub reason: String,
    /// Simulated time at the end, s.
    pub end_time: f64,
}

/// The schema's name (its JSON schema `title`) and the schema as JSON bytes.
pub fn schema_of<T: JsonSchema>() -> (String, Vec<u8>) {
    let schema = schemars::schema_for!(T);
    let name = T::schema_name().into_owned();
    // A schema is plain JSON values: serializing it cannot fail.
    let bytes = serde_json::to_vec(&schema).unwrap_or_default();
    (name, bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_are_named_and_list_every_field() {
        let (name, bytes) = schema_of::<RobotState>();
        assert_eq!(name, "cotransport.RobotState");
        let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(v["title"], "cotransport.RobotState");
        let props = v["properties"].as_object().unwrap();
        let msg = serde_json::to_value(RobotState {
            robot: 1,
            pose: Some([0.0; 3].into()),
            mode: "push".into(),
            mode_code: 4,
            f_des: 1.0,
            f_meas: 1.0,
            orientation_error: 0.0,
            lateral_error: 0.0,
        })
        .unwrap();
        let keys: Vec<&String> = msg.as_object().unwrap().keys().collect();
        let listed: Vec<&String> = props.keys().collect();
        assert_eq!(keys, listed);
    }
}
