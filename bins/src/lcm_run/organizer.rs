//! The organizer process of one robot: the in-process organizer node on LCM, tracking from the
//! `TRACKING` channel, its hand-over sent to the robot process as an `assignment` message (and
//! re-sent every plan period, so one lost packet does not leave the robot without it).

use super::common::{
    LcmTracking, ProcessArgs, SharedBus, TRACKING, assignment_channel, install_stop_handler,
    organizer_id, stop_requested,
};
use anyhow::Result;
use comms::{AssignmentMsg, Bus, Message};
use geometry::{ContactPoint, Vec2, Vec3};
use hal::{Clock, MonotonicClock, Time};
use runtime::executor::{Sleeper, ThreadSleeper};
use runtime::nodes::io::AssignmentSink;
use runtime::nodes::organizer::{OrganizerNode, OrganizerNodeParts};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Publishes assignments for one robot and remembers the last for re-sending.
struct LcmAssignmentSink {
    bus: SharedBus,
    robot: u32,
    channel: String,
    last: Arc<Mutex<Option<AssignmentMsg>>>,
}

impl AssignmentSink for LcmAssignmentSink {
    fn assign(
        &mut self,
        digest: u64,
        slot: usize,
        positions: &[f64],
        _columns: &[Vec3],
        f_max: &[f64],
        _target: ContactPoint,
        path: &[Vec2],
    ) -> Result<(), String> {
        let m = AssignmentMsg {
            robot: self.robot,
            formation: digest,
            slot,
            positions: positions.to_vec(),
            f_max: f_max.to_vec(),
            waypoints: path.iter().map(|p| [p.x, p.y]).collect(),
        };
        *self.last.lock().unwrap_or_else(|p| p.into_inner()) = Some(m.clone());
        self.bus
            .publish(&self.channel, Message::Assignment(m))
            .map(|_| ())
            .map_err(|e| e.to_string())
    }
}

/// Runs organizer `index` until SIGINT/SIGTERM.
pub fn run_organizer(args: &ProcessArgs, index: usize) -> Result<()> {
    install_stop_handler();
    let s = args.scenario()?;
    let seed = args.seed.unwrap_or(s.seed);
    let n = s.robots.count;
    anyhow::ensure!(
        index < n,
        "organizer index {index} but the scenario has {n} robots"
    );
    let clock = MonotonicClock::new();
    let mut lcm = args.open(organizer_id(index), move || clock.now().as_secs_f64())?;
    let tracking = LcmTracking::new(lcm.subscribe(TRACKING)?, n);
    let bus = SharedBus(Arc::new(Mutex::new(lcm)));
    let last = Arc::new(Mutex::new(None));
    let sink = LcmAssignmentSink {
        bus: bus.clone(),
        robot: index as u32,
        channel: assignment_channel(index),
        last: last.clone(),
    };
    let plug_in = s.build_organizer(args.organizer, index as u32, seed)?;
    let object = s.object()?;
    let mut node = OrganizerNode::new(OrganizerNodeParts {
        index,
        n,
        organizer: plug_in,
        negotiation: s.negotiation.clone(),
        bus: Box::new(bus.clone()),
        set: s.feasible_set()?,
        shape: object.shape.clone(),
        tracking: Box::new(tracking),
        robot: Box::new(sink),
        nav: s.nav_config(),
        f_max: s.robots.max_force,
        params: s.formation_params(),
        min_hold: s.formation_min_hold,
        robot_modes: s.robot.modes.clone(),
    })?;
    let comm_period = Duration::from_millis(10);
    let plan_period = Duration::from_secs_f64(s.organizer_period);
    let mut next_comm = clock.now();
    let mut next_plan = Time::ZERO
        .saturating_add(plan_period.mul_f64(index as f64 / n as f64) + Duration::from_millis(200));
    let mut resend = bus.clone();
    tracing::info!(robot = index, "organizer running");
    while !stop_requested() {
        // A background process: no busy-wait before its deadlines.
        ThreadSleeper {
            spin: Duration::ZERO,
        }
        .sleep_until(&clock, next_comm.min(next_plan));
        let now = clock.now();
        if now >= next_comm {
            if let Some(a) = node.comm_tick(now) {
                tracing::info!(
                    robot = index,
                    digest = format!("{:016x}", a.digest),
                    slot = a.slot,
                    positions = ?a.positions,
                    nav_error = ?a.nav_error,
                    "formation adopted"
                );
            }
            next_comm = next_comm.saturating_add(comm_period).max(now);
        }
        if now >= next_plan {
            if let Err(e) = node.plan_tick(now) {
                tracing::info!(robot = index, "organizer: {e}");
            }
            let again = last.lock().unwrap_or_else(|p| p.into_inner()).clone();
            if let Some(m) = again {
                // A lost hand-over would leave the robot idle; the robot ignores repeats.
                let _ = resend.publish(&assignment_channel(index), Message::Assignment(m));
            }
            next_plan = next_plan.saturating_add(plan_period).max(now);
        }
    }
    super::common::warn_auth_failures("organizer", &resend.auth_failures());
    tracing::info!(robot = index, "organizer stopped");
    Ok(())
}
