//! The robot process (`cotransport-robot`): one robot's onboard controller at 100 Hz on its
//! monotonic clock, running its slice of the team's plan ([`runtime::plan`]);
//! assignments arrive from its organizer process on `ASSIGNMENT_<i>`, wrench, team statuses and
//! standstills on the bus ([`RobotNode`]). It also runs its own replica of the control logic at
//! 10 Hz, whose wrench it uses (docs/runtime.md: no robot depends on another's wrench).
//!
//! Its hardware ([`HalKind`]): `lcm-sim` (default), a simulated robot in the world process over
//! LCM ([`runtime::lcm::LcmRobotHal`]), its tick a task of the executor on the monotonic
//! clock; or real hardware, `can` (motors and load cell over SocketCAN, [`hal::can::CanNode`]) or
//! `rpi` (the Raspberry Pi backend, [`hal::rpi`]), its tick the plan's `Control` task on the
//! real-time driver [`runtime::rt::RtDriver`] with the plan's overrun policy and the robot's safe
//! state on every way out ([`run_node_rt`], [`add_robot_task`]; docs/runtime.md), tracking from
//! motion capture over LCM ([`LcmRobotTracking`]) or, against the HIL rig, from its CAN pose
//! frames. On hardware the robot drives by its own `[robot.mecanum]`
//! ([`scenario::Scenario::robot_config_deployed`]), a simulated one by `[sim]`'s.

#![cfg(feature = "lcm")]
#![warn(missing_docs)]

pub mod config;
pub mod panic_report;
mod rt_task;
pub mod test_fault;

pub use config::{OwnRobot, RobotFile, RobotSetup};
pub use rt_task::{
    ExitCause, ExitRecord, FaultHook, LoopExit, NodeRtBody, RobotTaskIo, RtHooks, ThreadWatch,
    add_robot_task,
};

use anyhow::{Context, Result};
use comms::bridge::{BridgeConfig, BridgeCounts, Pump, RtBus};
use comms::{AssignmentMsg, Bus, Message, Receiver};
use control::approach::ApproachTaskConfig;
use control::logic::ControlLogic;
use control::robot::{Assignment, RobotController, TickReport};
use crossbeam::queue::ArrayQueue;
use estimation::PoseFilter;
use geometry::FeasibleSet;
use hal::{Clock, MonotonicClock, Motors, RobotHal};
use runtime::channels::logic_id;
use runtime::channels::{TRACKING, assignment_channel, robot_node_id as robot_id};
use runtime::executor::{Executor, ThreadSleeper};
use runtime::lcm::{
    ClockOffset, LcmRobotHal, LcmRobotTracking, ProcessArgs, SharedBus, install_stop_handler,
    stop_requested,
};
use runtime::nodes::io::assignment_from;
use runtime::nodes::logic::LogicNode;
use runtime::nodes::robot::{PeerOptions, RobotNode};
use runtime::nodes::robot_task::{
    LogicQueue, LogicReplica, RobotParts, TickHooks, always_live, bind_robot, register_background,
    register_control,
};
use runtime::plan::TaskPlan;
use std::cell::RefCell;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How long a teammate may stay silent before it leaves this robot's view of the team, s.
/// Statuses come at 100 Hz; 150 ms is 15 lost in a row, and with one 10 ms tick to notice, a
/// teammate's death is noticed within 200 ms. The organizer processes use the same value.
pub const SILENT_PEER_TIMEOUT_S: f64 = runtime::team::MIN_PEER_TIMEOUT_S;

/// Least staleness limit of the load cell of a simulated robot over LCM, s.
pub const LCM_LOAD_CELL_MAX_AGE_S: f64 = 0.2;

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

/// What every robot process builds from the scenario.
struct Setup {
    set: FeasibleSet,
    n: usize,
    cfg: control::robot::RobotConfig,
    ctrl: RobotController,
    scenario: scenario::Scenario,
}

