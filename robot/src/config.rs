//! One robot's own configuration file (`cotransport-robot --config robot.toml`,
//! docs/deploy.md): what differs from robot to robot — its place in the team, its hardware and
//! the backend's parameters (CAN interface or gateway, node id, the Pi's pin map and load-cell
//! calibration), its Mecanum geometry, its force limit, the network and its keystore. The
//! team's shared part (object, path, organization, team size) stays in the scenario the file
//! names.
//!
//! Unknown fields are refused, arrays are taken at the length they are written
//! (`scenario::exact`), and every error names the field (`hal.iface`, `mecanum.lx`, …).
//! Relative paths in the file are relative to the file's folder, so a robot's folder can be
//! copied as a whole.

use crate::{DEFAULT_RT_PRIORITY, HalKind, HwArgs, TrackingKind};
use comms::signed::RunId;
use control::kinematics::MecanumConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A robot file that cannot be used.
#[derive(Debug, Error)]
pub enum RobotFileError {
    /// The file could not be read.
    #[error("reading the robot file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not valid TOML for this schema (the message names the field and its line).
    #[error("the robot file {path}: {message}")]
    Toml {
        /// The file.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// A field's value is out of range or does not fit another.
    #[error("the robot file {path}: {field}: {reason}")]
    Invalid {
        /// The file.
        path: String,
        /// The field, as a TOML path (`hal.iface`).
        field: String,
        /// What is wrong.
        reason: String,
    },
}

/// The backend section `[hal]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HalSection {
    /// `lcm-sim`, `can` or `rpi` (as `--hal`).
    pub backend: HalKind,
    /// `can`: the SocketCAN interface (`can0`) or `udp:HOST:PORT` (CAN over UDP, cannelloni).
    #[serde(default)]
    pub iface: Option<String>,
    /// `can`: the robot's CAN node id (default: its index).
    #[serde(default)]
    pub node: Option<u8>,
    /// `can`: where tracking comes from, `lcm` (motion capture, default) or `can` (the HIL
    /// rig's pose frames).
    #[serde(default)]
    pub tracking: Option<TrackingKind>,
    /// `rpi`: a pin-map file (`hal::rpi::RpiConfig`, docs/hal.md), relative to this file.
    #[serde(default)]
    pub pins: Option<PathBuf>,
    /// `rpi`: the pin map and the load cell's calibration written here instead
    /// (`[hal.pin_map]`, the fields of `hal::rpi::RpiConfig`).
    #[serde(default)]
    pub pin_map: Option<hal::rpi::RpiConfig>,
}

/// `[mecanum]`: this robot's own base, every field required (a deployed robot's geometry is
/// measured, never a default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MecanumSection {
    /// Wheel radius, m.
    pub wheel_radius: f64,
    /// Half the distance between front and rear axles, m.
    pub lx: f64,
    /// Half the distance between left and right wheels, m.
    pub ly: f64,
    /// Largest wheel speed magnitude, rad/s.
    pub max_wheel_speed: f64,
}

/// `[network]`: the LCM group and the run's channel prefix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkSection {
    /// LCM URL (default: this machine only; `?ttl=1` reaches the subnet).
    #[serde(default = "default_url")]
    pub url: String,
    /// Channel prefix of the team's run.
    #[serde(default)]
    pub prefix: String,
}

fn default_url() -> String {
    comms::lcm::LOCAL_URL.to_string()
}

impl Default for NetworkSection {
    fn default() -> Self {
        Self {
            url: default_url(),
            prefix: String::new(),
        }
    }
}

/// `[auth]`: how this robot signs and checks (docs/comms.md); nothing: no authentication.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuthSection {
    /// Keystore folder of `cotransport keygen` (this robot's own key and the roster).
    #[serde(default)]
    pub keys: Option<PathBuf>,
    /// A shared run key file instead (every holder can speak as anyone: docs/comms.md).
    #[serde(default)]
    pub key_file: Option<PathBuf>,
    /// The run's id, 32 hex digits (or `--run-id` on the command line, which wins).
    #[serde(default)]
    pub run_id: Option<String>,
    /// With `keys`, how packets are authenticated: `"pair-mac"` (default) or `"ed25519"`, as
    /// the run's other processes (or `--packet-auth` on the command line, which wins).
    #[serde(default)]
    pub packet_auth: Option<runtime::lcm::PacketAuth>,
}

