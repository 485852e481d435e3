//! The approach MPC's own solver: ADMM (OSQP's iteration) on the condensed problem.
//!
//! Condensed per axis j ∈ {x, y, θ} in the accelerations `u` (H of them): velocities
//! `v = v₀ + Δt L u` and positions `p = f + G u` (`L` lower-triangular ones, `G_ki = Δt²(k − i + ½)`,
//! `f` the free response), so the cost is `½ uᵀ P u + qᵀ u` with `P` the same for x and y and
//! fixed by the configuration; only `q` depends on the state and the reference. The constraints
//! are `z = A u + c ∈ C` with `A = [I; L]`: the accelerations themselves and the velocities
//! scaled by 1/Δt (so both blocks of `A` have unit entries), `C` disks for (x, y) and boxes for
//! θ. The ADMM's linear system `(P + σI + ρAᵀA)` is therefore fixed too: its inverse is computed
//! once per penalty ρ (a ladder of them, filled as the adaptive-ρ rule asks for them) and each
//! iteration is a few H×H products and projections. Consecutive solves start from the previous
//! solution shifted by one step.
//!
//! Position boxes ([`Corridor`]): for (x, y) the constraints may also hold the positions,
//! `A = [I; L; S G]` with `S` scaling row k of `G` to unit ∞-norm, each step's position boxed
//! in a frame turned by the corridor's angle (the problem is solved in that frame: the disks and
//! the tracking cost do not depend on it). `AᵀA` is fixed again, so the constrained problem has
//! its own ladder of fixed inverses. An empty intersection of the boxes and the reachable set
//! shows as no convergence within `max_iterations`: the caller falls back.

// Matrix code: one step index addresses several arrays at once.
#![allow(clippy::needless_range_loop)]

mod admm;

use super::{ApproachCommand, ApproachError, ApproachMpcConfig, MpcState, command_from, prepare};
use admm::{Limits, mat_vec, rho_of};
use geometry::{Pose2, Vec2};
use nalgebra::DMatrix;

/// ADMM over-relaxation (OSQP's default).
const ALPHA: f64 = 1.6;
/// Proximal term keeping the linear system positive definite.
const SIGMA: f64 = 1e-6;
/// Residuals are checked (and ρ adapted) every this many iterations.
const CHECK_EVERY: usize = 5;
/// The ρ ladder: `10^(i/2)` for i in `RHO_EXP_MIN..=RHO_EXP_MAX`.
const RHO_EXP_MIN: i32 = -10;
/// See [`RHO_EXP_MIN`].
const RHO_EXP_MAX: i32 = 8;
/// ρ of the first solve.
const RHO_START_EXP: i32 = -1;
/// The first iteration at which ρ may be adapted.
const FIRST_ADAPT: usize = 25;
/// ρ moves only when the residual balance asks for at least this factor (OSQP: 5).
const RHO_CHANGE_FACTOR: f64 = 5.0;

/// Inverses of the ADMM system for one ρ: for (x, y) without and with the position rows, and
/// for θ, H×H row-major.
#[derive(Debug, Clone)]
struct Inverses {
    xy: Vec<f64>,
    xy_pos: Vec<f64>,
    theta: Vec<f64>,
}

/// Position boxes for the horizon's steps 1..=H, in a frame turned by `angle` against the world:
/// step k's position `R(−angle) p_k` lies in `[lower[k], upper[k]]` per axis (an infinite
/// bound leaves that side free). The approach task builds them from the planner's corridor and
/// the stand-off (`super::corridor`).
#[derive(Debug, Clone, Copy)]
pub struct Corridor<'a> {
    /// Angle of the frame's x-axis in the world, rad.
    pub angle: f64,
    /// Lower bounds per step (frame coordinates), m.
    pub lower: &'a [Vec2],
    /// Upper bounds per step (frame coordinates), m.
    pub upper: &'a [Vec2],
}

