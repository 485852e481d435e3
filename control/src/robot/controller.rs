//! One robot's onboard runtime, ticked at 100 Hz on any HAL: estimation → safety → mode machine
//! → (allocation QP + hybrid controller | approach | navigation) → wheel speeds.
//!
//! Inputs from the rest of the system (organization, control logic, teammates) arrive through
//! plain setters ([`RobotController::assign`], [`RobotController::set_wrench`],
//! [`RobotController::set_team_ready`]), so the controller knows nothing of buses or processes;
//! the binaries wire messages to them. The approach MPC runs as a task of its own, linked by
//! [`RobotController::approach_link`]. Nothing here allocates after construction.

use super::assignment::{Assignment, closest_time, reached_by_sliding, sample_trajectory};
use super::config::{RobotConfig, RobotConfigError};
use super::mode::{Mode, ModeInputs, ModeMachine, Transition, TransitionReason};
use super::mpc_switch::{ApproachEvent, MpcUsage, REENGAGE_COMMANDS, Unusable, usable_command};
use crate::allocation::config::force_scale;
use crate::allocation::{
    ActiveSetAllocator, AllocationProblem, AllocationStatus, MAX_ROBOTS, allocate_within_reach,
};
use crate::approach::{
    ApproachLink, ApproachSnapshot, ControllerEnd, MAX_APPROACH_POINTS, approach_link,
};
use crate::hybrid::{HybridController, HybridInput, contact_frame_w};
use crate::kinematics::Twist;
use estimation::{
    ContactDetector, ForceEstimator, ForceUpdate, Path, PoseEstimate, TrackingEstimator,
};
use geometry::{ContactPoint, Polygon, Pose2, Vec2, Vec3, wrap_angle};
use hal::{RobotHal, Time};
use safety::{
    ExternalSource, LoadCellHealth, LoopTiming, SafetyInputs, SafetyMonitor, Stamp,
    StandstillEvent, StandstillReason,
};

/// Most tracking frames drained per tick (a backlog beyond this waits for the next tick).
const MAX_TRACKING_FRAMES_PER_TICK: usize = 8;
/// Most object vertices watched by the workspace check.
const MAX_OBJECT_VERTICES: usize = 64;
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

/// Targets of the current assignment in the world frame, recomputed every tick from the object
/// estimate.
#[derive(Debug, Clone, Copy)]
struct Targets {
    contact_w: Pose2,
    pre_contact_w: Vec2,
    /// Robot centre in the contact frame.
    rel: Vec2,
    heading_error: f64,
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
    /// The MPC drove on this path and was dropped: it takes [`REENGAGE_COMMANDS`] fresh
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

