//! Navigate: the path follower (a timed trajectory, the waypoints' segments, then the live
//! pre-contact pose), the hand-over to the approach MPC with its freshness rules, and the guard
//! round teammates standing still.

use super::{CATCH_UP_RATE, GOAL_GUARD_SLACK, RobotController};
use crate::approach::ControllerEnd;
use crate::kinematics::Twist;
use crate::planar::saturate_norm;
use crate::robot::assignment::{Assignment, closest_time, sample_trajectory};
use crate::robot::mpc_switch::{ApproachEvent, REENGAGE_COMMANDS, Unusable, usable_command};
use crate::robot::targets::Targets;
use estimation::PoseEstimate;
use geometry::Vec2;
use hal::Time;

impl RobotController {
    /// Follows the waypoints along their segments (cross-track error corrected, so the robot
    /// stays in the corridor the planner checked), then the live pre-contact pose.
    /// With a fresh approach-MPC command, drives with it instead (see
    /// [`crate::robot::mpc_switch`]); the give-way rules apply to either.
    pub(super) fn navigate(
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
        if timed.is_none() {
            self.pass_waypoints(&a, p);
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
        let mpc = if self.handed_over == Some(self.generation) {
            self.mpc_command(now, was_driving)
        } else {
            Err(Unusable::OnGridPath)
        };
        let v_w = timed.unwrap_or_else(|| self.follow_path(&a, t, p, o));
        let m = &self.cfg.modes;
        // Turning fast while driving makes the wheel lag bend the path; turn at a bounded rate.
        let omega = (-m.heading_gain * t.heading_error)
            .clamp(-m.navigate_max_turn_rate, m.navigate_max_turn_rate);
        let (v_w, omega, event) = match mpc {
            Ok((v, w)) => {
                self.mpc_usage.driving = true;
                self.mpc_usage.mpc_ticks += 1;
                // The task's limits are validated within these; this only guards the wheels.
                let v = saturate_norm(v, m.navigate_max_speed);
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
        let v_w = self.give_way(v_w, p, t.pre_contact_w);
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

    /// A waypoint is passed when reached, or when the robot at `p` is beyond it along its
    /// segment.
    fn pass_waypoints(&mut self, a: &Assignment, p: Vec2) {
        while self.waypoint < a.n_waypoints {
            let to = a.waypoints[self.waypoint];
            let from = a.segment_start(self.waypoint, p);
            let beyond = self.waypoint > 0 && (p - to).dot(&(to - from)) > 0.0;
            if (to - p).norm() < self.cfg.modes.waypoint_tolerance || beyond {
                self.waypoint += 1;
            } else {
                break;
            }
        }
    }

    /// The approach MPC's latest command, if it may drive: fresh, for this path, and after a
    /// drop only once [`REENGAGE_COMMANDS`] fresh ones came in a row.
    fn mpc_command(&mut self, now: Time, was_driving: bool) -> Result<(Vec2, f64), Unusable> {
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
    }

    /// The path follower's own velocity (world frame) for an untimed path: along the current
    /// segment with its cross-track error corrected, then, past the last waypoint, to the live
    /// pre-contact point.
    fn follow_path(&self, a: &Assignment, t: &Targets, p: Vec2, o: &PoseEstimate) -> Vec2 {
        let m = &self.cfg.modes;
        if self.waypoint < a.n_waypoints {
            let to = a.waypoints[self.waypoint];
            let from = a.segment_start(self.waypoint, p);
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
            saturate_norm(v, m.navigate_max_speed)
        } else {
            let e = t.pre_contact_w - p;
            let v = saturate_norm(e * m.navigate_gain, m.navigate_max_speed);
            // Follow the object as it (slowly) moves, so the pre-contact pose is reachable.
            v + o.velocity.linear()
        }
    }

    /// Near a teammate, bounds the part of the motion `v_w` towards it by `give_way_rate`
    /// times the distance left to the guard: a barrier that brings the robot to rest at the
    /// guard, where a cut at the guard alone left the wheels' lag to carry it on and two
    /// robots' discs touched (rect-square seed 13: a robot bound past a teammate in contact
    /// drove into it and stood there, pressed, 3.5 s). Never pushes the robot away: inside the
    /// guard only the motion towards the teammate is dropped (backing out too left two
    /// navigating robots holding each other off for 560 s, t-edgy with robot 4 lost, seed 2).
    ///
    /// The guard round a teammate standing still is [`Self::keep_out`]. Round a navigating
    /// teammate it is the same but never below `obstacle_clearance − GOAL_GUARD_SLACK`: such a
    /// teammate may be passing through this robot's goal, where the goal's own distance would
    /// let the two touch (l-sine seed 13: two robots slid along each other for 0.8 s), and a
    /// teammate that ends next to this robot's goal stops navigating once at its own
    /// pre-contact pose, and is then a standing one.
    ///
    /// A team plan's trajectory keeps `2r + robot_margin` from the others, where the guard
    /// is, so the barrier slows a robot that keeps to its plan only where the plan passes
    /// within a few centimetres of the guard.
    fn give_way(&self, v_w: Vec2, p: Vec2, pre_contact_w: Vec2) -> Vec2 {
        let m = &self.cfg.modes;
        let least_round_navigating = m.obstacle_clearance - GOAL_GUARD_SLACK;
        let standing = self.standing[..self.n_standing]
            .iter()
            .map(|q| (*q, self.keep_out(*q, pre_contact_w)));
        let navigating = self.navigating[..self.n_navigating].iter().map(|q| {
            let guard = self.keep_out(*q, pre_contact_w).max(least_round_navigating);
            (*q, guard)
        });
        let mut v_w = v_w;
        for (q, guard) in standing.chain(navigating) {
            let d = q - p;
            let dist = d.norm();
            if dist <= 1e-9 {
                continue;
            }
            let u = d / dist;
            let allowed = (m.give_way_rate * (dist - guard)).max(0.0);
            let towards = v_w.dot(&u);
            if towards > allowed {
                v_w -= u * (towards - allowed);
            }
        }
        v_w
    }

    /// How close this robot, bound for `pre_contact_w`, may come to a teammate standing at `q`
    /// (centre to centre, m): the obstacle clearance, or less where the goal itself is closer
    /// ([`Self::give_way`]). The guard and the approach MPC's boxes keep the same distance.
    pub(super) fn keep_out(&self, q: Vec2, pre_contact_w: Vec2) -> f64 {
        self.cfg
            .modes
            .obstacle_clearance
            .min((pre_contact_w - q).norm() - GOAL_GUARD_SLACK)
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
        (saturate_norm(v, m.navigate_max_speed), false)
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
