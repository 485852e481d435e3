//! The friction problem of a clearly sliding object solved in its three twist coordinates.
//!
//! With the robot-side impulses fixed, the object's friction step is the convex problem
//! `min_ν ½‖ν − ν₀‖²_M + Σ_k cap_k ‖u_k(ν)‖` over the end-of-step twist `ν = (v, ω)`
//! (object frame, `u_k = v + ω ⊥r_k` the slip of support point `k`, `ν₀` the twist without
//! friction). Wherever every point slips (`u_k ≠ 0`: the object slides and no support point sits
//! at the instantaneous centre of rotation) its minimiser, with `λ_k = −cap_k û_k`, is exactly
//! the fixed point that projected Gauss–Seidel converges to: `λ_k − m_k u_k` points along `−û_k`
//! and beyond the disc, so its projection is `λ_k` again. The problem is smooth there, so Newton's
//! method reaches that fixed point in one or two steps from the previous step's twist, and each
//! step is one pass over the points without the sweep's dependency chain (it vectorises).
//!
//! The answer is accepted only when it provably passes the solver's sliding criterion (see
//! [`accept`]); otherwise nothing is changed and the Gauss–Seidel sweeps run as before.

/// The support in structure-of-arrays form, plus the constants of the acceptance bound.
#[derive(Debug, Clone)]
pub(crate) struct SlideSupport {
    rx: Vec<f64>,
    ry: Vec<f64>,
    cap: Vec<f64>,
    /// Scalar effective masses and lever lengths `‖r_k‖`.
    m: Vec<f64>,
    rn: Vec<f64>,
    /// Impulses `−cap_k û_k` of the last evaluation, object frame.
    lx: Vec<f64>,
    ly: Vec<f64>,
    /// Constants of the acceptance bound.
    pub(crate) bound: Bound,
}

/// `Σ m_k`, `Σ m_k ‖r_k‖`, `Σ m_k ‖r_k‖²` with `m_k` the points' scalar effective masses.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Bound {
    sum_m: f64,
    sum_mr: f64,
    sum_mr2: f64,
}

impl SlideSupport {
    /// `points`: (lever, cap, scalar effective mass) per support point.
    pub(crate) fn new(points: impl Iterator<Item = (f64, f64, f64, f64)>) -> Self {
        let mut s = Self {
            rx: Vec::new(),
            ry: Vec::new(),
            cap: Vec::new(),
            m: Vec::new(),
            rn: Vec::new(),
            lx: Vec::new(),
            ly: Vec::new(),
            bound: Bound::default(),
        };
        for (rx, ry, cap, m_eff) in points {
            let r = (rx * rx + ry * ry).sqrt();
            s.rx.push(rx);
            s.ry.push(ry);
            s.cap.push(cap);
            s.m.push(m_eff);
            s.rn.push(r);
            s.bound.sum_m += m_eff;
            s.bound.sum_mr += m_eff * r;
            s.bound.sum_mr2 += m_eff * r * r;
        }
        s.lx = vec![0.0; s.rx.len()];
        s.ly = vec![0.0; s.rx.len()];
        s
    }

    /// Sets point `k`'s impulse bound (the floor under it changed).
    pub(crate) fn set_cap(&mut self, k: usize, cap: f64) {
        self.cap[k] = cap;
    }

    /// The impulses of the last successful solve, object frame.
    pub(crate) fn impulses(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.lx.iter().copied().zip(self.ly.iter().copied())
    }
}

/// Friction part of the objective at one twist: value, gradient, Hessian (upper triangle
/// `[xx, xy, xw, yy, yw, ww]`) and the smallest squared slip.
#[derive(Debug, Clone, Copy)]
struct Eval {
    f: f64,
    g: [f64; 3],
    h: [f64; 6],
    min_n2: f64,
    /// `Σ w_k`, `Σ w_k ‖r_k‖`, `Σ w_k ‖r_k‖²` with `w_k = min(m_k, cap_k / ‖u_k‖)`.
    tight: [f64; 3],
}

