//! One robot's onboard runtime, ticked at 100 Hz on any HAL: estimation → safety → mode machine
//! → (allocation QP + hybrid controller | approach | navigation) → wheel speeds.
//!
//! Inputs from the rest of the system (organization, control logic, teammates) arrive through
//! plain setters ([`RobotController::assign`], [`RobotController::set_wrench`],
//! [`RobotController::set_team_ready`]), so the controller knows nothing of buses or processes;
//! the binaries wire messages to them. The approach MPC runs as a task of its own, linked by
//! [`RobotController::approach_link`]. Nothing here allocates after construction.
//!
//! A tick runs four steps, each in a file of its own: it senses (`sense`: the HAL's tracking
//! frames and load-cell sample, the estimates), checks (`check`: safety), decides (`decide`: the
//! mode machine) and acts (`act`: the mode's motion, with Navigate's in `navigate`, the wheel
//! command, the status and the approach task's snapshot).

mod act;
mod check;
mod decide;
mod navigate;
mod sense;

use super::assignment::{Assignment, reached_by_sliding};
use super::config::{RobotConfig, RobotConfigError};
use super::mode::{Mode, ModeMachine, Transition};
use super::mpc_switch::{ApproachEvent, MpcUsage};
use super::targets::Targets;
use crate::allocation::config::force_scale;
use crate::allocation::{ActiveSetAllocator, MAX_ROBOTS};
use crate::approach::{ApproachLink, ControllerEnd, approach_link};
use crate::capacity::MAX_OBJECT_VERTICES;
use crate::hybrid::HybridController;
use estimation::{ContactDetector, ForceEstimator, Path, TrackingEstimator};
use geometry::{ContactPoint, Polygon, Pose2, Vec2, Vec3};
use hal::{RobotHal, Time};
use safety::{ExternalSource, LoopTiming, SafetyMonitor, StandstillEvent, StandstillReason};
use sense::Sensed;

/// Most tracking frames drained per tick (a backlog beyond this waits for the next tick).
const MAX_TRACKING_FRAMES_PER_TICK: usize = 8;
/// How much faster than the plan's time a lagging robot's reference advances: the plan is timed
/// at 0.2 m/s, the robot may drive 0.25 m/s.
const CATCH_UP_RATE: f64 = 1.25;
/// How much closer than its goal's distance to a standing teammate the guard lets a robot come
/// (tracking noise and the last millimetres of convergence), m.
const GOAL_GUARD_SLACK: f64 = 0.005;

/// What a robot reports about itself every tick (broadcast as its status).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotStatus {
    /// Robot id.
    pub id: u32,
    /// Time of the tick.
    pub stamp: Time,
    /// Current mode.
    pub mode: Mode,
    /// Formation the robot is working in (its current assignment), if any.
    pub formation_id: Option<u64>,
    /// Debounced contact state.
    pub in_contact: bool,
    /// Within tolerance of the contact pose along the edge and in heading.
    pub near_target: bool,
    /// Commanded contact force, N.
    pub f_des: f64,
    /// Measured (tared) contact force, N (0 before taring).
    pub f_meas: f64,
    /// 250 ms average of the measured force, N.
    pub f_avg: f64,
    /// Lateral offset along the edge from the desired contact point, m.
    pub lateral_error: f64,
    /// Heading error against the contact frame, rad.
    pub orientation_error: f64,
    /// Estimated own pose.
    pub pose: Option<Pose2>,
    /// The last allocation QP could not meet the softened wrench: the formation should change.
    pub allocation_infeasible: bool,
    /// The latched standstill, if any.
    pub standstill: Option<StandstillReason>,
    /// Whether the approach MPC or the fallback law drives in Navigate, and how often each did.
    pub mpc: MpcUsage,
}

/// What one tick did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickReport {
    /// A mode change, if any.
    pub transition: Option<Transition>,
    /// A standstill newly latched this tick.
    pub standstill: Option<StandstillEvent>,
    /// A change between the approach MPC, the fallback law and the cautious approach.
    pub approach: Option<ApproachEvent>,
}

