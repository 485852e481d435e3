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

use crate::slide::{self, Anchor, SlideProblem, SlideScales, SlideSupport};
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
    /// `1 / m_eff²`, to measure velocity changes without a division in the sweep.
    pub inv_m_eff2: f64,
    /// Accumulated impulse, object frame (warm start).
    pub lambda: Vec2,
}

/// Sum of all support-point impulses (object frame) and their moment: what the warm start
/// applies. Recomputed exactly at the end of every sweep, so it never drifts from the impulses.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct FrictionSum {
    pub force: Vec2,
    pub torque: f64,
}

/// The grip of one robot's wheels: drives the body velocity (world frame) to `target` with an
/// impulse in the disc `‖λ‖ ≤ F_traction dt`. Effective mass is the robot mass (the impulse acts
/// at the centre).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Drive {
    pub target: Vec2,
    pub cap: f64,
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
    sum: &FrictionSum,
    contacts: &[NormalContact],
    drives: &[Drive],
    vel: &mut Velocities,
) {
    vel.obj_v += sum.force * vel.inv_m;
    vel.obj_w += sum.torque * vel.inv_i;
    for (v, d) in vel.robot_v.iter_mut().zip(drives) {
        *v += d.lambda * vel.inv_m_robot;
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

/// Convergence settings of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SolveSettings {
    /// Maximum number of sweeps.
    pub max_iter: usize,
    /// Absolute tolerance: stop when no constraint changes a velocity by more than this, m/s.
    pub tol: f64,
    /// Largest distance of a support point from the centre of mass, m.
    pub reach: f64,
    /// Impulse scale of the whole friction wrench, `μ m g dt` (N·s), and its lever, m.
    pub friction_impulse: f64,
    /// Characteristic lever `√(I/m)`, m.
    pub lever: f64,
    /// Relative tolerance on the net friction wrench while the object clearly slides.
    pub rel_tol: f64,
    /// Speed above which the object counts as clearly sliding, m/s.
    pub sliding_speed: f64,
    /// `Σ c_k ‖r_k‖²` with `c_k = cap_k / Σ cap` (m²), for the rigid stick correction.
    pub stick_j: f64,
    /// `Σ c_k r_k` (m): zero when the bounds are proportional to a pressure whose resultant
    /// passes through the mass centre on a floor of one coefficient (then the corrections take
    /// their simpler form); otherwise (patches of other friction) the bounds' centre.
    pub stick_d: Vec2,
}

/// Solves the step's impulses; returns the number of Gauss–Seidel friction sweeps done.
///
/// - An object whose every point moves slower than ~1e-12 m/s after warm start is already solved
///   (zero slip, impulses inside their discs): no sweep.
/// - While not clearly sliding, the two stick candidates ([`stick_correction`]) give an exact
///   zero-slip solution when the load is inside the limit surface.
/// - While the object clearly slides, Newton on its twist ([`slide::solve`]) reaches the sweeps'
///   fixed point and is accepted only if one more Jacobi update of every point would change the
///   *net* friction wrench by less than `rel_tol` of `μ m g` (proved by the bound in
///   [`slide::within`]). Only the net wrench acts on a rigid body, so this bounds the error of
///   the motion, not just of some impulse. After the robot side moved the object, the same bound
///   decides whether the friction needs solving again.
/// - Otherwise (Newton gave up: the object is stopping, or turns about a support point)
///   Gauss–Seidel sweeps (contacts, then support points) until no constraint changes a velocity by
///   more than `tol`, or (sliding) a Jacobi-style residual pass shows the relative criterion
///   above and no contact changed a velocity by more than `rel_tol` of the sliding speed.
pub(crate) fn solve(
    points: &mut [FrictionPoint],
    sum: &mut FrictionSum,
    contacts: &mut [NormalContact],
    drives: &mut [Drive],
    vel: &mut Velocities,
    s: &SolveSettings,
    slide: &mut SlideSupport,
) -> usize {
    let mut sweeps = 0;
    let m_r = 1.0 / vel.inv_m_robot;
    let scales = SlideScales {
        friction_impulse: s.friction_impulse,
        lever: s.lever,
        rel_tol: s.rel_tol,
        sliding_speed: s.sliding_speed,
        reach: s.reach,
    };
    // The Newton iterate whose fixed point the impulses are, while they come from `slide::solve`.
    let mut anchor: Option<Anchor> = None;
    let mut newton_failed = false;
    for _ in 0..s.max_iter {
        // The robot-side constraints (wheel grip, disc contacts) are few and cheap: settle them
        // against the current friction before paying for a friction sweep (block Gauss–Seidel).
        let mut max_dv = robot_pass(contacts, drives, vel, m_r);
        for _ in 1..ROBOT_PASSES {
            if robot_pass(contacts, drives, vel, m_r) <= s.tol {
                break;
            }
        }
        let speed = vel.obj_v.norm() + vel.obj_w.abs() * s.reach;
        if speed <= 1e-12 {
            if max_dv <= s.tol {
                break;
            }
            continue;
        }
        let sliding = speed > s.sliding_speed;
        if !sliding && stick_correction(points, sum, vel, s) {
            anchor = None;
            continue; // the object is at rest now; settle the robot side against that
        }
        // Contact changes count relative to the sliding speed too: they are re-solved next step
        // from this step's impulses anyway.
        if sliding && max_dv <= s.tol.max(s.rel_tol * speed) {
            let settled = match anchor {
                // Bounded without a pass over the points (see `slide::within`).
                Some(a) => slide::within(
                    &slide.bound,
                    &a,
                    &scales,
                    [vel.obj_v.x, vel.obj_v.y, vel.obj_w],
                ),
                // After Gauss–Seidel sweeps (Newton gave up this step).
                None if newton_failed => wrench_residual(points, vel, s) <= s.rel_tol,
                // Nothing yet: the first Newton evaluation is the check.
                None => false,
            };
            if settled {
                break;
            }
        }
        if sliding && !newton_failed {
            let problem = SlideProblem {
                m: 1.0 / vel.inv_m,
                i: 1.0 / vel.inv_i,
                free: [
                    vel.obj_v.x - sum.force.x * vel.inv_m,
                    vel.obj_v.y - sum.force.y * vel.inv_m,
                    vel.obj_w - sum.torque * vel.inv_i,
                ],
                start: [vel.obj_v.x, vel.obj_v.y, vel.obj_w],
            };
            if let Some(sol) = slide::solve(slide, &problem, &scales) {
                for (p, (lx, ly)) in points.iter_mut().zip(slide.impulses()) {
                    p.lambda = Vec2::new(lx, ly);
                }
                *sum = FrictionSum {
                    force: Vec2::new(sol.sum[0], sol.sum[1]),
                    torque: sol.sum[2],
                };
                vel.obj_v = Vec2::new(sol.twist[0], sol.twist[1]);
                vel.obj_w = sol.twist[2];
                anchor = Some(sol.anchor);
                continue; // settle the robot side against the new friction
            }
            newton_failed = true;
        }
        anchor = None;
        max_dv = max_dv.max(friction_sweep(points, sum, vel));
        sweeps += 1;
        if max_dv <= s.tol {
            break;
        }
    }
    sweeps
}

/// Rigid stick correction: tries to bring the object exactly to rest with one impulse change per
/// point that is rigid in shape, `Δλ_k = c_k (α + β ⊥r_k)`, `c_k = cap_k / Σ cap`. With
/// `d = Σ c_k r_k` and `J = Σ c_k ‖r_k‖²`, `Σ Δλ_k = α + β ⊥d` and
/// `Σ r_k × Δλ_k = d × α + β J`, so ([`rigid_coefficients`]) the change that cancels the momentum
/// `(m v, I ω)` exactly is `β = (L − d × P) / (J − ‖d‖²)`, `α = P − β ⊥d` with `P = −m v`,
/// `L = −I ω`; where the support's first moment vanishes (`d = 0`: one floor coefficient) that is
/// `α = −m v`, `β = −I ω / J`. Accepted only when every new impulse stays inside its disc: zero
/// slip with admissible impulses *is* a solution of the friction problem (the one Gauss–Seidel
/// converges to while the object sticks), reached here without the sweep's dependency chain.
/// Otherwise nothing changes and the sweep runs.
fn stick_correction(
    points: &mut [FrictionPoint],
    sum: &mut FrictionSum,
    vel: &mut Velocities,
    s: &SolveSettings,
) -> bool {
    if s.friction_impulse <= 0.0 || s.stick_j <= 0.0 {
        return false;
    }
    let m = 1.0 / vel.inv_m;
    let i = 1.0 / vel.inv_i;
    let uniform = s.stick_d == Vec2::zeros();
    // Normalised by Σ cap: c_k (α + β ⊥r) = cap_k (α' + β' ⊥r) with the primed values below.
    let px = -m * vel.obj_v.x / s.friction_impulse;
    let py = -m * vel.obj_v.y / s.friction_impulse;
    let l = -i * vel.obj_w / s.friction_impulse;
    let [ax, ay, b] = if uniform {
        [px, py, -i * vel.obj_w / (s.stick_j * s.friction_impulse)]
    } else {
        match rigid_coefficients(Vec2::new(px, py), l, s) {
            Some(c) => c,
            None => return false,
        }
    };
    let feasible = points.iter().all(|p| {
        let lx = p.lambda.x + p.cap * (ax - b * p.r.y);
        let ly = p.lambda.y + p.cap * (ay + b * p.r.x);
        lx * lx + ly * ly <= p.cap * p.cap
    });
    if !feasible {
        return rigid_distribution(points, sum, vel, s, [ax, ay, b]);
    }
    for p in points.iter_mut() {
        p.lambda.x += p.cap * (ax - b * p.r.y);
        p.lambda.y += p.cap * (ay + b * p.r.x);
    }
    if uniform {
        sum.force += Vec2::new(ax, ay) * s.friction_impulse;
        sum.torque += b * s.stick_j * s.friction_impulse;
    } else {
        sum.force += Vec2::new(px, py) * s.friction_impulse;
        sum.torque += l * s.friction_impulse;
    }
    vel.obj_v = Vec2::zeros();
    vel.obj_w = 0.0;
    true
}

/// `[α, β]` (as `[α_x, α_y, β]`) of the rigid impulse field `c_k (α + β ⊥r_k)` whose sum is `p`
/// and whose moment is `l` (both over `Σ cap`); `None` when the bounds sit on one point.
fn rigid_coefficients(p: Vec2, l: f64, s: &SolveSettings) -> Option<[f64; 3]> {
    let d = s.stick_d;
    let spread = s.stick_j - d.norm_squared();
    if spread.is_nan() || spread <= 0.0 {
        return None;
    }
    let b = (l - cross2(d, p)) / spread;
    Some([p.x + b * d.y, p.y - b * d.x, b])
}

/// Second stick candidate, tried when the rigid correction of the warm start leaves a disc: the
/// whole friction impulse the object needs to stop, spread rigidly over the support,
/// `λ_k = cap_k (α + β ⊥r_k)` with `(α, β)` giving the total (the warm start's sum plus the
/// correction `[ax, ay, b]`, in the same normalised units as [`stick_correction`]; the
/// coefficients are linear in the total). Gauss–Seidel leaves the impulses of a stuck object
/// unevenly loaded (the first points in the sweep order saturate), so the correction of the warm
/// start often fails although the load is well inside the limit surface; this candidate does not
/// depend on that history. Accepted only when every impulse lies in its disc (then it is an exact
/// solution: zero slip, admissible impulses, the required total); the sum is recomputed from the
/// new impulses.
fn rigid_distribution(
    points: &mut [FrictionPoint],
    sum: &mut FrictionSum,
    vel: &mut Velocities,
    s: &SolveSettings,
    [ax, ay, b]: [f64; 3],
) -> bool {
    let (px, py, pb) = if s.stick_d == Vec2::zeros() {
        (
            sum.force.x / s.friction_impulse + ax,
            sum.force.y / s.friction_impulse + ay,
            sum.torque / (s.stick_j * s.friction_impulse) + b,
        )
    } else {
        let Some([sx, sy, sb]) = rigid_coefficients(
            sum.force / s.friction_impulse,
            sum.torque / s.friction_impulse,
            s,
        ) else {
            return false;
        };
        (sx + ax, sy + ay, sb + b)
    };
    // Unit discs: the candidate impulse over its cap.
    let feasible = points.iter().all(|p| {
        let lx = px - pb * p.r.y;
        let ly = py + pb * p.r.x;
        lx * lx + ly * ly <= 1.0
    });
    if !feasible {
        return false;
    }
    let (mut sx, mut sy, mut st) = (0.0, 0.0, 0.0);
    for p in points.iter_mut() {
        let lx = p.cap * (px - pb * p.r.y);
        let ly = p.cap * (py + pb * p.r.x);
        p.lambda = Vec2::new(lx, ly);
        sx += lx;
        sy += ly;
        st += p.r.x * ly - p.r.y * lx;
    }
    *sum = FrictionSum {
        force: Vec2::new(sx, sy),
        torque: st,
    };
    vel.obj_v = Vec2::zeros();
    vel.obj_w = 0.0;
    true
}

/// Most robot-side passes per outer iteration.
const ROBOT_PASSES: usize = 8;

/// One pass over the wheel-grip and contact constraints; returns the largest velocity change.
fn robot_pass(
    contacts: &mut [NormalContact],
    drives: &mut [Drive],
    vel: &mut Velocities,
    m_r: f64,
) -> f64 {
    let mut max_dv = 0.0f64;
    for (v, d) in vel.robot_v.iter_mut().zip(drives.iter_mut()) {
        let mut l = d.lambda + (d.target - *v) * m_r;
        let n2 = l.norm_squared();
        if n2 > d.cap * d.cap {
            l *= d.cap / n2.sqrt();
        }
        let dl = l - d.lambda;
        d.lambda = l;
        *v += dl * vel.inv_m_robot;
        max_dv = max_dv.max(dl.norm() * vel.inv_m_robot);
    }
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
    max_dv
}

/// Relative change of the net friction wrench one Jacobi update from the current velocity would
/// make (force over `μ m g dt`, torque over `μ m g dt · lever`). Every point is independent here,
/// so the loop vectorises and has no long dependency chain.
fn wrench_residual(points: &[FrictionPoint], vel: &Velocities, s: &SolveSettings) -> f64 {
    let (vx, vy, w) = (vel.obj_v.x, vel.obj_v.y, vel.obj_w);
    let (mut fx, mut fy, mut tau) = (0.0, 0.0, 0.0);
    for p in points {
        let (rx, ry) = (p.r.x, p.r.y);
        let mut lx = p.lambda.x - (vx - ry * w) * p.m_eff;
        let mut ly = p.lambda.y - (vy + rx * w) * p.m_eff;
        let n2 = lx * lx + ly * ly;
        // Branch-free projection scale so the loop vectorises (n2 = 0 gives ∞ → 1).
        let sc = (p.cap * p.cap / n2).min(1.0).sqrt();
        lx = lx * sc - p.lambda.x;
        ly = ly * sc - p.lambda.y;
        fx += lx;
        fy += ly;
        tau += rx * ly - ry * lx;
    }
    let f = (fx * fx + fy * fy).sqrt() / s.friction_impulse;
    let t = tau.abs() / (s.friction_impulse * s.lever);
    f.max(t)
}

/// One Gauss–Seidel sweep over the support points; returns the largest velocity change made.
///
/// The body velocity lives in locals for the whole sweep: the sweep is one long dependency chain
/// (each point sees its predecessors' impulses), so keeping it in registers is what sets the speed.
fn friction_sweep(
    points: &mut [FrictionPoint],
    sum: &mut FrictionSum,
    vel: &mut Velocities,
) -> f64 {
    let (mut vx, mut vy, mut w) = (vel.obj_v.x, vel.obj_v.y, vel.obj_w);
    let (mut sx, mut sy, mut st) = (0.0, 0.0, 0.0);
    let (inv_m, inv_i) = (vel.inv_m, vel.inv_i);
    let mut max_d2 = 0.0f64; // largest (Δλ / m_eff)²
    for p in points.iter_mut() {
        let (rx, ry) = (p.r.x, p.r.y);
        let ux = vx - ry * w;
        let uy = vy + rx * w;
        let mut lx = p.lambda.x - ux * p.m_eff;
        let mut ly = p.lambda.y - uy * p.m_eff;
        let n2 = lx * lx + ly * ly;
        let cap = p.cap;
        if n2 > cap * cap {
            let s = cap / n2.sqrt();
            lx *= s;
            ly *= s;
        }
        let dx = lx - p.lambda.x;
        let dy = ly - p.lambda.y;
        p.lambda = Vec2::new(lx, ly);
        sx += lx;
        sy += ly;
        st += rx * ly - ry * lx;
        vx += dx * inv_m;
        vy += dy * inv_m;
        w += (rx * dy - ry * dx) * inv_i;
        let d2 = (dx * dx + dy * dy) * p.inv_m_eff2;
        if d2 > max_d2 {
            max_d2 = d2;
        }
    }
    vel.obj_v = Vec2::new(vx, vy);
    vel.obj_w = w;
    *sum = FrictionSum {
        force: Vec2::new(sx, sy),
        torque: st,
    };
    max_d2.sqrt()
}
