//! Approach phase (paper §4): after the grid path, an MPC drives the robot to its pre-contact
//! pose; near it the MPC is switched off and the cautious approach creeps along the contact
//! normal until the load cell reports contact.
//!
//! MPC model (per world axis x, y, θ): a double integrator `p⁺ = p + Δt v + ½Δt² a`,
//! `v⁺ = v + Δt a`, input the acceleration `a`. The robot itself takes velocity commands (its
//! wheel loops make them almost instantaneous, paper §4.2); the MPC's first predicted velocity
//! `v₁ = v₀ + Δt a₀` is the command, so commands are bounded in speed *and* in change per step.
//! Constraints: `‖(v_x, v_y)‖ ≤ v̄`, `‖(a_x, a_y)‖ ≤ ā` (second-order cones, so the limits do
//! not depend on the heading), `|ω| ≤ ω̄`, `|α| ≤ ᾱ`. Cost: tracking of per-step reference poses
//! (terminal step weighted more), plus small velocity and acceleration weights.
//!
//! * [`ApproachMpc`] ([`mpc`]): the solver the robot runs, a structured ADMM on the condensed
//!   problem (matrices factored once, warm-started from the previous solve).
//! * `ClarabelApproachMpc` (`clarabel_ref`, feature `reference-solvers`: the tests and
//!   benchmarks enable it, no robot binary links it): the same problem in clarabel, the
//!   reference the structured solver is tested against.
//! * [`reference`]: the horizon's reference poses along the remaining path.
//! * [`link`] and [`task`]: the periodic task that solves the MPC off the 100 Hz release and the
//!   lock-free link through which it reads the controller's snapshot and hands back its command.
//! * [`corridor`]: the per-step position boxes (the planner's corridor, the stand-off) every
//!   solve of the task is held in.
//!
//! The cautious approach itself (MPC off, along the contact normal until contact) is the
//! controller's Approach mode (`robot/controller.rs`, `along_normal`).
//!
//! docs/control.md §4 describes how the robot controller switches between them.

#[cfg(feature = "reference-solvers")]
pub mod clarabel_ref;
pub mod corridor;
pub mod link;
pub mod mpc;
pub mod reference;
pub mod task;

#[cfg(feature = "reference-solvers")]
pub use clarabel_ref::{ClarabelApproachMpc, ReferencePlan};
pub use corridor::{CorridorConfig, Obstacle, corridor_boxes};
pub use link::{
    ApproachLink, ApproachSnapshot, ControllerEnd, MAX_APPROACH_POINTS, PublishedCommand,
    approach_link,
};
pub use mpc::{ApproachMpc, Corridor};
pub use reference::{ApproachPath, PlanTiming, reference_along_path, reference_along_waypoints};
pub use task::{ApproachTask, ApproachTaskConfig, ApproachTaskError, TaskCounters, TaskOutcome};

use crate::kinematics::Twist;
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
    /// The reference solver (clarabel) did not return a solution.
    #[error("approach MPC: clarabel {0}")]
    Solver(String),
    /// A step's corridor box is empty (a lower bound above its upper bound).
    #[error("approach MPC: the corridor's box at step {step} is empty")]
    EmptyCorridor {
        /// The step (1..=H).
        step: usize,
    },
    /// The structured solver did not meet its tolerances within its iteration limit.
    #[error("approach MPC: not converged after {iterations} iterations")]
    NotConverged {
        /// Iterations run.
        iterations: usize,
    },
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
    /// Most ADMM iterations of one solve of the structured solver.
    pub max_iterations: usize,
    /// Absolute and relative tolerance of the structured solver's residuals (OSQP's rule;
    /// accelerations in m/s², velocities scaled by 1/Δt).
    pub tolerance: f64,
}

impl Default for ApproachMpcConfig {
    fn default() -> Self {
        Self {
            dt: 0.1,
            horizon: 15,
            // The navigation limits of `ModeConfig` (navigate_max_speed, navigate_max_turn_rate):
            // the MPC drives where the fallback law drove, no faster.
            max_speed: 0.25,
            max_accel: 0.5,
            max_angular_speed: 1.0,
            max_angular_accel: 3.0,
            position_weight: 100.0,
            angle_weight: 10.0,
            velocity_weight: 1.0,
            accel_weight: 0.1,
            terminal_factor: 10.0,
            max_iterations: 4000,
            tolerance: 1e-5,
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
            ("tolerance", self.tolerance),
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
        if self.max_iterations == 0 {
            return Err(ApproachError::InvalidConfig {
                name: "max_iterations",
                value: 0.0,
                expected: "≥ 1",
            });
        }
        Ok(())
    }
}

/// State of the robot for the MPC, in world.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MpcState {
    /// Pose in world.
    pub pose_w: Pose2,
    /// Translational velocity in world, m/s.
    pub velocity_w: Vec2,
    /// Angular velocity, rad/s.
    pub omega: f64,
}

/// One MPC solution: the first step's velocity command, and the velocity it starts from (so a
/// caller can ramp from one to the other over the step, as the model assumes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApproachCommand {
    /// Velocity command for the next step in world (`v₁`), m/s.
    pub velocity_w: Vec2,
    /// Angular velocity command, rad/s.
    pub omega: f64,
    /// The same command as a robot-frame twist (at the current heading).
    pub twist_robot: Twist,
    /// The translational velocity the prediction starts from (`v₀`, after projection), m/s.
    pub start_velocity_w: Vec2,
    /// The angular velocity the prediction starts from (`ω₀`), rad/s.
    pub start_omega: f64,
}

