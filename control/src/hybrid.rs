//! Hybrid position/force controller (paper §4.2, docs/architecture.md §4): three decoupled PI loops
//! in the contact frame `c` (origin at the desired contact point, x along the edge's inner normal):
//!
//! - x (normal) is force-controlled: `v_x = v_obj,x + PI(f_des − f_meas)`;
//! - y (along the edge) is position-controlled: `v_y = v_obj,y + PI(−y_c)`, `y_c` the robot
//!   centre's lateral offset in `c`;
//! - θ is position-controlled: `ω = ω_obj + PI(−θ_c)`, `θ_c = wrap(θ_robot − θ_c-frame)` (the
//!   sensor axis must face along the inner normal).
//!
//! `v_obj` is the object's velocity *at the desired contact point* (feed-forward: with it the
//! loops only correct errors, the robot does not have to lag behind a moving object to push).
//! The command is rotated into the robot frame, limited per axis, converted to wheel speeds and
//! scaled at wheel saturation ([`crate::kinematics`]).
//!
//! Anti-windup, on all three integrators: each integral term is stored in output units and
//! clamped to its limit; and an integration step is undone (conditional integration) when the
//! output is saturated — by the per-axis limit or by the wheel-speed scaling — and the step
//! would drive it further into saturation. No heap allocation.
//!
//! The force integral's limit is a band around `kp (1 − β) f_des`, not around zero: with the
//! set-point weight β the proportional term at zero error is `−kp (1 − β) f_des`, so in steady
//! state the integral must hold exactly that much besides its correction of the feed-forward.
//! A band around zero capped the force a robot could hold at `β f_des + limit / kp`: a robot
//! asked for 9 N held 7 N (kp 0.02 m/s/N, β 0.5, limit 0.05 m/s) and a 2 kg
//! object its team could push crept at its friction. The band moves with `f_des` without
//! jumping the integral (a step of `f_des` is still softened by β): only integration further
//! out of the band is refused.

use crate::kinematics::{KinematicsError, Mecanum, MecanumConfig, Twist};
use crate::planar::point_velocity;
use geometry::{Pose2, Vec2, wrap_angle};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Gains and limits of the hybrid controller.
///
/// Defaults: the force loop closed over a contact of stiffness `k` has the characteristic
/// polynomial `s² + k·kp·s + k·ki`; `kp = 0.004`, `ki = 0.003` give damping ratios 0.8–1.6 for
/// k = 500–2000 N/m (docs/architecture.md §6: leaf spring + foam) and a loop crossover
/// `k·kp ≤ 8 rad/s`, low enough for the load cell's 250 ms moving average (~125 ms delay) in the
/// loop. The position loops `s² + kp·s + ki` are near critical damping (`ki ≈ kp²/4`): poles at
/// ≈ −1 (lateral) and ≈ −1.5 (orientation) 1/s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HybridConfig {
    /// Force loop proportional gain, (m/s)/N.
    pub force_kp: f64,
    /// Force loop integral gain, (m/s)/(N·s).
    pub force_ki: f64,
    /// Limit of the force loop's integral correction, m/s: the integral stays within this of
    /// `kp (1 − β) f_des`, the share of the steady-state output the set-point weight hands it.
    pub force_i_limit: f64,
    /// Set-point weight `β ∈ [0, 1]` of the force loop's proportional term,
    /// `kp·(β f_des − f_meas)` (the integral always sees `f_des − f_meas`, so the steady state is
    /// unchanged). β = 1 is the textbook PI of the paper; β < 1 removes most of the overshoot the
    /// PI zero causes on steps of `f_des`. Dimensionless.
    pub force_setpoint_weight: f64,
    /// Lateral loop proportional gain, 1/s.
    pub lateral_kp: f64,
    /// Lateral loop integral gain, 1/s².
    pub lateral_ki: f64,
    /// Limit of the lateral loop's integral term, m/s.
    pub lateral_i_limit: f64,
    /// Orientation loop proportional gain, 1/s.
    pub orientation_kp: f64,
    /// Orientation loop integral gain, 1/s².
    pub orientation_ki: f64,
    /// Limit of the orientation loop's integral term, rad/s.
    pub orientation_i_limit: f64,
    /// Largest commanded speed along the normal (feed-forward included), m/s.
    pub max_normal_speed: f64,
    /// Largest commanded speed along the edge (feed-forward included), m/s.
    pub max_lateral_speed: f64,
    /// Largest commanded angular speed (feed-forward included), rad/s.
    pub max_angular_speed: f64,
}