/// `[realtime]`: the hardware loop's scheduling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealtimeSection {
    /// SCHED_FIFO priority 1..=99 (0: the normal scheduler).
    #[serde(default = "default_priority")]
    pub priority: u8,
    /// Pin the loop to this CPU.
    #[serde(default)]
    pub cpu: Option<usize>,
    /// Lock the process's memory (`mlockall`).
    #[serde(default = "default_true")]
    pub lock_memory: bool,
}

fn default_priority() -> u8 {
    DEFAULT_RT_PRIORITY
}

fn default_true() -> bool {
    true
}

impl Default for RealtimeSection {
    fn default() -> Self {
        Self {
            priority: default_priority(),
            cpu: None,
            lock_memory: true,
        }
    }
}

/// The whole robot file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// The robot's index in the team, 0 .. N-1 (robot i of the scenario).
    pub index: usize,
    /// The team's scenario: a file (relative to this one) or a built-in name.
    pub scenario: String,
    /// The hardware.
    pub hal: HalSection,
    /// This robot's Mecanum base (required on hardware; the scenario's `[robot.mecanum]` is
    /// what the team assumes, `[sim]` what simulations model).
    #[serde(default)]
    pub mecanum: Option<MecanumSection>,
    /// The largest contact force this robot's pusher may exert, N: at least the scenario's
    /// `robots.max_force` (what the organizers plan each robot to push with).
    #[serde(default)]
    pub max_force: Option<f64>,
    /// The network.
    #[serde(default)]
    pub network: NetworkSection,
    /// Authentication.
    #[serde(default)]
    pub auth: AuthSection,
    /// The real-time loop.
    #[serde(default)]
    pub realtime: RealtimeSection,
}

/// What a robot file says, checked and in the form the robot process runs by.
#[derive(Debug, Clone)]
pub struct RobotSetup {
    /// Scenario, network and keys as the other processes take them.
    pub process: runtime::lcm::ProcessArgs,
    /// The robot's index.
    pub index: usize,
    /// The hardware and loop options.
    pub hw: HwArgs,
    /// What the robot knows of itself beyond the scenario.
    pub own: OwnRobot,
}

/// What a deployed robot knows of itself that the scenario does not say: its measured base,
/// its force limit and its pin map. Empty for a robot started with command-line options.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OwnRobot {
    /// The robot's Mecanum base (instead of the scenario's `[robot.mecanum]`).
    pub mecanum: Option<MecanumConfig>,
    /// The robot's largest contact force, N.
    pub max_force: Option<f64>,
    /// The Pi's pin map and load-cell calibration (instead of a `--pins` file).
    pub pin_map: Option<hal::rpi::RpiConfig>,
}

impl OwnRobot {
    /// Refuses a robot that cannot be the team's robot of `scenario`: a force limit below the
    /// force the organizers plan each robot to push with.
    pub fn check_against(&self, scenario: &scenario::Scenario) -> anyhow::Result<()> {
        if let Some(f) = self.max_force {
            let team = scenario.robots.max_force;
            anyhow::ensure!(
                f >= team,
                "max_force = {f} N (the robot file) is below the scenario's robots.max_force = \
                 {team} N: the organizers would plan pushes this robot cannot make (lower \
                 robots.max_force for the team, or fit a stronger pusher)"
            );
        }
        Ok(())
    }
}

