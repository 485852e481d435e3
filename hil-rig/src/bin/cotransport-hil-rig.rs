//! `cotransport-hil-rig`: plays the plant for one robot over CAN (docs/architecture.md §8,
//! docs/hal.md).
//!
//! - `--iface can0` (feature `can`): a one-robot simulated world with the scenario's object;
//!   answers the robot's wheel commands on the SocketCAN interface with encoder and load-cell
//!   frames, on the wall clock at the plant rate.
//! - `--iface udp:HOST:PORT`: the same over UDP in the cannelloni format
//!   (`hal::can::UdpCanBus`), for a robot started with `--hal can --iface udp:HOST:PORT`.
//! - `--loopback`: the robot stack and the rig in this process over an in-memory bus, on the
//!   wall clock (what the tests run on simulated time): Navigate → Approach → Contact → Push.

use anyhow::Result;
use clap::Parser;
use hil_rig::loopback::{Loopback, LoopbackSetup};
use hil_rig::{RigConfig, run_wall_clock};
use runtime::rt::{RtConfig, RtLoop};
use std::ops::ControlFlow;
use std::sync::atomic::AtomicBool;

/// Hardware-in-the-loop rig: the simulated plant of one robot on a CAN bus.
#[derive(Debug, Parser)]
#[command(name = "cotransport-hil-rig", version, about)]
struct Args {
    /// Scenario file or built-in name (object, simulator and robot parameters).
    #[arg(long, default_value = scenario::builtin::DEFAULT)]
    scenario: String,
    /// CAN node id of the robot.
    #[arg(long, default_value_t = 0)]
    node: u8,
    /// SocketCAN interface (needs feature `can`), or `udp:HOST:PORT` to serve the robot over
    /// UDP in the cannelloni format.
    #[arg(long)]
    iface: Option<String>,
    /// Run the robot stack in this process over an in-memory bus instead.
    #[arg(long)]
    loopback: bool,
    /// Stop after this many seconds, a finite number > 0 (default: run until killed;
    /// loopback: 20 s).
    #[arg(long, value_parser = positive_seconds)]
    seconds: Option<f64>,
    /// Robot start pose `x,y,theta` (m, m, rad) for `--iface` (default: the scenario's first).
    #[arg(long, value_delimiter = ',', num_args = 3, value_parser = finite)]
    start: Option<Vec<f64>>,
    /// SCHED_FIFO priority of the plant loop (0: normal scheduler).
    #[arg(long, default_value_t = 70)]
    priority: u8,
    /// Print the plant loop's timing report at the end.
    #[arg(long)]
    rt_report: bool,
}

/// `--seconds`: a duration the loop can run for. NaN, 0 or a negative value would end the run
/// after its first step and exit 0 as if it had run: a usage error instead.
fn positive_seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("{s:?} is no number of seconds"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{v} s: must be a finite number of seconds > 0"))
    }
}

/// A finite number (a coordinate, an angle).
fn finite(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("{s:?} is no number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{v}: must be a finite number"))
    }
}

fn rt_config(priority: u8) -> RtConfig {
    RtConfig {
        rate_hz: 1000.0,
        priority: (priority > 0).then_some(priority),
        cpu: None,
        lock_memory: true,
        spin_us: 0,
    }
}

