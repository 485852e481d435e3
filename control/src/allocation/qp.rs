//! The allocation QP (4) as a dense, fixed-capacity quadratic program shared by both solvers:
//! `min ½ fᵀH f + cᵀf + k` s.t. `E f = e`, `A f ≤ b` (rows normalised to unit length).

// Dense linear algebra on fixed arrays is clearest with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::config::AllocationConfig;
use super::rhombus::{RowKind, SofteningRows};
use super::{AllocationError, AllocationProblem, MAX_ROBOTS};
use geometry::Vec3;

/// Largest number of inequality rows: 6 softening rows plus the box (2 per robot).
pub const MAX_INEQUALITIES: usize = 6 + 2 * MAX_ROBOTS;
/// Largest number of equality rows (zero softening in all three directions).
pub const MAX_EQUALITIES: usize = 3;

/// A wrench row whose image `Gᵀc` is shorter than this (relative to `‖c‖·max‖g_i‖`) constrains
/// nothing the robots can change; it is then either trivially true or proves infeasibility.
const NULL_ROW: f64 = 1e-12;
/// Slack (N or N·m, after normalisation) within which a constant row counts as satisfied.
const CONSTANT_ROW_TOL: f64 = 1e-9;

/// Dense form of (4) for `n ≤ MAX_ROBOTS` robots. Built without heap allocation.
#[derive(Debug, Clone)]
pub struct DenseQp {
    /// Number of variables (robots).
    pub n: usize,
    /// Hessian `H = 2(GᵀQG + R)`, full symmetric, row-major `h[i][j]` (`MAX_ROBOTS` rows; on the
    /// heap, so that a solver at the 64-robot capacity stays off the stack).
    pub h: Box<[[f64; MAX_ROBOTS]]>,
    /// Linear term `c = −2GᵀQf_d − 2R f_set − q̃Gᵀf_d`.
    pub c: [f64; MAX_ROBOTS],
    /// Constant `f_dᵀQf_d + f_setᵀRf_set`, so that the value equals the paper's (4a).
    pub constant: f64,
    /// Equality rows `E`, unit length.
    pub eq: Box<[[f64; MAX_ROBOTS]]>,
    /// Right-hand sides `e`.
    pub eq_rhs: [f64; MAX_EQUALITIES],
    /// Number of equality rows in use.
    pub n_eq: usize,
    /// Inequality rows `A` (softening rows first, then `f_i ≤ f̄_i`, then `−f_i ≤ 0`), unit length.
    pub ineq: Box<[[f64; MAX_ROBOTS]]>,
    /// Right-hand sides `b`.
    pub ineq_rhs: [f64; MAX_INEQUALITIES],
    /// Number of inequality rows in use.
    pub n_ineq: usize,
    /// Number of the inequality rows that come from (4b) (they lead the list).
    pub n_wrench_ineq: usize,
}

impl Default for DenseQp {
    fn default() -> Self {
        Self {
            n: 0,
            h: rows(MAX_ROBOTS),
            c: [0.0; MAX_ROBOTS],
            constant: 0.0,
            eq: rows(MAX_EQUALITIES),
            eq_rhs: [0.0; MAX_EQUALITIES],
            n_eq: 0,
            ineq: rows(MAX_INEQUALITIES),
            ineq_rhs: [0.0; MAX_INEQUALITIES],
            n_ineq: 0,
            n_wrench_ineq: 0,
        }
    }
}

/// `count` zero rows of `MAX_ROBOTS` columns, allocated on the heap directly.
pub(crate) fn rows(count: usize) -> Box<[[f64; MAX_ROBOTS]]> {
    vec![[0.0; MAX_ROBOTS]; count].into_boxed_slice()
}

/// Outcome of building the QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Build {
    /// The QP is ready.
    Ready,
    /// A softening row does not depend on `f` and is violated (e.g. `τ = τ_des ≠ 0` while every
    /// lever arm is zero): (4b) is infeasible whatever `f` is.
    WrenchInfeasible,
}