impl Setup {
    /// Robot `index` of the scenario; `simulated` picks its configuration: the simulated
    /// robot's (`[sim]`'s geometry) for `--hal lcm-sim`, the deployed robot's own on hardware
    /// (its robot file's `[mecanum]` in `own`, else `[robot.mecanum]` as written), with a
    /// warning where it differs from what simulations model.
    fn new(
        args: &ProcessArgs,
        index: usize,
        min_load_cell_age_s: f64,
        simulated: bool,
        own: &OwnRobot,
    ) -> Result<Self> {
        let mut s = args.scenario()?;
        own.check_against(&s)?;
        if let (Some(m), false) = (&own.mecanum, simulated) {
            s.robot.mecanum = m.clone();
        }
        let object = s.object()?;
        let set = s.feasible_set()?;
        let n = s.robots.count;
        anyhow::ensure!(
            index < n,
            "robot index {index} but the scenario has {n} robots"
        );
        let mut cfg = if simulated {
            s.robot_config_for_sim()?
        } else {
            let own_base = if own.mecanum.is_some() {
                "its robot file's [mecanum]"
            } else {
                "[robot.mecanum]"
            };
            for m in s.model_mismatches()? {
                tracing::warn!(
                    robot = index,
                    "{m}: this robot drives by {own_base}, simulations of the scenario by [sim]"
                );
            }
            s.robot_config_deployed()?
        };
        cfg.safety.load_cell_max_age_s = cfg.safety.load_cell_max_age_s.max(min_load_cell_age_s);
        if !simulated && min_load_cell_age_s > 0.0 {
            // Samples that may be this old may also fail to renew for this long: the run of
            // repeated (stale) samples the 100 Hz loop then reads is no sensor fault.
            let repeats = (min_load_cell_age_s / 0.01).ceil() as u32;
            cfg.safety.load_cell_max_rejections = cfg.safety.load_cell_max_rejections.max(repeats);
        }
        let ctrl = RobotController::new(
            index as u32,
            cfg.clone(),
            &object.shape,
            s.robots.contact_params().offset(),
            s.logic_path()?,
        )?;
        Ok(Self {
            set,
            n,
            cfg,
            ctrl,
            scenario: s,
        })
    }

    /// The team's plan as the scenario sets it (the organizers' period, the approach MPC's).
    fn team_plan(&self) -> TaskPlan {
        let approach = &self.cfg.approach;
        TaskPlan::new(
            self.n,
            Duration::from_secs_f64(self.scenario.organizer_period),
            approach
                .enabled
                .then(|| Duration::from_secs_f64(approach.mpc.dt)),
        )
    }

    /// This robot's replica of the control logic, on its own endpoint.
    fn logic_node(
        &self,
        args: &ProcessArgs,
        index: usize,
        stamp: impl Fn() -> f64 + Send + 'static,
    ) -> Result<LogicNode> {
        let s = &self.scenario;
        let mut lbus = args.open(logic_id(index), stamp)?;
        let tracking = runtime::lcm::LcmTracking::new(lbus.subscribe(TRACKING)?, self.n);
        LogicNode::new(
            ControlLogic::new(
                s.logic.clone(),
                s.path_poses()?,
                &s.object()?.shape,
                s.prior_load()?,
            )?,
            PoseFilter::new(self.cfg.object_filter.clone())?,
            Box::new(tracking),
            Box::new(lbus),
            runtime::nodes::logic::TeamForces {
                robots: self.n,
                offset: s.robots.contact_params().offset(),
                max_force: s.robots.max_force,
            },
        )
    }
}

/// Assignments from the organizer, handed on when new.
struct AssignmentInbox {
    index: usize,
    last: Option<AssignmentMsg>,
    /// The organizer's clock on ours, from its assignment packets (re-sent every plan period):
    /// a team plan's time zero comes on the organizer's clock.
    organizer_clock: ClockOffset,
}

impl AssignmentInbox {
    fn new(index: usize) -> Self {
        Self {
            index,
            last: None,
            organizer_clock: ClockOffset::default(),
        }
    }

