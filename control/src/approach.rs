//! Approach phase (paper §4): an MPC drives the robot to its pre-contact pose; near it the MPC is
//! switched off and the [`CautiousApproach`] law creeps along the contact normal until the load
//! cell reports contact.
//!
//! MPC model (per world axis x, y, θ): a double integrator `p⁺ = p + Δt v + ½Δt² a`,
//! `v⁺ = v + Δt a`, input the acceleration `a`. The robot itself takes velocity commands (its
//! wheel loops make them almost instantaneous, paper §4.2); the MPC's first predicted velocity
//! `v₁ = v₀ + Δt a₀` is the command, so commands are bounded in speed *and* in change per step.
//! Constraints: `‖(v_x, v_y)‖ ≤ v̄`, `‖(a_x, a_y)‖ ≤ ā` (second-order cones, so the limits do
//! not depend on the heading), `|ω| ≤ ω̄`, `|α| ≤ ᾱ`. Cost: tracking of per-step reference poses
//! (terminal step weighted more), plus small velocity and acceleration weights. Solved by
//! clarabel (sparse, equality-constrained form); allocates per solve, which is fine at the
//! approach rate (the hard-real-time loop runs the allocation QP and the hybrid controller).

use crate::kinematics::Twist;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use geometry::{Pose2, Vec2, wrap_angle};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What went wrong in the approach phase.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ApproachError {
    /// A configuration value is out of range.
    #[error("approach.{name} = {value} must be finite and {expected}")]
    InvalidConfig {
        /// Field name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// The reference does not have one pose per horizon step.
    #[error("reference has {got} poses, the horizon is {expected}")]
    ReferenceLength {
        /// Length given.
        got: usize,
        /// Horizon.
        expected: usize,
    },
    /// An input is NaN or infinite.
    #[error("approach input {0} is not finite")]
    NonFiniteInput(&'static str),
    /// No waypoints were given.
    #[error("the waypoint list is empty")]
    NoWaypoints,
    /// The QP solver did not return a solution.
    #[error("approach MPC: clarabel {0}")]
    Solver(String),
}

/// Configuration of the approach MPC.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ApproachMpcConfig {
    /// Prediction step, s.
    pub dt: f64,
    /// Horizon, steps (1–100).
    pub horizon: usize,
    /// Largest translational speed `v̄`, m/s.
    pub max_speed: f64,
    /// Largest translational acceleration `ā`, m/s².
    pub max_accel: f64,
    /// Largest angular speed `ω̄`, rad/s.
    pub max_angular_speed: f64,
    /// Largest angular acceleration `ᾱ`, rad/s².
    pub max_angular_accel: f64,
    /// Weight of position errors, 1/m².
    pub position_weight: f64,
    /// Weight of orientation errors, 1/rad².
    pub angle_weight: f64,
    /// Weight of velocities, s²/m² (and s²/rad² for ω).
    pub velocity_weight: f64,
    /// Weight of accelerations, s⁴/m² (and s⁴/rad² for α).
    pub accel_weight: f64,
    /// Factor on the tracking weights at the last step, dimensionless ≥ 1.
    pub terminal_factor: f64,
}

impl Default for ApproachMpcConfig {
    fn default() -> Self {
        Self {
            dt: 0.1,
            horizon: 15,
            max_speed: 0.3,
            max_accel: 0.5,
            max_angular_speed: 1.5,
            max_angular_accel: 3.0,
            position_weight: 100.0,
            angle_weight: 10.0,
            velocity_weight: 1.0,
            accel_weight: 0.1,
            terminal_factor: 10.0,
        }
    }
}

impl ApproachMpcConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ApproachError> {
        let positive = [
            ("dt", self.dt),
            ("max_speed", self.max_speed),
            ("max_accel", self.max_accel),
            ("max_angular_speed", self.max_angular_speed),
            ("max_angular_accel", self.max_angular_accel),
            ("position_weight", self.position_weight),
            ("angle_weight", self.angle_weight),
            ("accel_weight", self.accel_weight),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ApproachError::InvalidConfig {
                    name,
                    value,
                    expected: "> 0",
                });
            }
        }
        if !(self.velocity_weight.is_finite() && self.velocity_weight >= 0.0) {
            return Err(ApproachError::InvalidConfig {
                name: "velocity_weight",
                value: self.velocity_weight,
                expected: "≥ 0",
            });
        }
        if !(self.terminal_factor.is_finite() && self.terminal_factor >= 1.0) {
            return Err(ApproachError::InvalidConfig {
                name: "terminal_factor",
                value: self.terminal_factor,
                expected: "≥ 1",
            });
        }
        if !(1..=100).contains(&self.horizon) {
            return Err(ApproachError::InvalidConfig {
                name: "horizon",
                value: self.horizon as f64,
                expected: "in 1..=100",
            });
        }
        Ok(())
    }
}