impl DenseQp {
    /// Fills `self` from the problem. With `with_wrench = false` (4b) is left out (box-only).
    pub fn build(
        &mut self,
        config: &AllocationConfig,
        problem: &AllocationProblem<'_>,
        with_wrench: bool,
    ) -> Result<Build, AllocationError> {
        problem.check()?;
        let g = problem.grasp;
        let n = g.len();
        self.n = n;
        let q = Vec3::new(config.q[0], config.q[1], config.q[2]);
        let f_d = problem.f_d;
        let qf = q.component_mul(&f_d);
        for i in 0..n {
            let qgi = q.component_mul(&g[i]);
            for j in i..n {
                let v = 2.0 * qgi.dot(&g[j]);
                self.h[i][j] = v;
                self.h[j][i] = v;
            }
            self.h[i][i] += 2.0 * config.r;
            self.c[i] = -2.0 * g[i].dot(&qf)
                - 2.0 * config.r * config.f_set
                - config.q_tilde * g[i].dot(&f_d);
        }
        self.constant = f_d.dot(&qf) + config.r * config.f_set * config.f_set * n as f64;

        self.n_eq = 0;
        self.n_ineq = 0;
        let mut status = Build::Ready;
        if with_wrench {
            let gmax = g.iter().map(|v| v.norm()).fold(0.0, f64::max);
            let rows = SofteningRows::new(f_d, &config.softening);
            for r in rows.rows() {
                // Only the first n columns are ever read; the rest of a row is left as it is.
                let mut row = [0.0; MAX_ROBOTS];
                let mut norm2 = 0.0;
                for i in 0..n {
                    row[i] = r.c.dot(&g[i]);
                    norm2 += row[i] * row[i];
                }
                let norm = norm2.sqrt();
                if norm <= NULL_ROW * r.c.norm() * gmax.max(1.0) {
                    let ok = match r.kind {
                        RowKind::Inequality => r.d >= -CONSTANT_ROW_TOL,
                        RowKind::Equality => r.d.abs() <= CONSTANT_ROW_TOL,
                    };
                    if !ok {
                        status = Build::WrenchInfeasible;
                    }
                    continue;
                }
                for v in row.iter_mut().take(n) {
                    *v /= norm;
                }
                match r.kind {
                    RowKind::Inequality => {
                        self.ineq[self.n_ineq][..n].copy_from_slice(&row[..n]);
                        self.ineq_rhs[self.n_ineq] = r.d / norm;
                        self.n_ineq += 1;
                    }
                    RowKind::Equality => {
                        self.eq[self.n_eq][..n].copy_from_slice(&row[..n]);
                        self.eq_rhs[self.n_eq] = r.d / norm;
                        self.n_eq += 1;
                    }
                }
            }
        }
        self.n_wrench_ineq = self.n_ineq;
        for (sign, bound) in [(1.0, None), (-1.0, Some(0.0))] {
            for i in 0..n {
                let row = &mut self.ineq[self.n_ineq][..n];
                row.fill(0.0);
                row[i] = sign;
                self.ineq_rhs[self.n_ineq] = bound.unwrap_or(problem.f_max[i]);
                self.n_ineq += 1;
            }
        }
        Ok(status)
    }

    /// Value `½ fᵀHf + cᵀf + k` (equals (4a)).
    pub fn value(&self, f: &[f64]) -> f64 {
        let n = self.n;
        let mut v = self.constant;
        for i in 0..n {
            let mut hf = 0.0;
            for j in 0..n {
                hf += self.h[i][j] * f[j];
            }
            v += 0.5 * f[i] * hf + self.c[i] * f[i];
        }
        v
    }

    /// Largest constraint violation of `f` (0 when feasible).
    pub fn violation(&self, f: &[f64]) -> f64 {
        let dot = |row: &[f64; MAX_ROBOTS]| (0..self.n).map(|i| row[i] * f[i]).sum::<f64>();
        let mut worst: f64 = 0.0;
        for k in 0..self.n_eq {
            worst = worst.max((dot(&self.eq[k]) - self.eq_rhs[k]).abs());
        }
        for k in 0..self.n_ineq {
            worst = worst.max(dot(&self.ineq[k]) - self.ineq_rhs[k]);
        }
        worst
    }
}
