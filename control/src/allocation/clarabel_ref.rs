//! Reference solver: the allocation QP handed to clarabel (interior point) with tight tolerances.

// Dense linear algebra on fixed arrays is clearest with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::config::AllocationConfig;
use super::qp::{Build, DenseQp};
use super::{AllocationError, AllocationProblem, AllocationStatus, ForceAllocator};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};

/// Clarabel-based [`ForceAllocator`]; allocates per call (it builds a fresh solver, clarabel has
/// no warm start). Used as ground truth in tests and as the baseline in the benchmark.
#[derive(Debug)]
pub struct ClarabelAllocator {
    config: AllocationConfig,
    qp: Box<DenseQp>,
    settings: DefaultSettings<f64>,
    polish: bool,
}

impl ClarabelAllocator {
    /// New solver; fails if `config` is invalid.
    pub fn new(config: AllocationConfig) -> Result<Self, AllocationError> {
        config.validate()?;
        // Tolerances well below the 1e-6 agreement target: with tiny R the objective is flat in
        // the null space of G, so x converges like the square root of the gap.
        let settings = DefaultSettings {
            verbose: false,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
            max_iter: 400,
            ..DefaultSettings::default()
        };
        Ok(Self {
            config,
            qp: Box::default(),
            settings,
            polish: true,
        })
    }

    /// Turns solution polishing on (the default) or off. Polishing re-solves the KKT system on
    /// the active set clarabel identifies (slack < multiplier) and keeps the result only if it
    /// is feasible and no worse; without it, directions in which (4a) is nearly flat (tiny R,
    /// N > 3) stay off by up to ~1e-4 N, since the interior point stops at a duality gap that
    /// cannot see them.
    pub fn with_polish(mut self, polish: bool) -> Self {
        self.polish = polish;
        self
    }

    /// The configuration in use.
    pub fn config(&self) -> &AllocationConfig {
        &self.config
    }

    /// Solves the built QP; `Ok(None)` when clarabel proves it primal infeasible.
    fn solve_qp(&self, out: &mut [f64]) -> Result<Option<()>, AllocationError> {
        let qp = &*self.qp;
        let n = qp.n;
        // P: upper triangle, column by column.
        let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
        for j in 0..n {
            for i in 0..=j {
                if qp.h[i][j] != 0.0 {
                    rowval.push(i);
                    nzval.push(qp.h[i][j]);
                }
            }
            colptr.push(rowval.len());
        }
        let p = CscMatrix::new(n, n, colptr, rowval, nzval);
        let m = qp.n_eq + qp.n_ineq;
        let row = |k: usize| -> &[f64] {
            if k < qp.n_eq {
                &qp.eq[k][..n]
            } else {
                &qp.ineq[k - qp.n_eq][..n]
            }
        };
        let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
        for j in 0..n {
            for k in 0..m {
                let v = row(k)[j];
                if v != 0.0 {
                    rowval.push(k);
                    nzval.push(v);
                }
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(m, n, colptr, rowval, nzval);
        let mut b = Vec::with_capacity(m);
        b.extend_from_slice(&qp.eq_rhs[..qp.n_eq]);
        b.extend_from_slice(&qp.ineq_rhs[..qp.n_ineq]);
        let mut cones = Vec::with_capacity(2);
        if qp.n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(qp.n_eq));
        }
        cones.push(SupportedConeT::NonnegativeConeT(qp.n_ineq));
        let mut solver = DefaultSolver::new(&p, &qp.c[..n], &a, &b, &cones, self.settings.clone())
            .map_err(|e| AllocationError::Clarabel(e.to_string()))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                out.copy_from_slice(&solver.solution.x[..n]);
                if self.polish {
                    polish(qp, &solver.solution.s, &solver.solution.z, out);
                }
                Ok(Some(()))
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Ok(None),
            s => Err(AllocationError::Clarabel(format!("status {s:?}"))),
        }
    }
}