/// One robot's onboard runtime.
pub struct RobotController {
    id: u32,
    cfg: RobotConfig,
    offset: f64,
    modes: ModeMachine,
    force: ForceEstimator,
    contact: ContactDetector,
    tracking: TrackingEstimator,
    safety: SafetyMonitor,
    hybrid: HybridController,
    allocator: ActiveSetAllocator,
    forces: [f64; MAX_ROBOTS],
    /// The question `forces` answers, asked again by nine ticks in ten.
    last_allocation: super::last_allocation::LastAllocation,
    current: Option<Assignment>,
    pending: Option<Assignment>,
    waypoint: usize,
    wrench: Option<(Vec3, Time)>,
    /// The upper bound of the object's sliding force the control logic identified, N.
    object_friction: Option<f64>,
    /// The share of the allocation's setpoint the allocator has
    /// ([`crate::allocation::config::force_scale`]).
    force_scale: f64,
    team_ready: bool,
    /// Told to hold still (wheels stopped, no latch) by the team's view: see [`Self::set_hold`].
    held: bool,
    loop_timing: Option<LoopTiming>,
    object_shape_s: Vec<Vec2>,
    object_points_w: Vec<Vec2>,
    /// The object's path: safety watches the distance of the object's estimated centre of mass
    /// to it.
    path: Path,
    mode_since: Time,
    standing: [Vec2; MAX_ROBOTS],
    n_standing: usize,
    navigating: [Vec2; MAX_ROBOTS],
    n_navigating: usize,
    /// How far along a timed trajectory the robot's reference is, s from the schedule's start
    /// (behind the plan's own time while the robot lags).
    plan_clock: f64,
    first_tick: Option<Time>,
    last_tick: Option<Time>,
    read_error: bool,
    status: RobotStatus,
    /// The controller's end of the link to the approach task, if one is linked.
    approach: Option<ControllerEnd>,
    /// Numbers the paths the robot drives (see `ApproachSnapshot::generation`).
    generation: u64,
    /// How Navigate was driven.
    mpc_usage: MpcUsage,
    /// World velocity and angular velocity commanded this tick (zero outside Navigate).
    commanded_w: (Vec2, f64),
    /// Path length left to the pre-contact pose as of the latest Navigate tick, m.
    remaining_m: f64,
    /// Fresh MPC commands in a row, and the stamp of the latest counted.
    fresh_streak: u32,
    last_command_stamp: Option<Time>,
    /// The MPC drove on this path and was dropped: it takes [`REENGAGE_COMMANDS`](super::mpc_switch::REENGAGE_COMMANDS) fresh
    /// commands to drive again.
    mpc_dropped: bool,
    /// The generation of the path on which the path left was once within the hand-over
    /// distance.
    handed_over: Option<u64>,
}

impl std::fmt::Debug for RobotController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotController")
            .field("id", &self.id)
            .field("mode", &self.modes.mode())
            .finish_non_exhaustive()
    }
}

