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
//!
//! [`RobotNode`]: runtime::nodes::robot::RobotNode
//! [`LcmRobotTracking`]: runtime::lcm::LcmRobotTracking

#![cfg(feature = "lcm")]
#![warn(missing_docs)]

pub mod config;
mod hardware;
mod hw_args;
mod inbox;
mod lcm_sim;
mod node_rt;
pub mod panic_report;
mod rt_task;
mod setup;
pub mod test_fault;

pub use config::{OwnRobot, RobotFile, RobotSetup};
pub use hw_args::{DEFAULT_RT_PRIORITY, HalKind, HwArgs, TrackingKind, load_pins};
pub use node_rt::{NodeRtIo, NodeRtOptions, NodeRtReport, run_node_rt};
pub use rt_task::{
    ExitCause, ExitRecord, FaultHook, LoopExit, NodeRtBody, RobotTaskIo, RtHooks, ThreadWatch,
    add_robot_task,
};

use anyhow::Result;
use runtime::lcm::{ProcessArgs, install_stop_handler};

/// How long a teammate may stay silent before it leaves this robot's view of the team, s.
/// Statuses come at 100 Hz; 150 ms is 15 lost in a row, and with one 10 ms tick to notice, a
/// teammate's death is noticed within 200 ms. The organizer processes use the same value.
pub const SILENT_PEER_TIMEOUT_S: f64 = runtime::team::MIN_PEER_TIMEOUT_S;

/// Least staleness limit of the load cell of a simulated robot over LCM, s.
pub const LCM_LOAD_CELL_MAX_AGE_S: f64 = 0.2;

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
        HalKind::LcmSim => lcm_sim::run_lcm_sim(args, index, own),
        HalKind::Can | HalKind::Rpi => hardware::run_hardware(args, index, hw, own),
    }
}
