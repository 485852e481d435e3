//! Fast solver: dense Goldfarb–Idnani dual active-set method (Goldfarb & Idnani 1983, in the
//! numerically stable form of quadprog/eiquadprog) on fixed-size buffers.
//!
//! Why dual: it starts from the unconstrained minimum, needs no feasible starting point (the
//! softened wrench rows make one hard to find), and detects infeasibility exactly (no primal and
//! no dual step exists). Robustness: rows are unit-normalised; a constraint whose normal is
//! linearly dependent on the active set (degenerate vertex, redundant rows, parallel generators)
//! takes a pure dual step that drops a blocking constraint instead of a primal step; dependent
//! equalities are skipped when consistent and prove infeasibility otherwise.
//!
//! Warm start: the factor `J = L⁻ᵀ` of `H = LLᵀ` is kept while `G` stays the same, and violated
//! constraints that were active at the previous solution are added first (any order of violated
//! constraints converges to the same unique optimum; the right one saves drop steps).

// Dense linear algebra on fixed arrays is clearest with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::config::AllocationConfig;
use super::qp::{Build, DenseQp, MAX_EQUALITIES, MAX_INEQUALITIES, rows};
use super::{AllocationError, AllocationProblem, AllocationStatus, ForceAllocator, MAX_ROBOTS};
use geometry::Vec3;

const N: usize = MAX_ROBOTS;
/// A constraint is violated when its slack (unit-normalised row, N) is below this.
const VIOLATION_TOL: f64 = 1e-11;
/// A normal is linearly dependent on the active set when the part of `Jᵀn` outside the active
/// span is below this fraction of the whole.
const DEPENDENCE_TOL: f64 = 1e-10;

/// One constraint of the solved QP with its Lagrange multiplier, in the "≤ / =" form of
/// [`DenseQp`]: stationarity reads `∇(4a) + Σ λ_k row_k = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActiveRow {
    /// Equality row `k` of [`DenseQp::eq`]; multiplier of either sign.
    Equality(usize),
    /// Inequality row `k` of [`DenseQp::ineq`]; multiplier ≥ 0.
    Inequality(usize),
}

/// Goldfarb–Idnani [`ForceAllocator`] for up to [`MAX_ROBOTS`] robots; no heap use after `new`.
#[derive(Debug, Clone)]
pub struct ActiveSetAllocator {
    config: AllocationConfig,
    qp: DenseQp,
    // Factor cache: J0 = L⁻ᵀ for the grasp map in `cached_grasp`.
    cached_grasp: [Vec3; N],
    cached_n: usize,
    j0: Box<[[f64; N]]>,
    // Working state of one solve.
    j: Box<[[f64; N]]>,
    r: Box<[[f64; N]]>,
    d: [f64; N],
    z: [f64; N],
    rv: [f64; N + 1],
    u: [f64; N + 1],
    active: [ActiveRow; N + 1],
    is_active: [bool; MAX_INEQUALITIES],
    iq: usize,
    n_eq_active: usize,
    x: [f64; N],
    // Warm start: inequality rows active at the previous solution.
    warm: [usize; N],
    n_warm: usize,
    iterations: usize,
}