/// Lanes of the evaluation. Fixed (not the machine's vector width) so that the summation order,
/// and therefore every bit of the result, is the same on every machine.
const LANES: usize = 4;

/// One pass over the points at twist `(x, y, w)`; stores `λ_k = −cap_k û_k`.
#[inline(always)]
fn eval_body(sup: &mut SlideSupport, x: f64, y: f64, w: f64) -> Eval {
    let n = sup.rx.len();
    let mut acc = [[0.0f64; LANES]; 13];
    let mut min_n2 = [f64::INFINITY; LANES];
    let chunks = n / LANES;
    for c in 0..chunks {
        let b = c * LANES;
        let rx: &[f64; LANES] = sup.rx[b..b + LANES].try_into().expect("chunk of LANES");
        let ry: &[f64; LANES] = sup.ry[b..b + LANES].try_into().expect("chunk of LANES");
        let cap: &[f64; LANES] = sup.cap[b..b + LANES].try_into().expect("chunk of LANES");
        let mk: &[f64; LANES] = sup.m[b..b + LANES].try_into().expect("chunk of LANES");
        let rn: &[f64; LANES] = sup.rn[b..b + LANES].try_into().expect("chunk of LANES");
        let lx: &mut [f64; LANES] = (&mut sup.lx[b..b + LANES])
            .try_into()
            .expect("chunk of LANES");
        let ly: &mut [f64; LANES] = (&mut sup.ly[b..b + LANES])
            .try_into()
            .expect("chunk of LANES");
        for l in 0..LANES {
            let ux = x - ry[l] * w;
            let uy = y + rx[l] * w;
            let n2 = ux * ux + uy * uy;
            let inv = 1.0 / n2.sqrt();
            let q = cap[l] * inv;
            let h = q * inv * inv;
            let b3 = rx[l] * ux + ry[l] * uy;
            lx[l] = -q * ux;
            ly[l] = -q * uy;
            acc[0][l] += q * n2;
            acc[1][l] += q * ux;
            acc[2][l] += q * uy;
            acc[3][l] += q * (rx[l] * uy - ry[l] * ux);
            acc[4][l] += h * uy * uy;
            acc[5][l] -= h * uy * ux;
            acc[6][l] -= h * uy * b3;
            acc[7][l] += h * ux * ux;
            acc[8][l] += h * ux * b3;
            acc[9][l] += h * b3 * b3;
            let wk = mk[l].min(q);
            let wr = wk * rn[l];
            acc[10][l] += wk;
            acc[11][l] += wr;
            acc[12][l] += wr * rn[l];
            min_n2[l] = min_n2[l].min(n2);
        }
    }
    finish(sup, x, y, w, chunks * LANES, &acc, &min_n2)
}

/// The points after the last full chunk, then the fixed-order reduction of the lanes.
#[inline(always)]
fn finish(
    sup: &mut SlideSupport,
    x: f64,
    y: f64,
    w: f64,
    from: usize,
    acc: &[[f64; LANES]; 13],
    min_lanes: &[f64; LANES],
) -> Eval {
    let mut t = [0.0f64; 13];
    let mut tail_min = f64::INFINITY;
    for k in from..sup.rx.len() {
        let (rx, ry) = (sup.rx[k], sup.ry[k]);
        let ux = x - ry * w;
        let uy = y + rx * w;
        let n2 = ux * ux + uy * uy;
        let inv = 1.0 / n2.sqrt();
        let q = sup.cap[k] * inv;
        let h = q * inv * inv;
        let b3 = rx * ux + ry * uy;
        sup.lx[k] = -q * ux;
        sup.ly[k] = -q * uy;
        t[0] += q * n2;
        t[1] += q * ux;
        t[2] += q * uy;
        t[3] += q * (rx * uy - ry * ux);
        t[4] += h * uy * uy;
        t[5] -= h * uy * ux;
        t[6] -= h * uy * b3;
        t[7] += h * ux * ux;
        t[8] += h * ux * b3;
        t[9] += h * b3 * b3;
        let wk = sup.m[k].min(q);
        let wr = wk * sup.rn[k];
        t[10] += wk;
        t[11] += wr;
        t[12] += wr * sup.rn[k];
        tail_min = tail_min.min(n2);
    }
    for (ti, a) in t.iter_mut().zip(acc) {
        *ti += (a[0] + a[1]) + (a[2] + a[3]);
    }
    let m = min_lanes.iter().fold(tail_min, |a, &b| a.min(b));
    Eval {
        f: t[0],
        g: [t[1], t[2], t[3]],
        h: [t[4], t[5], t[6], t[7], t[8], t[9]],
        min_n2: m,
        tight: [t[10], t[11], t[12]],
    }
}