impl ForceAllocator for ClarabelAllocator {
    fn allocate(
        &mut self,
        problem: &AllocationProblem<'_>,
        out: &mut [f64],
    ) -> Result<AllocationStatus, AllocationError> {
        if out.len() != problem.grasp.len() {
            return Err(AllocationError::OutputLength {
                got: out.len(),
                expected: problem.grasp.len(),
            });
        }
        if self.qp.build(&self.config, problem, true)? == Build::Ready
            && self.solve_qp(out)?.is_some()
        {
            return Ok(AllocationStatus::Optimal);
        }
        self.qp.build(&self.config, problem, false)?;
        match self.solve_qp(out)? {
            Some(()) => Ok(AllocationStatus::Infeasible),
            None => Err(AllocationError::BoxInfeasible),
        }
    }
}

/// Solution polishing: from the active set clarabel identifies (slack < multiplier), solve the
/// equality-constrained QP on it (SVD least squares, so dependent rows are fine), add violated
/// rows / drop rows with negative multipliers, and accept only a point that satisfies the KKT
/// conditions. With a nearly flat objective the interior point stops with tiny multipliers that
/// do not reveal their rows, and its iterate is off by up to ~1e-3 N in the flat directions.
fn polish(qp: &DenseQp, s: &[f64], z: &[f64], x: &mut [f64]) {
    let n = qp.n;
    let mut in_set: Vec<bool> = (0..qp.n_ineq)
        .map(|k| s[qp.n_eq + k] < z[qp.n_eq + k])
        .collect();
    for _round in 0..(2 * qp.n_ineq + 4) {
        let idx: Vec<usize> = (0..qp.n_ineq).filter(|&k| in_set[k]).collect();
        let m = qp.n_eq + idx.len();
        let row = |r: usize| -> (&[f64], f64) {
            if r < qp.n_eq {
                (&qp.eq[r][..n], qp.eq_rhs[r])
            } else {
                let k = idx[r - qp.n_eq];
                (&qp.ineq[k][..n], qp.ineq_rhs[k])
            }
        };
        let mut kkt = DMatrix::<f64>::zeros(n + m, n + m);
        let mut rhs = DVector::<f64>::zeros(n + m);
        for i in 0..n {
            for j in 0..n {
                kkt[(i, j)] = qp.h[i][j];
            }
            rhs[i] = -qp.c[i];
        }
        for r in 0..m {
            let (a, b) = row(r);
            for j in 0..n {
                kkt[(n + r, j)] = a[j];
                kkt[(j, n + r)] = a[j];
            }
            rhs[n + r] = b;
        }
        // LU with full pivoting first (exact for a regular KKT matrix); the SVD least-squares
        // solve only for degenerate active sets with dependent rows.
        let lu = kkt.clone().full_piv_lu();
        let refined = lu.solve(&rhs).map(|mut sol| {
            // Iterative refinement: the KKT matrix is ill-conditioned when R is tiny.
            for _ in 0..3 {
                if let Some(delta) = lu.solve(&(&rhs - &kkt * &sol)) {
                    sol += delta;
                }
            }
            sol
        });
        let sol = match refined {
            Some(sol) if (&kkt * &sol - &rhs).amax() <= 1e-11 * (1.0 + rhs.amax()) => sol,
            _ => {
                let svd = kkt.clone().svd(true, true);
                let max_sv = svd.singular_values.max();
                match svd.solve(&rhs, 1e-12 * max_sv) {
                    Ok(sol) => sol,
                    Err(_) => return,
                }
            }
        };
        let candidate: Vec<f64> = (0..n).map(|i| sol[i]).collect();
        let mut worst = (1e-10, usize::MAX);
        for k in 0..qp.n_ineq {
            let act: f64 = (0..n).map(|j| qp.ineq[k][j] * candidate[j]).sum();
            if !in_set[k] && act - qp.ineq_rhs[k] > worst.0 {
                worst = (act - qp.ineq_rhs[k], k);
            }
        }
        if worst.1 != usize::MAX {
            in_set[worst.1] = true;
            continue;
        }
        let mut most_negative = (-1e-12, usize::MAX);
        for (r, &k) in idx.iter().enumerate() {
            if sol[n + qp.n_eq + r] < most_negative.0 {
                most_negative = (sol[n + qp.n_eq + r], k);
            }
        }
        if most_negative.1 != usize::MAX {
            in_set[most_negative.1] = false;
            continue;
        }
        if qp.violation(&candidate) <= 1e-9 {
            x.copy_from_slice(&candidate);
        }
        return;
    }
}
