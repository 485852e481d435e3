//! The tick's last step: the mode's motion (navigation, approach, back-off, the force loop in
//! contact with the allocation QP's share), the wheel command, the status and the approach
//! task's snapshot.

use super::decide::Decided;
use super::sense::{Sensed, TickClock};
use super::{RobotController, RobotStatus, TickReport};
use crate::allocation::config::force_scale;
use crate::allocation::{AllocationProblem, AllocationStatus, allocate_within_reach};
use crate::approach::{ApproachSnapshot, MAX_APPROACH_POINTS, Obstacle};
use crate::hybrid::HybridInput;
use crate::kinematics::Twist;
use crate::robot::mode::Mode;
use crate::robot::targets::Targets;
use estimation::PoseEstimate;
use geometry::{Vec2, Vec3};
use hal::{RobotHal, Time};
use safety::ExternalSource;

/// What the mode's motion asks of the wheels and of the contact force.
#[derive(Debug, Clone, Copy)]
struct Drive {
    /// Wheel speeds, rad/s; none to stop.
    wheels: Option<[f64; 4]>,
    /// Commanded contact force, N.
    f_des: f64,
    /// The allocation QP could not meet the softened wrench.
    infeasible: bool,
}

impl Drive {
    /// No motion (wheels stopped) and no force.
    const STILL: Self = Self {
        wheels: None,
        f_des: 0.0,
        infeasible: false,
    };

    /// A motion off the object's force loop: no force commanded.
    fn moving(wheels: [f64; 4]) -> Self {
        Self {
            wheels: Some(wheels),
            ..Self::STILL
        }
    }
}

impl RobotController {
    /// Drives in the mode the tick decided on, and tells the rest of the system what it did.
    pub(super) fn act<H: RobotHal + ?Sized>(
        &mut self,
        hal: &mut H,
        clock: &TickClock,
        sensed: &Sensed,
        decided: &Decided,
        report: &mut TickReport,
    ) {
        let mode = self.modes.mode();
        // Recomputed: a transition may have taken up a pending assignment.
        let targets = self.targets(sensed);
        let drive = self.drive(mode, targets.as_ref(), clock, sensed, report);
        self.command_wheels(hal, clock, mode, drive.wheels);
        self.status = RobotStatus {
            id: self.id,
            stamp: clock.now,
            mode,
            formation_id: self.current.map(|a| a.formation_id),
            in_contact: decided.in_contact,
            near_target: decided.near_target,
            f_des: if mode.is_in_contact_mode() {
                drive.f_des
            } else {
                0.0
            },
            f_meas: sensed.f_meas,
            f_avg: sensed.estimate.map_or(0.0, |e| e.filtered_n),
            lateral_error: targets.map_or(0.0, |t| t.rel.y),
            orientation_error: targets.map_or(0.0, |t| t.heading_error),
            pose: sensed.robot.map(|r| r.pose),
            allocation_infeasible: drive.infeasible,
            standstill: self.safety.event().map(|e| e.reason),
            mpc: self.mpc_usage,
        };
        self.publish_snapshot(
            clock.now,
            mode,
            targets.as_ref(),
            sensed.robot.as_ref(),
            sensed.object.as_ref(),
        );
    }

    /// The motion of `mode`; Navigate's approach event goes into `report`.
    fn drive(
        &mut self,
        mode: Mode,
        targets: Option<&Targets>,
        clock: &TickClock,
        sensed: &Sensed,
        report: &mut TickReport,
    ) -> Drive {
        let was_driving = self.mpc_usage.driving;
        self.mpc_usage.driving = false;
        self.commanded_w = (Vec2::zeros(), 0.0);
        let (Some(t), Some(r), Some(o)) = (targets, &sensed.robot, &sensed.object) else {
            return Drive::STILL;
        };
        match mode {
            Mode::Navigate => {
                let (wheels, event) = self.navigate(t, r, o, clock.now, clock.dt, was_driving);
                report.approach = report.approach.or(event);
                Drive::moving(wheels)
            }
            Mode::Approach => Drive::moving(self.along_normal(t, r, o, self.approach_speed(t))),
            Mode::Reorganize => {
                Drive::moving(self.along_normal(t, r, o, -self.cfg.modes.backoff_speed))
            }
            // The sensor reads free although contact is not (yet) judged lost — the judgement
            // waits for the moving average and a hold time, so that a bounce does not drop the
            // team out of Push. Meanwhile the robot closes the gap as in Approach, at the
            // approach speed, instead of letting the force loop wind up and hit the object fast.
            Mode::Contact | Mode::Push if sensed.f_meas < self.contact.off_threshold() => {
                self.hybrid.reset();
                Drive::moving(self.along_normal(t, r, o, self.cfg.modes.approach_speed))
            }
            Mode::Contact | Mode::Push => self.press(mode, t, r, o, sensed.f_meas, clock.dt),
            _ => Drive::STILL,
        }
    }

