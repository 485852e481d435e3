//! The bridge's configuration file (TOML, docs/tracking.md): where the NatNet stream comes
//! from, how Motive's ground plane maps onto the scenario's world, which rigid body is which
//! robot and which is the object, and how frames are stamped and paced. Unknown fields are
//! refused; every error names the field.

use crate::natnet::Version;
use geometry::Pose2;
use serde::Deserialize;
use std::net::Ipv4Addr;
use std::path::Path;
use thiserror::Error;

/// Motive's default multicast group for data.
pub const DEFAULT_GROUP: Ipv4Addr = Ipv4Addr::new(239, 255, 42, 99);
/// Motive's default data port.
pub const DEFAULT_PORT: u16 = 1511;
/// Most robots a tracking message carries (`comms/lcm/tracking_poses.lcm`).
pub const MAX_ROBOTS: usize = 64;

/// A configuration that cannot be used.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("reading {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not valid TOML for this schema (the message names the field and its line).
    #[error("{0}")]
    Toml(String),
    /// A field's value is out of range or contradicts another.
    #[error("{field}: {reason}")]
    Invalid {
        /// The field, as a TOML path (`robots[2].rigid_body`).
        field: String,
        /// What is wrong.
        reason: String,
    },
}

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Which of Motive's axes points up (its streaming setting "Up Axis").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    /// Y up (Motive's default): the ground plane is x–z; world x = Motive x, world y = −Motive z.
    Y,
    /// Z up: the ground plane is x–y.
    Z,
}

/// Where the stream comes from.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NatNetSection {
    /// The NatNet stream version Motive sends, `"MAJOR.MINOR"` (≥ 3.0; Motive's streaming
    /// pane shows it): the frame layout depends on it.
    pub version: String,
    /// Motive's high-resolution clock rate, ticks per s (Motive's server description,
    /// `HighResClockFrequency`; the Windows performance counter, often 10 MHz).
    pub clock_frequency_hz: f64,
    /// Multicast group of the data stream, or this machine's own address for unicast.
    #[serde(default = "default_group")]
    pub group: Ipv4Addr,
    /// Data port.
    #[serde(default = "default_port")]
    pub port: u16,
    /// Address of the local interface to join the group on (`0.0.0.0`: the system's choice).
    #[serde(default = "default_interface")]
    pub interface: Ipv4Addr,
}

fn default_group() -> Ipv4Addr {
    DEFAULT_GROUP
}
fn default_port() -> u16 {
    DEFAULT_PORT
}
fn default_interface() -> Ipv4Addr {
    Ipv4Addr::UNSPECIFIED
}

/// How Motive's coordinates become the scenario's planar world.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundSection {
    /// Motive's up axis.
    pub up_axis: UpAxis,
    /// Pose `[x m, y m, θ rad]` of Motive's ground frame in the scenario's world (identity:
    /// the world is Motive's ground plane).
    #[serde(default)]
    pub world_from_motive: [f64; 3],
    /// A body tilted more than this from level is not used (its heading is meaningless), deg.
    #[serde(default = "default_tilt")]
    pub max_tilt_deg: f64,
}

fn default_tilt() -> f64 {
    20.0
}

/// How frames are stamped.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StampSection {
    /// A frame older than this when it arrives (camera exposure to receipt, measured) is
    /// dropped, s.
    #[serde(default = "default_max_latency")]
    pub max_latency_s: f64,
    /// The latency to assume for frames without Motive's clock stamps (playback, older
    /// cameras), s; without it such frames are dropped and counted.
    #[serde(default)]
    pub latency_without_clock_stamps_s: Option<f64>,
}

fn default_max_latency() -> f64 {
    0.1
}

impl Default for StampSection {
    fn default() -> Self {
        Self {
            max_latency_s: default_max_latency(),
            latency_without_clock_stamps_s: None,
        }
    }
}

/// How frames are passed on.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Most tracking messages per s: Motive's faster frames are thinned to this rate (every
    /// receiver verifies each signed message; the simulated cameras run at 50 Hz).
    #[serde(default = "default_rate")]
    pub max_rate_hz: f64,
}

fn default_rate() -> f64 {
    50.0
}

impl Default for OutputSection {
    fn default() -> Self {
        Self {
            max_rate_hz: default_rate(),
        }
    }
}

/// The object's rigid body.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectBody {
    /// Motive's streaming id of the rigid body.
    pub rigid_body: i32,
    /// Pose `[x m, y m, θ rad]` of the object's frame S (centre of mass) in the rigid body's
    /// planar frame.
    #[serde(default)]
    pub offset: [f64; 3],
}