/// [`eval_body`] with 256-bit vectors: the same operations in the same order per lane (no FMA,
/// the same final reduction), hence bit-identical results.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn eval_avx(sup: &mut SlideSupport, x: f64, y: f64, w: f64) -> Eval {
    use std::arch::x86_64::*;
    let n = sup.rx.len();
    let chunks = n / LANES;
    let (vx, vy, vw) = (_mm256_set1_pd(x), _mm256_set1_pd(y), _mm256_set1_pd(w));
    let one = _mm256_set1_pd(1.0);
    let sign = _mm256_set1_pd(-0.0);
    let mut acc = [_mm256_setzero_pd(); 13];
    let mut mn = _mm256_set1_pd(f64::INFINITY);
    for c in 0..chunks {
        let b = c * LANES;
        // SAFETY: b + LANES ≤ n for every array (all have length n).
        let (rx, ry, cap) = unsafe {
            (
                _mm256_loadu_pd(sup.rx.as_ptr().add(b)),
                _mm256_loadu_pd(sup.ry.as_ptr().add(b)),
                _mm256_loadu_pd(sup.cap.as_ptr().add(b)),
            )
        };
        // SAFETY: as above.
        let (mk, rn) = unsafe {
            (
                _mm256_loadu_pd(sup.m.as_ptr().add(b)),
                _mm256_loadu_pd(sup.rn.as_ptr().add(b)),
            )
        };
        let ux = _mm256_sub_pd(vx, _mm256_mul_pd(ry, vw));
        let uy = _mm256_add_pd(vy, _mm256_mul_pd(rx, vw));
        let n2 = _mm256_add_pd(_mm256_mul_pd(ux, ux), _mm256_mul_pd(uy, uy));
        let inv = _mm256_div_pd(one, _mm256_sqrt_pd(n2));
        let q = _mm256_mul_pd(cap, inv);
        let h = _mm256_mul_pd(_mm256_mul_pd(q, inv), inv);
        let b3 = _mm256_add_pd(_mm256_mul_pd(rx, ux), _mm256_mul_pd(ry, uy));
        let nq = _mm256_xor_pd(q, sign);
        // SAFETY: as for the loads.
        unsafe {
            _mm256_storeu_pd(sup.lx.as_mut_ptr().add(b), _mm256_mul_pd(nq, ux));
            _mm256_storeu_pd(sup.ly.as_mut_ptr().add(b), _mm256_mul_pd(nq, uy));
        }
        let hy = _mm256_mul_pd(h, uy);
        let hx = _mm256_mul_pd(h, ux);
        let hb = _mm256_mul_pd(h, b3);
        acc[0] = _mm256_add_pd(acc[0], _mm256_mul_pd(q, n2));
        acc[1] = _mm256_add_pd(acc[1], _mm256_mul_pd(q, ux));
        acc[2] = _mm256_add_pd(acc[2], _mm256_mul_pd(q, uy));
        let cr = _mm256_sub_pd(_mm256_mul_pd(rx, uy), _mm256_mul_pd(ry, ux));
        acc[3] = _mm256_add_pd(acc[3], _mm256_mul_pd(q, cr));
        acc[4] = _mm256_add_pd(acc[4], _mm256_mul_pd(hy, uy));
        acc[5] = _mm256_sub_pd(acc[5], _mm256_mul_pd(hy, ux));
        acc[6] = _mm256_sub_pd(acc[6], _mm256_mul_pd(hy, b3));
        acc[7] = _mm256_add_pd(acc[7], _mm256_mul_pd(hx, ux));
        acc[8] = _mm256_add_pd(acc[8], _mm256_mul_pd(hx, b3));
        acc[9] = _mm256_add_pd(acc[9], _mm256_mul_pd(hb, b3));
        // min(m, q) as the scalar `f64::min` (no NaN here: q is finite or the pass is rejected).
        let wk = _mm256_min_pd(mk, q);
        let wr = _mm256_mul_pd(wk, rn);
        acc[10] = _mm256_add_pd(acc[10], wk);
        acc[11] = _mm256_add_pd(acc[11], wr);
        acc[12] = _mm256_add_pd(acc[12], _mm256_mul_pd(wr, rn));
        mn = _mm256_min_pd(mn, n2);
    }
    let mut lanes = [[0.0f64; LANES]; 13];
    for (l, a) in lanes.iter_mut().zip(&acc) {
        // SAFETY: `l` holds exactly four f64.
        unsafe { _mm256_storeu_pd(l.as_mut_ptr(), *a) };
    }
    let mut min_lanes = [0.0f64; LANES];
    // SAFETY: as above.
    unsafe { _mm256_storeu_pd(min_lanes.as_mut_ptr(), mn) };
    finish(sup, x, y, w, chunks * LANES, &lanes, &min_lanes)
}

