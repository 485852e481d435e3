//! The robot binary's choice of hardware and the options of its real-time loop (`--hal`,
//! `--tracking`, `--pins` …), checked against each other before anything is opened.

use crate::test_fault;
use anyhow::{Context, Result};
use std::path::PathBuf;

/// The robot's hardware (`--hal`, or `[hal] backend` of its robot file).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum HalKind {
    /// A simulated robot in the world process over LCM (event-driven loop).
    #[default]
    LcmSim,
    /// Motors and load cell over SocketCAN (feature `can`; `--iface`), real-time loop.
    Can,
    /// The Raspberry Pi backend (feature `rpi`; `--pins`), real-time loop.
    Rpi,
}

impl HalKind {
    /// The name `--hal` and a robot file's `backend` give it.
    pub fn name(self) -> &'static str {
        match self {
            HalKind::LcmSim => "lcm-sim",
            HalKind::Can => "can",
            HalKind::Rpi => "rpi",
        }
    }
}

/// Where a hardware robot's tracking comes from (`--tracking`, or `[hal] tracking`).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum TrackingKind {
    /// Motion capture's `TRACKING` frames over LCM.
    #[default]
    Lcm,
    /// The HIL rig's pose frames on the CAN bus (`--hal can` only).
    Can,
}

/// SCHED_FIFO priority of a hardware robot's loop when `--rt-priority` is not given.
pub const DEFAULT_RT_PRIORITY: u8 = 80;

/// The robot binary's hardware options (ignored by, and refused with, `--hal lcm-sim`).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct HwArgs {
    /// The robot's hardware.
    #[arg(long, value_enum, default_value_t = HalKind::LcmSim)]
    pub hal: HalKind,
    /// The bus of `--hal can`: a SocketCAN interface (`can0`, `vcan0` …; feature `can`), or
    /// `udp:HOST:PORT`, CAN over UDP in the cannelloni format to a CAN–Ethernet gateway or the
    /// HIL rig (`cotransport-hil-rig --iface udp:HOST:PORT`).
    #[arg(long)]
    pub iface: Option<String>,
    /// CAN node id of `--hal can` (default: the robot index).
    #[arg(long)]
    pub node: Option<u8>,
    /// Tracking of a hardware robot.
    #[arg(long, value_enum, default_value_t = TrackingKind::Lcm)]
    pub tracking: TrackingKind,
    /// Pin map of `--hal rpi` (TOML, `hal::rpi::RpiConfig`; docs/hal.md).
    #[arg(long)]
    pub pins: Option<PathBuf>,
    /// SCHED_FIFO priority of the real-time loop, 1..=99 (0: normal scheduler) [default: 80].
    #[arg(long)]
    pub rt_priority: Option<u8>,
    /// Pin the real-time loop to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Do not lock the process's memory (`mlockall`).
    #[arg(long)]
    pub no_mlock: bool,
    /// Print the real-time loop's jitter report to stderr at exit.
    #[arg(long)]
    pub rt_report: bool,
    /// Stop after this many seconds of the real-time loop (default: until SIGINT/SIGTERM).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Write the real-time loop's timing and exit record as JSON to this file at exit
    /// (`runtime::hil::RobotRtRecord`; `launch --hil` reads it).
    #[arg(long)]
    pub timing_file: Option<PathBuf>,
    /// `--hal can`: encoder and load-cell frames older than this are a timeout, s [default:
    /// 0.05]; the controller's load-cell watch then allows samples as old, and as long a run
    /// of repeated ones. Against the HIL rig of a team the plant is a network hop away, which a
    /// loaded machine delays by tens of ms now and then (`launch --hil` gives 0.2).
    #[arg(long)]
    pub can_feedback_timeout: Option<f64>,
    /// Testing the exit paths: SIGUSR1 makes the loop's task panic, fail or overrun from its
    /// next run on (`launch --hil --fault`).
    #[arg(long, value_enum, hide = true)]
    pub test_fault: Option<test_fault::TestFault>,
}