impl ActiveSetAllocator {
    /// New solver; fails if `config` is invalid. All buffers are allocated here.
    pub fn new(config: AllocationConfig) -> Result<Self, AllocationError> {
        config.validate()?;
        Ok(Self {
            config,
            qp: DenseQp::default(),
            cached_grasp: [Vec3::zeros(); N],
            cached_n: 0,
            j0: rows(N),
            j: rows(N),
            r: rows(N),
            d: [0.0; N],
            z: [0.0; N],
            rv: [0.0; N + 1],
            u: [0.0; N + 1],
            active: [ActiveRow::Inequality(0); N + 1],
            is_active: [false; MAX_INEQUALITIES],
            iq: 0,
            n_eq_active: 0,
            x: [0.0; N],
            warm: [0; N],
            n_warm: 0,
            iterations: 0,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &AllocationConfig {
        &self.config
    }

    /// Replaces the configuration (drops the factor cache and the warm start).
    pub fn set_config(&mut self, config: AllocationConfig) -> Result<(), AllocationError> {
        config.validate()?;
        self.config = config;
        self.cached_n = 0;
        self.n_warm = 0;
        Ok(())
    }

    /// Replaces the force setpoint `f_set` only: the factor of the Hessian does not depend on
    /// it, so its cache and the warm start are kept (allocation-free, for the control tick).
    pub fn set_f_set(&mut self, f_set: f64) -> Result<(), AllocationError> {
        let config = AllocationConfig {
            f_set,
            ..self.config.clone()
        };
        config.validate()?;
        self.config = config;
        Ok(())
    }

    /// The QP of the last call (the box-only one if the status was `Infeasible`).
    pub fn last_qp(&self) -> &DenseQp {
        &self.qp
    }

    /// Active constraints of the last solution with their multipliers (see [`ActiveRow`]).
    pub fn active_set(&self) -> impl Iterator<Item = (ActiveRow, f64)> + '_ {
        (0..self.iq).map(|k| match self.active[k] {
            // GI keeps `Hx + c = Σ u_k n_k` with n = +row for equalities and −row for "≤" rows.
            ActiveRow::Equality(e) => (ActiveRow::Equality(e), -self.u[k]),
            a @ ActiveRow::Inequality(_) => (a, self.u[k]),
        })
    }

    /// Iterations (constraint additions and drops) of the last call.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    fn refactor_if_needed(&mut self, grasp: &[Vec3]) -> Result<(), AllocationError> {
        let n = grasp.len();
        if self.cached_n == n && self.cached_grasp[..n] == *grasp {
            return Ok(());
        }
        self.cached_n = 0;
        let h = &self.qp.h;
        // Cholesky H = L Lᵀ into `r` (scratch), then J0 = L⁻ᵀ.
        let l = &mut self.r;
        for i in 0..n {
            for k in 0..=i {
                let mut s = h[i][k];
                for m in 0..k {
                    s -= l[i][m] * l[k][m];
                }
                if i == k {
                    if s.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                        return Err(AllocationError::NotPositiveDefinite(i));
                    }
                    l[i][i] = s.sqrt();
                } else {
                    l[i][k] = s / l[k][k];
                }
            }
        }
        // Column c of L⁻¹ by forward substitution; J0[c][i] = (L⁻¹)[i][c].
        for c in 0..n {
            for i in 0..n {
                let mut s = if i == c { 1.0 } else { 0.0 };
                for m in c..i {
                    s -= l[i][m] * self.j0[c][m];
                }
                self.j0[c][i] = if i < c { 0.0 } else { s / l[i][i] };
            }
        }
        self.cached_grasp[..n].copy_from_slice(grasp);
        self.cached_n = n;
        Ok(())
    }

    /// `d = Jᵀ n_p`; returns (‖d‖, ‖d[iq..]‖).
    fn compute_d(&mut self, np: &[f64; N], n: usize) -> (f64, f64) {
        let (mut all, mut tail) = (0.0, 0.0);
        for k in 0..n {
            let mut s = 0.0;
            for i in 0..n {
                s += self.j[i][k] * np[i];
            }
            self.d[k] = s;
            all += s * s;
            if k >= self.iq {
                tail += s * s;
            }
        }
        (all.sqrt(), tail.sqrt())
    }

    /// Primal direction `z = J₂ d₂`.
    fn update_z(&mut self, n: usize, zero: bool) {
        for i in 0..n {
            let mut s = 0.0;
            if !zero {
                for k in self.iq..n {
                    s += self.j[i][k] * self.d[k];
                }
            }
            self.z[i] = s;
        }
    }

    /// Dual direction `r = R⁻¹ d₁` (back substitution).
    fn update_r(&mut self) {
        for i in (0..self.iq).rev() {
            let mut s = self.d[i];
            for k in i + 1..self.iq {
                s -= self.r[i][k] * self.rv[k];
            }
            self.rv[i] = s / self.r[i][i];
        }
    }

    /// Appends the constraint whose `d` is current: Givens reflections zero `d[iq+1..]`.
    fn add_constraint(&mut self, n: usize) {
        for jj in (self.iq + 1..n).rev() {
            let (mut cc, mut ss) = (self.d[jj - 1], self.d[jj]);
            let h = cc.hypot(ss);
            if h == 0.0 {
                continue;
            }
            self.d[jj] = 0.0;
            ss /= h;
            cc /= h;
            if cc < 0.0 {
                cc = -cc;
                ss = -ss;
                self.d[jj - 1] = -h;
            } else {
                self.d[jj - 1] = h;
            }
            let xny = ss / (1.0 + cc);
            for k in 0..n {
                let t1 = self.j[k][jj - 1];
                let t2 = self.j[k][jj];
                self.j[k][jj - 1] = t1 * cc + t2 * ss;
                self.j[k][jj] = xny * (t1 + self.j[k][jj - 1]) - t2;
            }
        }
        for i in 0..=self.iq {
            self.r[i][self.iq] = self.d[i];
        }
        self.iq += 1;
    }