fn eval(sup: &mut SlideSupport, x: f64, y: f64, w: f64) -> Eval {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU supports AVX (checked just above).
        return unsafe { eval_avx(sup, x, y, w) };
    }
    eval_body(sup, x, y, w)
}

/// Scales of the acceptance criterion.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SlideScales {
    /// `μ m g dt`, N·s, and the lever `√(I/m)`, m.
    pub friction_impulse: f64,
    pub lever: f64,
    /// Relative tolerance on the net friction wrench.
    pub rel_tol: f64,
    /// Below this speed (m/s, `‖v‖ + |ω| reach`) the object does not count as sliding.
    pub sliding_speed: f64,
    pub reach: f64,
}

/// The object's side of the problem for [`solve`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct SlideProblem {
    /// Object mass and moment of inertia.
    pub m: f64,
    pub i: f64,
    /// Twist without friction impulses (object frame).
    pub free: [f64; 3],
    /// Starting guess (object frame): the current twist.
    pub start: [f64; 3],
}

/// Most Newton steps, and most halvings of one step, before handing back to Gauss–Seidel.
const MAX_NEWTON: usize = 6;
const MAX_HALVINGS: usize = 6;

/// The Newton iterate `ν_N` whose fixed point the impulses are, with what [`within`] needs of it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Anchor {
    nu: [f64; 3],
    /// `Σ w_k`, `Σ w_k ‖r_k‖`, `Σ w_k ‖r_k‖²`, `w_k = min(m_k, cap_k / ‖u_k‖)` at `ν_N`.
    tight: [f64; 3],
    /// Half the smallest slip speed at `ν_N`, m/s.
    tau: f64,
}

impl Anchor {
    fn of(nu: [f64; 3], e: &Eval) -> Self {
        Self {
            nu,
            tight: e.tight,
            tau: 0.5 * e.min_n2.sqrt(),
        }
    }
}

