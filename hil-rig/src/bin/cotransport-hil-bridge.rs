//! `cotransport-hil-bridge`: the HIL rig of robot `--index` of a team (started by `cotransport
//! launch --hil`; docs/hal.md, "The HIL team"). It serves the robot's CAN bus — `--iface
//! udp:HOST:PORT`, CAN over UDP in the cannelloni format, or a SocketCAN interface (feature
//! `can`) — and plays the robot's drive and load cell from the world process's data over LCM
//! ([`hil_rig::bridge::TeamRig`]), signing the wheel commands it passes on as participant
//! `rig-<index>`. Each time the robot's wheels are commanded to zero it prints a
//! `runtime::hil::ZeroSeen` line on stdout.

use anyhow::{Context, Result};
use clap::Parser;
use hal::Clock;
use hil_rig::RigConfig;
use hil_rig::bridge::TeamRig;
use runtime::lcm::{ProcessArgs, install_stop_handler, stop_requested};
use std::ops::ControlFlow;

/// The HIL rig of one robot of a team: its drive and load cell on CAN, from the world over LCM.
#[derive(Debug, Parser)]
#[command(name = "cotransport-hil-bridge", version, about)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
    /// Robot index, 0 .. N-1.
    #[arg(long)]
    index: usize,
    /// The robot's CAN bus: `udp:HOST:PORT` (cannelloni format; the rig serves that address)
    /// or a SocketCAN interface (feature `can`).
    #[arg(long)]
    iface: String,
    /// CAN node id of the robot (default: the robot index).
    #[arg(long)]
    node: Option<u8>,
    /// SCHED_FIFO priority of the rig's 1 kHz loop (0: normal scheduler).
    #[arg(long, default_value_t = 70)]
    priority: u8,
}

fn run<B: hal::can::CanBus + Send>(a: &Args, can: B) -> Result<()> {
    let s = a.common.scenario()?;
    anyhow::ensure!(
        a.index < s.robots.count,
        "--index {}: the scenario has {} robots",
        a.index,
        s.robots.count
    );
    let node = match a.node {
        Some(n) => n,
        None => u8::try_from(a.index).context("--index beyond a CAN node id: give --node")?,
    };
    let clock = hal::MonotonicClock::new();
    let bus = a.common.open(runtime::channels::rig_id(a.index), move || {
        clock.now().as_secs_f64()
    })?;
    let cfg = RigConfig {
        node,
        send_tracking: false,
        ..RigConfig::default()
    };
    let mut rig = TeamRig::new(a.index, can, Box::new(bus), clock, cfg)?;
    let rt = runtime::rt::RtConfig {
        rate_hz: 1000.0,
        priority: (a.priority > 0).then_some(a.priority),
        cpu: None,
        lock_memory: false,
        spin_us: 0,
    };
    tracing::info!(robot = a.index, node, iface = %a.iface, "HIL rig of the team running");
    let mut failure = None;
    let report = runtime::rt::RtLoop::new(rt)?.run(|_| {
        if let Err(e) = rig.step() {
            failure = Some(e);
            return ControlFlow::Break(());
        }
        for z in rig.take_zeros() {
            // stdout is line-buffered: the line is out before the next step.
            println!("{}", z.line());
        }
        if stop_requested() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })?;
    tracing::info!(
        robot = a.index,
        stats = ?rig.stats(),
        ticks = report.ticks,
        overruns = report.overruns,
        "HIL rig stopped"
    );
    match failure {
        Some(e) => anyhow::bail!("CAN bus: {e}"),
        None => Ok(()),
    }
}

#[cfg(feature = "can")]
fn on_socketcan(a: &Args) -> Result<()> {
    let bus = hal::can::SocketCanBus::open(&a.iface, hal::Device::Motors)?;
    run(a, bus)
}

#[cfg(not(feature = "can"))]
fn on_socketcan(a: &Args) -> Result<()> {
    anyhow::bail!(
        "--iface {}: this binary was built without feature `can`; rebuild with `cargo build --release -p hil-rig --features lcm,can`, or give --iface udp:HOST:PORT",
        a.iface
    )
}

fn main() -> std::process::ExitCode {
    runtime::lcm::process::init_tracing();
    install_stop_handler();
    let a = Args::parse();
    let result = match a.iface.strip_prefix("udp:") {
        Some(addr) => hal::can::UdpCanBus::serve(addr, hal::Device::Motors)
            .map_err(|e| anyhow::anyhow!("--iface {}: {e}", a.iface))
            .and_then(|bus| run(&a, bus)),
        None => on_socketcan(&a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
