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
use runtime::executor::{Executor, ThreadSleeper};
use runtime::nodes::io::AssignmentSink;
use runtime::nodes::organizer::{OrganizerNode, OrganizerNodeParts};
use runtime::plan::{Process, Role, TaskPlan};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Publishes assignments for one robot and remembers the last for re-sending.
struct LcmAssignmentSink {
    bus: SharedBus,
    robot: u32,
    channel: String,
    last: Arc<Mutex<Option<AssignmentMsg>>>,
}

impl LcmAssignmentSink {
    /// Sends `m` and keeps it for re-sending.
    fn send(&mut self, m: AssignmentMsg) -> Result<(), String> {
        *self.last.lock().unwrap_or_else(|p| p.into_inner()) = Some(m.clone());
        self.bus
            .publish(&self.channel, Message::Assignment(m))
            .map(|_| ())
            .map_err(|e| e.to_string())
    }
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
        self.send(AssignmentMsg {
            robot: self.robot,
            formation: digest,
            slot,
            positions: positions.to_vec(),
            f_max: f_max.to_vec(),
            waypoints: path.iter().map(|p| [p.x, p.y]).collect(),
            time_zero: 0.0,
            times: Vec::new(),
        })
    }

    fn assign_timed(
        &mut self,
        digest: u64,
        slot: usize,
        positions: &[f64],
        _columns: &[Vec3],
        f_max: &[f64],
        _target: ContactPoint,
        points: &[Vec2],
        times: &[f64],
        start: Time,
    ) -> Result<(), String> {
        if points.len() != times.len() {
            return Err(format!(
                "a timed trajectory of {} points and {} times",
                points.len(),
                times.len()
            ));
        }
        // The time zero on this process's clock, as the header's `sent_at`: the robot moves
        // both onto its own clock with one offset.
        self.send(AssignmentMsg {
            robot: self.robot,
            formation: digest,
            slot,
            positions: positions.to_vec(),
            f_max: f_max.to_vec(),
            waypoints: points.iter().map(|p| [p.x, p.y]).collect(),
            time_zero: start.as_secs_f64(),
            times: times.to_vec(),
        })
    }
}

/// The set-up's notes (team plans made, re-planned, failed) in the process's log, as the
/// in-process run puts them in the run log's `setup` events.
fn log_notes(index: usize, notes: Vec<runtime::nodes::organizer::SetupNote>) {
    for note in notes {
        tracing::info!(robot = index, "{note}");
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
        setup: s.setup.clone(),
    })?;
    // The view rule of the robot processes (their `SILENT_PEER_TIMEOUT_S`), on receipt stamps:
    // other processes have other clocks.
    node.set_peer_options(runtime::nodes::robot::PeerOptions {
        restamp_on_receipt: true,
        silent_peer_timeout: Some(runtime::team::MIN_PEER_TIMEOUT_S),
    });
    node.set_team_size_check(crate::team_size::team_size_check(&s)?);
    node.set_obstruction_path(
        s.logic_path()?,
        s.logic.lookahead_count as f64 * s.logic.lookahead_spacing,
    );
    let node = std::cell::RefCell::new(node);
    let resend = bus.clone();
    // This process's slice of the team's plan: the negotiation and the planning of organizer i,
    // both background tasks (no busy-wait before their deadlines).
    // The organizer's slice does not depend on the approach MPC's rate.
    let plan = TaskPlan::new(n, Duration::from_secs_f64(s.organizer_period), None);
    let mut exec = Executor::new(clock.now());
    for spec in plan.slice(Process::Organizer(index)) {
        let id = match spec.role {
            Role::Negotiation(_) => {
                exec.add_with_offset(spec.role.name(), spec.period, spec.offset, |now: Time| {
                    let mut node = node.borrow_mut();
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
                    log_notes(index, node.take_notes());
                })?
            }
            Role::Planning(_) => {
                let mut resend = resend.clone();
                let last = last.clone();
                let node = &node;
                exec.add_with_offset(
                    spec.role.name(),
                    spec.period,
                    spec.offset,
                    move |now: Time| {
                        let mut n = node.borrow_mut();
                        if let Err(e) = n.plan_tick(now) {
                            tracing::info!(robot = index, "organizer: {e}");
                        }
                        log_notes(index, n.take_notes());
                        drop(n);
                        let again = last.lock().unwrap_or_else(|p| p.into_inner()).clone();
                        if let Some(m) = again {
                            // A lost hand-over would leave the robot idle; the robot ignores repeats.
                            let _ =
                                resend.publish(&assignment_channel(index), Message::Assignment(m));
                        }
                    },
                )?
            }
            Role::Control(_) | Role::Approach(_) | Role::Logic(_) => continue,
        };
        exec.set_overrun_policy(id, spec.policy);
    }
    tracing::info!(robot = index, "organizer running");
    let end = exec.run_realtime(
        &clock,
        &mut ThreadSleeper {
            spin: Duration::ZERO,
        },
        |_| stop_requested(),
    );
    if !end.is_normal() {
        tracing::warn!(robot = index, ?end, "organizer plan ended");
    }
    super::common::warn_auth_failures("organizer", &resend.auth_failures());
    tracing::info!(robot = index, "organizer stopped");
    Ok(())
}