/// Acceptance: one Jacobi update of every point from the state `twist` (the criterion the solver
/// applies to a sliding object) changes the net friction wrench by less than `rel_tol` of its
/// scale. At the anchor `ν_N` each `λ_k = −cap_k û_k(ν_N)` is a fixed point of its update; the
/// state differs from it by `δ`, so point `k`'s update starts from
/// `a = −(cap_k + m_k s_k) û_k − m_k J_k δ` (`s_k = ‖u_k(ν_N)‖`), off the fixed point's
/// `−(cap_k + m_k s_k) û_k` by `e_k = m_k ‖J_k δ‖ ≤ m_k (‖δ_v‖ + ‖r_k‖ |δ_ω|)`.
/// - Always (projection is non-expansive) `‖Δλ_k‖ ≤ e_k`.
/// - When `‖J_k δ‖ ≤ s_k / 2`, `a` stays outside the disc and turns by at most
///   `asin(e_k / (cap_k + m_k s_k)) ≤ (π/3) e_k / (cap_k + m_k s_k)`, so
///   `‖Δλ_k‖ ≤ (π/3) ‖J_k δ‖ · cap_k m_k / (cap_k + m_k s_k) ≤ (π/3) ‖J_k δ‖ min(m_k, cap_k / s_k)`.
///   This holds for every point when `‖δ_v‖ + reach |δ_ω| ≤ min_k s_k / 2`.
///
/// Summed (with levers for the torque) either gives a bound that is never below the residual
/// itself, so this is at least as strict as evaluating it.
pub(crate) fn within(b: &Bound, a: &Anchor, p: &SlideScales, twist: [f64; 3]) -> bool {
    let (dx, dy, dw) = (
        twist[0] - a.nu[0],
        twist[1] - a.nu[1],
        (twist[2] - a.nu[2]).abs(),
    );
    let dv = (dx * dx + dy * dy).sqrt();
    let [s0, s1, s2] = if dv + p.reach * dw <= a.tau {
        let k = std::f64::consts::FRAC_PI_3;
        [k * a.tight[0], k * a.tight[1], k * a.tight[2]]
    } else {
        [b.sum_m, b.sum_mr, b.sum_mr2]
    };
    let force = dv * s0 + dw * s1;
    let torque = dv * s1 + dw * s2;
    force <= p.rel_tol * p.friction_impulse && torque <= p.rel_tol * p.friction_impulse * p.lever
}

/// What [`solve`] found.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SlideSolution {
    /// End-of-step twist: the free twist plus what the impulses add (object frame).
    pub twist: [f64; 3],
    /// The Newton iterate the impulses are the fixed point of (see [`within`]).
    pub anchor: Anchor,
    /// Sum of the impulses and their moment (object frame).
    pub sum: [f64; 3],
}