    /// One control tick.
    pub fn tick<H: RobotHal + ?Sized>(&mut self, hal: &mut H) -> TickReport {
        let now = hal.now();
        let first = *self.first_tick.get_or_insert(now);
        let dt = self
            .last_tick
            .map(|t| now.secs_since(t))
            .filter(|d| *d > 0.0)
            .unwrap_or(0.01)
            .min(0.1);
        self.last_tick = Some(now);
        let in_grace = now.secs_since(first) < self.cfg.modes.startup_grace;

        // Sensors.
        let mut tracking_error = false;
        for _ in 0..MAX_TRACKING_FRAMES_PER_TICK {
            match hal.poll() {
                Ok(Some(s)) => {
                    self.tracking.ingest(&s);
                }
                Ok(None) => break,
                Err(_) => {
                    tracking_error = true;
                    break;
                }
            }
        }
        match hal.read() {
            Ok(sample) => {
                self.read_error = false;
                if let ForceUpdate::Estimate(e) = self.force.update(&sample) {
                    if let Some(noise) = self.force.tare_noise_std() {
                        self.contact.set_measured_noise(noise);
                    }
                    self.contact.set_held_force(self.preload());
                    self.contact.update_with_average(e.tared_n, e.filtered_n);
                }
            }
            // NotReady is "no conversion yet, try next tick" (HalError::is_transient), not a
            // fault; a cell that stays silent trips the staleness watch instead.
            Err(e) => self.read_error = !e.is_transient(),
        }
        let estimate = self.force.last_estimate();
        let f_meas = estimate.map_or(0.0, |e| e.tared_n);
        let robot = self.tracking.robot(now);
        let object = self.tracking.object(now);

        // Safety.
        let mode = self.modes.mode();
        if let Some(o) = &object {
            self.object_points_w.clear();
            for v in &self.object_shape_s {
                self.object_points_w.push(o.pose.transform_point(*v));
            }
        }
        let watch_tracking = !in_grace;
        let inputs = SafetyInputs {
            now,
            robot_tracking: if watch_tracking {
                Stamp::watched(self.tracking.robot_measured_at())
            } else {
                Stamp::Off
            },
            object_tracking: if watch_tracking {
                Stamp::watched(self.tracking.object_measured_at())
            } else {
                Stamp::Off
            },
            wrench: if mode == Mode::Push {
                Stamp::watched(self.wrench.map(|w| w.1))
            } else {
                Stamp::Off
            },
            loop_timing: self.loop_timing,
            load_cell: (self.force.is_tared() || !in_grace).then(|| LoadCellHealth {
                last_usable: Stamp::watched(self.force.last_usable_stamp()),
                consecutive_rejections: self.force.consecutive_rejections(),
                read_error: self.read_error,
                unchanged_for: self.force.unchanged_for(),
            }),
            force_n: estimate.map(|e| e.tared_n),
            robot_position: robot.map(|r| r.pose.position()),
            object_points: if object.is_some() {
                &self.object_points_w
            } else {
                &[]
            },
            // Allocation-free: one pass over the path's segments.
            path_error_m: object
                .as_ref()
                .map(|o| self.path.distance_to_point(o.pose.position())),
        };
        // `check` returns the latched event on every tick while latched; the report names it
        // only on the tick it latches (see the end of the tick for the other sources).
        let was_latched = self.safety.is_latched();
        let mut report = TickReport {
            standstill: self.safety.check(&inputs).filter(|_| !was_latched),
            transition: None,
            approach: None,
        };
        if tracking_error && !in_grace {
            self.safety.request(ExternalSource::Comms, now);
        }

        // Mode.
        let targets = match (&self.current, &robot, &object) {
            (Some(a), Some(r), Some(o)) => Some(self.targets(a, r, o)),
            _ => None,
        };
        let in_contact = self.contact.in_contact();
        let mut mi = ModeInputs {
            has_assignment: self.current.is_some(),
            assignment_changed: self.pending.is_some(),
            in_contact,
            team_ready: self.team_ready,
            standstill: self.safety.event().map(|e| e.reason),
            ..Default::default()
        };
        if let (Some(t), Some(r)) = (&targets, &robot) {
            let final_leg = self.current.is_some_and(|a| self.waypoint >= a.n_waypoints);
            mi.at_pre_contact = final_leg
                && (t.pre_contact_w - r.pose.position()).norm()
                    < self.cfg.modes.pre_contact_tolerance
                && t.heading_error.abs() < self.cfg.modes.pre_contact_heading_tolerance;
            mi.near_target = t.rel.y.abs() < self.cfg.modes.near_target_lateral
                && t.heading_error.abs() < self.cfg.modes.near_target_heading;
            // Backed off far enough — or for long enough: a robot blocked from behind must not
            // wait forever; its path is planned from outside the object anyway.
            mi.backed_off = -t.rel.x - self.offset >= 0.8 * self.cfg.modes.standoff
                || (mode == Mode::Reorganize
                    && now.secs_since(self.mode_since) > self.cfg.modes.backoff_timeout);
        }
        report.transition = self.modes.step(&mi);
        if let Some(tr) = report.transition {
            self.mode_since = now;
            self.on_transition(tr);
            if tr.reason == TransitionReason::PreContactReached
                && let (Some(t), Some(r)) = (&targets, &robot)
            {
                report.approach = Some(ApproachEvent::SwitchedToCautious {
                    distance: (t.pre_contact_w - r.pose.position()).norm(),
                    heading: t.heading_error,
                    mpc_distance: self.mpc_usage.stretch_m,
                    mpc_time: self.mpc_usage.stretch_s,
                    navigated: self.mpc_usage.navigated_m,
                });
            }
        }

        // Act.
        let mode = self.modes.mode();
        let targets = match (&self.current, &robot, &object) {
            (Some(a), Some(r), Some(o)) => Some(self.targets(a, r, o)),
            _ => None,
        };
        let mut f_des = 0.0;
        let mut infeasible = false;
        let was_driving = self.mpc_usage.driving;
        self.mpc_usage.driving = false;
        self.commanded_w = (Vec2::zeros(), 0.0);
        let wheels = match (mode, &targets, &robot, &object) {
            (Mode::Navigate, Some(t), Some(r), Some(o)) => {
                let (wheels, event) = self.navigate(t, r, o, now, dt, was_driving);
                report.approach = report.approach.or(event);
                Some(wheels)
            }
            (Mode::Approach, Some(t), Some(r), Some(o)) => {
                // Caution is for the last `approach_caution` before the expected contact: what
                // lies before it (a robot handed over short of the pre-contact pose, up to
                // `pre_contact_tolerance` — an approach MPC arriving from behind stops about
                // there) is closed as the final leg of Navigate would, then the robot creeps.
                let m = &self.cfg.modes;
                let contact_x = t.contact_w.inverse_transform_point(t.pre_contact_w).x + m.standoff;
                let excess = contact_x - t.rel.x - m.approach_caution;
                let speed = (m.approach_speed + m.navigate_gain * excess.max(0.0))
                    .min(m.navigate_max_speed);
                Some(self.along_normal(t, r, o, speed))
            }
            (Mode::Reorganize, Some(t), Some(r), Some(o)) => {
                Some(self.along_normal(t, r, o, -self.cfg.modes.backoff_speed))
            }
            // The sensor reads free although contact is not (yet) judged lost — the judgement
            // waits for the moving average and a hold time, so that a bounce does not drop the
            // team out of Push. Meanwhile the robot closes the gap as in Approach, at the
            // approach speed, instead of letting the force loop wind up and hit the object fast.
            (Mode::Contact | Mode::Push, Some(t), Some(r), Some(o))
                if f_meas < self.contact.off_threshold() =>
            {
                self.hybrid.reset();
                Some(self.along_normal(t, r, o, self.cfg.modes.approach_speed))
            }
            (Mode::Contact | Mode::Push, Some(t), Some(r), Some(o)) => {
                let preload = self.preload();
                f_des = preload;
                let mut follow = 0.0;
                if mode == Mode::Push {
                    let (f, status) = self.allocate();
                    infeasible = status == AllocationStatus::Infeasible;
                    f_des = f.max(preload);
                    // The team's preloads alone may slide a light object; then its motion is
                    // partly theirs, and a robot held at its preload that followed it would keep
                    // it going. Such a robot follows only what its allocated force adds.
                    let team = self.current.map_or(1, |a| a.n) as f64;
                    let preloads_slide_it =
                        self.object_friction.is_some_and(|fr| team * preload >= fr);
                    follow = if preloads_slide_it {
                        ((f - preload) / preload).clamp(0.0, 1.0)
                    } else {
                        1.0
                    };
                }
                // Waiting in Contact, every robot holds only the preload, which stays inside the
                // object's friction limit: the object is at rest by construction, and its tracked
                // velocity is noise (several mm/s at the contact point) that, fed forward, pushes
                // the robot in and out of the stiff sensor. Only a pushed object's motion is fed
                // forward.
                let (v_obj, w_obj) = if mode == Mode::Push {
                    (o.velocity.linear(), o.velocity.omega)
                } else {
                    (Vec2::zeros(), 0.0)
                };
                let inp = HybridInput {
                    contact_w: t.contact_w,
                    robot_w: r.pose,
                    object_w: o.pose,
                    object_velocity_w: v_obj,
                    object_omega: w_obj,
                    chase: follow,
                    f_meas,
                    f_des,
                    dt,
                };
                self.hybrid.step(&inp).ok().map(|out| out.wheel_speeds)
            }
            _ => None,
        };
        // Blind for longer than the hold time: stand still and wait for the tracking to come
        // back (safety latches only at its own, longer limit).
        let hold_s = self.cfg.modes.tracking_hold_s;
        let blind = !in_grace
            && [
                self.tracking.robot_measured_at(),
                self.tracking.object_measured_at(),
            ]
            .iter()
            .any(|t| t.is_some_and(|t| now.secs_since(t) > hold_s));
        let wheels = if blind || self.held { None } else { wheels };
        let command = match wheels {
            Some(w) if mode != Mode::Standstill && mode != Mode::Idle => hal.set_wheel_speeds(w),
            _ => hal.stop(),
        };
        if command.is_err() {
            self.safety.request(ExternalSource::Motors, now);
        }

        self.status = RobotStatus {
            id: self.id,
            stamp: now,
            mode,
            formation_id: self.current.map(|a| a.formation_id),
            in_contact,
            near_target: mi.near_target,
            f_des: if mode.is_in_contact_mode() {
                f_des
            } else {
                0.0
            },
            f_meas,
            f_avg: estimate.map_or(0.0, |e| e.filtered_n),
            lateral_error: targets.map_or(0.0, |t| t.rel.y),
            orientation_error: targets.map_or(0.0, |t| t.heading_error),
            pose: robot.map(|r| r.pose),
            allocation_infeasible: infeasible,
            standstill: self.safety.event().map(|e| e.reason),
            mpc: self.mpc_usage,
        };
        self.publish_snapshot(now, mode, targets.as_ref(), robot.as_ref(), object.as_ref());
        if !was_latched {
            // Latched after the check by a tracking or motor error.
            report.standstill = self.safety.event();
        }
        report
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

    /// The velocity that tracks a timed trajectory (world frame), and whether it is done (its
    /// time is over and the robot is at its end). The reference runs on the robot's plan clock,
    /// which follows the plan's time but never runs more than `waypoint_tolerance` ahead of the
    /// robot — the corner a robot heading for its reference cuts, which the planner's object
    /// margin allows for (a 5 cm lead cut rect-square's corners into the sensor's reach)
    /// (a robot that backed off from the object first, or was held up, catches up at
    /// [`CATCH_UP_RATE`] instead of cutting straight for a reference far ahead — round the
    /// object's corner).
    fn track_schedule(&mut self, a: &Assignment, p: Vec2, now: Time, dt: f64) -> (Vec2, bool) {
        let m = &self.cfg.modes;
        let (Some(schedule), Some(times)) = (a.schedule, a.times()) else {
            return (Vec2::zeros(), true);
        };
        let points = a.waypoints();
        let plan_time = now.secs_since(schedule.start);
        // A robot ahead of its reference (it backed off from the object before it could
        // follow) takes it up where it is, or the reference would pull it back.
        let old = self.plan_clock.min(plan_time);
        let old = closest_time(points, times, p, old, plan_time).max(old);
        let next = (old + dt * CATCH_UP_RATE).min(plan_time).max(old);
        let distance_at = |t: f64| (sample_trajectory(points, times, t).0 - p).norm();
        let (d_next, d_old) = (distance_at(next), distance_at(old));
        self.plan_clock = if d_next <= m.waypoint_tolerance || d_next <= d_old {
            next
        } else {
            old
        };
        let rate = (self.plan_clock - old) / dt.max(1e-9);
        let (p_ref, v_ref) = sample_trajectory(points, times, self.plan_clock);
        let end = times.last().copied().unwrap_or(0.0);
        let goal = points.last().copied().unwrap_or(p);
        if self.plan_clock >= end && (goal - p).norm() < m.waypoint_tolerance {
            return (Vec2::zeros(), true);
        }
        // The segment the reference is on, for the approach task's view of the path ahead.
        self.waypoint = times
            .partition_point(|t| *t <= self.plan_clock)
            .min(a.n_waypoints.saturating_sub(1));
        // The path follower's cross-track gain: the robot stays in the corridor planned.
        let v = v_ref * rate + (p_ref - p) * (2.0 * m.navigate_gain);
        let n = v.norm();
        let v = if n > m.navigate_max_speed {
            v * (m.navigate_max_speed / n)
        } else {
            v
        };
        (v, false)
    }

    fn targets(&self, a: &Assignment, r: &PoseEstimate, o: &PoseEstimate) -> Targets {
        let contact_w = contact_frame_w(&o.pose, a.target.contact, a.target.normal);
        let normal_w = o.pose.rotate(a.target.normal);
        let robot_w = o.pose.transform_point(a.target.robot_center);
        let pre_contact_w = robot_w - normal_w * self.cfg.modes.standoff;
        Targets {
            contact_w,
            pre_contact_w,
            rel: contact_w.inverse_transform_point(r.pose.position()),
            heading_error: wrap_angle(r.pose.theta - contact_w.theta),
        }
    }

    /// Follows the waypoints along their segments (cross-track error corrected, so the robot
    /// stays in the corridor the planner checked), then the live pre-contact pose.
    /// With a fresh approach-MPC command, drives with it instead (see [`super::mpc_switch`]);
    /// the give-way rules apply to either.
    fn navigate(
        &mut self,
        t: &Targets,
        r: &PoseEstimate,
        o: &PoseEstimate,
        now: Time,
        dt: f64,
        was_driving: bool,
    ) -> ([f64; 4], Option<ApproachEvent>) {
        let p = r.pose.position();
        let Some(a) = self.current else {
            return ([0.0; 4], None);
        };
        // A team plan's trajectory is tracked in time; at its end the final leg takes over.
        let mut timed = None;
        if a.schedule.is_some() && self.waypoint < a.n_waypoints {
            match self.track_schedule(&a, p, now, dt) {
                (_, true) => self.waypoint = a.n_waypoints,
                (v, false) => timed = Some(v),
            }
        }
        let m = &self.cfg.modes;
        // A waypoint is passed when reached, or when the robot is beyond it along its segment.
        while timed.is_none() && self.waypoint < a.n_waypoints {
            let to = a.waypoints[self.waypoint];
            let from = if self.waypoint > 0 {
                a.waypoints[self.waypoint - 1]
            } else {
                p
            };
            let beyond = self.waypoint > 0 && (p - to).dot(&(to - from)) > 0.0;
            if (to - p).norm() < m.waypoint_tolerance || beyond {
                self.waypoint += 1;
            } else {
                break;
            }
        }
        // The grid path is followed along its segments (the corridor the planner checked
        // against the object and the teammates) until the path left to the pre-contact pose is
        // `approach.handover_distance` long; the approach MPC drives from there, held in the
        // same corridor and behind the stand-off by its constraints (approach/corridor.rs).
        // Measured: an unconstrained MPC on the whole path rounded corners into the object
        // (rect-square 11 of 20 seeds, docs/control.md §4).
        self.remaining_m = remaining_path(&a, self.waypoint, p, t.pre_contact_w);
        // Once handed over, the MPC keeps the path (until a new one): the remaining length
        // jitters with the estimate around the hand-over distance.
        if self.waypoint >= a.n_waypoints || self.remaining_m <= self.cfg.approach.handover_distance
        {
            self.handed_over = Some(self.generation);
        }
        let handover = self.handed_over == Some(self.generation);
        let mpc = if handover {
            let latest = self.approach.as_mut().and_then(ControllerEnd::latest);
            let usable = usable_command(latest, self.generation, now);
            match (usable, latest) {
                (Ok(cmd), Some(c)) => {
                    if self.last_command_stamp != Some(c.stamp) {
                        self.last_command_stamp = Some(c.stamp);
                        self.fresh_streak = self.fresh_streak.saturating_add(1);
                    }
                    let needed = if self.mpc_dropped && !was_driving {
                        REENGAGE_COMMANDS
                    } else {
                        1
                    };
                    if self.fresh_streak >= needed {
                        Ok(cmd)
                    } else {
                        Err(Unusable::Settling {
                            streak: self.fresh_streak,
                        })
                    }
                }
                (Ok(_), None) => Err(Unusable::Missing),
                (Err(e), _) => {
                    self.fresh_streak = 0;
                    Err(e)
                }
            }
        } else {
            Err(Unusable::OnGridPath)
        };
        let v_w = if let Some(v) = timed {
            v
        } else if self.waypoint < a.n_waypoints {
            let to = a.waypoints[self.waypoint];
            let from = if self.waypoint > 0 {
                a.waypoints[self.waypoint - 1]
            } else {
                p
            };
            let seg = to - from;
            let len = seg.norm();
            let along = if len > 1e-9 {
                seg / len
            } else {
                (to - p) / (to - p).norm().max(1e-9)
            };
            let closest = geometry::polygon::closest_point_on_segment(p, from, to);
            // Slow down towards the waypoint only as much as needed to turn the corner.
            let speed = m
                .navigate_max_speed
                .min(m.navigate_gain * (to - p).norm() + 0.05);
            let v = along * speed + (closest - p) * m.navigate_gain * 2.0;
            let n = v.norm();
            if n > m.navigate_max_speed {
                v * (m.navigate_max_speed / n)
            } else {
                v
            }
        } else {
            let e = t.pre_contact_w - p;
            let v = e * m.navigate_gain;
            let n = v.norm();
            let v = if n > m.navigate_max_speed {
                v * (m.navigate_max_speed / n)
            } else {
                v
            };
            // Follow the object as it (slowly) moves, so the pre-contact pose is reachable.
            v + o.velocity.linear()
        };
        // Turning fast while driving makes the wheel lag bend the path; turn at a bounded rate.
        let omega = (-m.heading_gain * t.heading_error)
            .clamp(-m.navigate_max_turn_rate, m.navigate_max_turn_rate);
        let (v_w, omega, event) = match mpc {
            Ok((v, w)) => {
                self.mpc_usage.driving = true;
                self.mpc_usage.mpc_ticks += 1;
                // The task's limits are validated within these; this only guards the wheels.
                let n = v.norm();
                let v = if n > m.navigate_max_speed {
                    v * (m.navigate_max_speed / n)
                } else {
                    v
                };
                let step = v.norm() * dt;
                self.mpc_usage.mpc_distance_m += step;
                self.mpc_usage.stretch_m += step;
                self.mpc_usage.stretch_s += dt;
                let w = w.clamp(-m.navigate_max_turn_rate, m.navigate_max_turn_rate);
                (v, w, (!was_driving).then_some(ApproachEvent::MpcEngaged))
            }
            Err(reason) => {
                self.mpc_usage.fallback_ticks += 1;
                self.mpc_usage.stretch_m = 0.0;
                self.mpc_usage.stretch_s = 0.0;
                if was_driving {
                    self.mpc_dropped = true;
                }
                let event = was_driving.then_some(ApproachEvent::MpcStale { reason });
                (v_w, omega, event)
            }
        };
        // Close to a teammate standing still, drop the part of the motion towards it: a guard
        // only — a team plan's trajectory keeps `2r + robot_margin` from it, where the guard
        // starts, so it does not act on a robot that keeps to its plan. Where this robot's goal
        // is closer to the teammate than that (pre-contact poses round a concave corner are
        // closer than the contacts), the plan may come that close, and so may the robot: the
        // planner's own rule for a pair that ends closer. A guard at the full clearance kept
        // such a robot short of its place for good (l-circle, a robot beside the inner corner).
        let mut v_w = v_w;
        for q in &self.standing[..self.n_standing] {
            let d = q - p;
            let dist = d.norm();
            let guard = m
                .obstacle_clearance
                .min((t.pre_contact_w - q).norm() - GOAL_GUARD_SLACK);
            if dist < guard && dist > 1e-9 {
                let u = d / dist;
                v_w -= u * v_w.dot(&u).max(0.0);
            }
        }
        self.commanded_w = (v_w, omega);
        self.mpc_usage.navigated_m += v_w.norm() * dt;
        let v_r = r.pose.rotate_inv(v_w);
        let wheels = self
            .hybrid
            .mecanum()
            .wheel_speeds(Twist::new(v_r.x, v_r.y, omega))
            .0;
        (wheels, event)
    }

    /// Hands the approach task what it needs (allocation- and wait-free).
    fn publish_snapshot(
        &self,
        now: Time,
        mode: Mode,
        targets: Option<&Targets>,
        robot: Option<&PoseEstimate>,
        object: Option<&PoseEstimate>,
    ) {
        let Some(link) = &self.approach else {
            return;
        };
        let mut s = ApproachSnapshot::EMPTY;
        s.stamp = now;
        s.generation = self.generation;
        if let (Some(a), Some(t), Some(r), Some(o)) = (&self.current, targets, robot, object) {
            // The task solves only near the hand-over (a step's travel before it, so that its
            // first command is there when the path follower hands over).
            s.wanted = mode == Mode::Navigate
                && (self.handed_over == Some(self.generation)
                    || self.waypoint >= a.n_waypoints
                    || self.remaining_m
                        <= self.cfg.approach.handover_distance
                            + self.cfg.approach.mpc.max_speed * self.cfg.approach.mpc.dt * 2.0);
            s.pose_w = r.pose;
            (s.commanded_velocity_w, s.commanded_omega) = self.commanded_w;
            let start = if self.waypoint > 0 {
                a.waypoints[self.waypoint - 1]
            } else {
                r.pose.position()
            };
            let from = self.waypoint.min(a.n_waypoints);
            let ahead = &a.waypoints[from..a.n_waypoints];
            let n = (ahead.len() + 1).min(MAX_APPROACH_POINTS);
            s.points[0] = start;
            s.points[1..n].copy_from_slice(&ahead[..n - 1]);
            s.n_points = n;
            // While a team plan's trajectory is tracked, the MPC tracks it in time too.
            if let Some(times) = a.times().filter(|_| self.waypoint < a.n_waypoints) {
                s.times[0] = if self.waypoint > 0 {
                    times[self.waypoint - 1]
                } else {
                    self.plan_clock
                };
                s.times[1..n].copy_from_slice(&times[from..from + n - 1]);
                s.plan_clock = Some(self.plan_clock);
            }
            s.pre_contact_w = Pose2::new(t.pre_contact_w.x, t.pre_contact_w.y, t.contact_w.theta);
            let arm = t.pre_contact_w - o.pose.position();
            s.pre_contact_velocity_w =
                o.velocity.linear() + Vec2::new(-arm.y, arm.x) * o.velocity.omega;
            s.object_omega = o.velocity.omega;
        }
        link.publish(&s);
    }

    /// Moves along the contact normal at `speed` (positive: towards the object), keeping the
    /// lateral position and the heading, with the object's velocity fed forward.
    fn along_normal(
        &self,
        t: &Targets,
        r: &PoseEstimate,
        o: &PoseEstimate,
        speed: f64,
    ) -> [f64; 4] {
        let m = &self.cfg.modes;
        let c = &t.contact_w;
        let rr = c.position() - o.pose.position();
        let v_pt_w = o.velocity.linear() + Vec2::new(-rr.y, rr.x) * o.velocity.omega;
        let ff = c.rotate_inv(v_pt_w);
        let v_c = Vec2::new(ff.x + speed, ff.y - m.approach_lateral_gain * t.rel.y);
        let v_r = r.pose.rotate_inv(c.rotate(v_c));
        let omega = o.velocity.omega - m.heading_gain * t.heading_error;
        self.hybrid
            .mecanum()
            .wheel_speeds(Twist::new(v_r.x, v_r.y, omega))
            .0
    }

    /// This robot's force from the allocation QP for the whole formation (decentralized: every
    /// robot solves the same problem and takes its own component).
    fn allocate(&mut self) -> (f64, AllocationStatus) {
        let Some(a) = &self.current else {
            return (0.0, AllocationStatus::Optimal);
        };
        let f_d = self.wrench.map_or(Vec3::zeros(), |w| w.0);
        let problem = AllocationProblem {
            grasp: a.columns(),
            f_d,
            f_max: a.f_max(),
        };
        let scale = force_scale(self.cfg.allocation.nominal_load_n, self.object_friction);
        if scale != self.force_scale
            && self
                .allocator
                .set_f_set(self.cfg.allocation.f_set * scale)
                .is_ok()
        {
            self.force_scale = scale;
        }
        let n = a.n;
        let slot = a.slot;
        // The solver meets its box to rounding (5 N can come out as 5 + 1e-15); the robot is
        // never asked for more than its limit.
        let own = |forces: &[f64]| forces[slot].clamp(0.0, a.f_max()[slot]);
        let f_set = self.allocator.config().f_set;
        if let Some(status) = self.last_allocation.answer(&problem, f_set) {
            return (own(&self.forces), status);
        }
        // Out of the formation's reach, the robots exert the largest part of the wrench they can,
        // its direction kept (allocation::reach); the status still says it fell short.
        match allocate_within_reach(&mut self.allocator, &problem, &mut self.forces[..n]) {
            Ok(reach) => {
                self.last_allocation.store(&problem, f_set, reach.status);
                (own(&self.forces), reach.status)
            }
            Err(_) => {
                self.last_allocation.forget();
                (0.0, AllocationStatus::Infeasible)
            }
        }
    }
}

/// The path length from `p` along the waypoints from `waypoint` on to `goal`, m
/// (allocation-free).
fn remaining_path(a: &Assignment, waypoint: usize, p: Vec2, goal: Vec2) -> f64 {
    let ahead = &a.waypoints[waypoint.min(a.n_waypoints)..a.n_waypoints];
    let mut at = p;
    let mut len = 0.0;
    for w in ahead.iter().chain(std::iter::once(&goal)) {
        len += (w - at).norm();
        at = *w;
    }
    len
}
