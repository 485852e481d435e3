//! `--hal can|rpi`: opening a hardware robot's bus or peripherals, running it in the real-time
//! loop ([`crate::run_node_rt`]) and reporting how the loop ended (`--rt-report`,
//! `--timing-file`).

use crate::hw_args::{HalKind, HwArgs, TrackingKind, load_pins};
use crate::node_rt::{NodeRtIo, NodeRtOptions, run_node_rt};
use crate::setup::Setup;
use crate::{
    ExitCause, ExitRecord, FaultHook, LoopExit, OwnRobot, SILENT_PEER_TIMEOUT_S, test_fault,
};
use anyhow::{Context, Result};
use comms::Bus;
use comms::bridge::{BridgeConfig, Pump, RtBus};
use hal::{Clock, MonotonicClock, RobotHal};
use runtime::channels::{TRACKING, assignment_channel, robot_node_id as robot_id};
use runtime::lcm::{LcmRobotTracking, ProcessArgs, SharedBus};
use runtime::nodes::robot::{PeerOptions, RobotNode};
use std::cell::RefCell;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

/// `--hal can|rpi` (`hw.hal` is one of them): opens the hardware, then runs the robot on it in
/// the real-time loop. The pin map is read before anything else, so a bad one is the error.
pub(crate) fn run_hardware(
    args: &ProcessArgs,
    index: usize,
    hw: &HwArgs,
    own: &OwnRobot,
) -> Result<()> {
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
    use crate::hw_args::NO_CAN;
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
    use crate::hw_args::NO_RPI;
    anyhow::bail!("{}", NO_RPI)
}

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