    /// Caution is for the last `approach_caution` before the expected contact: what lies before
    /// it (a robot handed over short of the pre-contact pose, up to `pre_contact_tolerance` — an
    /// approach MPC arriving from behind stops about there) is closed as the final leg of
    /// Navigate would, then the robot creeps.
    fn approach_speed(&self, t: &Targets) -> f64 {
        let m = &self.cfg.modes;
        let excess = t.touch_x(m.standoff) - t.rel.x - m.approach_caution;
        (m.approach_speed + m.navigate_gain * excess.max(0.0)).min(m.navigate_max_speed)
    }

    /// The force loop on the object: the preload in Contact, the allocated force (never below
    /// the preload) in Push.
    fn press(
        &mut self,
        mode: Mode,
        t: &Targets,
        r: &PoseEstimate,
        o: &PoseEstimate,
        f_meas: f64,
        dt: f64,
    ) -> Drive {
        let preload = self.preload();
        let mut f_des = preload;
        let mut infeasible = false;
        let mut follow = 0.0;
        if mode == Mode::Push {
            let (f, status) = self.allocate();
            infeasible = status == AllocationStatus::Infeasible;
            f_des = f.max(preload);
            // The team's preloads alone may slide a light object; then its motion is partly
            // theirs, and a robot held at its preload that followed it would keep it going.
            // Such a robot follows only what its allocated force adds.
            let team = self.current.map_or(1, |a| a.n) as f64;
            let preloads_slide_it = self.object_friction.is_some_and(|fr| team * preload >= fr);
            follow = if preloads_slide_it {
                ((f - preload) / preload).clamp(0.0, 1.0)
            } else {
                1.0
            };
        }
        // Waiting in Contact, every robot holds only the preload, which stays inside the
        // object's friction limit: the object is at rest by construction, and its tracked
        // velocity is noise (several mm/s at the contact point) that, fed forward, pushes the
        // robot in and out of the stiff sensor. Only a pushed object's motion is fed forward.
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
        Drive {
            wheels: self.hybrid.step(&inp).ok().map(|out| out.wheel_speeds),
            f_des,
            infeasible,
        }
    }

    /// Sends `wheels` to the motors, or stops them: outside the driving modes, while held, and
    /// while blind for longer than the hold time (the robot stands still and waits for the
    /// tracking to come back; safety latches only at its own, longer limit).
    fn command_wheels<H: RobotHal + ?Sized>(
        &mut self,
        hal: &mut H,
        clock: &TickClock,
        mode: Mode,
        wheels: Option<[f64; 4]>,
    ) {
        let now = clock.now;
        let hold_s = self.cfg.modes.tracking_hold_s;
        let blind = !clock.in_grace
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
            let start = a.segment_start(self.waypoint, r.pose.position());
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
            s.pre_contact_w = t.pre_contact_pose();
            s.pre_contact_velocity_w = t.pre_contact_velocity(o);
            s.object_omega = o.velocity.omega;
            // The teammates standing still, kept clear of by as much as the guard keeps.
            let standing = &self.standing[..self.n_standing];
            for (slot, q) in s.obstacles.iter_mut().zip(standing) {
                *slot = Obstacle {
                    position_w: *q,
                    keep_out: self.keep_out(*q, t.pre_contact_w),
                };
            }
            s.n_obstacles = standing.len().min(s.obstacles.len());
            // The object where this tick sees it (the safety step has placed its vertices).
            let outline = &self.object_points_w;
            let n = outline.len().min(s.outline.len());
            s.outline[..n].copy_from_slice(&outline[..n]);
            s.n_outline = n;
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
        let ff = c.rotate_inv(t.contact_velocity(o));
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