impl Default for HybridConfig {
    fn default() -> Self {
        Self {
            force_kp: 0.004,
            force_ki: 0.003,
            force_i_limit: 0.05,
            force_setpoint_weight: 0.5,
            lateral_kp: 2.0,
            lateral_ki: 1.0,
            lateral_i_limit: 0.05,
            orientation_kp: 3.0,
            orientation_ki: 2.0,
            orientation_i_limit: 0.3,
            max_normal_speed: 0.25,
            max_lateral_speed: 0.25,
            max_angular_speed: 1.5,
        }
    }
}

/// What is wrong with a configuration or an input of the hybrid controller.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum HybridError {
    /// A gain or limit is negative, zero where it must not be, or not finite.
    #[error("hybrid.{name} = {value} must be finite and {expected}")]
    InvalidConfig {
        /// Field name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// The kinematics configuration is invalid.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// The time step is not finite and positive.
    #[error("dt = {0} s must be finite and > 0")]
    InvalidDt(f64),
    /// An input is NaN or infinite.
    #[error("hybrid input {0} is not finite")]
    NonFiniteInput(&'static str),
}

impl HybridConfig {
    /// Checks every field (gains ≥ 0, limits > 0).
    pub fn validate(&self) -> Result<(), HybridError> {
        let nonneg = [
            ("force_kp", self.force_kp),
            ("force_ki", self.force_ki),
            ("lateral_kp", self.lateral_kp),
            ("lateral_ki", self.lateral_ki),
            ("orientation_kp", self.orientation_kp),
            ("orientation_ki", self.orientation_ki),
            ("force_i_limit", self.force_i_limit),
            ("lateral_i_limit", self.lateral_i_limit),
            ("orientation_i_limit", self.orientation_i_limit),
        ];
        for (name, value) in nonneg {
            if !(value.is_finite() && value >= 0.0) {
                return Err(HybridError::InvalidConfig {
                    name,
                    value,
                    expected: "≥ 0",
                });
            }
        }
        let positive = [
            ("max_normal_speed", self.max_normal_speed),
            ("max_lateral_speed", self.max_lateral_speed),
            ("max_angular_speed", self.max_angular_speed),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(HybridError::InvalidConfig {
                    name,
                    value,
                    expected: "> 0",
                });
            }
        }
        let b = self.force_setpoint_weight;
        if !(0.0..=1.0).contains(&b) {
            return Err(HybridError::InvalidConfig {
                name: "force_setpoint_weight",
                value: b,
                expected: "in [0, 1]",
            });
        }
        Ok(())
    }
}

/// The desired contact frame `c` in world: origin at the contact point, x along the inner normal.
///
/// `contact_point_s` and `inner_normal_s` are given in the object frame S (m, unit vector).
pub fn contact_frame_w(object_w: &Pose2, contact_point_s: Vec2, inner_normal_s: Vec2) -> Pose2 {
    let p = object_w.transform_point(contact_point_s);
    let n = object_w.rotate(inner_normal_s);
    Pose2::new(p.x, p.y, n.y.atan2(n.x))
}