/// State of the robot for the MPC, in world.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotState {
    /// Pose in world.
    pub pose_w: Pose2,
    /// Translational velocity in world, m/s.
    pub velocity_w: Vec2,
    /// Angular velocity, rad/s.
    pub omega: f64,
}

/// One MPC solution.
#[derive(Debug, Clone, PartialEq)]
pub struct ApproachCommand {
    /// Velocity command for the next step in world (`v₁`), m/s.
    pub velocity_w: Vec2,
    /// Angular velocity command, rad/s.
    pub omega: f64,
    /// The same command as a robot-frame twist (at the current heading).
    pub twist_robot: Twist,
    /// Predicted poses for steps 1..=H.
    pub predicted: Vec<Pose2>,
}

/// The approach-phase MPC.
#[derive(Debug, Clone)]
pub struct ApproachMpc {
    config: ApproachMpcConfig,
    settings: DefaultSettings<f64>,
}

// Variable layout: z = [a (3H) | p (3H) | v (3H)], each block stage-major (x, y, θ per stage).
fn ia(k: usize, j: usize) -> usize {
    3 * k + j
}

impl ApproachMpc {
    /// New MPC; fails on an invalid configuration.
    pub fn new(config: ApproachMpcConfig) -> Result<Self, ApproachError> {
        config.validate()?;
        let settings = DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        };
        Ok(Self { config, settings })
    }

    /// The configuration.
    pub fn config(&self) -> &ApproachMpcConfig {
        &self.config
    }

    /// Drives towards a fixed goal pose (the reference is the goal at every step).
    pub fn to_goal(
        &self,
        state: &RobotState,
        goal_w: &Pose2,
    ) -> Result<ApproachCommand, ApproachError> {
        let reference = vec![*goal_w; self.config.horizon];
        self.track(state, &reference)
    }

    /// Tracks per-step reference poses (`horizon` of them, for steps 1..=H).
    pub fn track(
        &self,
        state: &RobotState,
        reference: &[Pose2],
    ) -> Result<ApproachCommand, ApproachError> {
        let c = &self.config;
        let h = c.horizon;
        if reference.len() != h {
            return Err(ApproachError::ReferenceLength {
                got: reference.len(),
                expected: h,
            });
        }
        if !state.pose_w.is_finite() {
            return Err(ApproachError::NonFiniteInput("pose_w"));
        }
        if !(state.velocity_w.iter().all(|v| v.is_finite()) && state.omega.is_finite()) {
            return Err(ApproachError::NonFiniteInput("velocity"));
        }
        if !reference.iter().all(Pose2::is_finite) {
            return Err(ApproachError::NonFiniteInput("reference"));
        }
        // A start velocity beyond what one step of ā can bring back under v̄ would make the
        // problem infeasible; project it (the robot's own limits make this rare).
        let mut v0 = state.velocity_w;
        let reach = c.max_speed + c.dt * c.max_accel;
        if v0.norm() > reach {
            v0 *= reach / v0.norm();
        }
        let reach_w = c.max_angular_speed + c.dt * c.max_angular_accel;
        let w0 = state.omega.clamp(-reach_w, reach_w);
        let p0 = [state.pose_w.x, state.pose_w.y, state.pose_w.theta];
        let v0 = [v0.x, v0.y, w0];
        // Orientation references unwrapped around the current heading, so the MPC turns the
        // short way.
        let mut refs = Vec::with_capacity(h);
        let mut prev = state.pose_w.theta;
        for r in reference {
            let th = prev + wrap_angle(r.theta - prev);
            refs.push([r.x, r.y, th]);
            prev = th;
        }

        let nv = 9 * h;
        let (pa, pp, pv) = (0, 3 * h, 6 * h);
        let dt = c.dt;
        // Cost (diagonal P).
        let mut pdiag = vec![0.0; nv];
        let mut q = vec![0.0; nv];
        for k in 0..h {
            let f = if k + 1 == h { c.terminal_factor } else { 1.0 };
            for j in 0..3 {
                let w = if j < 2 {
                    c.position_weight
                } else {
                    c.angle_weight
                } * f;
                pdiag[pp + ia(k, j)] = 2.0 * w;
                q[pp + ia(k, j)] = -2.0 * w * refs[k][j];
                pdiag[pv + ia(k, j)] = 2.0 * c.velocity_weight;
                pdiag[pa + ia(k, j)] = 2.0 * c.accel_weight;
            }
        }
        let p = CscMatrix::new(nv, nv, (0..=nv).collect(), (0..nv).collect(), pdiag);
        // Constraints as triplets (row, col, value), A z + s = b.
        let (mut ri, mut ci, mut vals, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut row = 0;
        let mut push = |r: usize, col: usize, v: f64| {
            ri.push(r);
            ci.push(col);
            vals.push(v);
        };
        // Dynamics (zero cone): p_{k+1} − p_k − dt v_k − ½dt² a_k = 0, v_{k+1} − v_k − dt a_k = 0,
        // with stage index k = 0..H−1 producing p/v at k+1 (stored at block index k).
        for k in 0..h {
            for j in 0..3 {
                // position
                push(row, pp + ia(k, j), 1.0);
                push(row, pa + ia(k, j), -0.5 * dt * dt);
                if k == 0 {
                    b.push(p0[j] + dt * v0[j]);
                } else {
                    push(row, pp + ia(k - 1, j), -1.0);
                    push(row, pv + ia(k - 1, j), -dt);
                    b.push(0.0);
                }
                row += 1;
                // velocity
                push(row, pv + ia(k, j), 1.0);
                push(row, pa + ia(k, j), -dt);
                if k == 0 {
                    b.push(v0[j]);
                } else {
                    push(row, pv + ia(k - 1, j), -1.0);
                    b.push(0.0);
                }
                row += 1;
            }
        }
        let n_eq = row;
        // Angular boxes (nonnegative cone): ±ω_k ≤ ω̄, ±α_k ≤ ᾱ.
        for k in 0..h {
            for (col, lim) in [
                (pv + ia(k, 2), c.max_angular_speed),
                (pa + ia(k, 2), c.max_angular_accel),
            ] {
                push(row, col, 1.0);
                b.push(lim);
                row += 1;
                push(row, col, -1.0);
                b.push(lim);
                row += 1;
            }
        }
        let n_box = row - n_eq;
        // Translational cones: s = [v̄; v_x; v_y] and [ā; a_x; a_y] in SOC(3).
        let mut cones = vec![
            SupportedConeT::ZeroConeT(n_eq),
            SupportedConeT::NonnegativeConeT(n_box),
        ];
        for k in 0..h {
            for (base, lim) in [(pv, c.max_speed), (pa, c.max_accel)] {
                b.push(lim);
                row += 1;
                push(row, base + ia(k, 0), -1.0);
                b.push(0.0);
                row += 1;
                push(row, base + ia(k, 1), -1.0);
                b.push(0.0);
                row += 1;
                cones.push(SupportedConeT::SecondOrderConeT(3));
            }
        }
        let a = CscMatrix::new_from_triplets(row, nv, ri, ci, vals);
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, self.settings.clone())
            .map_err(|e| ApproachError::Solver(e.to_string()))?;
        solver.solve();
        let x = match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => &solver.solution.x,
            s => return Err(ApproachError::Solver(format!("status {s:?}"))),
        };
        let velocity_w = Vec2::new(x[pv + ia(0, 0)], x[pv + ia(0, 1)]);
        let omega = x[pv + ia(0, 2)];
        let v_r = state.pose_w.rotate_inv(velocity_w);
        let predicted = (0..h)
            .map(|k| Pose2::new(x[pp + ia(k, 0)], x[pp + ia(k, 1)], x[pp + ia(k, 2)]))
            .collect();
        Ok(ApproachCommand {
            velocity_w,
            omega,
            twist_robot: Twist::new(v_r.x, v_r.y, omega),
            predicted,
        })
    }
}