    /// Removes the active constraint at position `qq`; the candidate at slot `iq` moves down.
    fn delete_constraint(&mut self, qq: usize, n: usize) {
        if let ActiveRow::Inequality(i) = self.active[qq] {
            self.is_active[i] = false;
        }
        let iq = self.iq;
        for i in qq..iq - 1 {
            self.active[i] = self.active[i + 1];
            self.u[i] = self.u[i + 1];
            for row in 0..=i + 1 {
                self.r[row][i] = self.r[row][i + 1];
            }
        }
        self.active[iq - 1] = self.active[iq];
        self.u[iq - 1] = self.u[iq];
        self.u[iq] = 0.0;
        for row in 0..iq {
            self.r[row][iq - 1] = 0.0;
        }
        self.iq -= 1;
        let iq = self.iq;
        for jj in qq..iq {
            let (mut cc, mut ss) = (self.r[jj][jj], self.r[jj + 1][jj]);
            let h = cc.hypot(ss);
            if h == 0.0 {
                continue;
            }
            cc /= h;
            ss /= h;
            self.r[jj + 1][jj] = 0.0;
            if cc < 0.0 {
                self.r[jj][jj] = -h;
                cc = -cc;
                ss = -ss;
            } else {
                self.r[jj][jj] = h;
            }
            let xny = ss / (1.0 + cc);
            for k in jj + 1..iq {
                let t1 = self.r[jj][k];
                let t2 = self.r[jj + 1][k];
                self.r[jj][k] = t1 * cc + t2 * ss;
                self.r[jj + 1][k] = xny * (t1 + self.r[jj][k]) - t2;
            }
            for k in 0..n {
                let t1 = self.j[k][jj];
                let t2 = self.j[k][jj + 1];
                self.j[k][jj] = t1 * cc + t2 * ss;
                self.j[k][jj + 1] = xny * (self.j[k][jj] + t1) - t2;
            }
        }
    }

    fn slack(&self, i: usize) -> f64 {
        let row = &self.qp.ineq[i];
        let mut s = self.qp.ineq_rhs[i];
        for k in 0..self.qp.n {
            s -= row[k] * self.x[k];
        }
        s
    }

    /// Most violated inactive inequality, preferring the previous active set.
    fn pick_violated(&self) -> Option<usize> {
        let mut best = None;
        let mut worst = -VIOLATION_TOL;
        for &i in &self.warm[..self.n_warm] {
            if i < self.qp.n_ineq && !self.is_active[i] {
                let s = self.slack(i);
                if s < worst {
                    worst = s;
                    best = Some(i);
                }
            }
        }
        if best.is_some() {
            return best;
        }
        for i in 0..self.qp.n_ineq {
            if !self.is_active[i] {
                let s = self.slack(i);
                if s < worst {
                    worst = s;
                    best = Some(i);
                }
            }
        }
        best
    }

    /// Recomputes x from the final active set with the current factors instead of keeping the
    /// sum of all steps: with `x = J y`, the active rows read `Rᵀ y₁ = −c₀` and the objective fixes
    /// `y₂ = −(Jᵀc)₂`. Removes the rounding the steps accumulated (it matters when R is tiny and
    /// H ill-conditioned).
    fn resolve_on_active_set(&mut self, n: usize) {
        let iq = self.iq;
        let mut y = [0.0; N];
        // Forward substitution Rᵀ y₁ = −c₀ (R upper triangular).
        for k in 0..iq {
            let c0 = match self.active[k] {
                ActiveRow::Equality(e) => -self.qp.eq_rhs[e],
                ActiveRow::Inequality(i) => self.qp.ineq_rhs[i],
            };
            let mut s = -c0;
            for m in 0..k {
                s -= self.r[m][k] * y[m];
            }
            y[k] = s / self.r[k][k];
        }
        for (k, yk) in y.iter_mut().enumerate().take(n).skip(iq) {
            let mut s = 0.0;
            for i in 0..n {
                s += self.j[i][k] * self.qp.c[i];
            }
            *yk = -s;
        }
        for i in 0..n {
            let mut s = 0.0;
            for k in 0..n {
                s += self.j[i][k] * y[k];
            }
            self.x[i] = s;
        }
    }

