//! Projected Gauss–Seidel on velocity-level impulses: Coulomb friction at the object's support
//! points (true stiction) and the non-penetration of robot discs.
//!
//! Friction: each support point `k` gets a 2-D impulse `λ_k` in the disc `‖λ_k‖ ≤ μ N_k dt`.
//! A sweep updates `λ_k ← proj(λ_k − m_k u_k)` with `u_k` the current slip velocity of the point
//! and the scalar effective mass `m_k = 1/(1/m + ‖r_k‖²/I)` — the smallest effective mass over
//! all directions, so every local update is non-expansive (never adds kinetic energy), and its
//! fixed point has the friction impulse exactly opposite the slip wherever a point slides (a full
//! 2 × 2 effective mass followed by a Euclidean projection would tilt it). Impulses are kept in the
//! object frame and warm-start the next step, so a stuck object under a constant load stays exactly
//! at rest instead of creeping.
//!
//! Contacts: a frictionless normal impulse `λ ≥ 0` per robot-disc/edge and robot/robot overlap,
//! driving the normal separation velocity to a Baumgarte bias that removes the overlap beyond a
//! slop. Normals pass through the disc centres, so contacts exert no torque on robots.

use geometry::{Vec2, cross2};

/// A support point as the solver sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FrictionPoint {
    /// Lever from the centre of mass, object frame.
    pub r: Vec2,
    /// Impulse bound `μ N dt`.
    pub cap: f64,
    /// Scalar effective mass.
    pub m_eff: f64,
    /// Accumulated impulse, object frame (warm start).
    pub lambda: Vec2,
}

/// What the robot disc touches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Other {
    /// The object, at lever `r` (object frame) with the normal `n_s` in the object frame.
    Object {
        /// Lever of the contact point from the centre of mass, object frame.
        r: Vec2,
        /// The normal in the object frame.
        n_s: Vec2,
    },
    /// Another robot.
    Robot(usize),
}

/// One non-penetration constraint; `n` (world) points from the other body towards the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct NormalContact {
    pub robot: usize,
    pub other: Other,
    pub n: Vec2,
    /// Target separation velocity, m/s (≥ 0).
    pub bias: f64,
    pub m_eff: f64,
    pub lambda: f64,
    /// Slot in the warm-start table.
    pub key: usize,
}

/// Velocities the solver works on: the object's in its own frame, the robots' in the world frame.
pub(crate) struct Velocities<'a> {
    pub obj_v: Vec2,
    pub obj_w: f64,
    pub inv_m: f64,
    pub inv_i: f64,
    pub robot_v: &'a mut [Vec2],
    pub inv_m_robot: f64,
}

impl Velocities<'_> {
    #[inline]
    fn apply_friction(&mut self, r: Vec2, p: Vec2) {
        self.obj_v += p * self.inv_m;
        self.obj_w += cross2(r, p) * self.inv_i;
    }
}

/// Applies the warm-start impulses of all constraints.
pub(crate) fn warm_start(
    points: &[FrictionPoint],
    contacts: &[NormalContact],
    vel: &mut Velocities,
) {
    for p in points {
        vel.apply_friction(p.r, p.lambda);
    }
    for c in contacts {
        apply_contact(c, c.lambda, vel);
    }
}

#[inline]
fn apply_contact(c: &NormalContact, dl: f64, vel: &mut Velocities) {
    vel.robot_v[c.robot] += c.n * (dl * vel.inv_m_robot);
    match c.other {
        Other::Object { r, n_s } => vel.apply_friction(r, -n_s * dl),
        Other::Robot(j) => vel.robot_v[j] -= c.n * (dl * vel.inv_m_robot),
    }
}

#[inline]
fn separation_velocity(c: &NormalContact, vel: &Velocities) -> f64 {
    let vr = vel.robot_v[c.robot].dot(&c.n);
    match c.other {
        Other::Object { r, n_s } => {
            let u = vel.obj_v + Vec2::new(-r.y, r.x) * vel.obj_w;
            vr - u.dot(&n_s)
        }
        Other::Robot(j) => vr - vel.robot_v[j].dot(&c.n),
    }
}

/// Runs up to `max_iter` sweeps; returns the number of sweeps done. Stops early when no
/// constraint changed a velocity by more than `tol` (m/s) during a sweep.
pub(crate) fn solve(
    points: &mut [FrictionPoint],
    contacts: &mut [NormalContact],
    vel: &mut Velocities,
    max_iter: usize,
    tol: f64,
) -> usize {
    for it in 0..max_iter {
        let mut max_dv = 0.0f64;
        for c in contacts.iter_mut() {
            let vn = separation_velocity(c, vel);
            let new = (c.lambda + c.m_eff * (c.bias - vn)).max(0.0);
            let dl = new - c.lambda;
            if dl != 0.0 {
                c.lambda = new;
                apply_contact(c, dl, vel);
                max_dv = max_dv.max(dl.abs() / c.m_eff);
            }
        }
        for p in points.iter_mut() {
            let u = vel.obj_v + Vec2::new(-p.r.y, p.r.x) * vel.obj_w;
            let mut l = p.lambda - u * p.m_eff;
            let n2 = l.norm_squared();
            if n2 > p.cap * p.cap {
                l *= p.cap / n2.sqrt();
            }
            let dl = l - p.lambda;
            p.lambda = l;
            vel.apply_friction(p.r, dl);
            let d2 = dl.norm_squared();
            if d2 > max_dv * max_dv * p.m_eff * p.m_eff {
                max_dv = d2.sqrt() / p.m_eff;
            }
        }
        if max_dv <= tol {
            return it + 1;
        }
    }
    max_iter
}