/// One step's inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridInput {
    /// Desired contact frame `c` in world (see [`contact_frame_w`]).
    pub contact_w: Pose2,
    /// Robot pose in world (x-axis = sensor axis).
    pub robot_w: Pose2,
    /// Object pose in world (centre of mass); locates the contact point for the feed-forward.
    pub object_w: Pose2,
    /// Object velocity of its centre of mass in world, m/s.
    pub object_velocity_w: Vec2,
    /// Object angular velocity, rad/s.
    pub object_omega: f64,
    /// Share of the object's motion *away* from the robot (along the inner normal at the
    /// contact) that is fed forward, in [0, 1]: 1 pushes on with it, 0 lets it go (the force
    /// loop alone closes the gap). Motion *towards* the robot is always fed forward, so that a
    /// robot never resists the object; the lateral and turning parts too.
    pub chase: f64,
    /// Measured contact force, N (≥ 0 when pushing).
    pub f_meas: f64,
    /// Desired contact force, N (from the allocation QP).
    pub f_des: f64,
    /// Time since the previous step, s.
    pub dt: f64,
}

/// One step's outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridOutput {
    /// Commanded twist in the robot frame, after per-axis limits and wheel saturation.
    pub twist_robot: Twist,
    /// Wheel speeds (rad/s; FL, FR, RL, RR).
    pub wheel_speeds: [f64; 4],
    /// Factor applied by wheel saturation (1 = none).
    pub wheel_scale: f64,
    /// True when a per-axis limit or the wheel saturation was active.
    pub saturated: bool,
    /// Force error `f_des − f_meas`, N.
    pub force_error: f64,
    /// Lateral offset `y_c` of the robot centre in `c`, m.
    pub lateral_error: f64,
    /// Orientation error `θ_c`, rad.
    pub orientation_error: f64,
}

/// Hybrid position/force controller of one robot; holds the three integrators.
#[derive(Debug, Clone)]
pub struct HybridController {
    config: HybridConfig,
    mecanum: Mecanum,
    /// Integral terms in output units: normal (m/s), lateral (m/s), orientation (rad/s).
    integral: [f64; 3],
}

impl HybridController {
    /// New controller with zero integrators.
    pub fn new(config: HybridConfig, mecanum: MecanumConfig) -> Result<Self, HybridError> {
        config.validate()?;
        Ok(Self {
            config,
            mecanum: Mecanum::new(mecanum)?,
            integral: [0.0; 3],
        })
    }

    /// The configuration.
    pub fn config(&self) -> &HybridConfig {
        &self.config
    }

    /// The kinematics in use.
    pub fn mecanum(&self) -> &Mecanum {
        &self.mecanum
    }

    /// Zeroes the integrators (on entering Push, or after a standstill).
    pub fn reset(&mut self) {
        self.integral = [0.0; 3];
    }

    /// Integral terms: normal (m/s), lateral (m/s), orientation (rad/s).
    pub fn integrators(&self) -> [f64; 3] {
        self.integral
    }