    /// Reads every waiting message and hands each new assignment for this robot to `deliver`
    /// (built on `set`, a timed trajectory's time zero moved onto this robot's clock, whose
    /// time is `now`; a message that does not fit is logged and dropped).
    fn drain(
        &mut self,
        rx: &mut dyn Receiver,
        set: &FeasibleSet,
        now: hal::Time,
        mut deliver: impl FnMut(Assignment),
    ) {
        while let Some(env) = rx.try_recv() {
            let Message::Assignment(m) = env.msg else {
                continue;
            };
            if m.robot as usize != self.index
                || env.sender != runtime::channels::organizer_id(self.index)
            {
                continue;
            }
            self.organizer_clock.observe(now, env.sent_at);
            if self.last.as_ref() == Some(&m) {
                continue;
            }
            let start = if m.times.is_empty() {
                hal::Time::ZERO
            } else {
                self.organizer_clock
                    .local_at(m.time_zero)
                    .unwrap_or_else(|| {
                        // Only a plan made before this process started (a restart) lies
                        // before its clock's zero: the robot starts it where it stands.
                        tracing::warn!(
                            robot = self.index,
                            time_zero = m.time_zero,
                            "the team plan began before this process: its time zero is taken as this clock's zero"
                        );
                        hal::Time::ZERO
                    })
            };
            match assignment_from(set, &m, start) {
                Ok(a) => {
                    if !m.times.is_empty() {
                        tracing::info!(
                            robot = self.index,
                            points = m.times.len(),
                            plan_time = now.secs_since(start),
                            "timed trajectory of the team plan taken"
                        );
                    }
                    deliver(a)
                }
                Err(e) => tracing::warn!(robot = self.index, error = %e, "assignment refused"),
            }
            self.last = Some(m);
        }
    }
}

/// Logs what a tick reported.
fn log_report(index: usize, rep: &control::robot::TickReport) {
    if let Some(tr) = &rep.transition {
        tracing::info!(robot = index, "{} → {}: {}", tr.from, tr.to, tr.reason);
    }
    if let Some(ev) = &rep.standstill {
        tracing::warn!(robot = index, reason = ?ev.reason, "standstill");
    }
}

/// Runs robot `index` (its controller and its replica of the control logic) until SIGINT/SIGTERM
/// (or `hw.seconds` on hardware); `hw` picks the hardware.
pub fn run_robot(args: &ProcessArgs, index: usize, hw: &HwArgs) -> Result<()> {
    run_robot_as(args, index, hw, &OwnRobot::default())
}

/// [`run_robot`] for a robot that knows itself (its robot file, [`config::RobotFile`]): its own
/// base, force limit and pin map instead of the scenario's and the `--pins` file.
pub fn run_robot_as(args: &ProcessArgs, index: usize, hw: &HwArgs, own: &OwnRobot) -> Result<()> {
    hw.check()?;
    install_stop_handler();
    match hw.hal {
        HalKind::LcmSim => run_lcm_sim(args, index, own),
        HalKind::Can | HalKind::Rpi => run_hardware(args, index, hw, own),
    }
}

/// What the robot process adds around a simulated robot's tick: the tick's log, the
/// authentication failures beside a standstill, and the organizer's assignments, taken after
/// each tick for the next.
struct LcmSimHooks {
    index: usize,
    endpoint: SharedBus,
    inbox: AssignmentInbox,
    rx_assign: Box<dyn Receiver>,
    set: FeasibleSet,
    clock: MonotonicClock,
}

impl TickHooks<LcmRobotHal> for LcmSimHooks {
    fn after(&mut self, node: &mut RobotNode<LcmRobotHal>, rep: &TickReport, _now: hal::Time) {
        log_report(self.index, rep);
        if rep.standstill.is_some() {
            // A key mismatch starves the robot of sensor data: say so beside the standstill.
            runtime::lcm::warn_auth_failures("standstill", &self.endpoint.auth_failures());
        }
        // Taken now, used from the next tick on.
        self.inbox
            .drain(self.rx_assign.as_mut(), &self.set, self.clock.now(), |a| {
                node.ctrl.assign(a)
            });
    }
}