/// Solves the sliding friction problem; on success returns the end-of-step twist and leaves the
/// impulses in `sup` (read them with [`SlideSupport::impulses`]); the twist is exactly the free
/// twist plus what those impulses add. `None` when Newton does not reach an accepted answer
/// (the object stops, or a support point sits at the centre of rotation): then the caller's
/// Gauss–Seidel sweep takes over.
pub(crate) fn solve(
    sup: &mut SlideSupport,
    p: &SlideProblem,
    sc: &SlideScales,
) -> Option<SlideSolution> {
    let (m, i) = (p.m, p.i);
    let [fx, fy, fw] = p.free;
    let bound = sup.bound;
    let grad = |nu: [f64; 3], e: &Eval| {
        [
            m * (nu[0] - fx) + e.g[0],
            m * (nu[1] - fy) + e.g[1],
            i * (nu[2] - fw) + e.g[2],
        ]
    };
    let total = |nu: [f64; 3], e: &Eval| {
        0.5 * m * ((nu[0] - fx).powi(2) + (nu[1] - fy).powi(2))
            + 0.5 * i * (nu[2] - fw).powi(2)
            + e.f
    };
    // Gradient norm in the scales of the criterion.
    let size = |g: [f64; 3]| {
        ((g[0] * g[0] + g[1] * g[1]).sqrt() / sc.friction_impulse)
            .max(g[2].abs() / (sc.friction_impulse * sc.lever))
    };
    let sliding = |nu: [f64; 3]| {
        (nu[0] * nu[0] + nu[1] * nu[1]).sqrt() + nu[2].abs() * sc.reach > sc.sliding_speed
    };
    // The handed-back twist differs from the iterate by δ = −M⁻¹ G.
    let done = |nu: [f64; 3], e: &Eval| SlideSolution {
        twist: [fx - e.g[0] / m, fy - e.g[1] / m, fw - e.g[2] / i],
        anchor: Anchor::of(nu, e),
        sum: [-e.g[0], -e.g[1], -e.g[2]],
    };
    let mut nu = p.start;
    let mut e = eval(sup, nu[0], nu[1], nu[2]);
    if !positive(e.min_n2) || !e.f.is_finite() {
        return None;
    }
    let mut g = grad(nu, &e);
    let mut f = total(nu, &e);
    for _ in 0..MAX_NEWTON {
        let sol = done(nu, &e);
        if within(&bound, &sol.anchor, sc, sol.twist) {
            return Some(sol);
        }
        let h = [e.h[0] + m, e.h[1], e.h[2], e.h[3] + m, e.h[4], e.h[5] + i];
        let d = solve3(h, [-g[0], -g[1], -g[2]])?;
        let slope = g[0] * d[0] + g[1] * d[1] + g[2] * d[2];
        if !positive(-slope) {
            return None;
        }
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..MAX_HALVINGS {
            let trial = [nu[0] + t * d[0], nu[1] + t * d[1], nu[2] + t * d[2]];
            if !sliding(trial) {
                return None;
            }
            let et = eval(sup, trial[0], trial[1], trial[2]);
            if !positive(et.min_n2) || !et.f.is_finite() {
                return None;
            }
            let gt = grad(trial, &et);
            let ft = total(trial, &et);
            // Armijo far from the solution; near it the objective's decrease drowns in
            // rounding, so a smaller gradient counts too (the answer is judged by `accept`).
            if ft <= f + 1e-4 * t * slope || size(gt) < size(g) {
                nu = trial;
                e = et;
                g = gt;
                f = ft;
                accepted = true;
                break;
            }
            t *= 0.5;
        }
        if !accepted {
            return None;
        }
    }
    let sol = done(nu, &e);
    within(&bound, &sol.anchor, sc, sol.twist).then_some(sol)
}

/// `x > 0`, false for NaN (which must fail every test it meets here).
fn positive(x: f64) -> bool {
    x > 0.0
}