impl RobotController {
    /// A controller for robot `id` pushing an object of footprint `object` (object frame S)
    /// along `path`. `offset` is the distance from an edge to the robot centre when the sensor
    /// touches it (robot radius + sensor length), m. Safety stops the robot when the object's
    /// centre of mass, as this robot tracks it, is farther than
    /// `cfg.safety.path_error_limit_m` from `path`.
    pub fn new(
        id: u32,
        cfg: RobotConfig,
        object: &Polygon,
        offset: f64,
        path: Path,
    ) -> Result<Self, RobotConfigError> {
        let e = |x: &dyn std::fmt::Display| RobotConfigError(x.to_string());
        cfg.modes.validate()?;
        cfg.validate_approach()?;
        // Holding must come before the latch, or a dropout is never waited out.
        if cfg.modes.tracking_hold_s >= cfg.safety.tracking_max_age_s {
            return Err(RobotConfigError(format!(
                "modes.tracking_hold_s = {} must be below safety.tracking_max_age_s = {}",
                cfg.modes.tracking_hold_s, cfg.safety.tracking_max_age_s
            )));
        }
        if !(offset.is_finite() && offset > 0.0) {
            return Err(RobotConfigError(format!(
                "offset {offset} m must be finite and > 0"
            )));
        }
        if object.len() > MAX_OBJECT_VERTICES {
            return Err(RobotConfigError(format!(
                "object has {} vertices, at most {MAX_OBJECT_VERTICES} are supported",
                object.len()
            )));
        }
        let force = ForceEstimator::new(cfg.force_filter.clone()).map_err(|x| e(&x))?;
        let contact = ContactDetector::new(cfg.contact.clone()).map_err(|x| e(&x))?;
        let tracking = TrackingEstimator::new(cfg.robot_filter.clone(), cfg.object_filter.clone())
            .map_err(|x| e(&x))?;
        let safety = SafetyMonitor::new(cfg.safety.clone()).map_err(|x| e(&x))?;
        let hybrid =
            HybridController::new(cfg.hybrid.clone(), cfg.mecanum.clone()).map_err(|x| e(&x))?;
        let allocator = ActiveSetAllocator::new(cfg.allocation.clone()).map_err(|x| e(&x))?;
        let object_shape_s = object.vertices().to_vec();
        let object_points_w = Vec::with_capacity(object_shape_s.len());
        Ok(Self {
            id,
            offset,
            modes: ModeMachine::new(),
            force,
            contact,
            tracking,
            safety,
            hybrid,
            allocator,
            forces: [0.0; MAX_ROBOTS],
            last_allocation: Default::default(),
            current: None,
            pending: None,
            waypoint: 0,
            wrench: None,
            object_friction: None,
            force_scale: 1.0,
            team_ready: false,
            held: false,
            loop_timing: None,
            object_shape_s,
            object_points_w,
            path,
            mode_since: Time::ZERO,
            standing: [Vec2::zeros(); MAX_ROBOTS],
            n_standing: 0,
            navigating: [Vec2::zeros(); MAX_ROBOTS],
            n_navigating: 0,
            plan_clock: 0.0,
            first_tick: None,
            last_tick: None,
            read_error: false,
            status: RobotStatus {
                id,
                stamp: Time::ZERO,
                mode: Mode::Idle,
                formation_id: None,
                in_contact: false,
                near_target: false,
                f_des: 0.0,
                f_meas: 0.0,
                f_avg: 0.0,
                lateral_error: 0.0,
                orientation_error: 0.0,
                pose: None,
                allocation_infeasible: false,
                standstill: None,
                mpc: MpcUsage::default(),
            },
            approach: None,
            generation: 0,
            mpc_usage: MpcUsage::default(),
            commanded_w: (Vec2::zeros(), 0.0),
            remaining_m: f64::INFINITY,
            fresh_streak: 0,
            last_command_stamp: None,
            mpc_dropped: false,
            handed_over: None,
            cfg,
        })
    }

    /// Robot id.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// Current mode.
    pub fn mode(&self) -> Mode {
        self.modes.mode()
    }

    /// Links a new approach task (`ApproachTask::new(&cfg.approach, link)`), replacing any
    /// earlier one (whose commands are no longer read). Allocates the link: call it at set-up,
    /// not in the loop. The controller publishes a snapshot every tick and, in Navigate, drives
    /// with the task's latest command while it is fresh.
    pub fn approach_link(&mut self) -> ApproachLink {
        let (controller_end, task_end) = approach_link();
        self.approach = Some(controller_end);
        task_end
    }

    /// The status after the latest tick.
    pub fn status(&self) -> &RobotStatus {
        &self.status
    }

    /// The assignment the robot acts on.
    pub fn assignment(&self) -> Option<&Assignment> {
        self.current.as_ref()
    }