    /// Solves the QP in `self.qp`; `Ok(false)` when it is infeasible.
    fn solve_gi(&mut self) -> Result<bool, AllocationError> {
        let n = self.qp.n;
        let max_iter = 50 + 10 * (n + self.qp.n_ineq);
        self.iterations = 0;
        for (j, j0) in self.j.iter_mut().zip(self.j0.iter()).take(n) {
            j[..n].copy_from_slice(&j0[..n]);
        }
        // Unconstrained minimum x = −H⁻¹c = −J Jᵀ c.
        for k in 0..n {
            let mut s = 0.0;
            for i in 0..n {
                s += self.j[i][k] * self.qp.c[i];
            }
            self.d[k] = s;
        }
        for i in 0..n {
            let mut s = 0.0;
            for k in 0..n {
                s -= self.j[i][k] * self.d[k];
            }
            self.x[i] = s;
        }
        self.iq = 0;
        self.is_active[..self.qp.n_ineq].fill(false);

        for e in 0..self.qp.n_eq {
            let np = self.qp.eq[e];
            let (all, tail) = self.compute_d(&np, n);
            let residual = self.qp.eq_rhs[e] - dot(&np, &self.x, n);
            if tail <= DEPENDENCE_TOL * all {
                // Redundant equality (e.g. rank-deficient G): fine if consistent.
                if residual.abs() > 1e-9 {
                    return Ok(false);
                }
                continue;
            }
            self.update_z(n, false);
            self.update_r();
            let t2 = residual / dot(&self.z, &np, n);
            for i in 0..n {
                self.x[i] += t2 * self.z[i];
            }
            for k in 0..self.iq {
                self.u[k] -= t2 * self.rv[k];
            }
            self.u[self.iq] = t2;
            self.active[self.iq] = ActiveRow::Equality(e);
            self.add_constraint(n);
        }
        self.n_eq_active = self.iq;
        let p = self.iq;

        while let Some(ip) = self.pick_violated() {
            self.u[self.iq] = 0.0;
            self.active[self.iq] = ActiveRow::Inequality(ip);
            let mut np = [0.0; N];
            for k in 0..n {
                np[k] = -self.qp.ineq[ip][k];
            }
            let mut s_ip = self.slack(ip);
            loop {
                self.iterations += 1;
                if self.iterations > max_iter {
                    return Err(AllocationError::IterationLimit(max_iter));
                }
                let (all, tail) = self.compute_d(&np, n);
                let dependent = tail <= DEPENDENCE_TOL * all;
                self.update_z(n, dependent);
                self.update_r();
                // Partial (dual) step: largest t keeping active inequality multipliers ≥ 0.
                let mut t1 = f64::INFINITY;
                let mut l = usize::MAX;
                for k in p..self.iq {
                    if self.rv[k] > 0.0 {
                        let ratio = self.u[k] / self.rv[k];
                        if ratio < t1 {
                            t1 = ratio;
                            l = k;
                        }
                    }
                }
                let t2 = if dependent {
                    f64::INFINITY
                } else {
                    -s_ip / dot(&self.z, &np, n)
                };
                let t = t1.min(t2);
                if t == f64::INFINITY {
                    return Ok(false);
                }
                for k in 0..self.iq {
                    self.u[k] -= t * self.rv[k];
                }
                self.u[self.iq] += t;
                if t2 == f64::INFINITY {
                    self.delete_constraint(l, n);
                    continue;
                }
                for i in 0..n {
                    self.x[i] += t * self.z[i];
                }
                if t2 <= t1 {
                    self.add_constraint(n);
                    self.is_active[ip] = true;
                    break;
                }
                self.delete_constraint(l, n);
                s_ip = self.slack(ip);
            }
        }
        self.resolve_on_active_set(n);
        self.n_warm = 0;
        for k in p..self.iq {
            if let ActiveRow::Inequality(i) = self.active[k] {
                self.warm[self.n_warm] = i;
                self.n_warm += 1;
            }
        }
        Ok(true)
    }
}

#[inline]
fn dot(a: &[f64; N], b: &[f64; N], n: usize) -> f64 {
    let mut s = 0.0;
    for k in 0..n {
        s += a[k] * b[k];
    }
    s
}

impl ForceAllocator for ActiveSetAllocator {
    fn allocate(
        &mut self,
        problem: &AllocationProblem<'_>,
        out: &mut [f64],
    ) -> Result<AllocationStatus, AllocationError> {
        let n = problem.grasp.len();
        if out.len() != n {
            return Err(AllocationError::OutputLength {
                got: out.len(),
                expected: n,
            });
        }
        let built = self.qp.build(&self.config, problem, true)?;
        self.refactor_if_needed(problem.grasp)?;
        let status = if built == Build::Ready && self.solve_gi()? {
            AllocationStatus::Optimal
        } else {
            self.qp.build(&self.config, problem, false)?;
            if !self.solve_gi()? {
                return Err(AllocationError::BoxInfeasible);
            }
            AllocationStatus::Infeasible
        };
        out.copy_from_slice(&self.x[..n]);
        Ok(status)
    }
}

// The equality capacity is what `SofteningRows` can produce; keep them in step.
const _: () = assert!(MAX_EQUALITIES <= N);