/// Solves `H d = b` for a symmetric positive definite 3 × 3 `H` (upper triangle
/// `[xx, xy, xw, yy, yw, ww]`) by Cholesky; `None` if it is not positive definite.
fn solve3(h: [f64; 6], b: [f64; 3]) -> Option<[f64; 3]> {
    let [a00, a01, a02, a11, a12, a22] = h;
    if !positive(a00) {
        return None;
    }
    let l00 = a00.sqrt();
    let l10 = a01 / l00;
    let l20 = a02 / l00;
    let d1 = a11 - l10 * l10;
    if !positive(d1) {
        return None;
    }
    let l11 = d1.sqrt();
    let l21 = (a12 - l20 * l10) / l11;
    let d2 = a22 - l20 * l20 - l21 * l21;
    if !positive(d2) {
        return None;
    }
    let l22 = d2.sqrt();
    let y0 = b[0] / l00;
    let y1 = (b[1] - l10 * y0) / l11;
    let y2 = (b[2] - l20 * y0 - l21 * y1) / l22;
    let x2 = y2 / l22;
    let x1 = (y1 - l21 * x2) / l11;
    let x0 = (y0 - l10 * x1 - l20 * x2) / l00;
    Some([x0, x1, x2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::support::support_grid;
    use geometry::Polygon;

    /// A 280 × 160 mm box on a 4 cm grid (28 points) or the L of the tests (not a multiple of
    /// the lane count), with the plant's masses: support, mass, inertia, scales.
    fn setup(spacing: f64) -> (SlideSupport, f64, f64, SlideScales) {
        let shape = Polygon::new(vec![
            geometry::Vec2::new(0.0, 0.0),
            geometry::Vec2::new(0.28, 0.0),
            geometry::Vec2::new(0.28, 0.16),
            geometry::Vec2::new(0.16, 0.16),
            geometry::Vec2::new(0.16, 0.30),
            geometry::Vec2::new(0.0, 0.30),
        ])
        .unwrap()
        .centered()
        .0;
        let density = 0.12 / (0.28 * 0.16);
        let m = density * shape.area();
        let i = m * shape.polar_inertia_per_mass();
        let (mu, g, dt) = (0.3, 9.81, 1e-3);
        let pts = support_grid(&shape, spacing).unwrap();
        let sup = SlideSupport::new(pts.iter().map(|p| {
            let m_eff = 1.0 / (1.0 / m + p.r.norm_squared() / i);
            (p.r.x, p.r.y, mu * g * density * p.area * dt, m_eff)
        }));
        let sc = SlideScales {
            friction_impulse: mu * m * g * dt,
            lever: (i / m).sqrt(),
            rel_tol: 1e-3,
            sliding_speed: 1e-4,
            reach: shape.max_radius(),
        };
        (sup, m, i, sc)
    }

    /// What the solver's sliding criterion measures, computed directly: the change of the net
    /// friction wrench by one Jacobi update of every point from (`λ`, `twist`).
    fn jacobi_residual(sup: &SlideSupport, sc: &SlideScales, twist: [f64; 3]) -> f64 {
        let (mut fx, mut fy, mut t) = (0.0, 0.0, 0.0);
        for k in 0..sup.rx.len() {
            let (rx, ry) = (sup.rx[k], sup.ry[k]);
            let ux = twist[0] - ry * twist[2];
            let uy = twist[1] + rx * twist[2];
            let mut lx = sup.lx[k] - sup.m[k] * ux;
            let mut ly = sup.ly[k] - sup.m[k] * uy;
            let n = (lx * lx + ly * ly).sqrt();
            if n > sup.cap[k] {
                lx *= sup.cap[k] / n;
                ly *= sup.cap[k] / n;
            }
            let (dx, dy) = (lx - sup.lx[k], ly - sup.ly[k]);
            fx += dx;
            fy += dy;
            t += rx * dy - ry * dx;
        }
        ((fx * fx + fy * fy).sqrt() / sc.friction_impulse)
            .max(t.abs() / (sc.friction_impulse * sc.lever))
    }

    /// A deterministic spread of twists: translations, spins and mixtures, slow to fast.
    fn twists() -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        for a in 0..12 {
            let th = a as f64 * 0.55;
            for (sp, w) in [
                (0.05, 0.0),
                (0.02, 0.3),
                (0.001, -0.05),
                (0.0, 1.0),
                (0.3, -2.0),
            ] {
                out.push([sp * th.cos(), sp * th.sin(), w * (1.0 + 0.1 * a as f64)]);
            }
        }
        out
    }

    #[test]
    fn vector_and_portable_evaluations_agree_bit_for_bit() {
        for spacing in [0.04, 0.013] {
            let (mut sup, ..) = setup(spacing);
            assert!(sup.rx.len() % LANES != 0 || spacing == 0.04);
            for t in twists() {
                let a = eval(&mut sup, t[0], t[1], t[2]);
                let (la, lya) = (sup.lx.clone(), sup.ly.clone());
                let b = eval_body(&mut sup, t[0], t[1], t[2]);
                assert_eq!(a.f.to_bits(), b.f.to_bits());
                for k in 0..3 {
                    assert_eq!(a.g[k].to_bits(), b.g[k].to_bits());
                    assert_eq!(a.tight[k].to_bits(), b.tight[k].to_bits());
                }
                for k in 0..6 {
                    assert_eq!(a.h[k].to_bits(), b.h[k].to_bits());
                }
                assert_eq!(a.min_n2.to_bits(), b.min_n2.to_bits());
                assert!(
                    la.iter()
                        .zip(&sup.lx)
                        .all(|(x, y)| x.to_bits() == y.to_bits())
                );
                assert!(
                    lya.iter()
                        .zip(&sup.ly)
                        .all(|(x, y)| x.to_bits() == y.to_bits())
                );
            }
        }
    }

    /// Accepted answers meet the solver's criterion when it is measured directly, the impulses
    /// are admissible, and the twist is the free twist plus what they add (momentum balance).
    #[test]
    fn accepted_solutions_meet_the_sliding_criterion() {
        for spacing in [0.04, 0.02] {
            let (mut sup, m, i, sc) = setup(spacing);
            let mut solved = 0;
            for free in twists() {
                // Start a little off, as from the previous step.
                let start = [free[0] * 0.9, free[1] * 0.9 + 1e-3, free[2] * 0.95];
                let Some(sol) = slide_solve(&mut sup, m, i, free, start, &sc) else {
                    continue;
                };
                solved += 1;
                let res = jacobi_residual(&sup, &sc, sol.twist);
                assert!(res <= sc.rel_tol, "residual {res:e} at {free:?}");
                let (mut fx, mut fy, mut t) = (0.0, 0.0, 0.0);
                for k in 0..sup.rx.len() {
                    let n = (sup.lx[k].powi(2) + sup.ly[k].powi(2)).sqrt();
                    assert!(n <= sup.cap[k] * (1.0 + 1e-12));
                    fx += sup.lx[k];
                    fy += sup.ly[k];
                    t += sup.rx[k] * sup.ly[k] - sup.ry[k] * sup.lx[k];
                }
                assert!((sol.twist[0] - (free[0] + fx / m)).abs() < 1e-12);
                assert!((sol.twist[1] - (free[1] + fy / m)).abs() < 1e-12);
                assert!((sol.twist[2] - (free[2] + t / i)).abs() < 1e-10);
                // Energy: friction never speeds the object up.
                let e = |v: [f64; 3]| m * (v[0] * v[0] + v[1] * v[1]) + i * v[2] * v[2];
                assert!(e(sol.twist) <= e(free) * (1.0 + 1e-12));
                // And the bound holds for nearby states too (what the solver checks after the
                // robot side moved the object).
                for s in [1e-6, 1e-5, 1e-4, 1e-3] {
                    let tw = [
                        sol.twist[0] + s,
                        sol.twist[1] - 0.5 * s,
                        sol.twist[2] + 3.0 * s,
                    ];
                    if within(&sup.bound, &sol.anchor, &sc, tw) {
                        let res = jacobi_residual(&sup, &sc, tw);
                        assert!(res <= sc.rel_tol, "residual {res:e} off by {s}");
                    }
                }
            }
            // Everything that slides at the end of the step (not the slowest ones) is solved.
            assert!(solved >= 36, "only {solved} solved");
        }
    }

    fn slide_solve(
        sup: &mut SlideSupport,
        m: f64,
        i: f64,
        free: [f64; 3],
        start: [f64; 3],
        sc: &SlideScales,
    ) -> Option<SlideSolution> {
        solve(sup, &SlideProblem { m, i, free, start }, sc)
    }

    #[test]
    fn cholesky_solves_a_spd_system() {
        let h = [4.0, 1.0, 0.5, 3.0, 0.2, 2.0];
        let x = solve3(h, [1.0, 2.0, 3.0]).unwrap();
        let r0 = 4.0 * x[0] + 1.0 * x[1] + 0.5 * x[2] - 1.0;
        let r1 = 1.0 * x[0] + 3.0 * x[1] + 0.2 * x[2] - 2.0;
        let r2 = 0.5 * x[0] + 0.2 * x[1] + 2.0 * x[2] - 3.0;
        assert!(r0.abs() < 1e-14 && r1.abs() < 1e-14 && r2.abs() < 1e-14);
    }
}