/// `--hal lcm-sim`: the event-driven loop on a simulated robot over LCM.
fn run_lcm_sim(args: &ProcessArgs, index: usize, own: &OwnRobot) -> Result<()> {
    // The simulated load cell is a network hop away (world process → robot process); a busy
    // machine delays a packet by tens of ms now and then, which a load cell on the robot's own
    // bus never is. Its staleness limit covers that hop.
    let setup = Setup::new(args, index, LCM_LOAD_CELL_MAX_AGE_S, true, own)?;
    let n = setup.n;
    let plan = setup.team_plan();
    let clock = MonotonicClock::new();
    let stamp = move || clock.now().as_secs_f64();
    // One endpoint for the node and its hardware: every endpoint receives every packet of the
    // multicast group, so fewer endpoints is less work for the machine.
    let mut bus = SharedBus(Arc::new(Mutex::new(args.open(robot_id(index), stamp)?)));
    let hal = LcmRobotHal::new(index, n, Box::new(bus.clone()), clock)?;
    let rx_assign = bus.subscribe(&assignment_channel(index))?;
    let inbox = AssignmentInbox::new(index);
    let logic_node = RefCell::new(setup.logic_node(args, index, stamp)?);
    let set = setup.set;
    let endpoint = bus.clone();
    let mut node = RobotNode::new(index, n, setup.ctrl, hal, Box::new(bus))?;
    node.set_peer_options(PeerOptions {
        restamp_on_receipt: true,
        silent_peer_timeout: Some(SILENT_PEER_TIMEOUT_S),
    });
    let node = RefCell::new(node);
    // This process's slice of the team's plan, bound as on every front end: robot i's control
    // tick (its safe state stops the motors on every end of the plan), its approach MPC and its
    // replica of the control logic, on the monotonic clock.
    let mut exec = Executor::new(clock.now());
    bind_robot(
        &plan,
        RobotParts {
            index,
            node: &node,
            hooks: LcmSimHooks {
                index,
                endpoint: endpoint.clone(),
                inbox,
                rx_assign,
                set,
                clock,
            },
            logic: &logic_node,
            inbox: &node,
            approach: &setup.cfg.approach,
            live: always_live as fn() -> bool,
        },
    )?
    .register_all(&mut exec)?;
    tracing::info!(robot = index, "robot running");
    let end = exec.run_realtime(&clock, &mut ThreadSleeper::default(), |_| stop_requested());
    drop(exec);
    if !end.is_normal() {
        tracing::warn!(robot = index, ?end, "robot plan ended");
    }
    let mut node = node.into_inner();
    node.hal_mut().stop().context("stopping the motors")?;
    runtime::lcm::warn_auth_failures("robot", &endpoint.auth_failures());
    tracing::info!(robot = index, "robot stopped");
    Ok(())
}

/// `--hal can|rpi` (`hw.hal` is one of them): opens the hardware, then runs the robot on it in
/// the real-time loop. The pin map is read before anything else, so a bad one is the error.
fn run_hardware(args: &ProcessArgs, index: usize, hw: &HwArgs, own: &OwnRobot) -> Result<()> {
    let pins = match (hw.hal, &own.pin_map) {
        (HalKind::Rpi, Some(map)) => Some(map.clone()),
        (HalKind::Rpi, None) => Some(load_pins(hw.pins.as_deref())?),
        _ => None,
    };
    // `--can-feedback-timeout`: the load cell's frames may be as old, and the controller's
    // staleness watch allows it too.
    let setup = Setup::new(
        args,
        index,
        hw.can_feedback_timeout.unwrap_or(0.0),
        false,
        own,
    )?;
    let clock = MonotonicClock::new();
    let stamp = move || clock.now().as_secs_f64();
    let bus = SharedBus(Arc::new(Mutex::new(args.open(robot_id(index), stamp)?)));
    // The loop's traffic (its node and its tracking) goes through the bridge's queues; the
    // pump does LCM's work on another thread.
    let (rt_bus, pump) = comms::bridge::bridge(Box::new(bus.clone()), BridgeConfig::default())?;
    let ctx = RtCtx {
        args,
        index,
        hw,
        setup,
        bus,
        rt_bus,
        pump,
        clock,
    };
    match pins {
        Some(pins) => open_rpi(ctx, &pins),
        None => open_can(ctx),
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

/// What the real-time run of a hardware robot needs besides its HAL.
#[cfg_attr(not(any(feature = "can", feature = "rpi")), allow(dead_code))]
struct RtCtx<'a> {
    args: &'a ProcessArgs,
    index: usize,
    hw: &'a HwArgs,
    setup: Setup,
    /// The process's LCM endpoint (assignments, read on the side thread).
    bus: SharedBus,
    /// The real-time side of the bridge over `bus` (the node's traffic and the tracking).
    rt_bus: RtBus,
    pump: Pump,
    clock: MonotonicClock,
}

#[cfg_attr(not(any(feature = "can", feature = "rpi")), allow(dead_code))]
impl RtCtx<'_> {
    /// Motion capture over LCM for this robot, through the bridge.
    fn lcm_tracking(&mut self) -> Result<LcmRobotTracking> {
        let rx = self.rt_bus.subscribe(TRACKING)?;
        Ok(LcmRobotTracking::new(
            rx,
            self.index,
            self.setup.n,
            self.clock,
        ))
    }
}