/// A robot's rigid body.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotBody {
    /// The robot's id (its index in the scenario's team).
    pub robot: u32,
    /// Motive's streaming id of the rigid body.
    pub rigid_body: i32,
    /// Pose `[x m, y m, θ rad]` of the robot's frame (x along the load cell) in the rigid
    /// body's planar frame.
    #[serde(default)]
    pub offset: [f64; 3],
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeConfig {
    /// The stream.
    pub natnet: NatNetSection,
    /// Motive's frame in the world.
    pub ground: GroundSection,
    /// Stamping.
    #[serde(default)]
    pub stamps: StampSection,
    /// Pacing.
    #[serde(default)]
    pub output: OutputSection,
    /// The object's rigid body (absent: no object is tracked).
    #[serde(default)]
    pub object: Option<ObjectBody>,
    /// The robots' rigid bodies.
    #[serde(default)]
    pub robots: Vec<RobotBody>,
}

fn finite3(field: &str, v: [f64; 3]) -> Result<Pose2, ConfigError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Pose2::new(v[0], v[1], v[2]))
    } else {
        Err(invalid(field, format!("{v:?} is not finite")))
    }
}

/// A configuration checked and turned into what the bridge uses.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked {
    /// The file as read.
    pub file: BridgeConfig,
    /// The stream version.
    pub version: Version,
    /// Motive's ground frame in the world.
    pub world_from_motive: Pose2,
    /// Cosine of the largest tilt used.
    pub min_cos_tilt: f64,
    /// The object's rigid body and offset.
    pub object: Option<(i32, Pose2)>,
    /// `(robot, rigid body, offset)`, by robot id.
    pub robots: Vec<(u32, i32, Pose2)>,
}

impl BridgeConfig {
    /// Parses and checks a configuration.
    pub fn from_toml_str(s: &str) -> Result<Checked, ConfigError> {
        let file: BridgeConfig = toml::from_str(s).map_err(|e| ConfigError::Toml(e.to_string()))?;
        file.check()
    }