    /// Hands the robot its slot in a formation. While it is on the object (Approach, Contact,
    /// Push) a different position waits until the robot has backed off (Reorganize); the same
    /// position only updates the formation's grasp map.
    pub fn assign(&mut self, a: Assignment) {
        let slides = self.slides_to(&a.target);
        let on_object = self.on_object();
        match &mut self.current {
            Some(cur) if on_object => {
                if slides {
                    *cur = a;
                    self.pending = None;
                } else {
                    self.pending = Some(a);
                }
            }
            Some(cur) if self.modes.mode() == Mode::Reorganize => {
                // Still backing off from the old place: the newest assignment waits.
                let _ = cur;
                self.pending = Some(a);
            }
            _ => {
                // A new path (a re-plan around a blocking teammate) starts from its beginning.
                let retarget = self.current.is_none_or(|c| {
                    (c.target.robot_center - a.target.robot_center).norm() >= 1e-3
                        || c.waypoints[..c.n_waypoints] != a.waypoints[..a.n_waypoints]
                        || c.schedule != a.schedule
                });
                self.current = Some(a);
                self.pending = None;
                if retarget {
                    self.start_path();
                }
            }
        }
    }

    /// The robot is on the object (approaching, waiting in contact or pushing).
    fn on_object(&self) -> bool {
        matches!(
            self.modes.mode(),
            Mode::Approach | Mode::Contact | Mode::Push
        )
    }

    /// Whether [`assign`](Self::assign)ing `target` would be taken by sliding along the edge the
    /// robot is on (no release, no path needed): a new place on the same edge within reach of
    /// the lateral position loop. Anything else needs a release and a detour.
    pub fn slides_to(&self, target: &ContactPoint) -> bool {
        self.on_object()
            && self.current.as_ref().is_some_and(|cur| {
                reached_by_sliding(&cur.target, target, self.cfg.modes.slide_tolerance)
            })
    }

    /// The desired wrench in the object frame S from the control logic, received at `stamp`.
    pub fn set_wrench(&mut self, f_d_s: Vec3, stamp: Time) {
        if f_d_s.iter().all(|v| v.is_finite()) {
            self.wrench = Some((f_d_s, stamp));
        }
    }

    /// How heavy the object may be, as the control logic identifies it: the upper bound of its
    /// sliding force, N (`ControlLogic::identified_friction`). The allocation's setpoint and the
    /// preload are scaled to it for an object lighter than `allocation.nominal_load_n`
    /// ([`crate::allocation::config::force_scale`]). A non-finite or negative value is ignored.
    pub fn set_object_friction(&mut self, friction_n: f64) {
        if friction_n.is_finite() && friction_n >= 0.0 {
            self.object_friction = Some(friction_n);
        }
    }

    /// The least force the robot holds on the object (in Contact, and as the floor of its
    /// allocated force in Push), N: the preload, scaled to the object's identified friction,
    /// but never below the smallest force the contact test sees — a robot must stay on the
    /// object it holds.
    pub fn preload(&self) -> f64 {
        let preload = self.cfg.modes.preload;
        let scaled =
            preload * force_scale(self.cfg.allocation.nominal_load_n, self.object_friction);
        preload.min(scaled.max(self.contact.smallest_detected()))
    }

    /// The latest desired wrench from the control logic and when it was received.
    pub fn wrench(&self) -> Option<(Vec3, Time)> {
        self.wrench
    }

    /// Whether every robot of the formation is in contact near its target.
    pub fn set_team_ready(&mut self, ready: bool) {
        self.team_ready = ready;
    }

    /// Holds the robot still (wheels stopped, mode kept, nothing latched) while `hold` is true:
    /// the team's view has no quorum on this robot's side of the network (runtime's view rule),
    /// so it must not act on a team it cannot hear; it goes on where it was once it can.
    pub fn set_hold(&mut self, hold: bool) {
        self.held = hold;
    }