/// The approach-phase MPC (structured solver; `ClarabelApproachMpc`, feature
/// `reference-solvers`, is its reference).
#[derive(Debug, Clone)]
pub struct ApproachMpc {
    config: ApproachMpcConfig,
    h: usize,
    /// Position response to the accelerations, H×H row-major.
    g: Vec<f64>,
    /// `S G`: the position rows of the constraints, each scaled to unit ∞-norm, H×H row-major.
    gs: Vec<f64>,
    /// The row scales `S`.
    s_pos: Vec<f64>,
    /// Tracking weight per step: positions, then orientation.
    w_pos: Vec<f64>,
    w_ang: Vec<f64>,
    /// Cost Hessians, H×H row-major.
    p_xy: Vec<f64>,
    p_theta: Vec<f64>,
    /// The ladder of system inverses, by ρ exponent; filled on first use.
    inverses: Vec<Option<Inverses>>,
    rho_exp: i32,
    // Iterates, axis-major (index j·H + k).
    x: Vec<f64>,
    z_a: Vec<f64>,
    z_v: Vec<f64>,
    y_a: Vec<f64>,
    y_v: Vec<f64>,
    /// Position rows (x, y only): iterate, dual, offset `S f`, bounds (scaled), scratch.
    z_p: Vec<f64>,
    y_p: Vec<f64>,
    c_p: Vec<f64>,
    lo_p: Vec<f64>,
    hi_p: Vec<f64>,
    ap: Vec<f64>,
    /// Whether the latest solve had position rows, and the angle of its frame.
    constrained: bool,
    frame_angle: f64,
    q: Vec<f64>,
    rhs: Vec<f64>,
    xt: Vec<f64>,
    refs: Vec<[f64; 3]>,
    goal_refs: Vec<Pose2>,
    predicted: Vec<Pose2>,
    plan: Vec<[f64; 3]>,
    warm: bool,
    iterations: usize,
}

impl ApproachMpc {
    /// New MPC; fails on an invalid configuration. Builds the condensed matrices and the
    /// system inverse for the first ρ (the only allocations besides more ρ later).
    pub fn new(config: ApproachMpcConfig) -> Result<Self, ApproachError> {
        config.validate()?;
        let h = config.horizon;
        let dt = config.dt;
        let mut g = vec![0.0; h * h];
        for k in 0..h {
            for i in 0..=k {
                g[k * h + i] = dt * dt * ((k - i) as f64 + 0.5);
            }
        }
        let s_pos: Vec<f64> = (0..h).map(|k| 1.0 / (dt * dt * (k as f64 + 0.5))).collect();
        let gs: Vec<f64> = (0..h * h).map(|n| g[n] * s_pos[n / h]).collect();
        let weights = |base: f64| -> Vec<f64> {
            (0..h)
                .map(|k| {
                    if k + 1 == h {
                        base * config.terminal_factor
                    } else {
                        base
                    }
                })
                .collect()
        };
        let w_pos = weights(config.position_weight);
        let w_ang = weights(config.angle_weight);
        let hessian = |w: &[f64]| -> Vec<f64> {
            let mut p = vec![0.0; h * h];
            for i in 0..h {
                for l in 0..h {
                    let gwg: f64 = (0..h).map(|k| g[k * h + i] * w[k] * g[k * h + l]).sum();
                    // (LᵀL)_il = number of k ≥ max(i, l).
                    let ltl = (h - i.max(l)) as f64;
                    let mut v = gwg + config.velocity_weight * dt * dt * ltl;
                    if i == l {
                        v += config.accel_weight;
                    }
                    p[i * h + l] = 2.0 * v;
                }
            }
            p
        };
        let p_xy = hessian(&w_pos);
        let p_theta = hessian(&w_ang);
        let n_rho = (RHO_EXP_MAX - RHO_EXP_MIN + 1) as usize;
        let mut mpc = Self {
            config,
            h,
            g,
            gs,
            s_pos,
            w_pos,
            w_ang,
            p_xy,
            p_theta,
            inverses: vec![None; n_rho],
            rho_exp: RHO_START_EXP,
            x: vec![0.0; 3 * h],
            z_a: vec![0.0; 3 * h],
            z_v: vec![0.0; 3 * h],
            y_a: vec![0.0; 3 * h],
            y_v: vec![0.0; 3 * h],
            z_p: vec![0.0; 2 * h],
            y_p: vec![0.0; 2 * h],
            c_p: vec![0.0; 2 * h],
            lo_p: vec![f64::NEG_INFINITY; 2 * h],
            hi_p: vec![f64::INFINITY; 2 * h],
            ap: vec![0.0; 2 * h],
            constrained: false,
            frame_angle: 0.0,
            q: vec![0.0; 3 * h],
            rhs: vec![0.0; 3 * h],
            xt: vec![0.0; 3 * h],
            refs: vec![[0.0; 3]; h],
            goal_refs: vec![Pose2::identity(); h],
            predicted: vec![Pose2::identity(); h],
            plan: vec![[0.0; 3]; h],
            warm: false,
            iterations: 0,
        };
        mpc.ensure_inverses(RHO_START_EXP)?;
        Ok(mpc)
    }