/// `--hal can`: the bus `--iface` names — `udp:HOST:PORT`, CAN over UDP in the cannelloni
/// format to a gateway or the HIL rig ([`hal::can::UdpCanBus`], no kernel CAN), or a SocketCAN
/// interface (feature `can`) — then the robot on it.
fn open_can(ctx: RtCtx<'_>) -> Result<()> {
    let iface = ctx.hw.iface.as_deref().unwrap_or_default();
    if let Some(addr) = iface.strip_prefix("udp:") {
        let bus = hal::can::UdpCanBus::connect(addr, hal::Device::Motors)
            .with_context(|| format!("--iface {iface}: opening CAN over UDP"))?;
        return run_can(ctx, bus);
    }
    open_socketcan(ctx, iface)
}

#[cfg(feature = "can")]
fn open_socketcan(ctx: RtCtx<'_>, iface: &str) -> Result<()> {
    let bus = hal::can::SocketCanBus::open(iface, hal::Device::Motors)
        .with_context(|| format!("--iface {iface}: opening the CAN interface"))?;
    run_can(ctx, bus)
}

#[cfg(not(feature = "can"))]
fn open_socketcan(_ctx: RtCtx<'_>, iface: &str) -> Result<()> {
    anyhow::bail!("--iface {iface}: {NO_CAN} (or give --iface udp:HOST:PORT)")
}

/// The robot on CAN bus `bus`: motors and load cell, and its pose frames with `--tracking can`.
fn run_can<B: hal::can::CanBus + Send + 'static>(mut ctx: RtCtx<'_>, bus: B) -> Result<()> {
    use hal::can::{CanNode, CanNodeConfig};
    let hw = ctx.hw;
    let node = match hw.node {
        Some(n) => n,
        None => u8::try_from(ctx.index)
            .with_context(|| format!("robot index {}: give --node (0..=255)", ctx.index))?,
    };
    let default = CanNodeConfig::default();
    let cfg = CanNodeConfig {
        node,
        feedback_timeout_s: hw
            .can_feedback_timeout
            .unwrap_or(default.feedback_timeout_s),
        ..default
    };
    let clock = ctx.clock;
    tracing::info!(iface = ?hw.iface, node, tracking = ?hw.tracking, "CAN HAL open");
    match hw.tracking {
        TrackingKind::Can => {
            let (m, l, t) = CanNode::split_with_tracking(bus, clock, cfg)?;
            run_rt(ctx, hal::Hal::new(m, l, t, clock))
        }
        TrackingKind::Lcm => {
            let (m, l) = CanNode::split(bus, clock, cfg)?;
            let t = ctx.lcm_tracking()?;
            run_rt(ctx, hal::Hal::new(m, l, t, clock))
        }
    }
}

#[cfg(feature = "rpi")]
fn open_rpi(mut ctx: RtCtx<'_>, pins: &hal::rpi::RpiConfig) -> Result<()> {
    let tracking = ctx.lcm_tracking()?;
    let hal = hal::rpi::open(pins, tracking, ctx.clock)
        .context("--hal rpi: opening the Raspberry Pi peripherals")?;
    tracing::info!("Raspberry Pi HAL open");
    run_rt(ctx, hal)
}

#[cfg(not(feature = "rpi"))]
fn open_rpi(_ctx: RtCtx<'_>, _pins: &hal::rpi::RpiConfig) -> Result<()> {
    anyhow::bail!("{}", NO_RPI)
}

const NO_CAN: &str = "--hal can: this binary was built without feature `can`; rebuild with \
                      `cargo build --release -p robot --features lcm,can`";
const NO_RPI: &str = "--hal rpi: this binary was built without feature `rpi`; rebuild with \
                      `cargo build --release -p robot --features lcm,rpi`";