/// The problem both solvers solve, checked and brought into their common form.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Prepared {
    /// Start position per axis (x, y, θ).
    pub p0: [f64; 3],
    /// Start velocity per axis, projected into what one step of ā can bring under v̄.
    pub v0: [f64; 3],
}

/// Validates the inputs, projects the start velocity and writes the references (orientation
/// unwrapped around the current heading, so the MPC turns the short way) into `refs`.
pub(crate) fn prepare(
    c: &ApproachMpcConfig,
    state: &MpcState,
    reference: &[Pose2],
    refs: &mut [[f64; 3]],
) -> Result<Prepared, ApproachError> {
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
    // problem infeasible, and one just at that reach leaves a single feasible first step
    // (which no solver finds quickly); project it to half a step's reach.
    let mut v0 = state.velocity_w;
    let reach = c.max_speed + 0.5 * c.dt * c.max_accel;
    if v0.norm() > reach {
        v0 *= reach / v0.norm();
    }
    let reach_w = c.max_angular_speed + 0.5 * c.dt * c.max_angular_accel;
    let w0 = state.omega.clamp(-reach_w, reach_w);
    let mut prev = state.pose_w.theta;
    for (r, out) in reference.iter().zip(refs.iter_mut()) {
        let th = prev + wrap_angle(r.theta - prev);
        *out = [r.x, r.y, th];
        prev = th;
    }
    Ok(Prepared {
        p0: [state.pose_w.x, state.pose_w.y, state.pose_w.theta],
        v0: [v0.x, v0.y, w0],
    })
}

/// The command from the first planned acceleration, brought exactly inside the limits: the
/// velocity into `‖v‖ ≤ v̄` and `‖v − v₀‖ ≤ Δt ā` (a solver meets its constraints only to its
/// tolerance), ω likewise.
pub(crate) fn command_from(
    c: &ApproachMpcConfig,
    state: &MpcState,
    prepared: &Prepared,
    first_accel: [f64; 3],
) -> ApproachCommand {
    let v0 = Vec2::new(prepared.v0[0], prepared.v0[1]);
    let v1 = v0 + Vec2::new(first_accel[0], first_accel[1]) * c.dt;
    let velocity_w = project_two_disks(v1, c.max_speed, v0, c.dt * c.max_accel);
    let w0 = prepared.v0[2];
    let dw = c.dt * c.max_angular_accel;
    let omega = (w0 + c.dt * first_accel[2])
        .clamp(w0 - dw, w0 + dw)
        .clamp(-c.max_angular_speed, c.max_angular_speed);
    let v_r = state.pose_w.rotate_inv(velocity_w);
    ApproachCommand {
        velocity_w,
        omega,
        twist_robot: Twist::new(v_r.x, v_r.y, omega),
        start_velocity_w: v0,
        start_omega: w0,
    }
}

/// The point of the intersection of the disks `‖p‖ ≤ r0` and `‖p − c1‖ ≤ r1` closest to `p`
/// (the intersection is not empty: `‖c1‖ ≤ r0 + r1`). When the closest point lies on both
/// circles, it is the nearer of their two crossings.
fn project_two_disks(p: Vec2, r0: f64, c1: Vec2, r1: f64) -> Vec2 {
    let inside = |q: Vec2| q.norm() <= r0 * (1.0 + 1e-12) && (q - c1).norm() <= r1 * (1.0 + 1e-12);
    if inside(p) {
        return p;
    }
    let on0 = if p.norm() > r0 {
        p * (r0 / p.norm())
    } else {
        p
    };
    let d1 = p - c1;
    let on1 = if d1.norm() > r1 {
        c1 + d1 * (r1 / d1.norm())
    } else {
        p
    };
    let mut best: Option<Vec2> = None;
    let mut consider = |q: Vec2| {
        if inside(q) && best.is_none_or(|b| (q - p).norm() < (b - p).norm()) {
            best = Some(q);
        }
    };
    consider(on0);
    consider(on1);
    // Crossings of the two circles.
    let d = c1.norm();
    if d > 1e-15 {
        let a = (r0 * r0 - r1 * r1 + d * d) / (2.0 * d);
        let h2 = r0 * r0 - a * a;
        if h2 >= 0.0 {
            let u = c1 / d;
            let n = Vec2::new(-u.y, u.x);
            let base = u * a;
            let h = h2.sqrt();
            consider(base + n * h);
            consider(base - n * h);
        }
    }
    // One disk inside the other's boundary region: the centre-side point is always feasible.
    best.unwrap_or_else(|| c1 * (r0 / d.max(r0)).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn two_disk_projection_is_feasible_and_no_farther_than_any_sampled_feasible_point(
            px in -1.0..1.0f64, py in -1.0..1.0f64,
            cx in -0.3..0.3f64, cy in -0.3..0.3f64,
            r0 in 0.05..0.5f64, r1 in 0.01..0.3f64,
        ) {
            let c1 = Vec2::new(cx, cy);
            prop_assume!(c1.norm() <= r0 + r1);
            let p = Vec2::new(px, py);
            let q = project_two_disks(p, r0, c1, r1);
            prop_assert!(q.norm() <= r0 * (1.0 + 1e-9));
            prop_assert!((q - c1).norm() <= r1 * (1.0 + 1e-9));
            // Against a brute-force search of the intersection.
            let n = 100;
            for i in 0..n {
                for j in 0..n {
                    let s = Vec2::new(
                        -r0 + 2.0 * r0 * i as f64 / n as f64,
                        -r0 + 2.0 * r0 * j as f64 / n as f64,
                    );
                    if s.norm() <= r0 && (s - c1).norm() <= r1 {
                        prop_assert!((q - p).norm() <= (s - p).norm() + 1e-9);
                    }
                }
            }
        }
    }
}