fn loopback(args: &Args, s: scenario::Scenario) -> Result<()> {
    let mut setup = LoopbackSetup::new(s);
    setup.node.node = args.node;
    let mut lb = Loopback::new(&setup)?;
    let dt = sim::hal_backend::lock(lb.rig.world()).plant().params().dt_s;
    let mut rt = rt_config(args.priority);
    rt.rate_hz = 1.0 / dt;
    let ticks = (args.seconds.unwrap_or(20.0) / dt).round() as u64;
    let start = lb.object_pose();
    let mut failure = None;
    let report = RtLoop::new(rt)?.run(|tick| {
        if let Err(e) = lb.step() {
            failure = Some(e);
            return ControlFlow::Break(());
        }
        if tick.index + 1 >= ticks {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })?;
    if let Some(e) = failure {
        return Err(e);
    }
    let end = lb.object_pose();
    let st = lb.ctrl.status();
    println!(
        "loopback: robot in {} (f_des {:.2} N, f_meas {:.2} N); object moved {:.3} m; rig {:?}",
        st.mode,
        st.f_des,
        st.f_meas,
        (end.position() - start.position()).norm(),
        lb.rig.stats()
    );
    if args.rt_report {
        runtime::rt::report_to_stderr(&report);
    }
    Ok(())
}

/// The rig on `iface`: `udp:HOST:PORT` serves the cannelloni format on that UDP address
/// (`hal::can::UdpCanBus`, no kernel CAN needed), anything else is a SocketCAN interface
/// (feature `can`).
fn on_iface(args: &Args, s: scenario::Scenario, iface: &str) -> Result<()> {
    if let Some(addr) = iface.strip_prefix("udp:") {
        let bus = hal::can::UdpCanBus::serve(addr, hal::Device::Motors)
            .map_err(|e| anyhow::anyhow!("--iface {iface}: {e}"))?;
        tracing::info!(
            addr = %bus.local_addr()?,
            "serving CAN over UDP (cannelloni format)"
        );
        return run_rig(args, s, iface, bus);
    }
    on_socketcan(args, s, iface)
}

#[cfg(feature = "can")]
fn on_socketcan(args: &Args, s: scenario::Scenario, iface: &str) -> Result<()> {
    let bus = hal::can::SocketCanBus::open(iface, hal::Device::Motors)?;
    run_rig(args, s, iface, bus)
}

#[cfg(not(feature = "can"))]
fn on_socketcan(_args: &Args, _s: scenario::Scenario, iface: &str) -> Result<()> {
    anyhow::bail!(
        "--iface {iface}: this binary was built without feature `can`; rebuild with `cargo build --release -p hil-rig --features can`, or give --iface udp:HOST:PORT"
    )
}

/// A one-robot simulated world with the scenario's object, answering the robot on `bus` at the
/// plant rate on the wall clock.
fn run_rig<B: hal::can::CanBus + Send>(
    args: &Args,
    s: scenario::Scenario,
    iface: &str,
    bus: B,
) -> Result<()> {
    use rand::SeedableRng;
    let object = s.object()?;
    let params = s.sim_params()?;
    let start = match &args.start {
        Some(v) => geometry::Pose2::new(v[0], v[1], v[2]),
        None => *s
            .robots
            .start_poses()
            .first()
            .ok_or_else(|| anyhow::anyhow!("the scenario has no robot start pose"))?,
    };
    let world = sim::SimWorld::new(
        &params,
        &object.shape,
        s.path_poses()?[0],
        &[start],
        sim::load_cell::SimRng::seed_from_u64(s.seed),
    )?;
    let world = std::sync::Arc::new(std::sync::Mutex::new(world));
    let cfg = RigConfig {
        node: args.node,
        ..RigConfig::default()
    };
    let mut rig = hil_rig::HilRig::new(world, 0, bus, cfg)?;
    let mut rt = rt_config(args.priority);
    rt.rate_hz = 1.0 / params.dt_s;
    tracing::info!(iface, node = args.node, "HIL rig running");
    let stop = AtomicBool::new(false);
    let (stats, report) = run_wall_clock(&mut rig, rt, args.seconds, &stop)?;
    println!("rig: {stats:?}");
    if args.rt_report {
        runtime::rt::report_to_stderr(&report);
    }
    Ok(())
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let args = Args::parse();
    let s = scenario::Scenario::from_arg(&args.scenario)?;
    match (&args.iface, args.loopback) {
        (_, true) => loopback(&args, s),
        (Some(iface), false) => on_iface(&args, s, iface),
        (None, false) => anyhow::bail!("give --iface IFACE (feature `can`) or --loopback"),
    }
}