/// The robot on `hal` in the real-time loop: each release takes the assignments and ticks the
/// [`RobotNode`] (wrench, standstills and team statuses in, status out), all through the
/// bridge's queues; the loop's own timing goes to safety first. The control logic replica (
/// 10 Hz, no hard deadline) runs on the calling thread meanwhile.
#[cfg_attr(not(any(feature = "can", feature = "rpi")), allow(dead_code))]
fn run_rt<H: RobotHal + Send>(ctx: RtCtx<'_>, hal: H) -> Result<()> {
    let RtCtx {
        args,
        index,
        hw,
        setup,
        mut bus,
        rt_bus,
        pump,
        clock,
    } = ctx;
    let stamp = move || clock.now().as_secs_f64();
    let rx_assign = bus.subscribe(&assignment_channel(index))?;
    let logic_node = RefCell::new(setup.logic_node(args, index, stamp)?);
    let plan = setup.team_plan();
    let set = setup.set;
    let mut node = RobotNode::new(index, setup.n, setup.ctrl, hal, Box::new(rt_bus))?;
    node.set_peer_options(PeerOptions {
        restamp_on_receipt: true,
        silent_peer_timeout: Some(SILENT_PEER_TIMEOUT_S),
    });
    // A robot that cannot push for a fault of its own (drive, loop, load cell, own tracking)
    // leaves the team (its loop ends in the safe state) rather than stopping it: the others
    // re-form without it, as without a dead robot.
    node.set_leave_on_own_fault(true);
    let ticks = hw.seconds.map(|t| (t * 100.0).round().max(1.0) as u64);
    let mut fault = hw.test_fault.map(|kind| {
        test_fault::arm_on_sigusr1();
        tracing::warn!(robot = index, ?kind, "test fault armed: SIGUSR1 fires it");
        test_fault::hook(kind)
    });
    tracing::info!(robot = index, hal = ?hw.hal, "robot running in the real-time loop");
    let exit = ExitRecord::new();
    let result = run_node_rt(
        &mut node,
        NodeRtIo {
            pump,
            assignments: rx_assign,
            set: &set,
            logic: &logic_node,
            approach: &setup.cfg.approach,
        },
        hw.rt_config(),
        NodeRtOptions {
            plan: &plan,
            ticks,
            stop: &AtomicBool::new(false),
            exit: &exit,
            fault: fault.as_mut().map(|f| f as FaultHook<'_>),
        },
        clock,
    );
    runtime::lcm::warn_auth_failures("robot", &bus.auth_failures());
    let record = |timing, error: Option<&anyhow::Error>| runtime::hil::RobotRtRecord {
        robot: index,
        timing,
        exit: exit.get().map(|e| exit_record(e, &clock)),
        error: error.map(|e| format!("{e:#}")),
    };
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            write_timing(hw, &record(None, Some(&e)));
            return Err(e);
        }
    };
    tracing::info!(
        robot = index,
        ticks = report.rt.ticks,
        overruns = report.rt.overruns,
        bridge = ?report.bridge,
        events_dropped = report.events_dropped,
        "robot stopped"
    );
    if hw.rt_report {
        runtime::rt::report_to_stderr(&report.rt);
    }
    let verdict = match report.exit {
        Some(e) if matches!(e.cause, ExitCause::Requested | ExitCause::Signal) => {
            if e.motors_stopped {
                Ok(())
            } else {
                Err(anyhow::anyhow!(
                    "the motors refused the zero wheel command at exit"
                ))
            }
        }
        Some(e) => Err(anyhow::anyhow!(
            "the real-time loop ended: {} ({})",
            e.cause,
            e.reason
        )),
        None => Err(anyhow::anyhow!(
            "the real-time loop ended without its safe state: {:?}",
            report.end
        )),
    };
    write_timing(
        hw,
        &record(
            Some(runtime::hil::LoopTiming::of(&report.rt)),
            verdict.as_ref().err(),
        ),
    );
    verdict
}

/// The safe state's record with its times on the machine's real-time clock (the loop's
/// clock is the process's own).
fn exit_record(e: &LoopExit, clock: &MonotonicClock) -> runtime::hil::LoopExitRecord {
    let offset_us = runtime::hil::unix_us_now() - (clock.now().as_nanos() / 1000) as i64;
    let unix = |t: hal::Time| (t.as_nanos() / 1000) as i64 + offset_us;
    runtime::hil::LoopExitRecord {
        cause: e.cause.to_string(),
        reason: format!("{:?}", e.reason),
        at_unix_us: unix(e.at),
        stopped_at_unix_us: unix(e.stopped_at),
        motors_stopped: e.motors_stopped,
    }
}

/// Writes `--timing-file` (a failure to is logged: the robot's own exit status stands).
fn write_timing(hw: &HwArgs, record: &runtime::hil::RobotRtRecord) {
    let Some(path) = &hw.timing_file else {
        return;
    };
    let written = serde_json::to_vec_pretty(record)
        .map_err(anyhow::Error::from)
        .and_then(|b| Ok(std::fs::write(path, b)?));
    if let Err(e) = written {
        tracing::error!(path = %path.display(), error = %e, "--timing-file not written");
    }
}