impl HwArgs {
    /// The real-time loop's configuration: 100 Hz with the options given.
    pub fn rt_config(&self) -> runtime::rt::RtConfig {
        runtime::rt::RtConfig {
            rate_hz: 100.0,
            priority: Some(self.rt_priority.unwrap_or(DEFAULT_RT_PRIORITY)).filter(|p| *p > 0),
            cpu: self.cpu,
            lock_memory: !self.no_mlock,
            spin_us: 0,
        }
    }

    /// Refuses options that do not fit `--hal`, naming them.
    pub fn check(&self) -> Result<()> {
        let sim = self.hal == HalKind::LcmSim;
        let hal = self.hal.name();
        if self.hal != HalKind::Can {
            anyhow::ensure!(
                self.iface.is_none() && self.node.is_none(),
                "--iface/--node are options of --hal can, not of --hal {hal}"
            );
            anyhow::ensure!(
                self.tracking == TrackingKind::Lcm,
                "--tracking can needs --hal can (the HIL rig's pose frames), not --hal {hal}"
            );
        }
        if self.hal != HalKind::Rpi {
            anyhow::ensure!(
                self.pins.is_none(),
                "--pins is an option of --hal rpi, not of --hal {hal}"
            );
        }
        if sim {
            anyhow::ensure!(
                !self.rt_report
                    && self.rt_priority.is_none()
                    && self.cpu.is_none()
                    && !self.no_mlock
                    && self.seconds.is_none()
                    && self.timing_file.is_none()
                    && self.test_fault.is_none(),
                "--rt-report/--rt-priority/--cpu/--no-mlock/--seconds/--timing-file/--test-fault \
                 are options of the real-time loop of --hal can|rpi; --hal lcm-sim runs the \
                 event-driven loop"
            );
        }
        if let Some(t) = self.can_feedback_timeout {
            anyhow::ensure!(
                self.hal == HalKind::Can,
                "--can-feedback-timeout is an option of --hal can"
            );
            anyhow::ensure!(
                t.is_finite() && t > 0.0,
                "--can-feedback-timeout {t}: must be a finite number of seconds > 0"
            );
        }
        if let Some(p) = self.rt_priority {
            anyhow::ensure!(
                p <= 99,
                "--rt-priority {p}: SCHED_FIFO priorities are 1..=99 (0: the normal scheduler)"
            );
        }
        if let Some(t) = self.seconds {
            anyhow::ensure!(
                t.is_finite() && t > 0.0,
                "--seconds {t}: must be a positive number"
            );
        }
        if self.hal == HalKind::Can {
            let Some(iface) = &self.iface else {
                anyhow::bail!(
                    "--hal can needs --iface IFACE (the SocketCAN interface, e.g. can0, or \
                     udp:HOST:PORT for CAN over UDP in the cannelloni format)"
                );
            };
            anyhow::ensure!(
                iface.starts_with("udp:") || cfg!(feature = "can"),
                "--iface {iface}: {NO_CAN} (or give --iface udp:HOST:PORT)"
            );
        }
        if self.hal == HalKind::Rpi {
            anyhow::ensure!(cfg!(feature = "rpi"), "{}", NO_RPI);
        }
        Ok(())
    }
}

/// The `--pins` file (default: [`hal::rpi::RpiConfig::default`], the map of docs/hal.md).
pub fn load_pins(path: Option<&std::path::Path>) -> Result<hal::rpi::RpiConfig> {
    let Some(path) = path else {
        tracing::info!("no --pins: the default pin map of docs/hal.md");
        return Ok(hal::rpi::RpiConfig::default());
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the pin map --pins {}", path.display()))?;
    // An array longer than its field (five PWM pins for four wheels) is refused, not cut.
    let cfg: hal::rpi::RpiConfig = scenario::exact::from_toml_exact(&text)
        .with_context(|| format!("parsing the pin map --pins {}", path.display()))?;
    cfg.validate()
        .with_context(|| format!("the pin map --pins {}", path.display()))?;
    Ok(cfg)
}

pub(crate) const NO_CAN: &str = "--hal can: this binary was built without feature `can`; \
                                 rebuild with `cargo build --release -p robot --features lcm,can`";
pub(crate) const NO_RPI: &str = "--hal rpi: this binary was built without feature `rpi`; \
                                 rebuild with `cargo build --release -p robot --features lcm,rpi`";
