//! Force allocation QP (4) of the paper, docs/architecture.md §4 "Force allocation QP":
//!
//! `min_f ‖G f − f_d‖²_Q + ‖f − f_set‖²_R − q̃ fᵀGᵀf_d`
//! s.t. `C_⋄ G f ≤ d_⋄` (softened wrench, [`rhombus`]) and `0 ≤ f ≤ f̄`.
//!
//! When (4b) cannot be met even softened, [`ForceAllocator::allocate`] solves the box-only problem
//! instead and the result is [`AllocationStatus::Infeasible`], so that organization re-plans;
//! [`allocate_within_reach`] then exerts the largest part of the wrench that is feasible
//! (direction kept, [`reach`]), which is what the robots do. Two solvers implement
//! [`ForceAllocator`]: `ClarabelAllocator` (interior point, the reference; feature
//! `reference-solvers`, which only the tests and benchmarks enable) and
//! [`ActiveSetAllocator`] (dense Goldfarb–Idnani dual active set, warm-started, no heap
//! allocation per call) for the 100 Hz loop.

pub mod active_set;
#[cfg(feature = "reference-solvers")]
pub mod clarabel_ref;
pub mod config;
pub mod qp;
pub mod reach;
pub mod rhombus;

pub use active_set::ActiveSetAllocator;
#[cfg(feature = "reference-solvers")]
pub use clarabel_ref::ClarabelAllocator;
pub use config::{AllocationConfig, AllocationConfigError, Softening};
pub use qp::DenseQp;
pub use reach::{Reach, allocate_within_reach};
pub use rhombus::SofteningRows;

use geometry::Vec3;
use thiserror::Error;

/// Capacity of the fixed-size solver buffers (robots per formation), the most robots a team
/// may have: the wire's limit (`comms::wire::MAX_ROBOTS`, checked in runtime's tests). The
/// buffers are allocated once, when a solver is made; a tick's cost grows with the formation's
/// size, not with this capacity.
pub const MAX_ROBOTS: usize = 64;

/// One instance of (4): the grasp map, the desired wrench and the force limits.
#[derive(Debug, Clone, Copy)]
pub struct AllocationProblem<'a> {
    /// Columns `g_i = [n_i; ℓ_i]` of the grasp map `G` in the object frame S (unit normal, lever
    /// arm in m).
    pub grasp: &'a [Vec3],
    /// Desired wrench `f_d = [f_x, f_y, τ]` in S, N and N·m.
    pub f_d: Vec3,
    /// Upper force bound `f̄_i` per robot, N (same length as `grasp`).
    pub f_max: &'a [f64],
}

impl AllocationProblem<'_> {
    /// Checks sizes and finiteness; see [`AllocationError`].
    pub fn check(&self) -> Result<(), AllocationError> {
        let n = self.grasp.len();
        if n == 0 {
            return Err(AllocationError::NoRobots);
        }
        if n > MAX_ROBOTS {
            return Err(AllocationError::TooManyRobots { n, max: MAX_ROBOTS });
        }
        if self.f_max.len() != n {
            return Err(AllocationError::BoundsLength {
                got: self.f_max.len(),
                expected: n,
            });
        }
        if let Some(index) = self
            .grasp
            .iter()
            .position(|g| !g.iter().all(|v| v.is_finite()))
        {
            return Err(AllocationError::NonFiniteGrasp { index });
        }
        if !self.f_d.iter().all(|v| v.is_finite()) {
            return Err(AllocationError::NonFiniteWrench);
        }
        if let Some(index) = self
            .f_max
            .iter()
            .position(|v| !(v.is_finite() && *v >= 0.0))
        {
            return Err(AllocationError::InvalidBound {
                index,
                value: self.f_max[index],
            });
        }
        Ok(())
    }
}

/// Whether the softened wrench constraint could be met.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AllocationStatus {
    /// The optimum of (4) with (4b).
    Optimal,
    /// (4b) is infeasible even softened; the output is the optimum of the box-only problem.
    /// Organization should re-plan the formation.
    Infeasible,
}

/// What went wrong in an allocation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AllocationError {
    /// The grasp map has no columns.
    #[error("the grasp map has no columns (no robots)")]
    NoRobots,
    /// More robots than the fixed buffers hold.
    #[error("{n} robots exceed the solver capacity of {max}")]
    TooManyRobots {
        /// Robots requested.
        n: usize,
        /// Capacity.
        max: usize,
    },
    /// `f_max` does not have one entry per grasp column.
    #[error("f_max has {got} entries, the grasp map has {expected} columns")]
    BoundsLength {
        /// Length given.
        got: usize,
        /// Number of robots.
        expected: usize,
    },
    /// The output slice does not have one entry per robot.
    #[error("output slice has {got} entries, the grasp map has {expected} columns")]
    OutputLength {
        /// Length given.
        got: usize,
        /// Number of robots.
        expected: usize,
    },
    /// A grasp column holds NaN or ∞.
    #[error("grasp column {index} is not finite")]
    NonFiniteGrasp {
        /// Column.
        index: usize,
    },
    /// The desired wrench holds NaN or ∞.
    #[error("desired wrench f_d is not finite")]
    NonFiniteWrench,
    /// A force bound is negative or not finite.
    #[error("f_max[{index}] = {value} N must be finite and ≥ 0")]
    InvalidBound {
        /// Robot.
        index: usize,
        /// Value given.
        value: f64,
    },
    /// The configuration is invalid.
    #[error("invalid allocation config: {0}")]
    Config(#[from] AllocationConfigError),
    /// The Hessian is not positive definite (cannot happen with a validated config: R > 0).
    #[error("Hessian not positive definite at pivot {0}")]
    NotPositiveDefinite(usize),
    /// The active-set solver hit its iteration limit.
    #[error("active-set solver exceeded {0} iterations")]
    IterationLimit(usize),
    /// The box-only problem was reported infeasible (cannot happen for f̄ ≥ 0).
    #[error("box-only problem reported infeasible")]
    BoxInfeasible,
    /// The reference solver failed.
    #[error("clarabel: {0}")]
    Clarabel(String),
}

/// A solver for the allocation QP (4).
pub trait ForceAllocator {
    /// Solves `problem` and writes the robot forces (N) into `out` (length N).
    fn allocate(
        &mut self,
        problem: &AllocationProblem<'_>,
        out: &mut [f64],
    ) -> Result<AllocationStatus, AllocationError>;
}

/// The paper's objective (4a) evaluated directly: `‖Gf − f_d‖²_Q + ‖f − f_set‖²_R − q̃ fᵀGᵀf_d`.
pub fn objective(config: &AllocationConfig, problem: &AllocationProblem<'_>, f: &[f64]) -> f64 {
    let w: Vec3 = problem.grasp.iter().zip(f).map(|(g, fi)| g * *fi).sum();
    let e = w - problem.f_d;
    let q = Vec3::new(config.q[0], config.q[1], config.q[2]);
    let track = e.component_mul(&q).dot(&e);
    let set: f64 = f
        .iter()
        .map(|fi| config.r * (fi - config.f_set).powi(2))
        .sum();
    track + set - config.q_tilde * w.dot(&problem.f_d)
}

/// The wrench `G f` exerted by forces `f`.
pub fn wrench(grasp: &[Vec3], f: &[f64]) -> Vec3 {
    grasp.iter().zip(f).map(|(g, fi)| g * *fi).sum()
}