/// Reference poses for the horizon along a waypoint polyline: starting at the point of the
/// polyline closest to `from`, advancing `speed·dt` per step, clamped at the last waypoint.
/// Orientation is interpolated linearly (short way) along each segment.
pub fn reference_along_waypoints(
    waypoints: &[Pose2],
    from: &Pose2,
    speed: f64,
    dt: f64,
    out: &mut [Pose2],
) -> Result<(), ApproachError> {
    if waypoints.is_empty() {
        return Err(ApproachError::NoWaypoints);
    }
    // Arc length of each vertex; closest point's arc length.
    let mut best = (f64::INFINITY, 0.0);
    let mut s_acc = 0.0;
    for w in waypoints.windows(2) {
        let (a, bp) = (w[0].position(), w[1].position());
        let len = (bp - a).norm();
        let t = if len > 0.0 {
            ((from.position() - a).dot(&(bp - a)) / (len * len)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = (a + (bp - a) * t - from.position()).norm();
        if d < best.0 {
            best = (d, s_acc + t * len);
        }
        s_acc += len;
    }
    if waypoints.len() == 1 {
        best.1 = 0.0;
    }
    let total = s_acc;
    for (k, o) in out.iter_mut().enumerate() {
        let s = (best.1 + speed * dt * (k + 1) as f64).min(total);
        *o = pose_at(waypoints, s);
    }
    Ok(())
}

fn pose_at(waypoints: &[Pose2], s: f64) -> Pose2 {
    let mut acc = 0.0;
    for w in waypoints.windows(2) {
        let len = (w[1].position() - w[0].position()).norm();
        if s <= acc + len && len > 0.0 {
            let t = (s - acc) / len;
            let p = w[0].position() + (w[1].position() - w[0].position()) * t;
            return Pose2::new(
                p.x,
                p.y,
                w[0].theta + t * wrap_angle(w[1].theta - w[0].theta),
            );
        }
        acc += len;
    }
    // Past the end (or a single waypoint).
    *waypoints.last().unwrap_or(&Pose2::identity())
}

/// Configuration of the cautious approach (MPC off).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CautiousApproachConfig {
    /// Constant speed along the contact normal, m/s (small, so the impact force stays low).
    pub speed: f64,
    /// Proportional gain holding the lateral offset at zero, 1/s.
    pub lateral_gain: f64,
    /// Proportional gain holding the orientation, 1/s.
    pub orientation_gain: f64,
    /// Give up when the robot centre is this far past its expected contact position without
    /// contact (the object is not where it was thought to be), m.
    pub overshoot: f64,
    /// Robot centre to sensor tip, m (expected contact when the tip reaches the contact point).
    pub tip_offset: f64,
}

impl Default for CautiousApproachConfig {
    fn default() -> Self {
        Self {
            speed: 0.03,
            lateral_gain: 2.0,
            orientation_gain: 3.0,
            overshoot: 0.03,
            tip_offset: 0.15,
        }
    }
}

impl CautiousApproachConfig {
    /// Checks every field (all finite and > 0).
    pub fn validate(&self) -> Result<(), ApproachError> {
        for (name, value) in [
            ("speed", self.speed),
            ("lateral_gain", self.lateral_gain),
            ("orientation_gain", self.orientation_gain),
            ("overshoot", self.overshoot),
            ("tip_offset", self.tip_offset),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ApproachError::InvalidConfig {
                    name,
                    value,
                    expected: "> 0",
                });
            }
        }
        Ok(())
    }
}

