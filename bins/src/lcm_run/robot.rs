//! The robot process: one robot's onboard controller at 100 Hz on its monotonic clock, with the
//! HAL "simulated robot over LCM" ([`super::hal::LcmRobotHal`]); assignments arrive from its
//! organizer process on `ASSIGNMENT_<i>`. With `--logic` it also runs the control logic at 10 Hz
//! (one robot of the team does; see docs/comms.md for why one and not all).

use super::common::{
    ProcessArgs, SharedBus, TRACKING, assignment_channel, install_stop_handler, robot_id,
    stop_requested,
};
use super::hal::LcmRobotHal;
use crate::sim_run::LOGIC_ID;
use crate::sim_run::logic_node::LogicNode;
use crate::sim_run::robot_node::{PeerOptions, RobotNode};
use anyhow::{Context, Result};
use comms::{AssignmentMsg, Bus, Message};
use control::logic::ControlLogic;
use control::robot::{Assignment, RobotController};
use estimation::PoseFilter;
use geometry::{FeasibleSet, Vec2, Vec3};
use hal::{Clock, MonotonicClock, Motors};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How long a teammate may stay silent while this robot is on the object, s. Statuses come at
/// 100 Hz; 150 ms is 15 lost in a row, and with one 10 ms tick to notice, the robot latches a
/// standstill within 200 ms of a teammate's death.
pub const SILENT_PEER_TIMEOUT_S: f64 = 0.15;

/// The control loop ticks at the latest this long after its previous tick.
const TICK_TIMEOUT: Duration = Duration::from_millis(15);
/// ... and at the earliest this long after it (a burst of late samples is not a burst of ticks).
const MIN_TICK_GAP: Duration = Duration::from_millis(5);

/// Least staleness limit of the load cell of a simulated robot over LCM, s.
pub const LCM_LOAD_CELL_MAX_AGE_S: f64 = 0.2;

/// The controller's assignment from a message (columns and contact point from the feasible
/// set, which organizer and robot build from the same scenario).
pub fn assignment_from(set: &FeasibleSet, m: &AssignmentMsg) -> Result<Assignment, String> {
    let w = *m
        .positions
        .get(m.slot)
        .ok_or_else(|| format!("slot {} of {} positions", m.slot, m.positions.len()))?;
    let columns: Vec<Vec3> = m.positions.iter().map(|p| set.generator(*p)).collect();
    let path: Vec<Vec2> = m.waypoints.iter().map(|p| Vec2::new(p[0], p[1])).collect();
    Assignment::new(m.formation, m.slot, &columns, &m.f_max, set.point(w), &path)
}

/// Runs robot `index` until SIGINT/SIGTERM; `logic` also runs the control logic.
pub fn run_robot(args: &ProcessArgs, index: usize, logic: bool) -> Result<()> {
    install_stop_handler();
    let s = args.scenario()?;
    let object = s.object()?;
    let set = s.feasible_set()?;
    let n = s.robots.count;
    anyhow::ensure!(
        index < n,
        "robot index {index} but the scenario has {n} robots"
    );
    let mut cfg = s.robot_config_for_sim()?;
    // The simulated load cell is a network hop away (world process → robot process); a busy
    // machine delays a packet by tens of ms now and then, which a load cell on the robot's own
    // bus never is. Its staleness limit covers that hop.
    cfg.safety.load_cell_max_age_s = cfg.safety.load_cell_max_age_s.max(LCM_LOAD_CELL_MAX_AGE_S);
    let clock = MonotonicClock::new();
    let stamp = move || clock.now().as_secs_f64();
    let ctrl = RobotController::new(
        index as u32,
        cfg.clone(),
        &object.shape,
        s.robots.contact_params().offset(),
    )?;
    // One endpoint for the node and its hardware: every endpoint receives every packet of the
    // multicast group, so fewer endpoints is less work for the machine.
    let mut bus = SharedBus(Arc::new(Mutex::new(args.open(robot_id(index), stamp)?)));
    let hal = LcmRobotHal::new(index, n, Box::new(bus.clone()), clock)?;
    let mut rx_assign = bus.subscribe(&assignment_channel(index))?;
    let mut node = RobotNode::new(index, n, ctrl, hal, Box::new(bus))?;
    node.set_peer_options(PeerOptions {
        restamp_on_receipt: true,
        silent_peer_timeout: Some(SILENT_PEER_TIMEOUT_S),
    });
    let mut logic_node = if logic {
        let mut lbus = args.open(LOGIC_ID, stamp)?;
        let tracking = super::common::LcmTracking::new(lbus.subscribe(TRACKING)?, n);
        Some(LogicNode::new(
            ControlLogic::new(s.logic.clone(), s.path_poses()?)?,
            PoseFilter::new(cfg.object_filter.clone())?,
            Box::new(tracking),
            Box::new(lbus),
            s.path_error_limit,
        ))
    } else {
        None
    };
    let mut last_assignment: Option<AssignmentMsg> = None;
    // The loop runs when a new load-cell sample arrives (as a sensor's data-ready interrupt
    // would trigger it), so a sample is used within a millisecond rather than up to a whole
    // period later; without samples it ticks every TICK_TIMEOUT and the watchdogs see the gap.
    let poll = Duration::from_micros(500);
    let mut last_tick = clock.now();
    let mut k: u64 = 0;
    tracing::info!(robot = index, logic, "robot running");
    while !stop_requested() {
        let due = clock.now().saturating_since(last_tick);
        let ready = due >= MIN_TICK_GAP && node.hal_mut().sensors_ready();
        if !ready && due < TICK_TIMEOUT {
            std::thread::sleep(poll);
            continue;
        }
        let now = clock.now();
        last_tick = now;
        while let Some(env) = rx_assign.try_recv() {
            if let Message::Assignment(m) = env.msg
                && m.robot as usize == index
                && last_assignment.as_ref() != Some(&m)
            {
                match assignment_from(&set, &m) {
                    Ok(a) => node.ctrl.assign(a),
                    Err(e) => tracing::warn!(robot = index, error = %e, "assignment refused"),
                }
                last_assignment = Some(m);
            }
        }
        let rep = node.tick(now);
        if let Some(tr) = rep.transition {
            tracing::info!(robot = index, "{} → {}: {}", tr.from, tr.to, tr.reason);
        }
        if let Some(ev) = rep.standstill {
            tracing::warn!(robot = index, reason = ?ev.reason, "standstill");
        }
        if let Some(l) = logic_node.as_mut()
            && k % 10 == 5
            && let Some(reason) = l.tick(now)
        {
            tracing::warn!("control logic: {reason}");
        }
        k += 1;
    }
    node.hal_mut().stop().context("stopping the motors")?;
    tracing::info!(robot = index, "robot stopped");
    Ok(())
}