    /// The configuration.
    pub fn config(&self) -> &ApproachMpcConfig {
        &self.config
    }

    /// Iterations of the latest solve.
    pub fn last_iterations(&self) -> usize {
        self.iterations
    }

    /// Predicted poses for steps 1..=H of the latest successful solve.
    pub fn predicted(&self) -> &[Pose2] {
        &self.predicted
    }

    /// Planned accelerations (x, y, θ) for steps 0..H of the latest successful solve.
    pub fn planned_accelerations(&self) -> &[[f64; 3]] {
        &self.plan
    }

    /// Forgets the previous solution: the next solve starts cold (e.g. after a new assignment,
    /// whose plan has nothing to do with the last one).
    pub fn reset_warm_start(&mut self) {
        self.warm = false;
    }

    fn ensure_inverses(&mut self, exp: i32) -> Result<(), ApproachError> {
        let slot = (exp - RHO_EXP_MIN) as usize;
        if self.inverses[slot].is_some() {
            return Ok(());
        }
        let h = self.h;
        let rho = rho_of(exp);
        let gs = &self.gs;
        let invert = |p: &[f64], pos: bool| -> Result<Vec<f64>, ApproachError> {
            let m = DMatrix::from_fn(h, h, |i, l| {
                let mut ata = (h - i.max(l)) as f64 + if i == l { 1.0 } else { 0.0 };
                if pos {
                    ata += (0..h).map(|k| gs[k * h + i] * gs[k * h + l]).sum::<f64>();
                }
                p[i * h + l] + rho * ata + if i == l { SIGMA } else { 0.0 }
            });
            let inv = m
                .cholesky()
                .ok_or(ApproachError::NotConverged { iterations: 0 })?
                .inverse();
            Ok((0..h * h).map(|n| inv[(n / h, n % h)]).collect())
        };
        self.inverses[slot] = Some(Inverses {
            xy: invert(&self.p_xy, false)?,
            xy_pos: invert(&self.p_xy, true)?,
            theta: invert(&self.p_theta, false)?,
        });
        Ok(())
    }

    /// Drives towards a fixed goal pose (the reference is the goal at every step).
    pub fn to_goal(
        &mut self,
        state: &MpcState,
        goal_w: &Pose2,
    ) -> Result<ApproachCommand, ApproachError> {
        let mut refs = std::mem::take(&mut self.goal_refs);
        refs.fill(*goal_w);
        let out = self.track(state, &refs);
        self.goal_refs = refs;
        out
    }

    /// Tracks per-step reference poses (`horizon` of them, for steps 1..=H). Allocates nothing
    /// unless the adaptive penalty asks for a ρ not used before.
    pub fn track(
        &mut self,
        state: &MpcState,
        reference: &[Pose2],
    ) -> Result<ApproachCommand, ApproachError> {
        self.solve(state, reference, None)
    }