    /// One control step.
    pub fn step(&mut self, inp: &HybridInput) -> Result<HybridOutput, HybridError> {
        if !(inp.dt.is_finite() && inp.dt > 0.0) {
            return Err(HybridError::InvalidDt(inp.dt));
        }
        check_finite(inp)?;
        let cfg = &self.config;
        let c = &inp.contact_w;

        // Errors in the contact frame.
        let rel = c.inverse_transform_point(inp.robot_w.position());
        let e_f = inp.f_des - inp.f_meas;
        let y_c = rel.y;
        let th_c = wrap_angle(inp.robot_w.theta - c.theta);

        // Feed-forward: object velocity at the desired contact point, in c.
        let r = c.position() - inp.object_w.position();
        let v_pt_w = point_velocity(inp.object_velocity_w, inp.object_omega, r);
        let mut ff = c.rotate_inv(v_pt_w);
        if ff.x > 0.0 {
            ff.x *= inp.chase.clamp(0.0, 1.0);
        }

        let gains = [
            (
                cfg.force_kp,
                cfg.force_ki,
                cfg.force_i_limit,
                cfg.max_normal_speed,
            ),
            (
                cfg.lateral_kp,
                cfg.lateral_ki,
                cfg.lateral_i_limit,
                cfg.max_lateral_speed,
            ),
            (
                cfg.orientation_kp,
                cfg.orientation_ki,
                cfg.orientation_i_limit,
                cfg.max_angular_speed,
            ),
        ];
        let errors = [e_f, -y_c, -th_c];
        let p_errors = [
            cfg.force_setpoint_weight * inp.f_des - inp.f_meas,
            -y_c,
            -th_c,
        ];
        let ffs = [ff.x, ff.y, inp.object_omega];
        let old = self.integral;
        let mut out = [0.0; 3];
        let mut saturated = false;
        // The band each integral stays in: the force integral's is centred on the share of the
        // steady-state output the set-point weight hands it (module docs).
        let centres = [
            cfg.force_kp * (1.0 - cfg.force_setpoint_weight) * inp.f_des,
            0.0,
            0.0,
        ];
        for k in 0..3 {
            let (kp, ki, ilim, umax) = gains[k];
            // Integration out of the band is refused; an integral the band has moved away from
            // (a step of `f_des`) is kept where it is, not jumped: that would undo β's softening.
            let (lo, hi) = (centres[k] - ilim, centres[k] + ilim);
            let candidate =
                (old[k] + ki * errors[k] * inp.dt).clamp(lo.min(old[k]), hi.max(old[k]));
            let u = ffs[k] + kp * p_errors[k] + candidate;
            let u_sat = u.clamp(-umax, umax);
            let pushes_deeper = (candidate - old[k]) * (u - u_sat) > 0.0;
            self.integral[k] = if pushes_deeper { old[k] } else { candidate };
            if u != u_sat {
                saturated = true;
            }
            out[k] = (ffs[k] + kp * p_errors[k] + self.integral[k]).clamp(-umax, umax);
        }

        // Contact frame → world → robot frame (ω is frame-independent in the plane).
        let v_w = c.rotate(Vec2::new(out[0], out[1]));
        let v_r = inp.robot_w.rotate_inv(v_w);
        let twist = Twist::new(v_r.x, v_r.y, out[2]);
        let (wheels, scale) = self.mecanum.wheel_speeds(twist);
        if scale < 1.0 {
            saturated = true;
            // The realised output is scaled towards zero: integrating away from zero would wind up.
            for k in 0..3 {
                if (self.integral[k] - old[k]) * out[k] > 0.0 {
                    self.integral[k] = old[k];
                }
            }
        }
        Ok(HybridOutput {
            twist_robot: twist.scaled(scale),
            wheel_speeds: wheels,
            wheel_scale: scale,
            saturated,
            force_error: e_f,
            lateral_error: y_c,
            orientation_error: th_c,
        })
    }
}