/// How [`run_node_rt`] runs.
pub struct NodeRtOptions<'a> {
    /// The team's plan: robot `node.index`'s slice of it is what runs (`Control` on the
    /// real-time thread with its overrun policy and safe state, `Approach` and `Logic` on the
    /// calling thread).
    pub plan: &'a TaskPlan,
    /// Stop after this many releases (`None`: at SIGINT/SIGTERM or `stop` only).
    pub ticks: Option<u64>,
    /// Set it (from any thread) to stop the loop at its next release.
    pub stop: &'a AtomicBool,
    /// Where the safe state records why the loop ended (readable even when `run_node_rt`
    /// returns an error, a panic's included).
    pub exit: &'a ExitRecord,
    /// A fault injected before each release (`None` in service; tests of the exit paths).
    pub fault: Option<FaultHook<'a>>,
}

/// The transport side of a robot node in the real-time loop.
pub struct NodeRtIo<'a> {
    /// The pump of the [`comms::bridge`] whose [`RtBus`] the node was built on (and its
    /// tracking, if over the network): it runs on a thread of its own meanwhile.
    pub pump: Pump,
    /// This robot's assignments on the transport; read, checked and built on `set` by the
    /// calling thread, then queued for the loop (building one allocates).
    pub assignments: Box<dyn Receiver>,
    /// The feasible set the assignments refer to.
    pub set: &'a FeasibleSet,
    /// This robot's replica of the control logic, run by the calling thread in the plan's
    /// `Logic` slot (no hard deadline); its wrench and verdict reach the loop through a
    /// lock-free queue.
    pub logic: &'a RefCell<dyn LogicReplica + 'a>,
    /// The approach MPC's configuration: enabled, the MPC runs on the calling thread in the
    /// plan's `Approach` slot (disabled: the controller's own path follower drives Navigate).
    pub approach: &'a ApproachTaskConfig,
}

/// What [`run_node_rt`] measured.
#[derive(Debug)]
pub struct NodeRtReport {
    /// The loop's timing.
    pub rt: runtime::rt::RtReport,
    /// How the loop's plan ended.
    pub end: runtime::executor::PlanEnd,
    /// What its safe state did.
    pub exit: Option<LoopExit>,
    /// The bridge's traffic and drops.
    pub bridge: BridgeCounts,
    /// Tick events (mode changes, standstills) the logging queue had no room for.
    pub events_dropped: u64,
}

/// Sets its flag when dropped while a panic unwinds.
struct FlagOnPanic<'a>(&'a AtomicBool);

impl Drop for FlagOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.store(true, Ordering::SeqCst);
        }
    }
}

/// Sets its flag when dropped.
struct SetOnDrop<'a>(&'a AtomicBool);

impl Drop for SetOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::SeqCst);
    }
}

/// Room for assignments and tick events between the loop and the calling thread.
const SIDE_QUEUE: usize = 32;
/// The calling thread hands assignments over and logs events this often.
const SIDE_PERIOD: Duration = Duration::from_millis(5);