impl RobotFile {
    /// Reads, parses and checks a robot file.
    pub fn load(path: &Path) -> Result<RobotSetup, RobotFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| RobotFileError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let folder = path.parent().unwrap_or(Path::new(""));
        Self::from_toml_str(&text, &path.display().to_string(), folder)
    }

    /// Parses and checks a robot file's text; `name` names it in errors, `folder` is where
    /// its relative paths start.
    pub fn from_toml_str(
        text: &str,
        name: &str,
        folder: &Path,
    ) -> Result<RobotSetup, RobotFileError> {
        let file: RobotFile =
            scenario::exact::from_toml_exact(text).map_err(|e| RobotFileError::Toml {
                path: name.to_string(),
                message: e.to_string(),
            })?;
        file.check(name, folder)
    }

    /// Checks every field and resolves the file's relative paths against `folder`.
    pub fn check(self, name: &str, folder: &Path) -> Result<RobotSetup, RobotFileError> {
        let bad = |field: &str, reason: String| RobotFileError::Invalid {
            path: name.to_string(),
            field: field.to_string(),
            reason,
        };
        let resolve = |p: &Path| {
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                folder.join(p)
            }
        };
        let h = &self.hal;
        let backend = h.backend.name();
        let not_of = |field: &str, of: &str| {
            bad(
                field,
                format!("is a field of backend = \"{of}\", not of backend = \"{backend}\""),
            )
        };
        if h.backend != HalKind::Can {
            for (field, set) in [
                ("hal.iface", h.iface.is_some()),
                ("hal.node", h.node.is_some()),
                ("hal.tracking", h.tracking.is_some()),
            ] {
                if set {
                    return Err(not_of(field, "can"));
                }
            }
        }
        if h.backend != HalKind::Rpi {
            for (field, set) in [
                ("hal.pins", h.pins.is_some()),
                ("hal.pin_map", h.pin_map.is_some()),
            ] {
                if set {
                    return Err(not_of(field, "rpi"));
                }
            }
        }
        if h.backend == HalKind::Can {
            match &h.iface {
                None => {
                    return Err(bad(
                        "hal.iface",
                        "backend = \"can\" needs the interface (\"can0\", or \"udp:HOST:PORT\" \
                         for CAN over UDP in the cannelloni format)"
                            .into(),
                    ));
                }
                Some(i) if i.trim().is_empty() => {
                    return Err(bad("hal.iface", "is empty".into()));
                }
                Some(_) => {}
            }
        }
        if h.pins.is_some() && h.pin_map.is_some() {
            return Err(bad(
                "hal.pin_map",
                "and hal.pins both give the pin map: keep one".into(),
            ));
        }
        let pin_map = match (&h.pins, &h.pin_map) {
            (_, Some(map)) => Some(map.clone()),
            (Some(p), None) => Some(
                crate::load_pins(Some(&resolve(p)))
                    .map_err(|e| bad("hal.pins", format!("{e:#}")))?,
            ),
            (None, None) => None,
        };
        if let Some(map) = &pin_map {
            map.validate()
                .map_err(|e| bad("hal.pin_map", e.to_string()))?;
        }
        let simulated = h.backend == HalKind::LcmSim;
        let mecanum = match (&self.mecanum, simulated) {
            (Some(_), true) => {
                return Err(bad(
                    "mecanum",
                    "a simulated robot (backend = \"lcm-sim\") drives the base the scenario's \
                     [sim] models; [mecanum] is a hardware robot's own"
                        .into(),
                ));
            }
            (None, false) => {
                return Err(bad(
                    "mecanum",
                    format!(
                        "is missing: a robot on hardware (backend = \"{backend}\") drives by its \
                         own measured base (wheel_radius, lx, ly, max_wheel_speed)"
                    ),
                ));
            }
            (None, true) => None,
            (Some(m), false) => {
                let c = MecanumConfig {
                    wheel_radius: m.wheel_radius,
                    lx: m.lx,
                    ly: m.ly,
                    max_wheel_speed: m.max_wheel_speed,
                };
                c.validate().map_err(|e| bad("mecanum", e.to_string()))?;
                Some(c)
            }
        };
        if let Some(f) = self.max_force {
            // NaN fails the comparison and is refused with the rest.
            if !(f.is_finite() && f > 0.0) {
                return Err(bad(
                    "max_force",
                    format!("{f}: must be a positive force, N"),
                ));
            }
        }
        let rt = &self.realtime;
        if rt.priority > 99 {
            return Err(bad(
                "realtime.priority",
                format!(
                    "{}: SCHED_FIFO priorities are 1..=99 (0: the normal scheduler)",
                    rt.priority
                ),
            ));
        }
        if simulated && (rt != &RealtimeSection::default()) {
            return Err(bad(
                "realtime",
                "is the real-time loop of backend = \"can\" | \"rpi\"; backend = \"lcm-sim\" \
                 runs the event-driven loop"
                    .into(),
            ));
        }
        let a = &self.auth;
        if a.keys.is_some() && a.key_file.is_some() {
            return Err(bad(
                "auth.key_file",
                "and auth.keys both say how to sign: keep one (auth.keys: this robot's own \
                 key, docs/comms.md)"
                    .into(),
            ));
        }
        if a.packet_auth.is_some() && a.keys.is_none() {
            return Err(bad(
                "auth.packet_auth",
                "says how packets are authenticated with a keystore: give auth.keys (a shared \
                 key_file has one way only)"
                    .into(),
            ));
        }
        let run_id = match &a.run_id {
            None => None,
            Some(s) => Some(
                s.parse::<RunId>()
                    .map_err(|e| bad("auth.run_id", e.to_string()))?,
            ),
        };
        if self.scenario.trim().is_empty() {
            return Err(bad("scenario", "is empty".into()));
        }
        let scenario_path = Path::new(&self.scenario);
        let scenario = if scenario_path.is_absolute()
            || !(self.scenario.ends_with(".toml") || self.scenario.contains('/'))
        {
            // An absolute path, or a built-in name.
            self.scenario.clone()
        } else {
            resolve(scenario_path).display().to_string()
        };
        let process = runtime::lcm::ProcessArgs {
            scenario,
            seed: None,
            organizer: organization::registry::default_organizer(),
            url: self.network.url.clone(),
            prefix: self.network.prefix.clone(),
            key_file: a.key_file.as_deref().map(resolve),
            keys: a.keys.as_deref().map(resolve),
            run_id,
            packet_auth: a.packet_auth.unwrap_or(runtime::lcm::PacketAuth::PairMac),
        };
        let scenario = process
            .scenario()
            .map_err(|e| bad("scenario", format!("{e:#}")))?;
        let n = scenario.robots.count;
        if self.index >= n {
            return Err(bad(
                "index",
                format!(
                    "{}: the scenario {} has robots 0 .. {}",
                    self.index,
                    process.scenario,
                    n - 1
                ),
            ));
        }
        let own = OwnRobot {
            mecanum,
            max_force: self.max_force,
            pin_map,
        };
        own.check_against(&scenario)
            .map_err(|e| bad("max_force", format!("{e:#}")))?;
        let hw = HwArgs {
            hal: h.backend,
            iface: h.iface.clone(),
            node: h.node,
            tracking: h.tracking.unwrap_or_default(),
            pins: None,
            rt_priority: (!simulated).then_some(rt.priority),
            cpu: rt.cpu,
            no_mlock: !rt.lock_memory,
            rt_report: false,
            seconds: None,
            // The run's outputs and test options come from the command line.
            ..HwArgs::default()
        };
        Ok(RobotSetup {
            process,
            index: self.index,
            hw,
            own,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CAN: &str = r#"
index = 1
scenario = "rect-square"
max_force = 8.0
[hal]
backend = "can"
iface = "udp:127.0.0.1:20001"
node = 7
[mecanum]
wheel_radius = 0.03
lx = 0.07
ly = 0.09
max_wheel_speed = 20.0
[network]
url = "udpm://239.255.76.67:7667?ttl=1"
prefix = "LAB/"
[auth]
keys = "keys"
run_id = "0123456789abcdef0123456789abcdef"
[realtime]
priority = 70
cpu = 3
"#;

    fn parse(text: &str) -> Result<RobotSetup, RobotFileError> {
        RobotFile::from_toml_str(text, "robot.toml", Path::new("/etc/cotransport"))
    }

    fn err(text: &str) -> String {
        parse(text).expect_err("refused").to_string()
    }

    #[test]
    fn a_can_robot_file_maps_onto_the_robot_process_options() {
        let s = parse(CAN).unwrap();
        assert_eq!(s.index, 1);
        assert_eq!(s.hw.hal, HalKind::Can);
        assert_eq!(s.hw.iface.as_deref(), Some("udp:127.0.0.1:20001"));
        assert_eq!(s.hw.node, Some(7));
        assert_eq!(s.hw.rt_priority, Some(70));
        assert_eq!(s.hw.cpu, Some(3));
        assert!(!s.hw.no_mlock);
        assert_eq!(s.process.prefix, "LAB/");
        assert_eq!(
            s.process.keys.as_deref(),
            Some(Path::new("/etc/cotransport/keys"))
        );
        assert_eq!(
            s.process.run_id.map(|r| r.to_string()).as_deref(),
            Some("0123456789abcdef0123456789abcdef")
        );
        assert_eq!(s.process.packet_auth, runtime::lcm::PacketAuth::PairMac);
        let ed =
            parse(&CAN.replacen("[auth]\n", "[auth]\npacket_auth = \"ed25519\"\n", 1)).unwrap();
        assert_eq!(ed.process.packet_auth, runtime::lcm::PacketAuth::Ed25519);
        assert_eq!(s.own.max_force, Some(8.0));
        assert_eq!(s.own.mecanum.as_ref().map(|m| m.lx), Some(0.07));
        // The options the file maps to pass the command line's own check.
        s.hw.check().unwrap();
    }

    #[test]
    fn errors_name_the_field() {
        let cases: [(&str, &str, &str); 14] = [
            ("node = 7", "node = 7\nbogus = 1", "unknown field `bogus`"),
            (
                "backend = \"can\"",
                "backend = \"canbus\"",
                "unknown variant `canbus`",
            ),
            ("iface = \"udp:127.0.0.1:20001\"\n", "", "hal.iface"),
            ("lx = 0.07", "lx = -0.07", "mecanum"),
            ("max_force = 8.0", "max_force = nan", "max_force"),
            ("max_force = 8.0", "max_force = 1.0", "robots.max_force"),
            ("priority = 70", "priority = 120", "realtime.priority"),
            ("index = 1", "index = 4", "index"),
            (
                "run_id = \"0123456789abcdef0123456789abcdef\"",
                "run_id = \"xyz\"",
                "auth.run_id",
            ),
            (
                "keys = \"keys\"",
                "keys = \"keys\"\nkey_file = \"k\"",
                "auth.key_file",
            ),
            ("node = 7", "node = 7\npins = \"pins.toml\"", "hal.pins"),
            (
                "keys = \"keys\"",
                "keys = \"keys\"\npacket_auth = \"hmac\"",
                "unknown variant `hmac`",
            ),
            (
                "keys = \"keys\"",
                "key_file = \"k\"\npacket_auth = \"pair-mac\"",
                "auth.packet_auth",
            ),
            (
                "scenario = \"rect-square\"",
                "scenario = \"no-such-scenario\"",
                "scenario",
            ),
        ];
        for (from, to, says) in cases {
            assert!(CAN.contains(from), "{from}");
            let e = err(&CAN.replacen(from, to, 1));
            assert!(e.contains(says), "{from} → {to}: {e}");
            assert!(e.contains("robot.toml"), "{e}");
        }
    }

    #[test]
    fn a_hardware_robot_states_its_own_base_and_a_simulated_one_does_not() {
        let start = CAN.find("[mecanum]").unwrap();
        let end = CAN.find("[network]").unwrap();
        let without = format!("{}{}", &CAN[..start], &CAN[end..]);
        assert!(err(&without).contains("mecanum: is missing"));
        let sim = "index = 0\nscenario = \"rect-square\"\n[hal]\nbackend = \"lcm-sim\"\n";
        let s = parse(sim).unwrap();
        assert_eq!(s.hw.hal, HalKind::LcmSim);
        assert_eq!(s.hw.rt_priority, None);
        s.hw.check().unwrap();
        let with = format!(
            "{sim}[mecanum]\nwheel_radius = 0.03\nlx = 0.07\nly = 0.09\nmax_wheel_speed = 20.0\n"
        );
        assert!(err(&with).contains("[sim]"));
        assert!(err(&format!("{sim}[realtime]\npriority = 10\n")).contains("realtime"));
    }

    #[test]
    fn arrays_are_taken_at_their_written_length() {
        let rpi = "index = 0\nscenario = \"rect-square\"\nmax_force = 8.0\n[hal]\nbackend = \"rpi\"\n\
                   [mecanum]\nwheel_radius = 0.03\nlx = 0.07\nly = 0.09\nmax_wheel_speed = 20.0\n";
        let with_map = |dir_gpio: Option<Vec<i64>>| {
            let mut file: toml::Table = rpi.parse().unwrap();
            let mut map = toml::Table::try_from(hal::rpi::RpiConfig::default()).unwrap();
            if let Some(pins) = dir_gpio {
                map.insert("dir_gpio".into(), toml::Value::try_from(pins).unwrap());
            }
            file["hal"]
                .as_table_mut()
                .unwrap()
                .insert("pin_map".into(), toml::Value::Table(map));
            toml::to_string(&file).unwrap()
        };
        let good = with_map(None);
        let s = parse(&good).unwrap_or_else(|e| panic!("{e}\n{good}"));
        assert_eq!(s.own.pin_map, Some(hal::rpi::RpiConfig::default()));
        s.hw.check()
            .unwrap_or_else(|e| assert!(e.to_string().contains("rpi"), "{e}"));
        // Five direction pins for four wheels.
        let long = with_map(Some(vec![5, 6, 13, 19, 26]));
        let e = err(&long);
        assert!(e.contains("hal.pin_map.dir_gpio"), "{e}");
    }

    #[test]
    fn relative_paths_start_at_the_files_folder() {
        let t = CAN.replace(
            "scenario = \"rect-square\"",
            "scenario = \"team/plan.toml\"",
        );
        // The scenario file does not exist: the error names the resolved path.
        let e = err(&t);
        assert!(e.contains("/etc/cotransport/team/plan.toml"), "{e}");
    }
}