    /// Reads, parses and checks a configuration file.
    pub fn load(path: &Path) -> Result<Checked, ConfigError> {
        let s = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&s).map_err(|e| match e {
            ConfigError::Toml(m) => ConfigError::Toml(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Checks ranges and uniqueness.
    pub fn check(self) -> Result<Checked, ConfigError> {
        let version =
            Version::parse(&self.natnet.version).map_err(|e| invalid("natnet.version", e))?;
        let f = self.natnet.clock_frequency_hz;
        if !(f.is_finite() && f >= 1000.0) {
            return Err(invalid(
                "natnet.clock_frequency_hz",
                format!("{f} is not a clock rate (ticks per s, ≥ 1000)"),
            ));
        }
        let g = self.natnet.group;
        if g.is_unspecified() {
            return Err(invalid(
                "natnet.group",
                format!("{g} is neither a multicast group nor an address of this machine"),
            ));
        }
        let world_from_motive = finite3("ground.world_from_motive", self.ground.world_from_motive)?;
        let tilt = self.ground.max_tilt_deg;
        if !(tilt.is_finite() && tilt > 0.0 && tilt < 90.0) {
            return Err(invalid(
                "ground.max_tilt_deg",
                format!("{tilt} is not in (0, 90) degrees"),
            ));
        }
        let lat = self.stamps.max_latency_s;
        if !(lat.is_finite() && lat > 0.0 && lat <= 1.0) {
            return Err(invalid(
                "stamps.max_latency_s",
                format!("{lat} is not in (0, 1] s"),
            ));
        }
        if let Some(l) = self.stamps.latency_without_clock_stamps_s
            && !(l.is_finite() && (0.0..=lat).contains(&l))
        {
            return Err(invalid(
                "stamps.latency_without_clock_stamps_s",
                format!("{l} is not in [0, stamps.max_latency_s = {lat}] s"),
            ));
        }
        let rate = self.output.max_rate_hz;
        if !(rate.is_finite() && rate > 0.0 && rate <= 1000.0) {
            return Err(invalid(
                "output.max_rate_hz",
                format!("{rate} is not in (0, 1000] Hz"),
            ));
        }
        if self.robots.len() > MAX_ROBOTS {
            return Err(invalid(
                "robots",
                format!(
                    "{} robots; a tracking message carries at most {MAX_ROBOTS}",
                    self.robots.len()
                ),
            ));
        }
        if self.object.is_none() && self.robots.is_empty() {
            return Err(invalid(
                "robots",
                "neither an object nor a robot is mapped: the bridge would send nothing",
            ));
        }
        let object = match &self.object {
            Some(o) => Some((o.rigid_body, finite3("object.offset", o.offset)?)),
            None => None,
        };
        let mut robots = Vec::new();
        for (k, r) in self.robots.iter().enumerate() {
            let offset = finite3(&format!("robots[{k}].offset"), r.offset)?;
            if let Some((_, other, _)) = robots.iter().find(|(id, _, _)| *id == r.robot) {
                return Err(invalid(
                    format!("robots[{k}].robot"),
                    format!(
                        "robot {} is mapped twice (also to rigid body {other})",
                        r.robot
                    ),
                ));
            }
            if object.is_some_and(|(b, _)| b == r.rigid_body)
                || robots.iter().any(|(_, b, _)| *b == r.rigid_body)
            {
                return Err(invalid(
                    format!("robots[{k}].rigid_body"),
                    format!("rigid body {} is mapped twice", r.rigid_body),
                ));
            }
            robots.push((r.robot, r.rigid_body, offset));
        }
        robots.sort_by_key(|(id, _, _)| *id);
        Ok(Checked {
            min_cos_tilt: tilt.to_radians().cos(),
            version,
            world_from_motive,
            object,
            robots,
            file: self,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[natnet]
version = "4.1"
clock_frequency_hz = 10e6

[ground]
up_axis = "y"

[object]
rigid_body = 10

[[robots]]
robot = 1
rigid_body = 2

[[robots]]
robot = 0
rigid_body = 1
offset = [0.01, 0.0, 0.0]
"#;

    #[test]
    fn a_good_file_with_defaults() {
        let c = BridgeConfig::from_toml_str(GOOD).unwrap();
        assert_eq!(c.version, Version::V4_1);
        assert_eq!(c.file.natnet.group, DEFAULT_GROUP);
        assert_eq!(c.file.natnet.port, DEFAULT_PORT);
        assert_eq!(c.file.output.max_rate_hz, 50.0);
        assert_eq!(c.object, Some((10, Pose2::identity())));
        assert_eq!(
            c.robots.iter().map(|r| (r.0, r.1)).collect::<Vec<_>>(),
            [(0, 1), (1, 2)]
        );
    }

    fn err(s: &str) -> String {
        BridgeConfig::from_toml_str(s).unwrap_err().to_string()
    }

    #[test]
    fn errors_name_the_field() {
        assert!(
            err(&GOOD.replace("rigid_body = 10", "rigid_body = 10\nrigidbody = 3"))
                .contains("unknown field `rigidbody`")
        );
        assert!(err(&GOOD.replace("\"4.1\"", "\"2.9\"")).starts_with("natnet.version:"));
        assert!(err(&GOOD.replace("10e6", "nan")).starts_with("natnet.clock_frequency_hz:"));
        assert!(
            err(&GOOD.replace("rigid_body = 2", "rigid_body = 10"))
                .starts_with("robots[0].rigid_body: rigid body 10 is mapped twice")
        );
        assert!(
            err(&GOOD.replace("robot = 1", "robot = 0"))
                .starts_with("robots[1].robot: robot 0 is mapped twice")
        );
        assert!(
            err(&GOOD.replace("[0.01, 0.0, 0.0]", "[0.01, nan, 0.0]"))
                .starts_with("robots[1].offset:")
        );
        assert!(
            err(&format!("{GOOD}\n[output]\nmax_rate_hz = 0\n")).starts_with("output.max_rate_hz:")
        );
        assert!(
            err(&format!("{GOOD}\n[stamps]\nmax_latency_s = -1\n"))
                .starts_with("stamps.max_latency_s:")
        );
        assert!(err(&GOOD.replace("up_axis = \"y\"", "up_axis = \"x\"")).contains("up_axis"));
        assert!(
            err(&GOOD.replace("up_axis = \"y\"", "up_axis = \"y\"\nmax_tilt_deg = 90"))
                .starts_with("ground.max_tilt_deg:")
        );
        let only_stream =
            "[natnet]\nversion = \"3.0\"\nclock_frequency_hz = 1e7\n[ground]\nup_axis = \"z\"\n";
        assert!(err(only_stream).starts_with("robots: neither an object nor a robot"));
        assert!(err("[ground]\nup_axis = \"z\"\n").contains("natnet"));
    }
}