    /// As [`Self::track`], with every step's position kept inside `corridor`'s box. A corridor
    /// the robot cannot keep to (an empty box, or one out of its reach) ends in
    /// [`ApproachError::EmptyCorridor`] or [`ApproachError::NotConverged`].
    pub fn track_in(
        &mut self,
        state: &MpcState,
        reference: &[Pose2],
        corridor: &Corridor<'_>,
    ) -> Result<ApproachCommand, ApproachError> {
        self.solve(state, reference, Some(corridor))
    }

    fn solve(
        &mut self,
        state: &MpcState,
        reference: &[Pose2],
        corridor: Option<&Corridor<'_>>,
    ) -> Result<ApproachCommand, ApproachError> {
        let c = self.config.clone();
        let h = self.h;
        let prepared = prepare(&c, state, reference, &mut self.refs)?;
        let dt = c.dt;
        let angle = match corridor {
            Some(cor) => {
                if cor.lower.len() != h || cor.upper.len() != h {
                    return Err(ApproachError::ReferenceLength {
                        got: cor.lower.len().min(cor.upper.len()),
                        expected: h,
                    });
                }
                if !cor.angle.is_finite() {
                    return Err(ApproachError::NonFiniteInput("corridor angle"));
                }
                for k in 0..h {
                    for j in 0..2 {
                        let (lo, hi) = (cor.lower[k][j], cor.upper[k][j]);
                        // NaN never opens a bound: it is refused.
                        if lo.is_nan() || hi.is_nan() {
                            return Err(ApproachError::NonFiniteInput("corridor bound"));
                        }
                        if lo > hi {
                            return Err(ApproachError::EmptyCorridor { step: k + 1 });
                        }
                        self.lo_p[j * h + k] = lo;
                        self.hi_p[j * h + k] = hi;
                    }
                }
                cor.angle
            }
            None => 0.0,
        };
        // The problem in the corridor's frame: start, velocity and references turned by −angle.
        let (sin, cos) = angle.sin_cos();
        let to_frame = |x: f64, y: f64| (cos * x + sin * y, -sin * x + cos * y);
        let mut local = prepared;
        (local.p0[0], local.p0[1]) = to_frame(prepared.p0[0], prepared.p0[1]);
        (local.v0[0], local.v0[1]) = to_frame(prepared.v0[0], prepared.v0[1]);
        // Its origin at the robot: the scaled position rows then stay small, and the solver's
        // relative tolerance with them.
        let origin = [local.p0[0], local.p0[1]];
        local.p0[0] = 0.0;
        local.p0[1] = 0.0;
        for r in self.refs.iter_mut() {
            (r[0], r[1]) = to_frame(r[0], r[1]);
            r[0] -= origin[0];
            r[1] -= origin[1];
        }
        if corridor.is_some() {
            for j in 0..2 {
                for k in 0..h {
                    let n = j * h + k;
                    self.lo_p[n] = (self.lo_p[n] - origin[j]) * self.s_pos[k];
                    self.hi_p[n] = (self.hi_p[n] - origin[j]) * self.s_pos[k];
                }
            }
        }
        let constrained = corridor.is_some();
        // Linear cost term per axis: q = 2(Gᵀ W (f − r) + w_v Δt v₀ Lᵀ1).
        for j in 0..3 {
            let w = if j < 2 { &self.w_pos } else { &self.w_ang };
            let (p0, v0) = (local.p0[j], local.v0[j]);
            for i in 0..h {
                let mut s = 0.0;
                for k in i..h {
                    let f = p0 + (k + 1) as f64 * dt * v0;
                    s += self.g[k * h + i] * w[k] * (f - self.refs[k][j]);
                }
                self.q[j * h + i] = 2.0 * (s + c.velocity_weight * dt * v0 * (h - i) as f64);
            }
        }
        for j in 0..2 {
            for k in 0..h {
                let f = local.p0[j] + (k + 1) as f64 * dt * local.v0[j];
                self.c_p[j * h + k] = self.s_pos[k] * f;
            }
        }
        // Constraint offsets (velocity rows scaled by 1/Δt) and limits.
        let c_v = [local.v0[0] / dt, local.v0[1] / dt, local.v0[2] / dt];
        let limits = Limits {
            accel: c.max_accel,
            speed: c.max_speed / dt,
            alpha: c.max_angular_accel,
            omega: c.max_angular_speed / dt,
        };
        if self.warm {
            // The previous solution, shifted by a step and turned into this solve's frame (the
            // disks do not depend on the frame; the boxes' duals are kept only in the same
            // kind of solve).
            let turn = self.frame_angle - angle;
            let (st, ct) = turn.sin_cos();
            for v in [&mut self.x, &mut self.y_a, &mut self.y_v] {
                for j in 0..3 {
                    let axis = &mut v[j * h..(j + 1) * h];
                    axis.copy_within(1.., 0);
                    axis[h - 1] = 0.0;
                }
                for k in 0..h {
                    let (a, b) = (v[k], v[h + k]);
                    v[k] = ct * a - st * b;
                    v[h + k] = st * a + ct * b;
                }
            }
            if constrained && self.constrained {
                for j in 0..2 {
                    let axis = &mut self.y_p[j * h..(j + 1) * h];
                    axis.copy_within(1.., 0);
                    axis[h - 1] = 0.0;
                }
            } else {
                self.y_p.fill(0.0);
            }
        } else {
            self.x.fill(0.0);
            self.y_a.fill(0.0);
            self.y_v.fill(0.0);
            self.y_p.fill(0.0);
        }
        self.constrained = constrained;
        self.frame_angle = angle;
        // z starts at the projection of A x + c.
        for j in 0..3 {
            let mut acc = c_v[j];
            for k in 0..h {
                acc += self.x[j * h + k];
                self.z_a[j * h + k] = self.x[j * h + k];
                self.z_v[j * h + k] = acc;
            }
        }
        limits.project(&mut self.z_a, &mut self.z_v, h);
        if constrained {
            for j in 0..2 {
                let r = j * h..(j + 1) * h;
                mat_vec(&self.gs, &self.x[r.clone()], &mut self.z_p[r]);
            }
            self.project_positions();
        }

        let tol = c.tolerance;
        let mut converged = false;
        let mut it = 0;
        let mut next_adapt = FIRST_ADAPT;
        // Every solve starts from the same ρ: measured on closed-loop drives, that converges in
        // fewer iterations than carrying the last solve's adapted ρ over.
        self.rho_exp = RHO_START_EXP;
        while it < c.max_iterations {
            self.ensure_inverses(self.rho_exp)?;
            let rho = rho_of(self.rho_exp);
            self.iterate(rho, &c_v, &limits);
            it += 1;
            if it % CHECK_EVERY == 0 || it == c.max_iterations {
                let r = self.residuals(&c_v);
                let eps_p = tol + tol * r.prim_scale;
                let eps_d = tol + tol * r.dual_scale;
                if r.prim <= eps_p && r.dual <= eps_d {
                    converged = true;
                    break;
                }
                let balance = ((r.prim / r.prim_scale.max(1e-12))
                    / (r.dual / r.dual_scale.max(1e-12)).max(1e-300))
                .sqrt();
                // ρ moves rarely (on a schedule whose gaps double): each change restarts the
                // ADMM's convergence, and changing it at every check can cycle for ever.
                if it >= next_adapt
                    && balance.is_finite()
                    && !(1.0 / RHO_CHANGE_FACTOR..=RHO_CHANGE_FACTOR).contains(&balance)
                {
                    next_adapt = 2 * it;
                    let target = rho * balance;
                    let exp = (2.0 * target.log10()).round() as i32;
                    self.rho_exp = exp.clamp(RHO_EXP_MIN, RHO_EXP_MAX);
                }
            }
        }
        self.iterations = it;
        if !converged {
            self.warm = false;
            return Err(ApproachError::NotConverged { iterations: it });
        }
        self.warm = true;
        let to_world = |x: f64, y: f64| (cos * x - sin * y, sin * x + cos * y);
        for k in 0..h {
            let (ax, ay) = to_world(self.x[k], self.x[h + k]);
            self.plan[k] = [ax, ay, self.x[2 * h + k]];
        }
        for k in 0..h {
            let mut p = [0.0; 3];
            for (j, pj) in p.iter_mut().enumerate() {
                let f = local.p0[j] + (k + 1) as f64 * dt * local.v0[j];
                let gu: f64 = (0..=k).map(|i| self.g[k * h + i] * self.x[j * h + i]).sum();
                *pj = f + gu;
            }
            let (px, py) = to_world(p[0] + origin[0], p[1] + origin[1]);
            self.predicted[k] = Pose2::new(px, py, p[2]);
        }
        Ok(command_from(&c, state, &prepared, self.plan[0]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::approach::reference_along_waypoints;
    use geometry::{Vec2, wrap_angle};

    /// Applies the velocity commands exactly (velocity-input robot) and checks the limits.
    fn simulate(mpc: &mut ApproachMpc, start: MpcState, goal: Pose2, steps: usize) -> MpcState {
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
            s = MpcState {
                pose_w: Pose2::new(p.x, p.y, th),
                velocity_w: cmd.velocity_w,
                omega: cmd.omega,
            };
        }
        s
    }

    #[test]
    fn reaches_goal_within_limits() {
        let mut mpc = ApproachMpc::new(ApproachMpcConfig::default()).unwrap();
        let goal = Pose2::new(1.2, -0.6, 2.5);
        let end = simulate(&mut mpc, MpcState::default(), goal, 100);
        assert!((end.pose_w.position() - goal.position()).norm() < 0.005);
        assert!(wrap_angle(end.pose_w.theta - goal.theta).abs() < 0.01);
        assert!(end.velocity_w.norm() < 0.01);
    }

    #[test]
    fn turns_the_short_way() {
        let mut mpc = ApproachMpc::new(ApproachMpcConfig::default()).unwrap();
        let start = MpcState {
            pose_w: Pose2::new(0.0, 0.0, 3.0),
            ..MpcState::default()
        };
        let cmd = mpc.to_goal(&start, &Pose2::new(0.0, 0.0, -3.0)).unwrap();
        // From 3.0 to −3.0 rad the short way is counter-clockwise through π.
        assert!(cmd.omega > 0.0);
    }

    #[test]
    fn excessive_start_velocity_is_projected() {
        let mut mpc = ApproachMpc::new(ApproachMpcConfig::default()).unwrap();
        let start = MpcState {
            velocity_w: Vec2::new(2.0, 0.0),
            ..MpcState::default()
        };
        let cmd = mpc.to_goal(&start, &Pose2::new(1.0, 0.0, 0.0)).unwrap();
        assert!(cmd.velocity_w.norm() <= 0.3 + 1e-6);
    }

    #[test]
    fn follows_waypoints() {
        let mut mpc = ApproachMpc::new(ApproachMpcConfig::default()).unwrap();
        let wps = [
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(0.6, 0.0, 0.0),
            Pose2::new(0.6, 0.6, 1.0),
        ];
        let c = mpc.config().clone();
        let mut s = MpcState::default();
        let mut reference = vec![Pose2::identity(); c.horizon];
        let mut max_dev: f64 = 0.0;
        for _ in 0..150 {
            reference_along_waypoints(&wps, &s.pose_w, 0.2, c.dt, &mut reference).unwrap();
            let cmd = mpc.track(&s, &reference).unwrap();
            let a = (cmd.velocity_w - s.velocity_w) / c.dt;
            let p = s.pose_w.position() + s.velocity_w * c.dt + a * (0.5 * c.dt * c.dt);
            let th = s.pose_w.theta + 0.5 * (s.omega + cmd.omega) * c.dt;
            s = MpcState {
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
        let mut mpc = ApproachMpc::new(ApproachMpcConfig::default()).unwrap();
        let r = mpc.track(&MpcState::default(), &[Pose2::identity(); 3]);
        assert!(matches!(r, Err(ApproachError::ReferenceLength { .. })));
        let bad = ApproachMpcConfig {
            horizon: 0,
            ..ApproachMpcConfig::default()
        };
        assert!(ApproachMpc::new(bad).is_err());
    }
}