fn check_finite(inp: &HybridInput) -> Result<(), HybridError> {
    let checks = [
        ("contact_w", inp.contact_w.is_finite()),
        ("robot_w", inp.robot_w.is_finite()),
        ("object_w", inp.object_w.is_finite()),
        (
            "object_velocity_w",
            inp.object_velocity_w.iter().all(|v| v.is_finite()),
        ),
        ("object_omega", inp.object_omega.is_finite()),
        ("chase", inp.chase.is_finite()),
        ("f_meas", inp.f_meas.is_finite()),
        ("f_des", inp.f_des.is_finite()),
    ];
    for (name, ok) in checks {
        if !ok {
            return Err(HybridError::NonFiniteInput(name));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const R_TIP: f64 = 0.15; // robot centre to sensor tip, m

    /// Robot with a first-order velocity lag (τ = 50 ms, docs/architecture.md §6) pushing a wall
    /// whose edge is at x = `edge` (inner normal +x) and moves at `v_wall`; force `k·penetration`.
    struct SpringWall {
        k: f64,
        edge: f64,
        v_wall: f64,
        robot: Pose2,
        vel: Twist,
    }

    impl SpringWall {
        fn force(&self) -> f64 {
            // Sensor tip along the robot's x-axis.
            let tip = self.robot.transform_point(Vec2::new(R_TIP, 0.0));
            (self.k * (tip.x - self.edge)).max(0.0)
        }

        fn input(&self, f_des: f64, dt: f64) -> HybridInput {
            HybridInput {
                contact_w: Pose2::new(self.edge, 0.0, 0.0),
                robot_w: self.robot,
                object_w: Pose2::new(self.edge + 0.1, 0.05, 0.0),
                object_velocity_w: Vec2::new(self.v_wall, 0.0),
                object_omega: 0.0,
                chase: 1.0,
                f_meas: self.force(),
                f_des,
                dt,
            }
        }

        fn advance(&mut self, cmd: Twist, dt: f64) {
            let a = dt / 0.05;
            self.vel = Twist::new(
                self.vel.vx + a * (cmd.vx - self.vel.vx),
                self.vel.vy + a * (cmd.vy - self.vel.vy),
                self.vel.omega + a * (cmd.omega - self.vel.omega),
            );
            let v_w = self.robot.rotate(Vec2::new(self.vel.vx, self.vel.vy));
            self.robot = Pose2::new(
                self.robot.x + v_w.x * dt,
                self.robot.y + v_w.y * dt,
                self.robot.theta + self.vel.omega * dt,
            );
            self.edge += self.v_wall * dt;
        }
    }

    fn controller() -> HybridController {
        HybridController::new(HybridConfig::default(), MecanumConfig::default()).unwrap()
    }

    /// Runs 10 s at 100 Hz; returns (peak force after first contact, final force, final |y|,
    /// final |θ|).
    fn run(k: f64, v_wall: f64, y0: f64, th0: f64) -> (f64, f64, f64, f64) {
        run_filtered(k, v_wall, y0, th0, 1)
    }

    /// As [`run`], the controller seeing a `window`-sample moving average of the force.
    fn run_filtered(k: f64, v_wall: f64, y0: f64, th0: f64, window: usize) -> (f64, f64, f64, f64) {
        let mut c = controller();
        let edge = 0.5;
        let mut w = SpringWall {
            k,
            edge,
            v_wall,
            robot: Pose2::new(edge - R_TIP + 0.001, y0, th0),
            vel: Twist::default(),
        };
        let (f_des, dt) = (2.0, 0.01);
        let mut peak: f64 = 0.0;
        let mut hist = [0.0; 64];
        for step in 0..1000 {
            hist[step % window] = w.force();
            let n = (step + 1).min(window);
            let mut inp = w.input(f_des, dt);
            inp.f_meas = hist[..n].iter().sum::<f64>() / n as f64;
            let out = c.step(&inp).unwrap();
            w.advance(out.twist_robot, dt);
            peak = peak.max(w.force());
        }
        (peak, w.force(), w.robot.y.abs(), w.robot.theta.abs())
    }

    #[test]
    fn force_converges_without_overshoot_over_stiffness_range() {
        for k in [500.0, 1000.0, 2000.0] {
            let (peak, f, y, th) = run(k, 0.0, 0.0, 0.0);
            assert!((f - 2.0).abs() < 0.01, "k = {k}: final force {f}");
            // Set-point weighting removes the PI zero's overshoot: measured ≤ 1 %, bound 2.5 %.
            assert!(peak <= 2.05, "k = {k}: peak {peak}");
            assert!(y < 1e-9 && th < 1e-9);
        }
    }

    #[test]
    fn force_loop_tolerates_the_load_cell_moving_average() {
        // 250 ms moving average at 100 Hz (estimation's filter) inside the loop.
        for k in [500.0, 1000.0, 2000.0] {
            let (peak, f, _, _) = run_filtered(k, 0.0, 0.0, 0.0, 25);
            assert!((f - 2.0).abs() < 0.02, "k = {k}: final force {f}");
            assert!(peak <= 2.05, "k = {k}: peak {peak}");
        }
    }

    /// The robots' force gains (`RobotConfig`'s hybrid section) on a spring wall moving at
    /// `v_wall`, asked for `f_des`: the controller and the force after `seconds`.
    fn hold(f_des: f64, v_wall: f64, seconds: f64) -> (HybridController, SpringWall) {
        let cfg = HybridConfig {
            force_kp: 0.02,
            force_ki: 0.02,
            ..HybridConfig::default()
        };
        let mut c = HybridController::new(cfg, MecanumConfig::default()).unwrap();
        let edge = 0.5;
        let mut w = SpringWall {
            k: 1000.0,
            edge,
            v_wall,
            robot: Pose2::new(edge - R_TIP + 0.001, 0.0, 0.0),
            vel: Twist::default(),
        };
        let dt = 0.01;
        for _ in 0..(seconds / dt) as usize {
            let out = c.step(&w.input(f_des, dt)).unwrap();
            w.advance(out.twist_robot, dt);
        }
        (c, w)
    }

    #[test]
    fn every_force_is_held_whatever_the_set_point_weight() {
        // A PI loop's steady state is its set-point. With the integral's band around zero the
        // set-point weight capped it at β f_des + limit / kp: 7.0 N of 9 at these gains.
        for f_des in [0.2, 1.0, 5.0, 9.0, 10.0] {
            for v_wall in [0.0, 0.05] {
                let (_, w) = hold(f_des, v_wall, 60.0);
                let f = w.force();
                assert!(
                    (f - f_des).abs() < 0.01 * f_des,
                    "asked {f_des} N, wall at {v_wall} m/s: held {f} N"
                );
            }
        }
    }

    #[test]
    fn a_step_of_the_set_point_does_not_jump_the_integral() {
        // The band moves with f_des; the integral is not pulled along with it (that would put
        // back the proportional kick β takes out), it integrates there.
        let (mut c, w) = hold(1.0, 0.0, 30.0);
        let before = c.integrators()[0];
        let mut inp = w.input(9.0, 0.01);
        inp.f_meas = w.force();
        c.step(&inp).unwrap();
        let step = c.integrators()[0] - before;
        let expected = c.config().force_ki * (9.0 - w.force()) * 0.01;
        assert!(
            (step - expected).abs() < 1e-12,
            "integral moved {step}, expected {expected}"
        );
    }

    #[test]
    fn feed_forward_tracks_a_moving_object() {
        let (_, f, _, _) = run(1000.0, 0.05, 0.0, 0.0);
        assert!((f - 2.0).abs() < 0.02, "final force {f}");
    }

    #[test]
    fn lateral_and_orientation_errors_decay() {
        let (_, f, y, th) = run(1000.0, 0.0, 0.02, 0.1);
        assert!(y < 1e-4, "lateral error {y}");
        assert!(th < 1e-4, "orientation error {th}");
        // The orientation error tilts the sensor, so the tip geometry still settles at f_des.
        assert!((f - 2.0).abs() < 0.02, "final force {f}");
    }

    #[test]
    fn integrators_stay_bounded_under_saturation() {
        // Tiny wheel-speed limit: the output saturates for the whole run and no contact is made.
        let mut c = HybridController::new(
            HybridConfig::default(),
            MecanumConfig {
                max_wheel_speed: 0.05,
                ..MecanumConfig::default()
            },
        )
        .unwrap();
        let inp = HybridInput {
            contact_w: Pose2::new(1.0, 0.0, 0.0),
            robot_w: Pose2::new(0.0, 0.3, 0.5),
            object_w: Pose2::new(1.2, 0.0, 0.0),
            object_velocity_w: Vec2::zeros(),
            object_omega: 0.0,
            chase: 1.0,
            f_meas: 0.0,
            f_des: 4.0,
            dt: 0.01,
        };
        let first = c.step(&inp).unwrap();
        assert!(first.saturated && first.wheel_scale < 1.0);
        let after_first = c.integrators();
        for _ in 0..10_000 {
            let out = c.step(&inp).unwrap();
            assert!(out.wheel_speeds.iter().all(|v| v.abs() <= 0.05 + 1e-12));
        }
        let cfg = HybridConfig::default();
        let i = c.integrators();
        assert!(i[0].abs() <= cfg.force_i_limit && i[1].abs() <= cfg.lateral_i_limit);
        assert!(i[2].abs() <= cfg.orientation_i_limit);
        // Conditional integration: nothing accumulates while saturated.
        for k in 0..3 {
            assert!(
                (i[k] - after_first[k]).abs() < 1e-12,
                "integrator {k} wound up: {i:?}"
            );
        }
    }

    #[test]
    fn a_robot_that_does_not_chase_still_gives_way() {
        // Robot on its contact, holding its force: the command is the feed-forward alone (and
        // the set-point weight's proportional part, the same in every case).
        let step = |v_normal: f64, chase: f64| {
            let mut c =
                HybridController::new(HybridConfig::default(), MecanumConfig::default()).unwrap();
            let inp = HybridInput {
                contact_w: Pose2::new(1.0, 0.0, 0.0),
                robot_w: Pose2::new(1.0, 0.0, 0.0),
                object_w: Pose2::new(1.2, 0.0, 0.0),
                object_velocity_w: Vec2::new(v_normal, 0.003),
                object_omega: 0.0,
                chase,
                f_meas: 0.1,
                f_des: 0.1,
                dt: 0.01,
            };
            c.step(&inp).unwrap().twist_robot
        };
        let v = 0.01;
        // Moving away (along the inner normal): followed in proportion to `chase`.
        let (full, half, none) = (step(v, 1.0), step(v, 0.5), step(v, 0.0));
        assert!((full.vx - none.vx - v).abs() < 1e-12, "{full:?} {none:?}");
        assert!((half.vx - none.vx - 0.5 * v).abs() < 1e-12);
        // Towards the robot: always followed — it never resists the object.
        assert!((step(-v, 0.0).vx - step(-v, 1.0).vx).abs() < 1e-15);
        assert!((step(-v, 1.0).vx - none.vx + v).abs() < 1e-12);
        // The motion along the edge is followed whatever `chase` is.
        assert!((full.vy - none.vy).abs() < 1e-15);
    }

    #[test]
    fn integrator_clamp_without_output_saturation() {
        // Large axis limits, huge wheel limit: only the integral clamp bounds the force term.
        let cfg = HybridConfig {
            max_normal_speed: 10.0,
            ..HybridConfig::default()
        };
        let mut c = HybridController::new(
            cfg.clone(),
            MecanumConfig {
                max_wheel_speed: 1e6,
                ..MecanumConfig::default()
            },
        )
        .unwrap();
        let inp = HybridInput {
            contact_w: Pose2::new(1.0, 0.0, 0.0),
            robot_w: Pose2::new(0.0, 0.0, 0.0),
            object_w: Pose2::new(1.2, 0.0, 0.0),
            object_velocity_w: Vec2::zeros(),
            object_omega: 0.0,
            chase: 1.0,
            f_meas: 0.0,
            f_des: 4.0,
            dt: 0.01,
        };
        for _ in 0..100_000 {
            c.step(&inp).unwrap();
        }
        // The band's centre is the set-point weight's share of the steady-state output.
        let centre = cfg.force_kp * (1.0 - cfg.force_setpoint_weight) * inp.f_des;
        assert!((c.integrators()[0] - (centre + cfg.force_i_limit)).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_inputs() {
        let mut c = controller();
        let mut inp = HybridInput {
            contact_w: Pose2::identity(),
            robot_w: Pose2::identity(),
            object_w: Pose2::identity(),
            object_velocity_w: Vec2::zeros(),
            object_omega: 0.0,
            chase: 1.0,
            f_meas: f64::NAN,
            f_des: 1.0,
            dt: 0.01,
        };
        assert_eq!(c.step(&inp), Err(HybridError::NonFiniteInput("f_meas")));
        inp.f_meas = 0.0;
        inp.dt = 0.0;
        assert_eq!(c.step(&inp), Err(HybridError::InvalidDt(0.0)));
    }

    #[test]
    fn contact_frame_points_along_inner_normal() {
        let obj = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let c = contact_frame_w(&obj, Vec2::new(-0.1, 0.0), Vec2::new(1.0, 0.0));
        assert!((c.x - 1.0).abs() < 1e-12 && (c.y - 1.9).abs() < 1e-12);
        assert!((c.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