    /// Positions of teammates standing still (on the object, waiting, stopped), world frame: a
    /// navigating robot does not drive into them (it slides round them).
    pub fn set_standing_teammates(&mut self, positions: &[Vec2]) {
        let n = positions.len().min(MAX_ROBOTS);
        self.standing[..n].copy_from_slice(&positions[..n]);
        self.n_standing = n;
    }

    /// Positions of teammates navigating, world frame (as their statuses last said): a
    /// navigating robot gives way to them as to standing ones (the same barrier), since a
    /// robot off its planned trajectory is not where the team plan has it. The approach MPC's
    /// boxes keep clear of standing teammates only.
    pub fn set_navigating_teammates(&mut self, positions: &[Vec2]) {
        let n = positions.len().min(MAX_ROBOTS);
        self.navigating[..n].copy_from_slice(&positions[..n]);
        self.n_navigating = n;
    }

    /// Loop timing from the executor, watched by safety.
    pub fn set_loop_timing(&mut self, timing: LoopTiming) {
        self.loop_timing = Some(timing);
    }

    /// A standstill requested from outside (operator, peer, logic).
    pub fn request_standstill(&mut self, source: ExternalSource, at: Time) {
        self.safety.request(source, at);
    }

    /// Latches a standstill for `reason`, decided outside this robot's own checks (the team
    /// judged that too few robots are left, say).
    pub fn trip_standstill(&mut self, reason: safety::StandstillReason, at: Time) {
        self.safety.trip(reason, at);
    }

    /// Clears a latched standstill (explicit operator action); the robot restarts from Idle and
    /// keeps its assignment.
    pub fn clear_standstill(&mut self) -> Option<Transition> {
        self.safety.clear();
        self.hybrid.reset();
        self.modes.clear_standstill()
    }

    /// One control tick: sense, check, decide, act.
    pub fn tick<H: RobotHal + ?Sized>(&mut self, hal: &mut H) -> TickReport {
        let clock = self.clock(hal.now());
        let sensed = self.sense(hal, &clock);
        // Safety's check returns the latched event on every tick while latched; the report
        // names a standstill only on the tick it latches.
        let was_latched = self.safety.is_latched();
        let mut report = TickReport {
            standstill: self.check(&clock, &sensed).filter(|_| !was_latched),
            ..TickReport::default()
        };
        let decided = self.decide(&clock, &sensed, &mut report);
        self.act(hal, &clock, &sensed, &decided, &mut report);
        if !was_latched {
            // Latched after the check by a tracking or motor error.
            report.standstill = self.safety.event();
        }
        report
    }

    /// The targets of the current assignment as the robot and the object are estimated now.
    fn targets(&self, sensed: &Sensed) -> Option<Targets> {
        match (&self.current, &sensed.robot, &sensed.object) {
            (Some(a), Some(r), Some(o)) => {
                Some(Targets::new(&a.target, self.cfg.modes.standoff, r, o))
            }
            _ => None,
        }
    }

    fn on_transition(&mut self, tr: Transition) {
        match tr.to {
            Mode::Push | Mode::Contact | Mode::Idle => self.hybrid.reset(),
            Mode::Navigate => {
                if tr.from == Mode::Reorganize
                    && let Some(p) = self.pending.take()
                {
                    self.current = Some(p);
                }
                self.start_path();
            }
            _ => {}
        }
    }

    /// A new path to drive (entering Navigate, or a re-plan while navigating): its own
    /// generation, its plan clock from zero, and the approach MPC not yet engaged on it — its
    /// first command for the new path comes with the task's next run, which is no failure of
    /// the MPC (so neither a hand-back event nor the re-engagement hysteresis).
    fn start_path(&mut self) {
        self.waypoint = 0;
        self.plan_clock = 0.0;
        self.generation += 1;
        self.remaining_m = f64::INFINITY;
        self.fresh_streak = 0;
        self.mpc_dropped = false;
        self.mpc_usage.driving = false;
        self.mpc_usage.stretch_m = 0.0;
        self.mpc_usage.stretch_s = 0.0;
        self.mpc_usage.navigated_m = 0.0;
    }
}