/// The hard real-time loop of a robot node, allocation-free: robot `node.index`'s slice of
/// `opts.plan`, bound as on every front end ([`bind_robot`]). Its `Control` task runs on the
/// real-time driver with the plan's overrun policy and the hardware loop's hooks
/// ([`RtHooks`]): at each release the loop's timing goes to safety, queued assignments and the
/// logic's wrench to the controller, and [`RobotNode::tick`] does the rest on the bridge's
/// queues; mode changes and standstills are queued for logging. However the loop ends —
/// `opts.stop`, the tick budget, SIGINT/SIGTERM, a task error, the overrun limit, a panic of
/// the loop's thread or of the threads below — its safe state zeroes the wheels, sends the
/// robot's standstill and records the exit in `opts.exit`. Meanwhile `io.pump` serves the
/// bridge on a thread of its own, and the calling thread builds the assignments, logs the
/// events and runs the plan's `Approach` and `Logic` tasks (so the logic replica needs neither
/// `Send` nor a hard deadline).
pub fn run_node_rt<H>(
    node: &mut RobotNode<H>,
    io: NodeRtIo<'_>,
    rt: runtime::rt::RtConfig,
    opts: NodeRtOptions<'_>,
    clock: MonotonicClock,
) -> Result<NodeRtReport>
where
    H: RobotHal + Send,
{
    let driver = runtime::rt::RtDriver::new(rt)?;
    let NodeRtOptions {
        plan,
        ticks,
        stop,
        exit,
        mut fault,
    } = opts;
    let NodeRtIo {
        pump,
        mut assignments,
        set,
        logic,
        approach,
    } = io;
    let index = node.index;
    let mut inbox = AssignmentInbox::new(index);
    let to_loop = ArrayQueue::<Assignment>::new(SIDE_QUEUE);
    let from_logic = LogicQueue::new();
    let events = ArrayQueue::<control::robot::TickReport>::new(SIDE_QUEUE);
    let events_dropped = AtomicU64::new(0);
    let done = AtomicBool::new(false);
    let pump_stop = AtomicBool::new(false);
    let threads = ThreadWatch::default();
    let exit_io = RobotTaskIo {
        exit,
        threads: &threads,
        // Reborrowed for the plan's lifetime.
        fault: match fault.as_mut() {
            Some(f) => Some(&mut **f),
            None => None,
        },
    };
    let (node, hooks) = RtHooks::new(
        NodeRtBody {
            node,
            assignments: &to_loop,
            logic: Some(&from_logic),
            events: &events,
            events_dropped: &events_dropped,
            clock: &clock,
            ticks,
            stop,
        },
        exit_io,
    );
    let bound = bind_robot(
        plan,
        RobotParts {
            index,
            node,
            hooks,
            logic,
            inbox: &from_logic,
            approach,
            live: always_live as fn() -> bool,
        },
    )?;
    let Some((control, control_task)) = bound.control else {
        anyhow::bail!("the team plan has no control task for robot {index}");
    };
    let log_events = || {
        while let Some(rep) = events.pop() {
            log_report(index, &rep);
        }
    };
    // The calling thread's plan: the side work (assignments in, events out) and the robot's
    // background slots of the team plan, until the loop ends.
    let mut side = Executor::new(clock.now());
    side.add("robot-side", SIDE_PERIOD, |now: hal::Time| {
        inbox.drain(assignments.as_mut(), set, now, |a| {
            // The loop takes them every tick; a full queue means it stopped, and the
            // newest assignment is the one that counts.
            let _ = to_loop.force_push(a);
        });
        log_events();
    })
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    for (spec, task) in bound.background {
        register_background(&mut side, &spec, task).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let (rt_result, bridge, side_result) = std::thread::scope(|s| {
        let pump_thread = s.spawn(|| {
            let _watch = FlagOnPanic(&threads.pump);
            let pump = pump;
            pump.run(&pump_stop, Duration::from_millis(1));
            pump.counts()
        });
        let rt_thread = s.spawn(|| {
            // Set however the loop ends, a panic included, so the threads below stop.
            let _done = SetOnDrop(&done);
            driver.run(
                move |plan| register_control(plan, &control, control_task),
                // Every end is the task's own (it knows the cause) or the overrun limit's.
                |_| false,
            )
        });
        let _pump_stop = SetOnDrop(&pump_stop);
        // A panic of the side work stops the loop (in its safe state) before it is passed on.
        let side_result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let _watch = FlagOnPanic(&threads.side);
            side.run_realtime(
                &clock,
                &mut ThreadSleeper {
                    spin: Duration::ZERO,
                },
                |_| done.load(Ordering::SeqCst),
            );
        }));
        drop(side);
        let rt_result = rt_thread.join();
        log_events();
        // The loop's last statuses and standstills still go out.
        drop(_pump_stop);
        let bridge = pump_thread.join();
        (rt_result, bridge, side_result)
    });
    if let Some(e) = exit.get() {
        tracing::info!(robot = index, cause = %e.cause, reason = %e.reason, "robot loop exit recorded");
    }
    if side_result.is_err() {
        anyhow::bail!("the robot's side thread (assignments, approach MPC, logic) panicked");
    }
    let rt_run =
        rt_result.map_err(|_| anyhow::anyhow!("the real-time loop's thread panicked"))??;
    let bridge = bridge.map_err(|_| anyhow::anyhow!("the bridge's pump thread panicked"))?;
    Ok(NodeRtReport {
        rt: rt_run.report,
        end: rt_run.end,
        exit: exit.get().copied(),
        bridge,
        events_dropped: events_dropped.load(Ordering::Relaxed),
    })
}