/// What the cautious approach is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CautiousStatus {
    /// Creeping towards the object.
    Approaching,
    /// The load cell reports contact: stop (the mode machine switches to Contact).
    InContact,
    /// Past the expected contact by more than `overshoot` without contact: stop and re-plan.
    Overshot,
}

/// The cautious approach law: slow constant speed along the contact normal, lateral offset and
/// orientation held by P control, until contact.
#[derive(Debug, Clone, PartialEq)]
pub struct CautiousApproach {
    config: CautiousApproachConfig,
}

impl CautiousApproach {
    /// New law; fails on an invalid configuration.
    pub fn new(config: CautiousApproachConfig) -> Result<Self, ApproachError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// Robot-frame twist and status. `contact_w` is the desired contact frame (x = inner normal),
    /// `in_contact` the debounced contact flag from estimation.
    pub fn command(
        &self,
        robot_w: &Pose2,
        contact_w: &Pose2,
        in_contact: bool,
    ) -> Result<(Twist, CautiousStatus), ApproachError> {
        if !robot_w.is_finite() || !contact_w.is_finite() {
            return Err(ApproachError::NonFiniteInput("pose"));
        }
        if in_contact {
            return Ok((Twist::default(), CautiousStatus::InContact));
        }
        let c = &self.config;
        let rel = contact_w.inverse_transform_point(robot_w.position());
        // Expected centre position at contact: tip_offset behind the contact point.
        if rel.x + c.tip_offset > c.overshoot {
            return Ok((Twist::default(), CautiousStatus::Overshot));
        }
        let v_c = Vec2::new(c.speed, -c.lateral_gain * rel.y);
        let v_r = robot_w.rotate_inv(contact_w.rotate(v_c));
        let omega = -c.orientation_gain * wrap_angle(robot_w.theta - contact_w.theta);
        Ok((Twist::new(v_r.x, v_r.y, omega), CautiousStatus::Approaching))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Applies the velocity commands exactly (velocity-input robot) and checks the limits.
    fn simulate(mpc: &ApproachMpc, start: RobotState, goal: Pose2, steps: usize) -> RobotState {
        let c = mpc.config().clone();
        let mut s = start;
        for _ in 0..steps {
            let cmd = mpc.to_goal(&s, &goal).unwrap();
            let dv = (cmd.velocity_w - s.velocity_w).norm() / c.dt;
            assert!(cmd.velocity_w.norm() <= c.max_speed * (1.0 + 1e-6) + 1e-9);
            assert!(dv <= c.max_accel * (1.0 + 1e-6) + 1e-6, "acceleration {dv}");
            assert!(cmd.omega.abs() <= c.max_angular_speed + 1e-6);
            assert!(((cmd.omega - s.omega) / c.dt).abs() <= c.max_angular_accel + 1e-6);
            // Exact discretisation of the double integrator over one step.
            let a = (cmd.velocity_w - s.velocity_w) / c.dt;
            let al = (cmd.omega - s.omega) / c.dt;
            let p = s.pose_w.position() + s.velocity_w * c.dt + a * (0.5 * c.dt * c.dt);
            let th = s.pose_w.theta + s.omega * c.dt + 0.5 * al * c.dt * c.dt;
            s = RobotState {
                pose_w: Pose2::new(p.x, p.y, th),
                velocity_w: cmd.velocity_w,
                omega: cmd.omega,
            };
        }
        s
    }

    #[test]
    fn reaches_goal_within_limits() {
        let mpc = ApproachMpc::new(ApproachMpcConfig::default()).unwrap();
        let goal = Pose2::new(1.2, -0.6, 2.5);
        let end = simulate(&mpc, RobotState::default(), goal, 100);
        assert!((end.pose_w.position() - goal.position()).norm() < 0.005);
        assert!(wrap_angle(end.pose_w.theta - goal.theta).abs() < 0.01);
        assert!(end.velocity_w.norm() < 0.01);
    }

    #[test]
    fn turns_the_short_way() {
        let mpc = ApproachMpc::new(ApproachMpcConfig::default()).unwrap();
        let start = RobotState {
            pose_w: Pose2::new(0.0, 0.0, 3.0),
            ..RobotState::default()
        };
        let cmd = mpc.to_goal(&start, &Pose2::new(0.0, 0.0, -3.0)).unwrap();
        // From 3.0 to −3.0 rad the short way is counter-clockwise through π.
        assert!(cmd.omega > 0.0);
    }

    #[test]
    fn excessive_start_velocity_is_projected() {
        let mpc = ApproachMpc::new(ApproachMpcConfig::default()).unwrap();
        let start = RobotState {
            velocity_w: Vec2::new(2.0, 0.0),
            ..RobotState::default()
        };
        let cmd = mpc.to_goal(&start, &Pose2::new(1.0, 0.0, 0.0)).unwrap();
        assert!(cmd.velocity_w.norm() <= 0.3 + 1e-6);
    }

    #[test]
    fn follows_waypoints() {
        let mpc = ApproachMpc::new(ApproachMpcConfig::default()).unwrap();
        let wps = [
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(0.6, 0.0, 0.0),
            Pose2::new(0.6, 0.6, 1.0),
        ];
        let c = mpc.config().clone();
        let mut s = RobotState::default();
        let mut reference = vec![Pose2::identity(); c.horizon];
        let mut max_dev: f64 = 0.0;
        for _ in 0..150 {
            reference_along_waypoints(&wps, &s.pose_w, 0.2, c.dt, &mut reference).unwrap();
            let cmd = mpc.track(&s, &reference).unwrap();
            let a = (cmd.velocity_w - s.velocity_w) / c.dt;
            let p = s.pose_w.position() + s.velocity_w * c.dt + a * (0.5 * c.dt * c.dt);
            let th = s.pose_w.theta + 0.5 * (s.omega + cmd.omega) * c.dt;
            s = RobotState {
                pose_w: Pose2::new(p.x, p.y, th),
                velocity_w: cmd.velocity_w,
                omega: cmd.omega,
            };
            // Distance to the polyline (two axis-aligned segments).
            let q = s.pose_w.position();
            let d1 = if q.x <= 0.6 {
                q.y.abs()
            } else {
                (q - Vec2::new(0.6, 0.0)).norm()
            };
            let d2 = if q.y >= 0.0 {
                (q.x - 0.6).abs()
            } else {
                (q - Vec2::new(0.6, 0.0)).norm()
            };
            max_dev = max_dev.max(d1.min(d2));
        }
        assert!((s.pose_w.position() - Vec2::new(0.6, 0.6)).norm() < 0.01);
        assert!(max_dev < 0.05, "deviation from the polyline {max_dev}");
    }

    #[test]
    fn rejects_bad_inputs() {
        let mpc = ApproachMpc::new(ApproachMpcConfig::default()).unwrap();
        let r = mpc.track(&RobotState::default(), &[Pose2::identity(); 3]);
        assert!(matches!(r, Err(ApproachError::ReferenceLength { .. })));
        let bad = ApproachMpcConfig {
            horizon: 0,
            ..ApproachMpcConfig::default()
        };
        assert!(ApproachMpc::new(bad).is_err());
    }

    #[test]
    fn cautious_approach_creeps_along_normal_until_contact() {
        let law = CautiousApproach::new(CautiousApproachConfig::default()).unwrap();
        // Contact frame facing −y (inner normal points to −y), robot slightly off and rotated.
        let contact = Pose2::new(1.0, 1.0, -std::f64::consts::FRAC_PI_2);
        let mut robot = Pose2::new(1.02, 1.25, -std::f64::consts::FRAC_PI_2 + 0.1);
        let dt = 0.01;
        let mut steps = 0;
        loop {
            let tip = robot.transform_point(Vec2::new(0.15, 0.0));
            let in_contact = tip.y <= 1.0;
            let (t, status) = law.command(&robot, &contact, in_contact).unwrap();
            if status == CautiousStatus::InContact {
                break;
            }
            assert_eq!(status, CautiousStatus::Approaching);
            // The speed along the normal is the set constant.
            let v_w = robot.rotate(Vec2::new(t.vx, t.vy));
            assert!((contact.rotate_inv(v_w).x - 0.03).abs() < 1e-12);
            robot = Pose2::new(
                robot.x + v_w.x * dt,
                robot.y + v_w.y * dt,
                robot.theta + t.omega * dt,
            );
            steps += 1;
            assert!(steps < 10_000);
        }
        assert!(
            (robot.x - 1.0).abs() < 0.005,
            "lateral offset {}",
            robot.x - 1.0
        );
        assert!(wrap_angle(robot.theta + std::f64::consts::FRAC_PI_2).abs() < 0.01);
    }

    #[test]
    fn cautious_approach_stops_when_overshooting() {
        let law = CautiousApproach::new(CautiousApproachConfig::default()).unwrap();
        let contact = Pose2::new(1.0, 0.0, 0.0);
        let robot = Pose2::new(1.0, 0.0, 0.0); // centre at the contact point, no contact seen
        let (t, s) = law.command(&robot, &contact, false).unwrap();
        assert_eq!(s, CautiousStatus::Overshot);
        assert_eq!(t, Twist::default());
    }
}
