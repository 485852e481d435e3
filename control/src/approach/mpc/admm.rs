//! The ADMM iteration of the approach MPC: one iteration at a penalty, its residuals, the
//! projection onto the constraint set, and the small dense kernels they run on — the inner loop
//! whose speed the MPC's solve time is (docs/control.md §4, *Benchmark*).

use super::*;

pub(super) fn rho_of(exp: i32) -> f64 {
    10f64.powf(exp as f64 / 2.0)
}

/// `Σ a_i b_i` with four partial sums, so the additions need not wait for each other.
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for i in 0..4 {
            acc[i] += x[i] * y[i];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// `out = M v` for a square row-major `m`.
pub(super) fn mat_vec(m: &[f64], v: &[f64], out: &mut [f64]) {
    let n = v.len();
    for (o, row) in out.iter_mut().zip(m.chunks_exact(n)) {
        *o = dot(row, v);
    }
}

/// `out = Lᵀ w`: reverse cumulative sum.
pub(super) fn lt_mul(w: &[f64], out: &mut [f64]) {
    let mut acc = 0.0;
    for (o, v) in out.iter_mut().zip(w).rev() {
        acc += v;
        *o = acc;
    }
}

impl ApproachMpc {
    /// Projects the position rows onto their boxes.
    pub(super) fn project_positions(&mut self) {
        for ((z, lo), hi) in self.z_p.iter_mut().zip(&self.lo_p).zip(&self.hi_p) {
            *z = z.max(*lo).min(*hi);
        }
    }

    /// One ADMM iteration at penalty `rho`.
    pub(super) fn iterate(&mut self, rho: f64, c_v: &[f64; 3], limits: &Limits) {
        let h = self.h;
        let constrained = self.constrained;
        let inv = self.inverses[(self.rho_exp - RHO_EXP_MIN) as usize]
            .as_ref()
            .expect("ensured before iterating");
        // rhs = σx − q + (ρ z_a − y_a) + Lᵀ(ρ(z_v − c) − y_v) [+ (SG)ᵀ(ρ(z_p − c_p) − y_p)]
        for j in 0..3 {
            let r = j * h..(j + 1) * h;
            let mut acc = 0.0;
            for k in (0..h).rev() {
                let n = j * h + k;
                acc += rho * (self.z_v[n] - c_v[j]) - self.y_v[n];
                self.rhs[n] = SIGMA * self.x[n] - self.q[n] + rho * self.z_a[n] - self.y_a[n] + acc;
            }
            if constrained && j < 2 {
                for k in 0..h {
                    let n = j * h + k;
                    self.ap[n] = rho * (self.z_p[n] - self.c_p[n]) - self.y_p[n];
                }
                for i in 0..h {
                    let mut s = 0.0;
                    for k in i..h {
                        s += self.gs[k * h + i] * self.ap[j * h + k];
                    }
                    self.rhs[j * h + i] += s;
                }
            }
            let m = match (j < 2, constrained) {
                (true, false) => &inv.xy,
                (true, true) => &inv.xy_pos,
                (false, _) => &inv.theta,
            };
            mat_vec(m, &self.rhs[r.clone()], &mut self.xt[r]);
        }
        if constrained {
            // Relaxed position rows from x̃ (before x̃ is overwritten below).
            for j in 0..2 {
                let r = j * h..(j + 1) * h;
                mat_vec(&self.gs, &self.xt[r.clone()], &mut self.ap[r]);
            }
            for n in 0..2 * h {
                let zp = ALPHA * (self.ap[n] + self.c_p[n]) + (1.0 - ALPHA) * self.z_p[n];
                self.ap[n] = zp;
                self.z_p[n] = zp + self.y_p[n] / rho;
            }
            self.project_positions();
            for n in 0..2 * h {
                self.y_p[n] += rho * (self.ap[n] - self.z_p[n]);
            }
        }
        let inv_rho = 1.0 / rho;
        for j in 0..3 {
            let mut acc = c_v[j];
            for k in 0..h {
                let n = j * h + k;
                let xt = self.xt[n];
                acc += xt;
                // Relaxed A x̃ + c, then the shifted point to project.
                let za = ALPHA * xt + (1.0 - ALPHA) * self.z_a[n];
                let zv = ALPHA * acc + (1.0 - ALPHA) * self.z_v[n];
                self.rhs[n] = za;
                self.xt[n] = zv;
                self.z_a[n] = za + self.y_a[n] * inv_rho;
                self.z_v[n] = zv + self.y_v[n] * inv_rho;
                self.x[n] = ALPHA * xt + (1.0 - ALPHA) * self.x[n];
            }
        }
        limits.project(&mut self.z_a, &mut self.z_v, h);
        for n in 0..3 * h {
            self.y_a[n] += rho * (self.rhs[n] - self.z_a[n]);
            self.y_v[n] += rho * (self.xt[n] - self.z_v[n]);
        }
    }

    pub(super) fn residuals(&mut self, c_v: &[f64; 3]) -> Residuals {
        let h = self.h;
        let mut r = Residuals::default();
        let (mut ax_max, mut z_max) = (0.0f64, 0.0f64);
        for j in 0..3 {
            let mut acc = c_v[j];
            for k in 0..h {
                let n = j * h + k;
                acc += self.x[n];
                r.prim = r.prim.max((self.x[n] - self.z_a[n]).abs());
                r.prim = r.prim.max((acc - self.z_v[n]).abs());
                ax_max = ax_max.max(self.x[n].abs()).max(acc.abs());
                z_max = z_max.max(self.z_a[n].abs()).max(self.z_v[n].abs());
            }
        }
        if self.constrained {
            for j in 0..2 {
                let rg = j * h..(j + 1) * h;
                mat_vec(&self.gs, &self.x[rg.clone()], &mut self.ap[rg]);
            }
            for n in 0..2 * h {
                let axc = self.ap[n] + self.c_p[n];
                r.prim = r.prim.max((axc - self.z_p[n]).abs());
                ax_max = ax_max.max(axc.abs());
                z_max = z_max.max(self.z_p[n].abs());
            }
        }
        r.prim_scale = ax_max.max(z_max);
        let (mut px_max, mut aty_max, mut q_max) = (0.0f64, 0.0f64, 0.0f64);
        for j in 0..3 {
            let rg = j * h..(j + 1) * h;
            let p = if j < 2 { &self.p_xy } else { &self.p_theta };
            mat_vec(p, &self.x[rg.clone()], &mut self.rhs[rg.clone()]);
            lt_mul(&self.y_v[rg.clone()], &mut self.xt[rg.clone()]);
            if self.constrained && j < 2 {
                for i in 0..h {
                    let mut s = 0.0;
                    for k in i..h {
                        s += self.gs[k * h + i] * self.y_p[j * h + k];
                    }
                    self.xt[j * h + i] += s;
                }
            }
            for n in rg {
                let aty = self.y_a[n] + self.xt[n];
                let d = self.rhs[n] + self.q[n] + aty;
                r.dual = r.dual.max(d.abs());
                px_max = px_max.max(self.rhs[n].abs());
                aty_max = aty_max.max(aty.abs());
                q_max = q_max.max(self.q[n].abs());
            }
        }
        r.dual_scale = px_max.max(aty_max).max(q_max);
        r
    }
}

/// ADMM residuals (∞-norms) and the scales their tolerances are relative to.
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct Residuals {
    pub(super) prim: f64,
    pub(super) prim_scale: f64,
    pub(super) dual: f64,
    pub(super) dual_scale: f64,
}

/// The constraint set C in the solver's units (velocities scaled by 1/Δt).
#[derive(Debug, Clone, Copy)]
pub(super) struct Limits {
    pub(super) accel: f64,
    pub(super) speed: f64,
    pub(super) alpha: f64,
    pub(super) omega: f64,
}

impl Limits {
    pub(super) fn project(&self, z_a: &mut [f64], z_v: &mut [f64], h: usize) {
        for (z, disk, bound) in [(z_a, self.accel, self.alpha), (z_v, self.speed, self.omega)] {
            for k in 0..h {
                let (zx, zy) = (z[k], z[h + k]);
                let n = zx.hypot(zy);
                if n > disk {
                    z[k] = zx * disk / n;
                    z[h + k] = zy * disk / n;
                }
                z[2 * h + k] = z[2 * h + k].clamp(-bound, bound);
            }
        }
    }
}
